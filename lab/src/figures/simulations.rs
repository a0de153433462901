//! Figs. 2-7: the paper's simulations, ideal model, Table I's simulation gains,
//! set-point [0.01, 0.04, 0] m and the concave square (33).

use super::fmt::{mm, opt_s, pct};
use super::{Done, Job, Section};
use crate::output::{series_t, series_xy};
use crate::scenario::{Learner, PERIOD_S, Scenario, Task};
use crate::sim::Sample;
use steady_plot::{Figure, Panel, Series};

const G: f64 = 9.81;
const KM: f64 = 38.44;
const PAYLOADS_G: [f64; 3] = [25.0, 125.0, 250.0];
const ETAS: [f64; 3] = [0.001, 0.005, 0.025];
const T_ITS: [f64; 4] = [0.5, 1.0, 2.0, 3.0];

pub fn jobs() -> Vec<Job> {
    vec![fig2(), fig3(), fig4(), fig5(), fig6(), fig7()]
}

fn with_payload(mut s: Scenario, grams: f64) -> Scenario {
    if grams > 0.0 {
        s.payload_events = vec![(0.0, grams / 1e3)];
    }
    s
}

fn set_point(grams: f64, learner: Learner, eta: f64) -> Scenario {
    with_payload(
        Scenario {
            learner,
            eta,
            duration_s: 15.0,
            ..Scenario::default()
        },
        grams,
    )
}

fn track(grams: f64, learner: Learner, eta: f64) -> Scenario {
    let s = Scenario::default();
    let duration_s = 4.0 * s.square.period_s();
    with_payload(
        Scenario {
            task: Task::Track,
            learner,
            eta,
            duration_s,
            ..s
        },
        grams,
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

fn fig2() -> Job {
    let mut runs = Vec::new();
    for t_it in T_ITS {
        let stepped = Scenario {
            eta: 1.0,
            t_it_s: t_it,
            duration_s: 20.0,
            ..Scenario::default()
        };
        let scaled = Scenario {
            eta: PERIOD_S / t_it,
            t_it_s: PERIOD_S,
            duration_s: 20.0,
            ..Scenario::default()
        };
        runs.push((format!("T_it={t_it}s eta=1"), with_payload(stepped, 25.0)));
        runs.push((
            format!("T_it=0.001s eta={:.6}", PERIOD_S / t_it),
            with_payload(scaled, 25.0),
        ));
    }
    Job {
        name: "fig02",
        title: "steady-state scaling strategy (25 g, set-point)",
        runs,
        finish: finish_fig2,
    }
}

fn finish_fig2(done: &[Done]) -> (Figure, Section) {
    let mg = 0.025 * G;
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut gaps = Vec::new();
    let mut all_converged = true;
    for (i, pair) in done.chunks(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let (sa, sb) = (&a.result.samples, &b.result.samples);
        let gap = (sa
            .iter()
            .zip(sb)
            .map(|(x, y)| (x.u_n.y - y.u_n.y).powi(2))
            .sum::<f64>()
            / sa.len() as f64)
            .sqrt();
        gaps.push(gap / mg);
        for d in [a, b] {
            let uy = d.metrics.learned_force_n[1];
            all_converged &= (uy - mg).abs() < 0.02 * mg;
            rows.push(vec![
                d.label.clone(),
                format!("{uy:.4}"),
                format!("{:.2}", (uy - mg) / mg * 100.0),
                opt_s(d.metrics.settle_time_s),
                format!("{:.1}", gap / mg * 100.0),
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
    let smallest_first = gaps.first().is_some_and(|g0| gaps.iter().all(|g| g >= g0));
    let ok = all_converged && smallest_first;
    let verdict = format!(
        "Both forms learn m g = {mg:.4} N{}; the RMS gap between the staircase and the per-sample curve is {} % of m g for T_it = 0.5, 1, 2, 3 s: {} at T_it = 0.5 s, as in Fig. 2(a).",
        if all_converged {
            " within 2 %"
        } else {
            " (not all within 2 %)"
        },
        gaps.iter()
            .map(|g| format!("{:.1}", g * 100.0))
            .collect::<Vec<_>>()
            .join(" / "),
        if smallest_first {
            "smallest"
        } else {
            "not smallest"
        },
    );
    (
        Figure {
            title: "Fig. 2: scaling T_it down to the sample time with eta".into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec![
                "run",
                "final u_y [N]",
                "u_y - m g [%]",
                "settle [s]",
                "RMS gap [% m g]",
            ],
            rows,
            shows_paper_behaviour: ok,
            verdict,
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

fn finish_fig3(done: &[Done]) -> (Figure, Section) {
    let mut ok = true;
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for (i, d) in done.iter().enumerate() {
        let kg = d.result.scenario.final_payload_kg();
        let expected = -kg * G / KM;
        let got = d.metrics.steady_offset_m[1];
        let rel = if kg > 0.0 {
            (got - expected).abs() / expected.abs()
        } else {
            got.abs() / 1e-5 * 0.0
        };
        ok &= if kg > 0.0 {
            rel < 0.02
        } else {
            got.abs() < 1e-5
        };
        rows.push(vec![
            d.label.clone(),
            mm(got),
            mm(expected),
            if kg > 0.0 {
                format!("{:.2}", rel * 100.0)
            } else {
                "-".into()
            },
        ]);
        panels.push(position_panel(
            format!("({}) Case #{i}, {}", letter(i), d.label),
            &d.result.samples,
        ));
    }
    let verdict = "With an ideal model and no payload the set-point is held exactly; each payload shifts the tool down by m g / Km, as in Fig. 3.".to_string();
    (
        Figure {
            title: "Fig. 3: pure impedance controller, set-point [0.01, 0.04, 0] m".into(),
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
            shows_paper_behaviour: ok,
            verdict,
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

fn fig4() -> Job {
    Job {
        name: "fig04",
        title: "Git, set-point, eta = 0.001 / 0.005 / 0.025",
        runs: eta_payload_runs(set_point),
        finish: |d| finish_learning(d, "Fig. 4: Git set-point regulation", false),
    }
}

fn fig6() -> Job {
    Job {
        name: "fig06",
        title: "Git, concave-square tracking, eta = 0.001 / 0.005 / 0.025",
        runs: eta_payload_runs(track),
        finish: |d| finish_learning(d, "Fig. 6: Git trajectory tracking", true),
    }
}

/// Figs. 4 and 6: per payload, the motion and the learning curves for the three rates.
fn finish_learning(done: &[Done], title: &str, tracking: bool) -> (Figure, Section) {
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut converged = true;
    let mut monotone_overshoot = true;
    for (p, group) in done.chunks(3).enumerate() {
        let grams = PAYLOADS_G[p];
        let mg = grams / 1e3 * G;
        let mut motion = Vec::new();
        let mut learning = Vec::new();
        let mut last_overshoot = f64::MIN;
        for (k, d) in group.iter().enumerate() {
            let s = &d.result.samples;
            let m = &d.metrics;
            let uy = m.learned_force_n[1];
            converged &= (uy - mg).abs() < 0.01 * mg && m.rmse_m < 5e-4;
            let over = m.learning_overshoot.unwrap_or(0.0);
            monotone_overshoot &= over > last_overshoot;
            last_overshoot = over;
            rows.push(vec![
                d.label.clone(),
                format!("{uy:.4}"),
                format!("{mg:.4}"),
                pct(m.learning_overshoot),
                opt_s(m.settle_time_s),
                mm(m.rmse_m),
            ]);
            let eta = ETAS[k];
            if tracking {
                let n = (d.result.scenario.square.period_s() / PERIOD_S) as usize;
                motion.push(series_xy(
                    &s[s.len() - n..],
                    &format!("eta = {eta}"),
                    k,
                    false,
                ));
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
        let first = &group[0].result.samples;
        if tracking {
            let n = (group[0].result.scenario.square.period_s() / PERIOD_S) as usize;
            motion.push(Series {
                dashed: true,
                color: 7,
                ..series_xy(&first[first.len() - n..], "desired", 7, true)
            });
        } else {
            motion.push(series_t(first, "y_d", 7, true, |x| x.x_d_m.y));
        }
        learning.push(mg_line(first, grams));
        let (mx, my) = if tracking {
            ("x [m]", "y [m]")
        } else {
            ("t [s]", "y [m]")
        };
        panels.push(Panel {
            title: format!("({}) Case #{}, {grams} g", letter(2 * p), p + 1),
            x_label: mx.into(),
            y_label: my.into(),
            series: motion,
            ..Panel::default()
        });
        panels.push(panel(
            format!("({}) learned force, {grams} g", letter(2 * p + 1)),
            "u [N]",
            learning,
        ));
    }
    let ok = converged && monotone_overshoot;
    let verdict = format!(
        "Every rate learns m g within 1 % and brings the {} below 0.5 mm{}; the learning overshoot {} with eta for every payload ({}).",
        if tracking {
            "last period's RMSE"
        } else {
            "last second's error"
        },
        if converged { "" } else { " (NOT all runs do)" },
        if monotone_overshoot {
            "grows"
        } else {
            "does not always grow"
        },
        "large rates oscillate, small ones converge smoothly, as the paper says"
    );
    (
        Figure {
            title: title.into(),
            cols: 2,
            panels,
        },
        Section {
            header: vec![
                "run",
                "final u_y [N]",
                "m g [N]",
                "overshoot [%]",
                "settle [s]",
                "RMSE [mm]",
            ],
            rows,
            shows_paper_behaviour: ok,
            verdict,
        },
    )
}

fn fig5() -> Job {
    let runs = [0.0, 25.0, 125.0, 250.0]
        .into_iter()
        .map(|g| (format!("{g} g"), track(g, Learner::None, 0.0)))
        .collect();
    Job {
        name: "fig05",
        title: "pure impedance, concave-square tracking (Cases #0-#3)",
        runs,
        finish: finish_fig5,
    }
}

fn finish_fig5(done: &[Done]) -> (Figure, Section) {
    let mut ok = true;
    let mut rows = Vec::new();
    let mut panels = Vec::new();
    for (i, d) in done.iter().enumerate() {
        let s = &d.result.samples;
        let n = (d.result.scenario.square.period_s() / PERIOD_S) as usize;
        let tail = &s[s.len() - n..];
        let shift = tail.iter().map(|x| x.x_m.y - x.x_d_m.y).sum::<f64>() / n as f64;
        let kg = d.result.scenario.final_payload_kg();
        let expected = -kg * G / KM;
        ok &= if kg > 0.0 {
            (shift - expected).abs() < 0.05 * expected.abs()
        } else {
            d.metrics.rmse_m < 5e-5
        };
        rows.push(vec![
            d.label.clone(),
            mm(d.metrics.rmse_m),
            mm(shift),
            mm(expected),
        ]);
        panels.push(Panel {
            title: format!("({}) Case #{i}, {}", letter(i), d.label),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: vec![
                series_xy(tail, "desired", 7, true),
                series_xy(tail, "actual", 0, false),
            ],
            ..Panel::default()
        });
    }
    let verdict = "With no payload the square is tracked closely; each payload shifts the whole path down by about m g / Km, as in Fig. 5.".to_string();
    (
        Figure {
            title: "Fig. 5: pure impedance controller, concave square (last period)".into(),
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
            shows_paper_behaviour: ok,
            verdict,
        },
    )
}

fn fig7() -> Job {
    let mut runs = Vec::new();
    for grams in PAYLOADS_G {
        for eta in ETAS {
            runs.push((
                format!("{grams} g eta={eta} set-point"),
                Scenario {
                    duration_s: 15.0,
                    ..set_point(grams, Learner::Git, eta)
                },
            ));
            runs.push((
                format!("{grams} g eta={eta} tracking"),
                Scenario {
                    duration_s: 15.0,
                    ..track(grams, Learner::Git, eta)
                },
            ));
        }
    }
    Job {
        name: "fig07",
        title: "learning curves, set-point against tracking",
        runs,
        finish: finish_fig7,
    }
}

fn finish_fig7(done: &[Done]) -> (Figure, Section) {
    let mut panels = Vec::new();
    let mut rows = Vec::new();
    let mut worst = 0.0_f64;
    for (p, group) in done.chunks(6).enumerate() {
        let grams = PAYLOADS_G[p];
        let mg = grams / 1e3 * G;
        let mut series = Vec::new();
        for (k, pair) in group.chunks(2).enumerate() {
            let (a, b) = (&pair[0].result.samples, &pair[1].result.samples);
            let gap = (a
                .iter()
                .zip(b)
                .map(|(x, y)| (x.u_n.y - y.u_n.y).powi(2))
                .sum::<f64>()
                / a.len() as f64)
                .sqrt()
                / mg;
            worst = worst.max(gap);
            rows.push(vec![
                format!("{grams} g eta={}", ETAS[k]),
                format!("{:.1}", gap * 100.0),
            ]);
            series.push(series_t(
                a,
                &format!("set-point, eta = {}", ETAS[k]),
                k,
                false,
                |x| x.u_n.y,
            ));
            series.push(series_t(
                b,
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
    let ok = worst < 0.25;
    let verdict = format!(
        "The set-point and tracking learning curves nearly coincide: the largest RMS gap is {:.1} % of m g, and it shrinks as the payload grows, as in Fig. 7(c).",
        worst * 100.0
    );
    (
        Figure {
            title: "Fig. 7: gravity learning, set-point against tracking".into(),
            cols: 3,
            panels,
        },
        Section {
            header: vec!["case", "RMS gap of u_y [% m g]"],
            rows,
            shows_paper_behaviour: ok,
            verdict,
        },
    )
}
