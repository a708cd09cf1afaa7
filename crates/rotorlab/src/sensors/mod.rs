//! What the vehicle measures (`[sensors]`): an IMU (gyroscope and accelerometer), a position
//! source (motion capture or GNSS), a barometer, a magnetometer and rotor-speed telemetry, each
//! sampled at its own rate on the simulation clock from the true state, with the noise terms of
//! IEEE Std 952-1997 (white noise, bias random walk, a first-order Gauss-Markov bias
//! instability, turn-on bias, scale factor). Off by default: a scenario without `[sensors]` flies
//! exactly as before. The estimator (`crate::estimator`) turns these readings into the state a
//! controller sees.
//!
//! The clock: readings are taken at control samples (t = k T). An IMU faster than the control
//! rate is read as the mean of its samples over each control period, as PX4's sensor pipeline
//! hands its integrated delta angles and delta velocities to EKF2; the white noise of that mean
//! is N / sqrt(T) for a noise density N, whatever the IMU's own rate, so only a rate below the
//! control rate changes the readings (it is then read every round(1 / (rate T)) samples, over its
//! own period). Slower sensors (position, baro, mag, telemetry) are read every
//! round(1 / (rate T)) samples and their readings arrive `latency_s` later (rounded to samples).

pub mod imu;

pub use imu::{Imu, ImuConfig, ImuPreset, ImuReading, InertialNoise};

use crate::error::{non_negative, non_negative_each, positive, FieldError, Within};
use crate::state::VehicleState;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The sensors a scenario flies with (`[sensors]`); each absent entry is not fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsConfig {
    /// The IMU (`[sensors.imu]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imu: Option<ImuConfig>,
    /// Position (and velocity) fixes: motion capture or GNSS (`[sensors.position]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position: Option<PositionSensorConfig>,
    /// Barometric altitude (`[sensors.baro]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baro: Option<BaroConfig>,
    /// Magnetometer (`[sensors.mag]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mag: Option<MagConfig>,
    /// Rotor-speed telemetry (`[sensors.rotor_speed]`), what INDI's `feedback = "rotor_speeds"`
    /// reads.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotor_speed: Option<RotorSpeedSensorConfig>,
}

impl SensorsConfig {
    /// Range checks; keys relative to `[sensors]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let Some(i) = &self.imu {
            i.validate().within("imu")?;
        }
        if let Some(p) = &self.position {
            p.validate().within("position")?;
        }
        if let Some(b) = &self.baro {
            b.validate().within("baro")?;
        }
        if let Some(m) = &self.mag {
            m.validate().within("mag")?;
        }
        if let Some(r) = &self.rotor_speed {
            r.validate().within("rotor_speed")?;
        }
        Ok(())
    }

    /// The slowest rate a fitted sensor is read at, Hz, with its key: what `rotorlab check`
    /// compares with a controller's loop rate.
    pub fn rates_hz(&self) -> Vec<(&'static str, f64)> {
        let mut r = Vec::new();
        if let Some(i) = &self.imu {
            r.push(("sensors.imu.rate_hz", i.resolved().rate_hz));
        }
        if let Some(p) = &self.position {
            r.push(("sensors.position.rate_hz", p.resolved().rate_hz));
        }
        if let Some(b) = &self.baro {
            r.push(("sensors.baro.rate_hz", b.rate_hz));
        }
        if let Some(m) = &self.mag {
            r.push(("sensors.mag.rate_hz", m.rate_hz));
        }
        if let Some(t) = &self.rotor_speed {
            r.push(("sensors.rotor_speed.rate_hz", t.rate_hz));
        }
        r
    }
}

/// Presets of position sources.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionPreset {
    /// An optical motion-capture system (Vicon-class): 100 Hz, 5 ms latency, 0.5 mm per axis
    /// (Merriaux et al., "A study of Vicon system positioning performance", Sensors 17(7), 2017:
    /// static jitter below 0.5 mm, latency of a few ms). Position only.
    Mocap,
    /// A u-blox NEO-M8N GNSS receiver (datasheet UBX-15031086 R09: 2.5 m CEP horizontal,
    /// 0.05 m/s velocity; up to 10 Hz): 10 Hz, 100 ms latency, sigma 2.1 m horizontal (CEP =
    /// 1.18 sigma), 4 m vertical (rotorlab's choice: GNSS vertical error is about twice the
    /// horizontal), velocity 0.05 m/s.
    GnssM8n,
}

/// A position source (`[sensors.position]`): fixes of the true position (and velocity) with
/// white noise, at a rate, arriving after a latency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct PositionSensorConfig {
    /// A preset whose values the keys below override.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<PositionPreset>,
    /// Fix rate, Hz (without a preset: 100).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Time from the measurement to its arrival, s (rounded to control periods; default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latency_s: Option<f64>,
    /// Standard deviation of the position noise per world axis, m (default 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position_noise_m: Option<[f64; 3]>,
    /// Standard deviation of the velocity noise per world axis, m/s; absent: no velocity fixes
    /// (motion capture), present: the source also measures velocity (GNSS Doppler).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_noise_mps: Option<[f64; 3]>,
}

/// A position source's values after its preset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionSensor {
    /// Fix rate, Hz.
    pub rate_hz: f64,
    /// Latency, s.
    pub latency_s: f64,
    /// Position noise per axis, m.
    pub position_noise_m: [f64; 3],
    /// Velocity noise per axis, m/s, where the source measures velocity.
    pub velocity_noise_mps: Option<[f64; 3]>,
}

impl PositionSensorConfig {
    /// The values: the preset's, overridden by the keys written.
    pub fn resolved(&self) -> PositionSensor {
        let base = match self.preset {
            None => {
                PositionSensor { rate_hz: 100.0, latency_s: 0.0, position_noise_m: [0.0; 3], velocity_noise_mps: None }
            }
            Some(PositionPreset::Mocap) => PositionSensor {
                rate_hz: 100.0,
                latency_s: 0.005,
                position_noise_m: [5e-4; 3],
                velocity_noise_mps: None,
            },
            Some(PositionPreset::GnssM8n) => PositionSensor {
                rate_hz: 10.0,
                latency_s: 0.1,
                position_noise_m: [2.1, 2.1, 4.0],
                velocity_noise_mps: Some([0.05; 3]),
            },
        };
        PositionSensor {
            rate_hz: self.rate_hz.unwrap_or(base.rate_hz),
            latency_s: self.latency_s.unwrap_or(base.latency_s),
            position_noise_m: self.position_noise_m.unwrap_or(base.position_noise_m),
            velocity_noise_mps: self.velocity_noise_mps.or(base.velocity_noise_mps),
        }
    }

    /// Range checks; keys relative to the table.
    pub fn validate(&self) -> Result<(), FieldError> {
        let r = self.resolved();
        positive("rate_hz", r.rate_hz)?;
        non_negative("latency_s", r.latency_s)?;
        if r.latency_s > 10.0 {
            return Err(FieldError::new("latency_s", format!("{} s is past the 10 s a fix may lag", r.latency_s)));
        }
        non_negative_each("position_noise_m", &r.position_noise_m)?;
        if let Some(v) = r.velocity_noise_mps {
            non_negative_each("velocity_noise_mps", &v)?;
        }
        Ok(())
    }
}

/// A barometer (`[sensors.baro]`): altitude (world z) with white noise and a constant offset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BaroConfig {
    /// Sample rate, Hz (default 50, a BMP388's rate in PX4).
    pub rate_hz: f64,
    /// Standard deviation of the altitude noise, m (default 0.1: prop-wash dominated, as PX4's
    /// `EKF2_BARO_NOISE` default 3.5 m is for a pressure port in the open; rotorlab's choice).
    pub noise_m: f64,
    /// Constant altitude offset, m (default 0).
    pub offset_m: f64,
}

impl Default for BaroConfig {
    fn default() -> Self {
        Self { rate_hz: 50.0, noise_m: 0.1, offset_m: 0.0 }
    }
}

impl BaroConfig {
    /// Range checks; keys relative to the table.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("rate_hz", self.rate_hz)?;
        non_negative("noise_m", self.noise_m)?;
        crate::error::finite("offset_m", self.offset_m)
    }
}

/// A magnetometer (`[sensors.mag]`): the Earth's field as a unit vector in the body frame, with
/// white noise on each axis (a fraction of the field).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MagConfig {
    /// Sample rate, Hz (default 50).
    pub rate_hz: f64,
    /// Standard deviation of each axis, as a fraction of the field (default 0.01).
    pub noise: f64,
    /// The field's inclination below the horizon, rad (default 1.05, about 60 deg: central
    /// Europe); its declination is zero (the field points to world x).
    pub inclination_rad: f64,
}

impl Default for MagConfig {
    fn default() -> Self {
        Self { rate_hz: 50.0, noise: 0.01, inclination_rad: 1.05 }
    }
}

impl MagConfig {
    /// Range checks; keys relative to the table.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("rate_hz", self.rate_hz)?;
        non_negative("noise", self.noise)?;
        if !(self.inclination_rad.is_finite() && self.inclination_rad.abs() < 1.5) {
            return Err(FieldError::new(
                "inclination_rad",
                format!("{} must be within (-1.5, 1.5) rad: a vertical field gives no heading", self.inclination_rad),
            ));
        }
        Ok(())
    }

    /// The world's field, unit vector (world x north, z up).
    pub fn field_world(&self) -> [f64; 3] {
        let (s, c) = self.inclination_rad.sin_cos();
        [c, 0.0, -s]
    }
}

/// Rotor-speed telemetry (`[sensors.rotor_speed]`, e.g. bidirectional DShot): white noise, at a
/// rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorSpeedSensorConfig {
    /// Sample rate, Hz (default 1000).
    pub rate_hz: f64,
    /// Standard deviation of each rotor's speed, rad/s (default 0).
    pub noise_radps: f64,
}

impl Default for RotorSpeedSensorConfig {
    fn default() -> Self {
        Self { rate_hz: 1000.0, noise_radps: 0.0 }
    }
}

impl RotorSpeedSensorConfig {
    /// Range checks; keys relative to the table.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("rate_hz", self.rate_hz)?;
        non_negative("noise_radps", self.noise_radps)
    }
}

/// The samples between two readings of a sensor of `rate_hz` read at control samples of
/// `period_s` (at least 1).
pub fn every_samples(rate_hz: f64, period_s: f64) -> usize {
    ((1.0 / (rate_hz * period_s)).round() as usize).max(1)
}

/// A position fix as it arrives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFix {
    /// When it was measured, s.
    pub measured_at_s: f64,
    /// Position, m.
    pub position_m: [f64; 3],
    /// Velocity, m/s, where the source measures it.
    pub velocity_mps: Option<[f64; 3]>,
}

/// What arrived at one control sample: each entry `Some` only at a sample where that sensor's
/// reading arrives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Readings {
    /// The IMU's reading (mean over its period).
    pub imu: Option<ImuReading>,
    /// A position fix.
    pub position: Option<PositionFix>,
    /// Barometric altitude, m.
    pub baro_m: Option<f64>,
    /// The field in the body frame (unit vector plus noise).
    pub mag: Option<[f64; 3]>,
}

/// One flight's sensors: their random streams and their delay lines.
#[derive(Debug, Clone)]
pub struct Sensors {
    imu: Option<Imu>,
    position: Option<(PositionSensor, usize, usize)>,
    baro: Option<(BaroConfig, usize)>,
    mag: Option<(MagConfig, usize)>,
    rotor_speed: Option<(RotorSpeedSensorConfig, usize)>,
    rng: ChaCha8Rng,
    /// Fixes in flight: (the sample they arrive at, the fix).
    in_flight: VecDeque<(usize, PositionFix)>,
    /// The last telemetry reading (held between its samples).
    rotor_speeds_held: Option<[f64; 4]>,
    period_s: f64,
    g_mps2: f64,
}

impl Sensors {
    /// The sensors of `cfg` for a flight of control period `period_s`, seeded by `seed` (on a
    /// stream of their own: the disturbances' draws stay the same), in gravity `g_mps2`.
    pub fn new(cfg: &SensorsConfig, period_s: f64, seed: u64, g_mps2: f64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0x5e5);
        let imu = cfg.imu.map(|c| Imu::new(&c.resolved(), period_s, g_mps2, &mut rng));
        let position = cfg.position.map(|p| {
            let p = p.resolved();
            let latency = (p.latency_s / period_s).round() as usize;
            (p, every_samples(p.rate_hz, period_s), latency)
        });
        let capacity = position.map_or(0, |(_, every, latency)| latency / every + 2);
        Self {
            imu,
            position,
            baro: cfg.baro.map(|b| (b, every_samples(b.rate_hz, period_s))),
            mag: cfg.mag.map(|m| (m, every_samples(m.rate_hz, period_s))),
            rotor_speed: cfg.rotor_speed.map(|r| (r, every_samples(r.rate_hz, period_s))),
            rng,
            in_flight: VecDeque::with_capacity(capacity),
            rotor_speeds_held: None,
            period_s,
            g_mps2,
        }
    }

    /// Gravity, m/s^2.
    pub fn gravity_mps2(&self) -> f64 {
        self.g_mps2
    }

    /// The control period the sensors are read at, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The IMU, where fitted (its biases: the truth an estimator's error is measured against).
    pub fn imu(&self) -> Option<&Imu> {
        self.imu.as_ref()
    }

    /// The position source's values, where fitted.
    pub fn position(&self) -> Option<&PositionSensor> {
        self.position.as_ref().map(|p| &p.0)
    }

    /// The barometer, where fitted.
    pub fn baro(&self) -> Option<&BaroConfig> {
        self.baro.as_ref().map(|b| &b.0)
    }

    /// The magnetometer, where fitted.
    pub fn mag(&self) -> Option<&MagConfig> {
        self.mag.as_ref().map(|m| &m.0)
    }

    /// The readings that arrive at control sample k (t = k T) for the true state `truth`.
    pub fn read(&mut self, k: usize, truth: &VehicleState) -> Readings {
        let t = k as f64 * self.period_s;
        let mut out = Readings::default();
        if let Some(imu) = &mut self.imu {
            out.imu = imu.read(k, truth, &mut self.rng);
        }
        if let Some((p, every, latency)) = self.position {
            if k.is_multiple_of(every) {
                let mut n = |sd: f64| gauss(&mut self.rng, sd);
                let fix = PositionFix {
                    measured_at_s: t,
                    position_m: std::array::from_fn(|i| truth.position_m[i] + n(p.position_noise_m[i])),
                    velocity_mps: p
                        .velocity_noise_mps
                        .map(|s| std::array::from_fn(|i| truth.velocity_mps[i] + n(s[i]))),
                };
                self.in_flight.push_back((k + latency, fix));
            }
            if let Some(&(due, fix)) = self.in_flight.front() {
                if due <= k {
                    self.in_flight.pop_front();
                    out.position = Some(fix);
                }
            }
        }
        if let Some((b, every)) = self.baro {
            if k.is_multiple_of(every) {
                out.baro_m = Some(truth.position_m[2] + b.offset_m + gauss(&mut self.rng, b.noise_m));
            }
        }
        if let Some((m, every)) = self.mag {
            if k.is_multiple_of(every) {
                let field = truth.attitude().inverse_transform_vector(&m.field_world().into());
                out.mag = Some(std::array::from_fn(|i| field[i] + gauss(&mut self.rng, m.noise)));
            }
        }
        out
    }

    /// What rotor-speed telemetry reports at sample k for the true speeds (the truth itself
    /// where no `[sensors.rotor_speed]` is fitted), held between its samples.
    pub fn rotor_speeds(&mut self, k: usize, truth: Option<[f64; 4]>) -> Option<[f64; 4]> {
        let Some((r, every)) = self.rotor_speed else { return truth };
        if k.is_multiple_of(every) || self.rotor_speeds_held.is_none() {
            self.rotor_speeds_held = truth.map(|w| w.map(|w| w + gauss(&mut self.rng, r.noise_radps)));
        }
        self.rotor_speeds_held
    }
}

/// A normal draw of standard deviation `sd` (no draw for 0: a noise-free sensor leaves the
/// stream where it was).
pub(crate) fn gauss(rng: &mut ChaCha8Rng, sd: f64) -> f64 {
    if sd > 0.0 {
        sd * rng.sample::<f64, _>(StandardNormal)
    } else {
        0.0
    }
}
