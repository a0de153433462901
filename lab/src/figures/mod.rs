//! `steady-lab reproduce`: every simulation of the paper, run in parallel, one PNG per
//! figure, the CSVs, and report.md with the key numbers and, per figure, each sentence of
//! the paper it reproduces checked against a number (judge.rs).
//!
//! One file per figure, each read in the same order: its runs (`job`), what is measured
//! from them, the checks, the panels. common.rs holds what several figures read and draw,
//! runs.rs the runs they share, learning.rs what Figs. 4 and 6 share.

mod baseline;
mod common;
mod fig02;
mod fig03;
mod fig04;
mod fig05;
mod fig06;
mod fig07;
mod fig08;
mod fig09;
mod fig10;
mod fig11;
pub(crate) mod judge;
mod learning;
mod report;
mod runs;
mod session;
mod velocity;

use crate::error::LabError;
use crate::metrics::{Metrics, metrics};
use crate::output::write_csv_strided;
use crate::scenario::Scenario;
use crate::sim::{RunResult, run};
use rayon::prelude::*;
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
#[derive(Default)]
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

/// The paper's figures in order, then those reported apart.
pub fn jobs() -> Vec<Job> {
    vec![
        fig02::job(),
        fig03::job(),
        fig04::job(),
        fig05::job(),
        fig06::job(),
        fig07::job(),
        fig08::job(),
        fig09::job(),
        fig10::job(),
        baseline::job(),
        fig11::job(),
        session::job(),
        velocity::job(),
    ]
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
    let per_job = run_all(&jobs)?;
    let runs: usize = per_job.iter().map(Vec::len).sum();
    let mut report = report::header(encoder);
    let mut tally = report::Tally::default();
    for (job, done) in jobs.iter().zip(&per_job) {
        let section = write_figure(out, job, done)?;
        tally.add(job, &section);
        report::write_section(&mut report, job, &section);
    }
    tally.write(&mut report, runs, wall.elapsed().as_secs_f64());
    let path = out.join("report.md");
    std::fs::write(&path, report).map_err(|e| LabError::io(&path, e))?;
    eprintln!(
        "wrote {} figures, {runs} CSVs and {} in {:.1} s",
        jobs.len(),
        path.display(),
        wall.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Every job's runs, in parallel; per job, its runs in order.
fn run_all(jobs: &[Job]) -> Result<Vec<Vec<Done>>, LabError> {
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
            let metrics = metrics(&result);
            let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
            eprintln!(
                "  [{n:2}/{total}] {} {label}: {:.0}x real time",
                jobs[j].name, metrics.realtime_factor
            );
            let label = label.clone();
            Ok((
                j,
                Done {
                    label,
                    result,
                    metrics,
                },
            ))
        })
        .collect::<Result<_, LabError>>()?;
    let mut per_job: Vec<Vec<Done>> = jobs.iter().map(|_| Vec::new()).collect();
    for (j, done) in results {
        per_job[j].push(done);
    }
    Ok(per_job)
}

/// The job's PNG and its runs' CSVs; its section of the report.
fn write_figure(out: &Path, job: &Job, done: &[Done]) -> Result<Section, LabError> {
    let (figure, section) = (job.finish)(done);
    render_png(&figure, &out.join(format!("{}.png", job.name)))?;
    for d in done {
        let csv = out.join(format!("{}_{}.csv", job.name, file_safe(&d.label)));
        write_csv_strided(&d.result, &csv, CSV_STRIDE)?;
    }
    Ok(section)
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
