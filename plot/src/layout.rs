//! Where a panel's plotting area lies and how data maps onto it: the ChartBuilder's
//! margins (shared so the size can be known before the chart is built), equal-scale
//! ranges, clipping of decorations to the axes, and data-to-pixel mapping.

use crate::axis::usable;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) const MARGIN: u32 = 8;
pub(crate) const MARGIN_RIGHT: u32 = 18;
pub(crate) const X_LABEL_AREA: u32 = 46;
pub(crate) const Y_LABEL_AREA: u32 = 78;
pub(crate) const CAPTION_PX: u32 = 18;

/// The builder every panel is drawn with; `plot_area_px` must agree with it.
pub(crate) fn chart_builder<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
) -> ChartBuilder<'a, 'static, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, ("sans-serif", CAPTION_PX))
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    builder
}

/// Height of the caption band, measured as `DrawingArea::titled` does.
pub(crate) fn caption_px<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<u32, DrawingAreaErrorKind<DB::ErrorType>> {
    let style: TextStyle = ("sans-serif", CAPTION_PX).into_font().into();
    let (_, text_h) = area.estimate_text_size(title, &style)?;
    Ok(text_h + 2 * (text_h / 2).min(5))
}

/// Plotting-area size in pixels of a panel of `area` pixels whose caption is `caption` high.
pub(crate) fn plot_area_px(area: (u32, u32), caption: u32) -> (u32, u32) {
    let w = area.0.saturating_sub(MARGIN + MARGIN_RIGHT + Y_LABEL_AREA);
    let h = area.1.saturating_sub(2 * MARGIN + caption + X_LABEL_AREA);
    (w, h)
}

/// The ranges widened about their centres so a data unit spans as many pixels on x as on
/// y in a plotting area of `px` pixels. Only ever widens: all data stays in view.
pub(crate) fn equal_scale(
    x: (f64, f64),
    y: (f64, f64),
    px: (u32, u32),
) -> ((f64, f64), (f64, f64)) {
    // plotters maps a range onto pixels 0..=n-1.
    let (wx, wy) = (f64::from(px.0) - 1.0, f64::from(px.1) - 1.0);
    let (sx, sy) = (x.1 - x.0, y.1 - y.0);
    if !(wx >= 1.0 && wy >= 1.0 && sx > 0.0 && sy > 0.0) {
        return (x, y);
    }
    // Pixels per unit: the axis with more gets the other's, its span grows.
    let scale = (wx / sx).min(wy / sy);
    let widen = |(lo, hi): (f64, f64), pixels: f64| {
        let (mid, half) = (0.5 * (lo + hi), 0.5 * pixels / scale);
        let r = (mid - half, mid + half);
        if usable(r.0) && usable(r.1) && r.0 <= lo && r.1 >= hi {
            r
        } else {
            (lo, hi)
        }
    };
    (widen(x, wx), widen(y, wy))
}

/// The part of the interval between `a` and `b` (either order, infinite ends allowed)
/// inside `lo..hi`; `None` if nothing of it is.
pub(crate) fn clip_interval(a: f64, b: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if a.is_nan() || b.is_nan() {
        return None;
    }
    let (a, b) = (a.min(b).max(lo), a.max(b).min(hi));
    (a < b).then_some((a, b))
}

/// A panel's axes: ranges and scales.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Axes {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub log_x: bool,
    pub log_y: bool,
}

/// Data to pixels of the plotting area (origin top left), unrounded, as plotters maps them.
pub(crate) struct PixelMap {
    axes: Axes,
    w: f64,
    h: f64,
}

impl PixelMap {
    pub fn new(axes: Axes, (w, h): (u32, u32)) -> Self {
        let span = |n: u32| (f64::from(n) - 1.0).max(0.0);
        Self {
            axes,
            w: span(w),
            h: span(h),
        }
    }

    pub fn map(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let unit = |v: f64, (lo, hi): (f64, f64), log: bool| {
            if log {
                (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
            } else {
                (v - lo) / (hi - lo)
            }
        };
        let a = &self.axes;
        (
            unit(x, a.x, a.log_x) * self.w,
            (1.0 - unit(y, a.y, a.log_y)) * self.h,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_scale_widens_the_denser_axis() {
        // 401 x 201 px: 400 and 200 px spans. x: 2 units (200 px/unit), y: 4 (50 px/unit).
        let (x, y) = equal_scale((-1.0, 1.0), (0.0, 4.0), (401, 201));
        assert_eq!(y, (0.0, 4.0));
        // x must get 50 px/unit: 8 units about 0.
        assert!(
            (x.0 + 4.0).abs() < 1e-12 && (x.1 - 4.0).abs() < 1e-12,
            "{x:?}"
        );
        // And the other way round, off-centre: y widened about its centre 10.
        let (x, y) = equal_scale((0.0, 100.0), (9.0, 11.0), (401, 201));
        assert_eq!(x, (0.0, 100.0));
        assert!((y.0 - (10.0 - 25.0)).abs() < 1e-12 && (y.1 - 35.0).abs() < 1e-12);
        let px_per_unit = (400.0 / (x.1 - x.0), 200.0 / (y.1 - y.0));
        assert!((px_per_unit.0 - px_per_unit.1).abs() < 1e-12);
    }

    #[test]
    fn equal_scale_leaves_degenerate_cases() {
        assert_eq!(
            equal_scale((0.0, 1.0), (0.0, 1.0), (1, 300)),
            ((0.0, 1.0), (0.0, 1.0))
        );
        assert_eq!(
            equal_scale((0.0, 1.0), (0.0, 0.0), (300, 300)),
            ((0.0, 1.0), (0.0, 0.0))
        );
        // Widening that would leave the usable range is not done.
        let (x, _) = equal_scale((0.0, 1.0), (-1e150, 1e150), (401, 41));
        assert_eq!(x, (0.0, 1.0));
    }

    #[test]
    fn plot_area_subtracts_margins_labels_and_caption() {
        assert_eq!(plot_area_px((560, 380), 30), (560 - 104, 380 - 92));
        assert_eq!(plot_area_px((50, 50), 30), (0, 0));
    }

    #[test]
    fn intervals_clip_to_the_axis() {
        assert_eq!(clip_interval(2.0, 1.0, 0.0, 10.0), Some((1.0, 2.0)));
        assert_eq!(clip_interval(-5.0, 3.0, 0.0, 10.0), Some((0.0, 3.0)));
        assert_eq!(
            clip_interval(8.0, f64::INFINITY, 0.0, 10.0),
            Some((8.0, 10.0))
        );
        assert_eq!(clip_interval(11.0, 12.0, 0.0, 10.0), None);
        assert_eq!(clip_interval(f64::NAN, 1.0, 0.0, 10.0), None);
    }

    #[test]
    fn pixel_map_matches_plotters_ends() {
        let axes = Axes {
            x: (0.0, 10.0),
            y: (1.0, 1000.0),
            log_x: false,
            log_y: true,
        };
        let m = PixelMap::new(axes, (101, 31));
        assert_eq!(m.map((0.0, 1.0)), (0.0, 30.0));
        assert_eq!(m.map((10.0, 1000.0)), (100.0, 0.0));
        let (x, y) = m.map((2.5, 10.0));
        assert!(
            (x - 25.0).abs() < 1e-9 && (y - 20.0).abs() < 1e-9,
            "{x} {y}"
        );
    }
}
