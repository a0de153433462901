//! Fig. 10: the paper's third experiment, simulated: a set-point held with 25 g, five
//! pushes with pHRI disabled, five moves by hand with it enabled.

use super::common::{mm, sample_at};
use super::judge::{Check, HELD_M, since, window};
use super::runs::{HAND_DAMPING_N_S_PER_M, HAND_STIFFNESS_N_PER_M, MODEL_ERROR};
use super::{Done, Job, Section};
use crate::output::{position_series, time_panel, torque_series};
use crate::scenario::{Hand, HandAction, Scenario};
use crate::sim::Sample;
use nalgebra::Vector3;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Marker, Panel, Series};

/// Learning settles over the first 15 s; then an interaction every 8 s, so that what one
/// push taught the learned term is unlearned before the next.
const PUSH_TIMES_S: [f64; 5] = [15.0, 23.0, 31.0, 39.0, 47.0];
const PUSH_S: f64 = 1.0;
/// A guided move: the hand follows a minimum-jerk path to the target over 80 % of this,
/// holds the tool there, and lets go at its end.
const MOVE_S: f64 = 2.0;
const END_S: f64 = 55.0;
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

pub fn job() -> Job {
    let base = Scenario {
        gains: ImpedanceGains::table_i_experiment(),
        duration_s: END_S,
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
    // Each move starts where the one before left the tool.
    let froms = std::iter::once(base.set_point_m).chain(GUIDE_TARGETS_M.map(Vector3::from));
    let guides = PUSH_TIMES_S
        .iter()
        .zip(froms.zip(GUIDE_TARGETS_M))
        .map(|(&t, (from_m, to))| Hand {
            start_s: t,
            duration_s: MOVE_S,
            action: HandAction::Move {
                from_m,
                to_m: Vector3::from(to),
                stiffness_n_per_m: HAND_STIFFNESS_N_PER_M,
                damping_n_s_per_m: HAND_DAMPING_N_S_PER_M,
            },
        })
        .collect();
    let disabled = Scenario {
        hands: pushes,
        ..base.clone()
    };
    let enabled = Scenario {
        hands: guides,
        phri_windows: vec![(PUSH_TIMES_S[0] - 1.0, END_S)],
        ..base
    };
    Job {
        name: "fig10",
        title: "simulated experiment: set-point with pHRI disabled and enabled",
        paper_figure: true,
        runs: vec![
            ("pHRI disabled, five pushes".into(), disabled),
            ("pHRI enabled, five guided moves".into(), enabled),
        ],
        finish,
    }
}

/// One push with pHRI off and the move by hand at the same time with it on.
struct Interaction {
    deflection_m: f64,
    /// From where the tool was before the push, 6.9 s after it.
    back_m: f64,
    let_go: Vector3<f64>,
    /// From the target where the hand lets go.
    reach_m: f64,
    /// In the 2 s after the let-go.
    creep_m: f64,
}

fn interaction(off: &[Sample], on: &[Sample], t: f64, target: Vector3<f64>) -> Interaction {
    let before = sample_at(off, t - 0.1).x_m;
    let let_go = sample_at(on, t + MOVE_S).x_m;
    Interaction {
        deflection_m: window(off, t, t + PUSH_S)
            .iter()
            .map(|x| (x.x_m - before).norm())
            .fold(0.0, f64::max),
        back_m: (sample_at(off, t + 7.9).x_m - before).norm(),
        let_go,
        reach_m: (let_go - target).norm(),
        creep_m: (sample_at(on, t + MOVE_S + 2.0).x_m - let_go).norm(),
    }
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let (off, on) = (&done[0].result.samples, &done[1].result.samples);
    let interactions: Vec<Interaction> = PUSH_TIMES_S
        .iter()
        .zip(GUIDE_TARGETS_M)
        .map(|(&t, target)| interaction(off, on, t, Vector3::from(target)))
        .collect();
    let rows = interactions
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let cells = [i.deflection_m, i.back_m, i.reach_m, i.creep_m];
            std::iter::once(format!("{}", k + 1))
                .chain(cells.map(mm))
                .collect()
        })
        .collect();
    let released: Vec<Vector3<f64>> = interactions.iter().map(|i| i.let_go).collect();
    let figure = Figure {
        title: "Fig. 10 (simulated): set-point regulation with pHRI".into(),
        cols: 2,
        panels: panels(off, on, &released),
    };
    let section = Section {
        header: vec![
            "interaction",
            "max deflection by the push, off [mm]",
            "6.9 s after, from before, off [mm]",
            "from the target at let-go, on [mm]",
            "creep in the 2 s after, on [mm]",
        ],
        rows,
        checks: checks(&interactions),
        notes: vec![format!(
            "The hand that guides is a spring-damper ({HAND_STIFFNESS_N_PER_M} N/m, {HAND_DAMPING_N_S_PER_M} N s/m, a human arm's endpoint values) pulled along a minimum-jerk path to the target; the pushes are constant forces. The plant has the 20 % model error and joint friction of Figs. 8-9."
        )],
        ..Section::default()
    };
    (figure, section)
}

/// The paper's sentences on Fig. 10: each push rejected, each move reaching its target
/// and staying there.
fn checks(interactions: &[Interaction]) -> Vec<Check> {
    let held = mm(HELD_M);
    let check = |paper, criterion: String, value: fn(&Interaction) -> f64| {
        let values: Vec<String> = interactions.iter().map(|i| mm(value(i))).collect();
        let worst = interactions.iter().map(value).fold(0.0, f64::max);
        Check::new(
            paper,
            criterion,
            format!("{} mm", values.join(" / ")),
            worst <= HELD_M,
        )
    };
    vec![
        check(
            "when the pHRI is disabled the robot will reject human-applied force and keep the robot EE remain at a fixed position",
            format!(
                "each push (0.1 N for 1 s): 6.9 s after it the tool is within {held} mm of where it was before"
            ),
            |i| i.back_m,
        ),
        check(
            "When pHRI is enabled [see Fig. 10(c) and (d)], the robot EE can be freely moved by the human user to wherever the user wanted",
            format!(
                "each guided move: where the hand lets go, the tool is within {held} mm of the target"
            ),
            |i| i.reach_m,
        ),
        check(
            "the robot allows the surgeon to freely move it to a new position for adjusting the arthroscope view when necessary",
            format!("each move: in the 2 s after the hand lets go the tool stays within {held} mm"),
            |i| i.creep_m,
        ),
    ]
}

/// The tool's path in the plane of two axes (0 x, 1 y, 2 z), `horizontal` first.
fn path(samples: &[Sample], horizontal: usize, vertical: usize) -> Series {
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

/// Fig. 10's positions with pHRI off and on, pushes and moves shaded, and the paths in
/// the two planes with the targets and where the hand let go.
fn panels(off: &[Sample], on: &[Sample], released: &[Vector3<f64>]) -> Vec<Panel> {
    let pushes: Vec<(f64, f64)> = PUSH_TIMES_S.iter().map(|&t| (t, t + PUSH_S)).collect();
    let moves: Vec<(f64, f64)> = PUSH_TIMES_S.iter().map(|&t| (t, t + MOVE_S)).collect();
    let phri_part = since(on, PUSH_TIMES_S[0] - 1.0);
    let targets: Vec<Vector3<f64>> = GUIDE_TARGETS_M.iter().map(|&x| Vector3::from(x)).collect();
    let plane = |title: &str, x_label: &str, h: usize, v: usize| {
        let marker = |label: &str, points: &[Vector3<f64>], color| Marker {
            label: label.into(),
            points: points.iter().map(|x| (x[h], x[v])).collect(),
            color,
        };
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: "y [m]".into(),
            series: vec![path(phri_part, h, v)],
            markers: vec![
                marker("targets", &targets, 3),
                marker("let go", released, 2),
            ],
            equal_aspect: true,
            ..Panel::default()
        }
    };
    vec![
        Panel {
            shaded: pushes.clone(),
            ..time_panel(
                "(a) position, pHRI disabled (pushes shaded)",
                "position [m]",
                position_series(off),
            )
        },
        Panel {
            shaded: pushes,
            ..time_panel(
                "(b) computed torque, pHRI disabled",
                "tau [N m]",
                torque_series(off),
            )
        },
        plane("(c) path, pHRI enabled, x-y", "x [m]", 0, 1),
        Panel {
            shaded: moves,
            v_lines: PUSH_TIMES_S.iter().map(|&t| t + MOVE_S).collect(),
            ..time_panel(
                "(d) position, pHRI enabled (moves shaded, let go in blue)",
                "position [m]",
                position_series(on),
            )
        },
        plane("(c') path, pHRI enabled, z-y", "z [m]", 2, 1),
    ]
}
