//! Disturbances and unmodelled factors, each a scenario entry, several at once, seeded and
//! deterministic: the paper's additive sine (generalised), wind (constant, ramp, gust, Dryden),
//! payload change, loss of rotor effectiveness, parametric mismatch, sensing (noise, bias,
//! delay) and actuation limits.
//!
//! `Disturbance` is the scenario's description; `Environment` is one flight's runtime (random
//! streams, filter states, the measurement delay line). Events (payload, rotor loss) take effect
//! at the first control sample at or after their time; turbulence is held over each period.

pub mod environment;
pub mod sine;
pub mod wind;

pub use environment::Environment;
pub use sine::{Channel, SineDisturbance};
pub use wind::WindConfig;

use crate::error::{finite, non_negative, FieldError, Within};
use crate::state::Command;
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

/// A payload picked up (positive fractions) or dropped (negative) at `time_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadChange {
    /// When the change takes effect, s.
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
    /// Which rotor, 1..4 (numbering of docs/conventions.md).
    pub rotor: usize,
    /// Fraction of its thrust and drag torque the rotor still delivers, in [0, 1].
    pub effectiveness: f64,
    /// When the loss starts, s.
    #[serde(default)]
    pub time_s: f64,
}

/// The controller's nominal parameters differ from the plant's by these fractions.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    /// Controller's mass relative to the plant's, minus 1 (0.1: 10% heavier).
    pub mass_fraction: f64,
    /// Controller's principal inertias relative to the plant's, minus 1.
    pub inertia_fraction: f64,
    /// Controller's arm length relative to the plant's, minus 1.
    pub arm_fraction: f64,
}

/// Sensor errors: white noise (standard deviations), constant biases, and a delay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensing {
    /// Standard deviation of the position noise, m.
    pub position_noise_m: f64,
    /// Standard deviation of the velocity noise, m/s.
    pub velocity_noise_mps: f64,
    /// Standard deviation of the Euler-angle noise, rad.
    pub attitude_noise_rad: f64,
    /// Standard deviation of the Euler-angle-rate noise, rad/s.
    pub rate_noise_radps: f64,
    /// Constant position bias (x, y, z), m.
    pub position_bias_m: [f64; 3],
    /// Constant Euler-angle bias (phi, theta, psi), rad.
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
    /// Upper bound on the total thrust u_s, N (also clamped at 0 when set).
    pub max_thrust_n: f64,
    /// Bound on |tau_phi|, N.
    pub max_tau_phi_n: f64,
    /// Bound on |tau_theta|, N.
    pub max_tau_theta_n: f64,
    /// Bound on |tau_psi|, N m.
    pub max_tau_psi_nm: f64,
}

/// Everything that disturbs the flight, composed. Scenario key `[disturbance]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// Seed of every random stream (turbulence, sensor noise).
    #[serde(default)]
    pub seed: u64,
    /// Additive channel accelerations (`[[disturbance.sine]]`).
    #[serde(default)]
    pub sine: Vec<SineDisturbance>,
    /// Wind entries (`[[disturbance.wind]]`), summed.
    #[serde(default)]
    pub wind: Vec<WindConfig>,
    /// Payload changes (`[[disturbance.payload]]`).
    #[serde(default)]
    pub payload: Vec<PayloadChange>,
    /// Rotor failures (`[[disturbance.rotor_loss]]`).
    #[serde(default)]
    pub rotor_loss: Vec<RotorLoss>,
    /// Controller-plant parameter mismatch (`[disturbance.mismatch]`).
    #[serde(default)]
    pub mismatch: Option<Mismatch>,
    /// Sensor noise, bias and delay (`[disturbance.sensing]`).
    #[serde(default)]
    pub sensing: Option<Sensing>,
    /// Actuator limits on the command (`[disturbance.actuation]`).
    #[serde(default)]
    pub actuation: Option<Actuation>,
}

impl Disturbance {
    /// No disturbance at all (the default).
    pub fn none() -> Self {
        Self::default()
    }

    /// The paper's disturbance: 1.5 sin(t) on z'', phi'', theta'', psi''.
    pub fn paper() -> Self {
        Self { sine: vec![SineDisturbance::paper()], ..Self::default() }
    }

    /// True if this equals `none()`: no entries and seed 0.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    /// The additive channel accelerations (z, phi, theta, psi) of the sine entries at t.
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

    /// Range checks; keys relative to `[disturbance]`, with list indices (`wind[1].peak_mps`).
    pub fn validate(&self) -> Result<(), FieldError> {
        for (i, s) in self.sine.iter().enumerate() {
            s.validate().at("sine", i)?;
        }
        for (i, w) in self.wind.iter().enumerate() {
            w.validate().at("wind", i)?;
        }
        for (i, p) in self.payload.iter().enumerate() {
            p.validate().at("payload", i)?;
        }
        for (i, r) in self.rotor_loss.iter().enumerate() {
            r.validate().at("rotor_loss", i)?;
        }
        if let Some(m) = self.mismatch {
            m.validate().within("mismatch")?;
        }
        if let Some(s) = self.sensing {
            s.validate().within("sensing")?;
        }
        if let Some(a) = self.actuation {
            a.validate().within("actuation")?;
        }
        Ok(())
    }
}

/// A fraction of the nominal that must leave something of it: finite and > -0.9.
fn fraction(key: &str, v: f64, why: &str) -> Result<(), FieldError> {
    if v.is_finite() && v > -0.9 {
        Ok(())
    } else {
        Err(FieldError::new(key, format!("{v} must be > -0.9{why}")))
    }
}

impl PayloadChange {
    /// Range checks; keys relative to the entry.
    pub fn validate(&self) -> Result<(), FieldError> {
        non_negative("time_s", self.time_s)?;
        fraction("mass_fraction", self.mass_fraction, " (a vehicle cannot lose its own mass)")?;
        if let Some(f) = self.inertia_fraction {
            fraction("inertia_fraction", f, "")?;
        }
        for (i, v) in self.com_offset_m.iter().enumerate() {
            finite(&format!("com_offset_m[{i}]"), *v)?;
        }
        Ok(())
    }
}

impl RotorLoss {
    /// Range checks; keys relative to the entry.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(1..=4).contains(&self.rotor) {
            return Err(FieldError::new("rotor", format!("{} must be 1, 2, 3 or 4", self.rotor)));
        }
        if !(self.effectiveness.is_finite() && (0.0..=1.0).contains(&self.effectiveness)) {
            return Err(FieldError::new("effectiveness", format!("{} must lie in [0, 1]", self.effectiveness)));
        }
        non_negative("time_s", self.time_s)
    }
}

impl Mismatch {
    /// Range checks: every fraction finite and > -0.9.
    pub fn validate(&self) -> Result<(), FieldError> {
        fraction("mass_fraction", self.mass_fraction, "")?;
        fraction("inertia_fraction", self.inertia_fraction, "")?;
        fraction("arm_fraction", self.arm_fraction, "")
    }
}

impl Sensing {
    /// Range checks: noise and delay >= 0, biases finite.
    pub fn validate(&self) -> Result<(), FieldError> {
        non_negative("position_noise_m", self.position_noise_m)?;
        non_negative("velocity_noise_mps", self.velocity_noise_mps)?;
        non_negative("attitude_noise_rad", self.attitude_noise_rad)?;
        non_negative("rate_noise_radps", self.rate_noise_radps)?;
        non_negative("delay_s", self.delay_s)?;
        for i in 0..3 {
            finite(&format!("position_bias_m[{i}]"), self.position_bias_m[i])?;
            finite(&format!("attitude_bias_rad[{i}]"), self.attitude_bias_rad[i])?;
        }
        Ok(())
    }
}

impl Actuation {
    /// Range checks: every limit finite and >= 0.
    pub fn validate(&self) -> Result<(), FieldError> {
        for (k, v) in [
            ("max_thrust_n", self.max_thrust_n),
            ("max_tau_phi_n", self.max_tau_phi_n),
            ("max_tau_theta_n", self.max_tau_theta_n),
            ("max_tau_psi_nm", self.max_tau_psi_nm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FieldError::new(k, format!("{v} must be >= 0 (0: no limit)")));
            }
        }
        Ok(())
    }

    /// The limits that are set, as (thrust N, tau_phi N, tau_theta N, tau_psi N m): a field of
    /// 0 sets none. What the flight (`apply`) and the feasibility check both read.
    pub fn limits(&self) -> [Option<f64>; 4] {
        [self.max_thrust_n, self.max_tau_phi_n, self.max_tau_theta_n, self.max_tau_psi_nm]
            .map(|m| (m > 0.0).then_some(m))
    }

    /// The command after these limits (0: no limit; thrust never below 0 when limited).
    pub fn apply(&self, c: Command) -> Command {
        let [thrust, phi, theta, psi] = self.limits();
        let lim = |v: f64, m: Option<f64>| m.map_or(v, |m| v.clamp(-m, m));
        Command {
            thrust_n: thrust.map_or(c.thrust_n, |m| c.thrust_n.clamp(0.0, m)),
            tau_phi_n: lim(c.tau_phi_n, phi),
            tau_theta_n: lim(c.tau_theta_n, theta),
            tau_psi_nm: lim(c.tau_psi_nm, psi),
        }
    }
}
