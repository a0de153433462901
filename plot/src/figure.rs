//! What a figure is: a title over a grid of panels, each with line series on linear or
//! logarithmic axes; and the constructors the figures are written with.
//!
//! Besides its series a [`Panel`] may carry:
//! - `markers`: points drawn as hollow circles (events, waypoints), with a legend entry
//!   when labelled; they count in the axis range like series points;
//! - `shaded`: x intervals drawn as light grey bands over the whole y range, behind the
//!   lines (e.g. the window a metric is taken over);
//! - `v_lines`: thin blue vertical lines at these x (e.g. a switch-on time);
//! - `equal_aspect`: one data unit spans as many pixels on x as on y (x-y paths), by
//!   widening one axis about the data's centre; ignored when an axis is logarithmic;
//! - `legend`: the legend's place; `None` picks the corner covering the fewest data.
//!
//! Shaded intervals and vertical lines are clipped to the axis range and never widen it.
//! Dashed series keep an even dash pattern (8 px on, 5 px off) along the whole curve,
//! however densely it is sampled.

/// One line on a panel. Points are (x, y); non-finite points are skipped.
#[derive(Debug, Clone)]
pub struct Series {
    /// Shown in the legend; empty = no legend entry.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Index into a fixed palette of 10 colours (wraps around).
    pub color: usize,
    /// Dashed line, e.g. for references / desired values.
    pub dashed: bool,
}

/// Points drawn as hollow circles, not joined. Non-finite points are skipped.
#[derive(Debug, Clone, Default)]
pub struct Marker {
    /// Shown in the legend; empty = no legend entry.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Index into the series' palette.
    pub color: usize,
}

/// Where a panel's legend goes. `MiddleRight` is the fallback when data fills every corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendCorner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
    MiddleRight,
}

#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// E.g. "(a) Case #1, 25 g".
    pub title: String,
    /// Axis labels with units, e.g. "t [s]".
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic axes (decades); values <= 0 are skipped on a log axis.
    pub log_x: bool,
    pub log_y: bool,
    /// Same pixels per data unit on both axes (linear axes only).
    pub equal_aspect: bool,
    /// The legend's place; `None` = the corner that hides the fewest data.
    pub legend: Option<LegendCorner>,
    /// X intervals (from, to) shaded light grey over the whole y range.
    pub shaded: Vec<(f64, f64)>,
    /// Vertical lines at these x.
    pub v_lines: Vec<f64>,
    pub markers: Vec<Marker>,
}

#[derive(Debug, Clone)]
pub struct Figure {
    /// Drawn at the top of the whole image.
    pub title: String,
    /// Panels are laid out row-major in this many columns (clamped to 1..=panels).
    pub cols: usize,
    pub panels: Vec<Panel>,
}

impl Series {
    /// A solid line.
    pub fn new(label: impl Into<String>, color: usize, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            dashed: false,
        }
    }

    /// The same line dashed: a reference, a desired value, a baseline.
    pub fn dashed(self) -> Self {
        Self {
            dashed: true,
            ..self
        }
    }
}

impl Marker {
    pub fn new(label: impl Into<String>, color: usize, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            color,
        }
    }
}

impl Panel {
    /// A panel with linear axes.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            ..Self::default()
        }
    }

    /// The same panel with both axes logarithmic.
    pub fn log_log(self) -> Self {
        Self {
            log_x: true,
            log_y: true,
            ..self
        }
    }
}
