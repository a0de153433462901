//! Commands at the cycle's start: the mode decides what is refused, the limits what is
//! out of range; a refusal changes nothing.

use super::command::{Command, GainsChange, Refusal};
use super::control_cycle::ControlCycle;
use super::limits::CommandLimits;
use super::mode::Mode;
use crate::{
    ConcaveSquare, ControlError, ControllerConfig, GitConfig, ImpedanceGains, SetPoint,
    StandardReference, Transition,
};
use nalgebra::Vector3;
use steady_model::validate::InvalidValue;

impl ControlCycle {
    /// Applies a command at the cycle's start. Mode checks live here, where the mode is
    /// known; ranges are checked against the limits after merging with running values.
    pub(super) fn apply(&mut self, command: Command, now_ns: i64) -> Result<(), Refusal> {
        let in_fault = self.status.mode == Mode::Fault;
        let phri_enabled = self.controller.phri_enabled();
        match command {
            Command::Status => Ok(()),
            Command::ResetFault => self.reset(in_fault, now_ns),
            _ if in_fault => Err(Refusal::FaultLatched),
            _ if self.stopping => Err(Refusal::ShuttingDown),
            Command::PhriOn => self.phri_on(),
            Command::PhriOff if !phri_enabled => Err(Refusal::PhriAlreadyOff),
            Command::PhriOff => {
                self.controller.set_phri_enabled(false);
                Ok(())
            }
            Command::LearnOn | Command::LearnOff => {
                let on = command == Command::LearnOn;
                self.controller.learner_mut().set_enabled(on);
                Ok(())
            }
            Command::SetGains(change) => self.set_gains(&change),
            // Each of these moves the reference or the learned force under the user's hand.
            _ if phri_enabled => Err(Refusal::PhriOn {
                command: moves_under_the_hand(&command),
            }),
            Command::Hold => {
                self.controller.hold();
                Ok(())
            }
            Command::SetPoint { target_m, over_s } => {
                self.set_point(target_m, over_s.unwrap_or(0.0))
            }
            Command::Track { radius_m, period_s } => self.track(radius_m, period_s),
            Command::LearnReset => self.learn_reset(),
            Command::LearnLoad(u_n) => self.learn_load(u_n),
        }
    }

    fn phri_on(&mut self) -> Result<(), Refusal> {
        // Only from a settled hold: with x_d := x nothing but u holds the tool, so u must
        // be the weight on the arm now (a removed tool would float away).
        if !self.controller.phri_enabled() {
            self.phri_gate().map_err(Refusal::PhriUnsettled)?;
        }
        self.controller.set_phri_enabled(true);
        Ok(())
    }

    fn set_point(&mut self, target_m: Vector3<f64>, over_s: f64) -> Result<(), Refusal> {
        let over_s = self.limits.transition_s(over_s)?;
        let c = &mut self.controller;
        let from = c.hold_point_m().copied().unwrap_or(self.status.set_point_m);
        let running = c.config();
        self.combination.transition(
            &from,
            &target_m,
            over_s,
            &running.gains,
            running.git.gamma(),
        )?;
        let reference = if over_s > 0.0 {
            StandardReference::Transition(Transition::new(from, target_m, over_s).map_err(invalid)?)
        } else {
            StandardReference::SetPoint(SetPoint(target_m))
        };
        c.set_reference(reference);
        self.status.set_point_m = target_m;
        Ok(())
    }

    fn track(&mut self, radius_m: f64, period_s: f64) -> Result<(), Refusal> {
        self.limits.track(radius_m, period_s)?;
        let square = ConcaveSquare::new(radius_m, period_s, Vector3::zeros()).map_err(invalid)?;
        let running = self.controller.config();
        self.combination
            .square(&square, &running.gains, running.git.gamma())?;
        self.controller
            .set_reference(StandardReference::ConcaveSquare(square));
        Ok(())
    }

    fn learn_reset(&mut self) -> Result<(), Refusal> {
        let c = &mut self.controller;
        let running = c.config();
        let change = -c.learner().learned_force_n();
        self.combination
            .learned_force_step(&change, &running.gains, running.git.gamma())?;
        c.learner_mut().reset();
        Ok(())
    }

    fn learn_load(&mut self, u_n: Vector3<f64>) -> Result<(), Refusal> {
        let c = &mut self.controller;
        let running = c.config();
        self.limits.learned_force(&u_n, running.git.bound_n())?;
        let change = u_n - c.learner().learned_force_n();
        self.combination
            .learned_force_step(&change, &running.gains, running.git.gamma())?;
        c.learner_mut().set_learned_force_n(u_n).map_err(invalid)
    }

    fn set_gains(&mut self, change: &GainsChange) -> Result<(), Refusal> {
        let c = &mut self.controller;
        let (gains, git) = merged(c.config(), change, &self.limits)?;
        self.combination.gains(&gains, &git)?;
        // The learning parameters can still be refused (T_it); the gains cannot.
        c.set_git_config(git).map_err(invalid)?;
        c.set_gains(gains);
        Ok(())
    }
}

/// What a command refused while pHRI is on would have done under the user's hand.
fn moves_under_the_hand(command: &Command) -> &'static str {
    match command {
        // pHRI off is the hold, where the hand let go.
        Command::Hold => "holding (pHRI off holds the tool where the hand let go)",
        Command::SetPoint { .. } => "moving the set-point",
        Command::Track { .. } => "tracking",
        // The learned force alone carries the tool: changing it lets the tool rise or fall.
        _ => "changing the learned force",
    }
}

impl ControlCycle {
    /// Clears the fault and starts again as at start-up, unless its cause is still there.
    fn reset(&mut self, in_fault: bool, now_ns: i64) -> Result<(), Refusal> {
        if !in_fault {
            return Err(Refusal::NoFault);
        }
        // What faulted the arm would latch again at once: say so, change nothing.
        if let Some(blocked) = self.reset_blocked(now_ns) {
            return Err(Refusal::ResetBlocked(blocked));
        }
        self.status.fault_bits = 0;
        self.status.fault = None;
        self.status.fault_cycle = 0;
        self.reset_monitor = true;
        self.status.mode = Mode::Starting;
        let c = &mut self.controller;
        // Learning starts again as at start-up (u = 0, on): the tool may have been changed
        // while the arm was unpowered, and an old u would pull the re-anchored arm away.
        c.learner_mut().reset();
        c.learner_mut().set_enabled(true);
        c.re_anchor();
        c.hold();
        Ok(())
    }
}

/// The running gains with the change applied, checked against the limits. The learning
/// bound and compensation are the running ones: a gain change never touches them.
fn merged(
    running: &ControllerConfig,
    change: &GainsChange,
    limits: &CommandLimits,
) -> Result<(ImpedanceGains, GitConfig), Refusal> {
    let g = &running.gains;
    let git = &running.git;
    let km = change.stiffness_n_per_m.unwrap_or(g.stiffness_n_per_m().x);
    let dm = change.damping_n_s_per_m.unwrap_or(g.damping_n_s_per_m().x);
    limits.gains(km, dm)?;
    let gains = ImpedanceGains::isotropic(km, dm).map_err(invalid)?;
    let new_git = GitConfig::new(
        change.gamma.unwrap_or(git.gamma()),
        change.eta.unwrap_or(git.eta()),
        change.t_it_s.unwrap_or(git.t_it_s()),
    )
    .and_then(|n| n.with_bound_n(git.bound_n()))
    .map_err(invalid)?
    .with_compensation(git.compensation());
    Ok((gains, new_git))
}

fn invalid(e: ControlError) -> Refusal {
    match e {
        ControlError::Invalid(v) => Refusal::Invalid(v),
        // Not reached by the commands above (they check targets on the service side);
        // kept total so no input can panic here.
        _ => Refusal::Invalid(InvalidValue::OutOfRange {
            name: "command",
            value: f64::NAN,
            reason: "was refused by the controller",
        }),
    }
}
