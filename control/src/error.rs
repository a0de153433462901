use steady_model::ModelError;
use steady_model::validate::InvalidValue;
use thiserror::Error;

/// Why a gain, rate, period or target was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("{0}")]
    Workspace(String),
}
