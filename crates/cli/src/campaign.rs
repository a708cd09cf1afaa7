//! `rotorlab robustness`, `rotorlab sweep` and `rotorlab merge`.

use crate::BadInput;
use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::montecarlo as sweep;
use rotorlab_experiment::{contenders, report, robustness};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args)]
pub struct RobustnessArgs {
    /// Output folder for robustness.md and robustness.csv.
    #[arg(long, default_value = "out/robustness")]
    pub out: PathBuf,
    /// Flight duration, s (events start at 30 s).
    #[arg(long, default_value_t = 60.0)]
    pub duration: f64,
    /// More contenders beside BSC, BSC-sat and FBSC ([[contender]] tables: `label` and a
    /// controller's keys; a built-in label, e.g. pid or se3 alone, names a built-in).
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
    /// Overwrite an output folder that holds another job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
}

pub fn robustness(a: RobustnessArgs) -> Result<ExitCode> {
    if !(a.duration.is_finite() && a.duration > robustness::EVENT_S) {
        return Err(BadInput(format!(
            "--duration {}: must exceed the event time {} s",
            a.duration,
            robustness::EVENT_S
        ))
        .into());
    }
    crate::check_duration(a.duration, 0.001)?;
    let t0 = std::time::Instant::now();
    let contenders = contenders::with_file(contenders::paper_three(), a.contenders.as_deref())?;
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let identity = format!("{}\n{}", a.duration, crate::output::file_identity(a.contenders.as_deref()));
    crate::output::claim(&a.out, &crate::output::Job::new("robustness", "arguments", &identity), a.force, false)?;
    let total = robustness::cases().len() * contenders.len();
    let progress = crate::progress::Progress::new("robustness", total as u64, a.quiet);
    let (cases, res) = robustness::run_all(a.duration, &contenders, |r| {
        progress.inc(&format!("case {} {} {}", r.case, r.controller, r.outcome));
    })?;
    progress.finish();
    let (md, csv) = report::robustness_md_csv(&cases, &res, &contenders, a.duration);
    write_text(&a.out.join("robustness.md"), &md).context("writing robustness.md")?;
    write_text(&a.out.join("robustness.csv"), &csv).context("writing robustness.csv")?;
    let labels: Vec<String> = contenders.iter().map(|c| c.label.clone()).collect();
    let fig = crate::figures::campaign::robustness(&cases, &res, &labels);
    crate::figures::plot::save(&fig, &a.out.join("figures"), "robustness")?;
    if !a.quiet {
        print!("{md}");
        println!(
            "\n{} flights in {:.1} s; wrote {}/robustness.md and robustness.csv",
            res.len(),
            t0.elapsed().as_secs_f64(),
            a.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args)]
pub struct SweepArgs {
    /// The sweep specification (TOML; see docs/robustness.md).
    pub spec: PathBuf,
    /// Output folder: sweep.csv (streamed), summary.md, summary.csv.
    #[arg(long, default_value = "out/sweep")]
    pub out: PathBuf,
    /// Run the K-th of N disjoint slices of the flights (for a Slurm array or an indexed job).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Continue an interrupted sweep in the same folder (refused if its rows come from another spec).
    #[arg(long)]
    pub resume: bool,
    /// Replace a sweep the output folder already holds, or overwrite a folder that holds another
    /// job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
    /// More contenders the spec's `controllers` may name ([[contender]] tables).
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Worker threads (default: all cores). The results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = || BadInput(format!("--shard {s}: write K/N with 1 <= K <= N, e.g. 2/8"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k == 0 || k > n {
        return Err(bad().into());
    }
    Ok((k, n))
}

fn write_summary(out: &Path, csv_text: &str, base_label: Option<String>) -> Result<()> {
    let mut summaries = sweep::summarize(csv_text)?;
    // "base" is the base scenario's own controller: named by its label.
    if let Some(label) = base_label {
        for s in summaries.iter_mut().filter(|s| s.controller == sweep::BASE) {
            s.controller = label.clone();
        }
    }
    let (md, csv) = report::sweep_summary_md_csv(&summaries);
    if summaries.iter().any(|s| s.flew + s.diverged > 0) {
        let fig = crate::figures::campaign::sweep(&summaries);
        crate::figures::plot::save(&fig, &out.join("figures"), "sweep")?;
    }
    let md = format!("# Sweep summary\n\nPer controller over the flights that flew: mean / median / p95 of each metric; failure rate = diverged / (flew + diverged) with its Wilson 95 % interval; invalid = sampled values the scenario rejects.\n\n{md}");
    write_text(&out.join("summary.md"), &md).context("writing summary.md")?;
    write_text(&out.join("summary.csv"), &csv).context("writing summary.csv")?;
    Ok(())
}

pub fn sweep_cmd(a: SweepArgs) -> Result<ExitCode> {
    let text = rotorlab_experiment::fs::read_input(&a.spec).map_err(|e| BadInput(format!("sweep spec: {e}")))?;
    let dir = a.spec.parent().unwrap_or(Path::new("."));
    let spec = sweep::SweepSpec::with_contenders(
        &text,
        dir,
        contenders::with_file(contenders::defaults(), a.contenders.as_deref())?,
    )
    .map_err(|e| BadInput(format!("{}: {e}", a.spec.display())))?;
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    let range = sweep::shard_range(spec.flights, shard);
    // One writer a folder: a second sweep, or a --resume of this one, is refused while it runs.
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let identity = format!("{text}\n{:?}\n{}", shard, crate::output::file_identity(a.contenders.as_deref()));
    crate::output::claim(&a.out, &crate::output::Job::new("sweep", "spec", &identity).resumable(), a.force, a.resume)?;
    let bar = crate::progress::Progress::new("sweep", range.len() as u64, a.quiet);
    let opts = sweep::SweepOptions { shard, resume: a.resume, force: a.force, ..Default::default() };
    let t0 = std::time::Instant::now();
    let first = std::sync::Once::new();
    let resume = a.resume;
    let go = || {
        sweep::run_sweep(&spec, &a.out, &opts, &|d, total| {
            first.call_once(|| {
                if resume {
                    bar.say(&format!(
                        "resuming: {d} of {total} flights already in sweep.csv; restarting at flight {}",
                        range.start + d
                    ));
                }
            });
            bar.set(d as u64, "");
        })
    };
    let flown = crate::with_threads(a.threads, go)??;
    bar.finish();
    let csv_text = std::fs::read_to_string(a.out.join("sweep.csv")).context("reading sweep.csv")?;
    write_summary(&a.out, &csv_text, spec.base_label())?;
    write_text(&a.out.join("spec.toml"), &text)?;
    if !a.quiet {
        let md = std::fs::read_to_string(a.out.join("summary.md")).unwrap_or_default();
        println!("{md}");
        println!(
            "{flown} flights x {} controllers in {:.1} s (flights {}..{}); wrote {}/sweep.csv, summary.md, summary.csv",
            spec.controllers.len(),
            t0.elapsed().as_secs_f64(),
            range.start,
            range.end,
            a.out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(Args)]
pub struct MergeArgs {
    /// The shards' sweep.csv files.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder for the merged sweep.csv and its summary.
    #[arg(long, default_value = "out/sweep-merged")]
    pub out: PathBuf,
    /// Overwrite an output folder that holds another job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
}

pub fn merge_cmd(a: MergeArgs) -> Result<ExitCode> {
    let (merged, meta) = sweep::merge::merged(&a.inputs)?;
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let inputs: Vec<String> = a.inputs.iter().map(|p| p.display().to_string()).collect();
    crate::output::claim(&a.out, &crate::output::Job::new("merge", "shards", &inputs.join("\n")), a.force, false)?;
    rotorlab_experiment::fs::write_text_durable(
        &a.out.join("sweep.json"),
        &serde_json::to_string_pretty(&meta).unwrap_or_default(),
    )?;
    write_text(&a.out.join("sweep.csv"), &merged).context("writing sweep.csv")?;
    write_summary(&a.out, &merged, None)?;
    println!("merged {} files into {}/sweep.csv, summary.md, summary.csv", a.inputs.len(), a.out.display());
    Ok(ExitCode::SUCCESS)
}
