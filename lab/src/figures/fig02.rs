//! Fig. 2: the steady-state scaling strategy, one update every T_it against eta = PERIOD_S /
//! T_it per sample, 25 g attached at `ATTACH_S`.

use super::common::{G, final_u_y, joined, letter, mg_line, opt_s};
use super::judge::{ALIKE, ATTACH_S, Check, learned_by, since};
use super::runs::with_payload;
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::{PERIOD_S, Scenario};
use crate::sim::Sample;
use steady_plot::{Figure, Panel};

const T_ITS: [f64; 4] = [0.5, 1.0, 2.0, 3.0];
const MG: f64 = 0.025 * G;

/// Per T_it, the staircase (eta = 1 every T_it) and then the per-sample form.
pub fn job() -> Job {
    let run = |eta, t_it_s| {
        let s = Scenario {
            eta,
            t_it_s,
            duration_s: ATTACH_S + 20.0,
            ..Scenario::default()
        };
        with_payload(s, 25.0, ATTACH_S)
    };
    let mut runs = Vec::new();
    for t_it in T_ITS {
        let scaled = PERIOD_S / t_it;
        runs.push((format!("T_it={t_it}s eta=1"), run(1.0, t_it)));
        runs.push((
            format!("T_it=0.001s eta={scaled:.6}"),
            run(scaled, PERIOD_S),
        ));
    }
    Job {
        name: "fig02",
        title: "steady-state scaling strategy (25 g, set-point)",
        paper_figure: true,
        runs,
        finish,
    }
}

/// The staircase (one update every T_it) against the per-sample curve, at the instants
/// the staircase updates: what "alike" can mean for a staircase beside a smooth curve.
fn staircase_gap(stepped: &[Sample], scaled: &[Sample], t_it_s: f64) -> f64 {
    let every = (t_it_s / PERIOD_S).round() as usize;
    let at: Vec<usize> = (1..)
        .map(|k| k * every)
        .take_while(|&i| i < stepped.len())
        .filter(|&i| stepped[i].t_s >= ATTACH_S)
        .collect();
    (at.iter()
        .map(|&i| (stepped[i].u_n.y - scaled[i].u_n.y).powi(2))
        .sum::<f64>()
        / at.len().max(1) as f64)
        .sqrt()
}

fn finish(done: &[Done]) -> (Figure, Section) {
    // Per T_it, as a fraction of m g.
    let gaps: Vec<f64> = done
        .chunks(2)
        .zip(T_ITS)
        .map(|(pair, t_it)| {
            staircase_gap(&pair[0].result.samples, &pair[1].result.samples, t_it) / MG
        })
        .collect();
    let rows = done
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let uy = final_u_y(d);
            vec![
                d.label.clone(),
                format!("{uy:.4}"),
                format!("{:.2}", (uy - MG) / MG * 100.0),
                opt_s(learned_by(since(&d.result.samples, ATTACH_S), MG, 0.02)),
                format!("{:.1}", gaps[k / 2] * 100.0),
            ]
        })
        .collect();
    let figure = Figure {
        title: "Fig. 2: scaling T_it down to the sample time with eta (25 g attached at 3 s)"
            .into(),
        cols: 2,
        panels: done
            .chunks(2)
            .enumerate()
            .map(|(i, pair)| panel(i, pair))
            .collect(),
    };
    let section = Section {
        header: vec![
            "run",
            "final u_y [N]",
            "u_y - m g [%]",
            "within 2 % of m g from [s]",
            "gap at the updates [% m g]",
        ],
        rows,
        paper_values: vec![[
            "learned force u_y [N]".into(),
            format!("m g = {MG:.4}"),
            format!("{:.4} (T_it = 0.5 s, per sample)", final_u_y(&done[1])),
        ]],
        checks: checks(done, &gaps),
        notes: vec![format!(
            "Not claimed by the paper: the gap {} as T_it grows ({} %).",
            if gaps.windows(2).all(|w| w[0] <= w[1]) {
                "grows steadily"
            } else {
                "does not grow steadily"
            },
            gap_list(&gaps)
        )],
    };
    (figure, section)
}

fn gap_list(gaps: &[f64]) -> String {
    joined(gaps.iter().map(|g| format!("{:.1}", g * 100.0)), " / ")
}

fn checks(done: &[Done], gaps: &[f64]) -> Vec<Check> {
    let worst_final = done
        .iter()
        .map(|d| (final_u_y(d) - MG).abs() / MG)
        .fold(0.0, f64::max);
    vec![
        Check::new(
            "the steady-state scaling strategy is effective and reasonably sound",
            format!("both forms, every T_it: u_y's last-second mean within 2 % of m g = {MG:.4} N"),
            format!("worst {:.2} %", worst_final * 100.0),
            worst_final < 0.02,
        ),
        Check::new(
            "Especially in Fig. 2(a), the similarity between the with-scaling scenario and the without-scaling scenario is clearly revealed",
            format!(
                "at T_it = 0.5 s the RMS gap at the staircase's updates is at most {:.0} % of m g",
                ALIKE * 100.0
            ),
            format!("{:.1} %", gaps[0] * 100.0),
            gaps[0] <= ALIKE,
        ),
        Check::new(
            "Especially in Fig. 2(a)",
            "the gap is smallest at T_it = 0.5 s",
            format!("gaps {} % for T_it = 0.5 / 1 / 2 / 3 s", gap_list(gaps)),
            gaps.iter().all(|g| *g >= gaps[0]),
        ),
    ]
}

/// Panel `i`: T_it's two forms of the learned force.
fn panel(i: usize, pair: &[Done]) -> Panel {
    let (stepped, scaled) = (&pair[0].result.samples, &pair[1].result.samples);
    time_panel(
        format!("({}) T_it = {} s", letter(i), T_ITS[i]),
        "u_y [N]",
        vec![
            series_t(stepped, "without scaling, eta = 1", 2, false, |s| s.u_n.y),
            series_t(scaled, "with scaling, per sample", 0, true, |s| s.u_n.y),
            mg_line(stepped, 25.0),
        ],
    )
}
