//! CSV trajectories: parse, validate and fit the spline (the knot spacing and smoothing from the
//! input's first bytes), then read the reference across the flight: every accepted path gives
//! finite references, and no input panics or allocates past the stated limits.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rotorlab::trajectory::spline::CsvConfig;

fuzz_target!(|data: &[u8]| {
    if data.len() < 3 {
        return;
    }
    let Ok(text) = std::str::from_utf8(&data[3..]) else { return };
    let knot_spacing_s = match data[0] {
        0 => None,
        b => Some(f64::from(b) * 1e-3 * 10f64.powi(i32::from(data[1] % 8) - 4)),
    };
    let smoothing = f64::from(data[2]) * 1e-5;
    let cfg = CsvConfig { file: String::new(), data: Some(text.to_string()), knot_spacing_s, smoothing };
    if cfg.validate().is_err() {
        return;
    }
    let duration_s = 10.0;
    let Ok((path, _warnings)) = cfg.build(duration_s) else { return };
    for k in 0..=20 {
        let r = path.reference(k as f64 * duration_s / 20.0);
        assert!(r.pos.iter().flatten().all(|v| v.is_finite()), "a non-finite reference at step {k}");
    }
});
