//! Drawing a figure into a PNG with plotters: the title band, a grid of panels, each with
//! its shading, mesh, frame, lines, markers and legend.

use crate::axis::{axis_range, tick_label, usable};
use crate::dash::{coarsen, dash_pieces};
use crate::figure::{Figure, Marker, Panel, Series};
use crate::layout::{
    Axes, PixelMap, caption_px, chart_builder, clip_interval, equal_scale, plot_area_px,
};
use crate::legend::{self, SAMPLE_PX, choose_corner, legend_size, sample_lines};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::element::{ComposedElement, DashedPathElement};
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("figure '{0}' has no panels")]
    Empty(String),
    #[error("cannot draw {path}: {reason}")]
    Draw { path: String, reason: String },
}

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 380;
const TITLE_H: u32 = 44;
/// Guards the u32 pixel-buffer size computation inside plotters-bitmap.
const MAX_PIXELS: u64 = 400_000_000;
const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Matplotlib's "tab10" colours (0xRRGGBB): distinct and colour-blind friendly.
const PALETTE: [u32; 10] = [
    0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd, 0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22,
    0x17becf,
];

/// Above this many points a series is drawn 1 px wide.
const DENSE_POINTS: usize = 2000;
/// Dash pattern of dashed series, in pixels along the curve.
const DASH_ON: f64 = 8.0;
const DASH_OFF: f64 = 5.0;
/// Shortest segment drawn inside a dash: 8 px of a curve in 3 px chords stays smooth.
const DASH_STEP: f64 = 3.0;
const MARKER_RADIUS: i32 = 5;

/// Renders the figure to a PNG at `path` (about 560 x 380 pixels per panel plus a title band).
pub fn render_png(figure: &Figure, path: &Path) -> Result<(), PlotError> {
    let fail = |reason: String| PlotError::Draw {
        path: path.display().to_string(),
        reason,
    };
    if figure.panels.is_empty() {
        return Err(PlotError::Empty(figure.title.clone()));
    }
    // The encoder picks the format from the extension; anything else would fail late.
    let is_png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(fail("the file name must end in .png".into()));
    }
    if !font_registered() {
        return Err(fail("the embedded font cannot be parsed".into()));
    }
    let cols = figure.cols.clamp(1, figure.panels.len());
    let rows = figure.panels.len().div_ceil(cols);
    let w = cols as u64 * u64::from(PANEL_W);
    let h = u64::from(TITLE_H) + rows as u64 * u64::from(PANEL_H);
    if w * h > MAX_PIXELS {
        return Err(fail(format!("{w} x {h} pixels is too large")));
    }
    // plotters has internal asserts; a bad figure must not abort a whole batch run.
    match catch_unwind(AssertUnwindSafe(|| {
        draw_figure(figure, path, (w as u32, h as u32), rows, cols)
    })) {
        Ok(result) => result.map_err(|e| fail(e.to_string())),
        Err(_) => Err(fail("plotters panicked".into())),
    }
}

/// With the ab_glyph feature plotters only knows registered fonts.
fn font_registered() -> bool {
    static FONT_OK: OnceLock<bool> = OnceLock::new();
    *FONT_OK.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok())
}

type DrawResult =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

fn draw_figure(
    figure: &Figure,
    path: &Path,
    size: (u32, u32),
    rows: usize,
    cols: usize,
) -> DrawResult {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE)?;
    let (band, body) = root.split_vertically(TITLE_H);
    band.titled(&figure.title, ("sans-serif", 24))?;
    for (panel, area) in figure.panels.iter().zip(body.split_evenly((rows, cols))) {
        draw_panel(panel, &area)?;
    }
    root.present()
}

/// A panel's series and markers, each with the points its axes can show.
struct Data<'p> {
    lines: Vec<(&'p Series, Vec<(f64, f64)>)>,
    marks: Vec<(&'p Marker, Vec<(f64, f64)>)>,
}

fn draw_panel(panel: &Panel, area: &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult {
    let on_axis = |v: f64, log: bool| usable(v) && (!log || v > 0.0);
    let keep = |pts: &[(f64, f64)]| -> Vec<(f64, f64)> {
        pts.iter()
            .copied()
            .filter(|&(x, y)| on_axis(x, panel.log_x) && on_axis(y, panel.log_y))
            .collect()
    };
    let data = Data {
        lines: panel.series.iter().map(|s| (s, keep(&s.points))).collect(),
        marks: panel.markers.iter().map(|m| (m, keep(&m.points))).collect(),
    };
    let all = || {
        let lines = data.lines.iter().map(|(_, p)| p);
        lines.chain(data.marks.iter().map(|(_, p)| p)).flatten()
    };
    let mut axes = Axes {
        x: axis_range(all().map(|p| p.0), panel.log_x),
        y: axis_range(all().map(|p| p.1), panel.log_y),
        log_x: panel.log_x,
        log_y: panel.log_y,
    };
    // Equal scale needs the plotting area's size before the chart exists.
    if panel.equal_aspect && !panel.log_x && !panel.log_y {
        let px = plot_area_px(area.dim_in_pixel(), caption_px(area, &panel.title)?);
        (axes.x, axes.y) = equal_scale(axes.x, axes.y, px);
    }

    let mut builder = chart_builder(area, &panel.title);
    let ((x0, x1), (y0, y1)) = (axes.x, axes.y);
    let fx = |v: &f64| tick_label(*v, x0, x1, panel.log_x);
    let fy = |v: &f64| tick_label(*v, y0, y1, panel.log_y);
    let labels: Labels<'_> = (&fx, &fy);
    match (panel.log_x, panel.log_y) {
        (false, false) => {
            let chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
            draw_chart(chart, panel, &data, axes, labels)
        }
        (true, false) => {
            let chart = builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?;
            draw_chart(chart, panel, &data, axes, labels)
        }
        (false, true) => {
            let chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            draw_chart(chart, panel, &data, axes, labels)
        }
        (true, true) => {
            let chart = builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
            draw_chart(chart, panel, &data, axes, labels)
        }
    }
}

type Labels<'a> = (&'a dyn Fn(&f64) -> String, &'a dyn Fn(&f64) -> String);
type Chart<'a, X, Y> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>;

fn draw_chart<'a, X, Y>(
    mut chart: Chart<'a, X, Y>,
    panel: &Panel,
    data: &Data<'_>,
    axes: Axes,
    labels: Labels<'_>,
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    draw_backdrop(&mut chart, panel, axes, labels)?;
    let map = PixelMap::new(axes, chart.plotting_area().dim_in_pixel());
    let to_px = |pts: &[(f64, f64)]| pts.iter().map(|&p| map.map(p)).collect::<Vec<_>>();
    let px_lines: Vec<_> = data.lines.iter().map(|(_, p)| to_px(p)).collect();
    for ((s, pts), px) in data.lines.iter().zip(&px_lines) {
        draw_line(&mut chart, s, pts, px)?;
    }
    for (m, pts) in &data.marks {
        let style = palette(m.color).stroke_width(1);
        let anno = chart.draw_series(pts.iter().map(|&p| ring(p, style)))?;
        if !m.label.is_empty() {
            anno.label(m.label.as_str())
                .legend(move |(x, y)| ring((x + 11, y), style));
        }
    }

    let labelled = data.lines.iter().map(|(s, _)| s.label.as_str());
    let labelled = labelled.chain(data.marks.iter().map(|(m, _)| m.label.as_str()));
    let Some(size) = legend_size(labelled.filter(|l| !l.is_empty())) else {
        return Ok(());
    };
    let corner = panel.legend.unwrap_or_else(|| {
        let mut ink = sample_lines(&px_lines);
        ink.extend(data.marks.iter().flat_map(|(_, p)| to_px(p)));
        choose_corner(&ink, size, chart.plotting_area().dim_in_pixel())
    });
    chart
        .configure_series_labels()
        .position(legend::position(corner))
        .legend_area_size(SAMPLE_PX)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK.mix(0.6))
        .draw()
}

/// Everything under the data: shaded windows, mesh, vertical lines, frame.
fn draw_backdrop<'a, X, Y>(
    chart: &mut Chart<'a, X, Y>,
    panel: &Panel,
    axes: Axes,
    (fx, fy): Labels<'_>,
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let ((x0, x1), (y0, y1)) = (axes.x, axes.y);
    // Clipped: decorations never widen the axes the data chose.
    let windows = panel
        .shaded
        .iter()
        .filter_map(|&(a, b)| clip_interval(a, b, x0, x1));
    chart.draw_series(
        windows.map(|(a, b)| Rectangle::new([(a, y0), (b, y1)], BLACK.mix(0.10).filled())),
    )?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(fx)
        .y_label_formatter(fy)
        .x_labels(7)
        .y_labels(7)
        .max_light_lines(2)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()?;
    let inside = |x: &&f64| (x0..=x1).contains(*x);
    chart.draw_series(
        panel
            .v_lines
            .iter()
            .filter(inside)
            .map(|&x| PathElement::new(vec![(x, y0), (x, y1)], BLUE.stroke_width(1))),
    )?;
    // mesh draws only the left and bottom axes; close the frame.
    chart.draw_series(std::iter::once(Rectangle::new(
        [(x0, y0), (x1, y1)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

/// One series; `px` is its points in the plotting area's pixels.
fn draw_line<'a, X, Y>(
    chart: &mut Chart<'a, X, Y>,
    s: &Series,
    pts: &[(f64, f64)],
    px: &[(f64, f64)],
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // A dense series zigzags at acute angles, where the joins of a 2 px polyline grow
    // into spikes far outside the chart; 1 px lines have no joins.
    let width = if pts.len() > DENSE_POINTS { 1 } else { 2 };
    let style = palette(s.color).stroke_width(width);
    let anno = if s.dashed {
        // Dashes laid out along the pixel length of the whole curve (see dash.rs).
        let area = chart.plotting_area().strip_coord_spec();
        for piece in dash_pieces(px, DASH_ON, DASH_OFF) {
            let mut piece: Vec<(i32, i32)> = coarsen(&piece, DASH_STEP)
                .iter()
                .map(|&(x, y)| (x.round() as i32, y.round() as i32))
                .collect();
            piece.dedup();
            area.draw(&PathElement::new(piece, style))?;
        }
        // An empty series to hang the legend entry on.
        chart.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
    } else {
        chart.draw_series(LineSeries::new(pts.iter().copied(), style))?
    };
    if !s.label.is_empty() {
        let dashed = s.dashed;
        anno.label(s.label.as_str()).legend(move |(x, y)| {
            let seg = vec![(x, y), (x + 22, y)];
            if dashed {
                DashedPathElement::new(seg, 6, 4, style).into_dyn()
            } else {
                PathElement::new(seg, style).into_dyn()
            }
        });
    }
    Ok(())
}

type Ring<'b, C> =
    ComposedElement<C, BitMapBackend<'b>, Circle<(i32, i32), i32>, Circle<(i32, i32), i32>>;

/// A marker at `at`: a 2 px ring of two 1 px circles (plotters' 2 px circles have gaps).
fn ring<'b, C>(at: C, style: ShapeStyle) -> Ring<'b, C> {
    let circle = |r: i32| Circle::new((0, 0), r, style);
    EmptyElement::at(at) + circle(MARKER_RADIUS) + circle(MARKER_RADIUS - 1)
}

fn palette(i: usize) -> RGBColor {
    let rgb = PALETTE[i % PALETTE.len()];
    RGBColor((rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8)
}

#[cfg(test)]
mod tests;
