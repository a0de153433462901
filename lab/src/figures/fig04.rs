//! Fig. 4: Git on the set-point at three rates and three payloads attached at `ATTACH_S`
//! (learning.rs reads, judges and draws them); and the start-up artefact, the payload
//! there from t = 0 with both forms of (12).

use super::common::{G, joined};
use super::judge::overshoot;
use super::runs::{ETAS, PAYLOADS_G, eta_payload_runs, set_point, with_payload};
use super::{Done, Job, Section, learning};
use crate::scenario::{Learner, Scenario};
use steady_control::StartupVelocity;
use steady_plot::Figure;

const STARTUP_RUNS: usize = 2 * (PAYLOADS_G.len() * ETAS.len() + 1);

pub fn job() -> Job {
    let mut runs = eta_payload_runs(set_point);
    runs.extend(startup_runs());
    Job {
        name: "fig04",
        title: "Git, set-point, eta = 0.001 / 0.005 / 0.025",
        paper_figure: true,
        runs,
        finish,
    }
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
        let s = Scenario {
            startup_velocity: velocity,
            ..set_point(0.0, Learner::Git, 0.001)
        };
        runs.push((format!("no payload, (12) {}", velocity.name()), s));
    }
    runs
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let (attached_later, startup) = done.split_at(done.len() - STARTUP_RUNS);
    let (figure, mut section) =
        learning::finish(attached_later, "Fig. 4: Git set-point regulation");
    section.notes.extend(startup_notes(startup));
    (figure, section)
}

/// What Git learns during (12) with no payload, and the eta comparison with the payload
/// there from t = 0 under both forms.
fn startup_notes(startup: &[Done]) -> Vec<String> {
    let half = startup.len() / 2;
    let (scaled, interpolated) = startup.split_at(half);
    let at_ramp_end = |d: &Done| {
        d.result
            .samples
            .iter()
            .take_while(|s| s.t_s <= 2.0)
            .map(|s| s.u_n.norm())
            .fold(0.0, f64::max)
    };
    let overshoots = |runs: &[Done]| {
        joined(
            runs[..half - 1].iter().enumerate().map(|(i, d)| {
                let grams = PAYLOADS_G[i / ETAS.len()];
                format!(
                    "{:.1}",
                    overshoot(&d.result.samples, 0.0, grams / 1e3 * G) * 100.0
                )
            }),
            " / ",
        )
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
