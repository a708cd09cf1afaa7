//! `rotorlab run`.

use crate::report;
use crate::BadInput;
use anyhow::{Context, Result};
use clap::Args;
use rotorlab::experiment;
use rotorlab::scenario::Scenario;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args)]
pub struct RunArgs {
    /// Scenario file (TOML). Without it, the embedded paper helix under BSC.
    pub scenario: Option<PathBuf>,
    /// Output folder (default: the scenario's `output.dir`, else `out/<scenario name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Loads a scenario file, or the embedded default. Errors are bad input (exit 2).
pub fn load_scenario(path: Option<&PathBuf>) -> Result<Scenario> {
    match path {
        None => Ok(Scenario::paper_default()),
        Some(p) => {
            let src = std::fs::read_to_string(p)
                .map_err(|e| BadInput(format!("cannot read scenario `{}`: {e}", p.display())))?;
            Scenario::from_toml_str(&src).map_err(|e| BadInput(format!("{}: {e}", p.display())).into())
        }
    }
}

pub fn run(a: RunArgs) -> Result<ExitCode> {
    let sc = load_scenario(a.scenario.as_ref())?;
    let out = a
        .out
        .clone()
        .or_else(|| sc.output.dir.as_ref().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    let t0 = Instant::now();
    let r = experiment::run(&sc).map_err(|e| BadInput(format!("{}: {e}", sc.name)))?;
    let wall = t0.elapsed();
    experiment::write_run(&out, &sc, &r).with_context(|| format!("writing results into `{}`", out.display()))?;
    if !a.quiet {
        println!(
            "{}: {} on {} plant, {} samples at {} s, {}",
            sc.name,
            r.flight.log.controller,
            r.flight.log.plant,
            r.flight.log.samples.len(),
            sc.control_period_s,
            r.flight.outcome
        );
        println!("{}", report::metrics_table(&r.metrics));
        println!(
            "flown in {:.3} s; wrote {}/timeseries.csv, metrics.json, scenario.toml",
            wall.as_secs_f64(),
            out.display()
        );
    }
    Ok(if r.flight.outcome.diverged() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
