//! Why steady-plant could not start or stopped with an error: each names the argument or
//! the value and the reason. (A refused request is not one: see `backend::RequestError`.)

use crate::backend::BackendError;
use crate::hw::backend::HwStartError;
use crate::hw::board::BoardError;
use crate::hw::calibration::CalibrationError;

#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Prefix(#[from] steady_ipc::NameError),
    #[error(transparent)]
    Files(#[from] steady_ipc::files::FilesError),
    #[error(transparent)]
    Right(#[from] steady_rt::RightRefused),
    #[error("--core {0} does not exist on this machine")]
    NoSuchCore(usize),
    #[error(transparent)]
    StaleTimeout(#[from] steady_rt::profile::StaleTimeoutError),
    #[error("--cpu-dma-latency-us {value} is out of range: 0 to {max}")]
    DmaLatency { value: u32, max: u32 },
    /// The simulated arm's parameters, payload or start.
    #[error(transparent)]
    Model(#[from] steady_model::ModelError),
    /// A start payload beyond what ATTACH_PAYLOAD may ask (SimLimits).
    #[error("--payload: {0}")]
    Payload(crate::backend::RequestError),
    #[error("--q0 is outside the joint range: {0}")]
    InitialPose(steady_model::JointLimitViolation),
    #[error("substeps = {0} is out of range: must be 1 to 64")]
    Substeps(u32),
    #[error("--board {board}: expected {expected}")]
    BoardName {
        board: String,
        expected: &'static str,
    },
    #[error(transparent)]
    Calibration(#[from] CalibrationError),
    #[error(transparent)]
    Board(#[from] BoardError),
    #[error(transparent)]
    HwStart(#[from] HwStartError),
    /// Another plant runs under the prefix.
    #[error(transparent)]
    Instance(#[from] steady_ipc::services::InstanceError),
    #[error("cannot install the signal handlers: {0}")]
    Signals(std::io::Error),
    /// iceoryx2 refused a node, a service or a port, or a send, a receive or a wake-up
    /// failed.
    #[error(transparent)]
    Ipc(#[from] steady_ipc::IpcError),
    #[error(transparent)]
    Publisher(#[from] steady_ipc::services::PublisherError),
    /// A value out of range: the loop's period.
    #[error(transparent)]
    Invalid(#[from] steady_model::validate::InvalidValue),
    #[error(transparent)]
    Pacer(#[from] steady_rt::PacerError),
    #[error("period_ns = {0} must be above 0")]
    Period(i64),
    #[error("the plant's own PlantInfo is refused: {0}")]
    PlantInfo(#[from] steady_ipc::PlantInfoError),
    /// The backend ended the loop (its outputs are at zero).
    #[error(transparent)]
    Backend(#[from] BackendError),
    #[error(
        "{board} has no board watchdog ({why}): refused, since only this process would stop the torque; pass --without-board-watchdog to run on the plant's watchdog alone"
    )]
    NoBoardWatchdog { board: String, why: String },
    #[error(
        "--watchdog-ms {ms} is too long for the hardware: at most {max_ms} ms, past which a dead daemon's last torque drives the arm on"
    )]
    HwWatchdog { ms: f64, max_ms: f64 },
    #[error("cannot start the stats thread: {0}")]
    StatsThread(std::io::Error),
    #[error("the stats thread panicked")]
    StatsPanicked,
}
