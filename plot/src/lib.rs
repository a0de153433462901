//! steady-plot: PNG figures, a grid of line-plot panels drawn with plotters and an embedded
//! font. steady-lab draws the paper's figures with it, steadyctl its recordings and bench.

mod axis;
mod figure;
mod render;
mod thin;

pub use figure::{Figure, Panel, Series};
pub use render::{PlotError, render_png};
pub use thin::{Envelope, decimate};
