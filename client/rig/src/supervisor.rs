//! `steadyctl up`'s supervision: refuse a prefix that already has a steadyd or a plant,
//! start both, say "up" only once steadyd answers and controls, then keep the pair
//! running: a plant that dies is replaced (at most `max_plant_restarts` in
//! `restart_window`), the daemon stays up, faulted with its reason, and the user is told
//! the fault and the command that clears it; a daemon that dies ends the session.

use crate::LaunchError;
use crate::launcher::{ArmState, Children, Launch, check_binaries, resume_args};
use std::collections::VecDeque;
use std::process::ExitStatus;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use steady_ipc::IpcError;
use steady_ipc::client::Clients;
use steady_ipc::{
    Command, DaemonStatus, Mode, PlantStatus, ServiceNames, fault_bits, plant_request, services,
};

pub struct Supervision {
    /// Plant restarts allowed within `restart_window`; one more crash ends the session.
    pub max_plant_restarts: usize,
    pub restart_window: Duration,
    /// How long steadyd has to answer and leave Waiting after it is started.
    pub confirm_timeout: Duration,
}

/// Each roles' instance lock, with the binary that holds it.
const ROLES: [(&str, &str); 2] = [("steadyd", "steadyd"), ("plant", "steady-plant")];

/// How often the supervisor asks the daemon and the plant for their status.
const POLL: Duration = Duration::from_millis(100);
/// How long one status request may take.
const ANSWER: Duration = Duration::from_millis(300);
/// How often the supervisor looks at its children and at Ctrl-C.
const CHECK: Duration = Duration::from_millis(10);

/// One round of the poller's requests.
struct Polled {
    plant: Option<PlantStatus>,
    daemon: Result<DaemonStatus, IpcError>,
}

/// Asks the plant and the daemon for their status every `POLL`, on a thread of its own
/// (ended with the process: a request that hangs holds nothing up).
struct Poller {
    rounds: std::sync::mpsc::Receiver<Polled>,
    ended: AtomicBool,
}

impl Poller {
    fn start(names: ServiceNames) -> Self {
        let (tx, rounds) = std::sync::mpsc::channel();
        let started = std::thread::Builder::new()
            .name("up-status".into())
            .spawn(move || {
                // Until the client can be made (the root may not be there yet).
                let clients = loop {
                    match Clients::new(&names, ANSWER) {
                        Ok(c) => break c,
                        Err(e) => {
                            let said = Polled {
                                plant: None,
                                daemon: Err(e),
                            };
                            if tx.send(said).is_err() {
                                return;
                            }
                            std::thread::sleep(POLL);
                        }
                    }
                };
                loop {
                    let plant = clients.plant(plant_request::STATUS, [0.0; 6]).ok();
                    let daemon = clients.request(&Command::Status);
                    if tx.send(Polled { plant, daemon }).is_err() {
                        return;
                    }
                    std::thread::sleep(POLL);
                }
            });
        if let Err(e) = started {
            eprintln!(
                "steadyctl: cannot start the status thread ({e}): the session is not watched"
            );
        }
        Self {
            rounds,
            ended: AtomicBool::new(false),
        }
    }

    /// The next round that came, if one did; never waits. A poller that ended is said
    /// once (the session goes on, unwatched).
    fn next(&self) -> Option<Polled> {
        match self.rounds.try_recv() {
            Ok(polled) => Some(polled),
            Err(std::sync::mpsc::TryRecvError::Empty) => None,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                if !self.ended.swap(true, Ordering::Relaxed) {
                    eprintln!("steadyctl: the status thread ended: faults are no longer told");
                }
                None
            }
        }
    }
}

/// Runs the pair until `stop` (Ok: both stopped) or until the session cannot go on.
pub fn up(launch: &Launch, s: &Supervision, stop: &AtomicBool) -> Result<(), LaunchError> {
    check_binaries()?;
    let names = ServiceNames::new(&launch.prefix)?;
    // Before anything starts: a second plant on a running prefix takes the running
    // daemon's commands, and its daemon is refused only after that.
    for (role, name) in ROLES {
        if services::instance_running(&names, role).map_err(|e| LaunchError::Ipc(e.to_string()))? {
            return Err(LaunchError::AlreadyRunning {
                name,
                prefix: launch.prefix.clone(),
            });
        }
    }
    let mut children = launch.start()?;
    // Every status request on a thread of its own: a daemon or plant that does not answer
    // (or an iceoryx2 call that hangs) never delays seeing a child's death or Ctrl-C.
    let poller = Poller::start(names.clone());
    let result = match confirm(&poller, &mut children, s.confirm_timeout, stop) {
        Ok(true) => {
            eprintln!(
                "steadyctl: plant and daemon up under prefix '{}' (steadyd controlling); \
                 Ctrl-C stops both",
                launch.prefix
            );
            Supervisor::new(launch, s, &poller).run(&mut children, stop)
        }
        Ok(false) => Ok(()),
        Err(e) => Err(e),
    };
    // The daemon first, so that it ramps to zero while the plant still listens.
    children.stop();
    if result.is_ok() {
        eprintln!("steadyctl: stopped both");
    }
    result
}

/// Until steadyd answers and has left Waiting (it has the plant's samples): Ok(true), or
/// Ok(false) if `stop` came first.
fn confirm(
    poller: &Poller,
    children: &mut Children,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<bool, LaunchError> {
    let since = Instant::now();
    let mut last = "no answer from steadyd".to_string();
    while since.elapsed() < timeout {
        if stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        if let Some((name, status)) = children.exited() {
            return Err(LaunchError::ExitedAtStart { name, status });
        }
        while let Some(polled) = poller.next() {
            match polled.daemon {
                Ok(st) if st.mode != Mode::Waiting as u32 => return Ok(true),
                Ok(_) => last = "steadyd answers, still waiting for the plant".into(),
                Err(e) => last = e.to_string(),
            }
        }
        std::thread::sleep(CHECK);
    }
    Err(LaunchError::NotConfirmed {
        limit_s: timeout.as_secs(),
        last,
    })
}

struct Supervisor<'a> {
    launch: &'a Launch,
    s: &'a Supervision,
    poller: &'a Poller,
    /// Where the plant's arm was and what it carried, as it last answered.
    arm: Option<ArmState>,
    restarts: VecDeque<Instant>,
    restarts_total: u32,
    /// The daemon's plant restart count the replacement plant will raise it to.
    awaiting_plant: Option<u32>,
    last_status: Option<DaemonStatus>,
    /// The fault (its cycle) already told, and whether its recovery is still to be told.
    told_fault: Option<u64>,
    recovery_due: bool,
}

impl<'a> Supervisor<'a> {
    fn new(launch: &'a Launch, s: &'a Supervision, poller: &'a Poller) -> Self {
        Self {
            launch,
            s,
            poller,
            arm: None,
            restarts: VecDeque::new(),
            restarts_total: 0,
            awaiting_plant: None,
            last_status: None,
            told_fault: None,
            recovery_due: false,
        }
    }

    fn run(&mut self, children: &mut Children, stop: &AtomicBool) -> Result<(), LaunchError> {
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            if let Ok(Some(status)) = children.daemon.try_wait() {
                return Err(LaunchError::DaemonExited(status));
            }
            if let Ok(Some(status)) = children.plant.try_wait() {
                self.replace_plant(children, status)?;
            }
            while let Some(polled) = self.poller.next() {
                self.observe(children, polled);
            }
            std::thread::sleep(CHECK);
        }
    }

    /// A new plant for one that exited, unless the restarts in the window are used up.
    fn replace_plant(
        &mut self,
        children: &mut Children,
        status: ExitStatus,
    ) -> Result<(), LaunchError> {
        let now = Instant::now();
        while self
            .restarts
            .front()
            .is_some_and(|t| now.duration_since(*t) > self.s.restart_window)
        {
            self.restarts.pop_front();
        }
        if self.restarts.len() >= self.s.max_plant_restarts {
            return Err(LaunchError::PlantRestartsExhausted {
                status,
                restarts: self.restarts.len(),
                window_s: self.s.restart_window.as_secs(),
                daemon: self
                    .last_status
                    .as_ref()
                    .map_or("no status".into(), describe),
            });
        }
        let (args, at) = match &self.arm {
            Some(arm) => {
                let args = resume_args(arm);
                let at = if args.iter().any(|a| a == "--q0") {
                    format!(
                        "at the old arm's pose q = [{:.3}, {:.3}, {:.3}] rad",
                        arm.q_rad[0], arm.q_rad[1], arm.q_rad[2]
                    )
                } else {
                    "at rest at the default pose (the old pose is outside the joint limits)".into()
                };
                (args, format!("{at} with {} kg", arm.payload_kg))
            }
            None => (
                Vec::new(),
                "as first started (the old arm was never seen)".into(),
            ),
        };
        children.plant = self.launch.spawn_plant_with(args)?;
        self.restarts.push_back(now);
        self.restarts_total += 1;
        self.awaiting_plant = Some(self.last_status.map_or(0, |s| s.plant_restarts) + 1);
        eprintln!(
            "steadyctl: steady-plant exited ({status}); started a new one {at} (restart {}; {} \
             of at most {} within {} s)",
            self.restarts_total,
            self.restarts.len(),
            self.s.max_plant_restarts,
            self.s.restart_window.as_secs()
        );
        Ok(())
    }

    /// The plant's arm remembered; the daemon's faults and their clearing told once each.
    fn observe(&mut self, children: &mut Children, polled: Polled) {
        if matches!(children.plant.try_wait(), Ok(None))
            && let Some(p) = &polled.plant
        {
            self.arm = Some(ArmState::from(p));
        }
        let Ok(st) = polled.daemon else {
            return;
        };
        self.last_status = Some(st);
        if self.awaiting_plant.is_some_and(|n| st.plant_restarts >= n) {
            self.awaiting_plant = None;
            eprintln!("steadyctl: steadyd sees the new plant");
        }
        if st.mode == Mode::Fault as u32 {
            if self.told_fault != Some(st.fault_cycle) {
                self.told_fault = Some(st.fault_cycle);
                self.recovery_due = true;
                eprintln!(
                    "steadyctl: steadyd FAULT at cycle {}: {}; the arm is not driven",
                    st.fault_cycle,
                    describe(&st)
                );
            }
            // A reset before the new plant is seen would be refused (or latch again).
            if self.recovery_due && self.awaiting_plant.is_none() {
                self.recovery_due = false;
                eprintln!(
                    "steadyctl: to recover, remove the cause, then run `steadyctl reset --prefix \
                     {}`",
                    self.launch.prefix
                );
            }
        } else if self.told_fault.take().is_some() {
            self.recovery_due = false;
            eprintln!(
                "steadyctl: fault cleared; steadyd {}",
                Mode::from_u32(st.mode).map_or("in an unknown mode", Mode::name)
            );
        }
    }
}

/// The daemon's mode, its faults and their reason, in one line.
fn describe(s: &DaemonStatus) -> String {
    let mode = Mode::from_u32(s.mode).map_or("unknown mode", Mode::name);
    let faults = fault_bits::describe(s.fault_bits);
    if faults.is_empty() {
        return mode.to_string();
    }
    format!("{mode}, {}: {}", faults.join(", "), s.fault_reason.text())
}
