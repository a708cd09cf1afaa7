//! Cascaded PID as in PX4's multicopter stack (mc_pos_control, mc_att_control, mc_rate_control;
//! docs.px4.io "Controller Diagrams"): position P with the reference velocity fed forward ->
//! velocity PID with the reference acceleration fed forward and anti-windup -> thrust vector with a
//! tilt limit -> attitude from the thrust vector and heading -> attitude P on the quaternion error
//! with yaw's priority lowered (PX4's MC_YAW_WEIGHT) -> body-rate PID with the derivative on the
//! low-passed measurement -> torque J alpha + w x J w.

use super::geometry::{attitude_from_thrust, command_from_wrench, limit_tilt_tan, thrust_and_tilt};
use super::Controller;
use crate::error::{non_negative, non_negative_each, positive, positive_each, FieldError, Within};
use crate::state::{AttitudeFollow, Command, VehicleState};
use crate::trajectory::Reference;
use crate::vehicle::VehicleParams;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// `[controller] kind = "pid"`. Per-axis gains (x, y, z) or (roll, pitch, yaw).
///
/// Defaults: PX4's position and velocity gains (MPC_XY_P 0.95, MPC_Z_P 1.0; MPC_XY_VEL_P_ACC 1.8,
/// _I_ACC 0.4, _D_ACC 0.2; MPC_Z_VEL_P_ACC 4.0, _I_ACC 2.0), its attitude gains (MC_ROLL_P,
/// MC_PITCH_P 6.5, MC_YAW_P 2.8, MC_YAW_WEIGHT 0.4) and D-term cutoff (30 Hz). PX4's rate gains are
/// normalised to its actuators; here they are angular accelerations per rate error, chosen for a
/// rate loop at 20 rad/s (roll, pitch) below the 50 rad/s pole of the 20 ms motor lag, and 10
/// rad/s on yaw; integrators as PX4's I / P ratio (about 1.3 for roll and pitch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidConfig {
    /// Name in tables (default "pid").
    pub name: Option<String>,
    /// Position P, 1/s.
    pub pos_p: [f64; 3],
    /// Velocity P (1/s), I (1/s^2), D (dimensionless: acceleration per acceleration).
    pub vel_p: [f64; 3],
    /// Velocity I, 1/s^2.
    pub vel_i: [f64; 3],
    /// Velocity D, dimensionless, on the low-passed measured acceleration.
    pub vel_d: [f64; 3],
    /// Bound of the velocity integrator's contribution, m/s^2 (anti-windup).
    pub vel_i_limit_mps2: f64,
    /// Largest velocity setpoint from the position loop, m/s (horizontal, vertical).
    pub max_speed_mps: [f64; 2],
    /// Attitude P, 1/s.
    pub att_p: [f64; 3],
    /// Weight of yaw in the attitude error, in (0, 1] (PX4's MC_YAW_WEIGHT).
    pub yaw_weight: f64,
    /// Largest body-rate setpoint, rad/s (roll, pitch, yaw).
    pub max_rate_radps: [f64; 3],
    /// Rate P (1/s), I (1/s^2), D (dimensionless).
    pub rate_p: [f64; 3],
    /// Rate I, 1/s^2.
    pub rate_i: [f64; 3],
    /// Rate D, dimensionless, on the low-passed measured body rates.
    pub rate_d: [f64; 3],
    /// Bound of the rate integrator's contribution, rad/s^2.
    pub rate_i_limit_radps2: f64,
    /// Cutoff of the low-pass on the measured rates of the D term, Hz.
    pub d_cutoff_hz: f64,
    /// Largest tilt, rad (PX4's MPC_TILTMAX_AIR, 45 deg).
    pub max_tilt_rad: f64,
    /// Thrust range, multiples of the nominal weight.
    pub min_thrust_weights: f64,
    /// Largest commanded thrust, multiples of the nominal weight.
    pub max_thrust_weights: f64,
    /// The controller's own model of the vehicle; absent means the plant's `[vehicle]` values.
    pub nominal: Option<VehicleParams>,
    /// The cascade's loop rates (`[controller.loop_rates_hz]`); absent, every loop runs at the
    /// control rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_rates_hz: Option<LoopRates>,
}

use super::loop_rates::LoopClock;
pub use super::loop_rates::LoopRates;

impl Default for PidConfig {
    fn default() -> Self {
        Self {
            name: None,
            pos_p: [0.95, 0.95, 1.0],
            vel_p: [1.8, 1.8, 4.0],
            vel_i: [0.4, 0.4, 2.0],
            vel_d: [0.2, 0.2, 0.0],
            vel_i_limit_mps2: 3.0,
            max_speed_mps: [12.0, 3.0],
            att_p: [6.5, 6.5, 2.8],
            yaw_weight: 0.4,
            max_rate_radps: [220f64.to_radians(), 220f64.to_radians(), 200f64.to_radians()],
            rate_p: [20.0, 20.0, 10.0],
            rate_i: [26.0, 26.0, 10.0],
            rate_d: [0.3, 0.3, 0.0],
            rate_i_limit_radps2: 30.0,
            d_cutoff_hz: 30.0,
            max_tilt_rad: 45f64.to_radians(),
            min_thrust_weights: 0.05,
            max_thrust_weights: 4.0,
            nominal: None,
            loop_rates_hz: None,
        }
    }
}

impl PidConfig {
    /// The name in tables: `name`, else "pid".
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| "pid".into())
    }

    /// Keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let Some(n) = &self.nominal {
            n.validate().within("nominal")?;
        }
        positive_each("pos_p", &self.pos_p)?;
        positive_each("vel_p", &self.vel_p)?;
        non_negative_each("vel_i", &self.vel_i)?;
        non_negative_each("vel_d", &self.vel_d)?;
        non_negative("vel_i_limit_mps2", self.vel_i_limit_mps2)?;
        positive("max_speed_mps[0]", self.max_speed_mps[0])?;
        positive("max_speed_mps[1]", self.max_speed_mps[1])?;
        positive_each("att_p", &self.att_p)?;
        if !(self.yaw_weight.is_finite() && self.yaw_weight > 0.0 && self.yaw_weight <= 1.0) {
            return Err(FieldError::new("yaw_weight", format!("{} must lie in (0, 1]", self.yaw_weight)));
        }
        positive_each("max_rate_radps", &self.max_rate_radps)?;
        positive_each("rate_p", &self.rate_p)?;
        non_negative_each("rate_i", &self.rate_i)?;
        non_negative_each("rate_d", &self.rate_d)?;
        non_negative("rate_i_limit_radps2", self.rate_i_limit_radps2)?;
        positive("d_cutoff_hz", self.d_cutoff_hz)?;
        if let Some(r) = &self.loop_rates_hz {
            r.validate()?;
        }
        thrust_and_tilt(self.min_thrust_weights, self.max_thrust_weights, self.max_tilt_rad)
    }

    /// The controller, on the nominal vehicle parameters it is given.
    pub fn build(&self, nominal: VehicleParams) -> Pid {
        Pid {
            cfg: self.clone(),
            label: self.label(),
            nominal,
            vel_int: Vector3::zeros(),
            rate_int: Vector3::zeros(),
            rate_filtered: None,
            rate_filtered_prev: Vector3::zeros(),
            accel: None,
            vel_prev: Vector3::zeros(),
            tan_max_tilt: self.max_tilt_rad.tan(),
            att: AttitudeFollow::default(),
            clock: LoopClock::default(),
            f_des: Vector3::zeros(),
            rate_sp: Vector3::zeros(),
        }
    }
}

/// The cascade, with its integrators and filters.
pub struct Pid {
    cfg: PidConfig,
    label: String,
    nominal: VehicleParams,
    vel_int: Vector3<f64>,
    rate_int: Vector3<f64>,
    rate_filtered: Option<Vector3<f64>>,
    rate_filtered_prev: Vector3<f64>,
    /// Low-passed acceleration estimate (velocity D term) and the previous velocity.
    accel: Option<Vector3<f64>>,
    vel_prev: Vector3<f64>,
    /// tan(max_tilt_rad).
    tan_max_tilt: f64,
    /// The measured attitude's sines and cosines, near the last update's.
    att: AttitudeFollow,
    /// Samples seen, and the outer loops' held outputs (`loop_rates_hz`).
    clock: LoopClock,
    f_des: Vector3<f64>,
    rate_sp: Vector3<f64>,
}

const DIAGNOSTICS: [&str; 6] = ["vel_int_x", "vel_int_y", "vel_int_z", "rate_int_x", "rate_int_y", "rate_int_z"];

/// The shortest rotation taking unit vector `a` to unit vector `b`, as PX4's `Quatf(a, b)`
/// builds it: the quaternion (1 + a.b, a x b) normalised, whose axis is a x b and whose angle is
/// the one between them (cos(t/2) and sin(t/2) from the half-way vector, no trigonometry). None
/// where PX4 takes its 180-degree branch: |a x b| < 1e-5 with a.b < 0 (nearly opposite, the axis
/// undetermined).
fn shortest_rotation(a: &Vector3<f64>, b: &Vector3<f64>) -> Option<UnitQuaternion<f64>> {
    let (d, v) = (a.dot(b), a.cross(b));
    if d < 0.0 && v.norm_squared() < 1e-10 {
        return None;
    }
    Some(UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(1.0 + d, v.x, v.y, v.z)))
}

/// PX4's attitude error with yaw's weight lowered (AttitudeControl::update): the shortest tilt
/// first, then a fraction `yaw_weight` of the remaining rotation about the new body z.
fn attitude_error(q: &UnitQuaternion<f64>, qd: &UnitQuaternion<f64>, yaw_weight: f64) -> Vector3<f64> {
    let e_z = q * Vector3::z();
    let e_z_d = qd * Vector3::z();
    let tilt = shortest_rotation(&e_z, &e_z_d).unwrap_or_else(|| {
        // Opposite: turn about the body x axis.
        UnitQuaternion::from_axis_angle(&(q * Vector3::x_axis()), std::f64::consts::PI)
    });
    let qd_red = tilt * q;
    let mut mix = qd_red.inverse() * qd;
    if mix.w < 0.0 {
        mix = UnitQuaternion::new_unchecked(-mix.into_inner());
    }
    // mix is a rotation about z (both frames share body z): scale its angle by the weight.
    let ang = 2.0 * mix.k.atan2(mix.w);
    let qd_mixed = qd_red * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_weight * ang);
    let mut qe = q.inverse() * qd_mixed;
    if qe.w < 0.0 {
        qe = UnitQuaternion::new_unchecked(-qe.into_inner());
    }
    2.0 * Vector3::new(qe.i, qe.j, qe.k)
}

impl Controller for Pid {
    fn label(&self) -> &str {
        &self.label
    }

    fn diagnostic_names(&self) -> &'static [&'static str] {
        &DIAGNOSTICS
    }

    fn diagnostics(&self, out: &mut [f64]) {
        out[..3].copy_from_slice(self.vel_int.as_slice());
        out[3..6].copy_from_slice(self.rate_int.as_slice());
    }

    fn update(&mut self, _t: f64, dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
        let c = &self.cfg;
        let p = &self.nominal;
        let v3 = Vector3::from;
        let g = Vector3::new(0.0, 0.0, p.gravity_mps2);
        // The outer loops run every `pos_every`, `att_every` samples over their own periods.
        let due = self.clock.tick(c.loop_rates_hz.as_ref(), dt_s);
        let a_lp = dt_s / (dt_s + 1.0 / (std::f64::consts::TAU * c.d_cutoff_hz));
        let m = p.mass_kg;
        let w = p.weight_n();
        if due.position {
            let dt_pos = due.position_period_s;
            // ---- position P -> velocity setpoint (with the reference velocity fed forward) ----
            let mut vel_sp = Vector3::from(c.pos_p).component_mul(&(v3(r.pos[0]) - v3(s.position_m))) + v3(r.pos[1]);
            let h = vel_sp.xy().norm();
            if h > c.max_speed_mps[0] {
                let k = c.max_speed_mps[0] / h;
                vel_sp.x *= k;
                vel_sp.y *= k;
            }
            vel_sp.z = vel_sp.z.clamp(-c.max_speed_mps[1], c.max_speed_mps[1]);
            // ---- velocity PID -> acceleration setpoint ----
            let vel = v3(s.velocity_mps);
            let raw_acc = if dt_pos > 0.0 { (vel - self.vel_prev) / dt_pos } else { Vector3::zeros() };
            self.vel_prev = vel;
            let a_lp_pos = dt_pos / (dt_pos + 1.0 / (std::f64::consts::TAU * c.d_cutoff_hz));
            let accel = match self.accel {
                None => Vector3::zeros(),
                Some(a) => a + (raw_acc - a) * a_lp_pos,
            };
            self.accel = Some(accel);
            let e_v = vel_sp - vel;
            let acc_sp = Vector3::from(c.vel_p).component_mul(&e_v) + self.vel_int
                - Vector3::from(c.vel_d).component_mul(&accel)
                + v3(r.pos[2]);
            // ---- thrust vector with the tilt limit ----
            let f_des = limit_tilt_tan((acc_sp + g) * m, self.tan_max_tilt);
            let f_norm = f_des.norm();
            let saturated = f_norm > c.max_thrust_weights * w || (acc_sp + g) * m != f_des;
            // Anti-windup: integrate only while the thrust vector is not limited (PX4 freezes the
            // integrator in the direction of saturation).
            if !saturated {
                let step = Vector3::from(c.vel_i).component_mul(&e_v) * dt_pos;
                self.vel_int = (self.vel_int + step).map(|x| x.clamp(-c.vel_i_limit_mps2, c.vel_i_limit_mps2));
            }
            self.f_des = f_des;
        }
        let f_des = self.f_des;
        let (q, omega) = self.att.measure(s);
        let b3 = q * Vector3::z();
        let thrust = f_des.dot(&b3).clamp(c.min_thrust_weights * w, c.max_thrust_weights * w);
        if due.attitude {
            // ---- attitude P on the quaternion error, yaw weighted ----
            let qd = UnitQuaternion::from_rotation_matrix(&attitude_from_thrust(f_des, r.yaw[0]));
            let e_att = attitude_error(&q, &qd, c.yaw_weight);
            let mut rate_sp = Vector3::from(c.att_p).component_mul(&e_att);
            // Yaw-rate feed-forward of the reference, expressed about body z.
            rate_sp += q.inverse() * Vector3::new(0.0, 0.0, r.yaw[1]);
            for i in 0..3 {
                rate_sp[i] = rate_sp[i].clamp(-c.max_rate_radps[i], c.max_rate_radps[i]);
            }
            self.rate_sp = rate_sp;
        }
        let rate_sp = self.rate_sp;
        // ---- body-rate PID, derivative on the low-passed measurement ----
        let filt = match self.rate_filtered {
            None => omega,
            Some(f) => f + (omega - f) * a_lp,
        };
        let d_rate = if self.rate_filtered.is_some() && dt_s > 0.0 {
            (filt - self.rate_filtered_prev) / dt_s
        } else {
            Vector3::zeros()
        };
        self.rate_filtered = Some(filt);
        self.rate_filtered_prev = filt;
        let e_w = rate_sp - omega;
        let alpha = Vector3::from(c.rate_p).component_mul(&e_w) + self.rate_int
            - Vector3::from(c.rate_d).component_mul(&d_rate);
        let step = Vector3::from(c.rate_i).component_mul(&e_w) * dt_s;
        self.rate_int = (self.rate_int + step).map(|x| x.clamp(-c.rate_i_limit_radps2, c.rate_i_limit_radps2));
        let j = Matrix3::from_diagonal(&Vector3::new(p.ixx, p.iyy, p.izz));
        let torque = j * alpha + omega.cross(&(j * omega));
        command_from_wrench(thrust, torque, p.arm_m)
    }
}

impl super::ControllerSpec for PidConfig {
    fn label(&self) -> String {
        PidConfig::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        PidConfig::validate(self)
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn super::Controller>, FieldError> {
        Ok(Box::new(PidConfig::build(self, nominal)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_half_way_rotation_is_nalgebras_rotation_between_within_rounding() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let unit = |rng: &mut rand::rngs::StdRng| {
            Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                .normalize()
        };
        let (mut worst, mut worst_map) = ([0.0f64; 3], [0.0f64; 3]);
        for k in 0..20_000 {
            let a = unit(&mut rng);
            // Near each other (a flown attitude's tilt error), anywhere, and nearly opposite.
            let b = match k % 3 {
                0 => (a + unit(&mut rng) * 1e-3).normalize(),
                1 => unit(&mut rng),
                _ => (-a + unit(&mut rng) * 1e-3).normalize(),
            };
            let (q, e) = (shortest_rotation(&a, &b).unwrap(), UnitQuaternion::rotation_between(&a, &b).unwrap());
            let class = k % 3;
            worst_map[class] = worst_map[class].max(((q * a) - b).amax());
            worst[class] = worst[class].max((q.coords - e.coords).amax());
        }
        // It maps a onto b to rounding, and where the two are close (a flown tilt error) more
        // closely than nalgebra's rotation_between, whose acos of a.b near 1 is off by ~1e-11;
        // nearly opposite, both lose digits to the cancellation in 1 + a.b.
        assert!(worst_map[0] < 1e-15 && worst_map[1] < 1e-13 && worst_map[2] < 1e-10, "{worst_map:?}");
        assert!(worst.iter().all(|&w| w < 1e-10), "largest differences from nalgebra {worst:?}");
        assert!(shortest_rotation(&Vector3::z(), &-Vector3::z()).is_none());
        // PX4's switch: within 1e-5 rad of opposite, its 180-degree branch; just past it, a rotation.
        let near = |delta: f64| Vector3::new(delta.sin(), 0.0, -delta.cos());
        assert!(shortest_rotation(&Vector3::z(), &near(0.9e-5)).is_none());
        let q = shortest_rotation(&Vector3::z(), &near(1.1e-5)).unwrap();
        assert!((q * Vector3::z() - near(1.1e-5)).amax() < 1e-9);
        assert_eq!(shortest_rotation(&Vector3::z(), &Vector3::z()), Some(UnitQuaternion::identity()));
    }
}
