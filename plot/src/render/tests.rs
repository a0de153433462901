use super::*;
use crate::figure::LegendCorner;
use crate::thin::decimate;

fn temp_png(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("steady-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(format!("{name}.png"))
}

/// Width and height from the PNG's IHDR chunk, which follows the 8-byte signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n") && &bytes[12..16] == b"IHDR");
    let be =
        |at: usize| u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    (be(16), be(20))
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
    // Two panels side by side (cols = 2) under the title.
    assert_eq!(png_size(&bytes), (2 * PANEL_W, TITLE_H + PANEL_H));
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

/// `n` points on a circle of radius `r` about the origin, closed.
fn circle(n: usize, r: f64) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|i| std::f64::consts::TAU * i as f64 / n as f64)
        .map(|a| (r * a.cos(), r * a.sin()))
        .collect()
}

/// A panel with every decoration: a dense dashed circle at equal scale, a marker below it
/// (which widens y), shading and vertical lines partly outside the data (which must not).
fn decorated(label: &str) -> Panel {
    Panel {
        title: "(c) decorated".into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series: vec![line(label, 0, true, circle(2500, 1.0))],
        equal_aspect: true,
        shaded: vec![(1.2, 5.0), (-10.0, -9.0)],
        v_lines: vec![0.5, 50.0],
        markers: vec![Marker::new("waypoints", 3, vec![(0.0, -1.5), (-0.5, 0.5)])],
        ..Panel::default()
    }
}

/// Draws one panel into an RGB buffer of a panel's size.
fn draw_to_buffer(panel: &Panel) -> Vec<u8> {
    assert!(font_registered());
    let mut buf = vec![0u8; (PANEL_W * PANEL_H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (PANEL_W, PANEL_H)).into_drawing_area();
        root.fill(&WHITE).unwrap();
        draw_panel(panel, &root).unwrap();
        root.present().unwrap();
    }
    buf
}

fn pixel(buf: &[u8], x: i64, y: i64) -> (i64, i64, i64) {
    let (w, h) = (i64::from(PANEL_W), i64::from(PANEL_H));
    if !(0..w).contains(&x) || !(0..h).contains(&y) {
        return (255, 255, 255);
    }
    let i = 3 * (y * w + x) as usize;
    (buf[i].into(), buf[i + 1].into(), buf[i + 2].into())
}

/// Palette colour 0 (31, 119, 180) blended over white at least 30 %: more blue than red,
/// with green in between (which pure blue lacks).
fn ink0(p: (i64, i64, i64)) -> bool {
    let (g, b) = (p.1 - p.0, p.2 - p.0);
    b > 40 && g > b * 3 / 10 && g < b * 9 / 10
}

fn count(buf: &[u8], f: impl Fn(i64, i64, (i64, i64, i64)) -> bool) -> usize {
    let (w, h) = (i64::from(PANEL_W), i64::from(PANEL_H));
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| f(x, y, pixel(buf, x, y)))
        .count()
}

#[test]
fn plot_area_size_is_known_before_building() {
    assert!(font_registered());
    let mut buf = vec![0u8; (PANEL_W * PANEL_H * 3) as usize];
    let root = BitMapBackend::with_buffer(&mut buf, (PANEL_W, PANEL_H)).into_drawing_area();
    for title in ["(a) Case #1, 25 g", "", "qgjy"] {
        let chart = chart_builder(&root, title)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)
            .unwrap();
        let want = plot_area_px(root.dim_in_pixel(), caption_px(&root, title).unwrap());
        assert_eq!(
            chart.plotting_area().dim_in_pixel(),
            want,
            "title {title:?}"
        );
    }
}

/// The decorated panel drawn, its plotting area's height, and the circle's pixel extent
/// ((x0, x1), (y0, y1)).
fn decorated_circle() -> (Vec<u8>, u32, (i64, i64), (i64, i64)) {
    let buf = draw_to_buffer(&decorated(""));
    let mut scratch = vec![0u8; (PANEL_W * PANEL_H * 3) as usize];
    let root = BitMapBackend::with_buffer(&mut scratch, (PANEL_W, PANEL_H)).into_drawing_area();
    let (_, ph) = plot_area_px(
        root.dim_in_pixel(),
        caption_px(&root, "(c) decorated").unwrap(),
    );
    // Palette 0 is only the circle's.
    let ink: Vec<(i64, i64)> = (0..i64::from(PANEL_H))
        .flat_map(|y| (0..i64::from(PANEL_W)).map(move |x| (x, y)))
        .filter(|&(x, y)| ink0(pixel(&buf, x, y)))
        .collect();
    let span = |v: Vec<i64>| (*v.iter().min().unwrap(), *v.iter().max().unwrap());
    let xs = span(ink.iter().map(|p| p.0).collect());
    let ys = span(ink.iter().map(|p| p.1).collect());
    (buf, ph, xs, ys)
}

#[test]
fn equal_aspect_draws_a_circle_round() {
    let (_, ph, xs, ys) = decorated_circle();
    let (rx, ry) = ((xs.1 - xs.0) as f64 / 2.0, (ys.1 - ys.0) as f64 / 2.0);
    assert!((rx - ry).abs() <= 1.5, "radii {rx} x {ry}");
    // y spans the circle and the marker at -1.5 (2.5, padded 5 %); shading at x = 5 and
    // the v_line at x = 50 did not widen x (which would have shrunk the circle).
    let want = f64::from(ph - 1) / (2.5 * 1.1);
    assert!((ry - want).abs() <= 1.5, "radius {ry}, want {want}");
}

#[test]
fn dense_dashed_circle_keeps_its_pattern_on_screen() {
    let (buf, _, xs, ys) = decorated_circle();
    let r = (xs.1 - xs.0) as f64 / 2.0;
    let (cx, cy) = ((xs.0 + xs.1) as f64 / 2.0, (ys.0 + ys.1) as f64 / 2.0);
    // Walk the circle every 0.25 px of arc, looking for ink nearby.
    let steps = (std::f64::consts::TAU * r / 0.25) as usize;
    let mut runs: Vec<(bool, f64)> = Vec::new();
    for i in 0..steps {
        let a = std::f64::consts::TAU * i as f64 / steps as f64;
        let (x, y) = (
            (cx + r * a.cos()).round() as i64,
            (cy - r * a.sin()).round() as i64,
        );
        let on = (-1..=1).any(|dx| (-1..=1).any(|dy| ink0(pixel(&buf, x + dx, y + dy))));
        match runs.last_mut() {
            Some((state, len)) if *state == on => *len += 0.25,
            _ => runs.push((on, 0.25)),
        }
    }
    // The first and last runs are cut by where the walk starts.
    let inner = &runs[1..runs.len() - 1];
    let median = |state: bool| {
        let mut v: Vec<f64> = inner.iter().filter(|r| r.0 == state).map(|r| r.1).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let periods = std::f64::consts::TAU * r / (DASH_ON + DASH_OFF);
    let dashes = inner.iter().filter(|r| r.0).count() as f64;
    assert!(
        (dashes / periods - 1.0).abs() < 0.1,
        "{dashes} dashes, want {periods}"
    );
    // The 3 x 3 neighbourhood lengthens dashes and shortens gaps by 1-1.5 px a side;
    // their sum is the 13 px period regardless.
    let (d, g) = (median(true), median(false));
    assert!(
        (d + g - (DASH_ON + DASH_OFF)).abs() <= 1.0,
        "dash {d} + gap {g} px"
    );
    assert!((8.0..=12.0).contains(&d), "dash {d} px");
    assert!((1.5..=5.5).contains(&g), "gap {g} px");
}

#[test]
fn v_lines_shading_and_markers_are_drawn_inside_the_axes() {
    let (buf, ph, ..) = decorated_circle();
    // The v_line at x = 0.5 (not the one at 50): one blue column, almost full height.
    let blue = |x: i64| {
        let rows = 0..i64::from(PANEL_H);
        rows.filter(|&y| pixel(&buf, x, y) == (0, 0, 255)).count()
    };
    let cols: Vec<(i64, usize)> = (0..i64::from(PANEL_W))
        .map(|x| (x, blue(x)))
        .filter(|c| c.1 > 0)
        .collect();
    assert_eq!(cols.len(), 1, "{cols:?}");
    let (vx, n) = cols[0];
    assert!(n as f64 > 0.9 * f64::from(ph), "{n} of {ph} px");
    // The shaded window (x from 1.2) lies right of it, the one at x < -9 is not drawn:
    // BLACK.mix(0.10) over white is 229-230 grey; text edges add a few left of it.
    let grey = |right: bool| {
        count(&buf, |x, _, p| {
            (x > vx) == right && p.0 == p.1 && p.1 == p.2 && (228..=231).contains(&p.0)
        })
    };
    let (left, right) = (grey(false), grey(true));
    assert!(right > 20 * ph as usize, "{right} grey pixels");
    assert!(left * 20 < right, "{left} grey pixels left of x = 0.5");
    // Two markers and the legend's sample, rings in palette 3 (214, 39, 40).
    let red = count(&buf, |_, _, p| p.0 - p.1 > 60 && (p.1 - p.2).abs() < 20);
    assert!(red > 3 * 45, "{red} marker pixels");
}

#[test]
fn renders_all_new_features() {
    let mut log = decorated("desired");
    log.title = "(d) log axes ignore equal_aspect".into();
    log.log_x = true;
    log.log_y = true;
    log.series = vec![line(
        "counts",
        1,
        true,
        (1..2500)
            .map(|i| (f64::from(i), f64::from(i).sqrt()))
            .collect(),
    )];
    log.shaded = vec![(0.0, 10.0)];
    log.markers[0].points = vec![(100.0, 3.0), (-1.0, 5.0)];
    let mut fixed = decorated("desired");
    fixed.legend = Some(LegendCorner::LowerLeft);
    let fig = Figure {
        title: "All features".into(),
        cols: 3,
        panels: vec![decorated("desired"), log, fixed],
    };
    let path = temp_png("all-features");
    render_png(&fig, &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Three columns, one row.
    assert_eq!(png_size(&bytes), (3 * PANEL_W, TITLE_H + PANEL_H));
    assert!(bytes.len() > 15_000, "only {} bytes", bytes.len());
}
