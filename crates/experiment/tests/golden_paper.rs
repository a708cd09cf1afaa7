//! The paper matrix against a recorded output: `golden/paper_3s_summary_v1.csv` is the
//! summary.csv that `rotorlab paper --duration 3` wrote before the architecture redesign (commit
//! 97ec9ec). Every cell must parse to the same value, so every number of the reproduction is
//! unchanged. (The bytes differ in one place only: the `reason` column is now quoted by the csv
//! writer where needed instead of always.)

use rotorlab_experiment::paper::{self, PaperSettings};
use rotorlab_experiment::report;

fn cells(text: &str) -> Vec<Vec<String>> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes())
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect()
}

#[test]
fn every_number_of_the_paper_matrix_is_unchanged() {
    let settings = PaperSettings { duration_s: 3.0, ..PaperSettings::default() };
    let results = paper::run_cases(&paper::matrix(), &settings, |_, _| Ok(())).unwrap();
    let now = cells(&report::paper_summary_csv(&results));
    let golden = cells(include_str!("golden/paper_3s_summary_v1.csv"));
    assert_eq!(now.len(), golden.len());
    assert_eq!(now[0], golden[0], "header");
    for (a, b) in now.iter().zip(&golden).skip(1) {
        assert_eq!(a.len(), b.len());
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => assert!(x.to_bits() == y.to_bits(), "{} {}: {x} vs {y}", a[0], golden[0][k]),
                _ => assert_eq!(x, y, "{} {}", a[0], golden[0][k]),
            }
        }
    }
}
