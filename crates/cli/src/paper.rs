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
    /// Do not draw figures or report.html.
    #[arg(long)]
    pub no_figures: bool,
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
    // Logs thinned to 10 ms for the comparison figures (the metrics use every sample).
    let logs = std::sync::Mutex::new(std::collections::HashMap::new());
    let keep = !a.no_figures;
    let results = paper::run_cases(&cases, &settings, |cr, r| {
        write_run(&out.join(cr.case.id()), &cr.scenario, r).map_err(|e| e.to_string())?;
        if keep {
            let every = ((0.01 / cr.case.control_period_s).round() as usize).max(1);
            let thin = r.flight.log.decimated(every);
            logs.lock().map_err(|_| "a run panicked".to_string())?.insert(cr.case.id(), thin);
        }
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
    let t1 = Instant::now();
    let figures = if a.no_figures {
        0
    } else {
        let logs = logs.into_inner().map_err(|_| anyhow::anyhow!("a run panicked"))?;
        write_figures(&a.out, &results, &logs)?
    };
    let fig_wall = t1.elapsed().as_secs_f64();
    if !a.quiet {
        let md = std::fs::read_to_string(a.out.join("summary.md")).unwrap_or_default();
        // The headline tables and the verdicts, not the full table.
        let short: String = md.split("## (b)").next().unwrap_or("").to_string();
        let verdicts = md.split("## (d)").nth(1).map(|v| format!("## (d){v}")).unwrap_or_default();
        println!("{short}{verdicts}");
        println!("{n} runs in {wall:.1} s; wrote {}/summary.md, summary.csv and one folder per run", a.out.display());
        if figures > 0 {
            println!("drew {figures} figure files and report.html into {} in {fig_wall:.1} s", a.out.display());
        }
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

/// Comparison figures, the fuzzy system's figures and report.html. Returns the number of files.
fn write_figures(
    out: &std::path::Path,
    results: &[CaseResult],
    logs: &std::collections::HashMap<String, rotorlab::sim::FlightLog>,
) -> Result<usize> {
    use crate::figures::{compare, fuzzy, plot, report};
    use rayon::prelude::*;
    let figs = compare::all(results, logs);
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
    let md = std::fs::read_to_string(out.join("summary.md")).context("reading summary.md")?;
    // The report inlines every figure as SVG: a smaller point budget keeps it a few MB.
    crate::figures::flight::set_point_budget(240);
    let figs = compare::all(results, logs);
    crate::figures::flight::set_point_budget(crate::figures::flight::MAX_POINTS);
    let (cmp, bars): (Vec<_>, Vec<_>) = figs.into_iter().partition(|(s, _)| s.starts_with("cmp-"));
    let sections = vec![
        ("Figures: IAE and chattering per controller".to_string(), bars),
        ("Figures: BSC, BSC-sat and FBSC overlaid, nominal beside disturbed".to_string(), cmp),
        (
            "Figures: the paper's fuzzy system".to_string(),
            vec![("fuzzy-surface".to_string(), fuzzy::surface(&sys, 60)?), fuzzy_figs[1].clone()],
        ),
    ];
    let html =
        report::html("rotorlab: Abro et al. (2022) reproduced", &md, rotorlab::scenario::PAPER_HELIX_TOML, &sections)?;
    write_atomic(&out.join("report.html"), |f| f.write_all(html.as_bytes())).context("writing report.html")?;
    Ok(written.iter().sum::<usize>() + 1)
}
