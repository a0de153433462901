//! Fig. 7: the learning curves of the set-point beside those of the concave square, per
//! payload and rate, the payload attached at `ATTACH_S`.

use super::common::{G, joined, letter, mg_line};
use super::judge::{ALIKE, ATTACH_S, Check, since};
use super::runs::{ETAS, LEARN_S, PAYLOADS_G, set_point, track};
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::{Learner, Scenario};
use steady_plot::{Figure, Panel};

/// Per payload, per rate: the set-point run, then the tracking one.
pub fn job() -> Job {
    let mut runs = Vec::new();
    for grams in PAYLOADS_G {
        for eta in ETAS {
            let tracking = Scenario {
                duration_s: ATTACH_S + LEARN_S,
                ..track(grams, Learner::Git, eta)
            };
            runs.push((
                format!("{grams} g eta={eta} set-point"),
                set_point(grams, Learner::Git, eta),
            ));
            runs.push((format!("{grams} g eta={eta} tracking"), tracking));
        }
    }
    Job {
        name: "fig07",
        title: "learning curves, set-point against tracking",
        paper_figure: true,
        runs,
        finish,
    }
}

/// The RMS gap between the set-point's and the tracking's u_y after the attach, as a
/// fraction of m g.
fn gap(pair: &[Done], mg: f64) -> f64 {
    let a = since(&pair[0].result.samples, ATTACH_S);
    let b = since(&pair[1].result.samples, ATTACH_S);
    let squares = a.iter().zip(b).map(|(x, y)| (x.u_n.y - y.u_n.y).powi(2));
    (squares.sum::<f64>() / a.len().max(1) as f64).sqrt() / mg
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let per_payload = 2 * ETAS.len();
    // gaps[payload][eta]
    let gaps: Vec<[f64; 3]> = done
        .chunks(per_payload)
        .zip(PAYLOADS_G)
        .map(|(group, grams)| {
            std::array::from_fn(|k| gap(&group[2 * k..2 * k + 2], grams / 1e3 * G))
        })
        .collect();
    let rows = PAYLOADS_G
        .iter()
        .zip(&gaps)
        .flat_map(|(grams, g)| {
            ETAS.iter().zip(g).map(move |(eta, gap)| {
                vec![
                    format!("{grams} g eta={eta}"),
                    format!("{:.1}", gap * 100.0),
                ]
            })
        })
        .collect();
    let figure = Figure {
        title: "Fig. 7: gravity learning, set-point against tracking (payload at 3 s)".into(),
        cols: 3,
        panels: done
            .chunks(per_payload)
            .enumerate()
            .map(|(p, g)| panel(p, g))
            .collect(),
    };
    let section = Section {
        header: vec!["case", "RMS gap of u_y after the attach [% m g]"],
        rows,
        checks: checks(&gaps),
        ..Section::default()
    };
    (figure, section)
}

fn checks(gaps: &[[f64; 3]]) -> Vec<Check> {
    let worst = gaps.iter().flatten().copied().fold(0.0, f64::max);
    let c_smallest = (0..ETAS.len()).all(|k| gaps[2][k] <= gaps[0][k] && gaps[2][k] <= gaps[1][k]);
    let by_eta = |p: usize| joined(gaps[p].iter().map(|g| format!("{:.2}", g * 100.0)), " / ");
    vec![
        Check::new(
            "the gravity learning behavior is very similar and has almost the same converging process",
            format!(
                "every payload and rate: the RMS gap between the set-point and the tracking u_y after the attach is at most {:.0} % of m g",
                ALIKE * 100.0
            ),
            format!("worst {:.1} %", worst * 100.0),
            worst <= ALIKE,
        ),
        Check::new(
            "Especially in Fig. 7(c), the gravity learning behavior is almost the same in the two scenarios",
            "for every rate the 250 g gap is the smallest of the three payloads",
            format!(
                "25 g: {}; 125 g: {}; 250 g: {} % (eta = 0.001 / 0.005 / 0.025)",
                by_eta(0),
                by_eta(1),
                by_eta(2)
            ),
            c_smallest,
        ),
    ]
}

/// Payload `p`'s learned force, set-point solid and tracking dashed, per rate.
fn panel(p: usize, group: &[Done]) -> Panel {
    let grams = PAYLOADS_G[p];
    let mut series: Vec<_> = group
        .chunks(2)
        .zip(ETAS)
        .enumerate()
        .flat_map(|(k, (pair, eta))| {
            [
                series_t(
                    &pair[0].result.samples,
                    &format!("set-point, eta = {eta}"),
                    k,
                    false,
                    |x| x.u_n.y,
                ),
                series_t(
                    &pair[1].result.samples,
                    &format!("tracking, eta = {eta}"),
                    k,
                    true,
                    |x| x.u_n.y,
                ),
            ]
        })
        .collect();
    series.push(mg_line(&group[0].result.samples, grams));
    time_panel(
        format!("({}) Case #{}, {grams} g", letter(p), p + 1),
        "u_y [N]",
        series,
    )
}
