//! `rotorlab paper`: the paper's experiment matrix, its tables and the verdicts on its claims.

use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::beyond::{self, BeyondRow};
use rotorlab_experiment::contenders::{self, Contender};
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::paper::{self, CaseResult, PaperSettings};
use rotorlab_experiment::{report, write_run};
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
    /// Do not draw figures or report.html.
    #[arg(long)]
    pub no_figures: bool,
    /// More contenders for the section beyond the paper ([[contender]] tables: `label` and a
    /// controller's keys); a label of a built-in (bsc, bsc_sat, fbsc, pid, se3, smc, stsmc)
    /// replaces it.
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(a: PaperArgs) -> Result<ExitCode> {
    if !(a.duration.is_finite() && a.duration >= 1.0) {
        return Err(crate::BadInput(format!("--duration {}: must be at least 1 s", a.duration)).into());
    }
    crate::check_duration(a.duration, 0.001)?;
    let settings = PaperSettings { duration_s: a.duration, full_rate: a.full_rate, ..PaperSettings::default() };
    let contenders = contenders::with_file(contenders::defaults(), a.contenders.as_deref())?;
    let cases = paper::matrix();
    let t0 = Instant::now();
    let done = AtomicUsize::new(0);
    let n = cases.len();
    let out = a.out.clone();
    // Logs thinned to 10 ms for the comparison figures (the metrics use every sample).
    let logs = std::sync::Mutex::new(std::collections::HashMap::new());
    let keep = !a.no_figures;
    let results = paper::run_cases(&cases, &settings, |cr, r| {
        write_run(&out.join(cr.case.id()), &cr.scenario, r)?;
        if keep {
            let thin = r.flight.log.decimated(paper::log_every(cr.case.control_period_s));
            // A poisoned lock means another flight panicked: rayon re-raises that panic anyway.
            if let Ok(mut l) = logs.lock() {
                l.insert(cr.case.id(), thin);
            }
        }
        let k = done.fetch_add(1, Ordering::SeqCst) + 1;
        if !a.quiet {
            eprintln!(
                "[{k:>2}/{n}] {:<40} {:<44} IAE x+y+z {:>8.4}",
                cr.case.id(),
                cr.outcome.to_string(),
                cr.metrics.iae_xyz()
            );
        }
        Ok(())
    })?;
    // Beyond the paper: every contender on the rigid body, written under beyond/.
    let beyond_logs = std::sync::Mutex::new(std::collections::HashMap::new());
    let rows = beyond::run(&contenders, &settings, |row, sc, r| {
        write_run(&out.join("beyond").join(row.id()), sc, r)?;
        if keep {
            if let Ok(mut l) = beyond_logs.lock() {
                l.insert(row.id(), r.flight.log.decimated(paper::log_every(beyond::PERIOD_S)));
            }
        }
        if !a.quiet {
            eprintln!("[beyond] {:<40} {}", row.id(), row.outcome);
        }
        Ok(())
    })?;
    let standings = beyond::standings(&rows, &contenders);
    // Tuned on equal budget: the committed tuned contenders and their defaults on the test flights.
    let tuned_rows = rotorlab_experiment::tuned::run()?;
    let wall = t0.elapsed().as_secs_f64();
    let verdicts = paper::verdicts(&results);
    let sat = paper::fbsc_vs_sat(&results);
    let (beyond_md, beyond_csv) = report::beyond_md_csv(&rows, &standings);
    let (tuned_md, tuned_csv) = report::tuned_md_csv(&tuned_rows);
    let md = format!("{}{beyond_md}{tuned_md}", report::paper_summary_md(&results, &settings, &verdicts, &sat));
    write_text(&a.out.join("summary_tuned.csv"), &tuned_csv).context("writing summary_tuned.csv")?;
    write_text(&a.out.join("summary_beyond.csv"), &beyond_csv).context("writing summary_beyond.csv")?;
    write_text(&a.out.join("summary.csv"), &report::paper_summary_csv(&results)).context("writing summary.csv")?;
    write_text(&a.out.join("summary.md"), &md).context("writing summary.md")?;
    let t1 = Instant::now();
    let figures = if a.no_figures {
        0
    } else {
        let logs = logs.into_inner().unwrap_or_default();
        let beyond_logs = beyond_logs.into_inner().unwrap_or_default();
        write_figures(&a.out, &results, &logs, &md, (&rows, &contenders, &beyond_logs))?
    };
    let fig_wall = t1.elapsed().as_secs_f64();
    if !a.quiet {
        // The headline tables and the verdicts, not the full table.
        let headline = report::paper_headline_md(&results, &settings);
        let claims = report::paper_claims_md(&verdicts, &sat, &results);
        println!("{headline}{}", claims.trim_start_matches('\n'));
        println!("{}", report::fbsc_rank_md(&standings));
        println!("{}", tuned_md.lines().last().unwrap_or(""));
        println!(
            "{n} runs of the matrix and {} beyond it in {wall:.1} s; wrote {}/summary.md, summary.csv, summary_beyond.csv, one folder per run (beyond/ for the contenders)",
            rows.len(),
            a.out.display()
        );
        if figures > 0 {
            println!("drew {figures} figure files and report.html into {} in {fig_wall:.1} s", a.out.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Comparison figures, the fuzzy system's figures and report.html. Returns the number of files.
fn write_figures(
    out: &std::path::Path,
    results: &[CaseResult],
    logs: &std::collections::HashMap<String, rotorlab::sim::FlightLog>,
    md: &str,
    beyond: (&[BeyondRow], &[Contender], &std::collections::HashMap<String, rotorlab::sim::FlightLog>),
) -> Result<usize> {
    use crate::figures::{compare, flight, fuzzy, plot, report};
    use rayon::prelude::*;
    let mut figs = compare::all(results, logs, flight::MAX_POINTS);
    figs.extend(compare::beyond(beyond.0, beyond.1, beyond.2, flight::MAX_POINTS));
    let sys = rotorlab::control::fbsc::load_system(None).map_err(|e| anyhow::anyhow!(e.to_string()))?;
    let fuzzy_figs = vec![
        ("fuzzy-surface".to_string(), fuzzy::surface(&sys, 120)?),
        ("fuzzy-memberships".to_string(), fuzzy::memberships(&sys)),
    ];
    let dir = out.join("figures");
    let written: Vec<usize> = figs
        .par_iter()
        .chain(fuzzy_figs.par_iter())
        .map(|(stem, f)| plot::save(f, &dir, stem).map(|v| v.len()))
        .collect::<Result<_>>()?;
    // The report inlines every figure as SVG: a smaller point budget keeps it a few MB.
    let figs = compare::all(results, logs, flight::REPORT_POINTS);
    let (cmp, bars): (Vec<_>, Vec<_>) = figs.into_iter().partition(|(s, _)| s.starts_with("cmp-"));
    let sections = vec![
        ("Figures: IAE and chattering per controller".to_string(), bars),
        (
            "Figures: beyond the paper, every contender on the rigid body".to_string(),
            compare::beyond(beyond.0, beyond.1, beyond.2, flight::REPORT_POINTS),
        ),
        ("Figures: BSC, BSC-sat and FBSC overlaid, nominal beside disturbed".to_string(), cmp),
        (
            "Figures: the paper's fuzzy system".to_string(),
            vec![("fuzzy-surface".to_string(), fuzzy::surface(&sys, 60)?), fuzzy_figs[1].clone()],
        ),
    ];
    let html =
        report::html("rotorlab: Abro et al. (2022) reproduced", md, rotorlab::scenario::PAPER_HELIX_TOML, &sections)?;
    write_text(&out.join("report.html"), &html).context("writing report.html")?;
    Ok(written.iter().sum::<usize>() + 1)
}
