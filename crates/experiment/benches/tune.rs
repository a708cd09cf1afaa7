//! A tuning run with a stated budget: the PID of examples/tune_pid_step.toml (one 12 s training
//! flight on the rigid body at 1 ms per evaluation), 60 evaluations. `cargo bench -p
//! rotorlab-experiment`.

use rotorlab_experiment::contenders;
use rotorlab_experiment::tune::{self, TuneSpec};
use std::path::Path;

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 5)]
fn tune_pid_step_60_evaluations(b: divan::Bencher) {
    let ex = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(ex.join("tune_pid_step.toml")).unwrap().replace("budget = 120", "budget = 60");
    let spec = TuneSpec::from_toml_str(&text, &ex, &contenders::defaults()).unwrap();
    let fp = tune::run::fingerprint(&text, &spec);
    let dir = std::env::temp_dir().join(format!("rotorlab-bench-tune-{}", std::process::id()));
    b.bench(|| tune::tune(&spec, &fp, &dir, false, &|_| {}).unwrap().train_cost_best);
}
