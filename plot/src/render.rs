//! Drawing a figure into a PNG with plotters: the title band, a grid of panels, each with
//! its mesh, frame, lines and legend.

use crate::axis::{axis_range, tick_label, usable};
use crate::figure::{Figure, Panel, Series};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::element::DashedPathElement;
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
    // With the ab_glyph feature plotters only knows registered fonts.
    static FONT_OK: OnceLock<bool> = OnceLock::new();
    if !*FONT_OK.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok()) {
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

fn draw_panel(panel: &Panel, area: &DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult {
    let on_axis = |v: f64, log: bool| usable(v) && (!log || v > 0.0);
    let lines: Vec<(&Series, Vec<(f64, f64)>)> = panel
        .series
        .iter()
        .map(|s| {
            (
                s,
                s.points
                    .iter()
                    .copied()
                    .filter(|&(x, y)| on_axis(x, panel.log_x) && on_axis(y, panel.log_y))
                    .collect(),
            )
        })
        .collect();
    let all = || lines.iter().flat_map(|(_, pts)| pts.iter());
    let (x0, x1) = axis_range(all().map(|p| p.0), panel.log_x);
    let (y0, y1) = axis_range(all().map(|p| p.1), panel.log_y);

    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&panel.title, ("sans-serif", 18))
        .margin(8)
        .margin_right(18)
        .x_label_area_size(46)
        .y_label_area_size(78);
    let fx = |v: &f64| tick_label(*v, x0, x1, panel.log_x);
    let fy = |v: &f64| tick_label(*v, y0, y1, panel.log_y);
    let (fx, fy): Labels<'_> = (&fx, &fy);
    match (panel.log_x, panel.log_y) {
        (false, false) => {
            let chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
            draw_chart(chart, panel, &lines, (fx, fy))
        }
        (true, false) => {
            let chart = builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?;
            draw_chart(chart, panel, &lines, (fx, fy))
        }
        (false, true) => {
            let chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            draw_chart(chart, panel, &lines, (fx, fy))
        }
        (true, true) => {
            let chart = builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
            draw_chart(chart, panel, &lines, (fx, fy))
        }
    }
}

type Labels<'a> = (&'a dyn Fn(&f64) -> String, &'a dyn Fn(&f64) -> String);

fn draw_chart<'a, X, Y>(
    mut chart: ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    panel: &Panel,
    lines: &[(&Series, Vec<(f64, f64)>)],
    (fx, fy): Labels<'_>,
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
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
    // mesh draws only the left and bottom axes; close the frame.
    let (xr, yr) = (chart.x_range(), chart.y_range());
    chart.draw_series(std::iter::once(Rectangle::new(
        [(xr.start, yr.start), (xr.end, yr.end)],
        BLACK.stroke_width(1),
    )))?;

    for (s, pts) in lines {
        let rgb = PALETTE[s.color % PALETTE.len()];
        // A dense series zigzags at acute angles, where the joins of a 2 px polyline grow
        // into spikes far outside the chart; 1 px lines have no joins.
        let width = if pts.len() > DENSE_POINTS { 1 } else { 2 };
        let style = RGBColor((rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8).stroke_width(width);
        let anno = if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, style))?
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
    }
    if panel.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .legend_area_size(30)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK.mix(0.6))
            .draw()?;
    }
    Ok(())
}

/// Above this many points a series is drawn 1 px wide.
const DENSE_POINTS: usize = 2000;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thin::decimate;

    fn temp_png(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("steady-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(format!("{name}.png"))
    }

    fn line(label: &str, color: usize, dashed: bool, points: Vec<(f64, f64)>) -> Series {
        let label = label.to_string();
        Series {
            label,
            points,
            color,
            dashed,
        }
    }

    fn figure(panels: Vec<(&str, Vec<Series>)>) -> Figure {
        let panels = panels.into_iter().map(|(title, series)| Panel {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: "y [m]".into(),
            series,
            ..Panel::default()
        });
        Figure {
            title: "Test figure".into(),
            cols: 2,
            panels: panels.collect(),
        }
    }

    #[test]
    fn renders_two_panels_as_png() {
        let wave = |a: f64, p: f64| {
            (0..500)
                .map(|i| i as f64 * 0.01)
                .map(move |t| (t, a * (2.0 * t - p).sin()))
        };
        let desired: Vec<_> = wave(1e-4, 0.0).collect();
        let fig = figure(vec![
            (
                "(a) Case #1, 25 g",
                vec![
                    line("desired", 0, true, desired.clone()),
                    line("measured", 1, false, wave(1.2e-4, 0.3).collect()),
                ],
            ),
            (
                "(b) Case #2, 50 g",
                vec![line("", 2, false, decimate(&desired, 100))],
            ),
        ]);
        let path = temp_png("two-panels");
        render_png(&fig, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
        assert!(bytes.len() > 5_000, "only {} bytes", bytes.len());
    }

    #[test]
    fn degenerate_data_still_renders() {
        let fig = figure(vec![
            (
                "NaN only",
                vec![line(
                    "nan",
                    0,
                    false,
                    vec![(f64::NAN, 1.0), (2.0, f64::INFINITY)],
                )],
            ),
            (
                "constant",
                vec![line("c", 1, true, vec![(0.0, 3.0), (1.0, 3.0), (2.0, 3.0)])],
            ),
            ("single point", vec![line("", 2, false, vec![(1e-5, 1e-5)])]),
            ("no series", vec![]),
            (
                "huge",
                vec![line(
                    "h",
                    3,
                    false,
                    vec![(-1e300, 0.0), (0.0, 1e12), (1.0, -1e12)],
                )],
            ),
        ]);
        render_png(&fig, &temp_png("degenerate")).unwrap();
    }

    #[test]
    fn errors_instead_of_panicking() {
        let err = render_png(&figure(vec![]), &temp_png("empty")).unwrap_err();
        assert!(matches!(err, PlotError::Empty(ref t) if t == "Test figure"));
        let fig = figure(vec![("p", vec![])]);
        let missing = std::env::temp_dir().join("steady-no-such-dir-7f3a/x.png");
        assert!(matches!(
            render_png(&fig, &missing),
            Err(PlotError::Draw { .. })
        ));
        assert!(matches!(
            render_png(&fig, Path::new("fig.svg")),
            Err(PlotError::Draw { .. })
        ));
    }

    #[test]
    fn log_axes_skip_non_positive_values() {
        let mut fig = figure(vec![(
            "latency",
            vec![line(
                "counts",
                0,
                false,
                vec![
                    (0.0, 5.0),
                    (1.0, 1e5),
                    (10.0, 30.0),
                    (100.0, 0.0),
                    (200.0, 1.0),
                ],
            )],
        )]);
        fig.panels[0].log_x = true;
        fig.panels[0].log_y = true;
        let path = temp_png("log-log");
        render_png(&fig, &path).unwrap();
        assert!(std::fs::read(&path).unwrap().len() > 3_000);
    }
}
