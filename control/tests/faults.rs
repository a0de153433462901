//! Faults that tell the truth, on the closed loop: the
//! true PHANTOM (the model with a payload, RK4) driven through the daemon's control cycle
//! as a free-running plant, with its process dying, a new one starting, a stalled daemon,
//! payload changes while unpowered and a hand that lets go.

use nalgebra::Vector3;
use steady_control::cycle::*;
use steady_control::safety::SafetyLimits;
use steady_control::{ControllerConfig, SetPoint, StandardReference};
use steady_model::{JointState, PhantomModel, PlantExtras, PlantSimulator};

const PERIOD_NS: i64 = 1_000_000;
const PERIOD_S: f64 = 0.001;
/// steadyd's general timing profile.
const TIMEOUT_NS: i64 = 40_000_000;
const TOOL_KG: f64 = 0.125;
const G: f64 = 9.81;

fn set_point() -> Vector3<f64> {
    Vector3::new(0.01, 0.04, 0.0)
}

fn set_point_q() -> Vector3<f64> {
    PhantomModel::default()
        .inverse_kinematics(&set_point())
        .unwrap()
}

fn config() -> CycleConfig {
    CycleConfig {
        reference: StandardReference::SetPoint(SetPoint(set_point())),
        calibration_id: 7,
        stale_timeout_ns: TIMEOUT_NS,
        ..CycleConfig::steadyd(
            ControllerConfig::table_i_simulation(PERIOD_S).unwrap(),
            false,
        )
    }
}

fn plant_at(q_rad: Vector3<f64>, payload_kg: f64) -> PlantSimulator {
    PlantSimulator::new(
        PhantomModel::default().with_payload(payload_kg).unwrap(),
        PlantExtras::default(),
        JointState::at_rest(q_rad),
        4,
    )
    .unwrap()
}

/// steadyd's cycle and a simulated plant process, one period per step.
struct Arm {
    cycle: ControlCycle,
    plant: PlantSimulator,
    /// The plant process runs (publishes samples, applies commands).
    alive: bool,
    seq: u64,
    now_ns: i64,
    /// What the amplifiers hold: the last command applied.
    tau_nm: Vector3<f64>,
    /// The plant says a daemon session drove it (`PlantFlags::driven`).
    driven: bool,
    /// The plant gives angles only, as encoders do: the cycle estimates the velocity.
    angles_only: bool,
}

impl Arm {
    /// Starts at the set-point's pose, carrying `payload_kg`.
    fn new(payload_kg: f64) -> Self {
        let q = PhantomModel::default()
            .inverse_kinematics(&set_point())
            .unwrap();
        Self {
            cycle: ControlCycle::new(config()).unwrap(),
            plant: plant_at(q, payload_kg),
            alive: true,
            seq: 0,
            now_ns: 0,
            tau_nm: Vector3::zeros(),
            driven: false,
            angles_only: false,
        }
    }

    /// Git converged on the tool: 12 s (2 s of start-up, then 10 time constants).
    fn converged(payload_kg: f64) -> Self {
        let mut arm = Self::new(payload_kg);
        let o = arm.run(12.0);
        assert_eq!(o.mode, Mode::Holding);
        let u_y = arm.u().y;
        assert!((u_y / (payload_kg * G) - 1.0).abs() < 0.01, "u_y = {u_y}");
        arm
    }

    fn sample(&mut self) -> Option<PlantSample> {
        if !self.alive {
            return None;
        }
        self.seq += 1;
        let s = *self.plant.state();
        Some(PlantSample {
            seq: self.seq,
            plant_time_ns: self.now_ns as u64,
            reading: Reading::Angles {
                q_rad: s.q_rad,
                qd_rad_per_s: (!self.angles_only).then_some(s.qd_rad_per_s),
            },
            flags: PlantFlags {
                simulated: true,
                driven: self.driven,
                ..PlantFlags::default()
            },
            calibration_id: 7,
            applied_command_seq: 0,
            command_latency_ns: 0,
        })
    }

    fn cycle_with(&mut self, command: Option<Command>, stop: bool) -> CycleOutput {
        self.now_ns += PERIOD_NS;
        let sample = self.sample();
        let o = self.cycle.step(&CycleInput {
            now_ns: self.now_ns,
            sample,
            command,
            stop,
        });
        if let Some(a) = o.actuation {
            self.tau_nm = a.tau_nm;
        }
        o
    }

    /// One period: the cycle, then the plant under its torque and `hand_n` at the tip.
    fn step_with(&mut self, command: Option<Command>, hand_n: Vector3<f64>) -> CycleOutput {
        let o = self.cycle_with(command, false);
        let tau = if self.alive {
            self.tau_nm
        } else {
            Vector3::zeros()
        };
        self.plant.step(PERIOD_S, &tau, &hand_n).unwrap();
        o
    }

    fn step(&mut self) -> CycleOutput {
        self.step_with(None, Vector3::zeros())
    }

    fn run(&mut self, seconds: f64) -> CycleOutput {
        let mut last = None;
        for _ in 0..(seconds / PERIOD_S).round() as usize {
            last = Some(self.step());
        }
        last.unwrap()
    }

    fn command(&mut self, c: Command) -> Result<(), Refusal> {
        self.step_with(Some(c), Vector3::zeros()).reply.unwrap()
    }

    /// The plant process dies: no samples, its amplifiers output nothing.
    fn kill_plant(&mut self) {
        self.alive = false;
    }

    /// A new plant process where the old arm is now, with `payload_kg` on it (what was
    /// attached or removed while it was unpowered); its seq starts again.
    fn new_plant(&mut self, payload_kg: f64) {
        let q = self.plant.state().q_rad;
        self.plant = plant_at(q, payload_kg);
        self.alive = true;
        self.seq = 0;
        self.tau_nm = Vector3::zeros();
    }

    /// steadyd stopped (SIGSTOP) for `seconds`: the plant runs on, its watchdog zeroing
    /// the output, and publishes a sample every period that nobody reads.
    fn stall_daemon(&mut self, seconds: f64) {
        for _ in 0..(seconds / PERIOD_S).round() as usize {
            self.now_ns += PERIOD_NS;
            self.seq += 1;
            self.plant
                .step(PERIOD_S, &Vector3::zeros(), &Vector3::zeros())
                .unwrap();
        }
        self.tau_nm = Vector3::zeros();
    }

    fn u(&self) -> Vector3<f64> {
        *self.cycle.controller().learned_force_n()
    }

    fn x(&self) -> Vector3<f64> {
        self.plant.end_effector_m()
    }

    fn status(&self) -> CycleStatus {
        *self.cycle.status()
    }
}

fn mm(v: f64) -> String {
    format!("{:.2} mm", v * 1e3)
}

// --- Learning runs while faulted -------------------------------------------

#[test]
fn learning_is_frozen_while_faulted_stale_or_shutting_down() {
    let mut arm = Arm::converged(TOOL_KG);
    let u = arm.u();
    // Stale: the plant silent for 30 ms (under the timeout) learns nothing.
    arm.kill_plant();
    for _ in 0..30 {
        assert_ne!(arm.step().mode, Mode::Fault);
        assert_eq!(arm.u(), u, "u changed on a cycle without a sample");
    }
    // A new plant process at once (the old one died): PLANT_RESTARTED. The torque ramps
    // out and the arm falls, so x_d - x grows every cycle; u must not follow it.
    arm.new_plant(TOOL_KG);
    let o = arm.step();
    assert_eq!(o.mode, Mode::Fault);
    let u_fault = arm.u();
    let mut fell_m = 0.0_f64;
    for k in 0..1000 {
        let o = arm.step();
        assert_eq!(o.mode, Mode::Fault);
        assert_eq!(
            arm.u(),
            u_fault,
            "u changed {k} cycles into the fault: {:?} -> {:?}",
            u_fault,
            arm.u()
        );
        fell_m = fell_m.max((arm.x() - set_point()).norm());
    }
    assert!(fell_m > 0.02, "the arm did not fall: {}", mm(fell_m));

    // Shutting down: the ramp out learns nothing either.
    let mut arm = Arm::converged(TOOL_KG);
    arm.plant.set_payload_kg(0.0).unwrap();
    let u = arm.u();
    for _ in 0..150 {
        let o = arm.cycle_with(None, true);
        assert_eq!(o.mode, Mode::ShuttingDown);
        let tau = arm.tau_nm;
        arm.plant.step(PERIOD_S, &tau, &Vector3::zeros()).unwrap();
        assert_eq!(arm.u(), u, "u changed while shutting down");
    }
}

// --- The learned force on reset --------------------------------------------------------

/// The tool is removed while the arm is unpowered (the plant died, a new one started).
/// With the old u (1.23 N up) kept after the reset, the spring has to hold it against the
/// empty arm: 32 mm of pull upward. A reset starts u from zero, as a start-up does.
#[test]
fn a_reset_starts_the_learned_force_from_zero_so_a_removed_tool_does_not_pull_the_arm() {
    // After the reset: the peak distance from the pose it re-anchored at over 3 s, and
    // where the arm is then. `keep_u`: the old rule, u loaded back as it was.
    let after_reset = |keep_u: bool| {
        let mut arm = Arm::converged(TOOL_KG);
        let u_before = arm.u();
        arm.kill_plant();
        arm.run(0.1);
        assert_eq!(arm.status().fault_bits, fault_bits::STALE_SAMPLES);
        arm.new_plant(0.0);
        arm.run(0.05);
        let at_reset = arm.x();
        assert_eq!(arm.command(Command::ResetFault), Ok(()));
        if keep_u {
            assert_eq!(arm.command(Command::LearnLoad(u_before)), Ok(()));
        } else {
            assert_eq!(arm.u(), Vector3::zeros(), "a reset keeps the old u");
        }
        let mut peak_m = 0.0_f64;
        for _ in 0..3000 {
            let o = arm.step();
            assert_ne!(o.mode, Mode::Fault, "{:?}", arm.status().fault);
            peak_m = peak_m.max((arm.x() - at_reset).norm());
        }
        (peak_m, (arm.x() - at_reset).norm(), arm.u())
    };
    let (old_peak, old_end, _) = after_reset(true);
    let (peak, end, u) = after_reset(false);
    println!(
        "tool removed during the fault, 3 s after the reset: u kept: peak {} end {}; u from zero: peak {} end {}, u = {u:?}",
        mm(old_peak),
        mm(old_end),
        mm(peak),
        mm(end)
    );
    // Either way the arm is caught after 150 ms of falling unpowered (about 6 mm); the old
    // u then pulls the empty arm up toward u / Km = 32 mm until Git unlearns it.
    assert!(old_peak > 0.015, "the old u did not pull: {}", mm(old_peak));
    assert!(peak < 0.01, "the arm moved {} after the reset", mm(peak));
    assert!(
        end < 1e-3,
        "the arm ended {} from where it was reset",
        mm(end)
    );
    assert!(u.norm() < 0.02, "u = {u:?} for no tool");

    // The same tool still on: it is learned again from zero.
    let mut arm = Arm::converged(TOOL_KG);
    arm.kill_plant();
    arm.run(0.1);
    arm.new_plant(TOOL_KG);
    arm.run(0.05);
    let at_reset = arm.x();
    assert_eq!(arm.command(Command::ResetFault), Ok(()));
    let mut sag_m = 0.0_f64;
    for _ in 0..8000 {
        arm.step();
        sag_m = sag_m.max((arm.x() - at_reset).norm());
    }
    let u_y = arm.u().y;
    println!(
        "same tool after the reset: peak sag {} while Git relearns, u_y = {u_y:.4} N after 8 s",
        mm(sag_m)
    );
    assert!((u_y / (TOOL_KG * G) - 1.0).abs() < 0.02, "u_y = {u_y}");
    assert!((arm.x() - at_reset).norm() < 0.5e-3);
}

// --- A reset with the cause still there --------------------------------------

#[test]
fn a_reset_while_the_plant_is_silent_is_refused_with_its_reason_and_changes_nothing() {
    let mut arm = Arm::converged(TOOL_KG);
    arm.kill_plant();
    // The last sample was at the converged run's last cycle; 311 silent cycles, then the
    // reset's own: 312 ms.
    arm.run(0.311);
    let before = arm.status();
    assert_eq!(before.fault_bits, fault_bits::STALE_SAMPLES);
    let refused = arm.command(Command::ResetFault).unwrap_err();
    assert_eq!(refused.code(), 15);
    assert_eq!(
        refused.to_string(),
        "the plant has sent no sample for 312 ms: start it, then reset"
    );
    let after = arm.status();
    assert_eq!(after.mode, Mode::Fault);
    assert_eq!(
        (after.fault_bits, after.fault, after.fault_cycle),
        (before.fault_bits, before.fault, before.fault_cycle)
    );
    // The arm fell meanwhile; a person lifts it back and starts a plant: the reset is taken.
    arm.new_plant(TOOL_KG);
    arm.plant = plant_at(set_point_q(), TOOL_KG);
    arm.run(0.01);
    assert_eq!(arm.command(Command::ResetFault), Ok(()));
    assert_eq!(arm.status().mode, Mode::Starting);
}

#[test]
fn a_reset_with_the_arm_outside_the_workspace_box_is_refused_until_it_is_moved_inside() {
    let mut arm = Arm::converged(TOOL_KG);
    // A new plant process: the fault ramps the torque out and the arm (no joint stops in
    // the simulation) falls out of the box.
    arm.new_plant(TOOL_KG);
    let outside = |x: &Vector3<f64>| {
        let l = SafetyLimits::default();
        (0..3).any(|i| x[i] < l.workspace_min_m[i] || x[i] > l.workspace_max_m[i])
    };
    let mut k = 0;
    while !outside(&arm.x()) {
        arm.step();
        k += 1;
        assert!(k < 5000, "the arm stayed in the box: {:?}", arm.x());
    }
    // Let it fall on until it is slow again, as the real arm would rest on its stops.
    arm.run(0.01);
    let q = arm.plant.state().q_rad;
    arm.plant = plant_at(q, TOOL_KG);
    arm.run(0.01);
    let x = arm.x();
    let before = arm.status();
    let refused = arm.command(Command::ResetFault).unwrap_err();
    assert_eq!(refused.code(), 15);
    let text = refused.to_string();
    println!("{text}");
    let axis = (0..3)
        .find(|&i| {
            let l = SafetyLimits::default();
            x[i] < l.workspace_min_m[i] || x[i] > l.workspace_max_m[i]
        })
        .unwrap();
    let expected = format!(
        "the arm is at {} = {:.0} mm, outside the workspace box: move it inside, then reset",
        ['x', 'y', 'z'][axis],
        x[axis] * 1e3
    );
    assert_eq!(text, expected);
    assert!(text.len() <= 120);
    let after = arm.status();
    assert_eq!(
        (after.mode, after.fault_bits, after.fault_cycle),
        (before.mode, before.fault_bits, before.fault_cycle)
    );
    // A person puts the arm back at the set-point (a new plant there): the reset is taken
    // and the arm holds there.
    let q = PhantomModel::default()
        .inverse_kinematics(&set_point())
        .unwrap();
    arm.plant = plant_at(q, TOOL_KG);
    arm.run(0.01);
    assert_eq!(arm.command(Command::ResetFault), Ok(()));
    let o = arm.run(3.0);
    assert_ne!(o.mode, Mode::Fault, "{:?}", arm.status().fault);
}

#[test]
fn a_reset_while_the_arm_is_falling_faster_than_the_speed_limit_is_refused() {
    let mut arm = Arm::converged(TOOL_KG);
    arm.new_plant(TOOL_KG);
    // Falling at zero torque until it is faster than 1 m/s (still inside the box or not).
    let mut k = 0;
    loop {
        arm.step();
        let v = arm.cycle.last_output().unwrap().xdot_m_per_s.norm();
        let x = arm.x();
        let l = SafetyLimits::default();
        let inside = (0..3).all(|i| x[i] > l.workspace_min_m[i] && x[i] < l.workspace_max_m[i]);
        if v > 1.0 {
            let refused = arm.command(Command::ResetFault).unwrap_err();
            assert_eq!(refused.code(), 15);
            let text = refused.to_string();
            assert!(
                text.contains("outside the workspace box") && !inside
                    || text.contains("above the 1 m/s limit"),
                "{text}"
            );
            break;
        }
        k += 1;
        assert!(k < 5000, "the arm never sped up");
    }
}

// --- A stalled daemon ----------------------------------------------------------

#[test]
fn a_daemon_stalled_for_2_s_latches_daemon_stalled_with_its_duration() {
    let mut arm = Arm::converged(TOOL_KG);
    let tau_before = arm.tau_nm;
    arm.stall_daemon(2.0);
    let o = arm.step();
    assert_eq!(o.mode, Mode::Fault);
    let st = arm.status();
    assert_eq!(
        st.fault_bits & fault_bits::DAEMON_STALLED,
        fault_bits::DAEMON_STALLED
    );
    let Some(fault @ Fault::DaemonStalled { gap_ns, limit_ns }) = st.fault else {
        panic!("the fault is {:?}", st.fault);
    };
    assert_eq!(gap_ns, 2_001_000_000);
    assert_eq!(limit_ns, TIMEOUT_NS);
    let text = fault.to_string();
    assert_eq!(
        text,
        "daemon stalled for 2001.0 ms between two cycles (limit 40 ms): the arm was not driven"
    );
    assert!(text.len() <= 120);
    // The torque ramps out from the last one sent before the stall, as for any fault.
    let sent = o.actuation.unwrap().tau_nm;
    assert!(
        (sent - tau_before * (1.0 - 1.0 / 200.0)).norm() < 1e-12,
        "{sent:?} after {tau_before:?}"
    );
}

#[test]
fn a_late_cycle_within_the_stale_timeout_is_not_a_stall() {
    let mut arm = Arm::converged(TOOL_KG);
    // 30 ms without a cycle (a loaded host), the plant's watchdog at zero meanwhile.
    arm.stall_daemon(0.030);
    let o = arm.run(2.0);
    assert_ne!(o.mode, Mode::Fault, "{:?}", arm.status().fault);
    let off = (arm.x() - set_point()).norm();
    assert!(off < 1e-3, "{} from the set-point", mm(off));
}

// --- pHRI with a learned force that is not the tool's -------------------------

/// pHRI on with the hand off the tool for `seconds`: how far it drifts.
fn drift_with_phri_on(arm: &mut Arm, seconds: f64) -> f64 {
    let from = arm.x();
    let mut peak = 0.0_f64;
    for _ in 0..(seconds / PERIOD_S).round() as usize {
        let o = arm.step();
        assert_ne!(o.mode, Mode::Fault, "{:?}", arm.status().fault);
        peak = peak.max((arm.x() - from).norm());
    }
    peak
}

/// The soak's hazard: the tool is removed, u still holds its 1.23 N, pHRI goes on. With
/// x_d := x the spring lets go and u lifts the empty arm at u / Dm = 0.1 m/s until the box
/// faults. pHRI now starts only from a settled hold, so it is refused until Git has
/// relearned the load; after that the tool stays where the hand left it.
#[test]
fn phri_is_refused_until_the_hold_has_settled_and_then_the_tool_does_not_float_away() {
    let mut arm = Arm::converged(TOOL_KG);
    arm.plant.set_payload_kg(0.0).unwrap();
    arm.run(0.5);
    let refused = arm.command(Command::PhriOn).unwrap_err();
    assert_eq!(refused.code(), 16);
    let text = refused.to_string();
    println!("0.5 s after the tool was removed: {text}");
    assert!(text.starts_with("the hold has not settled"), "{text}");
    assert!(text.len() <= 120);
    assert!(!arm.cycle.controller().phri_enabled());
    assert_eq!(arm.status().mode, Mode::Holding);

    // Git relearns the empty arm; then pHRI is taken and, hands off, the tool stays.
    let mut waited_s = 0.5;
    loop {
        arm.run(0.1);
        waited_s += 0.1;
        if arm.command(Command::PhriOn).is_ok() {
            break;
        }
        assert!(waited_s < 10.0, "pHRI still refused after {waited_s} s");
    }
    assert_eq!(arm.step().mode, Mode::Interaction);
    let drift = drift_with_phri_on(&mut arm, 5.0);
    println!(
        "pHRI taken {waited_s:.1} s after the tool was removed; u = {:?}; hands off for 5 s: drift {}",
        arm.u(),
        mm(drift)
    );
    assert!(drift < 2e-3, "the tool floated {} in 5 s", mm(drift));
}

#[test]
fn phri_is_refused_while_starting_or_tracking() {
    let mut arm = Arm::new(TOOL_KG);
    arm.run(0.5);
    let e = arm.command(Command::PhriOn).unwrap_err();
    assert_eq!(e.code(), 16);
    assert_eq!(
        e.to_string(),
        "pHRI starts only from a settled hold, the loop is starting: hold, then switch pHRI on"
    );
}

/// What the gate prevents, measured: the same removed tool with pHRI switched on at once,
/// on a copy of the controller (its own switch has no gate; the cycle's has).
#[test]
fn without_the_gate_a_removed_tool_floats_away() {
    let mut arm = Arm::converged(TOOL_KG);
    arm.plant.set_payload_kg(0.0).unwrap();
    arm.run(0.5);
    let mut controller = arm.cycle.controller().clone();
    controller.set_phri_enabled(true);
    let from = arm.x();
    let mut peak = 0.0_f64;
    for _ in 0..1000 {
        let s = *arm.plant.state();
        let out = controller.step(&steady_control::Measurement {
            qd_rad_per_s: Some(s.qd_rad_per_s),
            ..steady_control::Measurement::angles(s.q_rad)
        });
        arm.plant
            .step(PERIOD_S, &out.tau_nm, &Vector3::zeros())
            .unwrap();
        peak = peak.max((arm.x() - from).norm());
    }
    println!(
        "ungated: pHRI on 0.5 s after removing the tool, drift in 1 s: {}",
        mm(peak)
    );
    assert!(peak > 0.05, "{}", mm(peak));
}

// --- A restarted daemon ------------------------------------------------

/// A new daemon whose first sample comes from a plant an earlier daemon drove (it
/// crashed, the arm fell, someone may hold it) sends no torque until an operator resets;
/// then it starts as at start-up. Before: it drove the arm again at once.
#[test]
fn a_daemon_whose_plant_an_earlier_daemon_drove_stays_unpowered_until_reset() {
    let mut arm = Arm::new(0.0);
    arm.driven = true;
    let first = arm.step();
    assert_eq!(first.mode, Mode::Fault);
    let st = arm.status();
    assert_eq!(st.fault_bits, fault_bits::DAEMON_RESTARTED);
    let text = st.fault.unwrap().to_string();
    assert!(text.starts_with("steadyd restarted"), "{text}");
    assert!(text.len() <= 120, "{} bytes", text.len());
    // Held where it is meanwhile (resting on its stop, or in a hand): the plant is not
    // stepped, so that the reset finds it inside the box.
    for _ in 0..500 {
        let o = arm.cycle_with(None, false);
        assert_eq!(o.mode, Mode::Fault);
        let tau = o.actuation.map(|a| a.tau_nm).unwrap_or_default();
        assert_eq!(tau, Vector3::zeros(), "torque sent before the reset");
    }
    arm.command(Command::ResetFault).unwrap();
    let o = arm.run(3.0);
    assert_eq!(o.mode, Mode::Holding);
    assert!(
        (arm.x() - set_point()).norm() < 1e-3,
        "{}",
        mm((arm.x() - set_point()).norm())
    );
}

/// The plant says "driven" in every sample once a session bound it, this loop's own
/// included: only the first sample a loop sees decides.
#[test]
fn a_plant_this_daemon_drives_is_not_a_restart() {
    let mut arm = Arm::new(0.0);
    arm.run(0.5);
    arm.driven = true;
    let o = arm.run(2.5);
    assert_eq!(o.mode, Mode::Holding);
    assert_eq!(arm.status().fault_bits, 0);
}

/// One period of holding until `done` says so or `limit_s` passes: the seconds it took.
fn hold_until(arm: &mut Arm, limit_s: f64, done: impl Fn(&CycleOutput) -> bool) -> Option<f64> {
    for k in 1..=(limit_s / PERIOD_S).round() as usize {
        if done(&arm.step()) {
            return Some(k as f64 * PERIOD_S);
        }
    }
    None
}

/// 300 g at the set-point needs more than joint 2's continuous
/// torque. Before, steadyd faulted 2 s after the ramp and let the arm fall, with no
/// warning. Now the motor's heat decides: held for minutes from cold, warned at 80 % of
/// the winding's allowed rise, faulted at 100 % with the joint and its temperature, and
/// a reset finds the motor as hot as it was.
#[test]
fn a_heavy_tool_is_held_until_its_motor_is_hot_warned_first_and_still_hot_after_a_reset() {
    let mut arm = Arm::converged(0.30);
    let warm = |o: &CycleOutput| o.record.flags & status_flags::MOTOR_WARM != 0;
    let faulted = |o: &CycleOutput| o.mode == Mode::Fault;
    let warned_s = hold_until(&mut arm, 600.0, warm).expect("no warning in 10 min");
    assert!(warned_s > 30.0, "warned after {warned_s:.1} s");
    let more_s = hold_until(&mut arm, 600.0, faulted).expect("no fault in 10 more min");
    let held_s = 12.0 + warned_s + more_s;
    assert!(
        (60.0..300.0).contains(&held_s) && more_s > 10.0,
        "held {held_s:.0} s, faulted {more_s:.0} s after the warning"
    );
    let st = arm.status();
    assert_eq!(st.fault_bits, fault_bits::MOTOR_HOT);
    let text = st.fault.unwrap().to_string();
    assert!(
        text.starts_with("joint 2 motor winding at 100 degC, its maximum 100 degC"),
        "{text}"
    );
    assert!(text.len() <= 120, "{} bytes", text.len());
    // The torque fades; the arm is held where it is (in a hand). A reset is refused while
    // the winding is above the warning level, with its temperature.
    for _ in 0..500 {
        arm.cycle_with(None, false);
    }
    let refused = arm.command(Command::ResetFault).unwrap_err();
    assert!(
        refused.to_string().contains("motor winding at")
            && refused
                .to_string()
                .contains("reset once it has cooled below 85 degC"),
        "{refused}"
    );
    let mut cooled_s = 0.0;
    while arm.command(Command::ResetFault).is_err() {
        for _ in 0..1000 {
            arm.cycle_with(None, false);
        }
        cooled_s += 1.0;
        assert!(cooled_s < 300.0, "never cool enough to reset");
    }
    assert!(cooled_s > 1.0, "reset after {cooled_s} s");
    // The reset kept the heat: warm again far sooner than from cold.
    let warm_again_s = hold_until(&mut arm, 600.0, warm).expect("never warm again");
    assert!(
        warm_again_s < warned_s / 2.0,
        "warm again after {warm_again_s:.1} s, {warned_s:.1} s from cold"
    );
}

/// A new plant process whose arm is elsewhere (a driver started with the arm moved while
/// unpowered) and at rest: its first readings are taken as a new start, not as the old
/// arm having jumped there in one period. Read as a jump, the velocity observer would
/// report metres per second, and the reset's still-arm gate would refuse the operator.
#[test]
fn a_new_plant_elsewhere_reads_at_rest_not_as_a_jump() {
    let mut arm = Arm::new(TOOL_KG);
    arm.angles_only = true;
    arm.run(12.0);
    arm.kill_plant();
    for _ in 0..30 {
        arm.step();
    }
    let elsewhere = PhantomModel::default()
        .inverse_kinematics(&Vector3::new(0.0, 0.0, 0.0))
        .unwrap();
    arm.plant = plant_at(elsewhere, TOOL_KG);
    arm.alive = true;
    arm.seq = 0;
    arm.tau_nm = Vector3::zeros();
    let o = arm.step();
    assert_eq!(o.mode, Mode::Fault);
    for _ in 0..20 {
        arm.step();
        // Unpowered (the fault), the arm just starts to fall: centimetres per second at
        // most, not the 40 mm jump over one period.
        let qd = arm.cycle.last_output().unwrap().qd_rad_per_s;
        assert!(qd.norm() < 0.5, "{qd} rad/s");
    }
}
