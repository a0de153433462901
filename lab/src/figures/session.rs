//! Not a figure of the paper: a live session as steadyd runs it, through the same control
//! cycle (modes, faults, the ramp, the safety monitor at the daemon's limits, encoder counts
//! and DAC codes), faster than real time. Learn a tool, guide it by hand with pHRI on, lose
//! the plant process, reset, and hold again.

use super::common::{G, mm, sample_at, two_columns};
use super::judge::Check;
use super::{Done, Job, Section};
use crate::output::{position_series, series_t, time_panel, torque_series};
use crate::scenario::{Hand, HandAction, PERIOD_S, Scenario};
use crate::sim::Sample;
use nalgebra::Vector3;
use steady_control::cycle::{Mode, defaults, fault_bits};
use steady_control::safety::SafetyLimits;
use steady_plot::{Figure, Panel};

const PAYLOAD_KG: f64 = 0.05;
const ATTACH_S: f64 = 2.0;
/// pHRI is taken only from a settled hold: 5 s after the attach, Git has learned the tool.
const PHRI_S: (f64, f64) = (7.0, 9.5);
const GUIDE_TARGET_M: [f64; 3] = [0.03, 0.03, 0.0];
/// The plant process dies at 10 s and a new one starts 60 ms later.
const OUTAGE_S: (f64, f64) = (10.0, 10.06);
const RESET_S: f64 = 10.1;
const END_S: f64 = 15.0;
/// steadyd's general timing profile and ramp.
const STALE_TIMEOUT_S: f64 = defaults::STALE_TIMEOUT_NS as f64 * 1e-9;
const RAMP_S: f64 = defaults::RAMP_CYCLES as f64 * PERIOD_S;

pub fn job() -> Job {
    let scenario = Scenario {
        duration_s: END_S,
        payload_events: vec![(ATTACH_S, PAYLOAD_KG)],
        encoder: true,
        safety: SafetyLimits::default(),
        phri_windows: vec![PHRI_S],
        hands: vec![Hand {
            start_s: PHRI_S.0 + 0.5,
            duration_s: 1.5,
            action: HandAction::Guide {
                target_m: Vector3::from(GUIDE_TARGET_M),
                stiffness_n_per_m: 40.0,
                damping_n_s_per_m: 2.0,
            },
        }],
        outages: vec![OUTAGE_S],
        resets_s: vec![RESET_S],
        ..Scenario::default()
    };
    Job {
        name: "session",
        title: "a live session through steadyd's control cycle: learn, pHRI, plant crash, reset",
        paper_figure: false,
        runs: vec![("session".into(), scenario)],
        finish,
    }
}

fn finish(done: &[Done]) -> (Figure, Section) {
    let s = &done[0].result.samples;
    let reading = measure(s);
    (
        Figure {
            title: "A live session through steadyd's control cycle".into(),
            cols: 2,
            panels: panels(s),
        },
        Section {
            header: vec!["event", "value"],
            rows: rows(&reading),
            checks: checks(&reading),
            ..Section::default()
        },
    )
}

/// What the session's run shows, read once from its samples.
struct Reading {
    mg: f64,
    fault_t: f64,
    stale: bool,
    ramp_left: f64,
    ramp_expected: f64,
    learned_before: f64,
    learned_end: f64,
    moved: f64,
    phri_taken_s: f64,
    phri_taken: bool,
    recovered: f64,
    end_error: f64,
    sag: f64,
}

fn measure(s: &[Sample]) -> Reading {
    let at = |t: f64| sample_at(s, t);
    let fault = s.iter().find(|x| x.mode == Mode::Fault);
    let fault_t = fault.map_or(f64::NAN, |x| x.t_s);
    // Asked for at PHRI_S.0 and again every 100 ms until the hold has settled.
    let phri_taken_s = s
        .iter()
        .find(|x| x.t_s >= PHRI_S.0 && x.mode == Mode::Interaction)
        .map_or(f64::NAN, |x| x.t_s);
    Reading {
        mg: PAYLOAD_KG * G,
        fault_t,
        stale: fault.is_some_and(|x| x.fault_bits & fault_bits::STALE_SAMPLES != 0),
        // The ramp runs from the fault to the reset: the torque sent then is that fraction
        // of the last good one.
        ramp_left: at(RESET_S - PERIOD_S).tau_nm.norm() / at(OUTAGE_S.0 - PERIOD_S).tau_nm.norm(),
        ramp_expected: 1.0 - (RESET_S - PERIOD_S - fault_t) / RAMP_S,
        learned_before: at(OUTAGE_S.0 - 0.01).u_n.norm(),
        learned_end: at(END_S).u_n.norm(),
        moved: (at(PHRI_S.1 - 0.1).x_m - at(PHRI_S.0).x_m).norm(),
        phri_taken_s,
        phri_taken: phri_taken_s < PHRI_S.0 + 1.0,
        recovered: s
            .iter()
            .skip_while(|x| x.t_s < RESET_S)
            .find(|x| x.mode == Mode::Holding)
            .map_or(f64::NAN, |x| x.t_s),
        end_error: at(END_S).error_m(),
        sag: s
            .iter()
            .filter(|x| x.t_s >= OUTAGE_S.0 && x.t_s < RESET_S)
            .map(|x| (x.x_m - at(OUTAGE_S.0 - 0.01).x_m).norm())
            .fold(0.0, f64::max),
    }
}

fn rows(r: &Reading) -> Vec<Vec<String>> {
    let weight = |n: f64| format!("{n:.3} N ({:.1} % of m g)", n / r.mg * 100.0);
    two_columns([
        ("learned weight before the crash", weight(r.learned_before)),
        (
            "pHRI taken (asked for at 7 s, again every 100 ms)",
            format!("{:.3} s", r.phri_taken_s),
        ),
        ("tool moved by hand, pHRI on", format!("{} mm", mm(r.moved))),
        (
            "stale fault latched",
            format!(
                "{:.3} s ({:.0} ms after the plant died)",
                r.fault_t,
                (r.fault_t - OUTAGE_S.0) * 1e3
            ),
        ),
        (
            "torque at the reset, of the last good",
            format!(
                "{:.1} % (the {:.0} ms ramp: {:.1} %)",
                r.ramp_left * 100.0,
                RAMP_S * 1e3,
                r.ramp_expected * 100.0
            ),
        ),
        ("largest sag while unpowered", format!("{} mm", mm(r.sag))),
        (
            "holding again after the reset",
            format!("{:.3} s", r.recovered),
        ),
        ("hold error at the end", format!("{} mm", mm(r.end_error))),
        ("learned weight at the end", weight(r.learned_end)),
    ])
}

fn checks(r: &Reading) -> Vec<Check> {
    let fault_delay = r.fault_t - OUTAGE_S.0;
    // The learned force's norm against m g, before the crash and at the end.
    let (before, end) = (r.learned_before / r.mg - 1.0, r.learned_end / r.mg - 1.0);
    vec![
        Check::new(
            "Git learns the tool's weight online (steady's design)",
            "before the crash the learned force's norm within 2 % of m g",
            format!("{:.1} %", before * 100.0),
            before.abs() < 0.02,
        ),
        Check::new(
            "pHRI is taken from a settled hold (steadyd)",
            "taken within 1 s of the first ask, and the hand moves the tool more than 10 mm",
            format!("{:.3} s, {} mm", r.phri_taken_s, mm(r.moved)),
            r.phri_taken && r.moved > 0.01,
        ),
        Check::new(
            "a silent plant is a stale fault after stale_timeout_ms (steadyd's general profile)",
            format!(
                "the stale fault latches {:.0} ms +- 2 ms after the plant dies",
                STALE_TIMEOUT_S * 1e3
            ),
            format!("{:.1} ms", fault_delay * 1e3),
            r.stale && (STALE_TIMEOUT_S - 0.002..STALE_TIMEOUT_S + 0.002).contains(&fault_delay),
        ),
        Check::new(
            "a fault ramps the torque down (steadyd)",
            format!(
                "the torque at the reset is the {:.0} ms ramp's fraction of the last good one, within 5 points",
                RAMP_S * 1e3
            ),
            format!(
                "{:.1} % against {:.1} %",
                r.ramp_left * 100.0,
                r.ramp_expected * 100.0
            ),
            (r.ramp_left - r.ramp_expected).abs() < 0.05,
        ),
        Check::new(
            "a reset re-anchors at the measured pose and holds there (steadyctl reset)",
            "holding again after the reset, the hold error under 0.5 mm at the end, the weight relearned within 2 %",
            format!(
                "holding at {:.2} s, {} mm, {:.1} %",
                r.recovered,
                mm(r.end_error),
                end * 100.0
            ),
            r.recovered.is_finite() && r.end_error < 0.5e-3 && end.abs() < 0.02,
        ),
    ]
}

fn panels(s: &[Sample]) -> Vec<Panel> {
    vec![
        time_panel("(a) position", "position [m]", position_series(s)),
        time_panel(
            "(b) torque sent (after DAC quantisation)",
            "tau [N m]",
            torque_series(s),
        ),
        time_panel(
            "(c) learned force |u|",
            "|u| [N]",
            vec![series_t(s, "|u|", 0, false, |x| x.u_n.norm())],
        ),
        time_panel(
            "(d) mode (0 waiting, 1 starting, 2 holding, 4 interaction, 5 fault)",
            "mode",
            vec![series_t(s, "mode", 3, false, |x| x.mode as u32 as f64)],
        ),
    ]
}
