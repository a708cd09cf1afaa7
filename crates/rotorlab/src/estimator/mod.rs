//! State estimation (`[estimator]`): what a controller sees when the vehicle flies on its sensors
//! (`crate::sensors`). `truth` (the default, and what a scenario without `[estimator]` flies): the
//! true state, through `disturbance.sensing` where given. `mahony`: Mahony's explicit
//! complementary attitude filter with gyro-bias estimation (Mahony, Hamel, Pflimlin, IEEE TAC
//! 53(5), 2008, eqs 32-34) and a Kalman filter per world axis for position and velocity.
//! `ekf`: an error-state extended Kalman filter on (p, v, q, b_a, b_g), IMU-driven prediction
//! and position, velocity, barometer and magnetometer-heading updates (Sola, "Quaternion
//! kinematics for the error-state Kalman filter", arXiv:1711.02508, 2017, sections 5-7).
//!
//! Both filters start aligned: at the first sample they take the true state (a vehicle that has
//! finished its alignment on the ground), with zero bias estimates. The kinds are matched in
//! this folder only.

pub mod ekf;
pub mod mahony;

pub use ekf::{Ekf, EkfConfig};
pub use mahony::{Mahony, MahonyConfig};

use crate::error::FieldError;
use crate::sensors::{Readings, Sensors, SensorsConfig};
use crate::state::{paper_euler, VehicleState};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// The scenario's `[estimator]`, chosen by `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EstimatorConfig {
    /// The true state (through `disturbance.sensing`).
    #[default]
    Truth,
    /// Mahony's complementary attitude filter and a linear Kalman filter per axis.
    Mahony(MahonyConfig),
    /// The error-state EKF.
    Ekf(EkfConfig),
}

impl EstimatorConfig {
    /// The kind's name (`estimator.kind`).
    pub fn name(&self) -> &'static str {
        match self {
            EstimatorConfig::Truth => "truth",
            EstimatorConfig::Mahony(_) => "mahony",
            EstimatorConfig::Ekf(_) => "ekf",
        }
    }

    /// Whether the controller sees an estimate (not the truth).
    pub fn estimates(&self) -> bool {
        !matches!(self, EstimatorConfig::Truth)
    }

    /// Checks against the sensors fitted; keys relative to the scenario (the estimator's own
    /// under `estimator.`, a missing sensor under `sensors.`).
    pub fn validate(&self, sensors: &SensorsConfig) -> Result<(), FieldError> {
        let need = |what: &str, key: &str, why: &str| {
            FieldError::new(key, format!("estimator.kind = \"{}\" needs {what}: {why}", self.name()))
        };
        if !self.estimates() {
            return Ok(());
        }
        if sensors.imu.is_none() {
            return Err(need("an IMU", "sensors.imu", "add [sensors.imu] (e.g. preset = \"bmi088\")"));
        }
        if sensors.position.is_none() {
            return Err(need(
                "a position source",
                "sensors.position",
                "without fixes position and heading drift; add [sensors.position] (e.g. preset = \"mocap\")",
            ));
        }
        match self {
            EstimatorConfig::Truth => Ok(()),
            EstimatorConfig::Mahony(c) => c.validate().map_err(|e| e.within("estimator")),
            EstimatorConfig::Ekf(c) => c.validate().map_err(|e| e.within("estimator")),
        }
    }
}

/// A filter's estimate: position, velocity, attitude, body rates (gyro less its bias estimate).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// World position, m.
    pub position_m: Vector3<f64>,
    /// World velocity, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Attitude, body to world.
    pub attitude: UnitQuaternion<f64>,
    /// Body rates, rad/s.
    pub body_rates_radps: Vector3<f64>,
}

impl Estimate {
    /// The estimate of the true state `s` itself.
    pub fn of(s: &VehicleState) -> Self {
        Estimate {
            position_m: s.position_m.into(),
            velocity_mps: s.velocity_mps.into(),
            attitude: s.attitude(),
            body_rates_radps: s.body_rates(),
        }
    }

    /// In the paper's convention, as a controller reads it.
    pub fn state(&self) -> VehicleState {
        let (euler_rad, euler_rate_radps) = paper_euler(&self.attitude, &self.body_rates_radps);
        VehicleState {
            position_m: self.position_m.into(),
            velocity_mps: self.velocity_mps.into(),
            euler_rad,
            euler_rate_radps,
        }
    }
}

/// A running filter.
#[derive(Debug, Clone)]
enum Filter {
    Mahony(Box<Mahony>),
    Ekf(Box<Ekf>),
}

/// One flight's onboard computer: its sensors and estimator (what the loop asks for the
/// controller's view) and the delay from a sample to its command reaching the actuators.
#[derive(Debug, Clone)]
pub struct Avionics {
    sensors: Sensors,
    cfg: EstimatorConfig,
    filter: Option<Filter>,
    shown: VehicleState,
    /// Commands computed and not yet applied (`delay` of them once full).
    pending: std::collections::VecDeque<crate::state::Command>,
    delay: usize,
}

impl Avionics {
    /// The sensors and estimator of a flight of control period `period_s`, seeded by `seed`, in
    /// gravity `g_mps2`. Validated configurations only (`EstimatorConfig::validate`).
    pub fn new(sensors: &SensorsConfig, estimator: &EstimatorConfig, period_s: f64, seed: u64, g_mps2: f64) -> Self {
        Avionics {
            sensors: Sensors::new(sensors, period_s, seed, g_mps2),
            cfg: *estimator,
            filter: None,
            shown: VehicleState::default(),
            pending: std::collections::VecDeque::new(),
            delay: 0,
        }
    }

    /// With the commands reaching the actuators `delay_s` after their sample (whole control
    /// periods, `period_s`); until the first arrives, the first command is held.
    pub fn with_delay(mut self, delay_s: f64, period_s: f64) -> Self {
        self.delay = (delay_s / period_s).round() as usize;
        self.pending = std::collections::VecDeque::with_capacity(self.delay + 1);
        self
    }

    /// The command the actuators receive at this sample, for the one just computed: the one of
    /// `delay` samples ago (the first command until then).
    pub fn delayed(&mut self, computed: crate::state::Command) -> crate::state::Command {
        if self.delay == 0 {
            return computed;
        }
        self.pending.push_back(computed);
        if self.pending.len() > self.delay + 1 {
            self.pending.pop_front();
        }
        *self.pending.front().unwrap_or(&computed)
    }

    /// Whether the controller sees an estimate (else the truth, through `disturbance.sensing`).
    pub fn estimates(&self) -> bool {
        self.cfg.estimates()
    }

    /// The sensors.
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// Sample k: the sensors read the true state and the estimator takes their readings; returns
    /// the readings. `view` is then the estimate.
    pub fn step(&mut self, k: usize, truth: &VehicleState) -> Readings {
        let r = self.sensors.read(k, truth);
        if self.filter.is_none() {
            let g = self.sensors.gravity_mps2();
            self.filter = match self.cfg {
                EstimatorConfig::Truth => None,
                EstimatorConfig::Mahony(c) => Some(Filter::Mahony(Box::new(Mahony::new(&c, truth, &self.sensors, g)))),
                EstimatorConfig::Ekf(c) => Some(Filter::Ekf(Box::new(Ekf::new(&c, truth, &self.sensors, g)))),
            };
        }
        match &mut self.filter {
            Some(Filter::Mahony(m)) => m.step(k, &r),
            Some(Filter::Ekf(e)) => e.step(k, &r),
            None => {}
        }
        if let Some(e) = self.estimate() {
            self.shown = e.state();
        }
        r
    }

    /// The estimate, where an estimator runs.
    pub fn estimate(&self) -> Option<Estimate> {
        match &self.filter {
            Some(Filter::Mahony(m)) => Some(m.estimate()),
            Some(Filter::Ekf(e)) => Some(e.estimate()),
            None => None,
        }
    }

    /// The EKF, where it runs (its covariance: the consistency tests).
    pub fn ekf(&self) -> Option<&Ekf> {
        match &self.filter {
            Some(Filter::Ekf(e)) => Some(e),
            _ => None,
        }
    }

    /// What the controller sees at this sample, where an estimator runs: the estimate in the
    /// paper's convention.
    pub fn view(&self) -> &VehicleState {
        &self.shown
    }

    /// Rotor-speed telemetry at sample k for the true speeds.
    pub fn rotor_speeds(&mut self, k: usize, truth: Option<[f64; 4]>) -> Option<[f64; 4]> {
        self.sensors.rotor_speeds(k, truth)
    }
}

/// The per-axis Kalman filter of position and velocity both filters' translation could share:
/// state (p, v) on one world axis, driven by an acceleration, corrected by position and
/// velocity fixes (a constant-acceleration-noise model: Bar-Shalom, Li, Kirubarajan 2001,
/// section 6.2.2, the discrete white-noise acceleration model).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisFilter {
    pub p: f64,
    pub v: f64,
    /// Covariance [[pp, pv], [pv, vv]].
    pub cov: [f64; 3],
}

impl AxisFilter {
    pub fn new(p: f64, v: f64, sd_p: f64, sd_v: f64) -> Self {
        AxisFilter { p, v, cov: [sd_p * sd_p, 0.0, sd_v * sd_v] }
    }

    /// Over h with acceleration a of white-noise variance `q` (m^2/s^3: the density squared).
    pub fn predict(&mut self, a: f64, h: f64, q: f64) {
        let v1 = self.v + a * h;
        self.p += 0.5 * (self.v + v1) * h;
        self.v = v1;
        let [pp, pv, vv] = self.cov;
        // F = [[1, h], [0, 1]], Q = q [[h^3/3, h^2/2], [h^2/2, h]].
        let pp1 = pp + 2.0 * h * pv + h * h * vv + q * h * h * h / 3.0;
        let pv1 = pv + h * vv + q * h * h / 2.0;
        let vv1 = vv + q * h;
        self.cov = [pp1, pv1, vv1];
    }

    /// A fix of the position (`on_velocity` false) or the velocity, of variance r.
    pub fn update(&mut self, z: f64, r: f64, on_velocity: bool) {
        let [pp, pv, vv] = self.cov;
        let (hx, k) = if on_velocity {
            (self.v, [pv / (vv + r), vv / (vv + r)])
        } else {
            (self.p, [pp / (pp + r), pv / (pp + r)])
        };
        let y = z - hx;
        self.p += k[0] * y;
        self.v += k[1] * y;
        // P = (I - K H) P.
        self.cov = if on_velocity {
            [pp - k[0] * pv, pv - k[0] * vv, vv - k[1] * vv]
        } else {
            [pp - k[0] * pp, pv - k[0] * pv, vv - k[1] * pv]
        };
    }
}
