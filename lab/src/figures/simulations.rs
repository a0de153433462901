//! Figs. 2-7: the paper's simulations, ideal model, Table I's simulation gains,
//! set-point [0.01, 0.04, 0] m and the concave square (33). Payloads are attached at
//! `ATTACH_S`, after the start-up interpolation; Fig. 4 also reports them attached at t = 0
//! with both forms of (12).

use super::fmt::{mm, opt_s, pct};
use super::judge::{
    ACCURATE, ALIKE, ATTACH_S, CONVERGED, Check, SMOOTH, VERY_GOOD, learned_by, mean, overshoot,
    rises_by, rms, since, tail,
};
use super::{Done, Job, Section};
use crate::output::{series_t, series_xy};
use crate::scenario::{Learner, PERIOD_S, Scenario, Task};
use crate::sim::Sample;
use steady_control::StartupVelocity;
use steady_plot::{Figure, Panel, Series};

const G: f64 = 9.81;
const KM: f64 = 38.44;
const PAYLOADS_G: [f64; 3] = [25.0, 125.0, 250.0];
const ETAS: [f64; 3] = [0.001, 0.005, 0.025];
const T_ITS: [f64; 4] = [0.5, 1.0, 2.0, 3.0];
/// Seconds of learning after the attach.
const LEARN_S: f64 = 12.0;

pub fn jobs() -> Vec<Job> {
    vec![fig2(), fig3(), fig4(), fig5(), fig6(), fig7()]
}

fn with_payload(mut s: Scenario, grams: f64, at_s: f64) -> Scenario {
    if grams > 0.0 {
        s.payload_events = vec![(at_s, grams / 1e3)];
    }
    s
}

fn set_point(grams: f64, learner: Learner, eta: f64) -> Scenario {
    with_payload(
        Scenario {
            learner,
            eta,
            duration_s: ATTACH_S + LEARN_S,
            ..Scenario::default()
        },
        grams,
        ATTACH_S,
    )
}

fn track(grams: f64, learner: Learner, eta: f64) -> Scenario {
    let s = Scenario::default();
    // Whole periods of the square, the last one after learning has settled.
    let periods = ((ATTACH_S + LEARN_S) / s.square.period_s()).ceil();
    with_payload(
        Scenario {
            task: Task::Track,
            learner,
            eta,
            duration_s: periods * s.square.period_s(),
            ..s
        },
        grams,
        ATTACH_S,
    )
}

fn mg_line(samples: &[Sample], grams: f64) -> Series {
    series_t(samples, "m g", 7, true, move |_| grams / 1e3 * G)
}

fn panel(title: String, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title,
        x_label: "t [s]".into(),
        y_label: y_label.into(),
        series,
        ..Panel::default()
    }
}

fn letter(i: usize) -> char {
    (b'a' + i as u8) as char
}

fn last_period(d: &Done) -> &[Sample] {
    tail(&d.result.samples, d.result.scenario.square.period_s())
}

/// The learned force's mean where it is read: the last second of a set-point run, the
/// last period of a tracking run (it ripples with the square).
fn final_u_y(d: &Done) -> f64 {
    match d.result.scenario.task {
        Task::SetPoint => mean(tail(&d.result.samples, 1.0), |s| s.u_n.y),
        Task::Track => mean(last_period(d), |s| s.u_n.y),
    }
}

fn fig2() -> Job {
    let mut runs = Vec::new();
    for t_it in T_ITS {
        let stepped = Scenario {
            eta: 1.0,
            t_it_s: t_it,
            duration_s: ATTACH_S + 20.0,
            ..Scenario::default()
        };
        let scaled = Scenario {
            eta: PERIOD_S / t_it,
            t_it_s: PERIOD_S,
            duration_s: ATTACH_S + 20.0,
            ..Scenario::default()
        };
        runs.push((
            format!("T_it={t_it}s eta=1"),
            with_payload(stepped, 25.0, ATTACH_S),
        ));
        runs.push((
            format!("T_it=0.001s eta={:.6}", PERIOD_S / t_it),
            with_payload(scaled, 25.0, ATTACH_S),
        ));
    }
    Job {
        name: "fig02",
        title: "steady-state scaling strategy (25 g, set-point)",
        paper_figure: true,
        runs,
        finish: finish_fig2,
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

fn finish_fig2(done: &[Done]) -> (Figure, Section) {
    let mg = 0.025 * G;
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut gaps = Vec::new();
    let mut worst_final = 0.0_f64;
    for (i, pair) in done.chunks(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let (sa, sb) = (&a.result.samples, &b.result.samples);
        let gap = staircase_gap(sa, sb, T_ITS[i]) / mg;
        gaps.push(gap);
        for d in [a, b] {
            let uy = final_u_y(d);
            worst_final = worst_final.max((uy - mg).abs() / mg);
            rows.push(vec![
                d.label.clone(),
                format!("{uy:.4}"),
                format!("{:.2}", (uy - mg) / mg * 100.0),
                opt_s(learned_by(since(&d.result.samples, ATTACH_S), mg, 0.02)),
                format!("{:.1}", gap * 100.0),
            ]);
        }
        panels.push(panel(
            format!("({}) T_it = {} s", letter(i), T_ITS[i]),
            "u_y [N]",
            vec![
                series_t(sa, "without scaling, eta = 1", 2, false, |s| s.u_n.y),
                series_t(sb, "with scaling, per sample", 0, true, |s| s.u_n.y),
                mg_line(sa, 25.0),
            ],
        ));
    }
    let gap_list = gaps
        .iter()
        .map(|g| format!("{:.1}", g * 100.0))
        .collect::<Vec<_>>()
        .join(" / ");
    let smallest_first = gaps.iter().all(|g| *g >= gaps[0]);
    let checks = vec![
        Check::new(
            "the steady-state scaling strategy is effective and reasonably sound",
            format!(
                "both forms, every T_it: u_y's last-second mean within {:.0} % of m g = {mg:.4} N",
                2.0
            ),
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
            format!("gaps {gap_list} % for T_it = 0.5 / 1 / 2 / 3 s"),
            smallest_first,
        ),
    ];
    let steady_growth = gaps.windows(2).all(|w| w[0] <= w[1]);
    let notes = vec![format!(
        "Not claimed by the paper: the gap {} as T_it grows ({gap_list} %).",
        if steady_growth {
            "grows steadily"
        } else {
            "does not grow steadily"
        }
    )];
    (
        Figure {
            title: "Fig. 2: scaling T_it down to the sample time with eta (25 g attached at 3 s)"
                .into(),
            cols: 2,
            panels,
        },
        Section {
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
                format!("m g = {mg:.4}"),
                format!("{:.4} (T_it = 0.5 s, per sample)", final_u_y(&done[1])),
            ]],
            checks,
            notes,
        },
    )
}

fn fig3() -> Job {
    let runs = [0.0, 25.0, 125.0, 250.0]
        .into_iter()
        .map(|g| {
            (
                format!("{g} g"),
                Scenario {
                    duration_s: 10.0,
                    ..set_point(g, Learner::None, 0.0)
                },
            )
        })
        .collect();
    Job {
        name: "fig03",
        title: "pure impedance, set-point (Cases #0-#3)",
        paper_figure: true,
        runs,
        finish: finish_fig3,
    }
}

fn position_panel(title: String, s: &[Sample]) -> Panel {
    let mut series = Vec::new();
    for (i, name) in ["x", "y", "z"].into_iter().enumerate() {
        series.push(series_t(s, &format!("{name}_d"), i, true, move |x| {
            x.x_d_m[i]
        }));
        series.push(series_t(s, name, i, false, move |x| x.x_m[i]));
    }
    panel(title, "position [m]", series)
}

/// The shifts payloads cause without learning, against -m g / Km (Figs. 3 and 5).
#[derive(Default)]
struct Shifts {
    /// The largest relative difference; infinite for a shift that is not downward.
    worst_rel: f64,
    values: Vec<f64>,
    paper_values: Vec<[String; 3]>,
}

impl Shifts {
    fn add(&mut self, what: &str, grams: f64, got: f64) {
        let expected = expected_shift(grams);
        let rel = (got - expected).abs() / expected.abs();
        self.worst_rel = self
            .worst_rel
            .max(if got < 0.0 { rel } else { f64::INFINITY });
        self.values.push(got);
        self.paper_values.push([
            format!("{what}, {grams} g [mm]"),
            format!("-m g / Km = {}", mm(expected)),
            mm(got),
        ]);
    }

    /// Downward and larger with each heavier payload.
    fn grow(&self) -> bool {
        self.values.windows(2).all(|w| w[1] < w[0])
    }

    fn list(&self) -> String {
        self.values
            .iter()
            .map(|o| format!("{} mm", mm(*o)))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The offset -m g / Km the paper's (8) settles at with an unknown payload.
fn expected_shift(grams: f64) -> f64 {
    -grams / 1e3 * G / KM
}

fn finish_fig3(done: &[Done]) -> (Figure, Section) {
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    let mut shifts = Shifts::default();
    let smallest_shift = expected_shift(PAYLOADS_G[0]).abs();
    let case0 = done[0].metrics.final_error_m;
    for (i, d) in done.iter().enumerate() {
        let grams = d.result.scenario.final_payload_kg() * 1e3;
        let expected = expected_shift(grams);
        let got = d.metrics.steady_offset_m[1];
        if grams > 0.0 {
            shifts.add("offset y", grams, got);
        }
        rows.push(vec![
            d.label.clone(),
            mm(got),
            mm(expected),
            if grams > 0.0 {
                format!("{:.2}", (got - expected).abs() / expected.abs() * 100.0)
            } else {
                "-".into()
            },
        ]);
        panels.push(position_panel(
            format!("({}) Case #{i}, {}", letter(i), d.label),
            &d.result.samples,
        ));
    }
    let checks = vec![
        Check::new(
            "with the ideal dynamic model and without any external disturbances, the impedance controller can achieve very good set-point regulation performance",
            format!(
                "Case #0: final error at most {:.0} % of the 25 g shift ({} mm)",
                VERY_GOOD * 100.0,
                mm(VERY_GOOD * smallest_shift)
            ),
            format!("{} mm", mm(case0)),
            case0 <= VERY_GOOD * smallest_shift,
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
    ];
    (
        Figure {
            title:
                "Fig. 3: pure impedance controller, set-point [0.01, 0.04, 0] m (payload at 3 s)"
                    .into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec![
                "payload",
                "offset y [mm]",
                "-m g / Km [mm]",
                "difference [%]",
            ],
            rows,
            paper_values: shifts.paper_values,
            checks,
            notes: Vec::new(),
        },
    )
}

fn eta_payload_runs(build: fn(f64, Learner, f64) -> Scenario) -> Vec<(String, Scenario)> {
    let mut runs = Vec::new();
    for grams in PAYLOADS_G {
        for eta in ETAS {
            runs.push((
                format!("{grams} g eta={eta}"),
                build(grams, Learner::Git, eta),
            ));
        }
    }
    runs
}

/// The start-up artefact: the same set-point runs with the payload there from t = 0, with
/// (12) as printed and with the interpolation's own velocity, and Git with no payload.
fn startup_runs() -> Vec<(String, Scenario)> {
    let mut runs = Vec::new();
    for velocity in [StartupVelocity::Scaled, StartupVelocity::Interpolated] {
        for grams in PAYLOADS_G {
            for eta in ETAS {
                let s = Scenario {
                    startup_velocity: velocity,
                    ..with_payload(set_point(0.0, Learner::Git, eta), grams, 0.0)
                };
                runs.push((
                    format!("{grams} g eta={eta} at t=0, (12) {}", velocity.name()),
                    s,
                ));
            }
        }
        runs.push((
            format!("no payload, (12) {}", velocity.name()),
            Scenario {
                startup_velocity: velocity,
                ..set_point(0.0, Learner::Git, 0.001)
            },
        ));
    }
    runs
}

const STARTUP_RUNS: usize = 2 * (PAYLOADS_G.len() * ETAS.len() + 1);

fn fig4() -> Job {
    let mut runs = eta_payload_runs(set_point);
    runs.extend(startup_runs());
    Job {
        name: "fig04",
        title: "Git, set-point, eta = 0.001 / 0.005 / 0.025",
        paper_figure: true,
        runs,
        finish: |d| finish_learning(d, "Fig. 4: Git set-point regulation", false),
    }
}

fn fig6() -> Job {
    Job {
        name: "fig06",
        title: "Git, concave-square tracking, eta = 0.001 / 0.005 / 0.025",
        paper_figure: true,
        runs: eta_payload_runs(track),
        finish: |d| finish_learning(d, "Fig. 6: Git trajectory tracking", true),
    }
}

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

/// Figs. 4 and 6: per payload, the motion and the learning curves for the three rates;
/// measured, judged, drawn.
fn finish_learning(done: &[Done], title: &str, tracking: bool) -> (Figure, Section) {
    let per_payload = ETAS.len();
    let main = &done[..PAYLOADS_G.len() * per_payload];
    let readings: Vec<Vec<Reading>> = main
        .chunks(per_payload)
        .zip(PAYLOADS_G)
        .map(|(group, grams)| group.iter().map(|d| reading(d, grams)).collect())
        .collect();
    let rows = readings
        .iter()
        .flatten()
        .map(|r| {
            vec![
                r.label.clone(),
                format!("{:.4}", r.uy),
                format!("{:.4}", r.mg),
                pct(Some(r.overshoot)),
                opt_s(r.learned_s),
                mm(r.error_m),
            ]
        })
        .collect();
    let panels = main
        .chunks(per_payload)
        .enumerate()
        .flat_map(|(p, group)| learning_panels(group, p, tracking))
        .collect();
    let paper_values = readings
        .iter()
        .zip(PAYLOADS_G)
        .map(|(g, grams)| {
            [
                format!("learned force u_y, {grams} g [N]"),
                format!("m g = {:.4}", g[0].mg),
                g.iter()
                    .map(|r| format!("{:.4}", r.uy))
                    .collect::<Vec<_>>()
                    .join(" / "),
            ]
        })
        .collect();
    let mut notes = vec![format!(
        "Payloads attached at {ATTACH_S} s, after the start-up interpolation (t1 = 2 s), as the paper's experiments attach them to a robot already holding; the overshoot is u_y's peak above m g after the attach."
    )];
    if !tracking {
        notes.extend(startup_notes(&done[main.len()..]));
    }
    (
        Figure {
            title: format!("{title} (payload attached at {ATTACH_S} s)"),
            cols: 2,
            panels,
        },
        Section {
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
            rows,
            paper_values,
            checks: learning_checks(&readings, tracking),
            notes,
        },
    )
}

/// Case `p`'s two panels: the motion (y against t, or the last period's path) and the
/// learned force, one curve per rate, m g dashed.
fn learning_panels(group: &[Done], p: usize, tracking: bool) -> [Panel; 2] {
    let grams = PAYLOADS_G[p];
    let mut motion = Vec::new();
    let mut learning = Vec::new();
    for (k, d) in group.iter().enumerate() {
        let s = &d.result.samples;
        let eta = ETAS[k];
        if tracking {
            motion.push(series_xy(last_period(d), &format!("eta = {eta}"), k, false));
        } else {
            motion.push(series_t(s, &format!("y, eta = {eta}"), k, false, |x| {
                x.x_m.y
            }));
        }
        learning.push(series_t(s, &format!("u_y, eta = {eta}"), k, false, |x| {
            x.u_n.y
        }));
        learning.push(series_t(s, "", k, true, |x| x.u_n.x));
        learning.push(series_t(s, "", k, true, |x| x.u_n.z));
    }
    let first = &group[0];
    if tracking {
        motion.push(series_xy(last_period(first), "desired", 7, true));
    } else {
        motion.push(series_t(&first.result.samples, "y_d", 7, true, |x| {
            x.x_d_m.y
        }));
    }
    learning.push(mg_line(&first.result.samples, grams));
    let (mx, my, motion_title) = if tracking {
        (
            "x [m]",
            "y [m]",
            format!("Case #{}, {grams} g, last period", p + 1),
        )
    } else {
        ("t [s]", "y [m]", format!("Case #{}, {grams} g", p + 1))
    };
    [
        Panel {
            title: format!("({}) {motion_title}", letter(2 * p)),
            x_label: mx.into(),
            y_label: my.into(),
            series: motion,
            equal_aspect: tracking,
            ..Panel::default()
        },
        panel(
            format!("({}) learned force, {grams} g", letter(2 * p + 1)),
            "u [N]",
            learning,
        ),
    ]
}

/// The paper's sentences on Figs. 4 and 6, each against the readings (per payload, per
/// rate).
fn learning_checks(readings: &[Vec<Reading>], tracking: bool) -> Vec<Check> {
    let all: Vec<&Reading> = readings.iter().flatten().collect();
    let list =
        |f: &dyn Fn(&Reading) -> String| all.iter().map(|r| f(r)).collect::<Vec<_>>().join(", ");
    let (accurate_bound, accurate_words, paper_recovered) = if tracking {
        (
            ACCURATE,
            "last period's RMS error",
            "the trajectory tracking performance [see Fig. 6(a)] is recovered to be accurate with the help of iterative learning on gravity compensation",
        )
    } else {
        (
            VERY_GOOD,
            "last second's error",
            "the set-point regulation performance [see Fig. 4(a)] is recovered to be accurate with the help of iterative learning on gravity compensation",
        )
    };
    let accurate = all.iter().all(|r| r.error_m <= accurate_bound * r.shift_m);
    let converged = all.iter().all(|r| (r.uy - r.mg).abs() <= CONVERGED * r.mg);
    let smallest: Vec<&Reading> = readings.iter().map(|g| &g[0]).collect();
    let largest: Vec<&Reading> = readings.iter().map(|g| &g[ETAS.len() - 1]).collect();
    let smooth = smallest.iter().all(|r| r.overshoot <= SMOOTH);
    let oscillates = largest.iter().all(|r| r.overshoot > SMOOTH);
    let grows = readings
        .iter()
        .all(|g| g.windows(2).all(|w| w[0].overshoot < w[1].overshoot));
    // "Slow" is how long the curve takes to rise (to 90 % of m g), not to settle: an
    // oscillating curve settles late because it oscillates (the first reading of this
    // check, on the settling time, failed for that reason: docs/lab.md).
    let slowest = readings.iter().all(|g| {
        let t = |r: &Reading| r.rise_s.unwrap_or(f64::INFINITY);
        g[1..].iter().all(|r| t(&g[0]) > t(r))
    });
    let overshoots = |rs: &[&Reading]| {
        rs.iter()
            .map(|r| format!("{:.1} %", r.overshoot * 100.0))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let mut checks = vec![
        Check::new(
            paper_recovered,
            format!(
                "every run: the {accurate_words} at most {:.0} % of the shift m g / Km without learning",
                accurate_bound * 100.0
            ),
            list(&|r| format!("{:.1} %", r.error_m / r.shift_m * 100.0)),
            accurate,
        ),
        Check::new(
            "the iterative learning term is able to converge to the actual weight of the external payload",
            format!(
                "every run: u_y's {} mean within {:.0} % of m g",
                if tracking {
                    "last-period"
                } else {
                    "last-second"
                },
                CONVERGED * 100.0
            ),
            list(&|r| format!("{:+.2} %", (r.uy - r.mg) / r.mg * 100.0)),
            converged,
        ),
    ];
    // The paper words the same two findings a little differently for each figure.
    let (paper_smooth, paper_oscillates) = if tracking {
        (
            "a smaller learning rate may have a slow but smooth converging behavior",
            "a larger learning rate may have an oscillate converging behavior",
        )
    } else {
        (
            "a smaller learning rate (η) may result in smooth converging behavior",
            "a large learning rate (η) may result in an oscillate converging behavior",
        )
    };
    checks.push(Check::new(
        paper_smooth,
        format!(
            "eta = 0.001: u_y never more than {:.0} % above m g, for 25 / 125 / 250 g",
            SMOOTH * 100.0
        ),
        overshoots(&smallest),
        smooth,
    ));
    if tracking {
        checks.push(Check::new(
            paper_smooth,
            "eta = 0.001 takes the longest of the three rates to rise to 90 % of m g, for every payload",
            list(&|r| opt_s(r.rise_s)),
            slowest,
        ));
    }
    checks.push(Check::new(
        paper_oscillates,
        format!(
            "eta = 0.025: u_y overshoots m g by more than {:.0} %, for 25 / 125 / 250 g",
            SMOOTH * 100.0
        ),
        overshoots(&largest),
        oscillates,
    ));
    if !tracking {
        checks.push(Check::new(
            "The getting worse oscillation behavior as the learning rate increases",
            "for every payload the overshoot grows with eta (0.001 < 0.005 < 0.025)",
            list(&|r| format!("{:.1} %", r.overshoot * 100.0)),
            grows,
        ));
    }
    checks
}

/// The start-up artefact, read from `startup_runs`: what Git learns during (12) with no
/// payload, and the eta comparison with the payload there from t = 0 under both forms.
fn startup_notes(done: &[Done]) -> Vec<String> {
    debug_assert_eq!(done.len(), STARTUP_RUNS);
    let half = done.len() / 2;
    let (scaled, interpolated) = (&done[..half], &done[half..]);
    let at_ramp_end = |d: &Done| {
        d.result
            .samples
            .iter()
            .take_while(|s| s.t_s <= 2.0)
            .map(|s| s.u_n.norm())
            .fold(0.0, f64::max)
    };
    let overshoots = |runs: &[Done]| {
        runs[..half - 1]
            .iter()
            .enumerate()
            .map(|(i, d)| {
                let grams = PAYLOADS_G[i / ETAS.len()];
                format!(
                    "{:.1}",
                    overshoot(&d.result.samples, 0.0, grams / 1e3 * G) * 100.0
                )
            })
            .collect::<Vec<_>>()
            .join(" / ")
    };
    vec![
        format!(
            "The start-up artefact: with no payload at all, Git learns up to {:.3} N during the start-up interpolation with (12) as printed (xdot_d = 0 while x_d moves, so the damping holds the tool behind the ramp), and {:.3} N with the interpolation's own velocity (`--startup-velocity interpolated`).",
            at_ramp_end(&scaled[half - 1]),
            at_ramp_end(&interpolated[half - 1])
        ),
        format!(
            "With the payload there from t = 0 instead, the overshoots (25 g eta = 0.001 / 0.005 / 0.025, then 125 g, then 250 g, %) read {} with (12) as printed and {} with the interpolated velocity: at 25 g the artefact, not the rate, decides the overshoot, which is why the checks above attach after the ramp.",
            overshoots(scaled),
            overshoots(interpolated)
        ),
    ]
}

fn fig5() -> Job {
    let runs = [0.0, 25.0, 125.0, 250.0]
        .into_iter()
        .map(|g| (format!("{g} g"), track(g, Learner::None, 0.0)))
        .collect();
    Job {
        name: "fig05",
        title: "pure impedance, concave-square tracking (Cases #0-#3)",
        paper_figure: true,
        runs,
        finish: finish_fig5,
    }
}

fn finish_fig5(done: &[Done]) -> (Figure, Section) {
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    let mut shifts = Shifts::default();
    let smallest_shift = expected_shift(PAYLOADS_G[0]).abs();
    let case0 = rms(last_period(&done[0]), |x| x.error_m());
    for (i, d) in done.iter().enumerate() {
        let tail = last_period(d);
        let shift = mean(tail, |x| x.x_m.y - x.x_d_m.y);
        let grams = d.result.scenario.final_payload_kg() * 1e3;
        let expected = expected_shift(grams);
        if grams > 0.0 {
            shifts.add("mean y shift", grams, shift);
        }
        rows.push(vec![
            d.label.clone(),
            mm(rms(tail, |x| x.error_m())),
            mm(shift),
            mm(expected),
        ]);
        panels.push(Panel {
            title: format!("({}) Case #{i}, {}, last period", letter(i), d.label),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![
                series_xy(tail, "desired", 7, true),
                series_xy(tail, "actual", 0, false),
            ],
            equal_aspect: true,
            ..Panel::default()
        });
    }
    let checks = vec![
        Check::new(
            "with the ideal dynamic model and without any external payloads attached, the impedance controller can achieve accurate trajectory tracking performance",
            format!(
                "Case #0: last period's RMS error at most {:.0} % of the 25 g shift ({} mm)",
                VERY_GOOD * 100.0,
                mm(VERY_GOOD * smallest_shift)
            ),
            format!("{} mm", mm(case0)),
            case0 <= VERY_GOOD * smallest_shift,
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
    ];
    (
        Figure {
            title:
                "Fig. 5: pure impedance controller, concave square (last period, payload at 3 s)"
                    .into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec![
                "payload",
                "RMSE [mm]",
                "mean y shift [mm]",
                "-m g / Km [mm]",
            ],
            rows,
            paper_values: shifts.paper_values,
            checks,
            notes: Vec::new(),
        },
    )
}

fn fig7() -> Job {
    let mut runs = Vec::new();
    for grams in PAYLOADS_G {
        for eta in ETAS {
            runs.push((
                format!("{grams} g eta={eta} set-point"),
                set_point(grams, Learner::Git, eta),
            ));
            runs.push((
                format!("{grams} g eta={eta} tracking"),
                Scenario {
                    duration_s: ATTACH_S + LEARN_S,
                    ..track(grams, Learner::Git, eta)
                },
            ));
        }
    }
    Job {
        name: "fig07",
        title: "learning curves, set-point against tracking",
        paper_figure: true,
        runs,
        finish: finish_fig7,
    }
}

fn finish_fig7(done: &[Done]) -> (Figure, Section) {
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    // gaps[payload][eta], as a fraction of m g, from the attach on.
    let mut gaps = vec![[0.0; 3]; PAYLOADS_G.len()];
    for (p, group) in done.chunks(6).enumerate() {
        let grams = PAYLOADS_G[p];
        let mg = grams / 1e3 * G;
        let mut series = Vec::new();
        for (k, pair) in group.chunks(2).enumerate() {
            let (a, b) = (&pair[0].result.samples, &pair[1].result.samples);
            let (a, b) = (since(a, ATTACH_S), since(b, ATTACH_S));
            let gap = (a
                .iter()
                .zip(b)
                .map(|(x, y)| (x.u_n.y - y.u_n.y).powi(2))
                .sum::<f64>()
                / a.len().max(1) as f64)
                .sqrt()
                / mg;
            gaps[p][k] = gap;
            rows.push(vec![
                format!("{grams} g eta={}", ETAS[k]),
                format!("{:.1}", gap * 100.0),
            ]);
            series.push(series_t(
                &pair[0].result.samples,
                &format!("set-point, eta = {}", ETAS[k]),
                k,
                false,
                |x| x.u_n.y,
            ));
            series.push(series_t(
                &pair[1].result.samples,
                &format!("tracking, eta = {}", ETAS[k]),
                k,
                true,
                |x| x.u_n.y,
            ));
        }
        series.push(mg_line(&group[0].result.samples, grams));
        panels.push(panel(
            format!("({}) Case #{}, {grams} g", letter(p), p + 1),
            "u_y [N]",
            series,
        ));
    }
    let flat: Vec<f64> = gaps.iter().flatten().copied().collect();
    let worst = flat.iter().copied().fold(0.0, f64::max);
    let c_smallest = (0..ETAS.len()).all(|k| gaps[2][k] <= gaps[0][k] && gaps[2][k] <= gaps[1][k]);
    let by_eta = |p: usize| {
        gaps[p]
            .iter()
            .map(|g| format!("{:.2}", g * 100.0))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let checks = vec![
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
    ];
    (
        Figure {
            title: "Fig. 7: gravity learning, set-point against tracking (payload at 3 s)".into(),
            cols: 3,
            panels,
        },
        Section {
            header: vec!["case", "RMS gap of u_y after the attach [% m g]"],
            rows,
            paper_values: Vec::new(),
            checks,
            notes: Vec::new(),
        },
    )
}
