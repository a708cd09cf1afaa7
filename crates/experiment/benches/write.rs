//! Writing a 100 s flight at 1 ms (100,001 samples, rigid body with rotors) as timeseries.csv and
//! (with `--features arrow`) as timeseries.arrow, into memory.
//! `cargo bench -p rotorlab-experiment --bench write [--features arrow]`.

use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario, RunResult, Scenario};

fn main() {
    divan::main();
}

fn flown() -> RunResult {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    fly_scenario(&sc).unwrap()
}

/// Times `write` into one reused 64 MiB buffer.
fn into_memory(b: divan::Bencher, write: fn(&rotorlab::sim::FlightLog, &mut Vec<u8>) -> std::io::Result<()>) {
    let r = flown();
    let mut buf = Vec::with_capacity(64 << 20);
    b.bench_local(|| {
        buf.clear();
        write(&r.flight.log, &mut buf).unwrap();
        buf.len()
    });
}

#[divan::bench(sample_count = 10)]
fn timeseries_csv_100001_samples(b: divan::Bencher) {
    into_memory(b, |log, buf| rotorlab_experiment::timeseries::write_csv(log, buf, 1));
}

#[cfg(feature = "arrow")]
#[divan::bench(sample_count = 10)]
fn timeseries_arrow_100001_samples(b: divan::Bencher) {
    into_memory(b, |log, buf| rotorlab_experiment::timeseries::write_arrow(log, buf, 1));
}
