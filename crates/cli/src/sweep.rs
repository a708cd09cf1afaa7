//! `rotorlab fbsc-sweep`: the Phi / tau_d sweep behind FBSC's defaults.

use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::fbsc_sweep::{self, SweepGrid};
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::report;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct SweepArgs {
    /// Output folder for sweep.csv and sweep.md.
    #[arg(long, default_value = "out/fbsc-sweep")]
    pub out: PathBuf,
    /// Flight duration, s.
    #[arg(long, default_value_t = 100.0)]
    pub duration: f64,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
    /// Overwrite an output folder that holds another job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: SweepArgs) -> Result<ExitCode> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(crate::BadInput(format!("--duration {}: must be a positive number of seconds", a.duration)).into());
    }
    crate::check_duration(a.duration, 0.001)?;
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let job = crate::output::Job::new("fbsc-sweep", "arguments", &a.duration.to_string());
    crate::output::claim(&a.out, &job, a.force, false)?;
    let grid = SweepGrid::default();
    let progress = crate::progress::Progress::new("fbsc-sweep", grid.flights() as u64, a.quiet);
    let pts = fbsc_sweep::run(a.duration, &grid, &|note| progress.inc(note))?;
    progress.finish();
    let (md, csv) = report::fbsc_sweep_md_csv(&pts, a.duration);
    if !a.quiet {
        print!("{md}");
    }
    write_text(&a.out.join("sweep.md"), &md).context("writing sweep.md")?;
    write_text(&a.out.join("sweep.csv"), &csv).context("writing sweep.csv")?;
    Ok(ExitCode::SUCCESS)
}
