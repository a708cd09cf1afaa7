//! Geometric tracking control on SE(3): Lee, Leok and McClamroch, "Geometric tracking control of a
//! quadrotor UAV on SE(3)", CDC 2010, in the form of RotorPy's `SE3Control` (gains as angular
//! accelerations, scaled by the inertia). Position and velocity PD with the reference's
//! acceleration fed forward give a desired force; its direction and the reference heading give the
//! desired attitude; the attitude error on SO(3), e_R = vee(R_d^T R - R^T R_d) / 2, and the rate
//! error e_w = w - R^T R_d w_d, with w_d from the reference's jerk (flatness, Mellinger and Kumar
//! 2011), give the torque M = J (-K_R e_R - K_w e_w) + w x J w - J (w^ R^T R_d w_d).
//! (The angular-acceleration feed-forward R^T R_d w_d' is left out, as in RotorPy.)

use super::geometry::{
    attitude_from_thrust_sc, command_from_wrench, flatness_rates, limit_tilt_tan, thrust_and_tilt, vee,
};
use super::loop_rates::{LoopClock, LoopRates};
use super::Controller;
use crate::error::{positive_each, FieldError, Within};
use crate::state::{AttitudeFollow, Command, VehicleState};
use crate::trajectory::Reference;
use crate::trig::SinCosFollow;
use crate::vehicle::VehicleParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[controller] kind = "se3"`. Gains are per axis (x, y, z), as accelerations per unit error.
///
/// Defaults: RotorPy's position gains (kp 6.5, 6.5, 15 1/s^2; kd 4, 4, 9 1/s: x and y at
/// omega_n 2.5 rad/s, zeta 0.78; z overdamped, zeta 1.16). The attitude loop at omega_n 20 rad/s,
/// zeta 1 (K_R 400 1/s^2, K_w 40 1/s) instead of RotorPy's 23.3 rad/s (544 / 46.64, tuned for
/// the Hummingbird's 5 ms motors), to keep its crossover well below the 50 rad/s pole of this
/// vehicle's 20 ms motor lag. Measured on the rigid-body helix (default drag): the same 6.8 mm
/// RMS after t_s with 544 / 46.64, 400 / 40 and 300 / 34.6 (the error is the drag the law does
/// not model), and roll-torque total variation 0.096, 0.065, 0.042 per second: 400 / 40 keeps a
/// margin to the lag at a third less torque activity than RotorPy's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Se3Config {
    /// Name in tables (default "se3").
    pub name: Option<String>,
    /// Position gain, 1/s^2.
    pub kp_pos: [f64; 3],
    /// Velocity gain, 1/s.
    pub kd_pos: [f64; 3],
    /// Attitude gain, 1/s^2 (rad/s^2 per rad).
    pub k_att: [f64; 3],
    /// Rate gain, 1/s.
    pub k_rate: [f64; 3],
    /// Largest tilt of the desired thrust from vertical, rad.
    pub max_tilt_rad: f64,
    /// Thrust range, multiples of the nominal weight m g.
    pub min_thrust_weights: f64,
    /// Largest commanded thrust, multiples of m g.
    pub max_thrust_weights: f64,
    /// Feed the reference's body rates (from its jerk) forward.
    pub rate_feedforward: bool,
    /// The controller's own model of the vehicle; absent: the plant's `[vehicle]`.
    pub nominal: Option<VehicleParams>,
    /// The cascade's loop rates (`[controller.loop_rates_hz]`): the desired force at the position
    /// rate, the attitude error and the feed-forward body rates at the attitude rate, the torque
    /// (the rate loop) at the control rate. Absent: every loop at the control rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loop_rates_hz: Option<LoopRates>,
}

impl Default for Se3Config {
    fn default() -> Self {
        Self {
            name: None,
            kp_pos: [6.5, 6.5, 15.0],
            kd_pos: [4.0, 4.0, 9.0],
            k_att: [400.0; 3],
            k_rate: [40.0; 3],
            max_tilt_rad: 60f64.to_radians(),
            min_thrust_weights: 0.05,
            max_thrust_weights: 4.0,
            rate_feedforward: true,
            nominal: None,
            loop_rates_hz: None,
        }
    }
}

impl Se3Config {
    /// The name in tables: `name`, else "se3".
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| "se3".into())
    }

    /// Keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let Some(n) = &self.nominal {
            n.validate().within("nominal")?;
        }
        positive_each("kp_pos", &self.kp_pos)?;
        positive_each("kd_pos", &self.kd_pos)?;
        positive_each("k_att", &self.k_att)?;
        positive_each("k_rate", &self.k_rate)?;
        if let Some(r) = &self.loop_rates_hz {
            r.validate()?;
        }
        thrust_and_tilt(self.min_thrust_weights, self.max_thrust_weights, self.max_tilt_rad)
    }

    /// The controller, on the nominal vehicle parameters it is given.
    pub fn build(&self, nominal: VehicleParams) -> Se3 {
        Se3 {
            tan_max_tilt: self.max_tilt_rad.tan(),
            cfg: self.clone(),
            label: self.label(),
            nominal,
            e_r: [0.0; 3],
            att: AttitudeFollow::default(),
            yaw: SinCosFollow::default(),
            clock: LoopClock::default(),
            f_des: Vector3::zeros(),
            omega_d_body: Vector3::zeros(),
        }
    }
}

/// The geometric controller.
pub struct Se3 {
    cfg: Se3Config,
    label: String,
    nominal: VehicleParams,
    /// tan(max_tilt_rad).
    tan_max_tilt: f64,
    /// Attitude error of the last update.
    e_r: [f64; 3],
    /// The measured attitude's sines and cosines, near the last update's.
    att: AttitudeFollow,
    /// The reference heading's sine and cosine, near the last update's.
    yaw: SinCosFollow,
    /// Which loops run (`loop_rates_hz`), and the outer loops' held outputs: the desired force
    /// (N, world), and the attitude loop's e_R (in `e_r`) and feed-forward body rates (rad/s).
    clock: LoopClock,
    f_des: Vector3<f64>,
    omega_d_body: Vector3<f64>,
}

const DIAGNOSTICS: [&str; 3] = ["e_R_x", "e_R_y", "e_R_z"];

impl Controller for Se3 {
    fn label(&self) -> &str {
        &self.label
    }

    fn diagnostic_names(&self) -> &'static [&'static str] {
        &DIAGNOSTICS
    }

    fn diagnostics(&self, out: &mut [f64]) {
        out[..3].copy_from_slice(&self.e_r);
    }

    fn update(&mut self, _t: f64, dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
        let c = &self.cfg;
        let p = &self.nominal;
        let m = p.mass_kg;
        let v3 = Vector3::from;
        let due = self.clock.tick(c.loop_rates_hz.as_ref(), dt_s);
        if due.position {
            let e_p = v3(s.position_m) - v3(r.pos[0]);
            let e_v = v3(s.velocity_mps) - v3(r.pos[1]);
            let kp = Vector3::from(c.kp_pos);
            let kd = Vector3::from(c.kd_pos);
            // Desired force, eq. (11) of Lee et al. with gains per unit mass.
            let a_cmd = -kp.component_mul(&e_p) - kd.component_mul(&e_v) + v3(r.pos[2]);
            self.f_des = limit_tilt_tan((a_cmd + Vector3::new(0.0, 0.0, p.gravity_mps2)) * m, self.tan_max_tilt);
        }
        let f_des = self.f_des;
        let (q, omega) = self.att.measure(s);
        let rot = q.to_rotation_matrix();
        let b3 = rot.matrix().column(2).into_owned(); // R e3
        let w = p.weight_n();
        let thrust = f_des.dot(&b3).clamp(c.min_thrust_weights * w, c.max_thrust_weights * w);
        if due.attitude {
            let rd = attitude_from_thrust_sc(f_des, self.yaw.at(r.yaw[0]));
            // R^T R_d is (R_d^T R)^T: one product serves e_R and the rate error.
            let rt_rd = rot.matrix().transpose() * rd.matrix();
            let e_r = 0.5 * vee(&(rt_rd.transpose() - rt_rd));
            let omega_d = if c.rate_feedforward {
                flatness_rates(&rd, v3(r.pos[3]), r.yaw[1], m, f_des.norm())
            } else {
                Vector3::zeros()
            };
            self.omega_d_body = rt_rd * omega_d;
            self.e_r = [e_r.x, e_r.y, e_r.z];
        }
        let (e_r, omega_d_body) = (Vector3::from(self.e_r), self.omega_d_body);
        let e_w = omega - omega_d_body;
        // J diagonal: J v as three products (what the matrix product gives, signed zeros aside).
        let j = Vector3::new(p.ixx, p.iyy, p.izz);
        let alpha = -Vector3::from(c.k_att).component_mul(&e_r) - Vector3::from(c.k_rate).component_mul(&e_w);
        let torque = j.component_mul(&alpha) + omega.cross(&j.component_mul(&omega))
            - j.component_mul(&omega.cross(&omega_d_body));
        command_from_wrench(thrust, torque, p.arm_m)
    }
}

impl super::ControllerSpec for Se3Config {
    fn label(&self) -> String {
        Se3Config::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        Se3Config::validate(self)
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn super::Controller>, FieldError> {
        Ok(Box::new(Se3Config::build(self, nominal)))
    }
}
