//! `steady-lab reproduce`: every simulation of the paper, run in parallel, one PNG per
//! figure, the CSVs, and report.md with the key numbers and, per figure, each sentence of
//! the paper it reproduces checked against a number (judge.rs).

mod application;
mod experiments;
pub(crate) mod judge;
mod session;
mod simulations;
mod velocity;

use crate::error::LabError;
use crate::metrics::{Metrics, metrics};
use crate::output::write_csv_strided;
use crate::scenario::Scenario;
use crate::sim::{RunResult, run};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use steady_control::VelocityEstimation;
use steady_plot::{Figure, render_png};

/// CSVs of reproduce keep every 10th period (10 ms): the figures' time scales are seconds.
const CSV_STRIDE: usize = 10;

/// One finished run with its label and numbers.
pub struct Done {
    pub label: String,
    pub result: RunResult,
    pub metrics: Metrics,
}

/// A figure's key numbers, the paper's stated values beside ours, and its checks.
pub struct Section {
    pub header: Vec<&'static str>,
    pub rows: Vec<Vec<String>>,
    /// (quantity, the paper's value, ours) where the paper states a number.
    pub paper_values: Vec<[String; 3]>,
    pub checks: Vec<judge::Check>,
    /// What was measured beyond the paper's claims (not judged).
    pub notes: Vec<String>,
}

impl Section {
    pub fn shows_paper_behaviour(&self) -> bool {
        judge::all_hold(&self.checks)
    }
}

/// A figure: its runs, and how to draw and judge them once they are done.
pub struct Job {
    pub name: &'static str,
    pub title: &'static str,
    /// One of the paper's figures (2-11); otherwise reported apart (the baseline, the
    /// live session).
    pub paper_figure: bool,
    pub runs: Vec<(String, Scenario)>,
    pub finish: fn(&[Done]) -> (Figure, Section),
}

pub fn jobs() -> Vec<Job> {
    let mut jobs = simulations::jobs();
    jobs.extend(experiments::jobs());
    jobs.extend(application::jobs());
    jobs.extend(session::jobs());
    jobs.extend(velocity::jobs());
    jobs
}

/// `encoder`: every run through encoder counts and DAC codes with this estimator (the
/// velocity comparison's own runs keep theirs).
pub fn reproduce(out: &Path, encoder: Option<VelocityEstimation>) -> Result<(), LabError> {
    let wall = std::time::Instant::now();
    std::fs::create_dir_all(out).map_err(|e| LabError::io(out, e))?;
    let mut jobs = jobs();
    if let Some(velocity) = encoder {
        for job in jobs.iter_mut().filter(|j| j.name != "velocity") {
            for (_, scenario) in job.runs.iter_mut() {
                scenario.encoder = true;
                scenario.velocity = velocity;
            }
        }
    }
    let all: Vec<(usize, &String, &Scenario)> = jobs
        .iter()
        .enumerate()
        .flat_map(|(j, job)| job.runs.iter().map(move |(label, s)| (j, label, s)))
        .collect();
    let total = all.len();
    eprintln!(
        "steady-lab reproduce: {} figures, {total} runs, on {} threads",
        jobs.len(),
        rayon::current_num_threads()
    );
    let finished = AtomicUsize::new(0);
    let results: Vec<(usize, Done)> = all
        .par_iter()
        .map(|&(j, label, scenario)| {
            let result = run(scenario)?;
            let m = metrics(&result);
            let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
            eprintln!(
                "  [{n:2}/{total}] {} {label}: {:.0}x real time",
                jobs[j].name, m.realtime_factor
            );
            Ok((
                j,
                Done {
                    label: label.clone(),
                    result,
                    metrics: m,
                },
            ))
        })
        .collect::<Result<_, LabError>>()?;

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
    let mut per_job: Vec<Vec<Done>> = jobs.iter().map(|_| Vec::new()).collect();
    for (j, done) in results {
        per_job[j].push(done);
    }
    let (mut shown, mut figures, mut apart) = (0, 0, Vec::new());
    let _ = writeln!(report, "{}", table_i());
    for (job, done) in jobs.iter().zip(&per_job) {
        let (figure, section) = (job.finish)(done);
        let png = out.join(format!("{}.png", job.name));
        render_png(&figure, &png)?;
        for d in done {
            let csv = out.join(format!("{}_{}.csv", job.name, file_safe(&d.label)));
            write_csv_strided(&d.result, &csv, CSV_STRIDE)?;
        }
        if job.paper_figure {
            figures += 1;
            shown += section.shows_paper_behaviour() as usize;
        } else {
            apart.push(format!(
                "{} ({}: {})",
                job.name,
                job.title,
                if section.shows_paper_behaviour() {
                    "every check holds"
                } else {
                    "a check fails"
                }
            ));
        }
        write_section(&mut report, job, &section);
    }
    let _ = writeln!(
        report,
        "---\n{shown} of {figures} paper figures show the behaviour the paper reports (every check holds). \
         Not paper figures, reported apart: {}. {total} runs in {:.1} s wall time.",
        apart.join("; "),
        wall.elapsed().as_secs_f64()
    );
    let path = out.join("report.md");
    std::fs::write(&path, report).map_err(|e| LabError::io(&path, e))?;
    eprintln!(
        "wrote {} figures, {total} CSVs and {} in {:.1} s",
        jobs.len(),
        path.display(),
        wall.elapsed().as_secs_f64()
    );
    Ok(())
}

fn write_section(report: &mut String, job: &Job, s: &Section) {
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
    let rows: Vec<Vec<String>> = s
        .checks
        .iter()
        .map(|c| {
            vec![
                if job.paper_figure {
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
    let claim = if job.paper_figure {
        "the paper says"
    } else {
        "claim (not the paper's)"
    };
    table(report, &[claim, "checked as", "measured", "holds"], &rows);
    for note in &s.notes {
        let _ = writeln!(report, "- {note}");
    }
    if !s.notes.is_empty() {
        let _ = writeln!(report);
    }
    let failed = s.checks.iter().filter(|c| !c.holds).count();
    let mark = if s.shows_paper_behaviour() {
        format!(
            "Shows the paper's behaviour: all {} checks hold.",
            s.checks.len()
        )
    } else {
        format!(
            "Does NOT show all of the paper's behaviour: {failed} of {} checks fail.",
            s.checks.len()
        )
    };
    let _ = writeln!(report, "**{mark}**\n");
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

/// Table I, the paper's values beside the lab's presets (which the figures use).
fn table_i() -> String {
    use steady_control::ImpedanceGains;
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

fn file_safe(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Helpers shared by the figure definitions.
pub(crate) mod fmt {
    pub fn mm(v: f64) -> String {
        format!("{:.3}", v * 1e3)
    }
    pub fn opt_s(v: Option<f64>) -> String {
        v.map_or("never".into(), |t| format!("{t:.2}"))
    }
    pub fn pct(v: Option<f64>) -> String {
        v.map_or("-".into(), |x| format!("{:.1}", x * 100.0))
    }
}
