//! Fig. 11: the application, as the paper ran it on a training simulator: the robot holds
//! an arthroscope still, the surgeon moves it by hand to a new view with pHRI on, and the
//! robot holds it still again. Simulated with the experiments' plant (model 20 % off,
//! joint friction) and the increased-stiffness gains of Table I.

use super::fmt::mm;
use super::judge::{Check, HELD_M, mean, spread_m, window};
use super::{Done, Job, Section};
use crate::output::{position_series, series_t, torque_series};
use crate::scenario::{Hand, HandAction, PERIOD_S, Scenario};
use nalgebra::Vector3;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Panel};

/// The paper does not give the arthroscope's mass; 60 g is a small-joint scope with its
/// light cable partly carried (an assumption), 0.59 N, within the arm's 1.4 N continuous.
pub const SCOPE_KG: f64 = 0.060;
/// Mounted once the robot holds, after the start-up interpolation.
const MOUNT_S: f64 = 3.0;
const HOLD_1_S: (f64, f64) = (8.0, 14.0);
const PHRI_S: (f64, f64) = (14.0, 18.5);
const MOVE_S: (f64, f64) = (14.5, 17.5);
const HOLD_2_S: (f64, f64) = (19.5, 30.0);
const NEW_VIEW_M: [f64; 3] = [0.03, 0.03, 0.015];

pub fn jobs() -> Vec<Job> {
    let start = Scenario::default();
    let scenario = Scenario {
        gains: ImpedanceGains::table_i_increased_stiffness(),
        duration_s: HOLD_2_S.1,
        payload_events: vec![(MOUNT_S, SCOPE_KG)],
        model_error: 0.2,
        friction: true,
        phri_windows: vec![PHRI_S],
        hands: vec![Hand {
            start_s: MOVE_S.0,
            duration_s: MOVE_S.1 - MOVE_S.0,
            action: HandAction::Move {
                from_m: start.set_point_m,
                to_m: Vector3::from(NEW_VIEW_M),
                stiffness_n_per_m: super::experiments::HAND_STIFFNESS_N_PER_M,
                damping_n_s_per_m: super::experiments::HAND_DAMPING_N_S_PER_M,
            },
        }],
        ..start
    };
    vec![Job {
        name: "fig11",
        title: "the application: hold the arthroscope, move it by hand, hold again",
        paper_figure: true,
        runs: vec![("arthroscope".into(), scenario)],
        finish: finish_fig11,
    }]
}

fn finish_fig11(done: &[Done]) -> (Figure, Section) {
    let s = &done[0].result.samples;
    let at = |t: f64| s[((t / PERIOD_S).round() as usize).min(s.len() - 1)].x_m;
    let (h1, h2) = (
        window(s, HOLD_1_S.0, HOLD_1_S.1),
        window(s, HOLD_2_S.0, HOLD_2_S.1),
    );
    let centre = |w: &[crate::sim::Sample]| {
        Vector3::new(
            mean(w, |x| x.x_m.x),
            mean(w, |x| x.x_m.y),
            mean(w, |x| x.x_m.z),
        )
    };
    let (c1, c2) = (centre(h1), centre(h2));
    let let_go = at(MOVE_S.1);
    let (spread1, spread2) = (spread_m(h1), spread_m(h2));
    let moved = (c2 - c1).norm();
    let from_let_go = (c2 - let_go).norm();
    let mg = SCOPE_KG * 9.81;
    let u1 = mean(h1, |x| x.u_n.y);
    let rows = vec![
        vec![
            "scope mounted".into(),
            format!("{MOUNT_S} s, {:.0} g", SCOPE_KG * 1e3),
        ],
        vec![
            "hold 1 (shaded)".into(),
            format!("{}-{} s, spread {} mm", HOLD_1_S.0, HOLD_1_S.1, mm(spread1)),
        ],
        vec![
            "pHRI on; the hand moves the scope".into(),
            format!(
                "{}-{} s; the hand {}-{} s to [{}, {}, {}] mm",
                PHRI_S.0,
                PHRI_S.1,
                MOVE_S.0,
                MOVE_S.1,
                NEW_VIEW_M[0] * 1e3,
                NEW_VIEW_M[1] * 1e3,
                NEW_VIEW_M[2] * 1e3
            ),
        ],
        vec![
            "hold 2 (shaded)".into(),
            format!("{}-{} s, spread {} mm", HOLD_2_S.0, HOLD_2_S.1, mm(spread2)),
        ],
        vec![
            "learned force in hold 1".into(),
            format!("{u1:.4} N (m g = {mg:.4} N)"),
        ],
    ];
    (
        Figure {
            title: "Fig. 11 (simulated): holding the arthroscope, a view change by hand, holding again"
                .into(),
            cols: 3,
            panels: fig11_panels(s),
        },
        Section {
            header: vec!["phase", "value"],
            rows,
            paper_values: Vec::new(),
            checks: fig11_checks([spread1, spread2], moved, from_let_go),
            notes: vec![
                "The paper shows this on a FAST arthroscopy trainer; here the plant is the experiments' simulated robot (model 20 % off, joint friction), Km = 200 I, Dm = 2 I (Table I, increased stiffness), eta = 0.001. No disturbance is applied during the holds; the hand is the one of Fig. 10.".into(),
                "The same figure from a live run: `steadyctl demo` draws it from its recording (docs/lab.md).".into(),
            ],
        },
    )
}

/// The paper's sentences on Fig. 11: both holds still, the second where the hand left
/// the scope.
fn fig11_checks(spreads_m: [f64; 2], moved: f64, from_let_go: f64) -> Vec<Check> {
    let [spread1, spread2] = spreads_m;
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
                mm(moved),
                mm(from_let_go)
            ),
            moved >= 0.010 && from_let_go <= HELD_M,
        ),
    ]
}

/// Fig. 11's position, torque and learned force over the session, holds shaded.
fn fig11_panels(s: &[crate::sim::Sample]) -> Vec<Panel> {
    let mg = SCOPE_KG * 9.81;
    let shaded = vec![HOLD_1_S, HOLD_2_S];
    vec![
        Panel {
            title: "(a) position (holds shaded)".into(),
            x_label: "t [s]".into(),
            y_label: "position [m]".into(),
            series: position_series(s),
            shaded: shaded.clone(),
            ..Panel::default()
        },
        Panel {
            title: "(b) torque sent".into(),
            x_label: "t [s]".into(),
            y_label: "tau [N m]".into(),
            series: torque_series(s),
            shaded: shaded.clone(),
            ..Panel::default()
        },
        Panel {
            title: "(c) learned force".into(),
            x_label: "t [s]".into(),
            y_label: "u_y [N]".into(),
            series: vec![
                series_t(s, "u_y", 0, false, |x| x.u_n.y),
                series_t(s, "m g of the scope", 7, true, move |x| {
                    if x.t_s >= MOUNT_S { mg } else { 0.0 }
                }),
            ],
            shaded,
            ..Panel::default()
        },
    ]
}
