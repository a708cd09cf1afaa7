//! `rotorlab ablate`: a battery flown with one plant feature changed at a time; which features
//! flip each finding (ablation.md).

use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::battery::Battery;
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::{ablation, contenders, report, tuned};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct AblateArgs {
    /// The battery: `train` (the paper's conditions, the default), `test` or a battery file.
    #[arg(default_value = "train")]
    pub battery: String,
    /// Output folder for ablation.md.
    #[arg(long, default_value = "out/ablate")]
    pub out: PathBuf,
    /// More contenders ([[contender]] tables; a built-in's label replaces it).
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Add the committed tuned contenders (examples/tuned/contenders.toml).
    #[arg(long)]
    pub tuned: bool,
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

pub fn run(a: AblateArgs) -> Result<ExitCode> {
    let b = Battery::load(&a.battery).with_context(|| format!("reading the battery `{}`", a.battery))?;
    let mut cs = contenders::defaults();
    if a.tuned {
        cs.extend(tuned::contenders()?);
    }
    let cs = contenders::with_file(cs, a.contenders.as_deref())?;
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let identity = format!(
        "{}\n{}\n{}\n{}",
        a.battery,
        crate::output::file_identity(Some(std::path::Path::new(&a.battery))),
        crate::output::file_identity(a.contenders.as_deref()),
        a.tuned
    );
    crate::output::claim(&a.out, &crate::output::Job::new("ablate", "arguments", &identity), a.force, false)?;
    let t0 = std::time::Instant::now();
    let progress = crate::progress::Progress::new("ablate", ablation::flight_count(&b, &cs) as u64, a.quiet);
    let res = crate::with_threads(a.threads, || ablation::run(&b, &cs, |label| progress.inc(label)))??;
    progress.finish();
    let md = report::ablation_md(&res);
    write_text(&a.out.join("ablation.md"), &md).context("writing ablation.md")?;
    if !a.quiet {
        print!("{md}");
        println!(
            "\n{} flights in {:.1} s; wrote {}/ablation.md",
            ablation::flight_count(&b, &cs),
            t0.elapsed().as_secs_f64(),
            a.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
