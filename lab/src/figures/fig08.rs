//! Fig. 8: the paper's first experiment, simulated: the concave square on a robot whose
//! model is 20 % off with joint friction, soft and increased stiffness, payloads, Git.

use super::common::{G, final_u_y, letter, mean_y_shift, mm, path_panel};
use super::judge::{ACCURATE, CONVERGED, Check, HELD_M};
use super::runs::experiment_track;
use super::{Done, Job, Section};
use crate::output::{series_t, time_panel};
use crate::scenario::Learner;
use steady_control::ImpedanceGains;
use steady_plot::{Figure, Panel};

pub fn job() -> Job {
    let soft = ImpedanceGains::table_i_experiment();
    let stiff = ImpedanceGains::table_i_increased_stiffness();
    let (none, git) = (Learner::None, Learner::Git);
    let runs = [
        ("impedance only", soft, none, vec![]),
        ("increased stiffness", stiff, none, vec![]),
        ("stiffness + 25 g", stiff, none, vec![(0.0, 0.025)]),
        ("stiffness + 50 g", stiff, none, vec![(0.0, 0.05)]),
        ("stiffness + 25 g + Git", stiff, git, vec![(0.0, 0.025)]),
        (
            "stiffness + 25 g + 25 g at 6 s + Git",
            stiff,
            git,
            vec![(0.0, 0.025), (6.0, 0.05)],
        ),
        ("stiffness + Git, no payload", stiff, git, vec![]),
    ];
    Job {
        name: "fig08",
        title: "simulated experiment: model error, friction, increased stiffness, Git",
        paper_figure: true,
        runs: runs
            .into_iter()
            .map(|(label, gains, learner, payloads)| {
                (label.into(), experiment_track(gains, learner, payloads))
            })
            .collect(),
        finish,
    }
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let rows = done
        .iter()
        .map(|d| {
            vec![
                d.label.clone(),
                mm(d.metrics.rmse_m),
                mm(mean_y_shift(d)),
                format!("{:.4}", final_u_y(d)),
                format!("{:.4}", d.result.scenario.final_payload_kg() * G),
            ]
        })
        .collect();
    let figure = Figure {
        title: "Fig. 8 (simulated): tracking with model error and friction (last period)".into(),
        cols: 4,
        panels: panels(done),
    };
    let mut checks = shift_checks(done);
    checks.extend(learning_checks(done));
    let section = Section {
        header: vec![
            "run",
            "RMSE [mm]",
            "mean y shift [mm]",
            "u_y, last-period mean [N]",
            "m g [N]",
        ],
        rows,
        paper_values: vec![
            [
                "learned force, 25 g [N]".into(),
                "m g = 0.2453 plus a bounded error".into(),
                format!("{:.4}", final_u_y(&done[4])),
            ],
            [
                "learned force, 25 g + 25 g [N]".into(),
                "m g = 0.4905 plus a bounded error".into(),
                format!("{:.4}", final_u_y(&done[5])),
            ],
        ],
        checks,
        notes: vec![
            "The \"physical robot\" is simulated: the controller's masses and inertias 20 % off, joint friction in the plant (Coulomb 5 mN m, viscous 0.5 mN m s/rad per joint).".into(),
        ],
    };
    (figure, section)
}

/// Fig. 8's paths, and for Git the learned force against the weight attached.
fn panels(done: &[Done]) -> Vec<Panel> {
    let mut panels: Vec<Panel> = done[..4]
        .iter()
        .enumerate()
        .map(|(i, d)| path_panel(i, &d.label, d))
        .collect();
    for (k, d) in done[4..6].iter().enumerate() {
        panels.push(path_panel(4 + 2 * k, &d.label, d));
        let events = d.result.scenario.payload_events.clone();
        let mg_now = move |t: f64| {
            events
                .iter()
                .rfind(|e| e.0 <= t)
                .map(|e| e.1)
                .unwrap_or(0.0)
                * G
        };
        let s = &d.result.samples;
        panels.push(time_panel(
            format!("({}) learned force", letter(5 + 2 * k)),
            "u_y [N]",
            vec![
                series_t(s, "u_y", 0, false, |x| x.u_n.y),
                series_t(s, "m g", 7, true, move |x| mg_now(x.t_s)),
            ],
        ));
    }
    panels
}

/// The paper's sentences on Fig. 8 without learning: what the uncertainties and the
/// payloads do to the path.
fn shift_checks(done: &[Done]) -> Vec<Check> {
    let rmse = |i: usize| done[i].metrics.rmse_m;
    let (soft, stiff, p25, p50) = (rmse(0), rmse(1), rmse(2), rmse(3));
    let (s25, s50) = (mean_y_shift(&done[2]), mean_y_shift(&done[3]));
    vec![
        Check::new(
            "the tracking performance is significantly affected due to the inherent uncertainties",
            "soft gains (Km = 7.29): the RMS error is at least 5 times the increased stiffness's",
            format!("{} mm against {} mm", mm(soft), mm(stiff)),
            soft >= 5.0 * stiff,
        ),
        Check::new(
            "When increasing the robot stiffness ..., the inherent uncertainties can be overcome thus accurate tracking can be obtained",
            format!(
                "Km = 200, no payload: RMS error at most {} mm, the 0.5 mm in which the lab counts a position reached",
                mm(HELD_M)
            ),
            format!("{} mm", mm(stiff)),
            stiff <= HELD_M,
        ),
        Check::new(
            "although most of its mass can be overcome by the increased stiffness, there still have significant shifting-down for the actual trajectory",
            "25 g: the mean y shift is downward, larger than the no-payload RMS error, and smaller than m g / Km at the soft gains",
            format!(
                "{} mm (no payload {} mm; m g / 7.29 = {} mm)",
                mm(s25),
                mm(stiff),
                mm(0.025 * G / 7.29)
            ),
            s25 < 0.0 && s25.abs() > stiff && s25.abs() < 0.025 * G / 7.29,
        ),
        Check::new(
            "when two payload-1 (50 g in total ...) are attached, the shift gets larger",
            "the 50 g shift is larger than the 25 g shift",
            format!("{} mm against {} mm", mm(s50), mm(s25)),
            s50 < s25,
        ),
        Check::new(
            "the inaccuracy part is a shift downward away from the desired trajectory which is mainly caused by incomplete gravity compensation",
            "25 and 50 g: the mean y shift is at least half the RMS error",
            format!(
                "{:.0} % and {:.0} %",
                s25.abs() / p25 * 100.0,
                s50.abs() / p50 * 100.0
            ),
            s25.abs() >= 0.5 * p25 && s50.abs() >= 0.5 * p50,
        ),
    ]
}

/// The paper's sentences on Fig. 8 with Git: the payloads compensated, the learned force
/// off m g by what the model and friction add.
fn learning_checks(done: &[Done]) -> Vec<Check> {
    let (s25, s50) = (mean_y_shift(&done[2]), mean_y_shift(&done[3]));
    let (git25, git50) = (mean_y_shift(&done[4]), mean_y_shift(&done[5]));
    let learned_error = |d: &Done| final_u_y(d) - d.result.scenario.final_payload_kg() * G;
    let (e25, e50) = (learned_error(&done[4]), learned_error(&done[5]));
    let lumped = final_u_y(&done[6]);
    vec![
        Check::new(
            "the effect of external payload-1 (25 g) can be effectively compensated [see Fig. 8(e) and (f)]",
            format!(
                "with Git the 25 g mean y shift is at most {:.0} % of the shift without",
                ACCURATE * 100.0
            ),
            format!("{} mm against {} mm", mm(git25), mm(s25)),
            git25.abs() <= ACCURATE * s25.abs(),
        ),
        Check::new(
            "a second payload-1 (25 g) can also be effectively compensated [see Fig. 8(g) and (h)]",
            format!(
                "with Git the 25 g + 25 g mean y shift is at most {:.0} % of the 50 g shift without",
                ACCURATE * 100.0
            ),
            format!("{} mm against {} mm", mm(git50), mm(s50)),
            git50.abs() <= ACCURATE * s50.abs(),
        ),
        Check::new(
            "the learning term has bounded errors and cannot converge to the exact weight of the payloads",
            format!(
                "u_y's last-period mean is more than {:.0} % off m g, for 25 and 25 + 25 g",
                CONVERGED * 100.0
            ),
            format!("{e25:+.4} N and {e50:+.4} N off"),
            e25.abs() > CONVERGED * 0.025 * G && e50.abs() > CONVERGED * 0.05 * G,
        ),
        Check::new(
            "the iterative learning term estimates gravity plus a part of the other uncertainties",
            format!(
                "u_y - m g equals what Git learns with no payload (the model's and friction's part), within {:.0} % of m g",
                ACCURATE * 100.0
            ),
            format!("{e25:+.4} and {e50:+.4} N against {lumped:+.4} N"),
            (e25 - lumped).abs() <= ACCURATE * 0.025 * G
                && (e50 - lumped).abs() <= ACCURATE * 0.05 * G,
        ),
    ]
}
