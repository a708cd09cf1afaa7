//! CSV readers: a flight's timeseries.csv and a sweep.csv summary.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(log) = rotorlab_experiment::timeseries::read_csv(data, "fuzz", 0.001) {
        let mut out = Vec::new();
        let _ = rotorlab_experiment::timeseries::write_csv(&log, &mut out, 1);
    }
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = rotorlab_experiment::montecarlo::summarize(text);
    }
});
