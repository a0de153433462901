//! Simulated versions of the paper's experiments (Figs. 8-10): a model 20 % off and joint
//! friction in the plant, Table I's experiment gains; and the De Luca-Panzieri baseline.

use super::fmt::{mm, opt_s};
use super::{Done, Job, Section};
use crate::output::{position_series, series_t, series_xy, torque_series};
use crate::scenario::{Hand, HandAction, Learner, Observer, PERIOD_S, Scenario, Task};
use nalgebra::Vector3;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Panel};

const G: f64 = 9.81;
/// The "physical robot": the controller's masses and inertias 20 % off, friction on.
const MODEL_ERROR: f64 = 0.2;

pub fn jobs() -> Vec<Job> {
    vec![fig8(), fig9(), fig10(), deluca()]
}

fn experiment_track(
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

fn letter(i: usize) -> char {
    (b'a' + i as u8) as char
}

fn last_period(d: &Done) -> &[crate::sim::Sample] {
    let s = &d.result.samples;
    &s[s.len() - (d.result.scenario.square.period_s() / PERIOD_S) as usize..]
}

fn path_panel(i: usize, d: &Done) -> Panel {
    let tail = last_period(d);
    Panel {
        title: format!("({}) {}", letter(i), d.label),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series: vec![
            series_xy(tail, "desired", 7, true),
            series_xy(tail, "actual", 0, false),
        ],
        ..Panel::default()
    }
}

fn mean_y_shift(d: &Done) -> f64 {
    let tail = last_period(d);
    tail.iter().map(|x| x.x_m.y - x.x_d_m.y).sum::<f64>() / tail.len() as f64
}

fn fig8() -> Job {
    let soft = ImpedanceGains::table_i_experiment();
    let stiff = ImpedanceGains::table_i_increased_stiffness();
    let runs = vec![
        (
            "impedance only".into(),
            experiment_track(soft, Learner::None, vec![]),
        ),
        (
            "increased stiffness".into(),
            experiment_track(stiff, Learner::None, vec![]),
        ),
        (
            "stiffness + 25 g".into(),
            experiment_track(stiff, Learner::None, vec![(0.0, 0.025)]),
        ),
        (
            "stiffness + 50 g".into(),
            experiment_track(stiff, Learner::None, vec![(0.0, 0.05)]),
        ),
        (
            "stiffness + 25 g + Git".into(),
            experiment_track(stiff, Learner::Git, vec![(0.0, 0.025)]),
        ),
        (
            "stiffness + 25 g + 25 g at 6 s + Git".into(),
            experiment_track(stiff, Learner::Git, vec![(0.0, 0.025), (6.0, 0.05)]),
        ),
    ];
    Job {
        name: "fig08",
        title: "simulated experiment: model error, friction, increased stiffness, Git",
        runs,
        finish: finish_fig8,
    }
}

fn finish_fig8(done: &[Done]) -> (Figure, Section) {
    let mut rows = Vec::new();
    for d in done {
        let m = &d.metrics;
        let mg = d.result.scenario.final_payload_kg() * G;
        rows.push(vec![
            d.label.clone(),
            mm(m.rmse_m),
            mm(mean_y_shift(d)),
            format!("{:.4}", m.learned_force_n[1]),
            format!("{mg:.4}"),
        ]);
    }
    let (soft, stiff, p25, p50, git25, git50) =
        (&done[0], &done[1], &done[2], &done[3], &done[4], &done[5]);
    let mut panels: Vec<Panel> = done[..4]
        .iter()
        .enumerate()
        .map(|(i, d)| path_panel(i, d))
        .collect();
    for (k, d) in [git25, git50].into_iter().enumerate() {
        panels.push(path_panel(4 + 2 * k, d));
        let s = &d.result.samples;
        let events = d.result.scenario.payload_events.clone();
        let mg_now = move |t: f64| {
            events
                .iter()
                .rfind(|e| e.0 <= t)
                .map(|e| e.1)
                .unwrap_or(0.0)
                * G
        };
        panels.push(Panel {
            title: format!("({}) learned force", letter(5 + 2 * k)),
            x_label: "t [s]".into(),
            y_label: "u_y [N]".into(),
            series: vec![
                series_t(s, "u_y", 0, false, |x| x.u_n.y),
                series_t(s, "m g", 7, true, move |x| mg_now(x.t_s)),
            ],
            ..Panel::default()
        });
    }
    let shift_grows =
        mean_y_shift(p50) < mean_y_shift(p25) && mean_y_shift(p25) < mean_y_shift(stiff);
    let stiffness_helps = stiff.metrics.rmse_m < soft.metrics.rmse_m;
    let git_helps =
        git25.metrics.rmse_m < p25.metrics.rmse_m && git50.metrics.rmse_m < p50.metrics.rmse_m;
    let bounded =
        |d: &Done| (d.metrics.learned_force_n[1] - d.result.scenario.final_payload_kg() * G).abs();
    let ok = shift_grows && stiffness_helps && git_helps;
    let verdict = format!(
        "Model error and friction spoil the soft impedance controller (RMSE {} mm); stiffness reduces it to {} mm, but payloads shift the path down ({} mm with 25 g, {} mm with 50 g). Git removes the shift (RMSE {} and {} mm) and learns u_y {:.4} and {:.4} N off m g: a bounded error that contains the model's gravity error, as the paper finds in Fig. 8(f), (h).",
        mm(soft.metrics.rmse_m),
        mm(stiff.metrics.rmse_m),
        mm(mean_y_shift(p25)),
        mm(mean_y_shift(p50)),
        mm(git25.metrics.rmse_m),
        mm(git50.metrics.rmse_m),
        bounded(git25),
        bounded(git50)
    );
    (
        Figure {
            title: "Fig. 8 (simulated): tracking with model error and friction".into(),
            cols: 4,
            panels,
        },
        Section {
            header: vec![
                "run",
                "RMSE [mm]",
                "mean y shift [mm]",
                "final u_y [N]",
                "m g [N]",
            ],
            rows,
            shows_paper_behaviour: ok,
            verdict,
        },
    )
}

fn fig9() -> Job {
    let stiff = ImpedanceGains::table_i_increased_stiffness();
    let mut runs = Vec::new();
    for (case, payload) in [("no payload", vec![]), ("25 g", vec![(0.0, 0.025)])] {
        for eta in [0.001, 0.01] {
            let s = Scenario {
                eta,
                observer: Observer::Ndob,
                ..experiment_track(stiff, Learner::Git, payload.clone())
            };
            runs.push((format!("{case}, eta = {eta}"), s));
        }
    }
    Job {
        name: "fig09",
        title: "simulated experiment: Git against the NDOB's lumped estimate",
        runs,
        finish: finish_fig9,
    }
}

fn finish_fig9(done: &[Done]) -> (Figure, Section) {
    let gap = |d: &Done| {
        let tail = last_period(d);
        (tail
            .iter()
            .map(|x| (x.u_n.y - x.d_hat_n.map_or(0.0, |v| v.y)).powi(2))
            .sum::<f64>()
            / tail.len() as f64)
            .sqrt()
    };
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for (i, pair) in done.chunks(2).enumerate() {
        let mut series = Vec::new();
        for (k, d) in pair.iter().enumerate() {
            rows.push(vec![
                d.label.clone(),
                format!("{:.4}", gap(d)),
                format!("{:.4}", d.metrics.learned_force_n[1]),
            ]);
            series.push(series_t(
                &d.result.samples,
                &format!("Git, eta = {}", [0.001, 0.01][k]),
                k,
                false,
                |x| x.u_n.y,
            ));
        }
        series.push(series_t(&pair[1].result.samples, "NDOB", 3, true, |x| {
            x.d_hat_n.map_or(f64::NAN, |v| v.y)
        }));
        panels.push(Panel {
            title: format!(
                "({}) {}",
                letter(i),
                if i == 0 {
                    "without payload"
                } else {
                    "with 25 g"
                }
            ),
            x_label: "t [s]".into(),
            y_label: "estimate along y [N]".into(),
            series,
            ..Panel::default()
        });
    }
    let closer = gap(&done[1]) < gap(&done[0]) && gap(&done[3]) < gap(&done[2]);
    let verdict = format!(
        "The NDOB estimates the whole lumped disturbance; Git at eta = 0.01 follows it more closely than at eta = 0.001 (RMS gap over the last period {:.4} vs {:.4} N without payload, {:.4} vs {:.4} N with 25 g), while the slow rate still learns the constant gravity part, as in Fig. 9.",
        gap(&done[1]),
        gap(&done[0]),
        gap(&done[3]),
        gap(&done[2])
    );
    (
        Figure {
            title: "Fig. 9 (simulated): Git and NDOB estimates along y".into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec!["run", "RMS |u_y - NDOB_y| [N]", "final u_y [N]"],
            rows,
            shows_paper_behaviour: closer,
            verdict,
        },
    )
}

/// Learning settles over the first 15 s; then an interaction every 8 s, so that what one
/// push taught the learned term is unlearned before the next.
const PUSH_TIMES_S: [f64; 5] = [15.0, 23.0, 31.0, 39.0, 47.0];
const FIG10_END_S: f64 = 55.0;
const PUSHES_N: [[f64; 3]; 5] = [
    [0.1, 0.0, 0.0],
    [0.0, -0.1, 0.0],
    [0.0, 0.0, 0.1],
    [-0.1, 0.05, 0.0],
    [0.0, 0.1, -0.05],
];
const GUIDE_TARGETS_M: [[f64; 3]; 5] = [
    [0.02, 0.04, 0.0],
    [0.02, 0.02, 0.01],
    [-0.01, 0.02, 0.02],
    [-0.02, 0.05, 0.0],
    [0.0, 0.03, -0.01],
];

fn fig10() -> Job {
    let base = Scenario {
        gains: ImpedanceGains::table_i_experiment(),
        duration_s: FIG10_END_S,
        payload_events: vec![(0.0, 0.025)],
        model_error: MODEL_ERROR,
        friction: true,
        ..Scenario::default()
    };
    let pushes = PUSH_TIMES_S
        .iter()
        .zip(PUSHES_N)
        .map(|(&t, f)| Hand {
            start_s: t,
            duration_s: 1.0,
            action: HandAction::Push(Vector3::from(f)),
        })
        .collect();
    let guides = PUSH_TIMES_S
        .iter()
        .zip(GUIDE_TARGETS_M)
        .map(|(&t, x)| Hand {
            start_s: t,
            duration_s: 2.0,
            action: HandAction::Guide {
                target_m: Vector3::from(x),
                stiffness_n_per_m: 40.0,
                damping_n_s_per_m: 2.0,
            },
        })
        .collect();
    let runs = vec![
        (
            "pHRI disabled, five pushes".into(),
            Scenario {
                hands: pushes,
                ..base.clone()
            },
        ),
        (
            "pHRI enabled, five guided moves".into(),
            Scenario {
                hands: guides,
                phri_windows: vec![(PUSH_TIMES_S[0] - 1.0, FIG10_END_S)],
                ..base
            },
        ),
    ];
    Job {
        name: "fig10",
        title: "simulated experiment: set-point with pHRI disabled and enabled",
        runs,
        finish: finish_fig10,
    }
}

fn finish_fig10(done: &[Done]) -> (Figure, Section) {
    let (off, on) = (&done[0], &done[1]);
    let at = |d: &Done, t: f64| {
        d.result.samples[((t / PERIOD_S) as usize).min(d.result.samples.len() - 1)]
    };
    let set_point = off.result.scenario.set_point_m;
    let mut rows = Vec::new();
    let (mut worst_return, mut worst_reach, mut worst_drift) = (0.0_f64, 0.0_f64, 0.0_f64);
    let (mut hold_min, mut hold_max) = (f64::MAX, 0.0_f64);
    for (k, &t) in PUSH_TIMES_S.iter().enumerate() {
        let window = &off.result.samples[(t / PERIOD_S) as usize..((t + 1.0) / PERIOD_S) as usize];
        let deflection = window
            .iter()
            .map(|x| (x.x_m - set_point).norm())
            .fold(0.0, f64::max);
        let before = (at(off, t - 0.1).x_m - set_point).norm();
        let back = (at(off, t + 7.9).x_m - set_point).norm();
        hold_min = hold_min.min(before).min(back);
        hold_max = hold_max.max(before).max(back);
        // Joint friction against the soft Km leaves a hold error of about a millimetre with
        // or without pushes, so a push counts as rejected when the tool comes back most of
        // the way: the remaining error as a fraction of the deflection.
        worst_return = worst_return.max(back / deflection);
        let target = Vector3::from(GUIDE_TARGETS_M[k]);
        let grabbed = at(on, t).x_m;
        let released = at(on, t + 2.0).x_m;
        let reach = (released - target).norm();
        // How far the tool creeps in the 2 s after release, against how far it was moved.
        let drift = (at(on, t + 4.0).x_m - released).norm() / (released - grabbed).norm().max(1e-6);
        worst_reach = worst_reach.max(reach);
        worst_drift = worst_drift.max(drift);
        rows.push(vec![
            format!("{}", k + 1),
            mm(before),
            mm(deflection),
            mm(back),
            mm(reach),
            format!("{:.1}", drift * 100.0),
        ]);
    }
    let s_off = &off.result.samples;
    let s_on = &on.result.samples;
    let panels = vec![
        Panel {
            title: "(a) position, pHRI disabled".into(),
            x_label: "t [s]".into(),
            y_label: "position [m]".into(),
            series: position_series(s_off),
            ..Panel::default()
        },
        Panel {
            title: "(b) computed torque, pHRI disabled".into(),
            x_label: "t [s]".into(),
            y_label: "tau [N m]".into(),
            series: torque_series(s_off),
            ..Panel::default()
        },
        Panel {
            title: "(c) path, pHRI enabled".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![series_xy(
                &s_on[((PUSH_TIMES_S[0] - 1.0) / PERIOD_S) as usize..],
                "tool",
                0,
                false,
            )],
            ..Panel::default()
        },
        Panel {
            title: "(d) position, pHRI enabled".into(),
            x_label: "t [s]".into(),
            y_label: "position [m]".into(),
            series: position_series(s_on),
            ..Panel::default()
        },
    ];
    let ok = worst_return < 0.2 && worst_reach < 5e-3 && worst_drift < 0.1;
    let verdict = format!(
        "pHRI disabled: each push deflects the tool against Km (and Git partly learns the push while it lasts); before the next push it is back to at most {:.0} % of its deflection (hold errors {}-{} mm: joint friction against the soft Km = 7.29 N/m leaves a hold error of that size with or without pushes, so the paper's 'fixed position' holds here to about a millimetre). pHRI enabled: the hand brings the tool within {} mm of each target; released, it creeps by at most {:.1} % of the distance it was moved over the next 2 s, because with a 20 % model error and friction the learned gravity is exact only where it was learned.",
        worst_return * 100.0,
        mm(hold_min),
        mm(hold_max),
        mm(worst_reach),
        worst_drift * 100.0
    );
    (
        Figure {
            title: "Fig. 10 (simulated): set-point regulation with pHRI".into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec![
                "interaction",
                "error before, off [mm]",
                "max deflection, off [mm]",
                "error 6.9 s after, off [mm]",
                "distance to target, on [mm]",
                "creep 2 s after release, on [% of move]",
            ],
            rows,
            shows_paper_behaviour: ok,
            verdict,
        },
    )
}

fn deluca() -> Job {
    let base = Scenario {
        duration_s: 20.0,
        payload_events: vec![(0.0, 0.125)],
        ..Scenario::default()
    };
    let runs = vec![
        ("Git, eta = 0.001 per sample".into(), base.clone()),
        (
            "De Luca-Panzieri, eta = 1 every 1 s".into(),
            Scenario {
                learner: Learner::DeLuca,
                eta: 1.0,
                t_it_s: 1.0,
                ..base.clone()
            },
        ),
        (
            "De Luca-Panzieri, scaled per sample".into(),
            Scenario {
                learner: Learner::DeLuca,
                eta: 0.001,
                t_it_s: PERIOD_S,
                ..base
            },
        ),
    ];
    Job {
        name: "baseline",
        title: "Git beside the De Luca-Panzieri joint-space baseline (125 g, set-point)",
        runs,
        finish: finish_deluca,
    }
}

fn finish_deluca(done: &[Done]) -> (Figure, Section) {
    let mg = 0.125 * G;
    let mut rows = Vec::new();
    let mut err = Vec::new();
    let mut force = Vec::new();
    for (k, d) in done.iter().enumerate() {
        let m = &d.metrics;
        rows.push(vec![
            d.label.clone(),
            format!("{:.4}", m.learned_force_n[1]),
            opt_s(m.settle_time_s),
            mm(m.final_error_m),
            mm(m.max_error_m),
        ]);
        err.push(series_t(&d.result.samples, &d.label, k, false, |x| {
            x.error_m()
        }));
        force.push(series_t(&d.result.samples, &d.label, k, false, |x| x.u_n.y));
    }
    force.push(series_t(
        &done[0].result.samples,
        "m g",
        7,
        true,
        move |_| mg,
    ));
    let all = done.iter().all(|d| {
        (d.metrics.learned_force_n[1] - mg).abs() < 0.01 * mg && d.metrics.final_error_m < 1e-4
    });
    let verdict = format!(
        "All three learn the payload (u_y within 1 % of m g = {mg:.4} N, mapped to Cartesian for the joint-space baseline) and hold the set-point; Git settles at {} s, De Luca-Panzieri at {} s every 1 s and {} s per sample. The baseline needs IK of the set-point and joint gains; Git works in Cartesian space and also tracks (Fig. 6).",
        opt_s(done[0].metrics.settle_time_s),
        opt_s(done[1].metrics.settle_time_s),
        opt_s(done[2].metrics.settle_time_s)
    );
    (
        Figure {
            title: "Git and the De Luca-Panzieri baseline".into(),
            cols: 2,
            panels: vec![
                Panel {
                    title: "(a) position error".into(),
                    x_label: "t [s]".into(),
                    y_label: "|x_d - x| [m]".into(),
                    series: err,
                    ..Panel::default()
                },
                Panel {
                    title: "(b) learned force (Cartesian)".into(),
                    x_label: "t [s]".into(),
                    y_label: "u_y [N]".into(),
                    series: force,
                    ..Panel::default()
                },
            ],
        },
        Section {
            header: vec![
                "controller",
                "final u_y [N]",
                "settle [s]",
                "final error [mm]",
                "max error [mm]",
            ],
            rows,
            shows_paper_behaviour: all,
            verdict,
        },
    )
}
