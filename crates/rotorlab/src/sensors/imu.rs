//! The IMU (`[sensors.imu]`): gyroscope and accelerometer readings from the true motion, with
//! the error terms of IEEE Std 952-1997 (Annex C) per axis:
//!
//!   y = (1 + s) x + b_0 + b_rw(t) + b_gm(t) + n,                          (IEEE 952, C.1)
//!
//! s the scale-factor error and b_0 the turn-on bias (both drawn once per flight), b_rw a random
//! walk (rate random walk K: db_rw = K dW), b_gm a first-order Gauss-Markov process (the bias
//! instability: variance q^2, correlation time T_c) and n white noise of density N, whose mean
//! over a reading's period h has standard deviation N / sqrt(h). Each reading is the mean of the
//! true signal over its period: the gyroscope's from the rotation between the period's ends
//! (the rotation vector of q_prev^-1 q_now, over h: exact for a constant rate), the
//! accelerometer's from the change of velocity (the specific force R_mid^T ((v_now - v_prev)/h +
//! g e_z), R_mid the attitude half way), as an IMU's integrated delta angle and delta velocity.
//! An optional first-order low-pass (the anti-alias filter) acts on the readings.

use crate::error::{non_negative, positive, FieldError, Within};
use crate::state::VehicleState;
use nalgebra::{UnitQuaternion, Vector3};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{every_samples, gauss};

/// IMU presets from datasheets (a datasheet's +- bound is taken as 3 sigma of the flight's draw;
/// terms a datasheet does not give are zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuPreset {
    /// Bosch BMI088 (the Crazyflie 2.1's IMU; datasheet BST-BMI088-DS001-14, Tables 1-2): gyro
    /// rate noise density 0.014 deg/s/sqrt(Hz), zero-rate offset +-1 deg/s, bias stability 2
    /// deg/h, sensitivity tolerance +-1 %; accelerometer noise density 175 ug/sqrt(Hz), zero-g
    /// offset +-20 mg; read at 1 kHz. Bias instability as a Gauss-Markov process of q = 2
    /// deg/h and T_c = 100 s (the correlation time is rotorlab's choice).
    Bmi088,
    /// TDK InvenSense ICM-42688-P (a PX4-class flight controller's IMU; datasheet DS-000347,
    /// Tables 1-2): gyro noise density 0.0028 deg/s/sqrt(Hz), zero-rate offset +-0.5 deg/s,
    /// sensitivity tolerance +-0.5 %; accelerometer noise density 70 ug/sqrt(Hz), zero-g offset
    /// +-20 mg, sensitivity tolerance +-0.5 %; read at 1 kHz.
    Icm42688p,
}

/// One sensor triad's error terms (units of its reading: rad/s or m/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InertialNoise {
    /// White-noise density N, unit/sqrt(Hz).
    pub noise_density: f64,
    /// Rate random walk K, unit/s/sqrt(Hz) (the bias's random walk).
    pub bias_random_walk: f64,
    /// Bias instability: standard deviation q of the Gauss-Markov bias, unit.
    pub bias_instability: f64,
    /// Correlation time T_c of the Gauss-Markov bias, s.
    pub bias_correlation_s: f64,
    /// Standard deviation of the turn-on bias drawn per flight and axis, unit.
    pub turn_on_bias: f64,
    /// Standard deviation of the scale-factor error drawn per flight and axis (a fraction).
    pub scale_factor: f64,
}

/// Overrides of one triad's terms (`[sensors.imu.gyro]`, `[sensors.imu.accel]`): each key
/// written replaces the preset's value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InertialNoiseConfig {
    /// `InertialNoise::noise_density`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_density: Option<f64>,
    /// `InertialNoise::bias_random_walk`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_random_walk: Option<f64>,
    /// `InertialNoise::bias_instability`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_instability: Option<f64>,
    /// `InertialNoise::bias_correlation_s`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_correlation_s: Option<f64>,
    /// `InertialNoise::turn_on_bias`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_on_bias: Option<f64>,
    /// `InertialNoise::scale_factor`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor: Option<f64>,
}

impl InertialNoiseConfig {
    fn over(&self, b: InertialNoise) -> InertialNoise {
        InertialNoise {
            noise_density: self.noise_density.unwrap_or(b.noise_density),
            bias_random_walk: self.bias_random_walk.unwrap_or(b.bias_random_walk),
            bias_instability: self.bias_instability.unwrap_or(b.bias_instability),
            bias_correlation_s: self.bias_correlation_s.unwrap_or(b.bias_correlation_s),
            turn_on_bias: self.turn_on_bias.unwrap_or(b.turn_on_bias),
            scale_factor: self.scale_factor.unwrap_or(b.scale_factor),
        }
    }
}

impl InertialNoise {
    fn validate(&self) -> Result<(), FieldError> {
        non_negative("noise_density", self.noise_density)?;
        non_negative("bias_random_walk", self.bias_random_walk)?;
        non_negative("bias_instability", self.bias_instability)?;
        non_negative("turn_on_bias", self.turn_on_bias)?;
        non_negative("scale_factor", self.scale_factor)?;
        if self.scale_factor > 0.3 {
            return Err(FieldError::new(
                "scale_factor",
                format!("{} is past 0.3 (30 %): no IMU is that far off", self.scale_factor),
            ));
        }
        if self.bias_instability > 0.0 {
            positive("bias_correlation_s", self.bias_correlation_s).map_err(|e| {
                FieldError::new(e.key, format!("{} (a bias instability needs its correlation time)", e.message))
            })?;
        }
        Ok(())
    }
}

/// The IMU's table (`[sensors.imu]`): a preset and overrides, or every term written (absent
/// terms are zero: an ideal IMU).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct ImuConfig {
    /// A datasheet preset.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<ImuPreset>,
    /// Sample rate, Hz (default 1000). Faster than the control rate it changes nothing (a
    /// reading is the mean over the control period); slower, the IMU is read every
    /// round(1 / (rate T)) control periods.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Cut-off of a first-order anti-alias low-pass on the readings, Hz (default none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lowpass_hz: Option<f64>,
    /// The gyroscope's terms (rad/s).
    pub gyro: InertialNoiseConfig,
    /// The accelerometer's terms (m/s^2).
    pub accel: InertialNoiseConfig,
}

/// An IMU's values after its preset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuParams {
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Anti-alias cut-off, Hz.
    pub lowpass_hz: Option<f64>,
    /// Gyroscope, rad/s.
    pub gyro: InertialNoise,
    /// Accelerometer, m/s^2.
    pub accel: InertialNoise,
}

const DEG: f64 = std::f64::consts::PI / 180.0;
const G0: f64 = 9.80665;

impl ImuPreset {
    /// The preset's values.
    pub fn params(self) -> ImuParams {
        match self {
            ImuPreset::Bmi088 => ImuParams {
                rate_hz: 1000.0,
                lowpass_hz: None,
                gyro: InertialNoise {
                    noise_density: 0.014 * DEG,
                    bias_random_walk: 0.0,
                    bias_instability: 2.0 * DEG / 3600.0,
                    bias_correlation_s: 100.0,
                    turn_on_bias: 1.0 * DEG / 3.0,
                    scale_factor: 0.01 / 3.0,
                },
                accel: InertialNoise {
                    noise_density: 175e-6 * G0,
                    turn_on_bias: 20e-3 * G0 / 3.0,
                    ..InertialNoise::default()
                },
            },
            ImuPreset::Icm42688p => ImuParams {
                rate_hz: 1000.0,
                lowpass_hz: None,
                gyro: InertialNoise {
                    noise_density: 0.0028 * DEG,
                    turn_on_bias: 0.5 * DEG / 3.0,
                    scale_factor: 0.005 / 3.0,
                    ..InertialNoise::default()
                },
                accel: InertialNoise {
                    noise_density: 70e-6 * G0,
                    turn_on_bias: 20e-3 * G0 / 3.0,
                    scale_factor: 0.005 / 3.0,
                    ..InertialNoise::default()
                },
            },
        }
    }
}

impl ImuConfig {
    /// The values: the preset's (or an ideal IMU's at 1 kHz), overridden by the keys written.
    pub fn resolved(&self) -> ImuParams {
        let base = self.preset.map(ImuPreset::params).unwrap_or(ImuParams {
            rate_hz: 1000.0,
            lowpass_hz: None,
            gyro: InertialNoise::default(),
            accel: InertialNoise::default(),
        });
        ImuParams {
            rate_hz: self.rate_hz.unwrap_or(base.rate_hz),
            lowpass_hz: self.lowpass_hz.or(base.lowpass_hz),
            gyro: self.gyro.over(base.gyro),
            accel: self.accel.over(base.accel),
        }
    }

    /// Range checks; keys relative to `[sensors.imu]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let p = self.resolved();
        positive("rate_hz", p.rate_hz)?;
        if let Some(f) = p.lowpass_hz {
            positive("lowpass_hz", f)?;
        }
        p.gyro.validate().within("gyro")?;
        p.accel.validate().within("accel")
    }
}

/// One IMU reading: the means over `period_s` of the body rates and the specific force (body
/// frame, FLU).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuReading {
    /// Gyroscope, rad/s.
    pub gyro_radps: [f64; 3],
    /// Accelerometer (specific force), m/s^2.
    pub accel_mps2: [f64; 3],
    /// The period the reading is the mean over, s.
    pub period_s: f64,
}

/// One triad's per-flight state.
#[derive(Debug, Clone, Copy, Default)]
struct Triad {
    n: InertialNoise,
    turn_on: [f64; 3],
    scale: [f64; 3],
    walk: [f64; 3],
    gm: [f64; 3],
    /// exp(-h / T_c) and the Gauss-Markov drive's standard deviation q sqrt(1 - phi^2).
    gm_phi: f64,
    gm_drive: f64,
    /// K sqrt(h): the random walk's step over a reading's period.
    walk_drive: f64,
    /// N / sqrt(h): the white noise of a reading's mean.
    white: f64,
}

impl Triad {
    fn new(n: InertialNoise, h: f64, rng: &mut ChaCha8Rng) -> Self {
        let turn_on = std::array::from_fn(|_| gauss(rng, n.turn_on_bias));
        let scale = std::array::from_fn(|_| gauss(rng, n.scale_factor));
        // The Gauss-Markov bias starts in its stationary distribution.
        let gm = std::array::from_fn(|_| gauss(rng, n.bias_instability));
        let gm_phi = if n.bias_instability > 0.0 { (-h / n.bias_correlation_s).exp() } else { 0.0 };
        Triad {
            n,
            turn_on,
            scale,
            walk: [0.0; 3],
            gm,
            gm_phi,
            gm_drive: n.bias_instability * (1.0 - gm_phi * gm_phi).sqrt(),
            walk_drive: n.bias_random_walk * h.sqrt(),
            white: n.noise_density / h.sqrt(),
        }
    }

    fn bias(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.turn_on[i] + self.walk[i] + self.gm[i])
    }

    /// The reading of the true mean `x`; then the biases step over the period.
    fn read(&mut self, x: [f64; 3], rng: &mut ChaCha8Rng) -> [f64; 3] {
        let b = self.bias();
        let y = std::array::from_fn(|i| (1.0 + self.scale[i]) * x[i] + b[i] + gauss(rng, self.white));
        for i in 0..3 {
            self.walk[i] += gauss(rng, self.walk_drive);
            if self.n.bias_instability > 0.0 {
                self.gm[i] = self.gm_phi * self.gm[i] + gauss(rng, self.gm_drive);
            }
        }
        y
    }
}

/// One flight's IMU.
#[derive(Debug, Clone)]
pub struct Imu {
    params: ImuParams,
    every: usize,
    h: f64,
    g: f64,
    gyro: Triad,
    accel: Triad,
    /// Attitude and velocity at the last reading.
    prev: Option<(UnitQuaternion<f64>, Vector3<f64>)>,
    /// The low-pass's coefficient 1 - exp(-2 pi f_c h) and its output.
    alpha: Option<f64>,
    filtered: Option<([f64; 3], [f64; 3])>,
}

impl Imu {
    /// The IMU of `p` read at control samples of `period_s`, in gravity `g_mps2`; its turn-on
    /// biases and scale factors drawn from `rng`.
    pub fn new(p: &ImuParams, period_s: f64, g_mps2: f64, rng: &mut ChaCha8Rng) -> Self {
        let every = every_samples(p.rate_hz, period_s);
        let h = every as f64 * period_s;
        Imu {
            params: *p,
            every,
            h,
            g: g_mps2,
            gyro: Triad::new(p.gyro, h, rng),
            accel: Triad::new(p.accel, h, rng),
            prev: None,
            alpha: p.lowpass_hz.map(|f| 1.0 - (-std::f64::consts::TAU * f * h).exp()),
            filtered: None,
        }
    }

    /// Its values (what a filter tuned from its datasheet assumes).
    pub fn params(&self) -> &ImuParams {
        &self.params
    }

    /// The period of its readings, s.
    pub fn period_s(&self) -> f64 {
        self.h
    }

    /// The gyroscope's bias now (turn-on + random walk + instability), rad/s.
    pub fn gyro_bias(&self) -> [f64; 3] {
        self.gyro.bias()
    }

    /// The accelerometer's bias now, m/s^2.
    pub fn accel_bias(&self) -> [f64; 3] {
        self.accel.bias()
    }

    /// The true means over the period ending at `truth` (the first reading: the instantaneous
    /// body rates and the specific force of an unaccelerated start).
    pub fn true_means(&self, truth: &VehicleState) -> ([f64; 3], [f64; 3]) {
        let q = truth.attitude();
        let v = Vector3::from(truth.velocity_mps);
        let gz = Vector3::new(0.0, 0.0, self.g);
        match self.prev {
            None => (truth.body_rates().into(), q.inverse_transform_vector(&gz).into()),
            Some((q0, v0)) => {
                let turn = (q0.inverse() * q).scaled_axis();
                let mid = q0 * UnitQuaternion::from_scaled_axis(turn * 0.5);
                let f = mid.inverse_transform_vector(&((v - v0) / self.h + gz));
                ((turn / self.h).into(), f.into())
            }
        }
    }

    /// The reading at control sample k, where one is taken there.
    pub fn read(&mut self, k: usize, truth: &VehicleState, rng: &mut ChaCha8Rng) -> Option<ImuReading> {
        if !k.is_multiple_of(self.every) {
            return None;
        }
        let (w, f) = self.true_means(truth);
        self.prev = Some((truth.attitude(), Vector3::from(truth.velocity_mps)));
        let (mut gy, mut ac) = (self.gyro.read(w, rng), self.accel.read(f, rng));
        if let Some(a) = self.alpha {
            let (g0, a0) = self.filtered.unwrap_or((gy, ac));
            gy = std::array::from_fn(|i| g0[i] + a * (gy[i] - g0[i]));
            ac = std::array::from_fn(|i| a0[i] + a * (ac[i] - a0[i]));
            self.filtered = Some((gy, ac));
        }
        Some(ImuReading { gyro_radps: gy, accel_mps2: ac, period_s: self.h })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Overlapping Allan deviation of `y` (sampled every `h`) at cluster time m h.
    fn allan(y: &[f64], m: usize) -> f64 {
        let mut c = vec![0.0; y.len() + 1];
        for (i, v) in y.iter().enumerate() {
            c[i + 1] = c[i] + v;
        }
        let n = y.len();
        let mut s = 0.0;
        let mut count = 0.0;
        for k in 0..=(n - 2 * m) {
            let a = (c[k + m] - c[k]) / m as f64;
            let b = (c[k + 2 * m] - c[k + m]) / m as f64;
            s += (b - a) * (b - a);
            count += 1.0;
        }
        (s / (2.0 * count)).sqrt()
    }

    /// A stationary IMU's gyro x and accel z readings over `secs` at `h`.
    fn stationary(p: ImuParams, h: f64, secs: f64, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut imu = Imu::new(&p, h, 9.81, &mut rng);
        let at_rest = VehicleState::at_rest([0.0; 3]);
        let n = (secs / h) as usize;
        let (mut g, mut a) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..n {
            let r = imu.read(k, &at_rest, &mut rng).unwrap();
            g.push(r.gyro_radps[0]);
            a.push(r.accel_mps2[2]);
        }
        (g, a)
    }

    fn triad(noise_density: f64, bias_random_walk: f64, bias_instability: f64, t_c: f64) -> InertialNoise {
        InertialNoise {
            noise_density,
            bias_random_walk,
            bias_instability,
            bias_correlation_s: t_c,
            ..Default::default()
        }
    }

    /// IEEE 952's slopes: white noise sigma(tau) = N / sqrt(tau) (read at tau = 1 s: N), rate
    /// random walk sigma(tau) = K sqrt(tau / 3), each recovered within 10 % from a stationary
    /// record (one hour at 100 Hz).
    #[test]
    fn a_stationary_imus_allan_deviation_recovers_its_noise_density_and_random_walk() {
        let (n_g, k_g, n_a, k_a) = (2.4e-4, 3e-6, 1.7e-3, 4e-5);
        let p = ImuParams {
            rate_hz: 100.0,
            lowpass_hz: None,
            gyro: triad(n_g, 0.0, 0.0, 0.0),
            accel: triad(n_a, 0.0, 0.0, 0.0),
        };
        let (g, a) = stationary(p, 0.01, 3600.0, 1);
        for (y, n) in [(&g, n_g), (&a, n_a)] {
            let got = allan(y, 100);
            eprintln!("white noise: sigma(1 s) / N = {:.4}", got / n);
            assert!((got / n - 1.0).abs() < 0.1, "white noise: sigma(1 s) {got:e} against N {n:e}");
        }
        // The random walk dominates at long tau: white noise as small as a real one's bias
        // would mask it, so this record has the walk alone.
        let p = ImuParams {
            rate_hz: 100.0,
            lowpass_hz: None,
            gyro: triad(0.0, k_g, 0.0, 0.0),
            accel: triad(0.0, k_a, 0.0, 0.0),
        };
        let (g, a) = stationary(p, 0.01, 3600.0, 2);
        for (y, k) in [(&g, k_g), (&a, k_a)] {
            let tau = 30.0;
            let got = allan(y, 3000);
            let want = k * (tau / 3.0f64).sqrt();
            eprintln!("random walk: sigma(30 s) / (K sqrt(10 s)) = {:.4}", got / want);
            assert!((got / want - 1.0).abs() < 0.1, "random walk: sigma(30 s) {got:e} against {want:e}");
        }
    }

    /// A Gauss-Markov bias of variance q^2 and correlation time T: its Allan variance is
    /// (q T / tau)^2 (2 tau / T - 3 + 4 e^(-tau/T) - e^(-2 tau/T)) (from its autocovariance
    /// q^2 e^(-|s|/T)), peaking near 0.62 q at tau = 1.9 T; recovered within 10 % at tau = T/2,
    /// T and 2 T; also the datasheet bias instability of the BMI088 preset has its size.
    #[test]
    fn a_gauss_markov_bias_has_its_closed_form_allan_deviation() {
        let (q, t_c) = (1e-3, 2.0);
        let p = ImuParams {
            rate_hz: 100.0,
            lowpass_hz: None,
            gyro: triad(0.0, 0.0, q, t_c),
            accel: triad(0.0, 0.0, q, t_c),
        };
        let (g, a) = stationary(p, 0.01, 4000.0, 3);
        for y in [&g, &a] {
            for tau in [1.0, 2.0, 4.0] {
                let x: f64 = tau / t_c;
                let want = (q * t_c / tau) * (2.0 * x - 3.0 + 4.0 * (-x).exp() - (-2.0 * x).exp()).sqrt();
                let got = allan(y, (tau / 0.01) as usize);
                eprintln!("Gauss-Markov: sigma({tau} s) / closed form = {:.4}", got / want);
                assert!((got / want - 1.0).abs() < 0.1, "tau {tau}: {got:e} against {want:e}");
            }
        }
        let b = ImuPreset::Bmi088.params().gyro;
        assert!((b.bias_instability / (2.0 * DEG / 3600.0) - 1.0).abs() < 1e-12);
    }

    /// Noise-free, a reading is the true mean: a constant body rate and a constant acceleration
    /// are read back to rounding, and the first reading is the instantaneous one.
    #[test]
    fn a_noise_free_imu_reads_the_true_means() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let p = ImuConfig::default().resolved();
        let h = 1e-3;
        let mut imu = Imu::new(&p, h, 9.81, &mut rng);
        // Constant yaw rate 0.5 rad/s and acceleration (0.2, 0, 0) m/s^2, level.
        let state = |t: f64| {
            let mut s = VehicleState::at_rest([0.1 * t * t, 0.0, 1.0]);
            s.velocity_mps = [0.2 * t, 0.0, 0.0];
            s.euler_rad = [0.0, 0.0, 0.5 * t];
            s.euler_rate_radps = [0.0, 0.0, 0.5];
            s
        };
        for k in 0..2000 {
            let t = k as f64 * h;
            let r = imu.read(k, &state(t), &mut rng).unwrap();
            assert!((r.gyro_radps[2] - 0.5).abs() < 1e-9, "{k}: {:?}", r.gyro_radps);
            assert!((r.accel_mps2[2] - 9.81).abs() < 1e-9);
            if k > 0 {
                // Specific force in the body at the mid attitude: (0.2 cos psi_mid, -0.2 sin psi_mid).
                let psi = 0.5 * (t - 0.5 * h);
                assert!((r.accel_mps2[0] - 0.2 * psi.cos()).abs() < 1e-9, "{k}: {:?}", r.accel_mps2);
                assert!((r.accel_mps2[1] + 0.2 * psi.sin()).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn presets_and_overrides_resolve_and_bad_terms_name_their_key() {
        let c: ImuConfig = toml::from_str("preset = \"bmi088\"\n[gyro]\nnoise_density = 1e-3\n").unwrap();
        let p = c.resolved();
        assert_eq!(p.gyro.noise_density, 1e-3);
        assert_eq!(p.accel.noise_density, 175e-6 * G0);
        let c: ImuConfig = toml::from_str("[accel]\nbias_instability = 1e-3\n").unwrap();
        assert_eq!(c.validate().unwrap_err().key, "accel.bias_correlation_s");
        let c: ImuConfig = toml::from_str("[gyro]\nnoise_density = -1\n").unwrap();
        assert_eq!(c.validate().unwrap_err().key, "gyro.noise_density");
    }
}
