//! The flight and its metrics: a 100 s helix at 1 ms (100,001 samples) on each plant, and
//! `metrics::compute` on its log. `cargo bench -p rotorlab`.

use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario, Scenario};

fn main() {
    divan::main();
}

fn scenario(plant: PlantKind) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.plant.model = plant;
    sc
}

#[divan::bench(args = [PlantKind::Paper, PlantKind::RigidBody], sample_count = 10)]
fn fly_bsc_helix_100s(plant: PlantKind) -> f64 {
    fly_scenario(&scenario(plant)).unwrap().metrics.iae_xyz()
}

#[divan::bench(sample_count = 20)]
fn metrics_compute_100001_samples(b: divan::Bencher) {
    let sc = scenario(PlantKind::RigidBody);
    let r = fly_scenario(&sc).unwrap();
    let cfg = rotorlab::run::metrics_config(&sc);
    b.bench(|| rotorlab::metrics::compute(&r.flight.log, &cfg));
}
