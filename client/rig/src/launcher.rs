//! The plant and the daemon as supervised child processes (`steadyctl up`, the demo, the
//! soak, the bench). It runs the steadyd and steady-plant that sit next to steadyctl's own
//! executable, where `cargo build` leaves them (target/<profile>), and builds nothing.

use crate::LaunchError;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;
use steady_cli::FileError;

/// The binaries the launcher runs, with the package that builds each.
const BINARIES: [(&str, &str); 2] = [
    ("steadyd", "steady-daemon"),
    ("steady-plant", "steady-plant"),
];

/// The folder of steadyctl's own executable.
fn own_dir() -> Result<PathBuf, LaunchError> {
    let exe = std::env::current_exe().map_err(LaunchError::OwnExecutable)?;
    Ok(exe.parent().unwrap_or(Path::new(".")).to_path_buf())
}

/// The binaries of `wanted` that are not in `dir`, named in the error, if any.
fn find(dir: &Path, wanted: &[(&'static str, &'static str)]) -> Result<(), LaunchError> {
    let missing: Vec<_> = wanted
        .iter()
        .copied()
        .filter(|(name, _)| !dir.join(name).is_file())
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    Err(LaunchError::Missing {
        binaries: missing,
        dir: dir.to_path_buf(),
    })
}

/// steadyd and steady-plant are both there: checked before a run starts anything.
pub fn check_binaries() -> Result<(), LaunchError> {
    find(&own_dir()?, &BINARIES)
}

/// `name` (steadyd or steady-plant) next to steadyctl's own executable.
fn binary(name: &str) -> Result<PathBuf, LaunchError> {
    let dir = own_dir()?;
    let wanted: Vec<_> = BINARIES.into_iter().filter(|(n, _)| *n == name).collect();
    find(&dir, &wanted)?;
    Ok(dir.join(name))
}

/// The simulated plant's SCHED_FIFO priority when the launch names none: steadyd's default.
pub const PLANT_PRIORITY: i32 = 80;

/// `dir`, created if need be, as an absolute path: the children are handed paths in it.
pub fn run_folder(dir: &Path) -> Result<PathBuf, FileError> {
    std::fs::create_dir_all(dir).map_err(|e| FileError::new("create", dir, e))?;
    dir.canonicalize()
        .map_err(|e| FileError::new("resolve", dir, e))
}

/// Writes `dir/steadyd.toml` for the tools that run steadyd (demo, soak, bench): production
/// defaults in every respect, the black box in `dir/blackbox`.
fn write_tool_config(dir: &Path) -> Result<PathBuf, LaunchError> {
    let path = dir.join("steadyd.toml");
    // A JSON string is a valid TOML basic string (the same escapes).
    let blackbox = serde_json::Value::from(dir.join("blackbox").display().to_string());
    let text = format!("blackbox_dir = {blackbox}\n");
    std::fs::write(&path, text).map_err(|e| FileError::new("write", &path, e))?;
    Ok(path)
}

#[derive(Clone)]
pub struct Launch {
    pub prefix: String,
    pub clock: String,
    pub daemon_core: Option<usize>,
    pub plant_core: Option<usize>,
    pub config: Option<PathBuf>,
    /// SCHED_FIFO priority for both loops (when None: the daemon's config decides, and the
    /// plant runs at PLANT_PRIORITY).
    pub priority: Option<i32>,
    pub quiet: bool,
    /// Write each child's stderr to `<dir>/<name>.log` (overrides `quiet`).
    pub log_dir: Option<PathBuf>,
    /// Passed to steady-plant after the launcher's own.
    pub plant_args: Vec<String>,
    /// Each child in a process group of its own, so a Ctrl-C at the terminal reaches the
    /// launcher alone and it stops them in order (the daemon first, while the plant still
    /// listens) rather than both at once, and a plant ended by the signal is not taken for
    /// a crash (`steadyctl up`).
    pub own_process_groups: bool,
    /// Where both write the histogram logs `stats --hdr NAME` asks for (their --hdr-dir);
    /// None: their defaults.
    pub hdr_dir: Option<PathBuf>,
}

pub struct Children {
    pub plant: Child,
    pub daemon: Child,
}

impl Launch {
    /// The pair a tool (the demo, the soak, the bench) runs under a prefix of its own:
    /// pinned, on the free clock, quiet, with production's config written into `dir`.
    pub fn for_tool(
        prefix: String,
        dir: &Path,
        daemon_core: usize,
        plant_core: usize,
    ) -> Result<Self, LaunchError> {
        Ok(Self {
            prefix,
            clock: "free".into(),
            daemon_core: Some(daemon_core),
            plant_core: Some(plant_core),
            config: Some(write_tool_config(dir)?),
            priority: None,
            quiet: true,
            log_dir: None,
            plant_args: Vec::new(),
            own_process_groups: false,
            hdr_dir: None,
        })
    }

    /// Each child's stderr in `dir/<name>.log`, this run's alone (a restarted child
    /// appends to its predecessor's).
    pub fn logging_to(self, dir: &Path) -> Self {
        for name in ["steadyd.log", "steady-plant.log"] {
            let _ = std::fs::remove_file(dir.join(name));
        }
        Self {
            log_dir: Some(dir.to_path_buf()),
            ..self
        }
    }

    fn spawn(&self, name: &'static str, args: &[String]) -> Result<Child, LaunchError> {
        let path = binary(name)?;
        let mut cmd = Command::new(&path);
        cmd.args(args).stdin(Stdio::null()).stdout(Stdio::null());
        if self.own_process_groups {
            cmd.process_group(0);
        }
        if let Some(dir) = &self.log_dir {
            let path = dir.join(format!("{name}.log"));
            // Appended: a restarted child keeps its predecessor's log.
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(|e| FileError::new("create", &path, e))?;
            cmd.stderr(file);
        } else if self.quiet {
            cmd.stderr(Stdio::null());
        }
        cmd.spawn()
            .map_err(|source| LaunchError::Spawn { name, path, source })
    }

    /// Both, the plant first; neither if a binary is missing.
    pub fn start(&self) -> Result<Children, LaunchError> {
        check_binaries()?;
        let mut plant = self.start_plant()?;
        match self.start_daemon() {
            Ok(daemon) => Ok(Children { plant, daemon }),
            Err(e) => {
                stop_child(&mut plant);
                Err(e)
            }
        }
    }

    /// The plant alone, checked to be still running 200 ms later.
    pub fn start_plant(&self) -> Result<Child, LaunchError> {
        let mut plant = self.spawn_plant()?;
        std::thread::sleep(Duration::from_millis(200));
        if let Ok(Some(status)) = plant.try_wait() {
            return Err(LaunchError::PlantExitedAtOnce(status));
        }
        Ok(plant)
    }

    /// A plant with `extra` after the launch's plant arguments (`resume_args`), not waited
    /// for: it replaces one that is gone.
    pub fn spawn_plant_with(&self, extra: Vec<String>) -> Result<Child, LaunchError> {
        let mut plant_args = self.plant_args.clone();
        plant_args.extend(extra);
        Launch {
            plant_args,
            ..self.clone()
        }
        .spawn_plant()
    }

    /// The plant alone, not waited for (a restart where every millisecond counts).
    pub fn spawn_plant(&self) -> Result<Child, LaunchError> {
        let mut plant_args = vec![
            "sim".into(),
            "--prefix".into(),
            self.prefix.clone(),
            "--clock".into(),
            self.clock.clone(),
        ];
        if let Some(core) = self.plant_core {
            plant_args.extend(["--core".into(), core.to_string()]);
        }
        // The plant loop is the other half of the control loop: as real-time as the
        // daemon's unless told otherwise.
        let priority = self.priority.unwrap_or(PLANT_PRIORITY);
        plant_args.extend(["--priority".into(), priority.to_string()]);
        if let Some(dir) = &self.hdr_dir {
            plant_args.extend(["--hdr-dir".into(), dir.display().to_string()]);
        }
        plant_args.extend(self.plant_args.iter().cloned());
        self.spawn("steady-plant", &plant_args)
    }

    pub fn start_daemon(&self) -> Result<Child, LaunchError> {
        let mut daemon_args = vec![
            "--prefix".into(),
            self.prefix.clone(),
            "--clock".into(),
            self.clock.clone(),
        ];
        if let Some(core) = self.daemon_core {
            daemon_args.extend(["--core".into(), core.to_string()]);
        }
        if let Some(config) = &self.config {
            daemon_args.extend(["--config".into(), config.display().to_string()]);
        }
        if let Some(priority) = self.priority {
            daemon_args.extend(["--priority".into(), priority.to_string()]);
        }
        if let Some(dir) = &self.hdr_dir {
            daemon_args.extend(["--hdr-dir".into(), dir.display().to_string()]);
        }
        self.spawn("steadyd", &daemon_args)
    }
}

/// Where a plant's arm was and what it carried, as it last said.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmState {
    pub q_rad: [f64; 3],
    pub payload_kg: f64,
}

impl From<&steady_ipc::PlantStatus> for ArmState {
    fn from(s: &steady_ipc::PlantStatus) -> Self {
        Self {
            q_rad: s.q_rad,
            payload_kg: s.payload_kg,
        }
    }
}

/// steady-plant arguments that start a new simulated arm where the old one was (`at`),
/// with its payload, as a restarted driver would find the real arm. A pose outside the
/// joint limits (an arm that fell while not driven) is left out: the new arm starts at
/// rest at the default pose, where a person would put the real one back.
pub fn resume_args(at: &ArmState) -> Vec<String> {
    let q = at.q_rad;
    let mut args = Vec::new();
    let inside = steady_model::JointLimits::default()
        .violation(&q.into())
        .is_none();
    if inside {
        args.extend(["--q0".into(), format!("{},{},{}", q[0], q[1], q[2])]);
    }
    args.extend(["--payload".into(), at.payload_kg.to_string()]);
    // Held where it was, as a person holds the real arm, until the reset drives it.
    args.push("--held-until-driven".into());
    args
}

/// SIGTERM, up to 3 s to exit, then SIGKILL; always reaped.
pub fn stop_child(child: &mut Child) {
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    for _ in 0..300 {
        if child.try_wait().ok().flatten().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
}

impl Children {
    /// SIGTERM both (the daemon first, so it ramps to zero while the plant still listens),
    /// then reap them.
    pub fn stop(mut self) {
        for child in [&mut self.daemon, &mut self.plant] {
            stop_child(child);
        }
    }

    /// Which child exited, and how, if one did.
    pub fn exited(&mut self) -> Option<(&'static str, ExitStatus)> {
        for (name, child) in [
            ("steadyd", &mut self.daemon),
            ("steady-plant", &mut self.plant),
        ] {
            if let Ok(Some(status)) = child.try_wait() {
                return Some((name, status));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An empty folder `<tmp>/<test>/<name>` (the name a cargo profile's, or not).
    fn folder(test: &str, name: &str) -> PathBuf {
        let dir = std::env::temp_dir()
            .join(format!("steady-launcher-{}-{test}", std::process::id()))
            .join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn names_each_missing_binary_and_the_command_that_builds_it() {
        let release = folder("both", "release");
        let line = find(&release, &BINARIES).unwrap_err().to_string();
        assert_eq!(
            line,
            format!(
                "steadyd and steady-plant not found next to steadyctl in {}: build them with \
                 `cargo build --release -p steady-daemon -p steady-plant`",
                release.display()
            )
        );
        let debug = folder("one", "debug");
        std::fs::write(debug.join("steadyd"), "").unwrap();
        let line = find(&debug, &BINARIES).unwrap_err().to_string();
        assert!(line.starts_with("steady-plant not found"), "{line}");
        assert!(
            line.ends_with("build it with `cargo build -p steady-plant`"),
            "{line}"
        );
        std::fs::write(debug.join("steady-plant"), "").unwrap();
        assert!(find(&debug, &BINARIES).is_ok());
    }

    #[test]
    fn outside_a_target_folder_it_says_where_the_build_leaves_them() {
        let bin = folder("installed", "bin");
        let line = find(&bin, &BINARIES[..1]).unwrap_err().to_string();
        assert!(
            line.ends_with(
                "build it with `cargo build --release -p steady-daemon` and copy it from \
                 target/release/steadyd"
            ),
            "{line}"
        );
    }
}
