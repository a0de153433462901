//! steadyctl's command line: the global options and every subcommand's arguments, as clap
//! parses them.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use steady_rig::bench;

#[derive(Parser)]
#[command(
    name = "steadyctl",
    version,
    about = "Talk to steadyd and the simulated plant"
)]
pub struct Cli {
    #[arg(long, global = true, default_value = steady_ipc::DEFAULT_PREFIX)]
    pub prefix: String,
    /// Print one JSON object.
    #[arg(long, global = true)]
    pub json: bool,
    /// How long to wait for an answer, ms.
    #[arg(long, global = true, default_value_t = 2000)]
    pub timeout_ms: u64,
    /// Talk to a remote bridge (`steadyctl remote serve`) instead of the local daemon:
    /// tcp/HOST:PORT (loopback, read-only) or tls/HOST:PORT (mutual TLS, --tls-dir).
    #[arg(long, global = true)]
    pub remote: Option<String>,
    /// The arm's name in the bridge's keys (steady/ARM/...).
    #[arg(long, global = true, default_value = "arm")]
    pub arm: String,
    /// ca.pem, cert.pem, key.pem (and for a client, name: its certificate's name).
    #[arg(long, global = true)]
    pub tls_dir: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum Trajectory {
    ConcaveSquare,
}

#[derive(Subcommand)]
pub enum Cmd {
    /// Mode, pHRI, set-point, position, learned force, faults, timing.
    Status,
    /// pHRI on (move the tool by hand) or off (hold where it is).
    Phri { state: OnOff },
    /// Hold the current pose.
    Hold,
    /// Clear a latched fault: the daemon re-anchors at the measured pose and holds there.
    Reset,
    /// Move the set-point, smoothly over --over seconds.
    Setpoint {
        #[arg(value_parser = steady_cli::parse_vector::<[f64; 3]>, allow_hyphen_values = true)]
        x: [f64; 3],
        #[arg(long, default_value_t = 1.0)]
        over: f64,
    },
    /// Track a trajectory.
    Track {
        trajectory: Trajectory,
        #[arg(long, default_value_t = 0.02)]
        radius: f64,
        #[arg(long, default_value_t = std::f64::consts::TAU)]
        period: f64,
    },
    /// Learning on|off|reset, or save/load the learned term of a tool.
    Learn {
        action: String,
        name: Option<String>,
    },
    /// Change gains: km=V dm=V eta=V gamma=V t_it=V.
    Set { assignments: Vec<String> },
    /// Simulation: attach KG (total payload) or detach.
    Payload {
        action: String,
        #[arg(allow_hyphen_values = true)]
        kg: Option<f64>,
    },
    /// Simulation: push the tool with a force (N) for --for seconds.
    Push {
        #[arg(value_parser = steady_cli::parse_vector::<[f64; 3]>, allow_hyphen_values = true)]
        force: [f64; 3],
        #[arg(long = "for", default_value_t = 1.0)]
        for_s: f64,
    },
    /// A live terminal view; keys p (pHRI on/off), h (hold), q (quit).
    Watch {
        /// Print one frame as text and exit (for scripts and tests).
        #[arg(long)]
        once: bool,
    },
    /// The daemon's (or the plant's) timing histograms: p50 to p99.99, max and counts.
    Stats {
        /// The plant loop's figures instead of the daemon's.
        #[arg(long)]
        plant: bool,
        /// Clear the histograms after reading them.
        #[arg(long)]
        reset: bool,
        /// Have the daemon (or the plant) write them in HdrHistogram's interval-log format
        /// to a new file NAME in its hdr_dir (steadyd.toml; the plant's --hdr-dir).
        #[arg(long)]
        hdr: Option<PathBuf>,
    },
    /// Launch the simulated plant and steadyd, pinned, and supervise them: a crashed plant
    /// is replaced (steadyd stays up, faulted, until `reset`); refused on a running prefix.
    Up(UpArgs),
    /// Timing: steadyd and the plant pinned for --seconds, against the OS limit (a bare
    /// clock_nanosleep loop on the daemon's core and priority) before and after.
    Bench(BenchArgs),
    /// Times requests from send to answer against the running daemon (or --remote
    /// bridge): a status, and with --hold a hold (taken by the loop's next cycle).
    RoundTrip {
        #[arg(long, default_value_t = 1000)]
        count: u32,
        /// The pause between requests, ms.
        #[arg(long, default_value_t = 5.0)]
        every_ms: f64,
        /// Also time HOLD (it changes the arm's mode to holding).
        #[arg(long)]
        hold: bool,
    },
    /// Reliability: daemon and plant free-running under random commands, payloads, pushes
    /// and injected plant crashes; checks faults, RSS, RT allocations and NaN (exit 1 if not).
    Soak(SoakArgs),
    /// Record every cycle of the daemon's telemetry to MCAP (for Foxglove, or with --ros2
    /// a ROS 2 bag), until Ctrl-C, --for seconds, or the daemon stops.
    Record {
        file: PathBuf,
        /// Overwrite FILE if it exists (without it, an existing file is refused).
        #[arg(long)]
        force: bool,
        #[arg(long = "for")]
        for_s: Option<f64>,
        /// How long to wait for the daemon's first cycle, s.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
        /// A ROS 2 bag instead (MCAP of profile ros2, the bridge's topics and CDR
        /// messages) for `ros2 bag info` and `ros2 bag play` (docs/ros2.md).
        #[arg(long)]
        ros2: bool,
        /// The namespace of the bag's topics (beside /tf, /diagnostics and
        /// /robot_description).
        #[arg(long, default_value = steady_ros2::topics::DEFAULT_NAMESPACE, requires = "ros2")]
        namespace: String,
    },
    /// steady beyond this machine over Zenoh: `remote serve` runs the bridge beside steadyd.
    #[command(subcommand)]
    Remote(RemoteCmd),
    /// Serve the running daemon live to the Foxglove app (WebSocket, foxglove.sdk.v1 or
    /// foxglove.websocket.v1): the recording's channels and the arm in 3D. On loopback only
    /// users the IPC root admits may connect. Read-only unless --allow-commands. With
    /// --remote, a bridge's relayed telemetry, read-only, to this user only on loopback.
    Foxglove {
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// The address to listen on: 127.0.0.1 keeps it to this machine and its admitted
        /// users; another address serves read-only to whoever reaches it.
        #[arg(long, default_value = "127.0.0.1")]
        bind: String,
        /// Expose pHRI, hold, set-point and gains as Foxglove services (each validated by
        /// the daemon, as steadyctl's commands are); refused with --remote.
        #[arg(long)]
        allow_commands: bool,
        /// How long to wait for the daemon's (or the bridge's) telemetry, s.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
    },
    /// A recording as CSV: one file per channel in --csv DIR.
    Export {
        file: PathBuf,
        #[arg(long)]
        csv: PathBuf,
    },
    /// A recording as PNGs in --out DIR: position against set-point, learning, torques,
    /// timing.
    Plot {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// The scripted session of the paper's use, with a summary and a run folder.
    Demo {
        #[arg(long, default_value = "runs/demo")]
        out: PathBuf,
    },
}

#[derive(Args)]
pub struct UpArgs {
    #[arg(long, default_value = "sim")]
    pub plant: String,
    #[arg(long, default_value = "free")]
    pub clock: String,
    #[arg(long, default_value_t = 1)]
    pub daemon_core: usize,
    #[arg(long, default_value_t = 0)]
    pub plant_core: usize,
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Plant restarts allowed within 60 s; the next crash ends the session (0: none).
    #[arg(long, default_value_t = 3)]
    pub max_plant_restarts: usize,
}

#[derive(Args)]
pub struct BenchArgs {
    #[arg(long, default_value_t = 30.0)]
    pub seconds: f64,
    /// Each baseline run (bare loop without and with PM QoS, cyclictest), before and
    /// after (default: a sixth of --seconds).
    #[arg(long)]
    pub bare_seconds: Option<f64>,
    /// What starts the daemon's cycles: the plant's sample (event, steadyd's default)
    /// or a timer phase-locked to it, to compare the two.
    #[arg(long, value_enum, default_value_t = bench::SyncArg::Event)]
    pub sync: bench::SyncArg,
    #[arg(long, value_enum, default_value_t = bench::load::LoadKind::None)]
    pub load: bench::load::LoadKind,
    /// Write HdrHistogram logs, percentiles.csv, PNG plots and bench.json here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    pub daemon_core: usize,
    #[arg(long, default_value_t = 0)]
    pub plant_core: usize,
    /// SCHED_FIFO priority of the daemon's RT thread, the plant's loop and the bare loop.
    #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: i32,
}

#[derive(Args)]
pub struct SoakArgs {
    #[arg(long, default_value_t = 1800.0)]
    pub seconds: f64,
    #[arg(long, default_value = "runs/soak")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Kill the plant and start a new one this often, s (0: never).
    #[arg(long, default_value_t = 300.0)]
    pub kill_plant_every: f64,
}

#[derive(Subcommand)]
pub enum RemoteCmd {
    /// Publish the telemetry and answer status (and with --allow-commands, commands) over
    /// Zenoh, until Ctrl-C. Beyond loopback only with mutual TLS (a tls/ endpoint and
    /// --tls-dir); commands only with mutual TLS and an access-control file.
    Serve {
        #[arg(long, default_value = "tcp/127.0.0.1:7447")]
        listen: String,
        /// Zenoh's access_control block (JSON5): which certificate names may do what.
        #[arg(long)]
        acl: Option<PathBuf>,
        #[arg(long)]
        allow_commands: bool,
        /// Every cycle, not the 100 Hz telemetry.
        #[arg(long)]
        every_cycle: bool,
        /// How long to wait for the daemon's telemetry, s.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
        /// Also a ROS 2 node over rmw_zenoh: /<namespace>/joint_states
        /// (sensor_msgs/msg/JointState) for `ros2 topic echo` (docs/ros2.md).
        #[arg(long)]
        ros2: bool,
        #[command(flatten)]
        node: RosNodeArgs,
        /// With --ros2 and --allow-commands: this certificate name's commands as ROS 2
        /// services under <namespace>/<NAME>/ (phri, learning, hold, reset_fault,
        /// reset_learning) and a set_point_goal topic; repeat for each name.
        #[arg(long, value_name = "NAME")]
        ros2_caller: Vec<String>,
    },
    /// A subscriber of a bridge (--remote): for --for seconds, the relayed cycles it got
    /// (gaps, order), their latency from the cycle's sample (same host clock), and the
    /// bytes per second of every key; with --stall it subscribes and never reads.
    Probe {
        #[arg(long = "for", default_value_t = 10.0)]
        for_s: f64,
        #[arg(long)]
        stall: bool,
        /// The ROS 2 node's joint_states instead (`remote serve --ros2`): its samples,
        /// the sequence numbers missing, the latency from their source time.
        #[arg(long)]
        ros2: bool,
        #[command(flatten)]
        node: RosNodeArgs,
    },
}

/// Where the ROS 2 node is, for the bridge that is one and the probe that listens to it.
#[derive(Args)]
pub struct RosNodeArgs {
    /// ROS_DOMAIN_ID of the ROS 2 node.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=232))]
    pub ros_domain: u32,
    /// The ROS 2 node's namespace.
    #[arg(long, default_value = steady_ros2::topics::DEFAULT_NAMESPACE)]
    pub namespace: String,
}
