//! steadyctl's errors: each names the argument, the value or the file, and the reason; the
//! daemon's and the plant's refusals carry their own reason.

use crate::tools::ToolError;
use steady_rig::{LaunchError, RigError};

#[derive(Debug, thiserror::Error)]
pub enum CtlError {
    #[error(transparent)]
    Prefix(#[from] steady_ipc::NameError),
    #[error(transparent)]
    Foxglove(#[from] steady_foxglove::FoxgloveError),
    #[error(transparent)]
    Remote(#[from] steady_remote::RemoteError),
    /// A ROS 2 bag refused (its namespace, named in the message).
    #[error(transparent)]
    Ros2(#[from] steady_ros2::Ros2Error),
    /// No answer, or iceoryx2 refused a port.
    #[error(transparent)]
    Ipc(#[from] steady_ipc::IpcError),
    /// The daemon's or the plant's answer to a request it did not carry out.
    #[error("refused: {0}")]
    Refused(String),
    #[error("set needs km=V, dm=V, eta=V, gamma=V or t_it=V")]
    NoGains,
    #[error("'{0}' is not key=value")]
    NotKeyValue(String),
    #[error("'{0}' is not a number")]
    NotANumber(String),
    #[error("unknown gain '{0}': use km, dm, eta, gamma, t_it")]
    UnknownGain(String),
    #[error("{0} is given twice")]
    GainTwice(String),
    #[error("learn {0}: use on, off, reset, save NAME or load NAME")]
    LearnUsage(String),
    #[error("payload {0}: use 'attach KG' or 'detach'")]
    PayloadUsage(String),
    #[error("the plant is hardware: payloads and pushes exist only in simulation")]
    HardwarePlant,
    #[error(
        "stats --reset and --hdr change the arm's host and are not served over --remote: run them there"
    )]
    RemoteStatsReadOnly,
    #[error(
        "foxglove --allow-commands is refused with --remote: commands over the network go through `steadyctl --remote ... <command>` with the operator's certificate, not through a second door on this machine's port"
    )]
    RemoteFoxgloveCommands,
    #[error("--ros2-caller names the callers of the ROS 2 node's services: it needs --ros2")]
    CallersNeedRos2,
    #[error("--hdr name is longer than 96 bytes")]
    HdrTooLong,
    #[error(
        "--hdr {0}: give a file name, not a path; steadyd writes it in its hdr_dir (the plant in its --hdr-dir)"
    )]
    HdrNotAName(String),
    #[error("--plant {0}: only 'sim' exists yet")]
    PlantKind(String),
    #[error("--clock {0}: use free or lockstep")]
    ClockKind(String),
    #[error(
        "{command} runs on this machine and takes no bridge: drop --remote {endpoint} (run it on the arm's host)"
    )]
    NotRemote {
        command: &'static str,
        endpoint: String,
    },
    #[error("a histogram: {0}")]
    Histogram(String),
    #[error("cannot install the signal handlers: {0}")]
    Signals(std::io::Error),
    #[error("cannot open the terminal: {0}")]
    Terminal(std::io::Error),
    #[error("the terminal: {0}")]
    TerminalIo(std::io::Error),
    #[error("the soak failed a check (see soak.json)")]
    SoakFailed,
    #[error(transparent)]
    Tool(#[from] ToolError),
    #[error(transparent)]
    Launch(#[from] LaunchError),
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error(transparent)]
    Record(#[from] steady_record::RecordError),
}
