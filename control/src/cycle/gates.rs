//! What a reset and pHRI-on require of the arm as it is now: a reset is refused while what
//! faulted it would latch again at once; pHRI starts only from a settled hold, where the
//! learned force carries the load on the arm now (docs/control.md, "Resets and pHRI").

use super::command::{ResetBlocked, Unsettled};
use super::control_cycle::ControlCycle;
use super::mode::Mode;
use super::plant_period::Verdict;
use crate::ControlOutput;

/// The force the spring may still carry when the hand lets go of the hold: with pHRI on
/// nothing else holds it, and the tool drifts at F / Dm (1.6 mm/s at Table I's 12.4 N s/m).
/// 0.5 mm of hold error at Table I's 38.44 N/m, the accuracy the tests call converged.
pub const SETTLE_FORCE_N: f64 = 0.02;
/// How long the hold must have been settled: half of Git's 1 s time constant at Table I,
/// so a force that is only passing through zero is not taken for a learned one.
pub const SETTLE_S: f64 = 0.5;

impl ControlCycle {
    /// Why a reset at `now_ns` would fault again at once, if it would.
    pub(super) fn reset_blocked(&self, now_ns: i64) -> Option<ResetBlocked> {
        let silent_ns = self.hold.silent_ns(now_ns);
        if silent_ns >= self.hold.timeout_ns() {
            return Some(ResetBlocked::PlantSilent { silent_ns });
        }
        if let Some((plant_id, plant_lockstep)) = self.watch.last_plant() {
            if plant_id != self.calibration_id {
                return Some(ResetBlocked::Calibration {
                    plant_id,
                    adopted_id: self.calibration_id,
                });
            }
            if plant_lockstep != self.lockstep {
                return Some(ResetBlocked::PlantClock { plant_lockstep });
            }
        }
        if let Verdict::Mismatch { plant_period_ns } = self.watch.period_verdict() {
            return Some(ResetBlocked::PlantPeriod {
                plant_period_ns,
                period_ns: self.period.ns(),
            });
        }
        let out = self.last_output.as_ref()?;
        if !(out.x_m.iter().chain(out.xdot_m_per_s.iter())).all(|v| v.is_finite())
            || out.flags.invalid_measurement
        {
            return Some(ResetBlocked::NonFinite);
        }
        let (joint, fraction) = self.heat.hottest();
        if fraction >= super::control_cycle::MOTOR_WARM_FRACTION {
            let t = self.heat.thermal();
            return Some(ResetBlocked::MotorHot {
                joint,
                winding_c: self.heat.winding_c()[joint],
                warn_c: t.ambient_c
                    + super::control_cycle::MOTOR_WARM_FRACTION * t.allowed_rise_k(),
            });
        }
        let l = self.monitor.limits();
        if let Some(axis) =
            (0..3).find(|&i| out.x_m[i] < l.workspace_min_m[i] || out.x_m[i] > l.workspace_max_m[i])
        {
            return Some(ResetBlocked::OutsideBox {
                axis,
                x_m: out.x_m[axis],
            });
        }
        let speed_m_per_s = out.xdot_m_per_s.norm();
        if speed_m_per_s > l.speed_max_m_per_s {
            return Some(ResetBlocked::Moving {
                speed_m_per_s,
                limit_m_per_s: l.speed_max_m_per_s,
            });
        }
        None
    }

    /// This step held still with the spring carrying (almost) nothing: u holds the load.
    pub(super) fn settled(&self, output: &ControlOutput) -> bool {
        self.status.mode == Mode::Holding
            && !output.flags.phri_enabled
            && !output.flags.startup_active
            // Every step of the window: an oscillation or a move passing through zero
            // force does not count. No speed bound: through encoder counts a still arm's
            // velocity reads 5-20 mm/s of quantisation, which refused every request.
            && self.spring_force_n(output) <= SETTLE_FORCE_N
    }

    /// pHRI may start: holding, and settled for the last `SETTLE_S`.
    pub(super) fn phri_gate(&self) -> Result<(), Unsettled> {
        if self.status.mode != Mode::Holding {
            return Err(Unsettled::NotHolding {
                mode: self.status.mode,
            });
        }
        let needed = self.period.periods_in(SETTLE_S);
        if self.settled_steps >= needed {
            return Ok(());
        }
        let force_n = self
            .last_output
            .as_ref()
            .map_or(0.0, |o| self.spring_force_n(o));
        Err(Unsettled::Spring {
            force_n,
            max_force_n: SETTLE_FORCE_N,
            settle_s: SETTLE_S,
        })
    }

    /// |gamma Km (x_d - x)|: the share of the load the learned term does not carry.
    fn spring_force_n(&self, output: &ControlOutput) -> f64 {
        let config = self.controller.config();
        (config
            .gains
            .stiffness_n_per_m()
            .component_mul(&output.error_m)
            * config.git.gamma())
        .norm()
    }
}
