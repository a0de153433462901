//! Where the legend goes: its box estimated from the labels, and the corner of the
//! plotting area where that box hides the fewest data.

use crate::figure::LegendCorner;
use plotters::prelude::SeriesLabelPosition;

/// Estimates for a 13 px label font: width per character, height per row.
const CHAR_PX: f64 = 7.5;
const ROW_PX: f64 = 18.0;
/// The sample line's column (plotters' legend_area_size) and the box's inner margin.
pub(crate) const SAMPLE_PX: u32 = 30;
const BOX_MARGIN_PX: f64 = 10.0;
/// plotters insets the box this far from the plotting area's edges.
const INSET_PX: f64 = 5.0;
/// Lines are sampled this densely when counting what a box covers.
const SAMPLE_STEP_PX: f64 = 4.0;

/// Estimated legend box (w, h) in pixels for these labels; `None` if there are none.
pub(crate) fn legend_size<'a>(labels: impl Iterator<Item = &'a str>) -> Option<(f64, f64)> {
    let (rows, chars) = labels.fold((0usize, 0usize), |(n, c), l| {
        (n + 1, c.max(l.chars().count()))
    });
    (rows > 0).then(|| {
        (
            CHAR_PX * chars as f64 + f64::from(SAMPLE_PX) + 2.0 * BOX_MARGIN_PX,
            ROW_PX * rows as f64 + 2.0 * BOX_MARGIN_PX,
        )
    })
}

/// The box's (x0, y0, x1, y1) in a plotting area of `area` pixels, as plotters lays it out.
fn legend_rect(corner: LegendCorner, (bw, bh): (f64, f64), area: (u32, u32)) -> [f64; 4] {
    use LegendCorner::*;
    let (w, h) = (f64::from(area.0), f64::from(area.1));
    let x = match corner {
        UpperLeft | LowerLeft => INSET_PX,
        UpperRight | LowerRight | MiddleRight => w - bw - INSET_PX,
    };
    let y = match corner {
        UpperLeft | UpperRight => INSET_PX,
        LowerLeft | LowerRight => h - bh - INSET_PX,
        MiddleRight => ((h - bh) / 2.0).floor(),
    };
    [x, y, x + bw, y + bh]
}

/// The corner whose box covers the fewest of `ink` (pixel points); on a tie the earlier of
/// upper right, upper left, lower right, lower left. Middle right only if every corner
/// covers data and it covers less.
pub(crate) fn choose_corner(
    ink: &[(f64, f64)],
    legend: (f64, f64),
    area: (u32, u32),
) -> LegendCorner {
    use LegendCorner::*;
    let covered = |corner| {
        let [x0, y0, x1, y1] = legend_rect(corner, legend, area);
        ink.iter()
            .filter(|&&(x, y)| (x0..=x1).contains(&x) && (y0..=y1).contains(&y))
            .count()
    };
    let (mut best, mut least) = (UpperRight, usize::MAX);
    for corner in [UpperRight, UpperLeft, LowerRight, LowerLeft] {
        let n = covered(corner);
        if n < least {
            (best, least) = (corner, n);
        }
    }
    if least > 0 && covered(MiddleRight) < least {
        best = MiddleRight;
    }
    best
}

/// The points of these polylines, with their segments sampled every few pixels so a
/// sparse line under the legend counts too.
pub(crate) fn sample_lines(lines: &[Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for line in lines {
        out.extend(line.first().copied());
        for w in line.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            // Points come from the plotting area, so len is bounded; the cap guards NaN.
            let n = (len / SAMPLE_STEP_PX).ceil().clamp(1.0, 10_000.0) as usize;
            out.extend((1..=n).map(|k| {
                let t = k as f64 / n as f64;
                (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
            }));
        }
    }
    out
}

pub(crate) fn position(corner: LegendCorner) -> SeriesLabelPosition {
    match corner {
        LegendCorner::UpperRight => SeriesLabelPosition::UpperRight,
        LegendCorner::UpperLeft => SeriesLabelPosition::UpperLeft,
        LegendCorner::LowerRight => SeriesLabelPosition::LowerRight,
        LegendCorner::LowerLeft => SeriesLabelPosition::LowerLeft,
        LegendCorner::MiddleRight => SeriesLabelPosition::MiddleRight,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use LegendCorner::*;

    const AREA: (u32, u32) = (456, 288);

    /// A grid of points filling the rectangle, one every 2 px.
    fn blob(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<(f64, f64)> {
        let steps = |a: f64, b: f64| {
            (0..)
                .map(move |i| a + 2.0 * i as f64)
                .take_while(move |&v| v <= b)
        };
        steps(x0, x1)
            .flat_map(|x| steps(y0, y1).map(move |y| (x, y)))
            .collect()
    }

    #[test]
    fn size_follows_rows_and_longest_label() {
        assert_eq!(legend_size(std::iter::empty()), None);
        let (w, h) = legend_size(["desired", "actual", "x_d"].into_iter()).unwrap();
        assert!((w - (7.0 * 7.5 + 30.0 + 20.0)).abs() < 1e-9, "{w}");
        assert!((h - (3.0 * 18.0 + 20.0)).abs() < 1e-9, "{h}");
    }

    #[test]
    fn rects_sit_inside_the_area_at_each_corner() {
        let b = (100.0, 50.0);
        assert_eq!(legend_rect(UpperRight, b, AREA), [351.0, 5.0, 451.0, 55.0]);
        assert_eq!(legend_rect(LowerLeft, b, AREA), [5.0, 233.0, 105.0, 283.0]);
        assert_eq!(
            legend_rect(MiddleRight, b, AREA),
            [351.0, 119.0, 451.0, 169.0]
        );
    }

    #[test]
    fn picks_a_free_corner() {
        let b = (100.0, 50.0);
        // No data: the usual upper right.
        assert_eq!(choose_corner(&[], b, AREA), UpperRight);
        // Data only in the upper right quarter: the next free corner, upper left.
        let upper_right = blob(228.0, 0.0, 456.0, 144.0);
        assert_eq!(choose_corner(&upper_right, b, AREA), UpperLeft);
        // Data along the whole top: a lower corner.
        let top = blob(0.0, 0.0, 456.0, 100.0);
        assert_eq!(choose_corner(&top, b, AREA), LowerRight);
        // Everything but the lower left.
        let mut l = blob(0.0, 0.0, 456.0, 144.0);
        l.extend(blob(228.0, 144.0, 456.0, 288.0));
        assert_eq!(choose_corner(&l, b, AREA), LowerLeft);
    }

    #[test]
    fn least_covered_corner_or_middle_right() {
        let b = (100.0, 50.0);
        // A ring near the edges touches every corner box but not the middle right one.
        let mut ring = blob(0.0, 0.0, 456.0, 20.0);
        ring.extend(blob(0.0, 268.0, 456.0, 288.0));
        ring.extend(blob(0.0, 0.0, 20.0, 288.0));
        assert_eq!(choose_corner(&ring, b, AREA), MiddleRight);
        // Data everywhere, thinner at the lower left: that corner, not the middle.
        let mut all = blob(0.0, 0.0, 456.0, 288.0);
        all.retain(|&(x, y)| !(x < 60.0 && y > 250.0 && (x + y) as i64 % 4 == 0));
        assert_eq!(choose_corner(&all, b, AREA), LowerLeft);
    }

    #[test]
    fn sampled_lines_cover_their_segments() {
        let s = sample_lines(&[vec![(0.0, 0.0), (20.0, 0.0)], vec![(5.0, 5.0)]]);
        assert_eq!(s.len(), 1 + 5 + 1);
        assert!(
            s.windows(2)
                .take(5)
                .all(|w| (w[1].0 - w[0].0 - 4.0).abs() < 1e-12)
        );
        assert_eq!(s.last(), Some(&(5.0, 5.0)));
    }
}
