//! timeseries.arrow read back with arrow's own IPC reader: the CSV's columns, in order, every
//! value the same bits (`cargo test -p rotorlab-experiment --features arrow`).
#![cfg(feature = "arrow")]

use arrow_array::{cast::AsArray, types::Float64Type};
use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario, Scenario};
use rotorlab_experiment::timeseries;

#[test]
fn the_arrow_log_reads_back_bit_for_bit() {
    // 20,001 rows: three record batches; 286 rows: one.
    for (plant, every) in [(PlantKind::RigidBody, 1), (PlantKind::Paper, 7)] {
        let mut sc = Scenario::paper_default();
        sc.duration_s = if every == 1 { 20.0 } else { 2.0 };
        sc.metrics.settle_time_s = 1.0;
        sc.plant.model = plant;
        let r = fly_scenario(&sc).unwrap();
        let mut buf = Vec::new();
        timeseries::write_arrow(&r.flight.log, &mut buf, every).unwrap();
        let reader = arrow_ipc::reader::FileReader::try_new(std::io::Cursor::new(buf), None).unwrap();
        let names: Vec<String> = reader.schema().fields().iter().map(|f| f.name().clone()).collect();
        assert_eq!(names, timeseries::header(&r.flight.log));
        let batches: Vec<_> = reader.map(|b| b.unwrap()).collect();
        let want_batches = r.flight.log.decimated(every).samples.len().div_ceil(timeseries::ARROW_BATCH_ROWS);
        assert_eq!(batches.len(), want_batches);
        let want = r.flight.log.decimated(every);
        let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
        assert_eq!(rows, want.samples.len());
        let mut vals = [0.0; timeseries::ROW_MAX];
        let mut k = 0;
        for b in &batches {
            for i in 0..b.num_rows() {
                let n = timeseries::row(&want.samples[k], 4, plant == PlantKind::RigidBody, &mut vals);
                assert_eq!(n, b.num_columns());
                for c in 0..n {
                    let got = b.column(c).as_primitive::<Float64Type>().value(i);
                    assert_eq!(got.to_bits(), vals[c].to_bits(), "{} at row {k}", names[c]);
                }
                k += 1;
            }
        }
    }
}

/// A run folder written with `--format arrow` is read back by `read_run` (what `plot` and
/// `compare` read) as the same log as the same run written with timeseries.csv (issue 39,
/// class 7: everything rotorlab writes, its own readers read).
#[test]
fn an_arrow_run_folder_reads_back_as_its_csv_twin() {
    use rotorlab_experiment::run_folder::{read_run, write_run_as};
    use rotorlab_experiment::timeseries::LogFormat;
    let mut sc = Scenario::paper_default();
    sc.duration_s = 3.0;
    sc.metrics.settle_time_s = 1.0;
    sc.plant.model = PlantKind::RigidBody;
    sc.output.every = 3;
    let r = fly_scenario(&sc).unwrap();
    let base = std::env::temp_dir().join(format!("rotorlab-arrow-readback-{}", std::process::id()));
    let (csv_dir, arrow_dir) = (base.join("csv"), base.join("arrow"));
    for d in [&csv_dir, &arrow_dir] {
        std::fs::create_dir_all(d).unwrap();
    }
    write_run_as(&csv_dir, &sc, &r, LogFormat::Csv).unwrap();
    write_run_as(&arrow_dir, &sc, &r, LogFormat::Arrow).unwrap();
    assert!(!arrow_dir.join("timeseries.csv").exists());
    let (_, from_csv) = read_run(&csv_dir).unwrap();
    let (_, from_arrow) = read_run(&arrow_dir).unwrap();
    assert_eq!(from_csv, from_arrow);
    assert!(from_arrow.samples.len() > 900);
    std::fs::remove_dir_all(&base).ok();
}
