//! The error-state EKF (`estimator.kind = "ekf"`), after Sola (arXiv:1711.02508, 2017):
//! nominal state x = (p, v, q, b_a, b_g) (world position and velocity, attitude body to world,
//! the accelerometer's and gyroscope's biases), error state dx = (dp, dv, dtheta, db_a, db_g)
//! (15, dtheta local: q_true = q (x) Exp(dtheta)).
//!
//! Prediction, for each IMU reading (the means w_m, a_m over its period h):
//!   w = w_m - b_g, f = a_m - b_a, q_mid = q (x) Exp(w h / 2),
//!   v' = v + (R(q_mid) f - g e_z) h,  p' = p + (v + v') h / 2,  q' = q (x) Exp(w h)   (Sola 5.4.1, 7.1)
//! with the readings' mean taken at the mid attitude, as `sensors::imu` defines them (so
//! noise-free readings of any constant-rate motion are integrated exactly). The error
//! transition (Sola eq. 269, with R at q_mid):
//!   dv' = dv - R [f]x dtheta h - R db_a h,  dtheta' = R(w h)^T dtheta - db_g h,
//!   dp' = dp + dv h + (dv' - dv) h / 2,  biases constant,
//! process noise from the densities: velocity N_a^2 h (position N_a^2 h^3 / 4, their
//! covariance N_a^2 h^2 / 2: the reading's noise is constant over its period), angle N_g^2 h,
//! bias random walks K_a^2 h, K_g^2 h.
//!
//! Updates (Sola 6.1-6.3): y = z - h(x), S = H P H^T + R, K = P H^T S^-1, P = (I - K H) P (I -
//! K H)^T + K R K^T (Joseph form), dx = K y injected (q <- q (x) Exp(dtheta)), then the reset
//! P <- G P G^T with G = I - [dtheta / 2]x on the angle block (Sola eq. 287). A position fix
//! measured tau before it arrives is compared with p - v tau (the fix moved forward by the
//! estimated velocity; PX4's EKF2 instead runs on a delayed horizon); a velocity fix is taken as
//! current. A heading from the magnetometer: the body field rotated by the estimate, whose
//! horizontal angle is the heading error (PX4's `EKF2_MAG_TYPE` = heading), H = e_z^T R on the
//! angle.
//!
//! Tuning: each noise defaults to the sensor's own value (a matched filter), floored (a filter
//! told a sensor is perfect locks onto its first estimate): densities 1e-5 rad/s/sqrt(Hz) and
//! 1e-4 m/s^2/sqrt(Hz), random walks 1e-7 rad/s^2/sqrt(Hz) and 1e-6 m/s^3/sqrt(Hz), position 1e-4
//! m, velocity 1e-3 m/s. The Gauss-Markov bias instability enters as the random walk of the
//! same short-term growth, q sqrt(2 / T_c).

use super::Estimate;
use crate::error::{non_negative, positive, FieldError};
use crate::sensors::{ImuReading, Readings, Sensors};
use crate::state::VehicleState;
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

type M15 = SMatrix<f64, 15, 15>;

/// The EKF's tuning (`[estimator]` with `kind = "ekf"`): every noise absent is the sensor's own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EkfConfig {
    /// Gyroscope white-noise density assumed, rad/s/sqrt(Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gyro_noise_density: Option<f64>,
    /// Accelerometer white-noise density assumed, m/s^2/sqrt(Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel_noise_density: Option<f64>,
    /// Gyroscope bias random walk assumed, rad/s^2/sqrt(Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gyro_bias_random_walk: Option<f64>,
    /// Accelerometer bias random walk assumed, m/s^3/sqrt(Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accel_bias_random_walk: Option<f64>,
    /// Position-fix noise assumed per axis, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position_noise_m: Option<[f64; 3]>,
    /// Velocity-fix noise assumed per axis, m/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_noise_mps: Option<[f64; 3]>,
    /// Barometer noise assumed, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baro_noise_m: Option<f64>,
    /// Magnetometer heading noise assumed, rad (default: the mag's noise over the cosine of its
    /// inclination).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_noise_rad: Option<f64>,
    /// Initial standard deviation of position, m (default 0.01).
    pub initial_position_sd_m: f64,
    /// Of velocity, m/s (default 0.01).
    pub initial_velocity_sd_mps: f64,
    /// Of attitude, rad (default 0.01).
    pub initial_attitude_sd_rad: f64,
    /// Of the gyro bias, rad/s (default: the IMU's turn-on bias, at least 1e-4).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_gyro_bias_sd_radps: Option<f64>,
    /// Of the accelerometer bias, m/s^2 (default: the IMU's turn-on bias, at least 1e-3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_accel_bias_sd_mps2: Option<f64>,
}

impl Default for EkfConfig {
    fn default() -> Self {
        EkfConfig {
            gyro_noise_density: None,
            accel_noise_density: None,
            gyro_bias_random_walk: None,
            accel_bias_random_walk: None,
            position_noise_m: None,
            velocity_noise_mps: None,
            baro_noise_m: None,
            heading_noise_rad: None,
            initial_position_sd_m: 0.01,
            initial_velocity_sd_mps: 0.01,
            initial_attitude_sd_rad: 0.01,
            initial_gyro_bias_sd_radps: None,
            initial_accel_bias_sd_mps2: None,
        }
    }
}

impl EkfConfig {
    /// Range checks; keys relative to `[estimator]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let opt = |k: &str, v: Option<f64>| v.map_or(Ok(()), |v| positive(k, v));
        opt("gyro_noise_density", self.gyro_noise_density)?;
        opt("accel_noise_density", self.accel_noise_density)?;
        opt("gyro_bias_random_walk", self.gyro_bias_random_walk)?;
        opt("accel_bias_random_walk", self.accel_bias_random_walk)?;
        opt("baro_noise_m", self.baro_noise_m)?;
        opt("heading_noise_rad", self.heading_noise_rad)?;
        opt("initial_gyro_bias_sd_radps", self.initial_gyro_bias_sd_radps)?;
        opt("initial_accel_bias_sd_mps2", self.initial_accel_bias_sd_mps2)?;
        if let Some(p) = self.position_noise_m {
            crate::error::positive_each("position_noise_m", &p)?;
        }
        if let Some(v) = self.velocity_noise_mps {
            crate::error::positive_each("velocity_noise_mps", &v)?;
        }
        non_negative("initial_position_sd_m", self.initial_position_sd_m)?;
        non_negative("initial_velocity_sd_mps", self.initial_velocity_sd_mps)?;
        non_negative("initial_attitude_sd_rad", self.initial_attitude_sd_rad)
    }
}

/// The noises a filter runs with, after the defaults from the sensors.
#[derive(Debug, Clone, Copy)]
struct Noise {
    gyro: f64,
    accel: f64,
    gyro_walk: f64,
    accel_walk: f64,
    position: [f64; 3],
    velocity: [f64; 3],
    baro: f64,
    heading: f64,
}

/// The bias random walk a filter assumes for a triad: K, or the Gauss-Markov instability's
/// short-term growth q sqrt(2 / T_c) where larger.
pub(crate) fn effective_walk(n: &crate::sensors::InertialNoise) -> f64 {
    let gm = if n.bias_instability > 0.0 { n.bias_instability * (2.0 / n.bias_correlation_s).sqrt() } else { 0.0 };
    n.bias_random_walk.max(gm)
}

impl Noise {
    fn of(c: &EkfConfig, s: &Sensors) -> Self {
        let imu = s.imu().map(|i| *i.params());
        let pos = s.position().copied();
        Noise {
            gyro: c.gyro_noise_density.unwrap_or(imu.map_or(0.0, |i| i.gyro.noise_density).max(1e-5)),
            accel: c.accel_noise_density.unwrap_or(imu.map_or(0.0, |i| i.accel.noise_density).max(1e-4)),
            gyro_walk: c.gyro_bias_random_walk.unwrap_or(imu.map_or(0.0, |i| effective_walk(&i.gyro)).max(1e-7)),
            accel_walk: c.accel_bias_random_walk.unwrap_or(imu.map_or(0.0, |i| effective_walk(&i.accel)).max(1e-6)),
            position: c.position_noise_m.unwrap_or(pos.map_or([0.0; 3], |p| p.position_noise_m).map(|v| v.max(1e-4))),
            velocity: c
                .velocity_noise_mps
                .unwrap_or(pos.and_then(|p| p.velocity_noise_mps).unwrap_or([0.0; 3]).map(|v| v.max(1e-3))),
            baro: c.baro_noise_m.unwrap_or(s.baro().map_or(0.0, |b| b.noise_m).max(1e-3)),
            heading: c
                .heading_noise_rad
                .unwrap_or(s.mag().map_or(0.0, |m| m.noise / m.inclination_rad.cos()).max(1e-3)),
        }
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// One flight's EKF.
#[derive(Debug, Clone)]
pub struct Ekf {
    p: Vector3<f64>,
    v: Vector3<f64>,
    q: UnitQuaternion<f64>,
    ba: Vector3<f64>,
    bg: Vector3<f64>,
    cov: M15,
    noise: Noise,
    g: f64,
    period_s: f64,
    /// The last gyro reading, rad/s.
    gyro: Vector3<f64>,
    /// The mag's world field, where fitted.
    field: Option<Vector3<f64>>,
}

impl Ekf {
    /// Aligned at `truth`, with zero bias estimates.
    pub fn new(c: &EkfConfig, truth: &VehicleState, s: &Sensors, g_mps2: f64) -> Self {
        let noise = Noise::of(c, s);
        let imu = s.imu().map(|i| *i.params());
        let sd_bg = c.initial_gyro_bias_sd_radps.unwrap_or(imu.map_or(0.0, |i| i.gyro.turn_on_bias).max(1e-4));
        let sd_ba = c.initial_accel_bias_sd_mps2.unwrap_or(imu.map_or(0.0, |i| i.accel.turn_on_bias).max(1e-3));
        let sds = [c.initial_position_sd_m, c.initial_velocity_sd_mps, c.initial_attitude_sd_rad, sd_ba, sd_bg];
        let cov = M15::from_diagonal(&SVector::<f64, 15>::from_fn(|i, _| sds[i / 3].max(1e-9).powi(2)));
        Ekf {
            p: truth.position_m.into(),
            v: truth.velocity_mps.into(),
            q: truth.attitude(),
            ba: Vector3::zeros(),
            bg: Vector3::zeros(),
            cov,
            noise,
            g: g_mps2,
            period_s: s.period_s(),
            gyro: truth.body_rates(),
            field: s.mag().map(|m| m.field_world().into()),
        }
    }

    /// The estimate now.
    pub fn estimate(&self) -> Estimate {
        Estimate { position_m: self.p, velocity_mps: self.v, attitude: self.q, body_rates_radps: self.gyro - self.bg }
    }

    /// The error state's covariance (dp, dv, dtheta, db_a, db_g).
    pub fn covariance(&self) -> &SMatrix<f64, 15, 15> {
        &self.cov
    }

    /// The bias estimates (accelerometer m/s^2, gyroscope rad/s).
    pub fn biases(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.ba, self.bg)
    }

    /// Sample k's readings: an IMU reading propagates (not at k = 0, where the aligned start
    /// takes only its rates), then each fix that arrived corrects.
    pub fn step(&mut self, k: usize, r: &Readings) {
        let t = k as f64 * self.period_s;
        if let Some(imu) = &r.imu {
            if k > 0 {
                self.predict(imu);
            }
            self.gyro = imu.gyro_radps.into();
        }
        if let Some(fix) = &r.position {
            let z = Vector3::from(fix.position_m) + self.v * (t - fix.measured_at_s);
            let mut h = SMatrix::<f64, 3, 15>::zeros();
            h.fixed_view_mut::<3, 3>(0, 0).copy_from(&Matrix3::identity());
            let rm = Matrix3::from_diagonal(&Vector3::from(self.noise.position.map(|s| s * s)));
            self.correct(z - self.p, h, rm);
            if let Some(vz) = fix.velocity_mps {
                let mut h = SMatrix::<f64, 3, 15>::zeros();
                h.fixed_view_mut::<3, 3>(0, 3).copy_from(&Matrix3::identity());
                let rm = Matrix3::from_diagonal(&Vector3::from(self.noise.velocity.map(|s| s * s)));
                self.correct(Vector3::from(vz) - self.v, h, rm);
            }
        }
        if let Some(z) = r.baro_m {
            let mut h = SMatrix::<f64, 1, 15>::zeros();
            h[(0, 2)] = 1.0;
            let b = self.noise.baro;
            self.correct(SVector::<f64, 1>::new(z - self.p.z), h, SMatrix::<f64, 1, 1>::new(b * b));
        }
        if let (Some(m), Some(field)) = (r.mag, self.field) {
            let mw = self.q * Vector3::from(m);
            let (east, north) = (mw.y, mw.x);
            if east.hypot(north) > 0.1 * field.x.abs() {
                // The field points to world x: the estimate's heading is off by atan2(east, north).
                let y = -east.atan2(north);
                let rot = self.q.to_rotation_matrix();
                let mut h = SMatrix::<f64, 1, 15>::zeros();
                for j in 0..3 {
                    h[(0, 6 + j)] = rot[(2, j)];
                }
                let s = self.noise.heading;
                self.correct(SVector::<f64, 1>::new(y), h, SMatrix::<f64, 1, 1>::new(s * s));
            }
        }
    }

    fn predict(&mut self, imu: &ImuReading) {
        let h = imu.period_s;
        let w = Vector3::from(imu.gyro_radps) - self.bg;
        let f = Vector3::from(imu.accel_mps2) - self.ba;
        let turn = UnitQuaternion::from_scaled_axis(w * h);
        let mid = self.q * UnitQuaternion::from_scaled_axis(w * (0.5 * h));
        let rm = mid.to_rotation_matrix().into_inner();
        let v1 = self.v + (rm * f - Vector3::new(0.0, 0.0, self.g)) * h;
        self.p += (self.v + v1) * (0.5 * h);
        self.v = v1;
        self.q = UnitQuaternion::new_normalize(*(self.q * turn).quaternion());
        // The error transition.
        let mut fx = M15::identity();
        let dv_dtheta = -rm * skew(&f) * h;
        let dv_dba = -rm * h;
        fx.fixed_view_mut::<3, 3>(0, 3).copy_from(&(Matrix3::identity() * h));
        fx.fixed_view_mut::<3, 3>(0, 6).copy_from(&(dv_dtheta * (0.5 * h)));
        fx.fixed_view_mut::<3, 3>(0, 9).copy_from(&(dv_dba * (0.5 * h)));
        fx.fixed_view_mut::<3, 3>(3, 6).copy_from(&dv_dtheta);
        fx.fixed_view_mut::<3, 3>(3, 9).copy_from(&dv_dba);
        fx.fixed_view_mut::<3, 3>(6, 6).copy_from(&turn.to_rotation_matrix().into_inner().transpose());
        fx.fixed_view_mut::<3, 3>(6, 12).copy_from(&(Matrix3::identity() * -h));
        let mut cov = fx * self.cov * fx.transpose();
        let n = &self.noise;
        let (qa, qg) = (n.accel * n.accel, n.gyro * n.gyro);
        for i in 0..3 {
            cov[(i, i)] += qa * h * h * h / 4.0;
            cov[(i, 3 + i)] += qa * h * h / 2.0;
            cov[(3 + i, i)] += qa * h * h / 2.0;
            cov[(3 + i, 3 + i)] += qa * h;
            cov[(6 + i, 6 + i)] += qg * h;
            cov[(9 + i, 9 + i)] += n.accel_walk * n.accel_walk * h;
            cov[(12 + i, 12 + i)] += n.gyro_walk * n.gyro_walk * h;
        }
        self.cov = (cov + cov.transpose()) * 0.5;
    }

    /// One update with innovation y, Jacobian h and noise r.
    fn correct<const M: usize>(&mut self, y: SVector<f64, M>, h: SMatrix<f64, M, 15>, r: SMatrix<f64, M, M>) {
        let pht = self.cov * h.transpose();
        let s = h * pht + r;
        let Some(si) = s.try_inverse() else { return };
        let k = pht * si;
        let dx = k * y;
        let ikh = M15::identity() - k * h;
        let cov = ikh * self.cov * ikh.transpose() + k * r * k.transpose();
        self.p += dx.fixed_rows::<3>(0);
        self.v += dx.fixed_rows::<3>(3);
        let dtheta: Vector3<f64> = dx.fixed_rows::<3>(6).into();
        self.q = UnitQuaternion::new_normalize(*(self.q * UnitQuaternion::from_scaled_axis(dtheta)).quaternion());
        self.ba += dx.fixed_rows::<3>(9);
        self.bg += dx.fixed_rows::<3>(12);
        // The reset (Sola eq. 287).
        let mut g = M15::identity();
        g.fixed_view_mut::<3, 3>(6, 6).copy_from(&(Matrix3::identity() - skew(&(dtheta * 0.5))));
        let cov = g * cov * g.transpose();
        self.cov = (cov + cov.transpose()) * 0.5;
    }
}
