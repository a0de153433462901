//! Recording the live stream: subscribe to the daemon's every-cycle telemetry and write it
//! with the `Recorder` until stopped, a duration, or the daemon ends; in the foreground
//! (`steadyctl record`) or on a thread of its own (`Background`, for a run folder).

use crate::RecordError;
use crate::writer::{RecordSummary, Recorder};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::services;
use steady_ipc::{Command, Mode, PROTOCOL_VERSION, RESULT_OK, ServiceNames};

/// With no cycle for this long the daemon has stopped (it publishes one every period,
/// stale or not).
const SILENCE: Duration = Duration::from_secs(2);

pub struct RecordOptions<'a> {
    pub names: &'a ServiceNames,
    pub file: &'a Path,
    /// Overwrite an existing file (else it is refused).
    pub force: bool,
    /// Stop this long after the first cycle; None: until stopped or the daemon ends.
    pub duration: Option<Duration>,
    /// How long to wait for the first cycle.
    pub wait_for_daemon: Duration,
    /// Keep this thread off the daemon's core.
    pub keep_off_core: Option<usize>,
    /// Extra entries for the "steady.session" metadata record.
    pub session: BTreeMap<String, String>,
}

/// Why a recording ended, for the summary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ended {
    Stopped,
    DurationReached,
    DaemonShutDown,
    DaemonSilent,
    /// A new daemon under the same prefix (its cycles count from 1 again).
    DaemonRestarted,
}

/// A recording on its own thread, for a run folder (the demo's, the bench's).
pub struct Background {
    stop: std::sync::Arc<AtomicBool>,
    thread: std::thread::JoinHandle<Result<(RecordSummary, Ended, u64), RecordError>>,
}

impl Background {
    /// Records `names`' daemon to `file` from its first cycle (waiting up to `wait`),
    /// kept off the daemon's core; `run` names the session in the file's metadata.
    pub fn start(
        names: &ServiceNames,
        file: std::path::PathBuf,
        daemon_core: usize,
        run: &str,
        wait: Duration,
    ) -> Self {
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let (names, flag, run) = (names.clone(), std::sync::Arc::clone(&stop), run.to_string());
        let thread = std::thread::spawn(move || {
            record(
                &RecordOptions {
                    names: &names,
                    file: &file,
                    // The session's own file in its run folder: a rerun replaces it.
                    force: true,
                    duration: None,
                    wait_for_daemon: wait,
                    keep_off_core: Some(daemon_core),
                    session: [("run".to_string(), run)].into(),
                },
                &flag,
            )
        });
        Self { stop, thread }
    }

    /// Stops after what has arrived and closes the file.
    pub fn finish(self) -> Result<RecordSummary, RecordError> {
        self.stop.store(true, Ordering::Relaxed);
        let (summary, _, _) = self.thread.join().map_err(|_| RecordError::Panicked)??;
        Ok(summary)
    }
}

/// Records until `stop` is set, the duration is reached, or the daemon ends. Cycles that
/// arrive with a wrong protocol version are counted in `rejected`, not written.
pub fn record(
    o: &RecordOptions,
    stop: &AtomicBool,
) -> Result<(RecordSummary, Ended, u64), RecordError> {
    if let Some(core) = o.keep_off_core {
        steady_rt::keep_off_core(core);
    }
    // Said at once rather than after waiting for the daemon; Recorder::create refuses it
    // again, atomically, if the file appears meanwhile.
    if !o.force && std::fs::symlink_metadata(o.file).is_ok() {
        return Err(RecordError::Exists {
            path: o.file.to_path_buf(),
        });
    }
    let node = services::node("steadyctl-recorder")?;
    let cycles = services::open_within(o.wait_for_daemon, || {
        services::subscriber(&services::cycles(&node, o.names)?, services::CYCLES_BUFFER)
    })
    .map_err(|_| RecordError::NoCycles {
        prefix: o.names.prefix.clone(),
        wait_s: o.wait_for_daemon.as_secs_f64(),
    })?;
    let mut recorder = Recorder::create(o.file, o.force)?;
    let mut clients: Option<Clients> = None;
    let since = Instant::now();
    let mut first_at: Option<Instant> = None;
    let mut last_at = Instant::now();
    let mut shutting_down = false;
    let mut rejected = 0u64;
    let ended = 'recording: loop {
        // What arrived before the stop is still written.
        let stopping = stop.load(Ordering::Relaxed);
        let mut got = false;
        while let Some(sample) = cycles
            .receive()
            .map_err(steady_ipc::IpcError::receiving("a cycle"))?
        {
            let t = *sample.payload();
            drop(sample);
            if t.protocol_version != PROTOCOL_VERSION {
                rejected += 1;
                continue;
            }
            if recorder.is_restart(&t) {
                break 'recording Ended::DaemonRestarted;
            }
            got = true;
            shutting_down |= t.mode == Mode::ShuttingDown as u32;
            let reason = if recorder.fault_changed(&t) && t.fault_bits != 0 {
                fault_reason(o.names, &mut clients, t.fault_bits)
            } else {
                String::new()
            };
            recorder.write(&t, &reason)?;
        }
        if stopping {
            break Ended::Stopped;
        }
        let now = Instant::now();
        if got {
            last_at = now;
            first_at.get_or_insert(now);
        }
        match first_at {
            None if now - since > o.wait_for_daemon => {
                drop(recorder);
                let _ = std::fs::remove_file(o.file);
                return Err(RecordError::NoCycles {
                    prefix: o.names.prefix.clone(),
                    wait_s: o.wait_for_daemon.as_secs_f64(),
                });
            }
            None => {}
            Some(first) => {
                if o.duration.is_some_and(|d| now - first >= d) {
                    break Ended::DurationReached;
                }
                // After its last cycles a stopping daemon goes quiet at once.
                if shutting_down && now - last_at > Duration::from_millis(200) {
                    break Ended::DaemonShutDown;
                }
                if now - last_at > SILENCE {
                    break Ended::DaemonSilent;
                }
            }
        }
        if !got {
            std::thread::sleep(Duration::from_millis(2));
        }
    };
    let mut session = o.session.clone();
    session.insert("prefix".into(), o.names.prefix.clone());
    session.insert("ended".into(), format!("{ended:?}"));
    session.insert("rejected_messages".into(), rejected.to_string());
    Ok((recorder.finish(session)?, ended, rejected))
}

/// The daemon's sentence for a fault just seen. Its status comes from a snapshot the RT
/// thread sends a moment after the cycle itself, so it is asked again until it shows these
/// bits; after 2 s (2000 cycles, half the buffer) the recording goes on without it.
fn fault_reason(names: &ServiceNames, clients: &mut Option<Clients>, bits: u32) -> String {
    const PATIENCE: Duration = Duration::from_secs(2);
    // A telemetry view carries the cycles, not the daemon's status.
    if steady_ipc::access::ipc_root().view_of().is_some() {
        return "(recorded from a read-only telemetry view: the fault's sentence is served to operators only)".into();
    }
    if clients.is_none() {
        *clients = Clients::new(names, Duration::from_millis(500)).ok();
    }
    let since = Instant::now();
    while since.elapsed() < PATIENCE {
        if let Some(Ok(s)) = clients.as_ref().map(|c| c.request(&Command::Status))
            && s.result == RESULT_OK
            && s.fault_bits & bits == bits
        {
            return s.fault_reason.text();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    "(the daemon's status did not show this fault within 2 s)".into()
}
