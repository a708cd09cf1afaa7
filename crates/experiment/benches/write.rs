//! Writing a 100 s flight at 1 ms (100,001 samples; the rigid body with rotors, 38 columns, and
//! for the CSV the default run's design model too, 30 columns) as timeseries.csv and (with
//! `--features arrow`) as timeseries.arrow, into memory.
//! `cargo bench -p rotorlab-experiment --bench write [--features arrow]`.

use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario, RunResult, Scenario};

fn main() {
    divan::main();
}

fn flown(model: PlantKind) -> RunResult {
    let mut sc = Scenario::paper_default();
    sc.plant.model = model;
    fly_scenario(&sc).unwrap()
}

/// Times `write` into one reused 64 MiB buffer.
fn into_memory(
    b: divan::Bencher,
    model: PlantKind,
    write: fn(&rotorlab::sim::FlightLog, &mut Vec<u8>) -> std::io::Result<()>,
) {
    let r = flown(model);
    let mut buf = Vec::with_capacity(64 << 20);
    b.bench_local(|| {
        buf.clear();
        write(&r.flight.log, &mut buf).unwrap();
        buf.len()
    });
}

#[divan::bench(sample_count = 10)]
fn timeseries_csv_100001_samples(b: divan::Bencher) {
    into_memory(b, PlantKind::RigidBody, |log, buf| rotorlab_experiment::timeseries::write_csv(log, buf, 1));
}

/// The default run's log (design model, 30 columns, 49 MB of text).
#[divan::bench(sample_count = 10)]
fn timeseries_csv_100001_samples_design_model(b: divan::Bencher) {
    into_memory(b, PlantKind::Paper, |log, buf| rotorlab_experiment::timeseries::write_csv(log, buf, 1));
}

#[cfg(feature = "arrow")]
#[divan::bench(sample_count = 10)]
fn timeseries_arrow_100001_samples(b: divan::Bencher) {
    into_memory(b, PlantKind::RigidBody, |log, buf| rotorlab_experiment::timeseries::write_arrow(log, buf, 1));
}

/// The default run's flight (the paper helix, design model, BSC, 100 s at 1 ms) and its CSV, as
/// `rotorlab run` makes them: flown and then formatted (`fly_on` + `write_csv`, the CSV on two
/// threads), or formatted while it flies (`fly_on_tapped` + `CsvStream`: one thread beside the
/// flight, two after it). The same bytes; the difference is what the second core does while the
/// vehicle flies.
#[divan::bench(args = ["flown_then_written", "written_while_flying"], sample_count = 10)]
fn flight_and_csv_100s(b: divan::Bencher, how: &str) {
    let sc = Scenario::paper_default();
    let tr = sc.build_trajectory().unwrap();
    let mut buf = Vec::with_capacity(64 << 20);
    b.bench_local(|| {
        buf.clear();
        match how {
            "flown_then_written" => {
                let r = rotorlab::run::fly_on(&sc, &tr).unwrap();
                rotorlab_experiment::timeseries::write_csv(&r.flight.log, &mut buf, 1).unwrap();
            }
            _ => {
                let mut stream = rotorlab_experiment::timeseries::CsvStream::new(1, std::mem::take(&mut buf));
                let r = rotorlab::run::fly_on_tapped(&sc, &tr, &mut |log, s| stream.push(log, s)).unwrap();
                buf = stream.finish(&r.flight.log, 1).unwrap();
            }
        }
        buf.len()
    });
}
