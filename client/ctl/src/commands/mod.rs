//! The subcommands, one module per kind.

pub mod recording;
