//! Mahony's explicit complementary filter (`estimator.kind = "mahony"`; Mahony, Hamel,
//! Pflimlin, IEEE TAC 53(5), 2008, eqs 32-34), the attitude filter of the Crazyflie's and many
//! hobby firmwares, with a Kalman filter per world axis for position and velocity:
//!
//!   w_mes = sum_i k_i v_i x v^_i,                                               (eq. 32c)
//!   q' = q (x) Exp((w_m - b^ + k_P w_mes) h),  b^' = b^ - k_I w_mes h,          (eqs 32a-b)
//!
//! v the measured directions in the body (the accelerometer's, taken as "up": at hover and in
//! steady flight a quadrotor's accelerometer reads its thrust, so this is the filter's known
//! weakness under sustained acceleration; the reading is used only while its norm is within
//! `accel_gate` of g), the magnetometer's horizontal heading (its error about world z mapped to
//! the body), v^ their estimates from q. Translation: per world axis (p, v) driven by the
//! rotated accelerometer R f - g e_z and corrected by the position (and velocity) fixes
//! (`super::AxisFilter`).

use super::{AxisFilter, Estimate};
use crate::error::{non_negative, FieldError};
use crate::sensors::{Readings, Sensors};
use crate::state::VehicleState;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Mahony's gains (`[estimator]` with `kind = "mahony"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MahonyConfig {
    /// Proportional gain k_P, rad/s per unit of direction error (default 0.8: the Crazyflie's
    /// `twoKp` = 2 x 0.4).
    pub kp: f64,
    /// Integral gain k_I, 1/s (default 0.002: the Crazyflie's `twoKi` = 2 x 0.001).
    pub ki: f64,
    /// The accelerometer's direction is used while | |f| - g | < accel_gate g (default 0.1).
    pub accel_gate: f64,
    /// Weight of the magnetometer's heading error (default 1).
    pub mag_weight: f64,
    /// Acceleration noise density the translational filter assumes, m/s^2/sqrt(Hz) (default:
    /// the accelerometer's, at least 0.05: the filter also absorbs its attitude error).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel_noise_density: Option<f64>,
}

impl Default for MahonyConfig {
    fn default() -> Self {
        MahonyConfig { kp: 0.8, ki: 0.002, accel_gate: 0.1, mag_weight: 1.0, accel_noise_density: None }
    }
}

impl MahonyConfig {
    /// Range checks; keys relative to `[estimator]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        non_negative("kp", self.kp)?;
        non_negative("ki", self.ki)?;
        non_negative("accel_gate", self.accel_gate)?;
        non_negative("mag_weight", self.mag_weight)?;
        if let Some(n) = self.accel_noise_density {
            crate::error::positive("accel_noise_density", n)?;
        }
        Ok(())
    }
}

/// One flight's Mahony filter.
#[derive(Debug, Clone)]
pub struct Mahony {
    c: MahonyConfig,
    q: UnitQuaternion<f64>,
    bias: Vector3<f64>,
    gyro: Vector3<f64>,
    axes: [AxisFilter; 3],
    accel_q: f64,
    position_r: [f64; 3],
    velocity_r: [f64; 3],
    g: f64,
    period_s: f64,
    field: Option<Vector3<f64>>,
}

impl Mahony {
    /// Aligned at `truth`, with a zero bias estimate.
    pub fn new(c: &MahonyConfig, truth: &VehicleState, s: &Sensors, g_mps2: f64) -> Self {
        let imu = s.imu().map(|i| *i.params());
        let pos = s.position().copied();
        let n = c.accel_noise_density.unwrap_or(imu.map_or(0.0, |i| i.accel.noise_density).max(0.05));
        let position_r = pos.map_or([1e-4; 3], |p| p.position_noise_m).map(|s| s.max(1e-4).powi(2));
        let velocity_r = pos.and_then(|p| p.velocity_noise_mps).unwrap_or([1e-3; 3]).map(|s| s.max(1e-3).powi(2));
        Mahony {
            c: *c,
            q: truth.attitude(),
            bias: Vector3::zeros(),
            gyro: truth.body_rates(),
            axes: std::array::from_fn(|i| AxisFilter::new(truth.position_m[i], truth.velocity_mps[i], 0.01, 0.01)),
            accel_q: n * n,
            position_r,
            velocity_r,
            g: g_mps2,
            period_s: s.period_s(),
            field: s.mag().map(|m| m.field_world().into()),
        }
    }

    /// The estimate now.
    pub fn estimate(&self) -> Estimate {
        Estimate {
            position_m: Vector3::from(std::array::from_fn(|i| self.axes[i].p)),
            velocity_mps: Vector3::from(std::array::from_fn(|i| self.axes[i].v)),
            attitude: self.q,
            body_rates_radps: self.gyro - self.bias,
        }
    }

    /// Sample k's readings.
    pub fn step(&mut self, k: usize, r: &Readings) {
        let t = k as f64 * self.period_s;
        if let Some(imu) = &r.imu {
            let w_m = Vector3::from(imu.gyro_radps);
            self.gyro = w_m;
            if k > 0 {
                let h = imu.period_s;
                let f = Vector3::from(imu.accel_mps2);
                let mut w_mes = Vector3::zeros();
                let norm = f.norm();
                if norm > 0.0 && (norm - self.g).abs() < self.c.accel_gate * self.g {
                    let up = self.q.inverse_transform_vector(&Vector3::z());
                    w_mes += (f / norm).cross(&up);
                }
                if let (Some(m), Some(field)) = (r.mag, self.field) {
                    let mw = self.q * Vector3::from(m);
                    if mw.x.hypot(mw.y) > 0.1 * field.x.abs() {
                        let err = -mw.y.atan2(mw.x);
                        w_mes += self.q.inverse_transform_vector(&Vector3::z()) * (self.c.mag_weight * err);
                    }
                }
                let mid = self.q * UnitQuaternion::from_scaled_axis((w_m - self.bias) * (0.5 * h));
                let q1 = self.q * UnitQuaternion::from_scaled_axis((w_m - self.bias + w_mes * self.c.kp) * h);
                self.q = UnitQuaternion::new_normalize(*q1.quaternion());
                self.bias -= w_mes * (self.c.ki * h);
                let a = mid * f - Vector3::new(0.0, 0.0, self.g);
                for (i, ax) in self.axes.iter_mut().enumerate() {
                    ax.predict(a[i], h, self.accel_q);
                }
            }
        }
        if let Some(fix) = &r.position {
            let tau = t - fix.measured_at_s;
            for (i, ax) in self.axes.iter_mut().enumerate() {
                ax.update(fix.position_m[i] + ax.v * tau, self.position_r[i], false);
                if let Some(v) = fix.velocity_mps {
                    ax.update(v[i], self.velocity_r[i], true);
                }
            }
        }
    }
}
