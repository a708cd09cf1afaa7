//! `rotorlab tune`: one contender tuned by CMA-ES on training flights, judged on test flights.

use crate::figures::plot::{self, Figure, Panel, Series, PALETTE};
use crate::BadInput;
use anyhow::Result;
use clap::Args;
use rotorlab_experiment::contenders;
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::report;
use rotorlab_experiment::tune::{self, TuneSpec};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args)]
pub struct TuneArgs {
    /// The tuning spec (TOML; docs/tuning.md).
    pub spec: PathBuf,
    /// Output folder: best.toml, best_contender.toml, history.csv, tune.md, checkpoint.json,
    /// figures/convergence.{png,svg} (default: out/tune-<contender>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue from the folder's checkpoint.json (exactly where it stopped).
    #[arg(long)]
    pub resume: bool,
    /// Start anew in an output folder that holds this tuning already, or overwrite one that
    /// holds another job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// More contenders the spec's `contender` may name ([[contender]] tables).
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Do not draw the convergence figure.
    #[arg(long)]
    pub no_figures: bool,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

pub fn run(a: TuneArgs) -> Result<ExitCode> {
    let text = rotorlab_experiment::fs::read_input(&a.spec).map_err(|e| BadInput(format!("tuning spec: {e}")))?;
    let dir = a.spec.parent().unwrap_or(Path::new("."));
    let all = contenders::with_file(contenders::defaults(), a.contenders.as_deref())?;
    let spec = TuneSpec::from_toml_str(&text, dir, &all).map_err(|e| BadInput(format!("{}: {e}", a.spec.display())))?;
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out").join(format!("tune-{}", spec.contender.label)));
    let fp = tune::run::fingerprint(&text, &spec);
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&out)?;
    let job = crate::output::Job::new(
        "tune",
        "spec",
        &format!("{fp}\n{}", crate::output::file_identity(a.contenders.as_deref())),
    );
    crate::output::claim(&out, &job.resumable(), a.force, a.resume)?;
    let t0 = std::time::Instant::now();
    let quiet = a.quiet;
    let progress = move |g: &tune::GenerationReport| {
        if !quiet {
            eprintln!(
                "restart {} generation {:>3}: {:>6} evaluations, best {:.6e}, generation median {:.6e}, sigma {:.3e}",
                g.restart, g.generation, g.evaluations, g.best_so_far, g.generation_median, g.sigma
            );
        }
    };
    if a.resume && !a.quiet {
        // Say where the tuning restarts (the checkpoint's own validation follows in `tune`).
        let ck = std::fs::read_to_string(out.join("checkpoint.json")).ok();
        let done = ck.as_deref().and_then(|t| serde_json::from_str::<serde_json::Value>(t).ok()).and_then(|v| {
            let s = &v["state"];
            Some((s["evaluations"].as_u64()?, s["restart"].as_u64()?, s["generation"].as_u64()?, s["best_f"].as_f64()?))
        });
        match done {
            Some((e, r, g, best)) => eprintln!(
                "resuming from {}: {e} evaluations done, restart {r} generation {g}, best cost {best:.6e}",
                out.join("checkpoint.json").display()
            ),
            None => eprintln!("no checkpoint in {}: starting anew", out.display()),
        }
    }
    let go = || tune::tune(&spec, &fp, &out, a.resume, &progress);
    let r = crate::with_threads(a.threads, go)??;
    let wall = t0.elapsed().as_secs_f64();
    write_text(&out.join("history.csv"), &report::tune_history_csv(&spec, &r.history))?;
    write_text(&out.join("best.toml"), &r.best_scenario.to_toml_string())?;
    let label = format!("{}-tuned", spec.contender.label);
    write_text(&out.join("best_contender.toml"), &report::tuned_contender_toml(&label, &r.best_scenario.controller))?;
    let md = report::tune_md(&spec, &r);
    for (name, bound, which) in r.at_bounds(&spec) {
        eprintln!("warning: `{name}` ended at its {which} ({bound}): widen its range in {}", a.spec.display());
    }
    let invalid = r.invalid_evaluations();
    if invalid > 0 {
        eprintln!(
            "warning: {invalid} of {} evaluations made a training scenario invalid and were not flown: parametrise the constraint (docs/tuning.md)",
            r.history.len()
        );
    }
    write_text(&out.join("tune.md"), &md)?;
    if !a.no_figures {
        let costs: Vec<(f64, f64)> = r.history.iter().map(|e| (e.index as f64, e.cost.max(1e-300).log10())).collect();
        let mut best = f64::INFINITY;
        let best_so_far: Vec<(f64, f64)> = r
            .history
            .iter()
            .map(|e| {
                best = best.min(e.cost);
                (e.index as f64, best.max(1e-300).log10())
            })
            .collect();
        let mut fig = Figure::new(
            format!("tuning {}: cost of every evaluation and the best so far", spec.contender.label),
            1,
            vec![Panel::lines(
                "convergence",
                "evaluation",
                "log10 cost",
                vec![Series::new("evaluation", PALETTE[1], costs), Series::new("best so far", PALETTE[0], best_so_far)],
            )],
        );
        fig.width = 900;
        plot::save(&fig, &out.join("figures"), "convergence")?;
    }
    if !a.quiet {
        println!("{md}");
        println!("tuned in {wall:.1} s; wrote {}/best.toml, best_contender.toml, history.csv, tune.md", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
