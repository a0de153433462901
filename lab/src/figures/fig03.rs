//! Fig. 3: the pure impedance controller on the set-point, Cases #0-#3 (no payload, then
//! 25, 125 and 250 g attached at `ATTACH_S`).

use super::common::{Shifts, expected_shift, letter, mm};
use super::judge::{Check, VERY_GOOD};
use super::runs::{PAYLOADS_G, set_point};
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::{Learner, Scenario};
use crate::sim::Sample;
use steady_plot::{Figure, Panel};

pub fn job() -> Job {
    let runs = [0.0, 25.0, 125.0, 250.0]
        .into_iter()
        .map(|g| {
            let s = Scenario {
                duration_s: 10.0,
                ..set_point(g, Learner::None, 0.0)
            };
            (format!("{g} g"), s)
        })
        .collect();
    Job {
        name: "fig03",
        title: "pure impedance, set-point (Cases #0-#3)",
        paper_figure: true,
        runs,
        finish,
    }
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let mut shifts = Shifts::default();
    let mut rows = Vec::new();
    for d in done {
        let grams = d.result.scenario.final_payload_kg() * 1e3;
        let expected = expected_shift(grams);
        let got = d.metrics.steady_offset_m[1];
        let difference = if grams > 0.0 {
            shifts.add("offset y", grams, got);
            format!("{:.2}", (got - expected).abs() / expected.abs() * 100.0)
        } else {
            "-".into()
        };
        rows.push(vec![d.label.clone(), mm(got), mm(expected), difference]);
    }
    let panels = done
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let title = format!("({}) Case #{i}, {}", letter(i), d.label);
            position_panel(title, &d.result.samples)
        })
        .collect();
    let figure = Figure {
        title: "Fig. 3: pure impedance controller, set-point [0.01, 0.04, 0] m (payload at 3 s)"
            .into(),
        cols: 2,
        panels,
    };
    let section = Section {
        header: vec![
            "payload",
            "offset y [mm]",
            "-m g / Km [mm]",
            "difference [%]",
        ],
        rows,
        checks: checks(done[0].metrics.final_error_m, &shifts),
        paper_values: shifts.paper_values,
        ..Section::default()
    };
    (figure, section)
}

fn checks(case0_error_m: f64, shifts: &Shifts) -> Vec<Check> {
    let smallest_shift = expected_shift(PAYLOADS_G[0]).abs();
    vec![
        Check::new(
            "with the ideal dynamic model and without any external disturbances, the impedance controller can achieve very good set-point regulation performance",
            format!(
                "Case #0: final error at most {:.0} % of the 25 g shift ({} mm)",
                VERY_GOOD * 100.0,
                mm(VERY_GOOD * smallest_shift)
            ),
            format!("{} mm", mm(case0_error_m)),
            case0_error_m <= VERY_GOOD * smallest_shift,
        ),
        Check::new(
            "the regulation result made by the same impedance controller shifted downward due to the incomplete gravity compensation",
            "each payload: the last second's mean y offset is downward and within 2 % of -m g / Km (the steady state of (8))",
            format!("worst {:.2} % off", shifts.worst_rel * 100.0),
            shifts.worst_rel < 0.02,
        ),
        Check::new(
            "as the weight of the external payload increases, the shifts get worse",
            "the offset grows with the payload (25 < 125 < 250 g)",
            shifts.list(),
            shifts.grow(),
        ),
    ]
}

/// x, y and z against their desired values.
fn position_panel(title: String, s: &[Sample]) -> Panel {
    let series = (0..3)
        .flat_map(|i| {
            let name = ["x", "y", "z"][i];
            [
                series_t(s, &format!("{name}_d"), i, true, move |x| x.x_d_m[i]),
                series_t(s, name, i, false, move |x| x.x_m[i]),
            ]
        })
        .collect();
    time_panel(title, "position [m]", series)
}
