//! What a flight's tracking metrics do not see and a reviewer asks next: how far it tilted and for
//! how long past a limit, how long a rotor sat at its speed limit, how hard the rotors were
//! accelerated (what wears a real motor and heats its ESC), and whether the flight settled into a
//! limit cycle (`crate::limit_cycle`). Read from a full-rate log after the flight.

use crate::limit_cycle::{self, LimitCycle, LimitCycleConfig};
use crate::sim::FlightLog;
use serde::Serialize;

/// Settings of the assessment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VitalsConfig {
    /// Rotor acceleration and the limit cycle are read after this time (the transient), s.
    pub settle_time_s: f64,
    /// Tilt (the angle between body z and world z) above which a flight is in violation, rad.
    pub tilt_limit_rad: f64,
    /// The rotors' speed range (rigid body), rad/s: a rotor within `SATURATED` of the range's
    /// width from either end is saturated.
    pub rotor_range_radps: Option<(f64, f64)>,
}

/// A rotor within this share of its speed range of a limit is at the limit.
pub const SATURATED: f64 = 0.005;

/// PX4's default tilt limit in flight (`MPC_TILTMAX_AIR` = 45 deg).
pub const TILT_LIMIT_DEG: f64 = 45.0;

impl VitalsConfig {
    /// After `settle_time_s`, the 45 deg tilt limit, rotors in `rotor_range_radps`.
    pub fn new(settle_time_s: f64, rotor_range_radps: Option<(f64, f64)>) -> Self {
        Self { settle_time_s, tilt_limit_rad: TILT_LIMIT_DEG.to_radians(), rotor_range_radps }
    }
}

/// The vitals of one flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Vitals {
    /// Largest tilt over the flight, rad.
    pub max_tilt_rad: f64,
    /// Time spent above the tilt limit, s.
    pub tilt_over_s: f64,
    /// Time at least one rotor spent at a speed limit, s (rigid body): within `SATURATED` of the
    /// range of its lower limit or of its top speed, which on a battery is the smaller of the
    /// rotors' and what the pack gives at that sample (`BatteryReading::max_rotor_speed_radps`).
    pub rotor_saturated_s: Option<f64>,
    /// RMS of the rotors' angular acceleration after t_s, over the four rotors, rad/s^2.
    pub rms_rotor_accel_radps2: Option<f64>,
    /// That RMS over the rotors' mean speed after t_s, 1/s: comparable across airframes.
    pub rms_rotor_accel_per_s: Option<f64>,
    /// The steady oscillation after t_s.
    pub limit_cycle: LimitCycle,
}

/// The tilt of Euler angles (phi, theta): cos(tilt) = cos(phi) cos(theta), the world-z component
/// of body z in every Z-first Euler convention (the paper's included).
pub fn tilt_rad(euler_rad: &[f64; 3]) -> f64 {
    (euler_rad[0].cos() * euler_rad[1].cos()).clamp(-1.0, 1.0).acos()
}

/// The vitals of `log` (every sample is read; a thinned log gives coarser rotor accelerations).
pub fn assess(log: &FlightLog, cfg: &VitalsConfig) -> Vitals {
    let s = &log.samples;
    let mut v = Vitals {
        limit_cycle: limit_cycle::detect(log, &LimitCycleConfig::after(cfg.settle_time_s)),
        ..Default::default()
    };
    // Each sample stands for the interval to the next (zero-order hold).
    let held = |k: usize| s.get(k + 1).map_or(0.0, |n| n.t - s[k].t);
    for (k, x) in s.iter().enumerate() {
        let tilt = tilt_rad(&x.state.euler_rad);
        v.max_tilt_rad = v.max_tilt_rad.max(tilt);
        if tilt > cfg.tilt_limit_rad {
            v.tilt_over_s += held(k);
        }
    }
    if s.first().is_some_and(|x| x.rotor_speeds_radps.is_some()) {
        let (lo, hi) = cfg.rotor_range_radps.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let margin = SATURATED * (hi - lo);
        let mut saturated = 0.0;
        let (mut sq, mut n, mut speed, mut speeds) = (0.0, 0usize, 0.0, 0usize);
        for (k, x) in s.iter().enumerate() {
            let w = x.rotor_speeds_radps.unwrap_or_default();
            // On a battery the top speed is what the pack gives now, if below the rotors' own.
            let hi = x.battery.map_or(hi, |b| hi.min(b.max_rotor_speed_radps));
            if w.iter().any(|w| *w <= lo + margin || *w >= hi - margin) {
                saturated += held(k);
            }
            if x.t < cfg.settle_time_s {
                continue;
            }
            speed += w.iter().sum::<f64>();
            speeds += 4;
            if let Some(next) = s.get(k + 1) {
                let dt = next.t - x.t;
                let wn = next.rotor_speeds_radps.unwrap_or_default();
                if dt > 0.0 {
                    sq += (0..4).map(|i| ((wn[i] - w[i]) / dt).powi(2)).sum::<f64>();
                    n += 4;
                }
            }
        }
        v.rotor_saturated_s = Some(saturated);
        if n > 0 {
            let rms = (sq / n as f64).sqrt();
            let mean = speed / speeds as f64;
            v.rms_rotor_accel_radps2 = Some(rms);
            v.rms_rotor_accel_per_s = Some(if mean > 0.0 { rms / mean } else { f64::INFINITY });
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Sample;

    #[test]
    fn tilt_time_saturation_and_rotor_acceleration_are_measured() {
        // 10 s at 1 ms: roll 50 deg for the first 2 s, then level; rotors 500 + 50 sin(2 pi 5 t).
        let dt = 0.001;
        let mut l = FlightLog::with_capacity("rigid_body", "test", &[], dt, 10_001);
        for k in 0..=10_000 {
            let t = k as f64 * dt;
            let mut s = Sample { t, ..Default::default() };
            s.state.euler_rad = [if t < 2.0 { 50f64.to_radians() } else { 0.0 }, 0.0, 0.0];
            let w = 500.0 + 50.0 * (2.0 * std::f64::consts::PI * 5.0 * t).sin();
            // Rotor 0 at its 1000 rad/s limit for the first second.
            s.rotor_speeds_radps = Some([if t < 1.0 { 1000.0 } else { w }, w, w, w]);
            l.samples.push(s);
        }
        let v = assess(&l, &VitalsConfig::new(5.0, Some((0.0, 1000.0))));
        assert!((v.max_tilt_rad - 50f64.to_radians()).abs() < 1e-12);
        assert!((v.tilt_over_s - 2.0).abs() < 1.5e-3, "{}", v.tilt_over_s);
        assert!((v.rotor_saturated_s.unwrap() - 1.0).abs() < 1.5e-3, "{:?}", v.rotor_saturated_s);
        // d/dt of 50 sin(10 pi t) has RMS 50 * 10 pi / sqrt(2) = 1110.7 rad/s^2.
        let want = 50.0 * 10.0 * std::f64::consts::PI / 2f64.sqrt();
        let got = v.rms_rotor_accel_radps2.unwrap();
        assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
        assert!((v.rms_rotor_accel_per_s.unwrap() - want / 500.0).abs() < 1e-3 * want / 500.0);
        assert!(v.limit_cycle.oscillates, "a 10 % rotor swing at 5 Hz is one: {:?}", v.limit_cycle);
    }

    #[test]
    fn tilt_of_roll_and_pitch_is_the_body_z_angle() {
        let t = tilt_rad(&[0.3, -0.4, 2.0]);
        assert!((t.cos() - 0.3f64.cos() * 0.4f64.cos()).abs() < 1e-15);
        assert_eq!(tilt_rad(&[0.0, 0.0, 1.0]), 0.0);
    }

    /// On a battery a rotor is at its limit where it reaches the speed the pack gives now, below
    /// the rotors' own top speed.
    #[test]
    fn on_a_battery_the_limit_is_the_packs_top_speed() {
        let dt = 0.001;
        let mut l = FlightLog::with_capacity("rigid_body", "test", &[], dt, 2_001);
        for k in 0..=2_000 {
            let t = k as f64 * dt;
            let mut s = Sample { t, ..Default::default() };
            // The pack's top speed falls from 950 to 850 rad/s; the rotors spin at 900.
            let top = 950.0 - 50.0 * t;
            s.rotor_speeds_radps = Some([900.0; 4]);
            s.battery = Some(crate::plant::battery::BatteryReading {
                voltage_v: 4.0,
                current_a: 1.0,
                soc: 0.5,
                max_rotor_speed_radps: top,
            });
            l.samples.push(s);
        }
        let v = assess(&l, &VitalsConfig::new(0.5, Some((0.0, 1000.0))));
        // At the limit once 900 >= top - 0.005 * 1000, i.e. top <= 905: from t = 0.9 s to 2 s.
        assert!((v.rotor_saturated_s.unwrap() - 1.1).abs() < 1.5e-3, "{:?}", v.rotor_saturated_s);
        l.samples.iter_mut().for_each(|s| s.battery = None);
        assert_eq!(assess(&l, &VitalsConfig::new(0.5, Some((0.0, 1000.0)))).rotor_saturated_s, Some(0.0));
    }
}
