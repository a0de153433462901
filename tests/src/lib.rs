//! Helpers for the cross-process tests: start steady-plant and steadyd as real processes
//! under a prefix of their own, talk to them, and make sure they die with the test.

use std::os::unix::fs::DirBuilderExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::verdict::FaultVerdict;
use steady_ipc::{DaemonStatus, ServiceNames};

/// This test process's own IPC root, made on first use (a 0700 folder under the temporary
/// directory) and chosen for every client the process makes and every binary it starts
/// (`command`), so that two test processes, two test binaries or two checkouts running at
/// once never share a root; with it and its shared memory removed when the process exits.
pub fn ipc_root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let path = std::env::temp_dir().join(format!("steady-t{}", std::process::id()));
        // A folder left by an earlier process of the same pid is not this one's.
        let _ = std::fs::remove_dir_all(&path);
        std::fs::DirBuilder::new()
            .mode(0o700)
            .create(&path)
            .unwrap_or_else(|e| panic!("cannot make the test's IPC root {}: {e}", path.display()));
        steady_ipc::access::set_ipc_root(path.clone()).unwrap_or_else(|e| panic!("{e}"));
        // SAFETY: atexit with a function that takes nothing and only removes files.
        unsafe { libc::atexit(remove_ipc_root) };
        path
    })
}

extern "C" fn remove_ipc_root() {
    let root = steady_ipc::access::ipc_root();
    let rt_prefix = steady_ipc::access::rt_prefix_of(&root.path);
    let prefix = root.file_prefix();
    let _ = std::fs::remove_dir_all(&root.path);
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if name.starts_with(&prefix)
                || rt_prefix
                    .as_ref()
                    .is_some_and(|p| name.starts_with(p.as_str()))
            {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Held while a test uses what the whole machine shares: one such test at a time, across
/// test processes, test binaries and checkouts, whatever runs them. "cores": `steadyctl
/// bench` times the loops it pins to cores 0 and 1, so the soak and the demo, which pin
/// theirs there too, do not run beside it; "users": the system's users and groups;
/// "board-watchdog": one hardware plant on an armed board watchdog.
pub struct Exclusive(#[allow(dead_code)] std::fs::File);

pub fn exclusive(resource: &str) -> Exclusive {
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let path = std::env::temp_dir().join(format!("steady-tests-{uid}-{resource}.lock"));
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
    // SAFETY: flock on a descriptor the returned guard owns; closing it releases the lock.
    let locked = unsafe { libc::flock(std::os::fd::AsRawFd::as_raw_fd(&file), libc::LOCK_EX) };
    assert_eq!(locked, 0, "flock {}", path.display());
    Exclusive(file)
}

/// A steady binary to run under this test process's IPC root.
pub fn command(binary_name: &str) -> Command {
    let mut c = Command::new(binary(binary_name));
    c.env(steady_ipc::access::IPC_ROOT_ENV, ipc_root());
    c
}

/// The workspace's binaries sit next to the test executable's folder (target/<profile>).
pub fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target/<profile>");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} not built: run the tests with scripts/test (or `cargo nextest run --workspace`)",
        path.display()
    );
    path
}

/// A `steadyctl record --json` summary of a recording with every cycle from its first to
/// its last: some cycles, none dropped, none missing between.
pub fn assert_contiguous_recording(summary: &serde_json::Value) {
    let r = &summary["recording"];
    let count = |k: &str| r[k].as_u64().unwrap_or_else(|| panic!("{k}: {summary}"));
    assert!(count("cycles") > 0, "{summary}");
    assert_eq!(count("dropped_cycles"), 0, "{summary}");
    assert_eq!(
        count("cycles"),
        count("last_cycle") - count("first_cycle") + 1,
        "{summary}"
    );
}

/// A `steadyctl --remote … record --json` summary of a bridge's relayed cycles: in order,
/// every cycle between the first and the last either written or counted as dropped, and
/// dropped ones (Zenoh drops what it cannot send, by design: a slow subscriber must not
/// hold the bridge) at most one in 200, which a test host under the whole suite's load
/// still meets and a bridge that loses cycles steadily does not.
pub fn assert_relayed_in_order(summary: &serde_json::Value) {
    let r = &summary["recording"];
    let count = |k: &str| r[k].as_u64().unwrap_or_else(|| panic!("{k}: {summary}"));
    let span = count("last_cycle") - count("first_cycle") + 1;
    assert!(count("cycles") >= 1000, "{summary}");
    assert_eq!(count("cycles") + count("dropped_cycles"), span, "{summary}");
    assert!(count("dropped_cycles") * 200 <= span, "{summary}");
}

/// A prefix no other test of this process uses, under the process's own root.
pub fn unique_prefix(test: &str) -> String {
    ipc_root();
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "t{}-{}-{test}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A child process killed when dropped, so a failing test leaves nothing running.
pub struct Proc {
    pub child: Child,
    pub name: &'static str,
}

impl Proc {
    pub fn spawn(name: &'static str, binary_name: &str, args: &[&str]) -> Self {
        let child = command(binary_name)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {binary_name}: {e}"));
        Self { child, name }
    }

    pub fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe { libc::kill(self.child.id() as i32, signal) };
    }

    /// Waits for exit (bounded); returns the exit code and stderr.
    pub fn wait(mut self, timeout: Duration) -> (Option<i32>, String) {
        let since = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                let mut err = String::new();
                if let Some(mut e) = self.child.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut err);
                }
                return (status.code(), err);
            }
            assert!(
                since.elapsed() < timeout,
                "{} did not exit within {timeout:?}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A plant and a daemon under one prefix.
pub struct Rig {
    pub names: ServiceNames,
    pub plant: Option<Proc>,
    pub daemon: Option<Proc>,
    pub clients: Clients,
}

impl Rig {
    pub fn start(test: &str, plant_args: &[&str], daemon_args: &[&str]) -> Self {
        Self::start_with_prefix(&unique_prefix(test), plant_args, daemon_args)
    }

    /// As `start`, under a prefix the caller chose (to subscribe before the daemon runs).
    pub fn start_with_prefix(prefix: &str, plant_args: &[&str], daemon_args: &[&str]) -> Self {
        let prefix = prefix.to_string();
        let names = ServiceNames::new(&prefix).unwrap();
        let mut p = vec!["sim", "--prefix", &prefix];
        p.extend_from_slice(plant_args);
        let plant = Proc::spawn("steady-plant", "steady-plant", &p);
        // Black boxes of the faults a test provokes go to a temporary folder, not the tree.
        let blackbox = std::env::temp_dir().join(format!("steady-blackbox-{prefix}"));
        let blackbox = blackbox.to_string_lossy().into_owned();
        let mut d = vec!["--prefix", prefix.as_str()];
        if !daemon_args.contains(&"--blackbox-dir") {
            d.extend_from_slice(&["--blackbox-dir", &blackbox]);
        }
        d.extend_from_slice(daemon_args);
        let daemon = Proc::spawn("steadyd", "steadyd", &d);
        let clients = Clients::new(&names, Duration::from_secs(2)).unwrap();
        let mut rig = Self {
            names,
            plant: Some(plant),
            daemon: Some(daemon),
            clients,
        };
        let since = Instant::now();
        while !rig
            .clients
            .request(&steady_ipc::Command::Status)
            .is_ok_and(|s| s.cycle > 0)
        {
            if since.elapsed() > Duration::from_secs(20) {
                // What the two said is the first thing to know about a start that failed.
                let said: Vec<String> = [rig.plant.take(), rig.daemon.take()]
                    .into_iter()
                    .flatten()
                    .map(|p| {
                        p.signal(libc::SIGKILL);
                        let name = p.name;
                        format!("{name}: {}", p.wait(Duration::from_secs(5)).1)
                    })
                    .collect();
                panic!("no cycle within 20 s of the start; {}", said.join("; "));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        rig
    }

    pub fn status(&self) -> DaemonStatus {
        self.clients
            .request(&steady_ipc::Command::Status)
            .expect("status")
    }

    /// Polls status until `done` holds; panics after `timeout`.
    pub fn wait_until(
        &self,
        timeout: Duration,
        done: impl Fn(&DaemonStatus) -> bool,
    ) -> DaemonStatus {
        let since = Instant::now();
        loop {
            if let Ok(s) = self.clients.request(&steady_ipc::Command::Status)
                && done(&s)
            {
                return s;
            }
            assert!(
                since.elapsed() < timeout,
                "condition not met within {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// Panics on a fault of steady's; returns false, saying why, when the host caused one
/// (a free-running pair held off its cores past the stale timeout, measured by the loops
/// themselves: `steady_ipc::verdict`).
pub fn no_fault_of_steady(clients: &Clients, s: &DaemonStatus) -> bool {
    match clients.fault_verdict(s) {
        FaultVerdict::None => true,
        FaultVerdict::Host(note) => {
            eprintln!("{note}; not judged");
            false
        }
        FaultVerdict::Steady(reason) => panic!("fault: {reason}"),
    }
}

impl Rig {
    /// `no_fault_of_steady` for this pair.
    pub fn no_fault_of_steady(&self, s: &DaemonStatus) -> bool {
        no_fault_of_steady(&self.clients, s)
    }
}

/// The port `steadyctl foxglove` says it listens on, from the first line of its stdout
/// ("serving ws://127.0.0.1:PORT ...").
pub fn foxglove_port(stdout: std::process::ChildStdout) -> u16 {
    use std::io::BufRead;
    let mut line = String::new();
    std::io::BufReader::new(stdout)
        .read_line(&mut line)
        .unwrap();
    line.split("ws://127.0.0.1:")
        .nth(1)
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|p| p.parse().ok())
        .unwrap_or_else(|| panic!("no port in {line:?}"))
}

/// A CSV a binary wrote: its header and rows, read whole.
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    pub fn read(path: &Path) -> Self {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect());
        Self {
            header: lines.next().unwrap_or_default(),
            rows: lines.collect(),
        }
    }

    /// The column named `name`, as numbers.
    pub fn column<T: std::str::FromStr>(&self, name: &str) -> Vec<T> {
        let i = self
            .header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header));
        self.rows
            .iter()
            .map(|r| {
                r[i].parse()
                    .unwrap_or_else(|_| panic!("{name} = {:?} is not a number", r[i]))
            })
            .collect()
    }
}

/// Runs a command to its end; it must succeed (its stderr shown if not).
pub fn run_ok(command: &mut Command) -> std::process::Output {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{command:?}: {e}"));
    assert!(
        out.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
