//! Recording the live stream: the daemon's every-cycle telemetry (or a remote bridge's
//! relayed cycles, a `CycleSource`) written with the `Recorder` until stopped, a duration,
//! or the daemon ends; in the foreground (`steadyctl record`) or on a thread of its own
//! (`Background`, for a run folder).

use crate::RecordError;
use crate::format::{CycleFormat, foxglove_format};
use crate::writer::{RecordSummary, Recorder};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::client::Clients;
use steady_ipc::iceoryx2::port::subscriber::Subscriber;
use steady_ipc::services;
use steady_ipc::{Command, Mode, PROTOCOL_VERSION, RESULT_OK, ServiceNames, Telemetry};

/// With no cycle for this long the daemon has stopped (it publishes one every period,
/// stale or not).
const SILENCE: Duration = Duration::from_secs(2);

pub struct RecordOptions<'a> {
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
    /// Makes the format the file is written in: `foxglove_format` for Foxglove's
    /// channels, or a ROS 2 bag's (steady-ros2).
    pub format: &'a dyn Fn() -> Box<dyn CycleFormat>,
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
                &names,
                &RecordOptions {
                    file: &file,
                    // The session's own file in its run folder: a rerun replaces it.
                    force: true,
                    duration: None,
                    wait_for_daemon: wait,
                    keep_off_core: Some(daemon_core),
                    session: [("run".to_string(), run)].into(),
                    format: &foxglove_format,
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

/// Where a recording's cycles come from: the daemon's every-cycle service on this
/// machine, or a remote bridge's relayed cycles.
pub trait CycleSource {
    /// Where the cycles come from, for the summary and the errors.
    fn origin(&self) -> String;
    /// The next cycle that has arrived, if any, without waiting.
    fn try_next(&mut self) -> Result<Option<Telemetry>, RecordError>;
    /// The daemon's sentence for the fault `bits` a cycle just showed.
    fn fault_reason(&mut self, bits: u32) -> String;
    /// With no cycle for this long the daemon has stopped (here it publishes one every
    /// period, stale or not; across a network a link may also be cut for a while).
    fn silence(&self) -> Duration {
        SILENCE
    }
}

/// The daemon's every-cycle service under a prefix.
struct DaemonCycles<'a> {
    names: &'a ServiceNames,
    cycles: Subscriber<services::Ipc, Telemetry, ()>,
    /// Opened at the first fault, to ask the daemon for its sentence.
    clients: Option<Clients>,
    _node: steady_ipc::iceoryx2::prelude::Node<services::Ipc>,
}

impl CycleSource for DaemonCycles<'_> {
    fn origin(&self) -> String {
        format!("steadyd under prefix '{}'", self.names.prefix)
    }

    fn try_next(&mut self) -> Result<Option<Telemetry>, RecordError> {
        let sample = self
            .cycles
            .receive()
            .map_err(steady_ipc::IpcError::receiving("a cycle"))?;
        Ok(sample.map(|s| *s.payload()))
    }

    fn fault_reason(&mut self, bits: u32) -> String {
        fault_reason(self.names, &mut self.clients, bits)
    }
}

/// Records `names`' daemon until `stop` is set, the duration is reached, or the daemon
/// ends. Cycles that arrive with a wrong protocol version are counted in `rejected`, not
/// written.
pub fn record(
    names: &ServiceNames,
    o: &RecordOptions,
    stop: &AtomicBool,
) -> Result<(RecordSummary, Ended, u64), RecordError> {
    if let Some(core) = o.keep_off_core {
        steady_rt::keep_off_core(core);
    }
    refuse_existing(o)?;
    let node = services::node("steadyctl-recorder")?;
    let origin = format!("steadyd under prefix '{}'", names.prefix);
    let cycles = services::open_within(o.wait_for_daemon, || {
        services::subscriber(&services::cycles(&node, names)?, services::CYCLES_BUFFER)
    })
    .map_err(|_| no_cycles(origin, o))?;
    let mut source = DaemonCycles {
        names,
        cycles,
        clients: None,
        _node: node,
    };
    let mut o = RecordOptions {
        session: o.session.clone(),
        ..*o
    };
    o.session.insert("prefix".into(), names.prefix.clone());
    record_from(&mut source, &o, stop)
}

/// Said at once rather than after waiting for the daemon; Recorder::create refuses it
/// again, atomically, if the file appears meanwhile.
fn refuse_existing(o: &RecordOptions) -> Result<(), RecordError> {
    if !o.force && std::fs::symlink_metadata(o.file).is_ok() {
        return Err(RecordError::Exists {
            path: o.file.to_path_buf(),
        });
    }
    Ok(())
}

/// Records the cycles `source` brings, as `record` does the daemon's.
pub fn record_from(
    source: &mut dyn CycleSource,
    o: &RecordOptions,
    stop: &AtomicBool,
) -> Result<(RecordSummary, Ended, u64), RecordError> {
    refuse_existing(o)?;
    let mut session = Session {
        source,
        recorder: Recorder::create_as(o.file, o.force, (o.format)())?,
        first_at: None,
        last_at: Instant::now(),
        shutting_down: false,
        rejected: 0,
    };
    let since = Instant::now();
    let ended = loop {
        // What arrived before the stop is still written.
        let stopping = stop.load(Ordering::Relaxed);
        let Some(got) = session.write_arrived()? else {
            break Ended::DaemonRestarted;
        };
        if stopping {
            break Ended::Stopped;
        }
        let now = Instant::now();
        if got {
            session.last_at = now;
            session.first_at.get_or_insert(now);
        }
        if session.first_at.is_none() && now - since > o.wait_for_daemon {
            let origin = session.source.origin();
            drop(session);
            let _ = std::fs::remove_file(o.file);
            return Err(no_cycles(origin, o));
        }
        if let Some(ended) = session.ended(now, o.duration, session.source.silence()) {
            break ended;
        }
        if !got {
            std::thread::sleep(Duration::from_millis(2));
        }
    };
    let mut summary = o.session.clone();
    summary.insert("source".into(), session.source.origin());
    summary.insert("ended".into(), format!("{ended:?}"));
    summary.insert("rejected_messages".into(), session.rejected.to_string());
    Ok((session.recorder.finish(summary)?, ended, session.rejected))
}

fn no_cycles(origin: String, o: &RecordOptions) -> RecordError {
    RecordError::NoCycles {
        origin,
        wait_s: o.wait_for_daemon.as_secs_f64(),
    }
}

/// A recording under way: its file, and what the daemon's cycles have shown so far.
struct Session<'a> {
    source: &'a mut dyn CycleSource,
    recorder: Recorder,
    first_at: Option<Instant>,
    last_at: Instant,
    shutting_down: bool,
    rejected: u64,
}

impl Session<'_> {
    /// Writes every cycle that has arrived: whether any did, None if a new daemon started.
    fn write_arrived(&mut self) -> Result<Option<bool>, RecordError> {
        let mut got = false;
        while let Some(t) = self.source.try_next()? {
            if t.protocol_version != PROTOCOL_VERSION {
                self.rejected += 1;
                continue;
            }
            if self.recorder.is_restart(&t) {
                return Ok(None);
            }
            got = true;
            self.shutting_down |= t.mode == Mode::ShuttingDown as u32;
            let reason = if self.recorder.wants_fault_reason(&t) {
                self.source.fault_reason(t.fault_bits)
            } else {
                String::new()
            };
            self.recorder.write(&t, &reason)?;
        }
        Ok(Some(got))
    }

    /// Why the recording ends at `now`, once it has begun.
    fn ended(&self, now: Instant, duration: Option<Duration>, silence: Duration) -> Option<Ended> {
        let first = self.first_at?;
        let quiet = now - self.last_at;
        // After its last cycles a stopping daemon goes quiet at once.
        let shut_down = self.shutting_down && quiet > Duration::from_millis(200);
        if duration.is_some_and(|d| now - first >= d) {
            Some(Ended::DurationReached)
        } else if shut_down {
            Some(Ended::DaemonShutDown)
        } else if quiet > silence {
            Some(Ended::DaemonSilent)
        } else {
            None
        }
    }
}

/// The daemon's sentence for a fault just seen. Its status comes from a snapshot the RT
/// thread sends a moment after the cycle itself, so it is asked again until it shows these
/// bits; after 2 s (2000 cycles, half the buffer) the recording goes on without it.
fn fault_reason(names: &ServiceNames, clients: &mut Option<Clients>, bits: u32) -> String {
    // A telemetry view carries the cycles, not the daemon's status.
    if steady_ipc::access::ipc_root().view_of().is_some() {
        return "(recorded from a read-only telemetry view: the fault's sentence is served to operators only)".into();
    }
    if clients.is_none() {
        *clients = Clients::new(names, Duration::from_millis(500)).ok();
    }
    let clients = clients.as_ref();
    fault_sentence(bits, "daemon", || {
        clients.and_then(|c| c.request(&Command::Status).ok())
    })
}

/// The daemon's sentence for the fault `bits`, asking `status` again every 20 ms until
/// it shows them: its status comes from a snapshot sent a moment after the cycle. After
/// 2 s (2000 cycles, half a recording's buffer) the recording goes on without it; `who`
/// names the one that did not say.
pub fn fault_sentence(
    bits: u32,
    who: &str,
    mut status: impl FnMut() -> Option<steady_ipc::DaemonStatus>,
) -> String {
    const PATIENCE: Duration = Duration::from_secs(2);
    let since = Instant::now();
    while since.elapsed() < PATIENCE {
        if let Some(s) = status()
            && s.result == RESULT_OK
            && s.fault_bits & bits == bits
        {
            return s.fault_reason.text();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    format!("(the {who}'s status did not show this fault within 2 s)")
}
