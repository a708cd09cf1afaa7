//! A rigid body with four rotors: unit-quaternion attitude, body rates, full 3x3 inertia, Euler's
//! equation with the rotors' gyroscopic and reaction torques, first-order motor lag, speed limits,
//! thrust k_f w^2 and drag torque k_m w^2, linear body drag. Body frame FLU (x forward, y left,
//! z up), world frame z up. The paper's Euler angles are read off the attitude (conventions.md):
//! with the Z-X-Y sequence R = Rz(psi) Rx(a) Ry(b), phi = -a and theta = -b.

use super::battery::{BatteryParams, BatteryReading, PowerTrain};
use super::rotor::{allocate, roll_pitch_torques, speed_for_force, Frame, Mixer, MixerLanes, RotorParams, SPIN};
use super::DEFAULT_DRAG_COEFFS_NSPM;
use super::{advance_lanes_by, Command, LanePlant, LaneStep, Loads, Payload, Plant, StageLoads, VehicleState};
use crate::error::{FieldError, Within};
use crate::lanes::{gather, scatter, Lane, Lanes, Real};
use crate::ode::{rk4_lanes, Solver, SolverConfig, SolverFailure, SolverStats};
pub use crate::state::{attitude_from_paper_euler, body_rates_from_paper, paper_euler};
use crate::state::{read_fast, EulerFollow};
use crate::vehicle::VehicleParams;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::cell::Cell;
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
// The layout `Interval::derivative_value` writes its array literal in.
const _: () = assert!(
    POS.start == 0 && VEL.start == 3 && QUAT.start == 6 && RATES.start == 10 && ROTORS.start == 13 && ROTORS.end == N
);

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
    /// Motors and propellers, the same for all four rotors.
    pub rotor: RotorParams,
    /// The power train: battery, motors, ESCs (`plant::battery`); absent: the rotors lag toward
    /// the commanded speed whatever the energy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub battery: Option<BatteryParams>,
    /// Ground effect on each rotor's thrust (Cheeseman and Bennett 1955); absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_effect: Option<GroundEffect>,
    /// Rotor drag (H force) and blade flapping moments as RotorPy's `Multirotor` with
    /// `aero = True`; absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotor_drag: Option<RotorDrag>,
}

/// `[plant.rigid_body.ground_effect]`: thrust in ground effect, per rotor at its own height z
/// above the ground plane z = 0 (world z up), I. C. Cheeseman and W. E. Bennett, "The effect of
/// the ground on a helicopter rotor in forward flight", ARC R&M 3021, 1955:
///
///   T_IGE / T_OGE = 1 / (1 - (R / (4 z))^2),  z clamped to at least `min_height_radii` R
///
/// (the formula's pole is at z = R / 4; at the default clamp z/R = 0.5 the ratio is 4/3, its
/// largest). R is `rotor.aero.radius_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundEffect {
    /// The lowest rotor height the formula is evaluated at, in rotor radii (> 0.25, the pole).
    pub min_height_radii: f64,
}

impl Default for GroundEffect {
    fn default() -> Self {
        Self { min_height_radii: 0.5 }
    }
}

impl GroundEffect {
    /// T_IGE / T_OGE at height `z_m` for rotor radius `radius_m`, with the clamp.
    pub fn thrust_ratio(&self, z_m: f64, radius_m: f64) -> f64 {
        let z = z_m.max(self.min_height_radii * radius_m);
        let k = radius_m / (4.0 * z);
        1.0 / (1.0 - k * k)
    }
}

/// `[plant.rigid_body.rotor_drag]`: RotorPy's rotor aerodynamics (`rotorpy/vehicles/
/// multirotor.py`, `compute_body_wrench` with `aero = True`; S. Folk et al., "RotorPy", 2023).
/// Rotor i at r_i (body, from the centre of mass), spinning at w_i, sees the air at
/// v_i = v_air,body + w x r_i and feels the H force and flapping moment
///
///   H_i = -w_i diag(k_d, k_d, k_z) v_i   at the hub (moment r_i x H_i)
///   M_flap,i = -k_flap w_i (v_i x e3)
///
/// RotorPy's parasitic drag (quadratic) and translational lift k_h are not taken: the rigid
/// body's `drag_coeffs_nspm` is its linear parasitic drag.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RotorDrag {
    /// k_d: in-plane rotor drag, N / (m/s) / (rad/s).
    pub k_d: f64,
    /// k_z: induced-inflow (axial) drag, N / (m/s) / (rad/s).
    pub k_z: f64,
    /// k_flap: flapping moment, N m / (m/s) / (rad/s).
    pub k_flap: f64,
}

impl RotorDrag {
    /// Keys relative to `[plant.rigid_body.rotor_drag]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        crate::error::non_negative("k_d", self.k_d)?;
        crate::error::non_negative("k_z", self.k_z)?;
        crate::error::non_negative("k_flap", self.k_flap)
    }
}

impl Default for RigidBodyParams {
    fn default() -> Self {
        Self {
            products_of_inertia: [0.0; 3],
            drag_coeffs_nspm: DEFAULT_DRAG_COEFFS_NSPM,
            frame: Frame::Plus,
            rotor_offsets_m: None,
            rotor: RotorParams::default(),
            battery: None,
            ground_effect: None,
            rotor_drag: None,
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
        if let Some(b) = &self.battery {
            b.validate().within("battery")?;
        }
        if let Some(g) = &self.ground_effect {
            let h = g.min_height_radii;
            if !(h.is_finite() && h > 0.25) {
                return Err(FieldError::new(
                    "ground_effect.min_height_radii",
                    format!("{h} must exceed 0.25 (the formula's pole at z = R/4); 0.5 caps the thrust ratio at 4/3"),
                ));
            }
        }
        if let Some(d) = &self.rotor_drag {
            d.validate().within("rotor_drag")?;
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

    /// Whether any of the effects that are off by default is on (battery, ground effect, rotor
    /// drag): such a body is advanced alone, not in lanes.
    pub fn has_effects(&self) -> bool {
        self.battery.is_some() || self.ground_effect.is_some() || self.rotor_drag.is_some()
    }

    /// The rotors' positions (x, y) in the body frame, m, 1 to 4.
    pub fn rotor_positions_m(&self, arm_m: f64) -> [[f64; 2]; 4] {
        match self.frame {
            Frame::Plus => [[arm_m, 0.0], [0.0, arm_m], [-arm_m, 0.0], [0.0, -arm_m]],
            Frame::X => {
                let [ax, ay] = self.offsets_m(arm_m);
                [[ax, ay], [-ax, ay], [-ax, -ay], [ax, -ay]]
            }
        }
    }

    /// The largest rotor speed available at the start, rad/s: `rotor.max_speed_radps`, or with a
    /// battery the smaller of it and the speed full duty reaches at the battery's initial state
    /// of charge under the hover load of `vehicle` (four rotors at hover speed).
    pub fn available_max_speed_radps(&self, vehicle: &VehicleParams) -> f64 {
        let wmax = self.rotor.max_speed_radps;
        let Some(b) = self.battery else { return wmax };
        let mixer = self.mixer(vehicle.arm_m);
        let hover = mixer.speed_for_force(vehicle.weight_n() / 4.0).clamp(self.rotor.min_speed_radps, wmax);
        let p = PowerTrain::new(b, mixer.km);
        let (v, _) = p.terminal(&[hover; 4]);
        p.speed_at_voltage(v).min(wmax)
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
/// rotors' effectiveness, the airframe): gathered once per `advance`, not once per stage. On
/// `f64` for one vehicle, on `Lanes<L>` for L vehicles integrated side by side
/// (`advance_lanes`): the same formula, each lane that vehicle's numbers bit for bit.
#[derive(Debug, Clone, Copy)]
struct Interval<T: Real = f64> {
    /// 1 / m, 1/kg: the stages multiply where they would divide.
    inv_mass: T,
    gravity_mps2: T,
    /// 1 / tau of the motor lag, 1/s.
    inv_motor_time_constant: T,
    rotor_inertia_kgm2: T,
    /// eta_i k_f: rotor i's thrust per w^2, N s^2.
    thrust_per_w2: [T; 4],
    /// -s_i eta_i k_m: rotor i's drag torque about z_b per w^2, N m s^2.
    yaw_per_w2: [T; 4],
    arm_m: T,
    offsets_m: [T; 2],
    com_offset_m: [T; 3],
    /// J and J^-1, kg m^2 and its inverse, column by column (nalgebra's storage: `m[c][r]`).
    inertia: [[T; 3]; 3],
    inertia_inv: [[T; 3]; 3],
    /// No products of inertia: J w and J^-1 tau as three products (the same values: the
    /// off-diagonal terms are zeros).
    diagonal: bool,
    drag_coeffs_nspm: [T; 3],
    frame: Frame,
    /// Ground effect on (`RigidBodyParams::ground_effect`); off in lanes (`lanes_with`).
    ground_effect: bool,
    /// Rotor radius R, m, and the lowest rotor height the ground effect is evaluated at, m.
    rotor_radius_m: T,
    ground_min_height_m: T,
    /// Rotor drag and flapping on (`RigidBodyParams::rotor_drag`); off in lanes.
    rotor_drag: bool,
    /// k_d, k_z, k_flap.
    rotor_drag_coeffs: [T; 3],
    /// The rotors' positions from the centre of mass, body frame, m.
    rotor_pos_m: [[T; 3]; 4],
}

impl Interval {
    /// Zeros: what a body holds until its own is built (`RigidBody::new`).
    fn placeholder() -> Self {
        Self {
            inv_mass: 0.0,
            gravity_mps2: 0.0,
            inv_motor_time_constant: 0.0,
            rotor_inertia_kgm2: 0.0,
            thrust_per_w2: [0.0; 4],
            yaw_per_w2: [0.0; 4],
            arm_m: 0.0,
            offsets_m: [0.0; 2],
            com_offset_m: [0.0; 3],
            inertia: [[0.0; 3]; 3],
            inertia_inv: [[0.0; 3]; 3],
            diagonal: true,
            drag_coeffs_nspm: [0.0; 3],
            frame: Frame::Plus,
            ground_effect: false,
            rotor_radius_m: 0.0,
            ground_min_height_m: 0.0,
            rotor_drag: false,
            rotor_drag_coeffs: [0.0; 3],
            rotor_pos_m: [[0.0; 3]; 4],
        }
    }

    #[inline(always)]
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
            inertia: rb.inertia.data.0,
            inertia_inv: rb.inertia_inv.data.0,
            diagonal: rb.params.products_of_inertia == [0.0; 3],
            drag_coeffs_nspm: rb.params.drag_coeffs_nspm,
            frame: rb.mixer.frame,
            ground_effect: rb.params.ground_effect.is_some(),
            rotor_radius_m: rb.params.rotor.aero.radius_m,
            ground_min_height_m: rb.params.ground_effect.map_or(0.0, |g| g.min_height_radii)
                * rb.params.rotor.aero.radius_m,
            rotor_drag: rb.params.rotor_drag.is_some(),
            rotor_drag_coeffs: rb.params.rotor_drag.map_or([0.0; 3], |d| [d.k_d, d.k_z, d.k_flap]),
            rotor_pos_m: {
                let c = rb.payload.com_offset_m;
                rb.params.rotor_positions_m(rb.vehicle.arm_m).map(|[x, y]| [x - c[0], y - c[1], -c[2]])
            },
        }
    }
}

impl<V: Real> Interval<V> {
    /// The intervals of L vehicles side by side; all of one frame and one inertia shape
    /// (`RigidBody::lanes_with`).
    #[inline(always)]
    fn gather<const L: usize>(iv: [&Interval; L]) -> Self
    where
        V: Lane<L>,
    {
        macro_rules! lanes {
            ($($f:tt)+) => {
                V::from_fn(|l| iv[l].$($f)+)
            };
        }
        Self {
            inv_mass: lanes!(inv_mass),
            gravity_mps2: lanes!(gravity_mps2),
            inv_motor_time_constant: lanes!(inv_motor_time_constant),
            rotor_inertia_kgm2: lanes!(rotor_inertia_kgm2),
            thrust_per_w2: std::array::from_fn(|i| lanes!(thrust_per_w2[i])),
            yaw_per_w2: std::array::from_fn(|i| lanes!(yaw_per_w2[i])),
            arm_m: lanes!(arm_m),
            offsets_m: std::array::from_fn(|i| lanes!(offsets_m[i])),
            com_offset_m: std::array::from_fn(|i| lanes!(com_offset_m[i])),
            inertia: std::array::from_fn(|c| std::array::from_fn(|r| lanes!(inertia[c][r]))),
            inertia_inv: std::array::from_fn(|c| std::array::from_fn(|r| lanes!(inertia_inv[c][r]))),
            diagonal: iv[0].diagonal,
            drag_coeffs_nspm: std::array::from_fn(|i| lanes!(drag_coeffs_nspm[i])),
            frame: iv[0].frame,
            ground_effect: iv[0].ground_effect,
            rotor_radius_m: lanes!(rotor_radius_m),
            ground_min_height_m: lanes!(ground_min_height_m),
            rotor_drag: iv[0].rotor_drag,
            rotor_drag_coeffs: std::array::from_fn(|i| lanes!(rotor_drag_coeffs[i])),
            rotor_pos_m: std::array::from_fn(|r| std::array::from_fn(|i| lanes!(rotor_pos_m[r][i]))),
        }
    }
}

/// a x b, in nalgebra's order of operations (`Vector3::cross`).
#[inline(always)]
fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline(always)]
fn add3<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub3<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// v rotated by the unit quaternion (w, u), as nalgebra's `UnitQuaternion * Vector3`:
/// t = 2 u x v, v' = w t + u x t + v.
#[inline(always)]
fn rotate<T: Real>(w: T, u: [T; 3], v: [T; 3]) -> [T; 3] {
    let two = T::splat(2.0);
    let t = cross(u, v).map(|c| c * two);
    let c = cross(u, t);
    add3(add3(t.map(|ti| ti * w), c), v)
}

impl<T: Real> Interval<T> {
    /// m v for m = J or J^-1: three products when the inertia is diagonal; otherwise in
    /// nalgebra's order (column by column, as `Matrix3 * Vector3`).
    #[inline(always)]
    fn times(&self, m: &[[T; 3]; 3], v: [T; 3]) -> [T; 3] {
        if self.diagonal {
            [m[0][0] * v[0], m[1][1] * v[1], m[2][2] * v[2]]
        } else {
            std::array::from_fn(|r| m[0][r] * v[0] + m[1][r] * v[1] + m[2][r] * v[2])
        }
    }

    /// The state derivative for held rotor speed commands `w_cmd`, channel disturbance `delta`
    /// and `wind`, world frame. The operations are those nalgebra's vector and quaternion types
    /// performed here before, less their products with zero and the sums with them (an `x * 0`
    /// added changes a finite sum only in the sign of a zero): on `f64` the same numbers as
    /// nalgebra's formula wherever that is finite, signed zeros aside (test
    /// `the_derivative_is_nalgebras_but_for_the_sign_of_zero`).
    #[inline(always)]
    fn derivative(&self, x: &[T; N], w_cmd: &[T; 4], delta: [T; 4], wind: [T; 3], dx: &mut [T; N]) {
        *dx = self.derivative_value(x, w_cmd, delta, wind);
    }

    /// `derivative` as a new array (what the RK4 stages of bodies in lanes take: no zeros
    /// stored first, `Rhs::value`).
    #[inline(always)]
    fn derivative_value(&self, x: &[T; N], w_cmd: &[T; 4], delta: [T; 4], wind: [T; 3]) -> [T; N] {
        let v = [x[VEL.start], x[VEL.start + 1], x[VEL.start + 2]];
        let [qw, qi, qj, qk] = [0, 1, 2, 3].map(|n| x[QUAT.start + n]);
        let w = [x[RATES.start], x[RATES.start + 1], x[RATES.start + 2]];
        let speeds: [T; 4] = std::array::from_fn(|i| x[ROTORS.start + i]);
        let dspeeds: [T; 4] = std::array::from_fn(|i| (w_cmd[i] - speeds[i]) * self.inv_motor_time_constant); // motor lag
                                                                                                              // T_i = eta_i k_f w_i^2; the rotors' drag torques -s_i eta_i k_m w_i^2 about z_b.
        let mut forces: [T; 4] = std::array::from_fn(|i| self.thrust_per_w2[i] * speeds[i] * speeds[i]);
        if self.ground_effect {
            // Each rotor's height z_i = z + (R r_i)_z (the rotation's third row), clamped, and
            // T_i / (1 - (R / (4 z_i))^2) (Cheeseman and Bennett 1955; `GroundEffect`).
            let two = T::splat(2.0);
            let (r31, r32, r33) =
                (two * (qi * qk - qw * qj), two * (qj * qk + qw * qi), T::splat(1.0) - two * (qi * qi + qj * qj));
            for (f, p) in forces.iter_mut().zip(&self.rotor_pos_m) {
                let z = (x[POS.start + 2] + r31 * p[0] + r32 * p[1] + r33 * p[2]).max_of(self.ground_min_height_m);
                let k = self.rotor_radius_m / (T::splat(4.0) * z);
                *f = *f / (T::splat(1.0) - k * k);
            }
        }
        let yaw: [T; 4] = std::array::from_fn(|i| self.yaw_per_w2[i] * speeds[i] * speeds[i]);
        let thrust = forces[0] + forces[1] + forces[2] + forces[3];
        let drag_yaw = yaw[0] + yaw[1] + yaw[2] + yaw[3];
        // A shifted centre of mass r leaves the thrust acting at -r from it: moment
        // (-r) x (0, 0, T) = (-r_y T, r_x T, 0).
        let r = self.com_offset_m;
        let (tau_x, tau_y) = roll_pitch_torques(self.frame, &forces, self.arm_m, self.offsets_m);
        let mut tau = [tau_x - r[1] * thrust, tau_y + r[0] * thrust, drag_yaw];
        let v_air_body = rotate(qw, [-qi, -qj, -qk], sub3(v, wind)); // q^-1 (v - wind)
                                                                     // Rotor drag and flapping (RotorPy's `compute_body_wrench`, aero on; `RotorDrag`).
        let mut h_force = [T::splat(0.0); 3];
        if self.rotor_drag {
            let [kd, kz, kflap] = self.rotor_drag_coeffs;
            for (p, wi) in self.rotor_pos_m.iter().zip(speeds) {
                let va = add3(v_air_body, cross(w, *p));
                let h = [-(kd * wi * va[0]), -(kd * wi * va[1]), -(kz * wi * va[2])];
                h_force = add3(h_force, h);
                let flap = [-(kflap * wi * va[1]), kflap * wi * va[0], T::splat(0.0)];
                tau = add3(add3(tau, cross(*p, h)), flap);
            }
        }
        // Rotor angular momentum along z_b and its rate (reaction torque of spinning the rotors up).
        let jr = self.rotor_inertia_kgm2;
        let s = SPIN.map(T::splat);
        let h_rotor = (s[0] * speeds[0] + s[1] * speeds[1] + s[2] * speeds[2] + s[3] * speeds[3]) * jr;
        let dh_rotor = (s[0] * dspeeds[0] + s[1] * dspeeds[1] + s[2] * dspeeds[2] + s[3] * dspeeds[3]) * jr;
        let jw = self.times(&self.inertia, w);
        let h = [jw[0], jw[1], jw[2] + h_rotor];
        // Euler's equation for airframe + rotors: J w' = tau - w x (J w + h_r) - h_r'.
        // The paper's channel disturbances act as angular accelerations (signs: conventions.md).
        let m = sub3(tau, cross(w, h));
        let dw = add3(self.times(&self.inertia_inv, [m[0], m[1], m[2] - dh_rotor]), [-delta[1], -delta[2], delta[3]]);
        // Translation: thrust along z_b, linear drag on the air-relative velocity, gravity.
        let d = &self.drag_coeffs_nspm;
        let mut f_body = [-d[0] * v_air_body[0], -d[1] * v_air_body[1], thrust + -d[2] * v_air_body[2]];
        if self.rotor_drag {
            f_body = add3(f_body, h_force);
        }
        let f_world = rotate(qw, [qi, qj, qk], f_body);
        let inv_mass = self.inv_mass;
        let acc =
            [f_world[0] * inv_mass, f_world[1] * inv_mass, f_world[2] * inv_mass + (-self.gravity_mps2 + delta[0])];
        // q' = q (0, w) / 2, in nalgebra's order (`Quaternion * Quaternion`, then `* 0.5`).
        let half = T::splat(0.5);
        let dq = [
            -(qi * w[0]) - qj * w[1] - qk * w[2],
            qw * w[0] + qj * w[2] - qk * w[1],
            qw * w[1] - qi * w[2] + qk * w[0],
            qw * w[2] + qi * w[1] - qj * w[0],
        ]
        .map(|c| c * half);
        // In the state's order: POS, VEL, QUAT, RATES, ROTORS.
        [
            v[0], v[1], v[2], acc[0], acc[1], acc[2], dq[0], dq[1], dq[2], dq[3], dw[0], dw[1], dw[2], dspeeds[0],
            dspeeds[1], dspeeds[2], dspeeds[3],
        ]
    }
}

/// After every accepted step: the quaternion renormalised, the rotor speeds clamped to their
/// range (`wmin`, `wmax`). On one state or on lanes of states (the same numbers lane by lane).
#[inline(always)]
fn renormalise<T: Real>(s: &mut [T; N], wmin: T, wmax: T) {
    // As `iter().sum()` adds (from -0.0, left to right).
    let mut sq = T::splat(-0.0);
    for v in &s[QUAT] {
        sq += *v * *v;
    }
    let n = sq.sqrt();
    for v in &mut s[QUAT] {
        *v = *v / n;
    }
    for v in &mut s[ROTORS] {
        *v = v.clamp_to(wmin, wmax);
    }
}

/// The rigid-body plant.
#[derive(Debug, Clone)]
pub struct RigidBody {
    // Private, read through `vehicle()`, `params()`, `mixer()`: `interval` is built from them.
    vehicle: VehicleParams,
    params: RigidBodyParams,
    mixer: Mixer,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    x: [f64; N],
    solver: Solver,
    /// The payload the inertia (and its inverse) were last built for.
    payload: Payload,
    eta: [f64; 4],
    /// `Interval::of(self)`, rebuilt only where the payload or the rotors' effectiveness moved
    /// (a payload drop or a rotor fault: once or twice a flight). Built fresh every control
    /// period it was a twentieth of a side-by-side flight's time (two divisions, the layout).
    interval: Interval,
    /// The libm bases of the readout's attitude angles (`state::EulerFollow`): a cache that
    /// `state` moves, so a `Cell` (the state stays a function of `x`, within rounding).
    readout: Cell<EulerFollow>,
    /// The battery, motors and ESCs, where `params.battery` is set.
    power: Option<PowerTrain>,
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
        let mut rb = Self {
            vehicle,
            params,
            mixer,
            inertia,
            inertia_inv,
            x,
            solver: Solver::new(solver),
            payload: Payload::default(),
            eta: [1.0; 4],
            interval: Interval::placeholder(),
            readout: Cell::new(EulerFollow::default()),
            power: params.battery.map(|b| PowerTrain::new(b, mixer.km)),
        };
        rb.interval = Interval::of(&rb);
        rb
    }

    /// The nominal vehicle this body is built from.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// The airframe's parameters beyond the design model.
    pub fn params(&self) -> &RigidBodyParams {
        &self.params
    }

    /// The rotors' mixer.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// The power train, where the body has a battery.
    pub fn power(&self) -> Option<&PowerTrain> {
        self.power.as_ref()
    }

    /// Rebuilds the inertia and its inverse for a payload state, only when it changed; returns
    /// whether it did.
    fn set_payload(&mut self, p: Payload) -> bool {
        if p == self.payload {
            return false;
        }
        self.payload = p;
        self.inertia = inertia_tensor(&self.vehicle, &self.params.products_of_inertia) * p.inertia_scale;
        if let Some(inv) = self.inertia.try_inverse() {
            self.inertia_inv = inv;
        }
        true
    }

    /// The state derivative now (tests of the physical effects).
    pub fn derivative_now(&self, wind: [f64; 3]) -> [f64; N] {
        let w = self.rotor_speeds();
        let mut dx = [0.0; N];
        Interval::of(self).derivative(&self.x, &w, [0.0; 4], wind, &mut dx);
        dx
    }

    /// Applies the payload and rotor state of `loads` without integrating (tests).
    pub fn settle(&mut self, loads: &dyn Loads) {
        self.begin_loads(loads);
    }

    /// Sets the rotor speeds directly (tests: a torque-free body has them at zero).
    pub fn set_rotor_speeds(&mut self, w: [f64; 4]) {
        self.x[ROTORS].copy_from_slice(&w);
    }

    /// Sets body rates, rad/s (tests).
    pub fn set_body_rates(&mut self, w: [f64; 3]) {
        self.x[RATES].copy_from_slice(&w);
    }

    /// Attitude, body to world.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        let [w, i, j, k] = [0, 1, 2, 3].map(|n| self.x[QUAT.start + n]);
        UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k))
    }

    /// Body rates (x, y, z in the body frame), rad/s.
    pub fn body_rates(&self) -> Vector3<f64> {
        Vector3::from_column_slice(&self.x[RATES])
    }

    /// Rotor speeds, rad/s.
    pub fn rotor_speeds(&self) -> [f64; 4] {
        [0, 1, 2, 3].map(|n| self.x[ROTORS.start + n])
    }

    /// Inertia tensor in body axes, kg m^2, scaled by the current payload.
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

    /// Applies the loads' payload and rotor health for the interval ahead and clamps the rotor
    /// speed commands to the rotors' range (a motor cannot be asked to lag toward a speed it
    /// cannot reach): what every integration of one control interval starts from.
    /// The interval's own is then `self.interval`.
    #[inline(always)]
    fn begin_interval(&mut self, w_cmd: [f64; 4], loads: &dyn Loads) -> [f64; 4] {
        self.begin_loads(loads);
        let (wmin, wmax) = (self.params.rotor.min_speed_radps, self.params.rotor.max_speed_radps);
        w_cmd.map(|w| w.clamp(wmin, wmax))
    }

    /// The interval's payload and rotor health from `loads`, and what the derivative reads
    /// (`Interval::of` this body, rebuilt where either moved: the payload as `set_payload`
    /// takes it, the effectiveness bit for bit, so a -0.0 for a 0.0 is a move too).
    #[inline(always)]
    fn begin_loads(&mut self, loads: &dyn Loads) -> &Interval {
        let moved = self.set_payload(loads.payload());
        let eta = loads.rotor_effectiveness();
        if moved || eta.map(f64::to_bits) != self.eta.map(f64::to_bits) {
            self.eta = eta;
            self.interval = Interval::of(self);
        }
        &self.interval
    }

    /// Integrates with the rotor speed commands held. A command outside the rotors' speed range
    /// is clamped first.
    pub fn advance_with_speed_commands(
        &mut self,
        t0: f64,
        t1: f64,
        w_cmd: [f64; 4],
        loads: &dyn Loads,
    ) -> Result<(), SolverFailure> {
        let mut w_cmd = self.begin_interval(w_cmd, loads);
        let (wmin, wmax) = (self.params.rotor.min_speed_radps, self.params.rotor.max_speed_radps);
        // With a battery the rotors lag toward what the ESCs' duty reaches on the pack's
        // terminal voltage (`plant::battery`), not toward the command itself.
        if self.power.is_some() {
            let speeds = self.rotor_speeds();
            if let Some(p) = &mut self.power {
                w_cmd = p.step(t0, t1, w_cmd, &speeds).map(|w| w.clamp(wmin, wmax));
            }
        }
        // The kept interval borrowed, not copied (two `memcpy` calls of it a period before).
        let mut stages = Stages::new([loads], &self.interval, w_cmd);
        // A closure around the stages: the solver calls it out of line (inlining the derivative
        // into each of RK4's and Dormand-Prince's stages measured 2 % more instructions a step).
        let mut f = |t: f64, s: &[f64; N], ds: &mut [f64; N]| crate::ode::Rhs::eval(&mut stages, t, s, ds);
        let mut post = |s: &mut [f64; N]| renormalise(s, wmin, wmax);
        self.solver.advance(&mut f, &mut post, t0, t1, &mut self.x)
    }

    /// The rotor speed commands of a command, through the mixer (allocation, then speed for force).
    fn speed_commands(&self, cmd: &Command) -> [f64; 4] {
        let m = self.mixer.lanes();
        allocate(&m, cmd.as_array()).map(|f| speed_for_force(&m, f))
    }
}

/// The rigid body as a plant kind (`plant.model = "rigid_body"`).
pub struct Kind;

impl super::PlantSpec for Kind {
    const NAME: &'static str = "rigid_body";
    const TAG: &'static str = "rigid";
    const TITLE: &'static str = "rigid body";
    type Plant = RigidBody;
    fn build(
        cfg: &super::PlantConfig,
        vehicle: VehicleParams,
        initial: VehicleState,
        solver: SolverConfig,
    ) -> RigidBody {
        RigidBody::new(vehicle, cfg.rigid_body, initial, solver)
    }
    fn rotors(cfg: &super::PlantConfig) -> Option<&RigidBodyParams> {
        Some(&cfg.rigid_body)
    }
}

impl LanePlant for RigidBody {
    /// Whether these rigid bodies can be integrated side by side by `advance_lanes`: each on
    /// RK4 with one step size, of one frame, all with or all without products of inertia, and
    /// none with a battery, ground effect or rotor drag (those fly alone: the same results).
    fn lanes_with(&self, other: &RigidBody) -> bool {
        !self.params.has_effects()
            && !other.params.has_effects()
            && self.solver.config.lanes_with(&other.solver.config)
            && self.mixer.frame == other.mixer.frame
            && (self.params.products_of_inertia == [0.0; 3]) == (other.params.products_of_inertia == [0.0; 3])
    }

    /// `Plant::advance` of L rigid bodies at once, their states in lanes (`crate::lanes`): body
    /// l ends where its own `advance(t0, t1, &cmds[l], loads[l])` would, bit for bit, with the
    /// same solver counters (test `tests/lanes.rs`). Only the bodies with `active[l]` move; an
    /// inactive lane computes a copy of an active one and is thrown away. Every pair must be
    /// `lanes_with` each other (else each body is advanced on its own, the same result).
    /// A body whose integration fails (a non-finite state) gets the error its own `advance`
    /// returns; its state after it is unspecified (a flight ends there).
    fn advance_lanes<const L: usize>(
        bodies: &mut [RigidBody; L],
        t0: f64,
        t1: f64,
        cmds: &[Command; L],
        loads: [&dyn Loads; L],
        active: [bool; L],
    ) -> [Result<(), SolverFailure>; L] {
        advance_lanes_by(
            bodies,
            t0,
            t1,
            cmds,
            loads,
            active,
            #[cfg(target_arch = "x86_64")]
            advance_lanes_avx,
            advance_lanes_with::<Lanes<L>, L>,
        )
    }

    /// The readouts side by side: the quaternion's normalisation, the rotation matrix's entries,
    /// the three angles' series and the rates in lanes (`state::read_fast`; AVX for four on a
    /// CPU that has it); a body whose readout needs libm this period (a follower rebasing, gimbal
    /// lock, NaN) is read alone. Bit for bit each body's `state()` (test
    /// `states_in_lanes_are_each_bodys_state`).
    fn states_lanes<const L: usize>(bodies: &[RigidBody; L], active: [bool; L], out: &mut [VehicleState; L]) {
        let Some(first) = active.iter().position(|a| *a) else { return };
        #[cfg(target_arch = "x86_64")]
        if L == 4 && std::arch::is_x86_feature_detected!("avx") {
            if let (Ok(b4), Ok(a4), Ok(o4)) = (
                <&[RigidBody; 4]>::try_from(&bodies[..]),
                <[bool; 4]>::try_from(&active[..]),
                <&mut [VehicleState; 4]>::try_from(&mut out[..]),
            ) {
                // SAFETY: the CPU has AVX (checked just above), all `states_avx` asks of it.
                unsafe { states_avx(b4, a4, first, o4) };
                return;
            }
        }
        states_with::<Lanes<L>, L>(bodies, active, first, out)
    }
}

/// `states_lanes` of four bodies compiled for AVX, on `lanes::F64x4`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn states_avx(bodies: &[RigidBody; 4], active: [bool; 4], first: usize, out: &mut [VehicleState; 4]) {
    states_with::<crate::lanes::F64x4, 4>(bodies, active, first, out)
}

/// The body of `states_lanes` on lane type `V`; an inactive lane reads a copy of lane `first`
/// (thrown away: its `out` is untouched).
#[inline(always)]
fn states_with<V: Lane<L>, const L: usize>(
    bodies: &[RigidBody; L],
    active: [bool; L],
    first: usize,
    out: &mut [VehicleState; L],
) {
    let src: [usize; L] = std::array::from_fn(|l| if active[l] { l } else { first });
    let x = |n: usize| V::from_fn(|l| bodies[src[l]].x[n]);
    let q: [V; 4] = std::array::from_fn(|n| x(QUAT.start + n));
    let w: [V; 3] = std::array::from_fn(|n| x(RATES.start + n));
    let follow: [[[f64; 3]; 3]; L] = std::array::from_fn(|l| bodies[src[l]].readout.get().bases());
    let bases: [[V; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|c| V::from_fn(|l| follow[l][a][c])));
    let fast = read_fast(q, w, bases);
    // Split into lanes by plain loops: the arrays' `map` with a closure was compiled out of line
    // (`try_map`) whenever the inliner's budget moved, four calls a readout.
    let (mut euler, mut rates) = ([[0.0; L]; 3], [[0.0; L]; 3]);
    let mut angles = [([0.0; L], [0.0; L], [0.0; L]); 3];
    for i in 0..3 {
        euler[i] = fast.euler[i].to_lanes();
        rates[i] = fast.rates[i].to_lanes();
        let (a, xr, q) = fast.angles[i];
        angles[i] = (a.to_lanes(), xr.to_lanes(), q.to_lanes());
    }
    let ca2 = fast.ca2.to_lanes();
    for l in 0..L {
        if !active[l] {
            continue;
        }
        let mut one = crate::state::FastEuler {
            euler: [euler[0][l], euler[1][l], euler[2][l]],
            rates: [rates[0][l], rates[1][l], rates[2][l]],
            ca2: ca2[l],
            angles: [(0.0, 0.0, 0.0); 3],
        };
        for (o, (a, xr, q)) in one.angles.iter_mut().zip(&angles) {
            *o = (a[l], xr[l], q[l]);
        }
        let b = &bodies[l];
        if one.taken() {
            // Field by field into place: a state built aside and copied in was read back with
            // wide loads across its narrow stores (a stalled store forward: a tenth of the
            // readout's time).
            let o = &mut out[l];
            for n in 0..3 {
                o.position_m[n] = b.x[POS.start + n];
                o.velocity_mps[n] = b.x[VEL.start + n];
                o.euler_rad[n] = one.euler[n];
                o.euler_rate_radps[n] = one.rates[n];
            }
        } else {
            out[l] = b.state();
        }
    }
}

/// The right-hand side of one control interval, of one body (`V = f64`, L = 1) or of L in lanes:
/// each lane's loads at the stage time (asked lane by lane, where any lane has loads that vary),
/// then the derivative. A type, not a closure, so that its `eval` is inlined where it is called
/// (into `advance_lanes_avx`, compiled for AVX with it; into the solver's stages).
struct Stages<'a, V: Real, const L: usize> {
    loads: [StageLoads<'a>; L],
    /// Whether any lane's loads vary (else they are zeros at every stage, not asked).
    varies: bool,
    interval: &'a Interval<V>,
    w_cmd: [V; 4],
}

impl<'a, V: Lane<L>, const L: usize> Stages<'a, V, L> {
    #[inline(always)]
    fn new(loads: [&'a dyn Loads; L], interval: &'a Interval<V>, w_cmd: [V; 4]) -> Self {
        let loads = loads.map(StageLoads::new);
        let varies = loads.iter().any(StageLoads::varies);
        Stages { loads, varies, interval, w_cmd }
    }
}

impl<V: Lane<L>, const L: usize> crate::ode::Rhs<V, N> for Stages<'_, V, L> {
    #[inline(always)]
    fn eval(&mut self, t: f64, s: &[V; N], ds: &mut [V; N]) {
        *ds = self.value(t, s);
    }

    const BUILDS_VALUE: bool = true;

    #[inline(always)]
    fn value(&mut self, t: f64, s: &[V; N]) -> [V; N] {
        let (accel, wind) = StageLoads::lanes_at(&mut self.loads, self.varies, t);
        self.interval.derivative_value(s, &self.w_cmd, accel, wind)
    }
}

/// `advance_lanes` of four bodies compiled for AVX, on `lanes::F64x4`: each lanes operation
/// one 256-bit instruction (the same IEEE operations, so the same numbers).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn advance_lanes_avx(bodies: &mut [RigidBody; 4], step: LaneStep<'_, 4>) -> [Result<(), SolverFailure>; 4] {
    advance_lanes_with::<crate::lanes::F64x4, 4>(bodies, step)
}

/// The body of `advance_lanes`: the per-vehicle set-up of `advance` in each lane (mixer,
/// payload, rotor health, clamps), then `Solver::advance`'s RK4 loop on the lanes.
#[inline(always)]
fn advance_lanes_with<V: Lane<L>, const L: usize>(
    bodies: &mut [RigidBody; L],
    step: LaneStep<'_, L>,
) -> [Result<(), SolverFailure>; L] {
    let LaneStep { t0, t1, cmds, loads, active, first } = step;
    // An inactive lane flies a copy of lane `first`: finite numbers, thrown away.
    let src: [usize; L] = std::array::from_fn(|l| if active[l] { l } else { first });
    for l in 0..L {
        if active[l] {
            bodies[l].begin_loads(loads[l]);
        }
    }
    let interval = Interval::<V>::gather(std::array::from_fn(|l| &bodies[src[l]].interval));
    let range = |b: &RigidBody| (b.params.rotor.min_speed_radps, b.params.rotor.max_speed_radps);
    let wmin = V::from_fn(|l| range(&bodies[src[l]]).0);
    let wmax = V::from_fn(|l| range(&bodies[src[l]]).1);
    // The rotor speed commands of every lane at once: `speed_commands` then `begin_interval`'s
    // clamp, each lane's numbers bit for bit (the mixers' chains of divisions and square roots
    // side by side instead of one lane's after another's).
    let mixers: [MixerLanes<f64>; L] = std::array::from_fn(|l| bodies[src[l]].mixer.lanes());
    let mixer = MixerLanes::<V>::gather(&mixers);
    // Lanes built outside closures (see below).
    let c: [[f64; 4]; L] = std::array::from_fn(|l| cmds[src[l]].as_array());
    let cmd: [V; 4] =
        [V::from_fn(|l| c[l][0]), V::from_fn(|l| c[l][1]), V::from_fn(|l| c[l][2]), V::from_fn(|l| c[l][3])];
    let forces = allocate(&mixer, cmd);
    // A loop, not `map`: a closure is compiled without the AVX of the function around it, and
    // its lane operations became calls.
    let mut w_cmd = forces;
    for w in &mut w_cmd {
        *w = speed_for_force(&mixer, *w).clamp_to(wmin, wmax);
    }
    let mut x: [V; N] = gather(std::array::from_fn(|l| &bodies[src[l]].x));
    let mut f = Stages::new(std::array::from_fn(|l| loads[src[l]]), &interval, w_cmd);
    let SolverConfig::Rk4 { step_s } = bodies[first].solver.config else { unreachable!("lanes_with admits RK4 only") };
    let stats = bodies.each_mut().map(|b| &mut b.solver.stats);
    let out = rk4_lanes(&mut f, |x| renormalise(x, wmin, wmax), &mut x, t0, t1, step_s, active, stats);
    scatter(&x, active, bodies.each_mut().map(|b| &mut b.x));
    out
}

impl Plant for RigidBody {
    fn name(&self) -> &'static str {
        "rigid_body"
    }

    fn state(&self) -> VehicleState {
        let mut readout = self.readout.get();
        let (euler, rates) = readout.read(&self.attitude(), &self.body_rates());
        self.readout.set(readout);
        VehicleState {
            position_m: [0, 1, 2].map(|n| self.x[POS.start + n]),
            velocity_mps: [0, 1, 2].map(|n| self.x[VEL.start + n]),
            euler_rad: euler,
            euler_rate_radps: rates,
        }
    }

    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, loads: &dyn Loads) -> Result<(), SolverFailure> {
        self.advance_with_speed_commands(t0, t1, self.speed_commands(cmd), loads)
    }

    fn rotor_speeds_radps(&self) -> Option<[f64; 4]> {
        Some(self.rotor_speeds())
    }

    /// The wrench of the rotors at their present speeds (k_f w^2 per rotor through the mixer):
    /// with motor lag and saturation it differs from the command. Ground effect and rotor drag
    /// are not in it (what the rotor speeds alone tell).
    fn delivered(&self) -> Option<Command> {
        let w = self.rotor_speeds();
        let f: [f64; 4] = std::array::from_fn(|i| self.eta[i] * self.mixer.kf * w[i] * w[i]);
        Some(self.mixer.forces_to_command(&f))
    }

    fn solver_stats(&self) -> SolverStats {
        self.solver.stats
    }

    fn battery(&self) -> Option<BatteryReading> {
        self.power.map(|p| p.reading(&self.rotor_speeds()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PaperModel;

    /// Loads that give a payload and rotor effectiveness, nothing else.
    struct Held(Payload, [f64; 4]);

    impl Loads for Held {
        fn payload(&self) -> Payload {
            self.0
        }
        fn rotor_effectiveness(&self) -> [f64; 4] {
            self.1
        }
    }

    /// The interval a body keeps is the one `Interval::of` builds from it now, whatever the
    /// loads did since: payloads and rotor faults that come and go, a -0.0 effectiveness where a
    /// 0.0 was, a NaN, the same loads twice (no rebuild, nothing stale).
    #[test]
    fn the_kept_interval_is_the_one_built_fresh() {
        let v = VehicleParams::default();
        let params = RigidBodyParams { products_of_inertia: [1e-4, -2e-4, 3e-5], ..RigidBodyParams::default() };
        let mut rb = RigidBody::new(v, params, VehicleState::default(), SolverConfig::default());
        let heavy = Payload { mass_scale: 1.3, inertia_scale: 1.2, com_offset_m: [0.01, -0.02, 0.005] };
        let nan = Payload { mass_scale: f64::NAN, ..Payload::default() };
        let loads = [
            Held(Payload::default(), [1.0; 4]),
            Held(heavy, [1.0; 4]),
            Held(heavy, [1.0; 4]),
            Held(heavy, [1.0, 0.0, 1.0, 1.0]),
            Held(heavy, [1.0, -0.0, 1.0, 1.0]),
            Held(heavy, [1.0, f64::NAN, 1.0, 1.0]),
            Held(heavy, [1.0, f64::NAN, 1.0, 1.0]),
            Held(Payload::default(), [0.6, 1.0, 1.0, 1.0]),
            Held(nan, [0.6, 1.0, 1.0, 1.0]),
            Held(nan, [0.6, 1.0, 1.0, 1.0]),
            Held(Payload::default(), [1.0; 4]),
        ];
        let fresh = |rb: &RigidBody| format!("{:?}", Interval::of(rb));
        assert_eq!(format!("{:?}", rb.interval), fresh(&rb), "as built");
        for (k, l) in loads.iter().enumerate() {
            let kept = format!("{:?}", rb.begin_loads(l));
            assert_eq!(kept, fresh(&rb), "after loads {k}");
            assert_eq!(rb.eta.map(f64::to_bits), l.1.map(f64::to_bits), "loads {k}");
        }
        // And through whole control periods, alone and in lanes.
        let mut alone = rb.clone();
        let mut lanes = [rb.clone(), rb.clone(), rb.clone(), rb];
        for (k, l) in loads.iter().enumerate() {
            let (t0, t1) = (k as f64 * 1e-3, (k + 1) as f64 * 1e-3);
            let cmd = Command::hover(v.weight_n());
            let _ = alone.advance(t0, t1, &cmd, l);
            let _ = RigidBody::advance_lanes(&mut lanes, t0, t1, &[cmd; 4], [l as &dyn Loads; 4], [true; 4]);
            assert_eq!(format!("{:?}", alone.interval), fresh(&alone), "alone, period {k}");
            for b in &lanes {
                assert_eq!(format!("{:?}", b.interval), fresh(b), "lanes, period {k}");
            }
        }
    }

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

    /// Bodies tumbling at different rates, read side by side (`states_lanes`: AVX for four, the
    /// portable lanes for three and five) and each alone: the same states bit for bit, the same
    /// readout caches after (followers rebasing now and then, an inactive lane skipped).
    #[test]
    fn states_in_lanes_are_each_bodys_state() {
        fn check<const L: usize>() {
            let start = |l: usize| {
                let initial = VehicleState {
                    euler_rad: [0.2 * l as f64, -0.1, 0.5 * l as f64],
                    ..VehicleState::at_rest([0.0, 0.0, 1.0])
                };
                let mut b = RigidBody::new(
                    VehicleParams::default(),
                    RigidBodyParams::default(),
                    initial,
                    SolverConfig::Rk4 { step_s: 1e-3 },
                );
                b.set_body_rates([0.7 + 0.3 * l as f64, -0.4, 2.0 - 0.5 * l as f64]);
                b
            };
            let mut together: [RigidBody; L] = std::array::from_fn(start);
            let alone: [RigidBody; L] = std::array::from_fn(start);
            let mut alone = alone;
            let mut taken = 0;
            for k in 0..4000 {
                let active: [bool; L] = std::array::from_fn(|l| !(l == 1 && k % 3 == 0));
                // An inactive lane's state is left as it was.
                let untouched = VehicleState { position_m: [-7.0, k as f64, 0.5], ..VehicleState::default() };
                let mut got = [untouched; L];
                RigidBody::states_lanes(&together, active, &mut got);
                for l in 0..L {
                    if !active[l] {
                        assert_eq!(format!("{:?}", got[l]), format!("{untouched:?}"), "inactive body {l}, step {k}");
                    }
                    if active[l] {
                        let want = alone[l].state();
                        assert_eq!(format!("{:?}", got[l]), format!("{want:?}"), "body {l} of {L}, step {k}");
                        taken += 1;
                    }
                    assert_eq!(
                        format!("{:?}", together[l].readout.get()),
                        format!("{:?}", alone[l].readout.get()),
                        "body {l} of {L}, step {k}"
                    );
                }
                let t = k as f64 * 1e-3;
                for b in together.iter_mut().chain(alone.iter_mut()) {
                    b.advance(t, t + 1e-3, &Command::hover(b.vehicle.weight_n()), none()).unwrap();
                }
            }
            assert!(taken > 3000 * L);
        }
        check::<4>();
        check::<3>();
        check::<5>();
    }

    /// T_IGE / T_OGE at z/R = 1, 2, 4 is Cheeseman and Bennett's 1 / (1 - (R / 4z)^2): 1.0667,
    /// 1.0159, 1.0039, both in the formula and in the body's vertical acceleration at rest
    /// (level, rotors at hover speed, no drag), to 1e-12; below z/R = 0.5 the clamp holds 4/3.
    #[test]
    fn ground_effect_is_cheeseman_and_bennetts() {
        let v = VehicleParams::default();
        let params = RigidBodyParams {
            drag_coeffs_nspm: [0.0; 3],
            ground_effect: Some(GroundEffect::default()),
            ..RigidBodyParams::default()
        };
        let r = params.rotor.aero.radius_m;
        let ge = GroundEffect::default();
        for (z_over_r, want) in [(1.0, 1.0667), (2.0, 1.0159), (4.0, 1.0039), (0.3, 4.0 / 3.0), (-1.0, 4.0 / 3.0)] {
            let ratio = ge.thrust_ratio(z_over_r * r, r);
            assert!((ratio - want).abs() < 5e-5, "z/R {z_over_r}: {ratio} vs {want}");
            let rb =
                RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, z_over_r * r]), SolverConfig::default());
            let dx = rb.derivative_now([0.0; 3]);
            // At hover speed out of ground effect the thrust is m g: in it, ratio m g.
            let got = (dx[5] + v.gravity_mps2) / v.gravity_mps2;
            assert!((got - ratio).abs() < 1e-12, "z/R {z_over_r}: body {got} vs {ratio}");
        }
        // Far above the ground it is gone.
        assert!((ge.thrust_ratio(100.0 * r, r) - 1.0).abs() < 1e-5);
        // A tilted body: each rotor at its own height, so a roll moment toward the lower side.
        let st = VehicleState { euler_rad: [0.2, 0.0, 0.0], ..VehicleState::at_rest([0.0, 0.0, 0.2]) };
        let rb = RigidBody::new(v, params, st, SolverConfig::default());
        let plain = RigidBody::new(v, RigidBodyParams { ground_effect: None, ..params }, st, SolverConfig::default());
        let (a, b) = (rb.derivative_now([0.0; 3]), plain.derivative_now([0.0; 3]));
        assert!((a[10] - b[10]).abs() > 1e-3, "roll acceleration {} vs {}", a[10], b[10]);
    }

    /// With every effect that is off by default left off, a flight is the same bits as before
    /// they existed; with rotor drag and ground effect on but their coefficients zero and the
    /// ground far below, the same numbers to rounding.
    #[test]
    fn zero_rotor_drag_changes_nothing_and_drag_opposes_the_airspeed() {
        let v = VehicleParams::default();
        let st = VehicleState { velocity_mps: [2.0, -1.0, 0.5], ..VehicleState::at_rest([0.0, 0.0, 100.0]) };
        let plain = RigidBody::new(v, RigidBodyParams::default(), st, SolverConfig::default());
        let zero = RigidBodyParams { rotor_drag: Some(RotorDrag::default()), ..RigidBodyParams::default() };
        let rb = RigidBody::new(v, zero, st, SolverConfig::default());
        let (a, b) = (plain.derivative_now([0.0; 3]), rb.derivative_now([0.0; 3]));
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12), "{a:?}\n{b:?}");
        let drag = RigidBodyParams {
            drag_coeffs_nspm: [0.0; 3],
            rotor_drag: Some(RotorDrag { k_d: 1e-4, k_z: 5e-5, k_flap: 0.0 }),
            ..RigidBodyParams::default()
        };
        let rb = RigidBody::new(v, drag, st, SolverConfig::default());
        let dx = rb.derivative_now([0.0; 3]);
        // Level: -4 k_d w (vx, vy) / m in the plane, and -4 k_z w vz / m beside the hover thrust.
        let w = rb.rotor_speeds()[0];
        let want = [-4.0 * 1e-4 * w * 2.0 / v.mass_kg, 4.0 * 1e-4 * w / v.mass_kg, -4.0 * 5e-5 * w * 0.5 / v.mass_kg];
        for i in 0..3 {
            assert!((dx[3 + i] - want[i]).abs() < 1e-9, "axis {i}: {} vs {}", dx[3 + i], want[i]);
        }
    }

    fn cf_battery() -> BatteryParams {
        let t: toml::Table = toml::from_str(crate::plant::battery::BatteryPack::Crazyflie250mah1s.toml()).unwrap();
        BatteryParams::deserialize(toml::Value::Table(t)).unwrap()
    }

    fn crazyflie() -> (VehicleParams, RigidBodyParams) {
        let sc = crate::scenario::Scenario::from_toml_str(
            "name = \"cf\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[vehicle]\npreset = \"crazyflie\"\n[plant]\nmodel = \"rigid_body\"",
        )
        .unwrap();
        (sc.vehicle, sc.plant.rigid_body)
    }

    /// The largest rotor speed falls as the pack drains: at full duty under hover load from
    /// soc 1, 0.5, 0.1 and 0, and a flight at a held command spins slower on a drained pack
    /// (an uncompensated ESC).
    #[test]
    fn rotor_max_speed_falls_with_state_of_charge() {
        let (v, rbp) = crazyflie();
        let mut last = f64::INFINITY;
        let mut reached = Vec::new();
        for soc in [1.0, 0.5, 0.1, 0.0] {
            let b = BatteryParams { initial_soc: soc, voltage_compensation: false, ..cf_battery() };
            let params = RigidBodyParams { battery: Some(b), ..rbp };
            params.validate(&v).unwrap();
            let top = RigidBodyParams { rotor: RotorParams { max_speed_radps: 1e5, ..params.rotor }, ..params }
                .available_max_speed_radps(&v);
            assert!(top < last, "soc {soc}: {top} rad/s, not below {last}");
            last = top;
            let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, 10.0]), SolverConfig::default());
            for k in 0..500 {
                rb.advance_with_speed_commands(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, [1516.0; 4], none()).unwrap();
            }
            let r = rb.battery().unwrap();
            assert!(r.voltage_v.is_finite() && r.soc <= soc, "{r:?}");
            reached.push((rb.rotor_speeds()[0], r.voltage_v));
        }
        assert!(reached.windows(2).all(|w| w[1].0 < w[0].0), "{reached:?}");
        // The duty was set for the full pack's 4.2 V: the speed reached is the command scaled by
        // the sagging terminal voltage, within the 8-bit duty step (4.2 V / 255 / Ke = 9.3 rad/s)
        // and the lag's remainder after 0.5 s (e^(-0.5 / 0.072) of it).
        for (w, volts) in &reached {
            assert!((w - 1516.0 * volts / 4.2).abs() < 10.0, "{w} rad/s at {volts} V");
        }
        // With the duty referred to the present terminal voltage (the pack's own setting, as
        // the Crazyflie firmware compensates) the command is reached at any charge within the
        // duty step, until the top speed falls below it.
        for soc in [1.0, 0.5, 0.1] {
            let params = RigidBodyParams { battery: Some(BatteryParams { initial_soc: soc, ..cf_battery() }), ..rbp };
            let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, 10.0]), SolverConfig::default());
            for k in 0..500 {
                rb.advance_with_speed_commands(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, [1516.0; 4], none()).unwrap();
            }
            let w = rb.rotor_speeds()[0];
            let step = rb.battery().unwrap().voltage_v / 255.0 / cf_battery().back_emf_constant();
            assert!((w - 1516.0).abs() < step, "soc {soc}: {w} rad/s, duty step {step} rad/s");
        }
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
            Interval::of(&rb).derivative(&x, &w, [0.0; 4], [0.0; 3], &mut dx);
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
        Interval::of(&rb).derivative(&x, &w, [0.0; 4], [0.0; 3], &mut dx);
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

    /// The derivative as it was written on nalgebra's types (before it ran on lanes too): the
    /// oracle the generic one must equal bit for bit.
    fn nalgebra_derivative(
        iv: &Interval,
        x: &[f64; N],
        w_cmd: &[f64; 4],
        delta: [f64; 4],
        wind: Vector3<f64>,
    ) -> [f64; N] {
        let m = |a: &[[f64; 3]; 3]| Matrix3::from_fn(|r, c| a[c][r]);
        let times = |a: &[[f64; 3]; 3], v: &Vector3<f64>| {
            if iv.diagonal {
                Vector3::new(a[0][0] * v.x, a[1][1] * v.y, a[2][2] * v.z)
            } else {
                m(a) * v
            }
        };
        let v = Vector3::from_column_slice(&x[VEL]);
        let [qw, qi, qj, qk] = [0, 1, 2, 3].map(|n| x[QUAT.start + n]);
        let q = UnitQuaternion::new_unchecked(Quaternion::new(qw, qi, qj, qk));
        let w = Vector3::from_column_slice(&x[RATES]);
        let speeds: [f64; 4] = std::array::from_fn(|i| x[ROTORS.start + i]);
        let dspeeds: [f64; 4] = std::array::from_fn(|i| (w_cmd[i] - speeds[i]) * iv.inv_motor_time_constant);
        let forces: [f64; 4] = std::array::from_fn(|i| iv.thrust_per_w2[i] * speeds[i] * speeds[i]);
        let yaw: [f64; 4] = std::array::from_fn(|i| iv.yaw_per_w2[i] * speeds[i] * speeds[i]);
        let thrust = forces[0] + forces[1] + forces[2] + forces[3];
        let drag_yaw = yaw[0] + yaw[1] + yaw[2] + yaw[3];
        let r = iv.com_offset_m;
        let com_moment = Vector3::new(-r[0], -r[1], -r[2]).cross(&Vector3::new(0.0, 0.0, thrust));
        let mixer = Mixer { frame: iv.frame, ..Mixer::new(&RotorParams::default()) };
        let (tau_x, tau_y) = mixer.roll_pitch_torques(&forces, iv.arm_m, iv.offsets_m);
        let tau = Vector3::new(tau_x, tau_y, drag_yaw) + com_moment;
        let jr = iv.rotor_inertia_kgm2;
        let h_rotor = (SPIN[0] * speeds[0] + SPIN[1] * speeds[1] + SPIN[2] * speeds[2] + SPIN[3] * speeds[3]) * jr;
        let dh_rotor = (SPIN[0] * dspeeds[0] + SPIN[1] * dspeeds[1] + SPIN[2] * dspeeds[2] + SPIN[3] * dspeeds[3]) * jr;
        let h = times(&iv.inertia, &w) + Vector3::new(0.0, 0.0, h_rotor);
        let dw = times(&iv.inertia_inv, &(tau - w.cross(&h) - Vector3::new(0.0, 0.0, dh_rotor)))
            + Vector3::new(-delta[1], -delta[2], delta[3]);
        let v_air_body = q.inverse_transform_vector(&(v - wind));
        let d = &iv.drag_coeffs_nspm;
        let drag_body = Vector3::new(-d[0] * v_air_body.x, -d[1] * v_air_body.y, -d[2] * v_air_body.z);
        let f_world = q.transform_vector(&(Vector3::new(0.0, 0.0, thrust) + drag_body));
        let acc = f_world * iv.inv_mass + Vector3::new(0.0, 0.0, -iv.gravity_mps2 + delta[0]);
        let dq = q.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
        let mut dx = [0.0; N];
        dx[POS].copy_from_slice(v.as_slice());
        dx[VEL].copy_from_slice(acc.as_slice());
        dx[QUAT].copy_from_slice(&[dq.w, dq.i, dq.j, dq.k]);
        dx[RATES].copy_from_slice(dw.as_slice());
        dx[ROTORS].copy_from_slice(&dspeeds);
        dx
    }

    /// Where the nalgebra formula's is finite, ours equals it (`==`: the sign of a zero may
    /// differ, from its products with zero left out); where that is not finite, neither is ours.
    fn same_but_zero_signs(got: &[f64; N], want: &[f64; N]) -> bool {
        got.iter().zip(want).all(|(g, w)| if w.is_finite() { g == w } else { !g.is_finite() })
    }

    /// The generic derivative is the nalgebra formula's (`same_but_zero_signs`), and in lanes each
    /// lane the scalar one's bits, on both frames, with and without products of inertia, a
    /// shifted centre of mass, wind, channel disturbances, a weakened rotor, and states from
    /// ordinary to extreme (signed zeros, 1e150, infinities).
    #[test]
    fn the_derivative_is_nalgebras_but_for_the_sign_of_zero() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let v = VehicleParams::default();
        let mut checked = 0;
        for frame in [Frame::Plus, Frame::X] {
            for products in [[0.0; 3], [1e-4, -2e-4, 3e-5]] {
                let params = RigidBodyParams {
                    frame,
                    products_of_inertia: products,
                    rotor_offsets_m: (frame == Frame::X).then_some([0.17, 0.21]),
                    ..RigidBodyParams::default()
                };
                let mut rb = RigidBody::new(v, params, VehicleState::default(), SolverConfig::default());
                rb.eta = [1.0, 0.7, 1.0, 0.95];
                rb.payload = Payload { mass_scale: 1.3, inertia_scale: 1.0, com_offset_m: [0.01, -0.02, 0.005] };
                let iv = Interval::of(&rb);
                let mut lanes_in = Vec::new();
                for trial in 0..400 {
                    let scale = [1.0, 1e-3, 1e3, 1e150][trial % 4];
                    let mut x: [f64; N] = std::array::from_fn(|_| rng.random_range(-1.0..1.0) * scale);
                    if trial % 7 == 0 {
                        x[1] = -0.0;
                        x[11] = 0.0;
                    }
                    if trial % 53 == 0 {
                        x[4] = f64::INFINITY;
                    }
                    let w_cmd: [f64; 4] = std::array::from_fn(|_| rng.random_range(0.0..900.0));
                    let delta: [f64; 4] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
                    let wind: [f64; 3] =
                        if trial % 2 == 0 { [0.0; 3] } else { std::array::from_fn(|_| rng.random_range(-5.0..5.0)) };
                    let want = nalgebra_derivative(&iv, &x, &w_cmd, delta, Vector3::from(wind));
                    let mut got = [0.0; N];
                    iv.derivative(&x, &w_cmd, delta, wind, &mut got);
                    assert!(
                        same_but_zero_signs(&got, &want),
                        "{frame:?} {products:?} trial {trial}: {x:?}\n{got:?}\n{want:?}"
                    );
                    lanes_in.push((x, w_cmd, delta, wind));
                    checked += 1;
                }
                // Four at a time in lanes: each lane the scalar numbers.
                for c in lanes_in.chunks_exact(4) {
                    let ivl = Interval::<Lanes<4>>::gather([&iv; 4]);
                    let x: [Lanes<4>; N] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].0[i]));
                    let w_cmd: [Lanes<4>; 4] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].1[i]));
                    let delta: [Lanes<4>; 4] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].2[i]));
                    let wind: [Lanes<4>; 3] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].3[i]));
                    let mut dx = [Lanes::splat(0.0); N];
                    ivl.derivative(&x, &w_cmd, delta, wind, &mut dx);
                    for (l, lane) in c.iter().enumerate() {
                        let mut got = [0.0; N];
                        iv.derivative(&lane.0, &lane.1, lane.2, lane.3, &mut got);
                        assert_eq!(dx.map(|d| d.0[l].to_bits()), got.map(f64::to_bits), "lane {l}: the scalar bits");
                    }
                }
            }
        }
        assert_eq!(checked, 1600);
    }
}
