//! steadyd's side of the link to its client services (`steady_ipc::link`): a thread of
//! the loop's process that moves what the RT thread queues (telemetry, snapshots, replies,
//! timings, every cycle) onto the link, and the commands the client services took from it
//! to the RT thread; it feeds the black box, offers the plant's calibration, and keeps the
//! client services' process running. It maps no memory a client can touch: the link and
//! the plant's services live in the loop's own root.

use crate::blackbox::{BlackBox, Writer};
use crate::client_errors::ClientErrors;
use crate::command::{Envelope, Reply};
use crate::error::DaemonError;
use crate::request::Refused;
use crate::snapshot::{Outbound, Snapshot};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use steady_ipc::gate::Gate;
use steady_ipc::iceoryx2::port::publisher::Publisher;
use steady_ipc::iceoryx2::port::subscriber::Subscriber;
use steady_ipc::iceoryx2::prelude::Node;
use steady_ipc::link::{self, LinkCommand, LinkNames, LinkReply};
use steady_ipc::services::{self, Ipc};
use steady_ipc::timing::CycleRecord;
use steady_ipc::wakeup::{self, Fanout, WakeListener, Waker};
use steady_ipc::*;
use steady_model::{Calibration, PhantomModel};

/// Commands handed to the RT thread and not yet answered, at most: the RT thread takes
/// one a cycle, and its reply queue (as long) can never overflow.
pub const PENDING: usize = 64;

/// What the RT thread sends this thread, each through its own wait-free queue.
pub struct FromRt {
    pub outbound: rtrb::Consumer<Outbound>,
    /// The cycle's answer to each command, `PENDING` long: never full.
    pub replies: rtrb::Consumer<Reply>,
    pub timings: rtrb::Consumer<steady_ipc::timing::CycleRecord>,
    /// Every cycle, for the black box and the `cycles` stream.
    pub cycles: rtrb::Consumer<Telemetry>,
}

/// What this thread sends the RT thread.
pub struct ToRt {
    pub commands: rtrb::Producer<Envelope>,
    /// The plant's calibrations, checked, as (fingerprint, calibration).
    pub calibrations: rtrb::Producer<(u64, Calibration)>,
    /// Offer only this one ([plant] calibration_id).
    pub pinned_calibration_id: Option<u64>,
}

/// Where the link thread's work goes besides the link: the black box, and the client
/// services' process it keeps.
pub struct Outputs {
    pub blackbox: Writer,
    pub gate: Gate,
}

pub fn run(
    names: ServiceNames,
    to_rt: ToRt,
    from_rt: FromRt,
    outputs: Outputs,
    stop: Arc<AtomicBool>,
    rt_done: Arc<AtomicBool>,
    ready: std::sync::mpsc::SyncSender<()>,
) -> Result<(), DaemonError> {
    let Outputs { blackbox, mut gate } = outputs;
    let mut link = Link::new(Ports::open(&names)?, to_rt, from_rt, blackbox);
    // The client services start once the link is there for them to open.
    gate.start()?;
    let _ = ready.send(());
    loop {
        // Read before the queues are drained: all the RT thread sent is in them then.
        let done = rt_done.load(Ordering::Acquire);
        link.pass(done);
        if done {
            link.send_last_word();
            break;
        }
        // Not while stopping: a new child would miss the last word.
        if !stop.load(Ordering::Relaxed) {
            gate.keep_running();
        }
        link.wait();
    }
    link.finish();
    // The loop's last word is on the link: the client services answer what is pending
    // and end.
    gate.finish(Duration::from_secs(2));
    Ok(())
}

/// The link's ports, and the plant's PlantInfo, in the loop's own root.
struct Ports {
    plant_info: Subscriber<Ipc, PlantInfo, ()>,
    commands_in: Subscriber<Ipc, LinkCommand, ()>,
    replies_out: Publisher<Ipc, LinkReply, ()>,
    telemetry_out: Publisher<Ipc, Telemetry, ()>,
    snapshots_out: Publisher<Ipc, Snapshot, ()>,
    timings_out: Publisher<Ipc, CycleRecord, ()>,
    cycles_out: Publisher<Ipc, Telemetry, ()>,
    /// The client services put a command on the link.
    commands_wake: WakeListener,
    /// The RT thread answered a command.
    replied: WakeListener,
    /// Tells the client services replies and their snapshots are on the link.
    replies_wake: Waker,
    /// Last: dropped after its ports.
    _node: Node<Ipc>,
}

impl Ports {
    fn open(names: &ServiceNames) -> Result<Self, IpcError> {
        let node = services::rt_node("steadyd-link")?;
        let l = LinkNames::new(names);
        Ok(Self {
            plant_info: services::plant_info_subscriber(&node, names)?,
            commands_in: services::subscriber(&link::commands(&node, &l)?, link::COMMANDS_BUFFER)?,
            replies_out: services::publisher(&link::replies(&node, &l)?)?,
            telemetry_out: services::publisher(&link::telemetry(&node, &l)?)?,
            snapshots_out: services::publisher(&link::snapshots(&node, &l)?)?,
            timings_out: services::publisher(&link::timings(&node, &l)?)?,
            cycles_out: services::publisher(&link::cycles(&node, &l)?)?,
            commands_wake: WakeListener::on(
                &wakeup::served_event(&node, &l.commands, Fanout::PAIR)?,
                &l.commands,
            )?,
            replied: WakeListener::new(&node, &l.replied)?,
            replies_wake: Waker::on(
                &wakeup::served_event(&node, &l.replies, Fanout::PAIR)?,
                &l.replies,
            )?,
            _node: node,
        })
    }
}

/// The link thread's state between passes.
struct Link {
    ports: Ports,
    commands: rtrb::Producer<Envelope>,
    offer: CalibrationOffer,
    from_rt: FromRt,
    blackbox_writer: Writer,
    blackbox: BlackBox,
    last_fault: LastFault,
    /// The loop's last word, sent after everything else it sent.
    last_word: Option<Snapshot>,
    errors: ClientErrors,
    model: PhantomModel,
    /// The cycle of the last reply passed, until its snapshot is passed too (the client
    /// services answer once they have both).
    reply_cycle: Option<u64>,
    /// Replies or their snapshots passed since the client services were last told.
    to_tell: bool,
}

/// The longest this thread sleeps with nothing woken: the telemetry and the black box
/// are passed on within it.
const PASS_EVERY: Duration = Duration::from_millis(1);

impl Link {
    fn new(ports: Ports, to_rt: ToRt, from_rt: FromRt, blackbox_writer: Writer) -> Self {
        Self {
            ports,
            commands: to_rt.commands,
            offer: CalibrationOffer {
                to_rt: to_rt.calibrations,
                pinned: to_rt.pinned_calibration_id,
            },
            from_rt,
            blackbox_writer,
            blackbox: BlackBox::new(),
            last_fault: LastFault::default(),
            last_word: None,
            errors: ClientErrors::default(),
            model: PhantomModel::default(),
            reply_cycle: None,
            to_tell: false,
        }
    }

    /// Sleeps until the client services send a command or the RT thread answers one, or
    /// for one period at most.
    fn wait(&mut self) {
        let deadline = steady_rt::now_ns() + PASS_EVERY.as_nanos() as i64;
        let ports = &self.ports;
        if let Err(e) = wakeup::wait_any(&[&ports.commands_wake, &ports.replied], deadline) {
            self.errors.note("waiting for a command", &e);
            std::thread::sleep(PASS_EVERY);
        }
    }

    /// One wake-up for the replies and snapshots of a pass.
    fn tell_client_services(&mut self) {
        if std::mem::take(&mut self.to_tell)
            && let Err(e) = self.ports.replies_wake.wake()
        {
            self.errors.note("waking the client services", &e);
        }
    }

    /// Everything the RT thread queued onto the link and the black box, then the client
    /// services' commands to the RT thread (none taken once it is `done`).
    fn pass(&mut self, done: bool) {
        match services::latest_plant_info(&self.ports.plant_info) {
            Ok(Some(info)) => self.offer.consider(&info),
            Ok(None) => {}
            Err(e) => self.errors.note("reading the plant's calibration", &e),
        }
        self.pass_outbound();
        while let Ok(record) = self.from_rt.timings.pop() {
            let sent = self.ports.timings_out.send_copy(record);
            self.errors
                .check(sent, "passing a timing to the client services");
        }
        self.pass_cycles();
        self.pass_replies();
        self.take_commands(done);
        self.tell_client_services();
        self.errors.note_truncations();
    }

    /// Telemetry and snapshots; the loop's last word is held back (`send_last_word`).
    fn pass_outbound(&mut self) {
        while let Ok(msg) = self.from_rt.outbound.pop() {
            let sent = match msg {
                Outbound::Telemetry(t) => self.ports.telemetry_out.send_copy(t),
                Outbound::Snapshot(s) if s.protocol_version == 0 => {
                    self.last_word = Some(s);
                    Ok(0)
                }
                Outbound::Snapshot(s) => {
                    self.last_fault.observe(&s);
                    if self.reply_cycle.is_some_and(|c| s.cycle >= c) {
                        self.reply_cycle = None;
                        self.to_tell = true;
                    }
                    self.ports.snapshots_out.send_copy(s)
                }
            };
            self.errors
                .check(sent, "passing the loop's state to the client services");
        }
    }

    /// Every cycle to the black box and the link; then the black box's clock.
    fn pass_cycles(&mut self) {
        let reason = || self.last_fault.reason.clone();
        while let Ok(t) = self.from_rt.cycles.pop() {
            self.blackbox_writer.send(self.blackbox.record(t, reason));
            let sent = self.ports.cycles_out.send_copy(t);
            self.errors
                .check(sent, "passing a cycle to the client services");
        }
        self.blackbox_writer.send(self.blackbox.tick(reason));
    }

    fn pass_replies(&mut self) {
        while let Ok(r) = self.from_rt.replies.pop() {
            self.reply_cycle = self.reply_cycle.max(Some(r.cycle));
            self.to_tell = true;
            let (code, reason) = match r.result {
                Ok(()) => (result_code::OK, Reason::default()),
                Err(refusal) => (refusal.code(), Reason::from_display(&refusal)),
            };
            let sent = self.ports.replies_out.send_copy(LinkReply {
                id: r.id,
                cycle: r.cycle,
                code,
                reason,
            });
            self.errors
                .check(sent, "passing a reply to the client services");
        }
    }

    /// Each command the client services took, to the RT thread, or refused at once.
    fn take_commands(&mut self, done: bool) {
        while let Some(c) = self.errors.received(
            self.ports.commands_in.receive(),
            "a command from the client services",
        ) {
            let LinkCommand { id, request } = *c.payload();
            if let Err(refused) = self.hand_over(id, &request, done) {
                self.to_tell = true;
                let _ = self.ports.replies_out.send_copy(LinkReply {
                    id,
                    cycle: 0,
                    code: refused.code,
                    reason: Reason::new(&refused.reason),
                });
            }
        }
    }

    /// Checked by the client services already; checked again, since this process trusts
    /// nothing it did not check itself.
    fn hand_over(&mut self, id: u64, request: &DaemonRequest, done: bool) -> Result<(), Refused> {
        let command = crate::request::command(request, &self.model)?;
        if done {
            return Err(Refused::not_taken());
        }
        self.commands
            .push(Envelope { id, command })
            .map_err(|_| Refused::busy())
    }

    /// After every reply and cycle: the client services answer what is pending once they
    /// see it.
    fn send_last_word(&mut self) {
        if let Some(s) = self.last_word.take() {
            let sent = self.ports.snapshots_out.send_copy(s);
            self.errors
                .check(sent, "passing the loop's last word to the client services");
        }
    }

    fn finish(mut self) {
        let reason = || self.last_fault.reason.clone();
        self.blackbox_writer.send(self.blackbox.flush(reason));
        self.blackbox_writer.finish();
    }
}

/// The last fault's sentence, kept past a reset: the black box closes 250 cycles after
/// its fault, by when a quick reset has cleared the snapshot's.
#[derive(Default)]
struct LastFault {
    cycle: u64,
    reason: String,
}

impl LastFault {
    fn observe(&mut self, s: &crate::snapshot::Snapshot) {
        // The RT thread's last word carries only the final cycle count.
        if s.protocol_version != 0 && s.fault_cycle != 0 && s.fault_cycle != self.cycle {
            self.cycle = s.fault_cycle;
            self.reason = s.fault_reason.text();
        }
    }
}

/// A plant's published calibration, checked and passed to the RT thread (which adopts it
/// while the arm is not driven), or refused: one line either way.
struct CalibrationOffer {
    to_rt: rtrb::Producer<(u64, Calibration)>,
    pinned: Option<u64>,
}

impl CalibrationOffer {
    fn consider(&mut self, info: &PlantInfo) {
        let id = info.calibration_id;
        match info.calibration() {
            Err(e) => eprintln!("steadyd: refused the plant's calibration: {e}"),
            Ok(_) if self.pinned.is_some_and(|pin| pin != id) => eprintln!(
                "steadyd: refused the plant's calibration {id:#018x}: [plant] calibration_id pins {:#018x}",
                self.pinned.unwrap_or_default()
            ),
            Ok(calibration) => {
                eprintln!(
                    "steadyd: the plant's calibration {id:#018x} ({}), adopted while the arm is not driven",
                    if info.backend == plant_backend::HARDWARE {
                        "hardware"
                    } else {
                        "simulation"
                    }
                );
                if self.to_rt.push((id, calibration)).is_err() {
                    eprintln!("steadyd: the RT thread did not take the plant's calibration");
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The soak resets an injected fault within 250 cycles: the black box, closed after
    /// that, still names the fault (its line said "fault at cycle N ()").
    #[test]
    fn a_reset_before_the_black_box_closes_keeps_the_faults_reason() {
        let mut last = LastFault::default();
        let mut s = crate::snapshot::Snapshot {
            protocol_version: steady_ipc::PROTOCOL_VERSION,
            ..Default::default()
        };
        s.fault_cycle = 5000;
        s.fault_reason = Reason::new("no encoder sample for 40 ms");
        last.observe(&s);
        s.fault_cycle = 0;
        s.fault_reason = Reason::new("");
        last.observe(&s);
        assert_eq!(last.reason, "no encoder sample for 40 ms");
    }
}
