//! Fig. 5: the pure impedance controller on the concave square (33), Cases #0-#3 (no
//! payload, then 25, 125 and 250 g attached at `ATTACH_S`).

use super::common::{Shifts, expected_shift, last_period, mean_y_shift, mm, path_panel};
use super::judge::{Check, VERY_GOOD, rms};
use super::runs::{PAYLOADS_G, track};
use super::{Done, Job, Section};
use crate::scenario::Learner;
use steady_plot::Figure;

pub fn job() -> Job {
    let runs = [0.0, 25.0, 125.0, 250.0]
        .into_iter()
        .map(|g| (format!("{g} g"), track(g, Learner::None, 0.0)))
        .collect();
    Job {
        name: "fig05",
        title: "pure impedance, concave-square tracking (Cases #0-#3)",
        paper_figure: true,
        runs,
        finish,
    }
}

fn last_period_rmse(d: &Done) -> f64 {
    rms(last_period(d), |x| x.error_m())
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let mut shifts = Shifts::default();
    let mut rows = Vec::new();
    for d in done {
        let shift = mean_y_shift(d);
        let grams = d.result.scenario.final_payload_kg() * 1e3;
        if grams > 0.0 {
            shifts.add("mean y shift", grams, shift);
        }
        rows.push(vec![
            d.label.clone(),
            mm(last_period_rmse(d)),
            mm(shift),
            mm(expected_shift(grams)),
        ]);
    }
    let panels = done
        .iter()
        .enumerate()
        .map(|(i, d)| path_panel(i, &format!("Case #{i}, {}", d.label), d))
        .collect();
    let figure = Figure {
        title: "Fig. 5: pure impedance controller, concave square (last period, payload at 3 s)"
            .into(),
        cols: 2,
        panels,
    };
    let section = Section {
        header: vec![
            "payload",
            "RMSE [mm]",
            "mean y shift [mm]",
            "-m g / Km [mm]",
        ],
        rows,
        checks: checks(last_period_rmse(&done[0]), &shifts),
        paper_values: shifts.paper_values,
        ..Section::default()
    };
    (figure, section)
}

fn checks(case0_rmse_m: f64, shifts: &Shifts) -> Vec<Check> {
    let smallest_shift = expected_shift(PAYLOADS_G[0]).abs();
    vec![
        Check::new(
            "with the ideal dynamic model and without any external payloads attached, the impedance controller can achieve accurate trajectory tracking performance",
            format!(
                "Case #0: last period's RMS error at most {:.0} % of the 25 g shift ({} mm)",
                VERY_GOOD * 100.0,
                mm(VERY_GOOD * smallest_shift)
            ),
            format!("{} mm", mm(case0_rmse_m)),
            case0_rmse_m <= VERY_GOOD * smallest_shift,
        ),
        Check::new(
            "when an external payload-1 (25 g) is attached to the robot EE, the actual trajectory made by the same impedance controller shifted downward",
            "each payload: the last period's mean y shift is downward and within 5 % of -m g / Km (the payload's inertia, not in the model, adds a little)",
            format!("worst {:.2} % off", shifts.worst_rel * 100.0),
            shifts.worst_rel < 0.05,
        ),
        Check::new(
            "as the weight of the external payload increases, the shifted displacements get larger",
            "the shift grows with the payload (25 < 125 < 250 g)",
            shifts.list(),
            shifts.grow(),
        ),
    ]
}
