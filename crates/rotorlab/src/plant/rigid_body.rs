//! A rigid body with four rotors: unit-quaternion attitude, body rates, full 3x3 inertia, Euler's
//! equation with the rotors' gyroscopic and reaction torques, first-order motor lag, speed limits,
//! thrust k_f w^2 and drag torque k_m w^2, linear body drag. Body frame FLU (x forward, y left,
//! z up), world frame z up. The paper's Euler angles are read off the attitude (conventions.md):
//! with the Z-X-Y sequence R = Rz(psi) Rx(a) Ry(b), phi = -a and theta = -b.

use super::rotor::{Frame, Mixer, RotorParams, SPIN};
use super::{Command, Loads, Payload, Plant, StageLoads, VehicleState, DEFAULT_DRAG_COEFFS_NSPM};
use crate::error::{FieldError, Within};
use crate::ode::{Solver, SolverConfig, SolverFailure, SolverStats};
pub use crate::state::{attitude_from_paper_euler, body_rates_from_paper, paper_euler};
use crate::vehicle::VehicleParams;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// Length of the state vector.
pub const N: usize = 17;
/// World position, m.
pub const POS: Range<usize> = 0..3;
/// World velocity, m/s.
pub const VEL: Range<usize> = 3..6;
/// Attitude quaternion (w, x, y, z), body to world.
pub const QUAT: Range<usize> = 6..10;
/// Body rates, rad/s.
pub const RATES: Range<usize> = 10..13;
/// Rotor speeds, rad/s.
pub const ROTORS: Range<usize> = 13..17;

/// The true vehicle: what the controller's nominal model leaves out lives here.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RigidBodyParams {
    /// Products of inertia Ixy, Ixz, Iyz, kg m^2 (the tensor is [[Ixx,-Ixy,-Ixz],...]); zero by default.
    pub products_of_inertia: [f64; 3],
    /// Linear drag coefficients along body x, y, z, N s/m: F = -R D R^T v_air.
    pub drag_coeffs_nspm: [f64; 3],
    /// Rotor layout: "plus" (the paper's) or "x".
    pub frame: Frame,
    /// For an X frame, the rotors' offsets (|x_b|, |y_b|) from the centre of mass, m; by default
    /// both equal `vehicle.arm_m` (the moment arm).
    pub rotor_offsets_m: Option<[f64; 2]>,
    pub rotor: RotorParams,
}

impl Default for RigidBodyParams {
    fn default() -> Self {
        Self {
            products_of_inertia: [0.0; 3],
            drag_coeffs_nspm: DEFAULT_DRAG_COEFFS_NSPM,
            frame: Frame::Plus,
            rotor_offsets_m: None,
            rotor: RotorParams::default(),
        }
    }
}

impl RigidBodyParams {
    /// Checks the rotors, the drag and the inertia tensor; keys relative to `[plant.rigid_body]`.
    pub fn validate(&self, v: &VehicleParams) -> Result<(), FieldError> {
        self.rotor.validate().within("rotor")?;
        for (i, d) in self.drag_coeffs_nspm.iter().enumerate() {
            if !(d.is_finite() && *d >= 0.0) {
                return Err(FieldError::new(
                    format!("drag_coeffs_nspm[{i}]"),
                    format!("{d} must be a finite number >= 0"),
                ));
            }
        }
        if let Some(o) = self.rotor_offsets_m {
            for (i, a) in o.iter().enumerate() {
                if !(a.is_finite() && *a > 0.0) {
                    return Err(FieldError::new(
                        format!("rotor_offsets_m[{i}]"),
                        format!("{a} must be a positive distance, m"),
                    ));
                }
            }
            if self.frame == Frame::Plus {
                return Err(FieldError::new(
                    "rotor_offsets_m",
                    "is for an X frame: set frame = \"x\", or leave it out (a plus frame's rotors sit at vehicle.arm_m)",
                ));
            }
        }
        if let Some(i) = self.products_of_inertia.iter().position(|p| !p.is_finite()) {
            return Err(FieldError::new(format!("products_of_inertia[{i}]"), "must be a finite number"));
        }
        let eig = inertia_tensor(v, &self.products_of_inertia).symmetric_eigenvalues();
        if eig.iter().any(|e| *e <= 0.0) {
            return Err(FieldError::new(
                "products_of_inertia",
                format!(
                    "the inertia tensor must be positive definite (its smallest eigenvalue is {:e} kg m^2): make the products smaller than the principal moments",
                    eig.min()
                ),
            ));
        }
        Ok(())
    }
}

impl RigidBodyParams {
    /// The X frame's rotor offsets (a_x, a_y), m, for moment arm `arm_m`.
    pub fn offsets_m(&self, arm_m: f64) -> [f64; 2] {
        self.rotor_offsets_m.unwrap_or([arm_m, arm_m])
    }

    /// The mixer of this airframe with moment arm `arm_m`.
    pub fn mixer(&self, arm_m: f64) -> Mixer {
        Mixer::for_airframe(&self.rotor, self.frame, self.offsets_m(arm_m), arm_m)
    }
}

fn inertia_tensor(v: &VehicleParams, p: &[f64; 3]) -> Matrix3<f64> {
    let [ixy, ixz, iyz] = *p;
    Matrix3::new(v.ixx, -ixy, -ixz, -ixy, v.iyy, -iyz, -ixz, -iyz, v.izz)
}

/// What the state derivative needs that is fixed over one control interval (the payload, the
/// rotors' effectiveness, the airframe): gathered once per `advance`, not once per stage.
#[derive(Debug, Clone, Copy)]
struct Interval {
    /// 1 / m, 1/kg: the stages multiply where they would divide.
    inv_mass: f64,
    gravity_mps2: f64,
    /// 1 / tau of the motor lag, 1/s.
    inv_motor_time_constant: f64,
    rotor_inertia_kgm2: f64,
    /// eta_i k_f: rotor i's thrust per w^2, N s^2.
    thrust_per_w2: [f64; 4],
    /// -s_i eta_i k_m: rotor i's drag torque about z_b per w^2, N m s^2.
    yaw_per_w2: [f64; 4],
    arm_m: f64,
    offsets_m: [f64; 2],
    com_offset_m: [f64; 3],
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    /// No products of inertia: J w and J^-1 tau as three products (the same values: the
    /// off-diagonal terms are zeros).
    diagonal: bool,
    drag_coeffs_nspm: [f64; 3],
    mixer: Mixer,
}

impl Interval {
    fn of(rb: &RigidBody) -> Self {
        let (kf, km) = (rb.mixer.kf, rb.mixer.km);
        Self {
            inv_mass: 1.0 / (rb.vehicle.mass_kg * rb.payload.mass_scale),
            gravity_mps2: rb.vehicle.gravity_mps2,
            inv_motor_time_constant: 1.0 / rb.params.rotor.motor_time_constant_s,
            rotor_inertia_kgm2: rb.params.rotor.rotor_inertia_kgm2,
            thrust_per_w2: std::array::from_fn(|i| rb.eta[i] * kf),
            yaw_per_w2: std::array::from_fn(|i| -SPIN[i] * rb.eta[i] * km),
            arm_m: rb.vehicle.arm_m,
            offsets_m: rb.params.offsets_m(rb.vehicle.arm_m),
            com_offset_m: rb.payload.com_offset_m,
            inertia: rb.inertia,
            inertia_inv: rb.inertia_inv,
            diagonal: rb.params.products_of_inertia == [0.0; 3],
            drag_coeffs_nspm: rb.params.drag_coeffs_nspm,
            mixer: rb.mixer,
        }
    }

    /// m v for m = J or J^-1: three products when the inertia is diagonal.
    #[inline(always)]
    fn times(&self, m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        if self.diagonal {
            Vector3::new(m[(0, 0)] * v.x, m[(1, 1)] * v.y, m[(2, 2)] * v.z)
        } else {
            m * v
        }
    }

    /// The state derivative for held rotor speed commands `w_cmd`, channel disturbance `delta`
    /// and `wind`, world frame.
    #[inline(always)]
    fn derivative(&self, x: &[f64; N], w_cmd: &[f64; 4], delta: [f64; 4], wind: Vector3<f64>, dx: &mut [f64; N]) {
        let v = Vector3::from_column_slice(&x[VEL]);
        let [qw, qi, qj, qk] = [0, 1, 2, 3].map(|n| x[QUAT.start + n]);
        let q = UnitQuaternion::new_unchecked(Quaternion::new(qw, qi, qj, qk));
        let w = Vector3::from_column_slice(&x[RATES]);
        let speeds: [f64; 4] = std::array::from_fn(|i| x[ROTORS.start + i]);
        let dspeeds: [f64; 4] = std::array::from_fn(|i| (w_cmd[i] - speeds[i]) * self.inv_motor_time_constant); // motor lag
                                                                                                                // T_i = eta_i k_f w_i^2; the rotors' drag torques -s_i eta_i k_m w_i^2 about z_b.
        let forces: [f64; 4] = std::array::from_fn(|i| self.thrust_per_w2[i] * speeds[i] * speeds[i]);
        let yaw: [f64; 4] = std::array::from_fn(|i| self.yaw_per_w2[i] * speeds[i] * speeds[i]);
        let thrust = forces[0] + forces[1] + forces[2] + forces[3];
        let drag_yaw = yaw[0] + yaw[1] + yaw[2] + yaw[3];
        // A shifted centre of mass r leaves the thrust acting at -r from it: moment (-r) x F.
        let r = self.com_offset_m;
        let com_moment = Vector3::new(-r[0], -r[1], -r[2]).cross(&Vector3::new(0.0, 0.0, thrust));
        let (tau_x, tau_y) = self.mixer.roll_pitch_torques(&forces, self.arm_m, self.offsets_m);
        let tau = Vector3::new(tau_x, tau_y, drag_yaw) + com_moment;
        // Rotor angular momentum along z_b and its rate (reaction torque of spinning the rotors up).
        let jr = self.rotor_inertia_kgm2;
        let h_rotor = (SPIN[0] * speeds[0] + SPIN[1] * speeds[1] + SPIN[2] * speeds[2] + SPIN[3] * speeds[3]) * jr;
        let dh_rotor = (SPIN[0] * dspeeds[0] + SPIN[1] * dspeeds[1] + SPIN[2] * dspeeds[2] + SPIN[3] * dspeeds[3]) * jr;
        let h = self.times(&self.inertia, &w) + Vector3::new(0.0, 0.0, h_rotor);
        // Euler's equation for airframe + rotors: J w' = tau - w x (J w + h_r) - h_r'.
        // The paper's channel disturbances act as angular accelerations (signs: conventions.md).
        let dw = self.times(&self.inertia_inv, &(tau - w.cross(&h) - Vector3::new(0.0, 0.0, dh_rotor)))
            + Vector3::new(-delta[1], -delta[2], delta[3]);
        // Translation: thrust along z_b, linear drag on the air-relative velocity, gravity.
        let v_air_body = q.inverse_transform_vector(&(v - wind));
        let d = &self.drag_coeffs_nspm;
        let drag_body = Vector3::new(-d[0] * v_air_body.x, -d[1] * v_air_body.y, -d[2] * v_air_body.z);
        let f_world = q.transform_vector(&(Vector3::new(0.0, 0.0, thrust) + drag_body));
        let acc = f_world * self.inv_mass + Vector3::new(0.0, 0.0, -self.gravity_mps2 + delta[0]);
        // q' = q (0, w) / 2
        let dq = q.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
        dx[POS].copy_from_slice(v.as_slice());
        dx[VEL].copy_from_slice(acc.as_slice());
        dx[QUAT].copy_from_slice(&[dq.w, dq.i, dq.j, dq.k]);
        dx[RATES].copy_from_slice(dw.as_slice());
        dx[ROTORS].copy_from_slice(&dspeeds);
    }
}

/// The rigid-body plant.
#[derive(Debug, Clone)]
pub struct RigidBody {
    pub vehicle: VehicleParams,
    pub params: RigidBodyParams,
    pub mixer: Mixer,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    x: [f64; N],
    solver: Solver,
    /// The payload the inertia (and its inverse) were last built for.
    payload: Payload,
    eta: [f64; 4],
}

impl RigidBody {
    /// Starts at `initial` with every rotor spinning at hover speed.
    pub fn new(vehicle: VehicleParams, params: RigidBodyParams, initial: VehicleState, solver: SolverConfig) -> Self {
        let inertia = inertia_tensor(&vehicle, &params.products_of_inertia);
        // Positive definite by validation; fall back to the diagonal inverse otherwise.
        let inertia_inv = inertia.try_inverse().unwrap_or_else(|| {
            Matrix3::from_diagonal(&Vector3::new(1.0 / vehicle.ixx, 1.0 / vehicle.iyy, 1.0 / vehicle.izz))
        });
        let mixer = params.mixer(vehicle.arm_m);
        let q = attitude_from_paper_euler(initial.euler_rad);
        let w = body_rates_from_paper(initial.euler_rad, initial.euler_rate_radps);
        let w_hover = mixer.speed_for_force(vehicle.weight_n() / 4.0);
        let mut x = [0.0; N];
        x[POS].copy_from_slice(&initial.position_m);
        x[VEL].copy_from_slice(&initial.velocity_mps);
        x[QUAT].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        x[RATES].copy_from_slice(w.as_slice());
        x[ROTORS].fill(w_hover.clamp(params.rotor.min_speed_radps, params.rotor.max_speed_radps));
        Self {
            vehicle,
            params,
            mixer,
            inertia,
            inertia_inv,
            x,
            solver: Solver::new(solver),
            payload: Payload::default(),
            eta: [1.0; 4],
        }
    }

    /// Rebuilds the inertia for a payload state (only when it changed).
    fn set_payload(&mut self, p: Payload) {
        if p == self.payload {
            return;
        }
        self.payload = p;
        self.inertia = inertia_tensor(&self.vehicle, &self.params.products_of_inertia) * p.inertia_scale;
        if let Some(inv) = self.inertia.try_inverse() {
            self.inertia_inv = inv;
        }
    }

    /// The state derivative now (tests of the physical effects).
    pub fn derivative_now(&self, wind: [f64; 3]) -> [f64; N] {
        let w = self.rotor_speeds();
        let mut dx = [0.0; N];
        self.derivative(&self.x, &w, [0.0; 4], Vector3::from(wind), &mut dx);
        dx
    }

    /// Applies the payload and rotor state of `loads` without integrating (tests).
    pub fn settle(&mut self, loads: &dyn Loads) {
        self.set_payload(loads.payload());
        self.eta = loads.rotor_effectiveness();
    }

    /// Sets the rotor speeds directly (tests: a torque-free body has them at zero).
    pub fn set_rotor_speeds(&mut self, w: [f64; 4]) {
        self.x[ROTORS].copy_from_slice(&w);
    }

    /// Sets body rates, rad/s (tests).
    pub fn set_body_rates(&mut self, w: [f64; 3]) {
        self.x[RATES].copy_from_slice(&w);
    }

    pub fn attitude(&self) -> UnitQuaternion<f64> {
        let [w, i, j, k] = [0, 1, 2, 3].map(|n| self.x[QUAT.start + n]);
        UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k))
    }

    pub fn body_rates(&self) -> Vector3<f64> {
        Vector3::from_column_slice(&self.x[RATES])
    }

    /// Rotor speeds, rad/s.
    pub fn rotor_speeds(&self) -> [f64; 4] {
        [0, 1, 2, 3].map(|n| self.x[ROTORS.start + n])
    }

    pub fn inertia(&self) -> Matrix3<f64> {
        self.inertia
    }

    /// Rotational kinetic energy, J (rotors excluded).
    pub fn rotational_energy(&self) -> f64 {
        let w = self.body_rates();
        0.5 * w.dot(&(self.inertia * w))
    }

    /// Angular momentum of the airframe in the world frame, N m s (rotors excluded).
    pub fn angular_momentum_world(&self) -> Vector3<f64> {
        self.attitude() * (self.inertia * self.body_rates())
    }

    /// State derivative for held rotor speed commands `w_cmd` and channel disturbance `delta`.
    #[inline]
    fn derivative(&self, x: &[f64; N], w_cmd: &[f64; 4], delta: [f64; 4], wind: Vector3<f64>, dx: &mut [f64; N]) {
        Interval::of(self).derivative(x, w_cmd, delta, wind, dx)
    }
    /// Integrates with the rotor speed commands held. A command outside the rotors' speed range
    /// is clamped first: a motor cannot be asked to lag toward a speed it cannot reach.
    pub fn advance_with_speed_commands(
        &mut self,
        t0: f64,
        t1: f64,
        w_cmd: [f64; 4],
        loads: &dyn Loads,
    ) -> Result<(), SolverFailure> {
        self.set_payload(loads.payload());
        self.eta = loads.rotor_effectiveness();
        let (wmin, wmax) = (self.params.rotor.min_speed_radps, self.params.rotor.max_speed_radps);
        let w_cmd = w_cmd.map(|w| w.clamp(wmin, wmax));
        let mut at = StageLoads::new(loads);
        let interval = Interval::of(self);
        let mut f = |t: f64, s: &[f64; N], ds: &mut [f64; N]| {
            let (accel, wind) = at.at(t);
            let wind = if at.has_wind() { Vector3::from(wind) } else { Vector3::zeros() };
            interval.derivative(s, &w_cmd, accel, wind, ds)
        };
        let mut post = |s: &mut [f64; N]| {
            let n = s[QUAT].iter().map(|v| v * v).sum::<f64>().sqrt();
            for v in &mut s[QUAT] {
                *v /= n;
            }
            for v in &mut s[ROTORS] {
                *v = v.clamp(wmin, wmax);
            }
        };
        self.solver.advance(&mut f, &mut post, t0, t1, &mut self.x)
    }
}

impl Plant for RigidBody {
    fn name(&self) -> &'static str {
        "rigid_body"
    }

    fn state(&self) -> VehicleState {
        let (euler, rates) = paper_euler(&self.attitude(), &self.body_rates());
        VehicleState {
            position_m: [0, 1, 2].map(|n| self.x[POS.start + n]),
            velocity_mps: [0, 1, 2].map(|n| self.x[VEL.start + n]),
            euler_rad: euler,
            euler_rate_radps: rates,
        }
    }

    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, loads: &dyn Loads) -> Result<(), SolverFailure> {
        let w_cmd = self.mixer.allocate(cmd).map(|f| self.mixer.speed_for_force(f));
        self.advance_with_speed_commands(t0, t1, w_cmd, loads)
    }

    fn rotor_speeds_radps(&self) -> Option<[f64; 4]> {
        Some(self.rotor_speeds())
    }

    /// The wrench of the rotors at their present speeds (k_f w^2 per rotor through the mixer):
    /// with motor lag and saturation it differs from the command.
    fn delivered(&self) -> Option<Command> {
        let w = self.rotor_speeds();
        let f: [f64; 4] = std::array::from_fn(|i| self.eta[i] * self.mixer.kf * w[i] * w[i]);
        Some(self.mixer.forces_to_command(&f))
    }

    fn solver_stats(&self) -> SolverStats {
        self.solver.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PaperModel;

    fn none() -> &'static dyn Loads {
        &()
    }

    #[test]
    fn euler_round_trip() {
        for e in [[0.1, -0.2, 0.3], [-0.5, 0.4, -2.0], [0.0, 0.0, 3.0]] {
            let r = [0.3, -0.7, 0.2];
            let q = attitude_from_paper_euler(e);
            let w = body_rates_from_paper(e, r);
            let (e2, r2) = paper_euler(&q, &w);
            for i in 0..3 {
                assert!((e[i] - e2[i]).abs() < 1e-12, "{e:?} {e2:?}");
                assert!((r[i] - r2[i]).abs() < 1e-12, "{r:?} {r2:?}");
            }
        }
    }

    #[test]
    fn thrust_direction_matches_paper_convention() {
        let (phi, theta) = (0.3, -0.2);
        let q = attitude_from_paper_euler([phi, theta, 0.0]);
        let d = q.transform_vector(&Vector3::z());
        let want = Vector3::new(-theta.sin(), theta.cos() * phi.sin(), theta.cos() * phi.cos());
        assert!((d - want).norm() < 1e-14, "{d} vs {want}");
    }

    #[test]
    fn hover_stays_put() {
        let v = VehicleParams::default();
        let p0 = [1.0, 2.0, 3.0];
        let mut rb = RigidBody::new(v, RigidBodyParams::default(), VehicleState::at_rest(p0), SolverConfig::default());
        let cmd = Command::hover(v.weight_n());
        for k in 0..10_000 {
            rb.advance(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, &cmd, none()).unwrap();
        }
        let s = rb.state();
        for (a, b) in s.position_m.iter().zip(p0) {
            assert!((a - b).abs() < 1e-9, "{s:?}");
        }
    }

    #[test]
    fn free_fall_and_constant_thrust_climb_match_closed_forms() {
        let v = VehicleParams::default();
        let params = RigidBodyParams { drag_coeffs_nspm: [0.0; 3], ..RigidBodyParams::default() };
        for factor in [0.0, 1.3] {
            let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0; 3]), SolverConfig::default());
            let w = rb.mixer.speed_for_force(factor * v.weight_n() / 4.0);
            rb.set_rotor_speeds([w; 4]);
            for k in 0..300 {
                rb.advance_with_speed_commands(k as f64 * 0.01, (k + 1) as f64 * 0.01, [w; 4], none()).unwrap();
            }
            let a = (factor - 1.0) * v.gravity_mps2;
            let s = rb.state();
            assert!(
                (s.position_m[2] - 0.5 * a * 9.0).abs() < 1e-9,
                "{factor}: z {} vs {}",
                s.position_m[2],
                0.5 * a * 9.0
            );
            assert!((s.velocity_mps[2] - 3.0 * a).abs() < 1e-9);
            assert!(s.position_m[0].abs() < 1e-12 && s.euler_rad.iter().all(|e| e.abs() < 1e-12));
        }
    }

    #[test]
    fn translational_acceleration_matches_paper_model() {
        // Same attitude and thrust, no drag, rotors at the speeds that deliver the command.
        let v = VehicleParams::default();
        let params = RigidBodyParams { drag_coeffs_nspm: [0.0; 3], ..RigidBodyParams::default() };
        for (phi, theta) in [(0.2, -0.1), (-0.3, 0.25), (0.0, 0.4)] {
            let st = VehicleState { euler_rad: [phi, theta, 0.0], ..VehicleState::at_rest([0.0; 3]) };
            let rb = RigidBody::new(v, params, st, SolverConfig::default());
            let cmd = Command { thrust_n: 9.0, ..Command::default() };
            let w = rb.mixer.allocate(&cmd).map(|f| rb.mixer.speed_for_force(f));
            let mut x = rb.x;
            x[ROTORS].copy_from_slice(&w);
            let mut dx = [0.0; N];
            rb.derivative(&x, &w, [0.0; 4], Vector3::zeros(), &mut dx);
            let mut xp = [0.0; crate::plant::paper::N];
            xp[3] = phi;
            xp[4] = theta;
            let mut dxp = [0.0; crate::plant::paper::N];
            PaperModel::derivative(&v, &xp, &cmd, [0.0; 4], &mut dxp);
            for i in 0..3 {
                assert!((dx[3 + i] - dxp[6 + i]).abs() < 1e-12, "axis {i}: {} vs {}", dx[3 + i], dxp[6 + i]);
            }
        }
    }

    #[test]
    fn torques_match_paper_model_signs() {
        // A small tau_phi / tau_theta / tau_psi gives the paper model's angular accelerations at rest.
        let v = VehicleParams::default();
        let rb =
            RigidBody::new(v, RigidBodyParams::default(), VehicleState::at_rest([0.0; 3]), SolverConfig::default());
        let cmd = Command { thrust_n: 8.0, tau_phi_n: 0.3, tau_theta_n: -0.2, tau_psi_nm: 0.01 };
        let w = rb.mixer.allocate(&cmd).map(|f| rb.mixer.speed_for_force(f));
        let mut x = rb.x;
        x[ROTORS].copy_from_slice(&w);
        let mut dx = [0.0; N];
        rb.derivative(&x, &w, [0.0; 4], Vector3::zeros(), &mut dx);
        let mut dxp = [0.0; crate::plant::paper::N];
        PaperModel::derivative(&v, &[0.0; 12], &cmd, [0.0; 4], &mut dxp);
        // Paper rates: phi' = -w_x, theta' = -w_y, psi' = w_z at level attitude.
        assert!((-dx[10] - dxp[9]).abs() < 1e-9, "{} {}", -dx[10], dxp[9]);
        assert!((-dx[11] - dxp[10]).abs() < 1e-9);
        assert!((dx[12] - dxp[11]).abs() < 1e-9);
    }

    #[test]
    fn torque_free_tumble_conserves_energy_and_momentum() {
        // Intermediate-axis (Dzhanibekov) tumble, then the same with a full, non-diagonal tensor.
        let v = VehicleParams::new(1.0, 0.2, 9.8, 0.01, 0.02, 0.028).unwrap();
        for products in [[0.0; 3], [0.001, -0.0005, 0.0008]] {
            let params = RigidBodyParams { products_of_inertia: products, ..RigidBodyParams::default() };
            params.validate(&v).unwrap();
            let mut rb =
                RigidBody::new(v, params, VehicleState::at_rest([0.0; 3]), SolverConfig::Rk4 { step_s: 2.5e-4 });
            rb.set_rotor_speeds([0.0; 4]);
            rb.set_body_rates([0.05, 3.0, 0.05]);
            let e0 = rb.rotational_energy();
            let l0 = rb.angular_momentum_world();
            let mut min_wy = f64::INFINITY;
            // Free fall too: gravity does not couple into rotation.
            for k in 0..1000 {
                rb.advance_with_speed_commands(k as f64 * 0.01, (k + 1) as f64 * 0.01, [0.0; 4], none()).unwrap();
                min_wy = min_wy.min(rb.body_rates().y);
            }
            let e1 = rb.rotational_energy();
            let l1 = rb.angular_momentum_world();
            assert!(((e1 - e0) / e0).abs() < 1e-9, "energy drift {}", (e1 - e0) / e0);
            assert!((l1 - l0).norm() / l0.norm() < 1e-9, "momentum drift {}", (l1 - l0).norm() / l0.norm());
            if products == [0.0; 3] {
                // It did tumble: the spin about the intermediate axis reverses.
                assert!(min_wy < -2.0, "min w_y {min_wy}");
            }
        }
    }

    #[test]
    fn speed_commands_beyond_the_limit_are_clamped_before_the_lag() {
        // From hover, a 1100 rad/s command on a 1000 rad/s motor must follow the lag toward
        // 1000 rad/s: w(t) = 1000 - (1000 - w0) e^(-t / tau), not toward 1100 clipped afterwards.
        let v = VehicleParams::default();
        let params = RigidBodyParams::default();
        let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, 100.0]), SolverConfig::default());
        let w0 = rb.rotor_speeds()[0];
        for k in 0..35 {
            rb.advance_with_speed_commands(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, [1100.0; 4], none()).unwrap();
        }
        let tau = params.rotor.motor_time_constant_s;
        let want = 1000.0 - (1000.0 - w0) * (-0.035 / tau).exp();
        let got = rb.rotor_speeds()[0];
        // RK4 at 1 ms on a 20 ms lag is exact to about 1e-5 rad/s; lagging toward the unclipped
        // 1100 would give 982 rad/s.
        assert!((got - want).abs() < 1e-3, "w(35 ms) = {got}, want {want}");
        assert!(got < 1000.0);
    }
}
