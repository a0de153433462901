//! `steadyctl up` as a user runs it: a second `up` on a
//! running prefix is refused before it starts anything; under `up`, a killed plant is
//! replaced, steadyd stays up and faulted until `steadyctl reset`, the restarts are
//! bounded; a killed daemon or a SIGTERM ends the session with both processes gone.
//! Needs the debug steadyctl, steadyd and steady-plant (`cargo build -p steady-client
//! -p steady-daemon -p steady-plant`).

use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::*;
use steady_tests::{command, unique_prefix};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("steady-up-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A running `steadyctl up`, its stderr in a file; on drop it and its children are ended
/// (they run in process groups of their own, so they would outlive it).
struct Up {
    child: Child,
    prefix: String,
    names: ServiceNames,
    stderr: PathBuf,
    dir: PathBuf,
}

impl Up {
    fn start(test: &str, extra: &[&str]) -> Self {
        Self::spawn(unique_prefix(test), test, extra)
    }

    /// An `up` under `prefix`, its files in a folder named after `test`.
    fn spawn(prefix: String, test: &str, extra: &[&str]) -> Self {
        let dir = temp(test);
        let config = dir.join("steadyd.toml");
        let blackbox = dir.join("blackbox");
        std::fs::write(
            &config,
            format!("blackbox_dir = {:?}\n", blackbox.display().to_string()),
        )
        .unwrap();
        let stderr = dir.join("up.stderr");
        let child = command("steadyctl")
            .args(["up", "--clock", "lockstep", "--prefix", &prefix])
            .arg("--config")
            .arg(&config)
            .args(extra)
            .env_remove("CARGO")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap();
        let names = ServiceNames::new(&prefix).unwrap();
        Self {
            child,
            prefix,
            names,
            stderr,
            dir,
        }
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// Until up's stderr holds `needle`; panics with it after `timeout`.
    fn wait_for_line(&self, needle: &str, timeout: Duration) -> String {
        let since = Instant::now();
        loop {
            let text = self.stderr();
            if text.contains(needle) {
                return text;
            }
            assert!(
                since.elapsed() < timeout,
                "no '{needle}' from up within {timeout:?}: {text}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The pid of up's child named `comm` (steadyd or steady-plant), if it has one.
    fn child_pid(&self, comm: &str) -> Option<i32> {
        children(self.child.id() as i32).into_iter().find(|pid| {
            std::fs::read_to_string(format!("/proc/{pid}/comm"))
                .unwrap_or_default()
                .trim()
                == comm
        })
    }

    /// Waits for up's exit (bounded): its exit code and stderr.
    fn wait_exit(&mut self, timeout: Duration) -> (Option<i32>, String) {
        let since = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return (status.code(), self.stderr());
            }
            assert!(
                since.elapsed() < timeout,
                "up did not exit within {timeout:?}: {}",
                self.stderr()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn running(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }
}

impl Drop for Up {
    fn drop(&mut self) {
        if self.running() {
            let kids = children(self.child.id() as i32);
            signal(self.child.id() as i32, libc::SIGTERM);
            let since = Instant::now();
            while self.running() && since.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(20));
            }
            if self.running() {
                let _ = self.child.kill();
                for pid in kids {
                    signal(pid, libc::SIGKILL);
                }
            }
            let _ = self.child.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The children of every thread of `pid`.
fn children(pid: i32) -> Vec<i32> {
    let mut out = Vec::new();
    for task in std::fs::read_dir(format!("/proc/{pid}/task"))
        .into_iter()
        .flatten()
        .flatten()
    {
        let text = std::fs::read_to_string(task.path().join("children")).unwrap_or_default();
        out.extend(
            text.split_whitespace()
                .filter_map(|p| p.parse::<i32>().ok()),
        );
    }
    out
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a process this test started (or its launcher did).
    unsafe { libc::kill(pid, sig) };
}

fn alive(pid: i32) -> bool {
    std::fs::metadata(format!("/proc/{pid}")).is_ok()
}

fn clients(names: &ServiceNames) -> Clients {
    Clients::new(names, Duration::from_millis(500)).unwrap()
}

/// Polls the daemon's status until `done`; panics with the last one after `timeout`.
fn wait_status(
    c: &Clients,
    timeout: Duration,
    done: impl Fn(&DaemonStatus) -> bool,
) -> DaemonStatus {
    let since = Instant::now();
    let mut last = None;
    loop {
        if let Ok(s) = c.request(&Command::Status) {
            if done(&s) {
                return s;
            }
            last = Some(s);
        }
        assert!(
            since.elapsed() < timeout,
            "not reached within {timeout:?}; last status: {:?}",
            last.map(|s| (
                s.mode,
                s.fault_bits,
                s.fault_reason.text(),
                s.plant_restarts
            ))
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn holding(s: &DaemonStatus) -> bool {
    s.mode == Mode::Holding as u32
}

/// An `up` that says it is up, and a daemon holding.
fn up_and_holding(test: &str, extra: &[&str]) -> (Up, Clients) {
    let up = Up::start(test, extra);
    up.wait_for_line("plant and daemon up", Duration::from_secs(30));
    let c = clients(&up.names);
    wait_status(&c, Duration::from_secs(20), holding);
    (up, c)
}

fn steadyctl(args: &[&str]) -> (Option<i32>, String) {
    let out = command("steadyctl")
        .args(args)
        .env_remove("CARGO")
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_second_up_on_a_running_prefix_is_refused_before_it_starts_anything() {
    let (mut first, c) = up_and_holding("second-up", &[]);
    let before = c.request(&Command::Status).unwrap();
    let mut second = Up::spawn(first.prefix.clone(), "second-up-b", &[]);
    let (code, err) = second.wait_exit(Duration::from_secs(20));
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "steadyd is already running under prefix '{}'",
            first.prefix
        )),
        "{err}"
    );
    assert!(!err.contains("plant and daemon up"), "{err}");
    // The first rig never noticed: no plant restart, no fault, still holding 2 s later.
    let c0 = before.cycle;
    let since = Instant::now();
    while since.elapsed() < Duration::from_secs(2) {
        let s = c.request(&Command::Status).unwrap();
        assert_eq!(s.plant_restarts, 0, "a second plant ran under the prefix");
        assert_eq!(s.fault_bits, 0, "{}", s.fault_reason.text());
        assert!(holding(&s), "mode {}", s.mode);
        std::thread::sleep(Duration::from_millis(50));
    }
    let s = c.request(&Command::Status).unwrap();
    assert!(s.cycle > c0 + 1000, "cycles {c0} -> {}", s.cycle);
    assert!(first.running(), "{}", first.stderr());
}

#[test]
fn up_refuses_a_prefix_whose_plant_lock_is_held_and_the_check_holds_no_lock() {
    let prefix = unique_prefix("plant-held");
    let names = ServiceNames::new(&prefix).unwrap();
    // The check itself takes nothing: a claim after it succeeds, and is then seen.
    assert!(!services::instance_running(&names, "plant").unwrap());
    let lock = services::claim_instance(&names, "plant").unwrap();
    assert!(services::instance_running(&names, "plant").unwrap());
    assert!(!services::instance_running(&names, "steadyd").unwrap());
    let (code, err) = steadyctl(&["up", "--clock", "lockstep", "--prefix", &prefix]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(&format!(
            "steady-plant is already running under prefix '{prefix}'"
        )),
        "{err}"
    );
    // Nothing was started.
    assert!(!services::instance_running(&names, "steadyd").unwrap());
    drop(lock);
    assert!(!services::instance_running(&names, "plant").unwrap());
}

#[test]
fn under_up_a_killed_plant_is_replaced_and_reset_brings_holding() {
    let (mut up, c) = up_and_holding("kill-plant", &[]);
    let old = up.child_pid("steady-plant").expect("a plant under up");
    assert!(up.child_pid("steadyd").is_some());
    signal(old, libc::SIGKILL);
    // steadyd stays up, faulted, and sees the new plant. Then the recovery
    // docs/reliability.md describes, at a person's pace: a new plant (up's), whose arm is
    // held where the old one was until driven (as a person holds the real one), then,
    // a second later, `steadyctl reset`.
    let faulted = wait_status(&c, Duration::from_secs(10), |s| {
        s.mode == Mode::Fault as u32 && s.plant_restarts >= 1
    });
    std::thread::sleep(Duration::from_secs(1));
    let (code, err) = steadyctl(&["reset", "--prefix", &up.prefix]);
    assert_eq!(code, Some(0), "{err}");
    let bits = faulted.fault_bits;
    assert!(
        bits & (fault_bits::STALE_SAMPLES | fault_bits::PLANT_RESTARTED) != 0,
        "faults {:?}: {}",
        fault_bits::describe(bits),
        faulted.fault_reason.text()
    );
    assert!(!faulted.fault_reason.text().is_empty());
    let new = up.child_pid("steady-plant").expect("a new plant");
    assert_ne!(new, old);
    let err = up.stderr();
    assert!(
        err.contains("started a new one at the old arm's pose"),
        "{err}"
    );
    assert!(
        err.contains("restart 1; 1 of at most 3 within 60 s"),
        "{err}"
    );
    let held = wait_status(&c, Duration::from_secs(10), holding);
    assert_eq!(held.fault_bits, 0);
    // The fault left its black box: the daemon was not stopped before it latched.
    let boxes = std::fs::read_dir(up.dir.join("blackbox"))
        .map(|d| d.count())
        .unwrap_or(0);
    assert!(boxes >= 1, "no black box");
    assert!(up.running(), "{}", up.stderr());
}

#[test]
fn up_ends_non_zero_once_the_plant_restarts_are_used_up() {
    let (mut up, c) = up_and_holding("restarts", &[]);
    for n in 1..=3u32 {
        let pid = up.child_pid("steady-plant").expect("a plant");
        signal(pid, libc::SIGKILL);
        let s = wait_status(&c, Duration::from_secs(10), |s| s.plant_restarts >= n);
        assert_eq!(s.mode, Mode::Fault as u32, "faulted until a reset");
        up.wait_for_line(&format!("(restart {n};"), Duration::from_secs(5));
        if n == 1 {
            // The fault, from steadyd's status, and the command that recovers, once the
            // new plant is seen.
            let err = up.wait_for_line(
                &format!("run `steadyctl reset --prefix {}`", up.prefix),
                Duration::from_secs(5),
            );
            assert!(err.contains("steadyd FAULT at cycle"), "{err}");
            assert!(err.contains("steadyd sees the new plant"), "{err}");
        }
    }
    let pid = up.child_pid("steady-plant").expect("a plant");
    signal(pid, libc::SIGKILL);
    let (code, err) = up.wait_exit(Duration::from_secs(20));
    assert_eq!(code, Some(1), "{err}");
    let last = err.trim_end().lines().last().unwrap_or_default();
    assert!(
        last.contains("after 3 restarts within 60 s, the most up makes: gave up; stopped steadyd"),
        "{last}"
    );
    assert!(!services::instance_running(&up.names, "steadyd").unwrap());
}

#[test]
fn a_killed_daemon_ends_up_with_a_clear_line_and_the_plant_stopped() {
    let (mut up, _c) = up_and_holding("kill-daemon", &[]);
    let daemon = up.child_pid("steadyd").expect("a daemon");
    let plant = up.child_pid("steady-plant").expect("a plant");
    signal(daemon, libc::SIGKILL);
    let (code, err) = up.wait_exit(Duration::from_secs(20));
    assert_eq!(code, Some(1), "{err}");
    let last = err.trim_end().lines().last().unwrap_or_default();
    assert!(
        last.contains("steadyd exited (signal: 9")
            && last.ends_with("the plant's watchdog zeroes the arm; stopped the plant"),
        "{last}"
    );
    assert!(!alive(plant), "the plant outlived up");
}

#[test]
fn sigterm_to_up_stops_both_and_exits_zero() {
    let (mut up, _c) = up_and_holding("sigterm", &[]);
    let daemon = up.child_pid("steadyd").expect("a daemon");
    let plant = up.child_pid("steady-plant").expect("a plant");
    signal(up.child.id() as i32, libc::SIGTERM);
    let (code, err) = up.wait_exit(Duration::from_secs(20));
    assert_eq!(code, Some(0), "{err}");
    assert!(err.trim_end().ends_with("steadyctl: stopped both"), "{err}");
    assert!(!alive(daemon) && !alive(plant), "a child outlived up");
    assert!(!services::instance_running(&up.names, "steadyd").unwrap());
}
