//! steady-plot: PNG figures, a grid of line-plot panels drawn with plotters and an embedded
//! font. steady-lab draws the paper's figures with it, steadyctl its recordings and bench.

mod axis;
mod dash;
mod figure;
mod layout;
mod legend;
mod render;
mod thin;

pub use figure::{Figure, LegendCorner, Marker, Panel, Series};
pub use render::{PlotError, render_png};
pub use thin::{Envelope, decimate};
