//! steady-rig's errors: each names the value, the file or the process, and the reason.

use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use steady_cli::FileError;

/// Why the plant or the daemon could not be started, or how one ended.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("cannot find steadyctl's own executable: {0}")]
    OwnExecutable(std::io::Error),
    /// Binaries (with the package that builds each) not in `dir`, steadyctl's folder.
    #[error("{}", missing_line(.binaries, .dir))]
    Missing {
        binaries: Vec<(&'static str, &'static str)>,
        dir: PathBuf,
    },
    #[error(transparent)]
    File(#[from] FileError),
    #[error("cannot start {name} ({}): {source}", path.display())]
    Spawn {
        name: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("steady-plant exited at once ({0})")]
    PlantExitedAtOnce(ExitStatus),
    #[error(transparent)]
    Prefix(#[from] steady_ipc::NameError),
    /// iceoryx2 refused a port.
    #[error("{0}")]
    Ipc(String),
    #[error(
        "{name} is already running under prefix '{prefix}': nothing started; stop it first or \
         use another --prefix"
    )]
    AlreadyRunning { name: &'static str, prefix: String },
    #[error("{name} exited during start-up ({status}); stopped the other")]
    ExitedAtStart {
        name: &'static str,
        status: ExitStatus,
    },
    #[error("steadyd did not start controlling within {limit_s} s ({last}); stopped both")]
    NotConfirmed { limit_s: u64, last: String },
    #[error("steadyd exited ({0}); the plant's watchdog zeroes the arm; stopped the plant")]
    DaemonExited(ExitStatus),
    #[error(
        "steady-plant exited ({status}) after {restarts} restarts within {window_s} s, the most \
         up makes: gave up; stopped steadyd ({daemon})"
    )]
    PlantRestartsExhausted {
        status: ExitStatus,
        restarts: usize,
        window_s: u64,
        /// What steadyd said last (its mode and fault).
        daemon: String,
    },
}

/// `<names> not found next to steadyctl in <dir>: build <it> with <the command>`, the
/// command for the cargo profile `dir` is a folder of (or a release build to copy from).
fn missing_line(binaries: &[(&str, &str)], dir: &Path) -> String {
    let names: Vec<_> = binaries.iter().map(|(name, _)| *name).collect();
    let packages: String = binaries.iter().map(|(_, p)| format!(" -p {p}")).collect();
    let (it, from) = if binaries.len() == 1 {
        ("it", format!("target/release/{}", names[0]))
    } else {
        ("them", "target/release".to_string())
    };
    let build = match dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") => format!("`cargo build{packages}`"),
        Some("release") => format!("`cargo build --release{packages}`"),
        _ => format!("`cargo build --release{packages}` and copy {it} from {from}"),
    };
    format!(
        "{} not found next to steadyctl in {}: build {it} with {build}",
        names.join(" and "),
        dir.display()
    )
}

/// Why a run of the rig (the demo, the soak, the bench) could not start or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("{name} {value} is out of range: must be above 0 and at most a day")]
    Seconds { name: &'static str, value: f64 },
    #[error("--seconds {0} must be above 0")]
    SoakSeconds(f64),
    #[error("--kill-plant-every {0} must be 0 or more")]
    KillPlantEvery(f64),
    #[error("{name} {core} does not exist: this machine has {cores} cores")]
    NoSuchCore {
        name: &'static str,
        core: usize,
        cores: usize,
    },
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Prefix(#[from] steady_ipc::NameError),
    /// iceoryx2 refused a port, or a request went unanswered.
    #[error(transparent)]
    Ipc(#[from] steady_ipc::IpcError),
    #[error(transparent)]
    Launch(#[from] LaunchError),
    #[error(transparent)]
    Record(#[from] steady_record::RecordError),
    #[error(transparent)]
    Plot(#[from] steady_plot::PlotError),
    /// An HdrHistogram interval log steady-ipc could not write or read.
    #[error(transparent)]
    IntervalLog(#[from] steady_ipc::timing::IntervalLogError),
    #[error(transparent)]
    Pacer(#[from] steady_rt::PacerError),
    #[error("cannot install the signal handlers: {0}")]
    Signals(std::io::Error),
    #[error("cannot start the {what}: {source}")]
    Thread {
        what: String,
        source: std::io::Error,
    },
    #[error("{0} panicked")]
    Panicked(&'static str),
    #[error("refused: {0}")]
    Refused(String),
    #[error("plant refused: {0}")]
    PlantRefused(String),
    #[error("reset refused: {0}")]
    ResetRefused(String),
    #[error("{who} refused the stats request: {reason}")]
    StatsRefused { who: &'static str, reason: String },
    #[error("{what}: not reached within {limit_s} s")]
    NotReached { what: &'static str, limit_s: f64 },
    #[error("steadyd did not reach Holding within {0} s")]
    NotHolding(u64),
    /// A state the daemon did not reach in time, with the last status it showed.
    #[error("{what} ({last})")]
    Waited { what: &'static str, last: String },
    #[error("steadyd faulted during start-up: {0}")]
    FaultedAtStart(String),
    #[error("the daemon faulted {times} times ({faults})")]
    TooManyFaults { times: u32, faults: String },
    /// The demo's recording lacks what its summary reads.
    #[error("{0}")]
    Recording(String),
    #[error("the daemon reported faults: {0}")]
    Faults(String),
    #[error("{name} exited during the {run} ({status})")]
    ExitedDuring {
        name: &'static str,
        run: &'static str,
        status: ExitStatus,
    },
    #[error("stopped by a signal after {0:.0} s: daemon and plant stopped, no verdict")]
    Signalled(f64),
    #[error("cannot run cyclictest: {0}")]
    CyclictestRun(std::io::Error),
    #[error("{command} failed ({status}): {stderr}")]
    CyclictestFailed {
        command: String,
        status: ExitStatus,
        stderr: String,
    },
    #[error("{command}: {reason}")]
    CyclictestOutput {
        command: String,
        reason: &'static str,
    },
    /// A demo that failed after its recording started: where to read what happened.
    #[error("{source}; the session up to here is in {}", recording.display())]
    Session {
        source: Box<RigError>,
        recording: PathBuf,
    },
}
