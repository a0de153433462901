//! `steady-lab reproduce`: every simulation of the paper, run in parallel, one PNG per
//! figure, the CSVs, and report.md with the key numbers and an honest verdict per figure.

mod experiments;
mod session;
mod simulations;

use crate::error::LabError;
use crate::metrics::{Metrics, metrics};
use crate::output::write_csv_strided;
use crate::scenario::Scenario;
use crate::sim::{RunResult, run};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use steady_plot::{Figure, render_png};

/// CSVs of reproduce keep every 10th period (10 ms): the figures' time scales are seconds.
const CSV_STRIDE: usize = 10;

/// One finished run with its label and numbers.
pub struct Done {
    pub label: String,
    pub result: RunResult,
    pub metrics: Metrics,
}

/// A figure's key numbers and whether they show what the paper reports.
pub struct Section {
    pub header: Vec<&'static str>,
    pub rows: Vec<Vec<String>>,
    pub shows_paper_behaviour: bool,
    pub verdict: String,
}

/// A figure: its runs, and how to draw and judge them once they are done.
pub struct Job {
    pub name: &'static str,
    pub title: &'static str,
    pub runs: Vec<(String, Scenario)>,
    pub finish: fn(&[Done]) -> (Figure, Section),
}

pub fn jobs() -> Vec<Job> {
    let mut jobs = simulations::jobs();
    jobs.extend(experiments::jobs());
    jobs.extend(session::jobs());
    jobs
}

pub fn reproduce(out: &Path) -> Result<(), LabError> {
    let wall = std::time::Instant::now();
    std::fs::create_dir_all(out).map_err(|e| LabError::io(out, e))?;
    let jobs = jobs();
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
    let mut shown = 0;
    for (job, done) in jobs.iter().zip(&per_job) {
        let (figure, section) = (job.finish)(done);
        let png = out.join(format!("{}.png", job.name));
        render_png(&figure, &png)?;
        for d in done {
            let csv = out.join(format!("{}_{}.csv", job.name, file_safe(&d.label)));
            write_csv_strided(&d.result, &csv, CSV_STRIDE)?;
        }
        shown += section.shows_paper_behaviour as usize;
        write_section(&mut report, job, &section);
    }
    let _ = writeln!(
        report,
        "---\n{shown} of {} figures show the behaviour the paper reports. {total} runs in {:.1} s wall time.",
        jobs.len(),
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
    let _ = writeln!(report, "| {} |", s.header.join(" | "));
    let _ = writeln!(report, "|{}", "---|".repeat(s.header.len()));
    for row in &s.rows {
        let _ = writeln!(report, "| {} |", row.join(" | "));
    }
    let mark = if s.shows_paper_behaviour {
        "Shows the paper's behaviour"
    } else {
        "Does NOT show the paper's behaviour"
    };
    let _ = writeln!(report, "\n**{mark}.** {}\n", s.verdict);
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
