//! Not a figure of the paper: Git beside the De Luca-Panzieri joint-space baseline, on the
//! set-point with 125 g from t = 0.

use super::common::{G, final_u_y, joined, mg_line, mm, opt_s};
use super::judge::{CONVERGED, Check, HELD_M};
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::{Learner, PERIOD_S, Scenario};
use steady_plot::Figure;

const MG: f64 = 0.125 * G;

pub fn job() -> Job {
    let git = Scenario {
        duration_s: 20.0,
        payload_events: vec![(0.0, 0.125)],
        ..Scenario::default()
    };
    let de_luca = |eta, t_it_s| Scenario {
        learner: Learner::DeLuca,
        eta,
        t_it_s,
        ..git.clone()
    };
    let runs = vec![
        ("Git, eta = 0.001 per sample".into(), git.clone()),
        (
            "De Luca-Panzieri, eta = 1 every 1 s".into(),
            de_luca(1.0, 1.0),
        ),
        (
            "De Luca-Panzieri, scaled per sample".into(),
            de_luca(0.001, PERIOD_S),
        ),
    ];
    Job {
        name: "baseline",
        title: "Git beside the De Luca-Panzieri joint-space baseline (125 g, set-point)",
        paper_figure: false,
        runs,
        finish,
    }
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let rows = done
        .iter()
        .map(|d| {
            let m = &d.metrics;
            vec![
                d.label.clone(),
                format!("{:.4}", m.learned_force_n[1]),
                opt_s(m.settle_time_s),
                mm(m.final_error_m),
                mm(m.max_error_m),
            ]
        })
        .collect();
    let settle = |i: usize| opt_s(done[i].metrics.settle_time_s);
    let section = Section {
        header: vec![
            "controller",
            "final u_y [N]",
            "settle [s]",
            "final error [mm]",
            "max error [mm]",
        ],
        rows,
        checks: checks(done),
        notes: vec![format!(
            "Settling (error below 0.5 mm from then on): Git {} s, De Luca-Panzieri every 1 s {} s, per sample {} s. The baseline needs the set-point's inverse kinematics and joint gains; Git works in Cartesian space and also tracks (Fig. 6).",
            settle(0),
            settle(1),
            settle(2)
        )],
        ..Section::default()
    };
    (figure(done), section)
}

fn figure(done: &[Done]) -> Figure {
    let each = |value: fn(&crate::sim::Sample) -> f64| {
        let series = done.iter().enumerate();
        series.map(move |(k, d)| series_t(&d.result.samples, &d.label, k, false, value))
    };
    let mut force: Vec<_> = each(|x| x.u_n.y).collect();
    force.push(mg_line(&done[0].result.samples, 125.0));
    Figure {
        title: "Git and the De Luca-Panzieri baseline".into(),
        cols: 2,
        panels: vec![
            time_panel(
                "(a) position error",
                "|x_d - x| [m]",
                each(|x| x.error_m()).collect(),
            ),
            time_panel("(b) learned force (Cartesian)", "u_y [N]", force),
        ],
    }
}

/// Each law learns the weight and holds the set-point.
fn checks(done: &[Done]) -> Vec<Check> {
    let list = |f: &dyn Fn(&Done) -> String| joined(done.iter().map(f), " / ");
    vec![
        Check::new(
            "The learning scheme completes the required gravity compensation at the final steady state in set-point regulation tasks",
            format!(
                "Git, De Luca-Panzieri every 1 s, and scaled per sample: u_y's last-second mean (the baseline's joint torque mapped to Cartesian) within {:.0} % of m g = {MG:.4} N",
                CONVERGED * 100.0
            ),
            list(&|d| format!("{:.4} N", final_u_y(d))),
            done.iter()
                .all(|d| (final_u_y(d) - MG).abs() <= CONVERGED * MG),
        ),
        Check::new(
            "It can iteratively learn the constant gravity without the need of introducing an integral error term or using high-gain feedback",
            format!(
                "all three hold the set-point within {} mm at the end",
                mm(HELD_M)
            ),
            list(&|d| format!("{} mm", mm(d.metrics.final_error_m))),
            done.iter().all(|d| d.metrics.final_error_m <= HELD_M),
        ),
    ]
}
