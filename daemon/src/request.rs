//! A client's request read as the cycle's command, on the service thread (which may
//! allocate for its messages): decoded by the one protocol definition, set-points and
//! squares checked against the arm's reach. Ranges against `[limits]` and everything that
//! depends on the mode are the cycle's to check.

use nalgebra::Vector3;
use steady_control::cycle::Command;
use steady_control::{ConcaveSquare, Reference};
use steady_ipc::{DaemonRequest, DecodeError, result_code};
use steady_model::PhantomModel;

/// Why a request was refused before reaching the cycle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{reason}")]
pub struct Refused {
    /// `steady_ipc::result_code::*`.
    pub code: u32,
    pub reason: String,
}

impl Refused {
    /// `link::PENDING` commands wait for the loop already.
    pub fn busy() -> Self {
        Self {
            code: result_code::BUSY,
            reason: format!(
                "the daemon is busy: {} commands pending; nothing done",
                crate::link::PENDING
            ),
        }
    }

    /// The loop ended before it took the command.
    pub fn not_taken() -> Self {
        Self {
            code: result_code::NOT_TAKEN,
            reason: "the control loop ended before taking the command: not applied".into(),
        }
    }
}

impl From<DecodeError> for Refused {
    fn from(e: DecodeError) -> Self {
        let code = match e {
            DecodeError::Protocol { .. } => result_code::PROTOCOL,
            _ => result_code::MALFORMED,
        };
        Self {
            code,
            reason: e.to_string(),
        }
    }
}

fn workspace(reason: impl std::fmt::Display) -> Refused {
    Refused {
        code: result_code::WORKSPACE,
        reason: reason.to_string(),
    }
}

/// Points of the square checked for reach: its corners and edges' midpoints.
const SQUARE_CHECKS: usize = 16;

/// The command a request carries, once its set-point or square is in the arm's reach.
pub fn command(r: &DaemonRequest, model: &PhantomModel) -> Result<Command, Refused> {
    let command = r.decode()?;
    let reach = |x: &Vector3<f64>| {
        steady_control::workspace::check_set_point(model, x)
            .map(|_| ())
            .map_err(workspace)
    };
    match command {
        Command::SetPoint { target_m, .. } => reach(&target_m)?,
        Command::Track { radius_m, period_s } => {
            let square =
                ConcaveSquare::new(radius_m, period_s, Vector3::zeros()).map_err(|e| Refused {
                    code: result_code::OUT_OF_RANGE,
                    reason: e.to_string(),
                })?;
            for k in 0..SQUARE_CHECKS {
                reach(
                    &square
                        .sample(period_s * k as f64 / SQUARE_CHECKS as f64)
                        .x_m,
                )?;
            }
        }
        _ => {}
    }
    Ok(command)
}
