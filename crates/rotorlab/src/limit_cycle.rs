//! A limit-cycle detector: the steady oscillation a flight holds after its transient, in roll and
//! pitch and in the rotor speeds, as an amplitude and a frequency. IAE and RMSE of the position
//! do not see it (nor the heading's own cycle): a controller can track to millimetres while its attitude wobbles +-3 deg at 2 Hz
//! and its rotors swing 20 % of hover speed, which wears a real motor and heats its ESC.
//!
//! Method: the signal after `from_s`, its slow part (a centred moving mean over `window_s`, which
//! the reference's own motion lives in on the paper's trajectories) removed; the amplitude is the
//! high-passed signal's RMS times sqrt(2) (a sinusoid's amplitude), the frequency the peak of its
//! power spectrum (`realfft`, Hann window), and `tonal_share` the share of the power within
//! +-20 % of that peak: near 1 for a limit cycle (one tone), small for broadband noise from
//! turbulence. A flight `oscillates` when an amplitude passes its threshold and the power is tonal.

use crate::sim::FlightLog;
use serde::Serialize;

/// Settings of the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitCycleConfig {
    /// Samples before this time (the transient) are left out, s.
    pub from_s: f64,
    /// Width of the moving mean whose removal keeps the oscillation, s (1 s: tones above ~1 Hz).
    pub window_s: f64,
    /// Roll/pitch amplitude above which a tonal oscillation is a limit cycle, rad.
    pub attitude_threshold_rad: f64,
    /// Rotor-speed amplitude, as a fraction of the mean speed, above which it is one.
    pub rotor_threshold: f64,
    /// Share of the power near the peak above which an oscillation is tonal.
    pub tonal_share: f64,
}

impl LimitCycleConfig {
    /// Defaults after t_s: 1 s window, 0.5 deg, 5 % of the mean rotor speed, tonal above 0.5.
    pub fn after(from_s: f64) -> Self {
        Self {
            from_s,
            window_s: 1.0,
            attitude_threshold_rad: 0.5_f64.to_radians(),
            rotor_threshold: 0.05,
            tonal_share: 0.5,
        }
    }
}

/// One signal's steady oscillation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Tone {
    /// sqrt(2) x RMS of the high-passed signal (the signal's unit; rotor speeds: a fraction of
    /// their mean).
    pub amplitude: f64,
    /// Peak of the power spectrum, Hz.
    pub frequency_hz: f64,
    /// Share of the power within +-20 % of the peak frequency.
    pub tonal_share: f64,
    /// RMS of the last half of the window over that of the first: about 1 for a steady
    /// oscillation, below 1 for a decaying transient.
    pub persistence: f64,
}

/// The steady oscillation of a flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct LimitCycle {
    /// The larger of roll's and pitch's, rad.
    pub attitude: Tone,
    /// The heading error's (psi - psi_d, wrapped to (-pi, pi]), rad.
    pub yaw: Tone,
    /// The largest of the four rotors' (rigid body only), a fraction of the rotor's mean speed.
    pub rotor_speed: Option<Tone>,
    /// A tonal oscillation above a threshold in attitude or rotor speed.
    pub oscillates: bool,
}

/// The steady oscillation of `log` after `cfg.from_s`; all zero when fewer than two windows of
/// samples are left.
pub fn detect(log: &FlightLog, cfg: &LimitCycleConfig) -> LimitCycle {
    let s: Vec<_> = log.samples.iter().filter(|s| s.t >= cfg.from_s).collect();
    let dt = match (s.first(), s.get(1)) {
        (Some(a), Some(b)) if b.t > a.t => b.t - a.t,
        _ => return LimitCycle::default(),
    };
    let half = ((0.5 * cfg.window_s / dt).round() as usize).max(1);
    if s.len() < 4 * half + 8 {
        return LimitCycle::default();
    }
    let larger = |a: Tone, b: Tone| if b.amplitude > a.amplitude { b } else { a };
    let roll = tone(&s.iter().map(|s| s.state.euler_rad[0]).collect::<Vec<_>>(), half, dt, 1.0);
    let pitch = tone(&s.iter().map(|s| s.state.euler_rad[1]).collect::<Vec<_>>(), half, dt, 1.0);
    let attitude = larger(roll, pitch);
    let yaw = tone(
        &s.iter().map(|s| crate::state::wrap_pi(s.state.euler_rad[2] - s.reference.yaw[0])).collect::<Vec<_>>(),
        half,
        dt,
        1.0,
    );
    let rotor_speed = s[0].rotor_speeds_radps.map(|_| {
        (0..4)
            .map(|i| {
                let w: Vec<f64> = s.iter().map(|s| s.rotor_speeds_radps.map_or(0.0, |w| w[i])).collect();
                let mean = w.iter().sum::<f64>() / w.len() as f64;
                tone(&w, half, dt, if mean > 0.0 { 1.0 / mean } else { 0.0 })
            })
            .fold(Tone::default(), larger)
    });
    let over = |t: &Tone, thr: f64| t.amplitude > thr && t.tonal_share > cfg.tonal_share && t.persistence > PERSISTENT;
    let oscillates = over(&attitude, cfg.attitude_threshold_rad)
        || over(&yaw, cfg.attitude_threshold_rad)
        || rotor_speed.as_ref().is_some_and(|t| over(t, cfg.rotor_threshold));
    LimitCycle { attitude, yaw, rotor_speed, oscillates }
}

/// A tone whose last half keeps this share of its first half's RMS is steady, not a transient.
pub const PERSISTENT: f64 = 0.7;

/// The tone of `x` (scaled by `scale`) with its centred moving mean over 2 `half` + 1 samples
/// removed; the ends, where the mean is not centred, are left out.
fn tone(x: &[f64], half: usize, dt: f64, scale: f64) -> Tone {
    let n = x.len();
    let w = 2 * half + 1;
    let mut sum: f64 = x[..w].iter().sum();
    let mut hp = Vec::with_capacity(n - w + 1);
    for c in half..n - half {
        if c > half {
            sum += x[c + half] - x[c - half - 1];
        }
        hp.push((x[c] - sum / w as f64) * scale);
    }
    let m = hp.len();
    let amplitude = (2.0 * hp.iter().map(|v| v * v).sum::<f64>() / m as f64).sqrt();
    let rms = |h: &[f64]| (h.iter().map(|v| v * v).sum::<f64>() / h.len().max(1) as f64).sqrt();
    let (first, last) = (rms(&hp[..m / 2]), rms(&hp[m / 2..]));
    let persistence = if first > 0.0 { last / first } else { 0.0 };
    if amplitude == 0.0 || !amplitude.is_finite() {
        return Tone { amplitude: if amplitude.is_finite() { 0.0 } else { amplitude }, ..Tone::default() };
    }
    // Hann-windowed power spectrum.
    let mut buf: Vec<f64> = hp
        .iter()
        .enumerate()
        .map(|(k, v)| v * (0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (m - 1) as f64).cos()))
        .collect();
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(m);
    let mut out = fft.make_output_vec();
    if fft.process(&mut buf, &mut out).is_err() {
        return Tone { amplitude, persistence, ..Tone::default() };
    }
    let power: Vec<f64> = out.iter().map(|c| c.re * c.re + c.im * c.im).collect();
    let df = 1.0 / (m as f64 * dt);
    let peak = (1..power.len()).max_by(|a, b| power[*a].total_cmp(&power[*b])).unwrap_or(1);
    let f = peak as f64 * df;
    let total: f64 = power[1..].iter().sum();
    let near: f64 = (1..power.len()).filter(|k| (*k as f64 * df - f).abs() <= 0.2 * f).map(|k| power[k]).sum();
    Tone { amplitude, frequency_hz: f, tonal_share: if total > 0.0 { near / total } else { 0.0 }, persistence }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{FlightLog, Sample};

    fn log(f: impl Fn(f64) -> ([f64; 3], Option<[f64; 4]>)) -> FlightLog {
        let dt = 0.001;
        let mut l = FlightLog::with_capacity("rigid_body", "test", &[], dt, 20_001);
        for k in 0..=20_000 {
            let t = k as f64 * dt;
            let (e, w) = f(t);
            let mut s = Sample { t, rotor_speeds_radps: w, ..Default::default() };
            s.state.euler_rad = e;
            l.samples.push(s);
        }
        l
    }

    #[test]
    fn a_two_hertz_wobble_is_found_with_its_amplitude_and_frequency() {
        // 2.8 deg at 2 Hz in roll over a slow 0.1 Hz reference swing; rotors 20 % of 600 rad/s at 2 Hz.
        let a = 2.8_f64.to_radians();
        let l = log(|t| {
            let w = 600.0 * (1.0 + 0.2 * (2.0 * std::f64::consts::PI * 2.0 * t).sin());
            (
                [0.3 * (0.2 * std::f64::consts::PI * t).sin() + a * (4.0 * std::f64::consts::PI * t).sin(), 0.0, 0.0],
                Some([w; 4]),
            )
        });
        let c = detect(&l, &LimitCycleConfig::after(5.0));
        assert!(c.oscillates && c.attitude.persistence > 0.95, "{c:?}");
        assert!((c.attitude.amplitude - a).abs() < 0.05 * a, "{:?}", c.attitude);
        assert!((c.attitude.frequency_hz - 2.0).abs() < 0.1, "{:?}", c.attitude);
        let r = c.rotor_speed.unwrap();
        assert!((r.amplitude - 0.2).abs() < 0.01 && (r.frequency_hz - 2.0).abs() < 0.1, "{r:?}");
    }

    #[test]
    fn a_smooth_flight_and_broadband_noise_are_not_limit_cycles() {
        let smooth = log(|t| ([0.3 * (0.2 * std::f64::consts::PI * t).sin(), 0.0, 0.0], None));
        let c = detect(&smooth, &LimitCycleConfig::after(5.0));
        // A decaying 3 deg ring at 2 Hz (time constant 2 s) is a transient, not a limit cycle.
        let ring =
            log(|t| ([3f64.to_radians() * (-t / 2.0).exp() * (4.0 * std::f64::consts::PI * t).sin(), 0.0, 0.0], None));
        let r = detect(&ring, &LimitCycleConfig::after(1.0));
        assert!(!r.oscillates && r.attitude.persistence < PERSISTENT && r.attitude.tonal_share > 0.5, "{r:?}");
        // The moving mean passes a 0.1 Hz swing with gain sinc(pi f W) = 0.984: 1.6 % of 0.3 rad
        // (0.29 deg) is left, below the 0.5 deg threshold.
        assert!(!c.oscillates && c.attitude.amplitude < 0.006, "{c:?}");
        // White noise of 2 deg RMS: large, but broadband.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let noise: Vec<f64> =
            (0..=20_000).map(|_| rng.random_range(-1.0..1.0) * 2.0_f64.to_radians() * 3f64.sqrt()).collect();
        let l = log(|t| ([noise[(t * 1000.0).round() as usize], 0.0, 0.0], None));
        let c = detect(&l, &LimitCycleConfig::after(5.0));
        assert!(c.attitude.amplitude > 1.0_f64.to_radians() && c.attitude.tonal_share < 0.5 && !c.oscillates, "{c:?}");
    }
}
