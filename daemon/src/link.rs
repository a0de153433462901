//! steadyd's side of the link to its client services (`steady_ipc::link`): a thread of
//! the loop's process that moves what the RT thread queues (telemetry, snapshots, replies,
//! timings, every cycle) onto the link, and the commands the client services took from it
//! to the RT thread; it feeds the black box, offers the plant's calibration, and keeps the
//! client services' process running. It maps no memory a client can touch: the link and
//! the plant's services live in the loop's own root.

use crate::blackbox::{BlackBox, Writer};
use crate::client_errors::ClientErrors;
use crate::command::{Envelope, Reply};
use crate::snapshot::Outbound;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use steady_ipc::gate::Gate;
use steady_ipc::link::{self, LinkCommand, LinkNames, LinkReply};
use steady_ipc::services::{self, BoxError};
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
) -> Result<(), BoxError> {
    let Outputs {
        blackbox: blackbox_writer,
        mut gate,
    } = outputs;
    let node = services::rt_node("steadyd-link")?;
    let l = LinkNames::new(&names);
    let plant_info = services::plant_info_subscriber(&node, &names)?;
    let commands_in = services::subscriber(&link::commands(&node, &l)?, link::COMMANDS_BUFFER)?;
    let replies_out = services::publisher(&link::replies(&node, &l)?)?;
    let telemetry_out = services::publisher(&link::telemetry(&node, &l)?)?;
    let snapshots_out = services::publisher(&link::snapshots(&node, &l)?)?;
    let timings_out = services::publisher(&link::timings(&node, &l)?)?;
    let cycles_out = services::publisher(&link::cycles(&node, &l)?)?;
    let ToRt {
        mut commands,
        calibrations,
        pinned_calibration_id,
    } = to_rt;
    let mut offer = CalibrationOffer {
        to_rt: calibrations,
        pinned: pinned_calibration_id,
    };
    let FromRt {
        mut outbound,
        mut replies,
        mut timings,
        cycles: mut cycle_records,
    } = from_rt;
    // The client services start once the link is there for them to open.
    gate.start()?;
    let _ = ready.send(());
    let model = PhantomModel::default();
    let mut blackbox = BlackBox::new();
    let mut last_fault = LastFault::default();
    let mut last_word = None;
    let mut errors = ClientErrors::default();
    loop {
        // Read before the queues are drained: all the RT thread sent is in them then.
        let done = rt_done.load(Ordering::Acquire);
        match services::latest_plant_info(&plant_info) {
            Ok(Some(info)) => offer.consider(&info),
            Ok(None) => {}
            Err(e) => errors.note("reading the plant's calibration", &e),
        }
        while let Ok(msg) = outbound.pop() {
            let sent = match msg {
                Outbound::Telemetry(t) => telemetry_out.send_copy(t),
                // The loop's last word goes after everything else it sent (below).
                Outbound::Snapshot(s) if s.protocol_version == 0 => {
                    last_word = Some(s);
                    Ok(0)
                }
                Outbound::Snapshot(s) => {
                    last_fault.observe(&s);
                    snapshots_out.send_copy(s)
                }
            };
            if let Err(e) = sent {
                errors.note("passing the loop's state to the client services", &e);
            }
        }
        while let Ok(record) = timings.pop() {
            if let Err(e) = timings_out.send_copy(record) {
                errors.note("passing a timing to the client services", &e);
            }
        }
        while let Ok(t) = cycle_records.pop() {
            blackbox_writer.send(blackbox.record(t, || last_fault.reason.clone()));
            if let Err(e) = cycles_out.send_copy(t) {
                errors.note("passing a cycle to the client services", &e);
            }
        }
        blackbox_writer.send(blackbox.tick(|| last_fault.reason.clone()));
        while let Ok(r) = replies.pop() {
            let (code, reason) = match r.result {
                Ok(()) => (result_code::OK, Reason::default()),
                Err(refusal) => (refusal.code(), Reason::from_display(&refusal)),
            };
            let reply = LinkReply {
                id: r.id,
                cycle: r.cycle,
                code,
                reason,
            };
            if let Err(e) = replies_out.send_copy(reply) {
                errors.note("passing a reply to the client services", &e);
            }
        }
        while let Some(c) =
            errors.received(commands_in.receive(), "a command from the client services")
        {
            let LinkCommand { id, request } = *c.payload();
            // Checked by the client services already; checked again, since this process
            // trusts nothing it did not check itself.
            let refused = match crate::request::command(&request, &model) {
                Ok(command) if !done => commands.push(Envelope { id, command }).err().map(|_| {
                    (
                        result_code::BUSY,
                        format!("the daemon is busy: {PENDING} commands pending; nothing done"),
                    )
                }),
                Ok(_) => Some((
                    result_code::NOT_TAKEN,
                    "the control loop ended before taking the command: not applied".into(),
                )),
                Err(refused) => Some((refused.code, refused.reason)),
            };
            if let Some((code, reason)) = refused {
                let _ = replies_out.send_copy(LinkReply {
                    id,
                    cycle: 0,
                    code,
                    reason: Reason::new(&reason),
                });
            }
        }
        errors.note_truncations();
        if done {
            // After every reply and cycle: the client services answer what is pending
            // once they see it.
            if let Some(s) = last_word.take()
                && let Err(e) = snapshots_out.send_copy(s)
            {
                errors.note("passing the loop's last word to the client services", &e);
            }
            break;
        }
        // Not while stopping: a new child would miss the last word.
        if !stop.load(Ordering::Relaxed) {
            gate.keep_running();
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    blackbox_writer.send(blackbox.flush(|| last_fault.reason.clone()));
    blackbox_writer.finish();
    // The loop's last word is on the link: the client services answer what is pending
    // and end.
    gate.finish(Duration::from_secs(2));
    Ok(())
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
