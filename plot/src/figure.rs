//! What a figure is: a title over a grid of panels, each with line series on linear or
//! logarithmic axes; and the constructors the figures are written with.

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
            log_x: false,
            log_y: false,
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
