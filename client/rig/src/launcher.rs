//! `steadyctl up`: the plant and the daemon as supervised child processes.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A binary of the workspace: next to steadyctl's own executable, else on PATH.
pub fn binary(name: &str) -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(|d| d.join(name)))
        .filter(|p| p.exists())
        .unwrap_or_else(|| PathBuf::from(name))
}

/// Started by `cargo run`? Then build the daemon and the plant in the same profile first,
/// so `cargo run -p steady-client -- demo` works from a fresh clone. A no-op when they are
/// up to date.
pub fn build_siblings_if_under_cargo() -> Result<(), String> {
    let Some(cargo) = std::env::var_os("CARGO") else {
        return Ok(());
    };
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let release = exe
        .parent()
        .and_then(|d| d.file_name())
        .is_some_and(|n| n == "release");
    let mut cmd = Command::new(cargo);
    cmd.args([
        "build",
        "--quiet",
        "-p",
        "steady-daemon",
        "-p",
        "steady-plant",
    ]);
    if release {
        cmd.arg("--release");
    }
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run cargo build: {e}"))?;
    if !status.success() {
        return Err("cargo build of steadyd and steady-plant failed".into());
    }
    Ok(())
}

/// The simulated plant's SCHED_FIFO priority when the launch names none: steadyd's default.
pub const PLANT_PRIORITY: i32 = 80;

/// Writes `dir/steadyd.toml` for the tools that run steadyd (demo, soak, bench): production
/// defaults in every respect, the black box in `dir/blackbox`.
pub fn write_tool_config(dir: &Path) -> Result<PathBuf, String> {
    let path = dir.join("steadyd.toml");
    // A JSON string is a valid TOML basic string (the same escapes).
    let blackbox = serde_json::to_string(&dir.join("blackbox").display().to_string())
        .map_err(|e| e.to_string())?;
    let text = format!("blackbox_dir = {blackbox}\n");
    std::fs::write(&path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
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
}

pub struct Children {
    pub plant: Child,
    pub daemon: Child,
}

impl Launch {
    fn spawn(&self, name: &str, args: &[String]) -> Result<Child, String> {
        let mut cmd = Command::new(binary(name));
        cmd.args(args).stdout(Stdio::null());
        if let Some(dir) = &self.log_dir {
            let path = dir.join(format!("{name}.log"));
            // Appended: a restarted child keeps its predecessor's log.
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&path)
                .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
            cmd.stderr(file);
        } else if self.quiet {
            cmd.stderr(Stdio::null());
        }
        cmd.spawn()
            .map_err(|e| format!("cannot start {name} ({}): {e}", binary(name).display()))
    }

    pub fn start(&self) -> Result<Children, String> {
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
    pub fn start_plant(&self) -> Result<Child, String> {
        let mut plant = self.spawn_plant()?;
        std::thread::sleep(Duration::from_millis(200));
        if let Ok(Some(status)) = plant.try_wait() {
            return Err(format!("steady-plant exited at once ({status})"));
        }
        Ok(plant)
    }

    /// The plant alone, not waited for (a restart where every millisecond counts).
    pub fn spawn_plant(&self) -> Result<Child, String> {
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
        plant_args.extend(self.plant_args.iter().cloned());
        self.spawn("steady-plant", &plant_args)
    }

    pub fn start_daemon(&self) -> Result<Child, String> {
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
        self.spawn("steadyd", &daemon_args)
    }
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

    /// Which child died, and how, if one did.
    pub fn died(&mut self) -> Option<String> {
        for (name, child) in [
            ("steadyd", &mut self.daemon),
            ("steady-plant", &mut self.plant),
        ] {
            if let Ok(Some(status)) = child.try_wait() {
                return Some(format!("{name} exited: {status}"));
            }
        }
        None
    }
}
