//! A stop (SIGINT, SIGTERM) ends the cycle within a bound whatever the plant does: no
//! plant, a plant gone silent, a live plant, a slow one, a stop during a fault's ramp
//!. The stale timeout here is the largest the config takes, 1 s: the
//! stop must not wait for it.

use crate::common::cycle_rig::*;
use steady_control::cycle::*;

/// The largest stale timeout a config may set.
const TIMEOUT_NS: i64 = 1_000_000_000;

struct Rig(CycleRig);

impl Rig {
    fn new() -> Self {
        Self(CycleRig::new(CycleConfig {
            stale_timeout_ns: TIMEOUT_NS,
            ..cycle_config(true)
        }))
    }

    /// One cycle `dt_ns` after the last, with a sample or not.
    fn step(
        &mut self,
        answered: bool,
        stop: bool,
        dt_ns: i64,
        command: Option<Command>,
    ) -> CycleOutput {
        self.0.step_after(dt_ns, answered, command, stop)
    }

    /// A live plant for `cycles` cycles: the arm is holding.
    fn hold(&mut self, cycles: usize) {
        for _ in 0..cycles {
            self.step(true, false, PERIOD_NS, None);
        }
        assert_eq!(self.0.cycle.status().mode, Mode::Holding);
    }

    /// Stop cycles until the cycle finishes, `answered(i)` saying whether the plant answers
    /// stop cycle i; returns the cycle (from 1) that finished and the |tau| sent per cycle.
    fn stop_until_finished(
        &mut self,
        dt_ns: i64,
        answered: impl Fn(usize) -> bool,
    ) -> (usize, Vec<f64>) {
        let mut torques = Vec::new();
        for i in 0..5000 {
            let o = self.step(answered(i), true, dt_ns, None);
            assert_eq!(o.mode, Mode::ShuttingDown);
            if let Some(a) = o.actuation {
                torques.push(a.tau_nm.norm());
            }
            if o.finished {
                let a = o.actuation.expect("a last command");
                assert!(a.last, "the last command is FINAL");
                assert_eq!(a.dac_codes, [0; 3], "the last command is zero");
                return (i + 1, torques);
            }
        }
        panic!("the stop never finished");
    }
}

/// Cycles the stop's ramp takes at 1 kHz.
fn stop_ramp_cycles() -> usize {
    (STOP_RAMP_S / 1e-3).round() as usize
}

#[test]
fn a_stop_with_no_plant_ever_ends_in_its_first_cycle() {
    let mut r = Rig::new();
    for _ in 0..100 {
        r.step(false, false, PERIOD_NS, None);
    }
    let (cycles, _) = r.stop_until_finished(PERIOD_NS, |_| false);
    assert_eq!(cycles, 1);
}

#[test]
fn a_stop_with_a_silent_plant_ends_after_a_few_silent_periods_not_the_stale_timeout() {
    let mut r = Rig::new();
    r.hold(3000);
    // The plant stops answering; the stop comes 2 ms later (well inside the 1 s timeout,
    // so no stale fault yet).
    r.step(false, false, PERIOD_NS, None);
    r.step(false, false, PERIOD_NS, None);
    assert_eq!(r.0.cycle.status().mode, Mode::Holding);
    let (cycles, _) = r.stop_until_finished(PERIOD_NS, |_| false);
    // Silent for STOP_SILENT_PERIODS periods (2 before the stop): 3 stop cycles. Before the
    // fix it waited for the whole stale timeout: 998 cycles.
    assert_eq!(cycles, STOP_SILENT_PERIODS as usize - 2);
}

#[test]
fn a_plant_that_goes_silent_during_the_stop_ends_it_a_few_periods_later() {
    let mut r = Rig::new();
    r.hold(3000);
    let (cycles, _) = r.stop_until_finished(PERIOD_NS, |i| i < 10);
    assert_eq!(cycles, 10 + STOP_SILENT_PERIODS as usize);
}

#[test]
fn a_stop_with_a_live_plant_ramps_out_over_stop_ramp_s_without_a_jump() {
    let mut r = Rig::new();
    r.hold(3000);
    let (cycles, torques) = r.stop_until_finished(PERIOD_NS, |_| true);
    // STOP_RAMP_S at the period, far shorter than the fault ramp steadyd configures.
    let n = stop_ramp_cycles();
    assert_eq!(cycles, n);
    assert!(n < steady_control::cycle::defaults::RAMP_CYCLES as usize);
    let start = torques[0] / (1.0 - 1.0 / n as f64);
    assert!(start > 0.1, "a holding torque to ramp: {start} N m");
    // Each cycle lowers |tau| by about 1/n of the holding torque, never more than twice that.
    for w in torques.windows(2) {
        assert!(w[1] <= w[0] + 1e-9, "the torque rose during the stop");
        assert!(
            w[0] - w[1] <= 2.0 * start / n as f64,
            "a jump of {} N m",
            w[0] - w[1]
        );
    }
}

#[test]
fn a_stop_during_a_fault_ramp_finishes_at_the_stop_rate() {
    let mut r = Rig::new();
    r.hold(3000);
    // A fault: the plant restarts (its seq goes back).
    r.0.seq = 0;
    r.step(true, false, PERIOD_NS, None);
    assert_eq!(r.0.cycle.status().mode, Mode::Fault);
    for _ in 0..20 {
        r.step(true, false, PERIOD_NS, None);
    }
    // 179 cycles of the fault ramp left at 1/200; the stop takes what is left at 1/50.
    let (cycles, _) = r.stop_until_finished(PERIOD_NS, |_| true);
    assert!(cycles <= stop_ramp_cycles(), "{cycles} cycles");
}

#[test]
fn a_slow_plant_cannot_hold_a_stop_past_its_deadline() {
    let mut r = Rig::new();
    r.hold(3000);
    // A lockstep plant answering every 20 ms: 50 ramp cycles would take 1 s.
    let (cycles, _) = r.stop_until_finished(20 * PERIOD_NS, |_| true);
    let deadline_cycles = (STOP_DEADLINE_S / 0.02).round() as usize;
    assert_eq!(cycles, deadline_cycles + 1);
}

#[test]
fn status_is_answered_while_stopping_and_other_commands_are_refused() {
    let mut r = Rig::new();
    r.hold(3000);
    let o = r.step(true, true, PERIOD_NS, Some(Command::Status));
    assert_eq!(o.reply, Some(Ok(())));
    let o = r.step(true, true, PERIOD_NS, Some(Command::Hold));
    assert_eq!(o.reply, Some(Err(Refusal::ShuttingDown)));
}
