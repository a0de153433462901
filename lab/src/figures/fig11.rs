//! Fig. 11: the application, as the paper ran it on a training simulator: the robot holds
//! an arthroscope still, the surgeon moves it by hand to a new view with pHRI on, and the
//! robot holds it still again. Simulated with the experiments' plant (model 20 % off,
//! joint friction) and the increased-stiffness gains of Table I.

use super::common::{G, mm, sample_at, two_columns};
use super::judge::{Check, HELD_M, centre_m, mean, spread_m, window};
use super::runs::{HAND_DAMPING_N_S_PER_M, HAND_STIFFNESS_N_PER_M, MODEL_ERROR};
use super::{Done, Job, Section};
use crate::output::{position_series, series_t, time_panel, torque_series};
use crate::scenario::{Hand, HandAction, Scenario};
use crate::sim::Sample;
use nalgebra::Vector3;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Panel};

/// The paper does not give the arthroscope's mass; 60 g is a small-joint scope with its
/// light cable partly carried (an assumption), 0.59 N, within the arm's 1.4 N continuous.
const SCOPE_KG: f64 = 0.060;
const MG: f64 = SCOPE_KG * G;
/// Mounted once the robot holds, after the start-up interpolation.
const MOUNT_S: f64 = 3.0;
const HOLD_1_S: (f64, f64) = (8.0, 14.0);
const PHRI_S: (f64, f64) = (14.0, 18.5);
const MOVE_S: (f64, f64) = (14.5, 17.5);
const HOLD_2_S: (f64, f64) = (19.5, 30.0);
const NEW_VIEW_M: [f64; 3] = [0.03, 0.03, 0.015];

pub fn job() -> Job {
    let start = Scenario::default();
    let scenario = Scenario {
        gains: ImpedanceGains::table_i_increased_stiffness(),
        duration_s: HOLD_2_S.1,
        payload_events: vec![(MOUNT_S, SCOPE_KG)],
        model_error: MODEL_ERROR,
        friction: true,
        phri_windows: vec![PHRI_S],
        hands: vec![Hand {
            start_s: MOVE_S.0,
            duration_s: MOVE_S.1 - MOVE_S.0,
            action: HandAction::Move {
                from_m: start.set_point_m,
                to_m: Vector3::from(NEW_VIEW_M),
                stiffness_n_per_m: HAND_STIFFNESS_N_PER_M,
                damping_n_s_per_m: HAND_DAMPING_N_S_PER_M,
            },
        }],
        ..start
    };
    Job {
        name: "fig11",
        title: "the application: hold the arthroscope, move it by hand, hold again",
        paper_figure: true,
        runs: vec![("arthroscope".into(), scenario)],
        finish,
    }
}

/// The two holds and the move between them.
struct Reading {
    /// Each hold's largest distance from its mean position.
    spreads_m: [f64; 2],
    /// From the first hold's mean position to the second's.
    moved_m: f64,
    /// From where the hand let go to the second hold's mean position.
    from_let_go_m: f64,
    /// The learned force's mean over the first hold.
    u1_n: f64,
}

fn measure(s: &[Sample]) -> Reading {
    let holds = [HOLD_1_S, HOLD_2_S].map(|(from, to)| window(s, from, to));
    let [c1, c2] = holds.map(centre_m);
    Reading {
        spreads_m: holds.map(spread_m),
        moved_m: (c2 - c1).norm(),
        from_let_go_m: (c2 - sample_at(s, MOVE_S.1).x_m).norm(),
        u1_n: mean(holds[0], |x| x.u_n.y),
    }
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let s = &done[0].result.samples;
    let r = measure(s);
    let [spread1, spread2] = r.spreads_m;
    let view = NEW_VIEW_M.map(|x| x * 1e3);
    let rows = two_columns([
        (
            "scope mounted",
            format!("{MOUNT_S} s, {:.0} g", SCOPE_KG * 1e3),
        ),
        (
            "hold 1 (shaded)",
            format!("{}-{} s, spread {} mm", HOLD_1_S.0, HOLD_1_S.1, mm(spread1)),
        ),
        (
            "pHRI on; the hand moves the scope",
            format!(
                "{}-{} s; the hand {}-{} s to [{}, {}, {}] mm",
                PHRI_S.0, PHRI_S.1, MOVE_S.0, MOVE_S.1, view[0], view[1], view[2]
            ),
        ),
        (
            "hold 2 (shaded)",
            format!("{}-{} s, spread {} mm", HOLD_2_S.0, HOLD_2_S.1, mm(spread2)),
        ),
        (
            "learned force in hold 1",
            format!("{:.4} N (m g = {MG:.4} N)", r.u1_n),
        ),
    ]);
    let figure = Figure {
        title: "Fig. 11 (simulated): holding the arthroscope, a view change by hand, holding again"
            .into(),
        cols: 3,
        panels: panels(s),
    };
    let section = Section {
        header: vec!["phase", "value"],
        rows,
        checks: checks(&r),
        notes: vec![
            "The paper shows this on a FAST arthroscopy trainer; here the plant is the experiments' simulated robot (model 20 % off, joint friction), Km = 200 I, Dm = 2 I (Table I, increased stiffness), eta = 0.001. No disturbance is applied during the holds; the hand is the one of Fig. 10.".into(),
            "The same figure from a live run: `steadyctl demo` draws it from its recording (docs/lab.md).".into(),
        ],
            ..Section::default()
    };
    (figure, section)
}

/// The paper's sentences on Fig. 11: both holds still, the second where the hand left
/// the scope.
fn checks(r: &Reading) -> Vec<Check> {
    let [spread1, spread2] = r.spreads_m;
    vec![
        Check::new(
            "during these two periods, we can see that the robot EE position is accurately kept constant",
            format!(
                "in each shaded hold the tool stays within {} mm of its mean position",
                mm(HELD_M)
            ),
            format!("{} mm and {} mm", mm(spread1), mm(spread2)),
            spread1 <= HELD_M && spread2 <= HELD_M,
        ),
        Check::new(
            "the arthroscope can be freely moved to a new position for adjusting the scope view",
            format!(
                "the second hold is at least 10 mm from the first, and within {} mm of where the hand let go",
                mm(HELD_M)
            ),
            format!(
                "{} mm apart; {} mm from the let-go",
                mm(r.moved_m),
                mm(r.from_let_go_m)
            ),
            r.moved_m >= 0.010 && r.from_let_go_m <= HELD_M,
        ),
    ]
}

/// Fig. 11's position, torque and learned force over the session, holds shaded.
fn panels(s: &[Sample]) -> Vec<Panel> {
    let shaded = vec![HOLD_1_S, HOLD_2_S];
    let learned = vec![
        series_t(s, "u_y", 0, false, |x| x.u_n.y),
        series_t(s, "m g of the scope", 7, true, |x| {
            if x.t_s >= MOUNT_S { MG } else { 0.0 }
        }),
    ];
    vec![
        Panel {
            shaded: shaded.clone(),
            ..time_panel(
                "(a) position (holds shaded)",
                "position [m]",
                position_series(s),
            )
        },
        Panel {
            shaded: shaded.clone(),
            ..time_panel("(b) torque sent", "tau [N m]", torque_series(s))
        },
        Panel {
            shaded,
            ..time_panel("(c) learned force", "u_y [N]", learned)
        },
    ]
}
