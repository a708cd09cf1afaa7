//! `rotorlab battery`: every contender (the built-ins, the committed tuned ones, a user's) on a
//! benchmark battery; battery.md, battery.csv and the Pareto figure.

use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::battery::{self, Battery};
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::{contenders, report, tuned};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct BatteryArgs {
    /// The battery: `test` or `train` (shipped, docs/battery.md) or a battery file.
    #[arg(default_value = "test")]
    pub battery: String,
    /// Output folder for battery.md and battery.csv.
    #[arg(long, default_value = "out/battery")]
    pub out: PathBuf,
    /// More contenders ([[contender]] tables: `label` and a controller's keys; a built-in's label
    /// replaces it).
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Leave out the committed tuned contenders (examples/tuned/contenders.toml).
    #[arg(long)]
    pub no_tuned: bool,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
    /// Overwrite an output folder that holds another job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
}

pub fn run(a: BatteryArgs) -> Result<ExitCode> {
    let b = Battery::load(&a.battery).with_context(|| format!("reading the battery `{}`", a.battery))?;
    let mut cs = contenders::defaults();
    if !a.no_tuned {
        cs.extend(tuned::contenders()?);
    }
    let cs = contenders::with_file(cs, a.contenders.as_deref())?;
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let identity = format!(
        "{}\n{}\n{}\n{}",
        a.battery,
        crate::output::file_identity(Some(std::path::Path::new(&a.battery))),
        crate::output::file_identity(a.contenders.as_deref()),
        a.no_tuned
    );
    crate::output::claim(&a.out, &crate::output::Job::new("battery", "arguments", &identity), a.force, false)?;
    let t0 = std::time::Instant::now();
    let progress = crate::progress::Progress::new("battery", battery::run::flight_count(&b, &cs) as u64, a.quiet);
    let rows = crate::with_threads(a.threads, || battery::fly(&b, &cs, |label| progress.inc(label)))??;
    progress.finish();
    let labels: Vec<String> = cs.iter().map(|c| c.label.clone()).collect();
    let v = battery::verdict(&b, &labels, &rows);
    let (md, csv) = report::battery_md_csv(&format!("# Battery {}", b.name), &b, &v, &rows);
    write_text(&a.out.join("battery.md"), &md).context("writing battery.md")?;
    write_text(&a.out.join("battery.csv"), &csv).context("writing battery.csv")?;
    let fig = crate::figures::campaign::pareto(&v);
    crate::figures::plot::save(&fig, &a.out.join("figures"), "battery_pareto")?;
    if !a.quiet {
        print!("{md}");
        println!(
            "\n{} flights in {:.1} s; wrote {}/battery.md, battery.csv and figures/",
            rows.len(),
            t0.elapsed().as_secs_f64(),
            a.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
