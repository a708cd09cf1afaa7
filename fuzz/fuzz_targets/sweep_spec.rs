//! Sweep specs: parse, sample, build flights, shard.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rotorlab_experiment::montecarlo::{shard_range, SweepSpec, BASE};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(spec) = SweepSpec::from_toml_str(text, std::path::Path::new("/nonexistent")) else { return };
    for k in 0..spec.flights.min(3) {
        let v = spec.sample(k);
        assert_eq!(v.len(), spec.vary.len());
        let _ = spec.scenario(k, BASE);
    }
    for n in [1, 2, 7] {
        let mut covered = 0;
        for k in 1..=n {
            covered += shard_range(spec.flights, Some((k, n))).len();
        }
        assert_eq!(covered, spec.flights);
    }
    let _ = spec.fingerprint();
});
