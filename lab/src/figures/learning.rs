//! Git's learning curves, Figs. 4 (set-point) and 6 (concave square): per payload and rate,
//! the motion and the learned force, read, judged against the paper and drawn.

use super::common::{
    G, expected_shift, final_u_y, joined, last_period, letter, mg_line, mm, opt_s, pct,
};
use super::judge::{
    ACCURATE, ATTACH_S, CONVERGED, Check, SMOOTH, VERY_GOOD, learned_by, mean, overshoot, rises_by,
    rms, since, tail,
};
use super::runs::{ETAS, PAYLOADS_G};
use super::{Done, Section};
use crate::output::{series_t, series_xy, time_panel};
use crate::scenario::Task;
use steady_plot::{Figure, Panel};

struct Reading {
    label: String,
    uy: f64,
    mg: f64,
    overshoot: f64,
    learned_s: Option<f64>,
    /// From the attach to u_y first at 90 % of m g.
    rise_s: Option<f64>,
    error_m: f64,
    shift_m: f64,
}

fn reading(d: &Done, grams: f64) -> Reading {
    let mg = grams / 1e3 * G;
    let attach = d
        .result
        .scenario
        .payload_events
        .first()
        .map_or(0.0, |e| e.0);
    let s = &d.result.samples;
    Reading {
        label: d.label.clone(),
        uy: final_u_y(d),
        mg,
        overshoot: overshoot(s, attach, mg),
        learned_s: learned_by(since(s, attach), mg, SMOOTH).map(|t| t - attach),
        rise_s: rises_by(since(s, attach), mg, 0.9).map(|t| t - attach),
        error_m: match d.result.scenario.task {
            Task::SetPoint => mean(tail(s, 1.0), |x| x.error_m()),
            Task::Track => rms(last_period(d), |x| x.error_m()),
        },
        shift_m: expected_shift(grams).abs(),
    }
}

/// `runs`: Git at each of `ETAS` with each of `PAYLOADS_G`, payload by payload.
pub fn finish(runs: &[Done], title: &str) -> (Figure, Section) {
    let tracking = runs[0].result.scenario.task == Task::Track;
    let readings: Vec<Vec<Reading>> = runs
        .chunks(ETAS.len())
        .zip(PAYLOADS_G)
        .map(|(group, grams)| group.iter().map(|d| reading(d, grams)).collect())
        .collect();
    let figure = Figure {
        title: format!("{title} (payload attached at {ATTACH_S} s)"),
        cols: 2,
        panels: runs
            .chunks(ETAS.len())
            .enumerate()
            .flat_map(|(p, group)| panels(group, p, tracking))
            .collect(),
    };
    let section = Section {
        header: vec![
            "run",
            "final u_y [N]",
            "m g [N]",
            "overshoot [%]",
            "within 2 % of m g after [s]",
            if tracking {
                "RMSE, last period [mm]"
            } else {
                "error, last second [mm]"
            },
        ],
        rows: readings.iter().flatten().map(row).collect(),
        paper_values: readings
            .iter()
            .zip(PAYLOADS_G)
            .map(|(g, grams)| paper_value(g, grams))
            .collect(),
        checks: checks(&readings, tracking),
        notes: vec![format!(
            "Payloads attached at {ATTACH_S} s, after the start-up interpolation (t1 = 2 s), as the paper's experiments attach them to a robot already holding; the overshoot is u_y's peak above m g after the attach."
        )],
    };
    (figure, section)
}

fn row(r: &Reading) -> Vec<String> {
    vec![
        r.label.clone(),
        format!("{:.4}", r.uy),
        format!("{:.4}", r.mg),
        pct(Some(r.overshoot)),
        opt_s(r.learned_s),
        mm(r.error_m),
    ]
}

/// The learned force, one payload, each rate.
fn paper_value(group: &[Reading], grams: f64) -> [String; 3] {
    [
        format!("learned force u_y, {grams} g [N]"),
        format!("m g = {:.4}", group[0].mg),
        joined(group.iter().map(|r| format!("{:.4}", r.uy)), " / "),
    ]
}

/// Case `p`'s two panels: the motion (y against t, or the last period's path) and the
/// learned force, one curve per rate, m g dashed.
fn panels(group: &[Done], p: usize, tracking: bool) -> [Panel; 2] {
    let grams = PAYLOADS_G[p];
    let mut motion = Vec::new();
    let mut learning = Vec::new();
    for ((k, d), eta) in group.iter().enumerate().zip(ETAS) {
        let s = &d.result.samples;
        motion.push(if tracking {
            series_xy(last_period(d), &format!("eta = {eta}"), k, false)
        } else {
            series_t(s, &format!("y, eta = {eta}"), k, false, |x| x.x_m.y)
        });
        learning.push(series_t(s, &format!("u_y, eta = {eta}"), k, false, |x| {
            x.u_n.y
        }));
        learning.push(series_t(s, "", k, true, |x| x.u_n.x));
        learning.push(series_t(s, "", k, true, |x| x.u_n.z));
    }
    let first = &group[0];
    learning.push(mg_line(&first.result.samples, grams));
    let motion = if tracking {
        motion.push(series_xy(last_period(first), "desired", 7, true));
        Panel {
            title: format!(
                "({}) Case #{}, {grams} g, last period",
                letter(2 * p),
                p + 1
            ),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: motion,
            equal_aspect: true,
            ..Panel::default()
        }
    } else {
        motion.push(series_t(&first.result.samples, "y_d", 7, true, |x| {
            x.x_d_m.y
        }));
        let title = format!("({}) Case #{}, {grams} g", letter(2 * p), p + 1);
        time_panel(title, "y [m]", motion)
    };
    let learned = format!("({}) learned force, {grams} g", letter(2 * p + 1));
    [motion, time_panel(learned, "u [N]", learning)]
}

/// The paper words the same findings a little differently for each figure.
struct Wording {
    recovered: &'static str,
    /// The error that counts as accurate, as a fraction of the shift without learning.
    accurate_bound: f64,
    error: &'static str,
    /// Where the learned force's mean is read.
    mean_over: &'static str,
    smooth: &'static str,
    oscillates: &'static str,
}

const SET_POINT: Wording = Wording {
    recovered: "the set-point regulation performance [see Fig. 4(a)] is recovered to be accurate with the help of iterative learning on gravity compensation",
    accurate_bound: VERY_GOOD,
    error: "last second's error",
    mean_over: "last-second",
    smooth: "a smaller learning rate (η) may result in smooth converging behavior",
    oscillates: "a large learning rate (η) may result in an oscillate converging behavior",
};

const TRACKING: Wording = Wording {
    recovered: "the trajectory tracking performance [see Fig. 6(a)] is recovered to be accurate with the help of iterative learning on gravity compensation",
    accurate_bound: ACCURATE,
    error: "last period's RMS error",
    mean_over: "last-period",
    smooth: "a smaller learning rate may have a slow but smooth converging behavior",
    oscillates: "a larger learning rate may have an oscillate converging behavior",
};

/// The paper's sentences on Figs. 4 and 6, each against the readings (per payload, per
/// rate).
fn checks(readings: &[Vec<Reading>], tracking: bool) -> Vec<Check> {
    let words = if tracking { &TRACKING } else { &SET_POINT };
    let all: Vec<&Reading> = readings.iter().flatten().collect();
    let list = |f: &dyn Fn(&Reading) -> String| joined(all.iter().map(|r| f(r)), ", ");
    let mut checks = vec![
        Check::new(
            words.recovered,
            format!(
                "every run: the {} at most {:.0} % of the shift m g / Km without learning",
                words.error,
                words.accurate_bound * 100.0
            ),
            list(&|r| format!("{:.1} %", r.error_m / r.shift_m * 100.0)),
            all.iter()
                .all(|r| r.error_m <= words.accurate_bound * r.shift_m),
        ),
        Check::new(
            "the iterative learning term is able to converge to the actual weight of the external payload",
            format!(
                "every run: u_y's {} mean within {:.0} % of m g",
                words.mean_over,
                CONVERGED * 100.0
            ),
            list(&|r| format!("{:+.2} %", (r.uy - r.mg) / r.mg * 100.0)),
            all.iter().all(|r| (r.uy - r.mg).abs() <= CONVERGED * r.mg),
        ),
    ];
    checks.extend(rate_checks(readings, words, tracking));
    if !tracking {
        let grows = readings
            .iter()
            .all(|g| g.windows(2).all(|w| w[0].overshoot < w[1].overshoot));
        checks.push(Check::new(
            "The getting worse oscillation behavior as the learning rate increases",
            "for every payload the overshoot grows with eta (0.001 < 0.005 < 0.025)",
            list(&|r| format!("{:.1} %", r.overshoot * 100.0)),
            grows,
        ));
    }
    checks
}

/// The smallest rate converges smoothly (and, tracking, slowly), the largest oscillates.
fn rate_checks(readings: &[Vec<Reading>], words: &Wording, tracking: bool) -> Vec<Check> {
    let smallest: Vec<&Reading> = readings.iter().map(|g| &g[0]).collect();
    let largest: Vec<&Reading> = readings.iter().map(|g| &g[ETAS.len() - 1]).collect();
    let overshoots = |rs: &[&Reading]| {
        joined(
            rs.iter().map(|r| format!("{:.1} %", r.overshoot * 100.0)),
            " / ",
        )
    };
    let mut checks = vec![Check::new(
        words.smooth,
        format!(
            "eta = 0.001: u_y never more than {:.0} % above m g, for 25 / 125 / 250 g",
            SMOOTH * 100.0
        ),
        overshoots(&smallest),
        smallest.iter().all(|r| r.overshoot <= SMOOTH),
    )];
    if tracking {
        // "Slow" is how long the curve takes to rise (to 90 % of m g), not to settle: an
        // oscillating curve settles late because it oscillates.
        let rise = |r: &Reading| r.rise_s.unwrap_or(f64::INFINITY);
        let slowest = readings
            .iter()
            .all(|g| g[1..].iter().all(|r| rise(&g[0]) > rise(r)));
        let rises = joined(readings.iter().flatten().map(|r| opt_s(r.rise_s)), ", ");
        checks.push(Check::new(
            words.smooth,
            "eta = 0.001 takes the longest of the three rates to rise to 90 % of m g, for every payload",
            rises,
            slowest,
        ));
    }
    checks.push(Check::new(
        words.oscillates,
        format!(
            "eta = 0.025: u_y overshoots m g by more than {:.0} %, for 25 / 125 / 250 g",
            SMOOTH * 100.0
        ),
        overshoots(&largest),
        largest.iter().all(|r| r.overshoot > SMOOTH),
    ));
    checks
}
