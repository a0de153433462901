//! steadyd's errors: each names the value, the setting and the reason.

use steady_control::ControlError;
use steady_control::cycle::CycleError;
use steady_model::validate::InvalidValue;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{path}: {reason}")]
    Parse { path: String, reason: String },
    /// A value of a table, named with it.
    #[error("[{table}] {source}")]
    Value {
        table: &'static str,
        source: InvalidValue,
    },
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("[timing] {0}")]
    Profile(#[from] steady_rt::profile::UnknownProfile),
    #[error("[timing] {0}")]
    StaleTimeout(#[from] steady_rt::profile::StaleTimeoutError),
    #[error("[timing] sync = '{0}' is not known: event or phase")]
    Sync(String),
    #[error("startup_velocity = '{0}' is not known: scaled (the paper's (12)) or interpolated")]
    StartupVelocity(String),
    #[error("[timing] phase_offset_us = {value} is out of range: 0 to one period ({period_us} us)")]
    PhaseOffset { value: f64, period_us: f64 },
    #[error("[timing] cpu_dma_latency_us = {value} is out of range: 0 to {max}")]
    DmaLatency { value: u32, max: u32 },
    #[error("period_us = {0} is out of range: 100 to 100000")]
    Period(u32),
    #[error("telemetry_every = 0 must be at least 1")]
    TelemetryEvery,
    #[error("set_point_m: {0}")]
    SetPoint(ControlError),
    /// Values that each pass but together would fault the arm (cycle::combination).
    #[error("{key}: {reason}")]
    Unsafe {
        key: &'static str,
        reason: steady_control::cycle::Unsafe,
    },
    #[error(
        "[calibration] is no longer read: the calibration is the plant's own (steady-plant publishes it, steadyd adopts it); remove the table, or pin the arm's with [plant] calibration_id"
    )]
    CalibrationMoved,
    #[error("[plant] calibration_id = '{0}' is not a 64-bit hexadecimal fingerprint")]
    CalibrationId(String),
    #[error(
        "[learning] bound_n = {bound_n} N is above [safety] learned_force_max_n = {max_n} N: Git would learn a force the safety monitor faults on; at most {max_n}"
    )]
    LearningBound { bound_n: f64, max_n: f64 },
}

impl ConfigError {
    pub fn value(table: &'static str) -> impl Fn(InvalidValue) -> Self {
        move |source| Self::Value { table, source }
    }

    pub fn unsafe_at(key: &'static str) -> impl Fn(steady_control::cycle::Unsafe) -> Self {
        move |reason| Self::Unsafe { key, reason }
    }
}

/// Why steadyd could not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Cycle(#[from] CycleError),
    #[error("core {0} does not exist on this machine")]
    NoSuchCore(usize),
    #[error("--no-pacing needs --clock lockstep: a free-running loop must keep its period")]
    NoPacingWhileFree,
    #[error("{0}")]
    Prefix(#[from] steady_ipc::NameError),
    /// Another steadyd on the prefix.
    #[error(transparent)]
    Instance(#[from] steady_ipc::services::InstanceError),
    /// iceoryx2 refused a node, a service or a port, or a send, a receive or a wake-up
    /// failed.
    #[error(transparent)]
    Ipc(#[from] steady_ipc::IpcError),
    #[error(transparent)]
    Publisher(#[from] steady_ipc::services::PublisherError),
    /// The client services' process could not start.
    #[error(transparent)]
    Gate(#[from] steady_ipc::gate::GateError),
    #[error("steadyd (pid {0}) ended before its client services started")]
    ParentGone(i32),
    #[error(transparent)]
    Pacer(#[from] steady_rt::PacerError),
    #[error(transparent)]
    File(#[from] steady_cli::FileError),
    #[error(transparent)]
    Files(#[from] steady_ipc::files::FilesError),
    #[error(transparent)]
    Priority(#[from] steady_rt::PriorityError),
    #[error(transparent)]
    Right(#[from] steady_rt::RightRefused),
    #[error("cannot install the signal handlers: {0}")]
    Signals(std::io::Error),
    #[error("cannot start the {thread} thread: {reason}")]
    Thread {
        thread: &'static str,
        reason: String,
    },
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
    #[error("view_root: {0}")]
    View(steady_ipc::access::AccessError),
    #[error("the service thread ended before it was ready")]
    ServiceNotReady,
}
