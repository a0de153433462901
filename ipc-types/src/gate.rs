//! A loop's client services' process, as the loop's link thread keeps it (steadyd's): started with the
//! loop (its first start must succeed, or the loop's process refuses to start with its
//! reason), restarted when it dies, whatever a client did to it, and ended after the
//! loop's last word. It runs the loop's own executable with `--serve-clients`, off the RT
//! core and never real-time, and ends when its parent does (it sets PR_SET_PDEATHSIG
//! itself and checks `--parent-pid`).

use std::io::BufRead;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The argument that makes the loop's executable its client services' process.
pub const SERVE_CLIENTS: &str = "--serve-clients";
/// The line the client services print once their ports are open.
pub const READY: &str = "ready";
/// How long the first start may take.
const START_WAIT: Duration = Duration::from_secs(20);
/// The least time between two restarts: a process that dies at once is not restarted in
/// a tight loop.
const RESTART_EVERY: Duration = Duration::from_secs(1);

/// Why the client services could not start.
#[derive(Debug, thiserror::Error)]
pub enum GateError {
    #[error("cannot find the loop's own executable: {0}")]
    OwnExecutable(std::io::Error),
    #[error("cannot start the client services: {0}")]
    Spawn(std::io::Error),
    #[error("the client services have no stdout")]
    NoStdout,
    #[error("cannot start the client services' reader: {0}")]
    Reader(std::io::Error),
    /// The one line the client services said instead of `READY`.
    #[error("{0}")]
    Refused(String),
    #[error("the client services ended before they served ({0})")]
    Ended(String),
    #[error("the client services did not start within {START_WAIT:?} ({0})")]
    Slow(String),
}

/// What the client services are started with.
#[derive(Debug, Clone)]
pub struct GateSpec {
    /// The loop's process, for its lines: `steadyd`.
    pub who: &'static str,
    /// Their arguments after `--serve-clients`.
    pub args: Vec<std::ffi::OsString>,
}

pub struct Gate {
    spec: GateSpec,
    child: Option<Child>,
    started: Instant,
    restarts: u64,
}

impl Gate {
    pub fn new(spec: GateSpec) -> Self {
        Self {
            spec,
            child: None,
            started: Instant::now(),
            restarts: 0,
        }
    }

    fn spawn(&mut self) -> Result<std::sync::mpsc::Receiver<String>, GateError> {
        let exe = std::env::current_exe().map_err(GateError::OwnExecutable)?;
        let mut c = Command::new(exe);
        c.arg(SERVE_CLIENTS)
            .args(&self.spec.args)
            .env(crate::access::IPC_ROOT_ENV, &crate::access::ipc_root().path)
            .stdin(Stdio::null())
            .stdout(Stdio::piped());
        // No pre_exec: Rust then spawns with posix_spawn (vfork-like), not a fork of this
        // memory-locked process, whose copy-on-write would stall the RT thread. The child
        // sets its own death signal and checks that this process is still its parent.
        c.args(["--parent-pid", &std::process::id().to_string()]);
        let mut child = c.spawn().map_err(GateError::Spawn)?;
        let stdout = child.stdout.take().ok_or(GateError::NoStdout)?;
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("gate-out".into())
            .spawn(move || {
                for line in std::io::BufReader::new(stdout)
                    .lines()
                    .map_while(Result::ok)
                {
                    let _ = tx.send(line);
                }
            })
            .map_err(GateError::Reader)?;
        self.child = Some(child);
        self.started = Instant::now();
        Ok(rx)
    }

    /// The first start: returns once the client services are serving, or with the one
    /// line that says why they could not.
    pub fn start(&mut self) -> Result<(), GateError> {
        let lines = self.spawn()?;
        match lines.recv_timeout(START_WAIT) {
            Ok(line) if line == READY => Ok(()),
            Ok(line) => {
                self.finish(Duration::from_secs(1));
                Err(GateError::Refused(line))
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                Err(GateError::Ended(self.finish(Duration::from_secs(1))))
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                Err(GateError::Slow(self.finish(Duration::from_millis(100))))
            }
        }
    }

    /// Restarts the client services if they died (one line saying how), at most once a
    /// second.
    pub fn keep_running(&mut self) {
        let Some(child) = self.child.as_mut() else {
            if self.started.elapsed() >= RESTART_EVERY {
                self.restart();
            }
            return;
        };
        match child.try_wait() {
            Ok(None) => {}
            Ok(Some(status)) => {
                eprintln!(
                    "{}: the client services (pid {}) ended ({}): the loop holds the arm on; restarting them",
                    self.spec.who,
                    child.id(),
                    describe(status)
                );
                self.child = None;
                if self.started.elapsed() >= RESTART_EVERY {
                    self.restart();
                }
            }
            Err(e) => eprintln!(
                "{}: cannot wait for the client services: {e}",
                self.spec.who
            ),
        }
    }

    fn restart(&mut self) {
        self.restarts += 1;
        self.started = Instant::now();
        match self.spawn() {
            Ok(lines) => {
                // Said once they serve, or why not; never waited for here.
                let (restarts, who) = (self.restarts, self.spec.who);
                let _ = std::thread::Builder::new()
                    .name("gate-wait".into())
                    .spawn(move || match lines.recv_timeout(START_WAIT) {
                        Ok(line) if line == READY => {
                            eprintln!("{who}: the client services serve again (restart {restarts})")
                        }
                        Ok(line) => {
                            eprintln!("{who}: the client services did not start again: {line}")
                        }
                        Err(_) => eprintln!(
                            "{who}: the client services did not start again within {START_WAIT:?}"
                        ),
                    });
            }
            Err(e) => eprintln!("{}: {e}", self.spec.who),
        }
    }

    /// Waits up to `within` for the client services to end (after the loop's last word
    /// they answer what is pending and end), then kills them. Says how they ended.
    pub fn finish(&mut self, within: Duration) -> String {
        let Some(mut child) = self.child.take() else {
            return "not running".into();
        };
        let since = Instant::now();
        loop {
            match child.try_wait() {
                Ok(Some(status)) => return describe(status),
                Ok(None) if since.elapsed() < within => {
                    std::thread::sleep(Duration::from_millis(5))
                }
                _ => {
                    let _ = child.kill();
                    return child
                        .wait()
                        .map(describe)
                        .unwrap_or_else(|e| format!("cannot wait: {e}"));
                }
            }
        }
    }
}

impl Drop for Gate {
    fn drop(&mut self) {
        self.finish(Duration::ZERO);
    }
}

/// "exit code 1", "signal 7 (SIGBUS)".
pub fn describe(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit code {code}"),
        (None, Some(signal)) => format!("signal {signal} ({})", signal_name(signal)),
        _ => "ended".into(),
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGILL => "SIGILL",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}
