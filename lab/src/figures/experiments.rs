//! Simulated versions of the paper's experiments (Figs. 8-10): a model 20 % off and joint
//! friction in the plant, Table I's experiment gains; and the De Luca-Panzieri baseline.

use super::fmt::{mm, opt_s};
use super::judge::{ACCURATE, CONVERGED, Check, HELD_M, mean, rms, window};
use super::{Done, Job, Section};
use crate::output::{position_series, series_t, series_xy, torque_series};
use crate::scenario::{Hand, HandAction, Learner, Observer, PERIOD_S, Scenario, Task};
use nalgebra::Vector3;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Marker, Panel, Series};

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
        title: format!("({}) {}, last period", letter(i), d.label),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series: vec![
            series_xy(tail, "desired", 7, true),
            series_xy(tail, "actual", 0, false),
        ],
        equal_aspect: true,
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
        (
            "stiffness + Git, no payload".into(),
            experiment_track(stiff, Learner::Git, vec![]),
        ),
    ];
    Job {
        name: "fig08",
        title: "simulated experiment: model error, friction, increased stiffness, Git",
        paper_figure: true,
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
            format!("{:.4}", last_period_u_y(d)),
            format!("{mg:.4}"),
        ]);
    }
    let (git25, git50) = (&done[4], &done[5]);
    (
        Figure {
            title: "Fig. 8 (simulated): tracking with model error and friction (last period)"
                .into(),
            cols: 4,
            panels: fig8_panels(done),
        },
        Section {
            header: vec![
                "run",
                "RMSE [mm]",
                "mean y shift [mm]",
                "u_y, last-period mean [N]",
                "m g [N]",
            ],
            rows,
            paper_values: vec![
                [
                    "learned force, 25 g [N]".into(),
                    "m g = 0.2453 plus a bounded error".into(),
                    format!("{:.4}", last_period_u_y(git25)),
                ],
                [
                    "learned force, 25 g + 25 g [N]".into(),
                    "m g = 0.4905 plus a bounded error".into(),
                    format!("{:.4}", last_period_u_y(git50)),
                ],
            ],
            checks: fig8_checks(done),
            notes: vec![
                "The \"physical robot\" is simulated: the controller's masses and inertias 20 % off, joint friction in the plant (Coulomb 5 mN m, viscous 0.5 mN m s/rad per joint).".into(),
            ],
        },
    )
}

/// Fig. 8's paths, and for Git the learned force against the weight attached.
fn fig8_panels(done: &[Done]) -> Vec<Panel> {
    let (git25, git50) = (&done[4], &done[5]);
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
    panels
}

/// The paper's sentences on Fig. 8, each against a number.
fn fig8_checks(done: &[Done]) -> Vec<Check> {
    let (soft, stiff, p25, p50, git25, git50, git0) = (
        &done[0], &done[1], &done[2], &done[3], &done[4], &done[5], &done[6],
    );
    let rmse = |d: &Done| d.metrics.rmse_m;
    let shift = mean_y_shift;
    let (s25, s50) = (shift(p25), shift(p50));
    let learned_error = |d: &Done| last_period_u_y(d) - d.result.scenario.final_payload_kg() * G;
    let lumped = last_period_u_y(git0);
    vec![
        Check::new(
            "the tracking performance is significantly affected due to the inherent uncertainties",
            "soft gains (Km = 7.29): the RMS error is at least 5 times the increased stiffness's",
            format!("{} mm against {} mm", mm(rmse(soft)), mm(rmse(stiff))),
            rmse(soft) >= 5.0 * rmse(stiff),
        ),
        Check::new(
            "When increasing the robot stiffness ..., the inherent uncertainties can be overcome thus accurate tracking can be obtained",
            format!(
                "Km = 200, no payload: RMS error at most {} mm, the 0.5 mm in which the lab counts a position reached",
                mm(HELD_M)
            ),
            format!("{} mm", mm(rmse(stiff))),
            rmse(stiff) <= HELD_M,
        ),
        Check::new(
            "although most of its mass can be overcome by the increased stiffness, there still have significant shifting-down for the actual trajectory",
            "25 g: the mean y shift is downward, larger than the no-payload RMS error, and smaller than m g / Km at the soft gains",
            format!(
                "{} mm (no payload {} mm; m g / 7.29 = {} mm)",
                mm(s25),
                mm(rmse(stiff)),
                mm(0.025 * G / 7.29)
            ),
            s25 < 0.0 && s25.abs() > rmse(stiff) && s25.abs() < 0.025 * G / 7.29,
        ),
        Check::new(
            "when two payload-1 (50 g in total ...) are attached, the shift gets larger",
            "the 50 g shift is larger than the 25 g shift",
            format!("{} mm against {} mm", mm(s50), mm(s25)),
            s50 < s25,
        ),
        Check::new(
            "the inaccuracy part is a shift downward away from the desired trajectory which is mainly caused by incomplete gravity compensation",
            "25 and 50 g: the mean y shift is at least half the RMS error",
            format!(
                "{:.0} % and {:.0} %",
                s25.abs() / rmse(p25) * 100.0,
                s50.abs() / rmse(p50) * 100.0
            ),
            s25.abs() >= 0.5 * rmse(p25) && s50.abs() >= 0.5 * rmse(p50),
        ),
        Check::new(
            "the effect of external payload-1 (25 g) can be effectively compensated [see Fig. 8(e) and (f)]",
            format!(
                "with Git the 25 g mean y shift is at most {:.0} % of the shift without",
                ACCURATE * 100.0
            ),
            format!("{} mm against {} mm", mm(shift(git25)), mm(s25)),
            shift(git25).abs() <= ACCURATE * s25.abs(),
        ),
        Check::new(
            "a second payload-1 (25 g) can also be effectively compensated [see Fig. 8(g) and (h)]",
            format!(
                "with Git the 25 g + 25 g mean y shift is at most {:.0} % of the 50 g shift without",
                ACCURATE * 100.0
            ),
            format!("{} mm against {} mm", mm(shift(git50)), mm(s50)),
            shift(git50).abs() <= ACCURATE * s50.abs(),
        ),
        Check::new(
            "the learning term has bounded errors and cannot converge to the exact weight of the payloads",
            format!(
                "u_y's last-period mean is more than {:.0} % off m g, for 25 and 25 + 25 g",
                CONVERGED * 100.0
            ),
            format!(
                "{:+.4} N and {:+.4} N off",
                learned_error(git25),
                learned_error(git50)
            ),
            learned_error(git25).abs() > CONVERGED * 0.025 * G
                && learned_error(git50).abs() > CONVERGED * 0.05 * G,
        ),
        Check::new(
            "the iterative learning term estimates gravity plus a part of the other uncertainties",
            format!(
                "u_y - m g equals what Git learns with no payload (the model's and friction's part), within {:.0} % of m g",
                ACCURATE * 100.0
            ),
            format!(
                "{:+.4} and {:+.4} N against {lumped:+.4} N",
                learned_error(git25),
                learned_error(git50)
            ),
            (learned_error(git25) - lumped).abs() <= ACCURATE * 0.025 * G
                && (learned_error(git50) - lumped).abs() <= ACCURATE * 0.05 * G,
        ),
    ]
}

fn last_period_u_y(d: &Done) -> f64 {
    mean(last_period(d), |s| s.u_n.y)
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
        paper_figure: true,
        runs,
        finish: finish_fig9,
    }
}

fn finish_fig9(done: &[Done]) -> (Figure, Section) {
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for (i, pair) in done.chunks(2).enumerate() {
        let mut series = Vec::new();
        for (k, d) in pair.iter().enumerate() {
            let eta = [0.001, 0.01][k];
            rows.push(vec![
                d.label.clone(),
                format!("{:.4}", gap(d)),
                format!("{:.4}", size(d)),
                format!("{:.4}", mean(last_period(d), |x| x.u_n.y)),
                format!("{:.4}", mean(last_period(d), ndob_y)),
            ]);
            series.push(series_t(
                &d.result.samples,
                &format!("Git, eta = {eta}"),
                k,
                false,
                |x| x.u_n.y,
            ));
            series.push(series_t(
                &d.result.samples,
                &format!("NDOB of the eta = {eta} run"),
                k,
                true,
                |x| x.d_hat_n.map_or(f64::NAN, |v| v.y),
            ));
        }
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
    (
        Figure {
            title: "Fig. 9 (simulated): Git and NDOB estimates along y".into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec![
                "run",
                "RMS |u_y - NDOB_y| [N]",
                "RMS NDOB_y [N]",
                "mean u_y [N]",
                "mean NDOB_y [N]",
            ],
            rows,
            paper_values: Vec::new(),
            checks: fig9_checks(done),
            notes: vec![format!(
                "The NDOB (gain {}) runs beside Git in each run and is drawn for each; gaps are over the last period of the square.",
                crate::sim::NDOB_GAIN
            )],
        },
    )
}

/// The NDOB's estimate as the Cartesian force that cancels it, y (0 where none ran).
fn ndob_y(x: &crate::sim::Sample) -> f64 {
    x.d_hat_n.map_or(0.0, |v| v.y)
}

/// Each run against its own NDOB (the observer sees that run's motion): the RMS of
/// u_y - NDOB_y over the last period, and of NDOB_y.
fn gap(d: &Done) -> f64 {
    rms(last_period(d), |x| x.u_n.y - ndob_y(x))
}

fn size(d: &Done) -> f64 {
    rms(last_period(d), ndob_y)
}

/// The paper's sentences on Fig. 9, Git against the NDOB.
fn fig9_checks(done: &[Done]) -> Vec<Check> {
    let (slow0, fast0, slow25, fast25) = (&done[0], &done[1], &done[2], &done[3]);
    let accurate = |d: &Done| gap(d) <= ACCURATE * size(d);
    let gravity_part = |d: &Done| mean(last_period(d), |x| x.u_n.y - ndob_y(x));
    vec![
        Check::new(
            "with an appropriately high learning rate (η = 0.001 × 10), the Git algorithm can accurately estimate the lumped uncertainties as the same as the NDOB does",
            format!(
                "eta = 0.01, both cases: RMS |u_y - NDOB_y| over the last period at most {:.0} % of the NDOB's RMS",
                ACCURATE * 100.0
            ),
            format!(
                "{:.1} % and {:.1} %",
                gap(fast0) / size(fast0) * 100.0,
                gap(fast25) / size(fast25) * 100.0
            ),
            accurate(fast0) && accurate(fast25),
        ),
        Check::new(
            "with a low learning rate (η = 0.001 × 1), the iterative learning algorithm can still accurately estimate the gravity part [see Fig. 9(b)]",
            format!(
                "eta = 0.001, 25 g: the last period's mean u_y equals the NDOB's mean within {:.0} % of m g",
                CONVERGED * 100.0
            ),
            format!(
                "{:.4} N against {:.4} N",
                mean(last_period(slow25), |x| x.u_n.y),
                mean(last_period(slow25), ndob_y)
            ),
            gravity_part(slow25).abs() <= CONVERGED * 0.025 * G,
        ),
        Check::new(
            "but only a rough estimation for the other uncertainties [see Fig. 9(a)]",
            format!(
                "eta = 0.001, no payload: the RMS gap exceeds the {:.0} % that counts as accurate",
                ACCURATE * 100.0
            ),
            format!("{:.1} %", gap(slow0) / size(slow0) * 100.0),
            !accurate(slow0),
        ),
    ]
}

/// Learning settles over the first 15 s; then an interaction every 8 s, so that what one
/// push taught the learned term is unlearned before the next.
const PUSH_TIMES_S: [f64; 5] = [15.0, 23.0, 31.0, 39.0, 47.0];
const PUSH_S: f64 = 1.0;
/// A guided move: the hand follows a minimum-jerk path to the target over 80 % of this,
/// holds the tool there, and lets go at its end.
const MOVE_S: f64 = 2.0;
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
/// A human arm's endpoint stiffness and damping while it guides (a few hundred N/m, a few
/// N s/m: Mussa-Ivaldi et al. 1985; Tsuji et al. 1995).
pub const HAND_STIFFNESS_N_PER_M: f64 = 300.0;
pub const HAND_DAMPING_N_S_PER_M: f64 = 5.0;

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
            duration_s: PUSH_S,
            action: HandAction::Push(Vector3::from(f)),
        })
        .collect();
    let mut from = base.set_point_m;
    let mut guides = Vec::new();
    for (&t, x) in PUSH_TIMES_S.iter().zip(GUIDE_TARGETS_M) {
        let to = Vector3::from(x);
        guides.push(Hand {
            start_s: t,
            duration_s: MOVE_S,
            action: HandAction::Move {
                from_m: from,
                to_m: to,
                stiffness_n_per_m: HAND_STIFFNESS_N_PER_M,
                damping_n_s_per_m: HAND_DAMPING_N_S_PER_M,
            },
        });
        from = to;
    }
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
        paper_figure: true,
        runs,
        finish: finish_fig10,
    }
}

/// The tool's path in the plane of two axes (0 x, 1 y, 2 z), `horizontal` first.
fn path(samples: &[crate::sim::Sample], horizontal: usize, vertical: usize) -> Series {
    let points: Vec<(f64, f64)> = samples
        .iter()
        .map(|s| (s.x_m[horizontal], s.x_m[vertical]))
        .collect();
    Series {
        label: "tool".into(),
        points: steady_plot::decimate(&points, 2500),
        color: 0,
        dashed: false,
    }
}

fn finish_fig10(done: &[Done]) -> (Figure, Section) {
    let (off, on) = (&done[0], &done[1]);
    let at = |d: &Done, t: f64| {
        d.result.samples[((t / PERIOD_S).round() as usize).min(d.result.samples.len() - 1)]
    };
    let mut rows = Vec::new();
    let (mut returns, mut reaches, mut creeps) = (Vec::new(), Vec::new(), Vec::new());
    let mut released = Vec::new();
    for (k, &t) in PUSH_TIMES_S.iter().enumerate() {
        let before = at(off, t - 0.1).x_m;
        let deflection = window(&off.result.samples, t, t + PUSH_S)
            .iter()
            .map(|x| (x.x_m - before).norm())
            .fold(0.0, f64::max);
        let back = (at(off, t + 7.9).x_m - before).norm();
        let target = Vector3::from(GUIDE_TARGETS_M[k]);
        let let_go = at(on, t + MOVE_S).x_m;
        let reach = (let_go - target).norm();
        let creep = (at(on, t + MOVE_S + 2.0).x_m - let_go).norm();
        returns.push(back);
        reaches.push(reach);
        creeps.push(creep);
        released.push(let_go);
        rows.push(vec![
            format!("{}", k + 1),
            mm(deflection),
            mm(back),
            mm(reach),
            mm(creep),
        ]);
    }
    (
        Figure {
            title: "Fig. 10 (simulated): set-point regulation with pHRI".into(),
            cols: 2,
            panels: fig10_panels(off, on, &released),
        },
        Section {
            header: vec![
                "interaction",
                "max deflection by the push, off [mm]",
                "6.9 s after, from before, off [mm]",
                "from the target at let-go, on [mm]",
                "creep in the 2 s after, on [mm]",
            ],
            rows,
            paper_values: Vec::new(),
            checks: fig10_checks(&returns, &reaches, &creeps),
            notes: vec![format!(
                "The hand that guides is a spring-damper ({HAND_STIFFNESS_N_PER_M} N/m, {HAND_DAMPING_N_S_PER_M} N s/m, a human arm's endpoint values) pulled along a minimum-jerk path to the target; the pushes are constant forces. The plant has the 20 % model error and joint friction of Figs. 8-9."
            )],
        },
    )
}

/// The paper's sentences on Fig. 10: each push rejected, each move reaching its target
/// and staying there.
fn fig10_checks(returns: &[f64], reaches: &[f64], creeps: &[f64]) -> Vec<Check> {
    let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let list = |v: &[f64]| v.iter().map(|x| mm(*x)).collect::<Vec<_>>().join(" / ");
    vec![
        Check::new(
            "when the pHRI is disabled the robot will reject human-applied force and keep the robot EE remain at a fixed position",
            format!(
                "each push (0.1 N for 1 s): 6.9 s after it the tool is within {} mm of where it was before",
                mm(HELD_M)
            ),
            format!("{} mm", list(returns)),
            worst(returns) <= HELD_M,
        ),
        Check::new(
            "When pHRI is enabled [see Fig. 10(c) and (d)], the robot EE can be freely moved by the human user to wherever the user wanted",
            format!(
                "each guided move: where the hand lets go, the tool is within {} mm of the target",
                mm(HELD_M)
            ),
            format!("{} mm", list(reaches)),
            worst(reaches) <= HELD_M,
        ),
        Check::new(
            "the robot allows the surgeon to freely move it to a new position for adjusting the arthroscope view when necessary",
            format!(
                "each move: in the 2 s after the hand lets go the tool stays within {} mm",
                mm(HELD_M)
            ),
            format!("{} mm", list(creeps)),
            worst(creeps) <= HELD_M,
        ),
    ]
}

/// Fig. 10's positions with pHRI off and on, pushes and moves shaded, and the paths in
/// the two planes with the targets and where the hand let go.
fn fig10_panels(off: &Done, on: &Done, released: &[Vector3<f64>]) -> Vec<Panel> {
    let s_off = &off.result.samples;
    let s_on = &on.result.samples;
    let pushes: Vec<(f64, f64)> = PUSH_TIMES_S.iter().map(|&t| (t, t + PUSH_S)).collect();
    let moves: Vec<(f64, f64)> = PUSH_TIMES_S.iter().map(|&t| (t, t + MOVE_S)).collect();
    let phri_part = crate::figures::judge::since(s_on, PUSH_TIMES_S[0] - 1.0);
    let targets: Vec<Vector3<f64>> = GUIDE_TARGETS_M.iter().map(|&x| Vector3::from(x)).collect();
    let plane_markers = |h: usize, v: usize| {
        vec![
            Marker {
                label: "targets".into(),
                points: targets.iter().map(|x| (x[h], x[v])).collect(),
                color: 3,
            },
            Marker {
                label: "let go".into(),
                points: released.iter().map(|x| (x[h], x[v])).collect(),
                color: 2,
            },
        ]
    };
    let releases: Vec<f64> = PUSH_TIMES_S.iter().map(|&t| t + MOVE_S).collect();
    vec![
        Panel {
            title: "(a) position, pHRI disabled (pushes shaded)".into(),
            x_label: "t [s]".into(),
            y_label: "position [m]".into(),
            series: position_series(s_off),
            shaded: pushes.clone(),
            ..Panel::default()
        },
        Panel {
            title: "(b) computed torque, pHRI disabled".into(),
            x_label: "t [s]".into(),
            y_label: "tau [N m]".into(),
            series: torque_series(s_off),
            shaded: pushes,
            ..Panel::default()
        },
        Panel {
            title: "(c) path, pHRI enabled, x-y".into(),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![path(phri_part, 0, 1)],
            markers: plane_markers(0, 1),
            equal_aspect: true,
            ..Panel::default()
        },
        Panel {
            title: "(d) position, pHRI enabled (moves shaded, let go in blue)".into(),
            x_label: "t [s]".into(),
            y_label: "position [m]".into(),
            series: position_series(s_on),
            shaded: moves,
            v_lines: releases,
            ..Panel::default()
        },
        Panel {
            title: "(c') path, pHRI enabled, z-y".into(),
            x_label: "z [m]".into(),
            y_label: "y [m]".into(),
            series: vec![path(phri_part, 2, 1)],
            markers: plane_markers(2, 1),
            equal_aspect: true,
            ..Panel::default()
        },
    ]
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
        paper_figure: false,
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
    let notes = vec![format!(
        "Settling (error below 0.5 mm from then on): Git {} s, De Luca-Panzieri every 1 s {} s, per sample {} s. The baseline needs the set-point's inverse kinematics and joint gains; Git works in Cartesian space and also tracks (Fig. 6).",
        opt_s(done[0].metrics.settle_time_s),
        opt_s(done[1].metrics.settle_time_s),
        opt_s(done[2].metrics.settle_time_s)
    )];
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
            paper_values: Vec::new(),
            checks: deluca_checks(done, mg),
            notes,
        },
    )
}

/// The paper's sentences on the baseline: each law learns the weight and holds.
fn deluca_checks(done: &[Done], mg: f64) -> Vec<Check> {
    let final_u_y = |d: &Done| {
        mean(crate::figures::judge::tail(&d.result.samples, 1.0), |x| {
            x.u_n.y
        })
    };
    let learns = done
        .iter()
        .all(|d| (final_u_y(d) - mg).abs() <= CONVERGED * mg);
    let holds = done.iter().all(|d| d.metrics.final_error_m <= HELD_M);
    let list = |f: &dyn Fn(&Done) -> String| done.iter().map(f).collect::<Vec<_>>().join(" / ");
    vec![
        Check::new(
            "The learning scheme completes the required gravity compensation at the final steady state in set-point regulation tasks",
            format!(
                "Git, De Luca-Panzieri every 1 s, and scaled per sample: u_y's last-second mean (the baseline's joint torque mapped to Cartesian) within {:.0} % of m g = {mg:.4} N",
                CONVERGED * 100.0
            ),
            list(&|d| format!("{:.4} N", final_u_y(d))),
            learns,
        ),
        Check::new(
            "It can iteratively learn the constant gravity without the need of introducing an integral error term or using high-gain feedback",
            format!(
                "all three hold the set-point within {} mm at the end",
                mm(HELD_M)
            ),
            list(&|d| format!("{} mm", mm(d.metrics.final_error_m))),
            holds,
        ),
    ]
}
