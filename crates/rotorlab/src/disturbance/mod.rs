//! Disturbances and unmodelled factors, each a scenario entry, several at once, seeded and
//! deterministic: the paper's additive sine (generalised), wind (constant, ramp, gust, Dryden),
//! payload change, loss of rotor effectiveness, parametric mismatch, sensing (noise, bias,
//! delay) and actuation limits.
//!
//! `Disturbance` is the scenario's description; `Environment` is one flight's runtime (random
//! streams, filter states, the measurement delay line). Events (payload, rotor loss) take effect
//! at the first control sample at or after their time; turbulence is held over each period.

pub mod sine;
pub mod wind;

pub use sine::{Channel, SineDisturbance};
pub use wind::WindConfig;

use crate::plant::{Command, VehicleState};
use crate::vehicle::VehicleParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// A payload picked up (positive fractions) or dropped (negative) at `time_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadChange {
    pub time_s: f64,
    /// Change of mass as a fraction of the nominal (0.5: +50%).
    pub mass_fraction: f64,
    /// Change of the principal inertias as a fraction; absent: the mass fraction.
    #[serde(default)]
    pub inertia_fraction: Option<f64>,
    /// Shift of the centre of mass in the body frame, m (rigid body only).
    #[serde(default)]
    pub com_offset_m: [f64; 3],
}

/// Rotor `rotor` (1..4) delivers `effectiveness` of its thrust and drag torque from `time_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotorLoss {
    pub rotor: usize,
    pub effectiveness: f64,
    #[serde(default)]
    pub time_s: f64,
}

/// The controller's nominal parameters differ from the plant's by these fractions.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    pub mass_fraction: f64,
    pub inertia_fraction: f64,
    pub arm_fraction: f64,
}

/// Sensor errors: white noise (standard deviations), constant biases, and a delay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensing {
    pub position_noise_m: f64,
    pub velocity_noise_mps: f64,
    pub attitude_noise_rad: f64,
    pub rate_noise_radps: f64,
    pub position_bias_m: [f64; 3],
    pub attitude_bias_rad: [f64; 3],
    /// Measurement delay, s (rounded to whole control periods).
    pub delay_s: f64,
}

impl Sensing {
    /// White noise of `position_m` on position and velocity (m, m/s) and `attitude_rad` on the
    /// angles, twice that on the rates (rad/s); no bias, no delay.
    pub fn white_noise(position_m: f64, attitude_rad: f64) -> Self {
        Self {
            position_noise_m: position_m,
            velocity_noise_mps: position_m,
            attitude_noise_rad: attitude_rad,
            rate_noise_radps: 2.0 * attitude_rad,
            ..Self::default()
        }
    }
}

/// Actuator limits applied to the command (0: no limit).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuation {
    pub max_thrust_n: f64,
    pub max_tau_phi_n: f64,
    pub max_tau_theta_n: f64,
    pub max_tau_psi_nm: f64,
}

/// Everything that disturbs the flight, composed. Scenario key `[disturbance]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// Seed of every random stream (turbulence, sensor noise).
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub sine: Vec<SineDisturbance>,
    #[serde(default)]
    pub wind: Vec<WindConfig>,
    #[serde(default)]
    pub payload: Vec<PayloadChange>,
    #[serde(default)]
    pub rotor_loss: Vec<RotorLoss>,
    #[serde(default)]
    pub mismatch: Option<Mismatch>,
    #[serde(default)]
    pub sensing: Option<Sensing>,
    #[serde(default)]
    pub actuation: Option<Actuation>,
}

impl Disturbance {
    pub fn none() -> Self {
        Self::default()
    }

    /// The paper's disturbance: 1.5 sin(t) on z'', phi'', theta'', psi''.
    pub fn paper() -> Self {
        Self { sine: vec![SineDisturbance::paper()], ..Self::default() }
    }

    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    /// The paper's additive accelerations alone (tests and simple callers).
    pub fn channel_accel(&self, t: f64) -> [f64; 4] {
        let mut d = [0.0; 4];
        for s in &self.sine {
            s.add_to(t, &mut d);
        }
        d
    }

    /// The controller's nominal parameters under the mismatch entry.
    pub fn nominal_for_controller(&self, nominal: VehicleParams) -> VehicleParams {
        match self.mismatch {
            None => nominal,
            Some(m) => VehicleParams {
                mass_kg: nominal.mass_kg * (1.0 + m.mass_fraction),
                ixx: nominal.ixx * (1.0 + m.inertia_fraction),
                iyy: nominal.iyy * (1.0 + m.inertia_fraction),
                izz: nominal.izz * (1.0 + m.inertia_fraction),
                arm_m: nominal.arm_m * (1.0 + m.arm_fraction),
                ..nominal
            },
        }
    }

    /// Range checks: (table, key, message).
    pub fn validate(&self) -> Result<(), (&'static str, &'static str, String)> {
        for s in &self.sine {
            s.validate().map_err(|(k, m)| ("disturbance.sine", k, m))?;
        }
        for w in &self.wind {
            w.validate().map_err(|(k, m)| ("disturbance.wind", k, m))?;
        }
        for p in &self.payload {
            if !(p.time_s.is_finite() && p.time_s >= 0.0) {
                return Err(("disturbance.payload", "time_s", format!("{} must be >= 0", p.time_s)));
            }
            if !(p.mass_fraction.is_finite() && p.mass_fraction > -0.9) {
                return Err((
                    "disturbance.payload",
                    "mass_fraction",
                    format!("{} must be > -0.9 (a vehicle cannot lose its own mass)", p.mass_fraction),
                ));
            }
            if let Some(f) = p.inertia_fraction {
                if !(f.is_finite() && f > -0.9) {
                    return Err(("disturbance.payload", "inertia_fraction", format!("{f} must be > -0.9")));
                }
            }
            if p.com_offset_m.iter().any(|v| !v.is_finite()) {
                return Err(("disturbance.payload", "com_offset_m", "must be finite".into()));
            }
        }
        for r in &self.rotor_loss {
            if !(1..=4).contains(&r.rotor) {
                return Err(("disturbance.rotor_loss", "rotor", format!("{} must be 1, 2, 3 or 4", r.rotor)));
            }
            if !(r.effectiveness.is_finite() && (0.0..=1.0).contains(&r.effectiveness)) {
                return Err((
                    "disturbance.rotor_loss",
                    "effectiveness",
                    format!("{} must lie in [0, 1]", r.effectiveness),
                ));
            }
            if !(r.time_s.is_finite() && r.time_s >= 0.0) {
                return Err(("disturbance.rotor_loss", "time_s", format!("{} must be >= 0", r.time_s)));
            }
        }
        if let Some(m) = self.mismatch {
            for (k, v) in [
                ("mass_fraction", m.mass_fraction),
                ("inertia_fraction", m.inertia_fraction),
                ("arm_fraction", m.arm_fraction),
            ] {
                if !(v.is_finite() && v > -0.9) {
                    return Err(("disturbance.mismatch", k, format!("{v} must be > -0.9")));
                }
            }
        }
        if let Some(s) = self.sensing {
            for (k, v) in [
                ("position_noise_m", s.position_noise_m),
                ("velocity_noise_mps", s.velocity_noise_mps),
                ("attitude_noise_rad", s.attitude_noise_rad),
                ("rate_noise_radps", s.rate_noise_radps),
                ("delay_s", s.delay_s),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(("disturbance.sensing", k, format!("{v} must be >= 0")));
                }
            }
            if s.position_bias_m.iter().chain(&s.attitude_bias_rad).any(|v| !v.is_finite()) {
                return Err(("disturbance.sensing", "position_bias_m", "biases must be finite".into()));
            }
        }
        if let Some(a) = self.actuation {
            for (k, v) in [
                ("max_thrust_n", a.max_thrust_n),
                ("max_tau_phi_n", a.max_tau_phi_n),
                ("max_tau_theta_n", a.max_tau_theta_n),
                ("max_tau_psi_nm", a.max_tau_psi_nm),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(("disturbance.actuation", k, format!("{v} must be >= 0 (0: no limit)")));
                }
            }
        }
        Ok(())
    }
}

/// The plant's physical state under the payload entries at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadState {
    pub mass_scale: f64,
    pub inertia_scale: f64,
    pub com_offset_m: [f64; 3],
}

impl Default for PayloadState {
    fn default() -> Self {
        Self { mass_scale: 1.0, inertia_scale: 1.0, com_offset_m: [0.0; 3] }
    }
}

/// One flight's disturbance runtime.
#[derive(Debug, Clone)]
pub struct Environment {
    pub cfg: Disturbance,
    rng: ChaCha8Rng,
    dryden: Vec<wind::Dryden>,
    delay: VecDeque<VehicleState>,
    delay_samples: usize,
    /// State of the current control period (set by `begin_sample`).
    payload_now: PayloadState,
    rotors_now: [f64; 4],
}

impl Environment {
    pub fn new(cfg: &Disturbance, control_period_s: f64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let dryden = cfg
            .wind
            .iter()
            .filter_map(|w| match w {
                WindConfig::Dryden { mean_mps, w20_mps, altitude_m, start_s } => {
                    Some(wind::Dryden::new(*mean_mps, *w20_mps, *altitude_m, *start_s, control_period_s, &mut rng))
                }
                _ => None,
            })
            .collect();
        let delay_samples = cfg.sensing.map(|s| (s.delay_s / control_period_s).round() as usize).unwrap_or(0);
        let mut env = Self {
            cfg: cfg.clone(),
            rng,
            dryden,
            delay: VecDeque::with_capacity(delay_samples + 1),
            delay_samples,
            payload_now: PayloadState::default(),
            rotors_now: [1.0; 4],
        };
        env.begin_sample(0.0);
        env
    }

    /// No disturbance at all.
    pub fn calm() -> Self {
        Self::new(&Disturbance::none(), 1.0)
    }

    /// Called once per control sample before the plant advances from t: steps the turbulence and
    /// settles the events.
    pub fn begin_sample(&mut self, t: f64) {
        for d in &mut self.dryden {
            d.step(t, &mut self.rng);
        }
        let mut p = PayloadState::default();
        for c in self.cfg.payload.iter().filter(|c| t + 1e-12 >= c.time_s) {
            p.mass_scale += c.mass_fraction;
            p.inertia_scale += c.inertia_fraction.unwrap_or(c.mass_fraction);
            for i in 0..3 {
                p.com_offset_m[i] += c.com_offset_m[i];
            }
        }
        self.payload_now = p;
        let mut r = [1.0; 4];
        for l in self.cfg.rotor_loss.iter().filter(|l| t + 1e-12 >= l.time_s) {
            r[l.rotor - 1] *= l.effectiveness;
        }
        self.rotors_now = r;
    }

    /// Additive channel accelerations (z, phi, theta, psi) at t.
    #[inline]
    pub fn channel_accel(&self, t: f64) -> [f64; 4] {
        self.cfg.channel_accel(t)
    }

    /// Wind velocity at t, world frame, m/s: deterministic entries plus held turbulence.
    #[inline]
    pub fn wind(&self, t: f64) -> [f64; 3] {
        let mut w = [0.0; 3];
        let parts = self.cfg.wind.iter().map(|c| c.deterministic(t)).chain(self.dryden.iter().map(|d| d.held));
        for p in parts {
            for (wi, pi) in w.iter_mut().zip(p) {
                *wi += pi;
            }
        }
        w
    }

    pub fn has_wind(&self) -> bool {
        !self.cfg.wind.is_empty()
    }

    pub fn payload(&self) -> PayloadState {
        self.payload_now
    }

    /// Effectiveness of each rotor now, in [0, 1].
    pub fn rotor_effectiveness(&self) -> [f64; 4] {
        self.rotors_now
    }

    /// What the sensors report for the true state at this sample (noise, bias, delay). Only the
    /// controller sees it; the plant keeps the truth.
    pub fn measure(&mut self, truth: &VehicleState) -> VehicleState {
        let Some(s) = self.cfg.sensing else { return *truth };
        let mut m = *truth;
        let mut n = |sd: f64| if sd > 0.0 { sd * self.rng.sample::<f64, _>(StandardNormal) } else { 0.0 };
        for i in 0..3 {
            m.position_m[i] += s.position_bias_m[i] + n(s.position_noise_m);
            m.velocity_mps[i] += n(s.velocity_noise_mps);
            m.euler_rad[i] += s.attitude_bias_rad[i] + n(s.attitude_noise_rad);
            m.euler_rate_radps[i] += n(s.rate_noise_radps);
        }
        if self.delay_samples == 0 {
            return m;
        }
        self.delay.push_back(m);
        if self.delay.len() > self.delay_samples + 1 {
            self.delay.pop_front();
        }
        // Until the line fills, the oldest measurement (the first) stands in.
        *self.delay.front().unwrap_or(&m)
    }

    /// The command after the actuator limits.
    pub fn saturate(&self, c: Command) -> Command {
        let Some(a) = self.cfg.actuation else { return c };
        let lim = |v: f64, m: f64| if m > 0.0 { v.clamp(-m, m) } else { v };
        Command {
            thrust_n: if a.max_thrust_n > 0.0 { c.thrust_n.clamp(0.0, a.max_thrust_n) } else { c.thrust_n },
            tau_phi_n: lim(c.tau_phi_n, a.max_tau_phi_n),
            tau_theta_n: lim(c.tau_theta_n, a.max_tau_theta_n),
            tau_psi_nm: lim(c.tau_psi_nm, a.max_tau_psi_nm),
        }
    }
}
