//! Incremental nonlinear dynamic inversion (INDI): the standard answer to unmodelled dynamics on
//! real multirotors. The outer loop is Tal and Karaman's ("Accurate tracking of aggressive
//! quadrotor trajectories using incremental nonlinear dynamic inversion and differential
//! flatness", IEEE T-CST 2021): a desired acceleration from the reference's (flatness feed-forward)
//! and a PD on position and velocity, met by an incremental thrust vector (their eq. 21),
//!
//! ```text
//! T_c = T_f + m (a_ref - a_f),                                   (T-K 21)
//! ```
//!
//! where T_f is the filtered thrust vector the rotors deliver and a_f the filtered measured
//! acceleration: their difference is gravity plus every outside force (drag, wind, a payload's
//! weight), measured rather than modelled. T_c's direction and the reference heading give the
//! desired attitude, as in the geometric controller (`se3`): e_R on SO(3), e_w against the
//! flatness body rates, alpha_ref = -K_R e_R - K_w e_w. The inner loop is Smeur, Chu and de Croon
//! ("Adaptive incremental nonlinear dynamic inversion for attitude control of micro air
//! vehicles", JGCD 2016, eq. 16), written on the body torque:
//!
//! ```text
//! tau_c = tau_f + J (alpha_ref - Omega'_f),                      (S 16)
//! ```
//!
//! J the nominal inertia (the control effectiveness of the torque), Omega'_f the filtered
//! angular acceleration from differences of the gyro (the measured body rates), and tau_f the
//! torque the rotors deliver, through the same filter (Smeur's synchronisation: both lag alike,
//! so the increment is of like with like). The delivered wrench is known one of two ways
//! (`feedback`): from measured rotor speeds through the nominal rotor model (F_i = k_f w_i^2,
//! the airframe's mixer), or from the commanded wrench, after the nominal mixer's limits, through
//! a first-order actuator model of the motors' time constant (Smeur's original variant).
//!
//! The filter is a second-order Butterworth low-pass (bilinear transform, pre-warped at its
//! cut-off), one per channel, on four signals of the last control interval: the mean angular
//! acceleration (Omega_k - Omega_{k-1}) / T, the mean torque over the interval (the actuator
//! model's exact mean under a held command; the rotor speeds' endpoint average), the mean
//! acceleration (v_k - v_{k-1}) / T, and the mean thrust vector: each a mean over the same
//! interval, so they are synchronised before they are filtered.
//!
//! On the design model (no rotors) the actuator is the identity (no lag, no rotor limits): INDI
//! flies through that equivalent actuator with `feedback = "actuator_model"`, and
//! `feedback = "rotor_speeds"` is refused there. Accelerations come from velocity differences
//! (no accelerometer is modelled yet), rotor speeds are telemetry of the truth (no noise, no
//! delay): the sensors of the loop-realism work will replace both at this seam
//! (`Controller::telemetry`).

use super::geometry::{
    attitude_from_thrust_sc, command_from_wrench, flatness_rates, limit_tilt_tan, thrust_and_tilt, torque_of_command,
    vee,
};
use super::loop_rates::{LoopClock, LoopRates};
use super::{BuildContext, Controller, Telemetry};
use crate::error::{positive, positive_each, FieldError, Within};
use crate::plant::Mixer;
use crate::state::{AttitudeFollow, Command, VehicleState};
use crate::trajectory::Reference;
use crate::trig::SinCosFollow;
use crate::vehicle::VehicleParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Where INDI learns the wrench the rotors deliver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Feedback {
    /// The commanded wrench, after the nominal mixer's limits, through a first-order model of
    /// the motors (time constant `actuator_time_constant_s`, else the airframe's).
    #[default]
    ActuatorModel,
    /// Measured rotor speeds through the nominal rotor model (needs a plant with rotors).
    RotorSpeeds,
}

/// `[controller] kind = "indi"`. Gains are per axis (x, y, z), as accelerations per unit error.
///
/// Defaults: the outer loop's and the attitude loop's gains are the geometric controller's
/// (`se3`: RotorPy's position gains, the attitude loop at omega_n 20 rad/s, zeta 1), so that the
/// two differ only in what INDI adds, the increments. With matched filters the inner loop's
/// response to alpha_ref is the actuator's (Smeur 2016, sec. III.C): the 20 ms motors' 50 rad/s
/// pole sits above the 40 rad/s of K_w, as for `se3`. The filter's cut-off, 30 Hz (188 rad/s):
/// above the attitude loop by a factor of about 5 (its group delay about 7.5 ms at DC), below the
/// 500 Hz Nyquist rate of a 1 ms loop by more than a decade (Smeur's 2nd-order filter: 50 rad/s
/// on a 512 Hz loop with noisy gyros; our gyro is noise-free unless `[disturbance.sensing]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IndiConfig {
    /// Name in tables (default "indi").
    pub name: Option<String>,
    /// Position gain, 1/s^2.
    pub kp_pos: [f64; 3],
    /// Velocity gain, 1/s.
    pub kd_pos: [f64; 3],
    /// Attitude gain, 1/s^2 (rad/s^2 per rad).
    pub k_att: [f64; 3],
    /// Rate gain, 1/s.
    pub k_rate: [f64; 3],
    /// Cut-off of the second-order Butterworth filter on every fed-back signal, Hz; below half
    /// the control rate.
    pub filter_cutoff_hz: f64,
    /// How the delivered wrench is known.
    pub feedback: Feedback,
    /// The actuator model's time constant, s (`feedback = "actuator_model"`); absent: the
    /// airframe's `plant.rigid_body.rotor.motor_time_constant_s`, or 0 on the design model.
    pub actuator_time_constant_s: Option<f64>,
    /// The thrust by increments (T-K 21); false: T_c = m (a_ref + g e_z), as `se3`.
    pub incremental_thrust: bool,
    /// Feed the reference's body rates (from its jerk) forward.
    pub rate_feedforward: bool,
    /// Largest tilt of the desired thrust from vertical, rad.
    pub max_tilt_rad: f64,
    /// Smallest thrust, multiples of the nominal weight m g.
    pub min_thrust_weights: f64,
    /// Largest commanded thrust, multiples of m g.
    pub max_thrust_weights: f64,
    /// The controller's own model of the vehicle; absent: the plant's `[vehicle]`.
    pub nominal: Option<VehicleParams>,
    /// The cascade's loop rates (`[controller.loop_rates_hz]`): the thrust vector (T-K 21) at the
    /// position rate, the attitude error and the feed-forward body rates at the attitude rate,
    /// the incremental torque (S 16) and its filters at the control rate. Absent: every loop at
    /// the control rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub loop_rates_hz: Option<LoopRates>,
}

impl Default for IndiConfig {
    fn default() -> Self {
        Self {
            name: None,
            kp_pos: [6.5, 6.5, 15.0],
            kd_pos: [4.0, 4.0, 9.0],
            k_att: [400.0; 3],
            k_rate: [40.0; 3],
            filter_cutoff_hz: 30.0,
            feedback: Feedback::ActuatorModel,
            actuator_time_constant_s: None,
            incremental_thrust: true,
            rate_feedforward: true,
            max_tilt_rad: 60f64.to_radians(),
            min_thrust_weights: 0.05,
            max_thrust_weights: 4.0,
            nominal: None,
            loop_rates_hz: None,
        }
    }
}

impl IndiConfig {
    /// The name in tables: `name`, else "indi".
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| "indi".into())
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
        positive("filter_cutoff_hz", self.filter_cutoff_hz)?;
        if let Some(tau) = self.actuator_time_constant_s {
            if !(tau.is_finite() && (0.0..=1.0).contains(&tau)) {
                return Err(FieldError::new("actuator_time_constant_s", format!("{tau} must lie in [0, 1] s")));
            }
        }
        if let Some(r) = &self.loop_rates_hz {
            r.validate()?;
        }
        thrust_and_tilt(self.min_thrust_weights, self.max_thrust_weights, self.max_tilt_rad)
    }

    /// The controller on `nominal`, for the airframe and loop of `ctx`. Keys relative to
    /// `[controller]`.
    /// What `validate` cannot check alone: the filter against the loop's rate, the feedback
    /// against the plant. Keys relative to `[controller]`.
    pub fn validate_for(&self, ctx: BuildContext<'_>) -> Result<(), FieldError> {
        let nyquist = 0.5 / ctx.control_period_s;
        if self.filter_cutoff_hz >= 0.9 * nyquist {
            return Err(FieldError::new(
                "filter_cutoff_hz",
                format!(
                    "{} Hz is not below 0.9 of the control loop's Nyquist rate ({nyquist} Hz at control_period_s = {} s): lower it",
                    self.filter_cutoff_hz, ctx.control_period_s
                ),
            ));
        }
        if self.feedback == Feedback::RotorSpeeds && ctx.rotors.is_none() {
            return Err(FieldError::new(
                "feedback",
                "\"rotor_speeds\" needs measured rotor speeds, and the design model has no rotors: fly it on plant.model = \"rigid_body\", or use feedback = \"actuator_model\"",
            ));
        }
        Ok(())
    }

    /// The controller on `nominal`, for the airframe and loop of `ctx`. Keys relative to
    /// `[controller]`.
    pub fn build(&self, nominal: VehicleParams, ctx: BuildContext<'_>) -> Result<Indi, FieldError> {
        self.validate_for(ctx)?;
        let mixer = ctx.rotors.map(|rb| rb.mixer(nominal.arm_m));
        let tau_act_s =
            self.actuator_time_constant_s.or(ctx.rotors.map(|rb| rb.rotor.motor_time_constant_s)).unwrap_or(0.0);
        Ok(Indi {
            tan_max_tilt: self.max_tilt_rad.tan(),
            cfg: self.clone(),
            label: self.label(),
            nominal,
            mixer,
            tau_act_s,
            filter: Butterworth2::default(),
            last: None,
            rotor_speeds: None,
            att: AttitudeFollow::default(),
            yaw: SinCosFollow::default(),
            diag: [0.0; 6],
            clock: LoopClock::default(),
            f_des: Vector3::zeros(),
            omega_d: Vector3::zeros(),
        })
    }
}

impl super::ControllerSpec for IndiConfig {
    fn label(&self) -> String {
        IndiConfig::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        IndiConfig::validate(self)
    }

    /// On the design model's equivalent actuator at a 1 ms loop (`build_for` is what a scenario
    /// flies).
    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
        Ok(Box::new(IndiConfig::build(self, nominal, BuildContext { rotors: None, control_period_s: 1e-3 })?))
    }

    fn build_for(&self, nominal: VehicleParams, ctx: BuildContext<'_>) -> Result<Box<dyn Controller>, FieldError> {
        Ok(Box::new(IndiConfig::build(self, nominal, ctx)?))
    }

    fn validate_for(&self, ctx: BuildContext<'_>) -> Result<(), FieldError> {
        IndiConfig::validate_for(self, ctx)
    }
}

/// Channels of the filter: angular acceleration (body, 3), torque (body, 3), acceleration
/// (world, 3), thrust vector per unit mass (world, 3).
const CH: usize = 12;

/// A second-order Butterworth low-pass on `CH` channels (direct form II transposed), its
/// coefficients for one sample period.
#[derive(Debug, Clone, Default)]
struct Butterworth2 {
    /// b0, b1, b2, a1, a2 (a0 = 1).
    c: [f64; 5],
    /// The period the coefficients are for, s (0: none yet).
    period_s: f64,
    s1: [f64; CH],
    s2: [f64; CH],
}

impl Butterworth2 {
    /// Coefficients for cut-off `fc_hz` at period `dt_s` (the bilinear transform pre-warped at
    /// fc: K = tan(pi fc T)), and the state at rest on `x0` (its output x0 for ever).
    fn start(&mut self, fc_hz: f64, dt_s: f64, x0: &[f64; CH]) {
        // A period too long for the cut-off (a library user's own loop; a scenario is refused at
        // build) is served at 0.45 of its Nyquist rate.
        let k = (std::f64::consts::PI * fc_hz.min(0.45 / dt_s) * dt_s).tan();
        let r2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + r2 * k + k * k);
        let b0 = k * k * norm;
        self.c = [b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) * norm, (1.0 - r2 * k + k * k) * norm];
        self.period_s = dt_s;
        let [_, b1, b2, a1, a2] = self.c;
        for ((s1, s2), x) in self.s1.iter_mut().zip(&mut self.s2).zip(x0) {
            *s2 = (b2 - a2) * x;
            *s1 = (b1 - a1) * x + *s2;
        }
    }

    fn step(&mut self, x: &[f64; CH]) -> [f64; CH] {
        let [b0, b1, b2, a1, a2] = self.c;
        let mut y = [0.0; CH];
        for i in 0..CH {
            y[i] = b0 * x[i] + self.s1[i];
            self.s1[i] = b1 * x[i] - a1 * y[i] + self.s2[i];
            self.s2[i] = b2 * x[i] - a2 * y[i];
        }
        y
    }
}

/// What INDI keeps of the previous sample.
#[derive(Debug, Clone, Copy)]
struct Last {
    /// Body rates, rad/s.
    omega: Vector3<f64>,
    /// World velocity, m/s.
    velocity: Vector3<f64>,
    /// Body z in the world.
    b3: Vector3<f64>,
    /// The command as the actuators take it (after the nominal mixer's limits).
    applied: Command,
    /// The actuator model's output at that sample.
    model: Command,
    /// The wrench of the measured rotor speeds at that sample, where measured.
    measured: Option<Command>,
}

/// The INDI controller.
pub struct Indi {
    cfg: IndiConfig,
    label: String,
    nominal: VehicleParams,
    /// The nominal airframe's mixer, where the plant has rotors.
    mixer: Option<Mixer>,
    /// The actuator model's time constant, s.
    tau_act_s: f64,
    tan_max_tilt: f64,
    filter: Butterworth2,
    last: Option<Last>,
    /// This sample's rotor-speed telemetry, rad/s.
    rotor_speeds: Option<[f64; 4]>,
    att: AttitudeFollow,
    yaw: SinCosFollow,
    /// e_R (3) and the outside acceleration estimate a_f - T_f / m + g e_z (3), m/s^2.
    diag: [f64; 6],
    /// Which loops run (`loop_rates_hz`), and the outer loops' held outputs: the thrust vector
    /// (N, world), the attitude loop's e_R (in `diag`) and feed-forward body rates (rad/s, body).
    clock: LoopClock,
    f_des: Vector3<f64>,
    omega_d: Vector3<f64>,
}

const DIAGNOSTICS: [&str; 6] = ["e_R_x", "e_R_y", "e_R_z", "ext_acc_x", "ext_acc_y", "ext_acc_z"];

impl Indi {
    /// The wrench of rotor speeds `w` through the nominal rotor model.
    fn wrench_of_speeds(&self, w: &[f64; 4]) -> Option<Command> {
        let m = self.mixer.as_ref()?;
        Some(m.forces_to_command(&w.map(|w| m.kf * w * w)))
    }

    /// The command as the actuators take it: within the nominal rotors' limits where known.
    fn applied(&self, c: &Command) -> Command {
        match &self.mixer {
            Some(m) => m.forces_to_command(&m.allocate(c)),
            None => *c,
        }
    }
}

impl Controller for Indi {
    fn label(&self) -> &str {
        &self.label
    }

    fn diagnostic_names(&self) -> &'static [&'static str] {
        &DIAGNOSTICS
    }

    fn diagnostics(&self, out: &mut [f64]) {
        out[..6].copy_from_slice(&self.diag);
    }

    fn reads_telemetry(&self) -> bool {
        self.cfg.feedback == Feedback::RotorSpeeds
    }

    fn telemetry(&mut self, t: &Telemetry) {
        self.rotor_speeds = t.rotor_speeds_radps;
    }

    fn update(&mut self, _t: f64, dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
        let c = &self.cfg;
        let p = self.nominal;
        let m = p.mass_kg;
        let g = p.gravity_mps2;
        let v3 = Vector3::from;
        let (q, omega) = self.att.measure(s);
        let rot = q.to_rotation_matrix();
        let b3 = rot.matrix().column(2).into_owned();
        let velocity = v3(s.velocity_mps);
        let measured = self.rotor_speeds.and_then(|w| self.wrench_of_speeds(&w));
        let last = match self.last {
            Some(l) if self.filter.period_s == dt_s => l,
            // The first sample (or a new period): the vehicle taken as in hover on what it
            // reports, the filter at rest there.
            _ => {
                let hover = self.applied(&Command::hover(p.weight_n()));
                let at = measured.unwrap_or(hover);
                let mut x0 = [0.0; CH];
                x0[3..6].copy_from_slice(torque_of_command(&at, p.arm_m).as_slice());
                x0[9..12].copy_from_slice((b3 * (at.thrust_n / m)).as_slice());
                self.filter.start(c.filter_cutoff_hz, dt_s, &x0);
                Last { omega, velocity, b3, applied: hover, model: hover, measured }
            }
        };
        // The actuator model over the last interval, its command held: y' = (u - y) / tau.
        let (u, y0) = (last.applied.as_array(), last.model.as_array());
        let (decay, mean_weight) = if self.tau_act_s > 0.0 {
            let e = (-dt_s / self.tau_act_s).exp();
            (e, self.tau_act_s / dt_s * (1.0 - e))
        } else {
            (0.0, 0.0)
        };
        let model = Command::from_array(std::array::from_fn(|i| u[i] + (y0[i] - u[i]) * decay));
        let model_mean = Command::from_array(std::array::from_fn(|i| u[i] + (y0[i] - u[i]) * mean_weight));
        let delivered = match (last.measured, measured) {
            (Some(a), Some(b)) => {
                let (a, b) = (a.as_array(), b.as_array());
                Command::from_array(std::array::from_fn(|i| 0.5 * (a[i] + b[i])))
            }
            _ => model_mean,
        };
        // The last interval's means, synchronised, then filtered alike.
        let mut x = [0.0; CH];
        x[0..3].copy_from_slice(((omega - last.omega) / dt_s).as_slice());
        x[3..6].copy_from_slice(torque_of_command(&delivered, p.arm_m).as_slice());
        x[6..9].copy_from_slice(((velocity - last.velocity) / dt_s).as_slice());
        x[9..12].copy_from_slice(((b3 + last.b3) * (0.5 * delivered.thrust_n / m)).as_slice());
        let f = self.filter.step(&x);
        let (alpha_f, tau_f, acc_f, thrust_f) = (
            Vector3::new(f[0], f[1], f[2]),
            Vector3::new(f[3], f[4], f[5]),
            Vector3::new(f[6], f[7], f[8]),
            Vector3::new(f[9], f[10], f[11]),
        );
        let due = self.clock.tick(c.loop_rates_hz.as_ref(), dt_s);
        if due.position {
            // Outer loop: the desired acceleration, then the thrust vector by increments (T-K 21).
            let e_p = v3(s.position_m) - v3(r.pos[0]);
            let e_v = velocity - v3(r.pos[1]);
            let a_ref = -Vector3::from(c.kp_pos).component_mul(&e_p) - Vector3::from(c.kd_pos).component_mul(&e_v)
                + v3(r.pos[2]);
            // a_f - T_f / m: gravity and every outside force per unit mass, measured.
            let outside = if c.incremental_thrust { acc_f - thrust_f } else { Vector3::new(0.0, 0.0, -g) };
            self.f_des = limit_tilt_tan((a_ref - outside) * m, self.tan_max_tilt);
            let ext = outside + Vector3::new(0.0, 0.0, g);
            self.diag[3..6].copy_from_slice(ext.as_slice());
        }
        let f_des = self.f_des;
        let w = p.weight_n();
        let thrust = f_des.dot(&b3).clamp(c.min_thrust_weights * w, c.max_thrust_weights * w);
        if due.attitude {
            // The attitude that points it, and the angular acceleration that turns toward it.
            let rd = attitude_from_thrust_sc(f_des, self.yaw.at(r.yaw[0]));
            let rt_rd = rot.matrix().transpose() * rd.matrix();
            let e_r = 0.5 * vee(&(rt_rd.transpose() - rt_rd));
            self.omega_d = if c.rate_feedforward {
                rt_rd * flatness_rates(&rd, v3(r.pos[3]), r.yaw[1], m, f_des.norm())
            } else {
                Vector3::zeros()
            };
            self.diag[..3].copy_from_slice(e_r.as_slice());
        }
        let e_r = Vector3::new(self.diag[0], self.diag[1], self.diag[2]);
        let alpha_ref = -Vector3::from(c.k_att).component_mul(&e_r)
            - Vector3::from(c.k_rate).component_mul(&(omega - self.omega_d));
        // Inner loop: the torque by increments (S 16).
        let j = Vector3::new(p.ixx, p.iyy, p.izz);
        let torque = tau_f + j.component_mul(&(alpha_ref - alpha_f));
        let cmd = command_from_wrench(thrust, torque, p.arm_m);
        let applied = self.applied(&cmd);
        self.last = Some(Last { omega, velocity, b3, applied, model, measured });
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_has_unit_gain_and_the_butterworth_cutoff() {
        let mut f = Butterworth2::default();
        let dt = 1e-3;
        f.start(30.0, dt, &[2.0; CH]);
        // At rest on its start.
        assert!(f.step(&[2.0; CH]).iter().all(|y| (y - 2.0).abs() < 1e-12));
        // |H| at the cut-off is 1 / sqrt 2 (the bilinear transform pre-warped there).
        let [b0, b1, b2, a1, a2] = f.c;
        let z = num_complex_unit(2.0 * std::f64::consts::PI * 30.0 * dt);
        let h = |z: (f64, f64)| {
            let (re, im) = z;
            let z2 = (re * re - im * im, 2.0 * re * im);
            let num = (b0 * z2.0 + b1 * re + b2, b0 * z2.1 + b1 * im);
            let den = (z2.0 + a1 * re + a2, z2.1 + a1 * im);
            ((num.0 * num.0 + num.1 * num.1) / (den.0 * den.0 + den.1 * den.1)).sqrt()
        };
        assert!((h(z) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12, "{}", h(z));
    }

    fn num_complex_unit(w: f64) -> (f64, f64) {
        (w.cos(), w.sin())
    }

    #[test]
    fn rotor_speed_feedback_needs_rotors_and_the_cutoff_its_nyquist_rate() {
        let cfg = IndiConfig { feedback: Feedback::RotorSpeeds, ..IndiConfig::default() };
        let ctx = BuildContext { rotors: None, control_period_s: 1e-3 };
        let e = cfg.build(VehicleParams::default(), ctx).err().unwrap();
        assert_eq!(e.key, "feedback");
        let cfg = IndiConfig { filter_cutoff_hz: 600.0, ..IndiConfig::default() };
        assert_eq!(cfg.build(VehicleParams::default(), ctx).err().unwrap().key, "filter_cutoff_hz");
        assert!(IndiConfig::default().build(VehicleParams::default(), ctx).is_ok());
    }
}
