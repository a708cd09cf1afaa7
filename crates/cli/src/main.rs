//! The `rotorlab` binary: flags, progress, figures and printing. No physics and no experiment
//! design lives here: flights come from `rotorlab`, campaigns and their tables from
//! `rotorlab-experiment`.

mod ablate;
mod battery;
mod campaign;
mod compare;
mod figures;
mod fuzzy;
mod output;
mod paper;
mod progress;
mod run;
mod sweep;
mod tune;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// rotorlab: design, fly and compare robust flight controllers for quadrotors.
///
/// Exit codes: 0 flown; 1 a flight diverged (its partial log is still written); 2 bad input (a
/// scenario, a spec, a fuzzy file, a flag: the message names the key and the fix); 3 a file
/// could not be read or written (the message names it).
#[derive(Parser)]
#[command(name = "rotorlab", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the paper: the 48-run experiment matrix, summary.csv, summary.md with the
    /// analogue of Tables 4 and 5, every run's metrics and the verdicts on the paper's claims.
    Paper(paper::PaperArgs),
    /// Fly one scenario: print its metrics table, write timeseries.csv, metrics.json and
    /// scenario.toml into the output folder.
    Run(run::RunArgs),
    /// Print the embedded default scenario (the paper's helix under BSC) as TOML, to start your own.
    Scenario {
        #[arg(long, value_name = "NAME", help = examples_help())]
        example: Option<String>,
    },
    /// Validate a scenario file without flying it and say whether the vehicle can follow its
    /// reference (thrust, tilt, rotor speeds, yaw authority from the reference's flatness; the
    /// start's gap): exit 0 feasible, 1 not feasible, 2 invalid (the error with its key and line).
    Check(run::CheckArgs),
    /// Every contender on a benchmark battery (docs/battery.md): per-condition and aggregated
    /// metrics with 95 % intervals, the Pareto front and rankings under several weightings.
    Battery(battery::BatteryArgs),
    /// A battery flown with one plant feature changed at a time (rotor inertia, motor lag, speed
    /// limits, drag, frame, sensing delay, design model): which features flip each finding.
    Ablate(ablate::AblateArgs),
    /// The paper's helix on the rigid body under each unmodelled factor alone (wind, turbulence,
    /// gust, payload, rotor loss, mismatch, sensing, actuation): robustness.md and .csv.
    Robustness(campaign::RobustnessArgs),
    /// Monte Carlo: distributions over scenario fields, N flights on all cores, streamed to CSV,
    /// resumable and shardable; summary per controller.
    Sweep(campaign::SweepArgs),
    /// Tune one contender with CMA-ES (IPOP restarts) on training flights, judge it on test
    /// flights: best.toml, history.csv, tune.md; resumable.
    Tune(tune::TuneArgs),
    /// Join the sweep.csv of several shards into one sweep and its summary.
    Merge(campaign::MergeArgs),
    /// Redraw the figures of a written run folder (timeseries.csv, scenario.toml) into RUN_DIR/figures.
    Plot {
        /// A folder written by `rotorlab run` or one run of `rotorlab paper`.
        run_dir: std::path::PathBuf,
    },
    /// Overlay any written runs (two or more run folders): comparison figures, compare.md, and a
    /// report.html with the interactive views; the reference from the first run's trajectory.
    Compare(compare::CompareArgs),
    /// The Phi / tau_d sweep behind FBSC's defaults (disturbed helix, design model, 1 ms and 10 ms).
    FbscSweep(sweep::SweepArgs),
    /// Fuzzy systems: evaluate, convert between .fis/.fll/.fcl, describe, plot.
    #[command(subcommand)]
    Fuzzy(fuzzy::FuzzyCommand),
}

/// A user error (bad file, bad flag): exit 2.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for BadInput {}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let result = match cli.command {
        Command::Run(a) => run::run(a),
        Command::Paper(a) => paper::run(a),
        Command::Plot { run_dir } => run::plot(&run_dir),
        Command::Compare(a) => compare::run(a),
        Command::Battery(a) => battery::run(a),
        Command::Ablate(a) => ablate::run(a),
        Command::Robustness(a) => campaign::robustness(a),
        Command::Sweep(a) => campaign::sweep_cmd(a),
        Command::Merge(a) => campaign::merge_cmd(a),
        Command::Tune(a) => tune::run(a),
        Command::Fuzzy(f) => fuzzy::run(f),
        Command::FbscSweep(a) => sweep::run(a),
        Command::Scenario { example } => example_text(example.as_deref()).map(|t| {
            print!("{t}");
            ExitCode::SUCCESS
        }),
        Command::Check(a) => run::check(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The commented templates `rotorlab scenario --example NAME` prints (the examples/ files).
const EXAMPLES: [(&str, &str); 13] = [
    ("paper-helix-bsc", rotorlab::scenario::PAPER_HELIX_TOML),
    ("paper-helix-fbsc", include_str!("../../../examples/paper_helix_fbsc.toml")),
    ("paper-circle-bsc", include_str!("../../../examples/paper_circle_bsc.toml")),
    ("rigid-wind-rotor-loss", include_str!("../../../examples/rigid_helix_wind_rotor_loss.toml")),
    ("rigid-figure-eight-se3", include_str!("../../../examples/rigid_figure_eight_se3.toml")),
    ("crazyflie-waypoints", include_str!("../../../examples/vehicles/crazyflie_waypoints.toml")),
    ("hummingbird-waypoints", include_str!("../../../examples/vehicles/hummingbird_waypoints.toml")),
    ("agilicious-waypoints", include_str!("../../../examples/vehicles/agilicious_waypoints.toml")),
    ("paper-physical-waypoints", include_str!("../../../examples/vehicles/paper_physical_waypoints.toml")),
    ("lissajous-crazyflie", include_str!("../../../examples/missions/lissajous_crazyflie.toml")),
    ("sweep", include_str!("../../../examples/sweep_rigid_helix.toml")),
    ("tune-pid-step", include_str!("../../../examples/tune_pid_step.toml")),
    ("contenders", include_str!("../../../examples/contenders.toml")),
];

/// `scenario --example`'s help: every name of `EXAMPLES`, so that it cannot drift from them.
fn examples_help() -> String {
    let names: Vec<&str> = EXAMPLES.iter().map(|(n, _)| *n).collect();
    format!("A commented template: {} (the first is the default)", names.join(", "))
}

fn example_text(name: Option<&str>) -> anyhow::Result<&'static str> {
    let name = name.unwrap_or("paper-helix-bsc");
    EXAMPLES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| {
        let names: Vec<&str> = EXAMPLES.iter().map(|(n, _)| *n).collect();
        BadInput(format!("--example {name}: expected one of {}", names.join(", "))).into()
    })
}

/// Checks a campaign's `--duration` against the flight-size limit at its finest control period.
pub fn check_duration(duration_s: f64, finest_period_s: f64) -> Result<(), BadInput> {
    let max = rotorlab::scenario::MAX_SAMPLES as f64 * finest_period_s;
    if !(duration_s.is_finite() && duration_s <= max) {
        return Err(BadInput(format!(
            "--duration {duration_s}: at most {max} s (the {} samples a flight may log at {finest_period_s} s)",
            rotorlab::scenario::MAX_SAMPLES
        )));
    }
    Ok(())
}

/// Runs `go` on `threads` worker threads (all cores when absent); results do not depend on it.
pub fn with_threads<T: Send>(threads: Option<usize>, go: impl FnOnce() -> T + Send) -> anyhow::Result<T> {
    use anyhow::Context;
    Ok(match threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(
                rotorlab_experiment::flights::check_threads(n).map_err(|m| BadInput(format!("--threads {m}")))?,
            )
            .build()
            .context("building the thread pool")?
            .install(go),
        None => go(),
    })
}

/// The exit code of an error: 2 where the user's input is at fault, 3 for a file system failure.
fn exit_code(e: &anyhow::Error) -> u8 {
    let input = e.chain().any(|c| {
        c.downcast_ref::<BadInput>().is_some()
            || c.downcast_ref::<rotorlab_experiment::RunError>().is_some_and(|r| r.is_input())
            || c.downcast_ref::<rotorlab::FieldError>().is_some()
            || c.downcast_ref::<rotorlab::ScenarioError>().is_some()
    });
    if input {
        2
    } else {
        3
    }
}
