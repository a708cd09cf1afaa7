//! `rotorlab run` and `rotorlab plot`.

use crate::BadInput;
use anyhow::{Context, Result};
use clap::Args;
use rotorlab::scenario::Scenario;
use rotorlab_experiment::report;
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
    /// Do not draw figures (by default PNG and SVG into OUT/figures).
    #[arg(long)]
    pub no_figures: bool,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
    /// Overwrite an output folder that holds another job's output (a run of a different
    /// scenario, another command's files): the one rule of every command (README, "Output folders").
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub alter: Alter,
    /// The log's file: timeseries.csv, or timeseries.arrow (Arrow IPC, for pandas'
    /// `read_feather` and polars' `read_ipc`; a build with `--features arrow`).
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
}

/// What `run` and `check` change in the scenario before flying it: a contender in place of its
/// controller, then `--set` key paths (the sweep's `set`). The run folder's scenario.toml is the
/// scenario so changed.
#[derive(Args, Default)]
pub struct Alter {
    /// A `[[contender]]` file (what `rotorlab tune` writes as best_contender.toml, or
    /// examples/tuned/contenders.toml) whose `--contender` to fly.
    #[arg(long, value_name = "FILE", requires = "contender")]
    pub contenders: Option<PathBuf>,
    /// Fly this contender in place of the scenario's controller: a label of --contenders FILE or
    /// a built-in (bsc, bsc_sat, fbsc, pid, se3, smc, stsmc, lqr, indi, nmpc); the scenario's name
    /// (and so its default output folder) gets `-LABEL` appended.
    #[arg(long, value_name = "LABEL")]
    pub contender: Option<String>,
    /// Set one scenario key by its path, after --contender (repeatable; the sweep's key paths):
    /// `--set vehicle.mass_kg=1.2 --set 'disturbance.wind[0].velocity_mps=[3.0, 0.0, 0.0]'`. A
    /// value is TOML; a bare word is a string.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl Alter {
    /// `sc` with the contender and the sets applied, validated; errors name the flag and the key.
    pub fn apply(&self, mut sc: Scenario) -> Result<Scenario> {
        use rotorlab_experiment::{contenders, montecarlo};
        if let Some(label) = &self.contender {
            let all = contenders::with_file(contenders::defaults(), self.contenders.as_deref())?;
            let c = contenders::find_or_list(&all, label, "--contender")
                .map_err(|e| BadInput(format!("--contender {label}: {}", e.message)))?;
            c.apply(&mut sc);
            sc.name = format!("{}-{label}", sc.name);
            sc.validate().map_err(|e| BadInput(format!("--contender {label}: {e}")))?;
        }
        if self.set.is_empty() {
            return Ok(sc);
        }
        let mut table = toml::Table::new();
        for s in &self.set {
            let (k, v) = montecarlo::path::parse_assignment(s).map_err(|m| BadInput(format!("--set {m}")))?;
            table.insert(k, v);
        }
        let (_, sc) = montecarlo::apply_set(&sc, &table).map_err(|e| {
            if table.contains_key(&e.key) {
                BadInput(format!("--set {}: {}", e.key, e.message))
            } else {
                BadInput(format!("--set: {e}"))
            }
        })?;
        Ok(sc)
    }
}

/// `rotorlab check`.
#[derive(Args)]
pub struct CheckArgs {
    /// The scenario (TOML).
    pub file: PathBuf,
    #[command(flatten)]
    pub alter: Alter,
}

/// `--format`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Csv,
    Arrow,
}

impl From<Format> for rotorlab_experiment::timeseries::LogFormat {
    fn from(f: Format) -> Self {
        match f {
            Format::Csv => Self::Csv,
            Format::Arrow => Self::Arrow,
        }
    }
}

/// `rotorlab plot RUN_DIR`: redraws a written run's figures.
pub fn plot(dir: &std::path::Path) -> Result<ExitCode> {
    let (sc, log) = rotorlab_experiment::read_run(dir)?;
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(dir)?;
    let tr = sc.build_trajectory().map_err(|e| BadInput(format!("{}: {e}", dir.join("scenario.toml").display())))?;
    let files = crate::figures::write_flight(
        dir,
        &sc.name,
        &log,
        &tr,
        sc.duration_s,
        &crate::figures::events(&sc.disturbance),
        &crate::figures::flight::waypoints(&sc),
    )?;
    println!("wrote {} files into {}/figures", files.len(), dir.display());
    Ok(ExitCode::SUCCESS)
}

/// Loads a scenario file, or the embedded default. Errors are bad input (exit 2).
pub fn load_scenario(path: Option<&PathBuf>) -> Result<Scenario> {
    match path {
        None => Ok(Scenario::paper_default()),
        Some(p) => {
            let src = rotorlab_experiment::fs::read_input(p).map_err(|e| BadInput(format!("scenario: {e}")))?;
            let mut sc = Scenario::from_toml_str(&src).map_err(|e| BadInput(format!("{}: {e}", p.display())))?;
            sc.resolve_paths(p.parent().unwrap_or(std::path::Path::new(".")));
            Ok(sc)
        }
    }
}

/// What to say of `sc` on its built trajectory before flying: the trajectory's warnings, the
/// feasibility report, and the note on a heading a backstepping controller does not assume.
struct Preflight {
    warnings: Vec<String>,
    feasibility: rotorlab::feasibility::Feasibility,
    note: Option<String>,
}

fn preflight(sc: &Scenario, tr: &rotorlab::trajectory::BuiltTrajectory) -> Preflight {
    let feasibility = rotorlab::feasibility::check(sc, tr);
    let note = sc
        .controller
        .heading_assumption()
        .filter(|_| feasibility.peaks.yaw_rad > 1e-9)
        .map(|n| format!("psi_d reaches {:.2} rad, and {n}", feasibility.peaks.yaw_rad));
    let mut warnings = tr.warnings.clone();
    warnings.extend(rotorlab::feasibility::sensing_warnings(sc));
    Preflight { warnings, feasibility, note }
}

/// Prints a preflight's warnings (stderr).
fn say(p: &Preflight) {
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
    if !p.feasibility.ok() {
        eprintln!("warning: the feasibility check (rotorlab check) finds:\n{}", p.feasibility);
    }
    if let Some(n) = &p.note {
        eprintln!("warning: {n}");
    }
}

/// `rotorlab check FILE`: validation, the trajectory's warnings, the feasibility report.
pub fn check(a: CheckArgs) -> Result<ExitCode> {
    let file = a.file.as_path();
    let sc = a.alter.apply(load_scenario(Some(&a.file))?)?;
    let tr = sc.build_trajectory().map_err(|e| BadInput(format!("{}: {e}", file.display())))?;
    let samples = (sc.duration_s / sc.control_period_s).round() as u64;
    println!(
        "{}: valid: {} on the {:?} plant, {} s at {} s ({samples} samples)",
        file.display(),
        sc.controller.label(),
        sc.plant.model,
        sc.duration_s,
        sc.control_period_s
    );
    let p = preflight(&sc, &tr);
    for w in &p.warnings {
        println!("warning: {w}");
    }
    println!("{}", p.feasibility);
    if let Some(n) = &p.note {
        println!("note: {n}");
    }
    Ok(if p.feasibility.ok() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

pub fn run(a: RunArgs) -> Result<ExitCode> {
    let format = rotorlab_experiment::timeseries::LogFormat::from(a.format);
    if !format.available() {
        return Err(BadInput(
            "--format arrow: this build of rotorlab has no Arrow writer; rebuild with `cargo build --release -p rotorlab-cli --features arrow` (about 50 s more), or use --format csv".into(),
        )
        .into());
    }
    let sc = a.alter.apply(load_scenario(a.scenario.as_ref())?)?;
    let out = a
        .out
        .clone()
        .or_else(|| sc.output.dir.as_ref().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("out").join(&sc.name));
    // Build the trajectory once (a CSV is read and fitted, waypoints solved).
    let tr = sc.build_trajectory().map_err(|e| BadInput(format!("{}: {e}", sc.name)))?;
    // The log's CSV rows are formatted on another core while the vehicle flies, as the log
    // keeps them, and written into the run folder's temporary (most of what a run's files cost:
    // 100,001 rows of 30 numbers by default).
    let folder_was_there = out.exists();
    let lock = rotorlab_experiment::fs::FolderLock::acquire(&out)?;
    // Two scenarios copied from one template keep its name: the second run would silently
    // replace the first.
    let claimed =
        crate::output::claim(&out, &crate::output::Job::new("run", "scenario", &sc.to_toml_string()), a.force, false);
    if let Err(e) = claimed {
        drop(lock);
        if !folder_was_there {
            let _ = std::fs::remove_dir(&out);
        }
        return Err(e);
    }
    let csv = match format {
        rotorlab_experiment::timeseries::LogFormat::Csv => Some(
            rotorlab_experiment::stream_csv(&out, sc.output.every)
                .map_err(|e| anyhow::Error::new(e).context(format!("writing results into `{}`", out.display())))?,
        ),
        _ => None,
    };
    let (r, wall, csv) = std::thread::scope(|scope| {
        // What the reference asks that the vehicle may not have: checked beside the flight (it
        // reads only the reference) and said as soon as it is known, before the flight's summary.
        scope.spawn(|| say(&preflight(&sc, &tr)));
        let t0 = Instant::now();
        let mut csv = csv;
        let r = match csv.as_mut() {
            Some(stream) => rotorlab::run::fly_on_tapped(&sc, &tr, &mut |log, s| stream.push(log, s)),
            None => rotorlab::run::fly_on(&sc, &tr),
        };
        (r, t0.elapsed(), csv)
    });
    let r = match r {
        Ok(r) => r,
        Err(e) => {
            // No temporary (dropped here) and no empty folder left by a flight that did not fly.
            drop(csv);
            drop(lock);
            if !folder_was_there {
                let _ = std::fs::remove_file(out.join(crate::output::MARKER));
                let _ = std::fs::remove_dir(&out);
            }
            return Err(BadInput(format!("{}: {e}", sc.name)).into());
        }
    };
    // Writing the log (the rest of its rows) and drawing the figures both only read the
    // flight: they run side by side on two cores.
    let t1 = Instant::now();
    let (written, figures) = std::thread::scope(|scope| {
        let (out, sc, r) = (&out, &sc, &r);
        let writer = scope.spawn(move || match csv {
            Some(stream) => rotorlab_experiment::write_run_streamed(out, sc, r, stream),
            None => rotorlab_experiment::write_run_as(out, sc, r, format),
        });
        let figures = draw(&a, out, sc, r, &tr);
        (writer.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)), figures)
    });
    if let Err(e) = written {
        // No figures beside a log that could not be written: they would not match the folder.
        if figures.as_ref().is_ok_and(|n| *n > 0) {
            let _ = std::fs::remove_dir_all(out.join("figures"));
            let _ = std::fs::remove_file(out.join("report.html"));
        }
        return Err(anyhow::Error::new(e).context(format!("writing results into `{}`", out.display())));
    }
    let figures = figures?;
    let fig_wall = t1.elapsed();
    if !a.quiet {
        println!(
            "{}: {} on {} plant, {} samples at {} s, {}",
            sc.name,
            r.flight.log.controller,
            r.flight.log.plant,
            r.flight.samples,
            sc.control_period_s,
            r.flight.outcome
        );
        println!("{}", report::metrics_table(&r.metrics));
        if let Some(o) = &r.optimizer {
            let t = o.solve_time;
            println!(
                "{} solves, {} unconverged ({} failed); iterations median {}, p99 {}, max {}; wall clock per solve median {:.1} us, p99 {:.1} us, max {:.1} us (this machine's; timing.json)",
                o.solves, o.unconverged, o.failed, o.iterations_median, o.iterations_p99, o.iterations_max,
                t.median_s * 1e6, t.p99_s * 1e6, t.max_s * 1e6
            );
        }
        println!(
            "flown in {:.3} s; wrote {}/{}, metrics.json, scenario.toml",
            wall.as_secs_f64(),
            out.display(),
            format.file_name()
        );
        if figures > 0 {
            println!(
                "drew {} figure files into {}/figures and report.html (while writing the log) in {:.2} s",
                figures - 1,
                out.display(),
                fig_wall.as_secs_f64()
            );
        }
    }
    Ok(if r.flight.outcome.diverged() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// report.html of one flight: its metrics and the interactive views (the same page as `paper`'s).
fn write_report(
    out: &std::path::Path,
    sc: &Scenario,
    r: &rotorlab::RunResult,
    tr: &rotorlab::trajectory::BuiltTrajectory,
) -> Result<()> {
    use crate::figures::{explore, report as html};
    let data = explore::RunData::from_log(&r.flight.log, sc.duration_s);
    let label = sc.controller.label();
    let group = explore::ExploreGroup {
        id: sc.name.clone(),
        title: format!("{}: {}", sc.name, sc.controller.label()),
        duration_s: sc.duration_s,
        settle_s: sc.metrics.settle_time_s,
        trajectory: tr,
        runs: vec![explore::ExploreRun { label: &label, data: &data, diverged_at_s: r.flight.outcome.diverged_at_s() }],
    };
    let md = format!(
        "# {}\n\n{} on the {} plant, {} s at {} s: {}.\n\n## Metrics\n\n{}",
        sc.name,
        sc.controller.label(),
        r.flight.log.plant,
        sc.duration_s,
        sc.control_period_s,
        r.flight.outcome,
        report::metrics_table(&r.metrics)
    );
    let stems: Vec<String> = crate::figures::flight::STEMS.iter().map(|s| s.to_string()).collect();
    let page = html::html(
        &sc.name,
        &md,
        ("Scenario as flown (the run folder's scenario.toml)", &sc.to_toml_string()),
        &[],
        Some(&explore::data_json(&[group])),
        &stems,
    )?;
    rotorlab_experiment::fs::write_text(&out.join("report.html"), &page).context("writing report.html")?;
    Ok(())
}

/// The figures and report.html of a flown run (the number of files), or, with --no-figures, the
/// removal of an earlier run's figures (0).
fn draw(
    a: &RunArgs,
    out: &std::path::Path,
    sc: &Scenario,
    r: &rotorlab::RunResult,
    tr: &rotorlab::trajectory::BuiltTrajectory,
) -> Result<usize> {
    if a.no_figures {
        // Figures of an earlier run beside this run's log would not be of this run.
        let old = out.join("figures");
        if old.is_dir() {
            std::fs::remove_dir_all(&old).with_context(|| format!("removing the stale `{}`", old.display()))?;
            if !a.quiet {
                eprintln!("removed {} (figures of an earlier run; --no-figures draws none)", old.display());
            }
        }
        return Ok(0);
    }
    let events = crate::figures::events(&sc.disturbance);
    let n = crate::figures::write_flight(
        out,
        &sc.name,
        &r.flight.log,
        tr,
        sc.duration_s,
        &events,
        &crate::figures::flight::waypoints(sc),
    )?
    .len();
    write_report(out, sc, r, tr)?;
    Ok(n + 1)
}
