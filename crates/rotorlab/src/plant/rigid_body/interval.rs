//! One control interval's constants (`Interval`) and the state derivative on them: on `f64` for
//! one body, on lanes for bodies side by side; `Stages`, the right-hand side the solvers call.

use super::*;
use crate::lanes::{Lane, Real};
use crate::plant::rotor::{roll_pitch_torques, Frame, SPIN};
use crate::plant::{Loads, StageLoads};

/// What the state derivative needs that is fixed over one control interval (the payload, the
/// rotors' effectiveness, the airframe): gathered once per `advance`, not once per stage. On
/// `f64` for one vehicle, on `Lanes<L>` for L vehicles integrated side by side
/// (`advance_lanes`): the same formula, each lane that vehicle's numbers bit for bit.
#[derive(Debug, Clone, Copy)]
pub(super) struct Interval<T: Real = f64> {
    /// 1 / m, 1/kg: the stages multiply where they would divide.
    pub(super) inv_mass: T,
    pub(super) gravity_mps2: T,
    /// 1 / tau of the motor lag, 1/s.
    pub(super) inv_motor_time_constant: T,
    pub(super) rotor_inertia_kgm2: T,
    /// eta_i k_f: rotor i's thrust per w^2, N s^2.
    pub(super) thrust_per_w2: [T; 4],
    /// -s_i eta_i k_m: rotor i's drag torque about z_b per w^2, N m s^2.
    pub(super) yaw_per_w2: [T; 4],
    pub(super) arm_m: T,
    pub(super) offsets_m: [T; 2],
    pub(super) com_offset_m: [T; 3],
    /// J and J^-1, kg m^2 and its inverse, column by column (nalgebra's storage: `m[c][r]`).
    pub(super) inertia: [[T; 3]; 3],
    pub(super) inertia_inv: [[T; 3]; 3],
    /// No products of inertia: J w and J^-1 tau as three products (the same values: the
    /// off-diagonal terms are zeros).
    pub(super) diagonal: bool,
    pub(super) drag_coeffs_nspm: [T; 3],
    pub(super) frame: Frame,
    /// Ground effect on (`RigidBodyParams::ground_effect`); off in lanes (`lanes_with`).
    pub(super) ground_effect: bool,
    /// Rotor radius R, m, and the lowest rotor height the ground effect is evaluated at, m.
    pub(super) rotor_radius_m: T,
    pub(super) ground_min_height_m: T,
    /// Rotor drag and flapping on (`RigidBodyParams::rotor_drag`); off in lanes.
    pub(super) rotor_drag: bool,
    /// k_d, k_z, k_flap.
    pub(super) rotor_drag_coeffs: [T; 3],
    /// The rotors' positions from the centre of mass, body frame, m.
    pub(super) rotor_pos_m: [[T; 3]; 4],
}

impl Interval {
    /// Zeros: what a body holds until its own is built (`RigidBody::new`).
    pub(super) fn placeholder() -> Self {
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
    pub(super) fn of(rb: &RigidBody) -> Self {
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
    pub(super) fn gather<const L: usize>(iv: [&Interval; L]) -> Self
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
    pub(super) fn times(&self, m: &[[T; 3]; 3], v: [T; 3]) -> [T; 3] {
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
    pub(super) fn derivative(&self, x: &[T; N], w_cmd: &[T; 4], delta: [T; 4], wind: [T; 3], dx: &mut [T; N]) {
        *dx = self.derivative_value::<true>(x, w_cmd, delta, wind);
    }

    /// `derivative` as a new array (what the RK4 stages of bodies in lanes take: no zeros
    /// stored first, `Rhs::value`). `AERO`: whether the ground effect and rotor drag are looked
    /// at; false compiles them out (a body without them, and bodies in lanes, which have neither:
    /// their two branches in the stage cost the effect-free rigid body 2-6 % of a flight).
    #[inline(always)]
    pub(super) fn derivative_value<const AERO: bool>(
        &self,
        x: &[T; N],
        w_cmd: &[T; 4],
        delta: [T; 4],
        wind: [T; 3],
    ) -> [T; N] {
        let v = [x[VEL.start], x[VEL.start + 1], x[VEL.start + 2]];
        let [qw, qi, qj, qk] = [0, 1, 2, 3].map(|n| x[QUAT.start + n]);
        let w = [x[RATES.start], x[RATES.start + 1], x[RATES.start + 2]];
        let speeds: [T; 4] = std::array::from_fn(|i| x[ROTORS.start + i]);
        let dspeeds: [T; 4] = std::array::from_fn(|i| (w_cmd[i] - speeds[i]) * self.inv_motor_time_constant); // motor lag
                                                                                                              // T_i = eta_i k_f w_i^2; the rotors' drag torques -s_i eta_i k_m w_i^2 about z_b.
        let mut forces: [T; 4] = std::array::from_fn(|i| self.thrust_per_w2[i] * speeds[i] * speeds[i]);
        if AERO && self.ground_effect {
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
        if AERO && self.rotor_drag {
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
        if AERO && self.rotor_drag {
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
pub(super) fn renormalise<T: Real>(s: &mut [T; N], wmin: T, wmax: T) {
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

/// The right-hand side of one control interval, of one body (`V = f64`, L = 1) or of L in lanes:
/// each lane's loads at the stage time (asked lane by lane, where any lane has loads that vary),
/// then the derivative. A type, not a closure, so that its `eval` is inlined where it is called
/// (into `advance_lanes_avx`, compiled for AVX with it; into the solver's stages).
pub(super) struct Stages<'a, V: Real, const L: usize, const AERO: bool> {
    loads: [StageLoads<'a>; L],
    /// Whether any lane's loads vary (else they are zeros at every stage, not asked).
    varies: bool,
    interval: &'a Interval<V>,
    w_cmd: [V; 4],
}

impl<'a, V: Lane<L>, const L: usize, const AERO: bool> Stages<'a, V, L, AERO> {
    #[inline(always)]
    pub(super) fn new(loads: [&'a dyn Loads; L], interval: &'a Interval<V>, w_cmd: [V; 4]) -> Self {
        let loads = loads.map(StageLoads::new);
        let varies = loads.iter().any(StageLoads::varies);
        Stages { loads, varies, interval, w_cmd }
    }
}

impl<V: Lane<L>, const L: usize, const AERO: bool> crate::ode::Rhs<V, N> for Stages<'_, V, L, AERO> {
    #[inline(always)]
    fn eval(&mut self, t: f64, s: &[V; N], ds: &mut [V; N]) {
        *ds = self.value(t, s);
    }

    const BUILDS_VALUE: bool = true;

    #[inline(always)]
    fn value(&mut self, t: f64, s: &[V; N]) -> [V; N] {
        let (accel, wind) = StageLoads::lanes_at(&mut self.loads, self.varies, t);
        self.interval.derivative_value::<AERO>(s, &self.w_cmd, accel, wind)
    }
}
