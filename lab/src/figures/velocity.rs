//! Not a figure of the paper: how joint velocity is estimated from encoder counts, which
//! the damping Dm acts on. The three estimators of steady-control (the low-pass, FOAW,
//! the model-based observer) on the same runs through encoder counts and DAC codes: a
//! still hold with a tool, the concave square, a pHRI move by hand, and a heavy tool
//! attached to a hold. The default estimator is chosen by this comparison.

use super::common::mm;
use super::judge::Check;
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::{Hand, HandAction, Scenario, Task};
use crate::sim::Sample;
use nalgebra::Vector3;
use steady_control::VelocityEstimation;
use steady_control::cycle::status_flags;
use steady_control::safety::SafetyLimits;
use steady_plot::Figure;

const TOOL_KG: f64 = 0.05;
const HEAVY_KG: f64 = 0.25;
const ATTACH_S: f64 = 5.0;
/// pHRI from a settled hold; the hand pulls the tool towards a point for 1.5 s.
const PHRI_S: (f64, f64) = (7.0, 9.5);
const HAND_S: (f64, f64) = (7.5, 9.0);
const GUIDE_TARGET_M: [f64; 3] = [0.03, 0.03, 0.0];
/// The goal on a still hold, per joint.
const HOLD_SD_GOAL_NM: f64 = 2e-3;

/// A push on the hold, pHRI off: 0.3 N along x for 0.5 s.
const PUSH_S: (f64, f64) = (8.0, 8.5);
const PUSH_N: [f64; 3] = [0.3, 0.0, 0.0];

const CASES: [&str; 5] = ["hold", "track", "phri", "attach", "push"];

fn estimators() -> [VelocityEstimation; 3] {
    [
        VelocityEstimation::low_pass(),
        VelocityEstimation::adaptive_window(),
        VelocityEstimation::observer(),
    ]
}

fn case(name: &str, velocity: VelocityEstimation) -> Scenario {
    let base = Scenario {
        encoder: true,
        velocity,
        safety: SafetyLimits::default(),
        ..Scenario::default()
    };
    match name {
        "hold" => Scenario {
            duration_s: 12.0,
            payload_events: vec![(0.0, TOOL_KG)],
            ..base
        },
        "track" => Scenario {
            task: Task::Track,
            duration_s: 2.0 * base.square.period_s(),
            ..base
        },
        "phri" => Scenario {
            duration_s: 10.0,
            payload_events: vec![(0.0, TOOL_KG)],
            phri_windows: vec![PHRI_S],
            hands: vec![Hand {
                start_s: HAND_S.0,
                duration_s: HAND_S.1 - HAND_S.0,
                action: HandAction::Guide {
                    target_m: Vector3::from(GUIDE_TARGET_M),
                    stiffness_n_per_m: 40.0,
                    damping_n_s_per_m: 2.0,
                },
            }],
            ..base
        },
        "attach" => Scenario {
            duration_s: 10.0,
            payload_events: vec![(ATTACH_S, HEAVY_KG)],
            ..base
        },
        _ => Scenario {
            duration_s: 14.0,
            payload_events: vec![(0.0, TOOL_KG)],
            hands: vec![Hand {
                start_s: PUSH_S.0,
                duration_s: PUSH_S.1 - PUSH_S.0,
                action: HandAction::Push(Vector3::from(PUSH_N)),
            }],
            ..base
        },
    }
}

pub fn job() -> Job {
    let runs = estimators()
        .iter()
        .flat_map(|v| {
            CASES
                .iter()
                .map(move |c| (format!("{} {c}", v.name()), case(c, *v)))
        })
        .collect();
    Job {
        name: "velocity",
        title: "velocity from encoder counts: low-pass, FOAW and the model-based observer",
        paper_figure: false,
        runs,
        finish,
    }
}

/// One estimator's numbers over the four runs.
struct Row {
    name: &'static str,
    hold_sd_nm: [f64; 3],
    hold_velocity_error: [f64; 3],
    track_rmse_m: f64,
    track_velocity_error: [f64; 3],
    hand_force_rms_n: f64,
    hand_moved_m: f64,
    attach_sag_m: f64,
    /// After the push: how long until the hold counts as settled again (steadyd takes
    /// pHRI only then), and the largest excursion.
    push_settle_s: f64,
    push_excursion_m: f64,
}

/// The samples of `d` from `from_s` on.
fn from(d: &Done, from_s: f64) -> impl Iterator<Item = &Sample> {
    d.result.samples.iter().filter(move |x| x.t_s >= from_s)
}

fn row(runs: &[&Done]) -> Row {
    let [hold, track, phri, attach, push] = [runs[0], runs[1], runs[2], runs[3], runs[4]];
    let s = &phri.result.samples;
    let hand: Vec<_> = from(phri, HAND_S.0).filter(|x| x.t_s < HAND_S.1).collect();
    let force_squared = hand.iter().map(|x| x.f_ext_n.norm_squared()).sum::<f64>();
    let moved = match (hand.first(), s.iter().rfind(|x| x.t_s < PHRI_S.1)) {
        (Some(a), Some(b)) => (b.x_m - a.x_m).norm(),
        _ => f64::NAN,
    };
    let samples = &attach.result.samples;
    let before = samples
        .iter()
        .rfind(|x| x.t_s < ATTACH_S)
        .map_or(Vector3::zeros(), |x| x.x_m);
    let nan3 = [f64::NAN; 3];
    Row {
        name: hold.result.scenario.velocity.name(),
        hold_sd_nm: hold.metrics.hold_torque_sd_nm.unwrap_or(nan3),
        hold_velocity_error: hold.metrics.velocity_error_rms_rad_per_s.unwrap_or(nan3),
        track_rmse_m: track.metrics.rmse_m,
        track_velocity_error: track.metrics.velocity_error_rms_rad_per_s.unwrap_or(nan3),
        hand_force_rms_n: (force_squared / hand.len().max(1) as f64).sqrt(),
        hand_moved_m: moved,
        attach_sag_m: from(attach, ATTACH_S)
            .map(|x| (x.x_m - before).norm())
            .fold(0.0, f64::max),
        push_settle_s: from(push, PUSH_S.1)
            .find(|x| x.flags & status_flags::HOLD_SETTLED != 0)
            .map_or(f64::NAN, |x| x.t_s - PUSH_S.1),
        push_excursion_m: from(push, PUSH_S.0)
            .map(|x| x.error_m())
            .fold(0.0, f64::max),
    }
}

fn per_joint(v: [f64; 3], scale: f64) -> String {
    let [a, b, c] = v.map(|x| x * scale);
    format!("{a:.1} / {b:.1} / {c:.1}")
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let by_estimator: Vec<Vec<&Done>> = done
        .chunks(CASES.len())
        .map(|c| c.iter().collect())
        .collect();
    let rows: Vec<Row> = by_estimator.iter().map(|runs| row(runs)).collect();
    let section = Section {
        header: vec![
            "estimator",
            "hold torque sd [mN m]",
            "hold velocity error rms [mrad/s]",
            "square rmse [mm] (velocity error [mrad/s])",
            "pHRI: hand force rms, moved",
            "250 g attach: sag [mm]",
            "0.3 N push: settled again after, excursion",
        ],
        rows: rows.iter().map(cells).collect(),
        checks: checks(&rows[0], &rows[2]),
        notes: vec![format!(
            "All through encoder counts and DAC codes, Table I's simulation gains, steadyd's safety limits. \
             The observer: the residual within {} counts of its prediction corrects with poles at {} Hz ({} Hz with pHRI on), what lies beyond at {} Hz.",
            steady_control::DEFAULT_OBSERVER_BAND_COUNTS,
            steady_control::DEFAULT_OBSERVER_QUIET_HZ,
            steady_control::DEFAULT_OBSERVER_INTERACTION_HZ,
            steady_control::DEFAULT_OBSERVER_TRACKING_HZ
        )],
        ..Section::default()
    };
    (figure(&by_estimator), section)
}

fn cells(r: &Row) -> Vec<String> {
    vec![
        r.name.to_string(),
        per_joint(r.hold_sd_nm, 1e3),
        per_joint(r.hold_velocity_error, 1e3),
        format!(
            "{} ({})",
            mm(r.track_rmse_m),
            per_joint(r.track_velocity_error, 1e3)
        ),
        format!("{:.3} N, {} mm", r.hand_force_rms_n, mm(r.hand_moved_m)),
        mm(r.attach_sag_m),
        format!("{:.2} s, {} mm", r.push_settle_s, mm(r.push_excursion_m)),
    ]
}

/// The default estimator, the observer, against the low-pass.
fn checks(low_pass: &Row, observer: &Row) -> Vec<Check> {
    vec![
        Check::new(
            "the default estimator keeps a still hold quiet",
            "torque sd on the still hold with 50 g at most 2 mN m per joint",
            format!("{} mN m", per_joint(observer.hold_sd_nm, 1e3)),
            observer.hold_sd_nm.iter().all(|s| *s <= HOLD_SD_GOAL_NM),
        ),
        Check::new(
            "it follows a moving reference no worse than the low-pass",
            "concave-square rmse at most the low-pass's",
            format!(
                "{} mm against {} mm",
                mm(observer.track_rmse_m),
                mm(low_pass.track_rmse_m)
            ),
            observer.track_rmse_m <= low_pass.track_rmse_m,
        ),
        Check::new(
            "a hand moves the tool with no more effort than with the low-pass (pHRI)",
            "the hand's rms force at most 2 % above the low-pass's, and the tool moved as far within 1 mm",
            format!(
                "{:.3} N against {:.3} N, {} mm against {} mm",
                observer.hand_force_rms_n,
                low_pass.hand_force_rms_n,
                mm(observer.hand_moved_m),
                mm(low_pass.hand_moved_m)
            ),
            observer.hand_force_rms_n <= 1.02 * low_pass.hand_force_rms_n
                && (observer.hand_moved_m - low_pass.hand_moved_m).abs() < 1e-3,
        ),
        Check::new(
            "a heavy tool attached to a hold drops it no further than with the low-pass",
            "the largest sag after a 250 g attach at most 2 % above the low-pass's",
            format!(
                "{} mm against {} mm",
                mm(observer.attach_sag_m),
                mm(low_pass.attach_sag_m)
            ),
            observer.attach_sag_m <= 1.02 * low_pass.attach_sag_m,
        ),
        Check::new(
            "a push on a hold is rejected and the hold settles as soon as with the low-pass",
            "settled again (pHRI may be taken) at most 10 % later than with the low-pass",
            format!(
                "{:.2} s against {:.2} s",
                observer.push_settle_s, low_pass.push_settle_s
            ),
            observer.push_settle_s <= 1.1 * low_pass.push_settle_s,
        ),
    ]
}

/// The samples of `d` in [from_s, to_s).
fn between(d: &Done, from_s: f64, to_s: f64) -> Vec<Sample> {
    from(d, from_s).filter(|x| x.t_s < to_s).copied().collect()
}

fn figure(by_estimator: &[Vec<&Done>]) -> Figure {
    let mut hold = Vec::new();
    let mut velocity = Vec::new();
    let mut hand = Vec::new();
    let mut attach = Vec::new();
    for (color, runs) in by_estimator.iter().enumerate() {
        let name = runs[0].result.scenario.velocity.name();
        let h = between(runs[0], 10.0, 11.0);
        hold.push(series_t(&h, name, color, false, |x| x.tau_nm.y));
        let t = between(runs[1], 1.0, 2.0);
        if color == 0 {
            velocity.push(series_t(&t, "true", 3, true, |x| x.qd_rad_per_s.y));
        }
        velocity.push(series_t(&t, name, color, false, |x| x.qd_used_rad_per_s.y));
        let p = between(runs[2], HAND_S.0 - 0.2, HAND_S.1 + 0.2);
        hand.push(series_t(&p, name, color, false, |x| x.f_ext_n.norm()));
        let a = between(runs[3], ATTACH_S - 0.1, ATTACH_S + 1.5);
        attach.push(series_t(&a, name, color, false, |x| x.x_m.y));
    }
    Figure {
        title: "Velocity from encoder counts".into(),
        cols: 2,
        panels: vec![
            time_panel(
                "(a) joint 2 torque on a still hold, 50 g",
                "tau_2 [N m]",
                hold,
            ),
            time_panel(
                "(b) joint 2 velocity on the concave square",
                "qd_2 [rad/s]",
                velocity,
            ),
            time_panel(
                "(c) the hand's force moving the tool, pHRI on",
                "|f_ext| [N]",
                hand,
            ),
            time_panel("(d) height after a 250 g tool is attached", "y [m]", attach),
        ],
    }
}
