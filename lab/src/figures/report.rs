//! report.md: Table I, then per figure its numbers, the paper's beside ours and its
//! checks, then how many figures show the paper's behaviour.

use super::{Job, Section, judge};
use std::fmt::Write as _;
use steady_control::{ImpedanceGains, VelocityEstimation};

/// The title, how the runs were made, and Table I.
pub fn header(encoder: Option<VelocityEstimation>) -> String {
    let mut report = String::from("# steady-lab: the paper's simulations, reproduced\n\n");
    if let Some(velocity) = encoder {
        let _ = writeln!(
            report,
            "Every run through encoder counts and DAC codes, the velocity estimated by the {} estimator.\n",
            velocity.name()
        );
    }
    let _ = writeln!(
        report,
        "Every figure below was produced by `steady-lab reproduce` from the same control code the daemon runs \
         (crate `steady-control`) against the PHANTOM model (crate `steady-model`), 1 kHz, RK4 with 2 sub-steps. \
         Errors are |x_d - x| with the true plant position; u is the learned force.\n"
    );
    let _ = writeln!(report, "{}", table_i());
    report
}

/// Table I, the paper's values beside the lab's presets (which the figures use).
fn table_i() -> String {
    let k = |g: ImpedanceGains| {
        (
            format!("{:.2} I", g.stiffness_n_per_m().x),
            format!("{:.2} I", g.damping_n_s_per_m().x),
        )
    };
    let (sk, sd) = k(ImpedanceGains::table_i_simulation());
    let (ek, ed) = k(ImpedanceGains::table_i_experiment());
    let (ik, id) = k(ImpedanceGains::table_i_increased_stiffness());
    let rows = [
        ("Km, simulations [N/m]", "38.44 I", sk),
        ("Dm, simulations [N s/m]", "12.40 I", sd),
        ("Km, experiments [N/m]", "7.29 I", ek),
        ("Dm, experiments [N s/m]", "5.40 I", ed),
        ("Km, increased stiffness [N/m]", "200 I", ik),
        ("Dm, increased stiffness [N s/m]", "2 I", id),
        ("gamma", "1", "1".into()),
        (
            "eta",
            "1 / 0.001 / 0.005 / 0.025 (simulations), 0.001 (experiments)",
            "the same, per figure".into(),
        ),
    ];
    let mut text = String::from(
        "## Table I: parameters\n\n| parameter | paper | steady-lab |\n|---|---|---|\n",
    );
    for (name, paper, ours) in rows {
        let _ = writeln!(text, "| {name} | {paper} | {ours} |");
    }
    text
}

pub fn write_section(report: &mut String, job: &Job, s: &Section) {
    let _ = writeln!(
        report,
        "## {}: {}\n\n![{}]({}.png)\n",
        job.name, job.title, job.name, job.name
    );
    table(report, &s.header, &s.rows);
    if !s.paper_values.is_empty() {
        let _ = writeln!(report, "The paper's numbers beside ours:\n");
        let rows: Vec<Vec<String>> = s.paper_values.iter().map(|r| r.to_vec()).collect();
        table(report, &["quantity", "paper", "steady-lab"], &rows);
    }
    write_checks(report, job.paper_figure, s);
    for note in &s.notes {
        let _ = writeln!(report, "- {note}");
    }
    if !s.notes.is_empty() {
        let _ = writeln!(report);
    }
    let n = s.checks.len();
    let mark = if s.shows_paper_behaviour() {
        format!("Shows the paper's behaviour: all {n} checks hold.")
    } else {
        let failed = s.checks.iter().filter(|c| !c.holds).count();
        format!("Does NOT show all of the paper's behaviour: {failed} of {n} checks fail.")
    };
    let _ = writeln!(report, "**{mark}**\n");
}

/// The checks as a table; the paper's words quoted where they are the paper's.
fn write_checks(report: &mut String, paper_figure: bool, s: &Section) {
    let rows: Vec<Vec<String>> = s
        .checks
        .iter()
        .map(|c| {
            vec![
                if paper_figure {
                    format!("\"{}\"", c.paper)
                } else {
                    c.paper.to_string()
                },
                c.criterion.clone(),
                c.measured.clone(),
                judge::yes(c.holds).into(),
            ]
        })
        .collect();
    let claim = if paper_figure {
        "the paper says"
    } else {
        "claim (not the paper's)"
    };
    table(report, &[claim, "checked as", "measured", "holds"], &rows);
}

fn table(report: &mut String, header: &[&str], rows: &[Vec<String>]) {
    let _ = writeln!(report, "| {} |", header.join(" | "));
    let _ = writeln!(report, "|{}", "---|".repeat(header.len()));
    for row in rows {
        // A '|' inside a cell would end it.
        let cells: Vec<String> = row.iter().map(|c| c.replace('|', "\\|")).collect();
        let _ = writeln!(report, "| {} |", cells.join(" | "));
    }
    let _ = writeln!(report);
}

/// How many paper figures show the paper's behaviour; the others, each with its verdict.
#[derive(Default)]
pub struct Tally {
    shown: usize,
    paper_figures: usize,
    apart: Vec<String>,
}

impl Tally {
    pub fn add(&mut self, job: &Job, s: &Section) {
        if job.paper_figure {
            self.paper_figures += 1;
            self.shown += s.shows_paper_behaviour() as usize;
        } else {
            let verdict = if s.shows_paper_behaviour() {
                "every check holds"
            } else {
                "a check fails"
            };
            self.apart
                .push(format!("{} ({}: {verdict})", job.name, job.title));
        }
    }

    pub fn write(&self, report: &mut String, runs: usize, wall_s: f64) {
        let _ = writeln!(
            report,
            "---\n{} of {} paper figures show the behaviour the paper reports (every check holds). \
             Not paper figures, reported apart: {}. {runs} runs in {wall_s:.1} s wall time.",
            self.shown,
            self.paper_figures,
            self.apart.join("; "),
        );
    }
}
