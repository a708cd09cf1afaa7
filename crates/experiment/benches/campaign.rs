//! Whole campaigns (seconds each; `cargo bench -p rotorlab-experiment --bench campaign`):
//!
//! - `paper_matrix_100s_no_figures`: the 48 cells of the paper matrix at 100 s on all cores with
//!   thinned logs, as `rotorlab paper --no-figures` flies them (the beyond-the-paper and tuned
//!   flights and the writing excluded).
//! - `sweep_1000_flights_30s`: 1,000 flights of 30 s at 1 ms on the rigid body, BSC, the
//!   vehicle's mass sampled (normal, 0.8 kg, sd 0.04), metrics only, on 1 and on 2 threads (a
//!   rayon pool of that size): what `rotorlab sweep` does per flight, without its CSV.

use rayon::prelude::*;
use rotorlab_experiment::montecarlo::{fly_row, SweepSpec};
use rotorlab_experiment::paper::{self, PaperSettings};

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 3)]
fn paper_matrix_100s_no_figures() -> usize {
    let s = PaperSettings { thin_logs: true, ..PaperSettings::default() };
    paper::run_cases(&paper::matrix(), &s, |_, _| Ok(())).unwrap().len()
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

#[divan::bench(args = [1, 2], sample_count = 3)]
fn sweep_1000_flights_30s(threads: usize) -> usize {
    let spec = SweepSpec::from_toml_str(SPEC, std::path::Path::new(".")).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| (0..1000).into_par_iter().map(|k| fly_row(&spec, k, "bsc")).filter(|r| r.flight > 0).count())
}
