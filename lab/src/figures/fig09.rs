//! Fig. 9: the paper's second experiment, simulated: Git at two rates beside the NDOB's
//! lumped estimate, without and with 25 g, on the experiments' robot.

use super::common::{G, final_u_y, last_period, letter};
use super::judge::{ACCURATE, CONVERGED, Check, mean, rms};
use super::runs::experiment_track;
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::{Learner, Observer, Scenario};
use crate::sim::Sample;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Panel};

const ETAS: [f64; 2] = [0.001, 0.01];

pub fn job() -> Job {
    let stiff = ImpedanceGains::table_i_increased_stiffness();
    let mut runs = Vec::new();
    for (case, payload) in [("no payload", vec![]), ("25 g", vec![(0.0, 0.025)])] {
        for eta in ETAS {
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
        finish,
    }
}

/// The NDOB's estimate as the Cartesian force that cancels it, y (0 where none ran).
fn ndob_y(x: &Sample) -> f64 {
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

fn finish(done: &[Done]) -> (Figure, Section) {
    let rows = done
        .iter()
        .map(|d| {
            vec![
                d.label.clone(),
                format!("{:.4}", gap(d)),
                format!("{:.4}", size(d)),
                format!("{:.4}", final_u_y(d)),
                format!("{:.4}", mean(last_period(d), ndob_y)),
            ]
        })
        .collect();
    let figure = Figure {
        title: "Fig. 9 (simulated): Git and NDOB estimates along y".into(),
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
            "RMS |u_y - NDOB_y| [N]",
            "RMS NDOB_y [N]",
            "mean u_y [N]",
            "mean NDOB_y [N]",
        ],
        rows,
        checks: checks(done),
        notes: vec![format!(
            "The NDOB (gain {}) runs beside Git in each run and is drawn for each; gaps are over the last period of the square.",
            crate::sim::NDOB_GAIN
        )],
        ..Section::default()
    };
    (figure, section)
}

/// Case `i` (without, with 25 g): Git at each rate, each beside its run's NDOB.
fn panel(i: usize, pair: &[Done]) -> Panel {
    let series = pair
        .iter()
        .zip(ETAS)
        .enumerate()
        .flat_map(|(k, (d, eta))| {
            let s = &d.result.samples;
            [
                series_t(s, &format!("Git, eta = {eta}"), k, false, |x| x.u_n.y),
                series_t(s, &format!("NDOB of the eta = {eta} run"), k, true, |x| {
                    x.d_hat_n.map_or(f64::NAN, |v| v.y)
                }),
            ]
        })
        .collect();
    let case = if i == 0 {
        "without payload"
    } else {
        "with 25 g"
    };
    time_panel(
        format!("({}) {case}", letter(i)),
        "estimate along y [N]",
        series,
    )
}

/// The paper's sentences on Fig. 9, Git against the NDOB.
fn checks(done: &[Done]) -> Vec<Check> {
    let (slow0, fast0, slow25, fast25) = (&done[0], &done[1], &done[2], &done[3]);
    let accurate = |d: &Done| gap(d) <= ACCURATE * size(d);
    let gravity_part = mean(last_period(slow25), |x| x.u_n.y - ndob_y(x));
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
                final_u_y(slow25),
                mean(last_period(slow25), ndob_y)
            ),
            gravity_part.abs() <= CONVERGED * 0.025 * G,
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
