//! Writing a 100 s flight at 1 ms (100,001 samples, rigid body with rotors) as timeseries.csv, into
//! memory. `cargo bench -p rotorlab-experiment --bench write`.

use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario, Scenario};

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 10)]
fn timeseries_csv_100001_samples(b: divan::Bencher) {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    let r = fly_scenario(&sc).unwrap();
    let mut buf = Vec::with_capacity(64 << 20);
    b.bench_local(|| {
        buf.clear();
        rotorlab_experiment::timeseries::write_csv(&r.flight.log, &mut buf, 1).unwrap();
        buf.len()
    });
}

#[cfg(feature = "arrow")]
#[divan::bench(sample_count = 10)]
fn timeseries_arrow_100001_samples(b: divan::Bencher) {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    let r = fly_scenario(&sc).unwrap();
    let mut buf = Vec::with_capacity(64 << 20);
    b.bench_local(|| {
        buf.clear();
        rotorlab_experiment::timeseries::write_arrow(&r.flight.log, &mut buf, 1).unwrap();
        buf.len()
    });
}
