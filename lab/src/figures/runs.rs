//! The runs several figures share: the simulations' payload attached after the start-up,
//! and the experiments' simulated robot.

use super::judge::ATTACH_S;
use crate::scenario::{Learner, Scenario, Task};
use steady_control::ImpedanceGains;

pub const PAYLOADS_G: [f64; 3] = [25.0, 125.0, 250.0];
pub const ETAS: [f64; 3] = [0.001, 0.005, 0.025];
/// Seconds of learning after the attach.
pub const LEARN_S: f64 = 12.0;
/// The "physical robot": the controller's masses and inertias 20 % off, friction on.
pub const MODEL_ERROR: f64 = 0.2;
/// A human arm's endpoint stiffness and damping while it guides (a few hundred N/m, a few
/// N s/m: Mussa-Ivaldi et al. 1985; Tsuji et al. 1995).
pub const HAND_STIFFNESS_N_PER_M: f64 = 300.0;
pub const HAND_DAMPING_N_S_PER_M: f64 = 5.0;

pub fn with_payload(mut s: Scenario, grams: f64, at_s: f64) -> Scenario {
    if grams > 0.0 {
        s.payload_events = vec![(at_s, grams / 1e3)];
    }
    s
}

pub fn set_point(grams: f64, learner: Learner, eta: f64) -> Scenario {
    let s = Scenario {
        learner,
        eta,
        duration_s: ATTACH_S + LEARN_S,
        ..Scenario::default()
    };
    with_payload(s, grams, ATTACH_S)
}

pub fn track(grams: f64, learner: Learner, eta: f64) -> Scenario {
    let s = Scenario::default();
    // Whole periods of the square, the last one after learning has settled.
    let periods = ((ATTACH_S + LEARN_S) / s.square.period_s()).ceil();
    let s = Scenario {
        task: Task::Track,
        learner,
        eta,
        duration_s: periods * s.square.period_s(),
        ..s
    };
    with_payload(s, grams, ATTACH_S)
}

/// Git at each rate with each payload, payload by payload.
pub fn eta_payload_runs(build: fn(f64, Learner, f64) -> Scenario) -> Vec<(String, Scenario)> {
    PAYLOADS_G
        .into_iter()
        .flat_map(|grams| {
            ETAS.map(|eta| {
                (
                    format!("{grams} g eta={eta}"),
                    build(grams, Learner::Git, eta),
                )
            })
        })
        .collect()
}

/// Four periods of the square on the simulated robot.
pub fn experiment_track(
    gains: ImpedanceGains,
    learner: Learner,
    payloads: Vec<(f64, f64)>,
) -> Scenario {
    let s = Scenario::default();
    Scenario {
        task: Task::Track,
        learner,
        gains,
        duration_s: 4.0 * s.square.period_s(),
        payload_events: payloads,
        model_error: MODEL_ERROR,
        friction: true,
        ..s
    }
}
