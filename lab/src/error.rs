use thiserror::Error;

#[derive(Debug, Error)]
pub enum LabError {
    #[error(transparent)]
    Control(#[from] steady_control::ControlError),
    #[error(transparent)]
    Cycle(#[from] steady_control::cycle::CycleError),
    #[error(transparent)]
    Model(#[from] steady_model::ModelError),
    #[error(transparent)]
    Invalid(#[from] steady_model::validate::InvalidValue),
    #[error("{0}")]
    Workspace(String),
    #[error("{0}")]
    Unsupported(&'static str),
    #[error("{flag} does not apply to --velocity {velocity}")]
    FlagDoesNotApply {
        flag: &'static str,
        velocity: &'static str,
    },
    #[error("the plant diverged: {0}")]
    Diverged(#[from] steady_model::IntegrationError),
    #[error("cannot write {path}: {reason}")]
    Io { path: String, reason: String },
    #[error(transparent)]
    Plot(#[from] steady_plot::PlotError),
}

impl LabError {
    pub fn io(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Self::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        }
    }
}
