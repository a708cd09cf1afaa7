//! Whole campaigns (seconds each; `cargo bench -p rotorlab-experiment --bench campaign`):
//!
//! - `paper_matrix_100s_no_figures`: the 48 cells of the paper matrix at 100 s on all cores with
//!   thinned logs, as `rotorlab paper --no-figures` flies them (the beyond-the-paper and tuned
//!   flights and the writing excluded), side by side in lanes where they share a path
//!   (`flights::fly_each`); `..._one_by_one`: the same cells each flown alone on all cores (what
//!   `run_cases` did before the eighth pass of issue 12).
//! - `paper_matrix_and_beyond_100s_no_figures`: those 48 cells and the 28 beyond-the-paper
//!   rigid-body flights together (`beyond::run_with_matrix`: 64 distinct flights), thinned logs,
//!   nothing written.
//! - `sweep_1000_flights_30s`: 1,000 flights of 30 s at 1 ms on the rigid body, BSC, the
//!   vehicle's mass sampled (normal, 0.8 kg, sd 0.04), metrics only, on 1 and on 2 threads (a
//!   rayon pool of that size): one flight at a time (`fly_row`); `..._in_lanes`: four at a time
//!   side by side (`fly_rows`, what `rotorlab sweep` does), without its CSV.
//! - `cost_per_simulated_second`: one 10 s flight of the paper helix, design model, BSC, log off,
//!   at control rates 100 Hz to 2 kHz (the RK4 step is the control period up to 1 ms, 1 ms above);
//!   divide the median by 10 s.
//! - `flights_of_10s`: N = 1 to 10,000 such flights at 1 kHz on the 2 cores (rayon): the cost per
//!   flight as N grows (fixed costs per flight: building the scenario, trajectory, plant,
//!   controller and the metrics' buffers; the FFT plans are per thread).

use rayon::prelude::*;
use rotorlab::{fly_scenario_logging, Logging, Scenario};
use rotorlab_experiment::montecarlo::{fly_row, fly_rows, SweepSpec};
use rotorlab_experiment::paper::{self, PaperSettings};

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 3)]
fn paper_matrix_100s_no_figures() -> usize {
    let s = PaperSettings { thin_logs: true, ..PaperSettings::default() };
    paper::run_cases(&paper::matrix(), &s, |_, _| Ok(())).unwrap().len()
}

#[divan::bench(sample_count = 3)]
fn paper_matrix_100s_no_figures_one_by_one() -> usize {
    let s = PaperSettings { thin_logs: true, ..PaperSettings::default() };
    let scs: Vec<Scenario> = paper::matrix().iter().map(|c| c.scenario(&s)).collect();
    scs.par_iter().map(|sc| rotorlab::fly_scenario(sc).unwrap().flight.samples).count()
}

#[divan::bench(sample_count = 3)]
fn paper_matrix_and_beyond_100s_no_figures() -> usize {
    let s = PaperSettings { thin_logs: true, ..PaperSettings::default() };
    let contenders = rotorlab_experiment::contenders::defaults();
    let (cases, rows) = rotorlab_experiment::beyond::run_with_matrix(
        &paper::matrix(),
        &contenders,
        &s,
        |_, _| Ok(()),
        |_, _, _, _| Ok(()),
    )
    .unwrap();
    cases.len() + rows.len()
}

const SPEC: &str = r#"
flights = 1000
seed = 2026
controllers = ["bsc"]
[set]
"plant.model" = "rigid_body"
duration_s = 30.0
[[vary]]
field = "vehicle.mass_kg"
dist = "normal"
mean = 0.8
std = 0.04
"#;

/// Each flight on its own (`fly_row`), as the sweep flew before lanes.
#[divan::bench(args = [1, 2], sample_count = 3)]
fn sweep_1000_flights_30s(threads: usize) -> usize {
    let spec = SweepSpec::from_toml_str(SPEC, std::path::Path::new(".")).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| (0..1000).into_par_iter().map(|k| fly_row(&spec, k, "bsc")).filter(|r| r.flight > 0).count())
}

/// The same 1,000 flights four at a time side by side in lanes (`fly_rows`, what `rotorlab
/// sweep` does now): the same rows, bit for bit.
#[divan::bench(args = [1, 2], sample_count = 3)]
fn sweep_1000_flights_30s_in_lanes(threads: usize) -> usize {
    let spec = SweepSpec::from_toml_str(SPEC, std::path::Path::new(".")).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let lanes = rotorlab::sim::LANES;
    pool.install(|| {
        (0..1000 / lanes)
            .into_par_iter()
            .flat_map_iter(|g| fly_rows(&spec, g * lanes..(g + 1) * lanes, "bsc"))
            .filter(|r| r.flight > 0)
            .count()
    })
}

fn ten_seconds(rate_hz: f64) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.duration_s = 10.0;
    sc.metrics.settle_time_s = 5.0;
    sc.control_period_s = 1.0 / rate_hz;
    sc.solver = rotorlab::ode::SolverConfig::Rk4 { step_s: sc.control_period_s.min(1e-3) };
    sc
}

#[divan::bench(args = [100.0, 250.0, 500.0, 1000.0, 2000.0], sample_count = 10)]
fn cost_per_simulated_second(rate_hz: f64) -> f64 {
    fly_scenario_logging(&ten_seconds(rate_hz), Logging::Off).unwrap().metrics.iae_xyz()
}

#[divan::bench(args = [1, 10, 100, 1000, 10000], sample_count = 3)]
fn flights_of_10s(n: usize) -> f64 {
    let sc = ten_seconds(1000.0);
    (0..n)
        .into_par_iter()
        .map(|k| {
            let mut s = sc.clone();
            s.vehicle.mass_kg = 0.8 + 1e-6 * k as f64;
            fly_scenario_logging(&s, Logging::Off).unwrap().metrics.iae_xyz()
        })
        .sum()
}
