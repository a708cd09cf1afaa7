//! `rotorlab paper`: the paper's experiment matrix, its tables and the verdicts on its claims.

use crate::report;
use anyhow::{Context, Result};
use clap::Args;
use rotorlab::experiment::paper::{self, CaseResult, PaperSettings};
use rotorlab::experiment::write_run;
use rotorlab::sim::log::write_atomic;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

#[derive(Args)]
pub struct PaperArgs {
    /// Output folder: one subfolder per run, summary.csv, summary.md.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Flight duration of every run, s (the paper's default 100 s).
    #[arg(long, default_value_t = 100.0)]
    pub duration: f64,
    /// Write every sample of each run's time series (default: one per 10 ms; metrics always use
    /// every sample).
    #[arg(long)]
    pub full_rate: bool,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(a: PaperArgs) -> Result<ExitCode> {
    if !(a.duration.is_finite() && a.duration >= 1.0) {
        return Err(crate::BadInput(format!("--duration {}: must be at least 1 s", a.duration)).into());
    }
    let settings = PaperSettings { duration_s: a.duration, full_rate: a.full_rate, ..PaperSettings::default() };
    let cases = paper::matrix();
    let t0 = Instant::now();
    let done = AtomicUsize::new(0);
    let n = cases.len();
    let out = a.out.clone();
    let results = paper::run_cases(&cases, &settings, |cr, r| {
        write_run(&out.join(cr.case.id()), &cr.scenario, r).map_err(|e| e.to_string())?;
        let k = done.fetch_add(1, Ordering::SeqCst) + 1;
        if !a.quiet {
            eprintln!(
                "[{k:>2}/{n}] {:<40} {:<44} IAE x+y+z {:>8.4}",
                cr.case.id(),
                cr.outcome.to_string(),
                paper::iae_xyz(&cr.metrics, false)
            );
        }
        Ok(())
    })
    .map_err(anyhow::Error::msg)?;
    let wall = t0.elapsed().as_secs_f64();
    write_summary(&a.out, &results, &settings)?;
    if !a.quiet {
        let md = std::fs::read_to_string(a.out.join("summary.md")).unwrap_or_default();
        // The headline tables and the verdicts, not the full table.
        let short: String = md.split("## (b)").next().unwrap_or("").to_string();
        let verdicts = md.split("## (d)").nth(1).map(|v| format!("## (d){v}")).unwrap_or_default();
        println!("{short}{verdicts}");
        println!("{n} runs in {wall:.1} s; wrote {}/summary.md, summary.csv and one folder per run", a.out.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub fn write_summary(out: &std::path::Path, results: &[CaseResult], settings: &PaperSettings) -> Result<()> {
    let csv = report::paper_summary_csv(results);
    write_atomic(&out.join("summary.csv"), |f| f.write_all(csv.as_bytes())).context("writing summary.csv")?;
    let md = report::paper_summary_md(results, settings);
    write_atomic(&out.join("summary.md"), |f| f.write_all(md.as_bytes())).context("writing summary.md")?;
    Ok(())
}
