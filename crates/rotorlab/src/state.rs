//! What flows between plant, controller and log: the vehicle's state as sensors report it and the
//! four inputs of the paper. Plain data, SI units, the paper's convention (docs/conventions.md).

use crate::trig::{Atan2Follow, SinCosFollow};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Serialize;

/// The vehicle's state as sensors report it, in the paper's convention. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct VehicleState {
    /// World position (x, y, z), m; z up.
    pub position_m: [f64; 3],
    /// World velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Euler angles (phi, theta, psi), rad, paper convention.
    pub euler_rad: [f64; 3],
    /// Euler-angle rates (phi', theta', psi'), rad/s.
    pub euler_rate_radps: [f64; 3],
}

impl VehicleState {
    /// At rest at `position_m`, level.
    pub fn at_rest(position_m: [f64; 3]) -> Self {
        Self { position_m, ..Self::default() }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        // v * 0 is 0 for a finite v and NaN for an infinite or NaN one: one branch-free sum,
        // checked once per control step.
        let mut z = 0.0;
        for a in [&self.position_m, &self.velocity_mps, &self.euler_rad, &self.euler_rate_radps] {
            z += a[0] * 0.0 + a[1] * 0.0 + a[2] * 0.0;
        }
        z == 0.0
    }
}

/// The four inputs of the paper: total thrust u_s, N; tau_phi and tau_theta, N (the body torque is
/// l tau, eqs 7-8: they are rotor-force differences); tau_psi, N m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Command {
    pub thrust_n: f64,
    pub tau_phi_n: f64,
    pub tau_theta_n: f64,
    pub tau_psi_nm: f64,
}

impl Command {
    pub fn hover(weight_n: f64) -> Self {
        Self { thrust_n: weight_n, ..Self::default() }
    }
    pub fn as_array(&self) -> [f64; 4] {
        [self.thrust_n, self.tau_phi_n, self.tau_theta_n, self.tau_psi_nm]
    }
    pub fn from_array(a: [f64; 4]) -> Self {
        Self { thrust_n: a[0], tau_phi_n: a[1], tau_theta_n: a[2], tau_psi_nm: a[3] }
    }
    pub fn is_finite(&self) -> bool {
        self.as_array().iter().all(|v| v.is_finite())
    }
}

// ---- The paper's Euler convention and the rigid-body attitude (docs/conventions.md) ----
// Body frame FLU, world z up. With the Z-X-Y sequence R = Rz(psi) Rx(a) Ry(b), phi = -a and
// theta = -b, so that at psi = 0 the thrust direction is (-sin theta, cos theta sin phi,
// cos theta cos phi), as in the paper's eqs (3)-(5).

/// Rotation of the paper's angles: R = Rz(psi) Rx(-phi) Ry(-theta).
pub fn attitude_from_paper_euler(euler: [f64; 3]) -> UnitQuaternion<f64> {
    let [phi, theta, psi] = euler;
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), psi)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -phi)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -theta)
}

/// Paper Euler angles and rates from attitude and body rates (Z-X-Y kinematics, signs flipped).
pub fn paper_euler(q: &UnitQuaternion<f64>, w: &Vector3<f64>) -> ([f64; 3], [f64; 3]) {
    let r = q.to_rotation_matrix();
    let r = r.matrix();
    let a = r[(2, 1)].clamp(-1.0, 1.0).asin(); // Rx angle
    let b = (-r[(2, 0)]).atan2(r[(2, 2)]); // Ry angle
    let psi = (-r[(0, 1)]).atan2(r[(1, 1)]);
    // omega_b = (cb a' - sb ca psi', b' + sa psi', sb a' + cb ca psi'). The third row of R is
    // (-ca sb, sa, ca cb): the sines and cosines are read off it rather than computed again
    // (the same values to rounding), except at gimbal lock (ca = 0), where they are computed.
    let (r20, r22) = (r[(2, 0)], r[(2, 2)]);
    let ca2 = r20 * r20 + r22 * r22;
    let sa = r[(2, 1)].clamp(-1.0, 1.0);
    let rates = if ca2 > 1e-300 {
        rates_off_the_row(r20, r22, sa, ca2.sqrt(), ca2, w)
    } else {
        let ca = a.cos();
        let (sb, cb) = b.sin_cos();
        let (da, dpsi) = (cb * w.x + sb * w.z, (-sb * w.x + cb * w.z) / ca);
        [-da, -(w.y - sa * dpsi), dpsi]
    };
    ([-a, -b, psi], rates)
}

/// The paper's Euler rates (phi', theta', psi') from the body rates, with the sines and cosines
/// of a and b read off R's third row (-ca sb, sa, ca cb): `ca` = |(r20, r22)| > 0, `ca2` its square.
#[inline(always)]
fn rates_off_the_row(r20: f64, r22: f64, sa: f64, ca: f64, ca2: f64, w: &Vector3<f64>) -> [f64; 3] {
    let (da, dpsi) = ((r22 * w.x - r20 * w.z) / ca, (r20 * w.x + r22 * w.z) / ca2);
    let db = w.y - sa * dpsi;
    [-da, -db, dpsi]
}

/// `paper_euler` with its three angles from bases kept across calls (`trig::Atan2Follow`): a
/// rigid body's readout, once a control period, without libm's two atan2 and one asin. The roll
/// angle is atan2(sa, ca) with ca = |(r20, r22)| (asin's value to rounding, better conditioned
/// near 90 degrees of tilt); at gimbal lock, where ca vanishes, `paper_euler` answers.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct EulerFollow {
    angles: [Atan2Follow; 3],
}

impl EulerFollow {
    /// What `paper_euler(q, w)` gives, within rounding.
    #[inline]
    pub(crate) fn read(&mut self, q: &UnitQuaternion<f64>, w: &Vector3<f64>) -> ([f64; 3], [f64; 3]) {
        let r = q.to_rotation_matrix();
        let r = r.matrix();
        let (r20, r22) = (r[(2, 0)], r[(2, 2)]);
        let ca2 = r20 * r20 + r22 * r22;
        // At gimbal lock (or for a NaN attitude) `paper_euler` answers.
        if ca2.is_nan() || ca2 <= 1e-300 {
            return paper_euler(q, w);
        }
        let ca = ca2.sqrt();
        let sa = r[(2, 1)].clamp(-1.0, 1.0);
        let a = self.angles[0].at(sa, ca); // Rx angle
        let b = self.angles[1].at(-r20, r22); // Ry angle
        let psi = self.angles[2].at(-r[(0, 1)], r[(1, 1)]);
        ([-a, -b, psi], rates_off_the_row(r20, r22, sa, ca, ca2, w))
    }
}

/// Body rates from paper Euler angles and rates (inverse of `paper_euler`).
pub fn body_rates_from_paper(euler: [f64; 3], rates: [f64; 3]) -> Vector3<f64> {
    let (a, b) = (-euler[0], -euler[1]);
    rates_with([a.sin_cos(), b.sin_cos()], rates)
}

/// omega_b = (cb a' - sb ca psi', b' + sa psi', sb a' + cb ca psi') for a = -phi, b = -theta,
/// given (sin, cos) of a and b.
#[inline(always)]
fn rates_with([(sa, ca), (sb, cb)]: [(f64, f64); 2], rates: [f64; 3]) -> Vector3<f64> {
    let (da, db, dpsi) = (-rates[0], -rates[1], rates[2]);
    Vector3::new(cb * da - sb * ca * dpsi, db + sa * dpsi, sb * da + cb * ca * dpsi)
}

/// A controller's view of the measured attitude, with the sines and cosines of its angles kept
/// across control periods (`trig::SinCosFollow`): `measure` gives what `VehicleState::attitude`
/// and `VehicleState::body_rates` give, within rounding, without their five libm sin_cos a step
/// (none in steady flight). State of one controller, built with it.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct AttitudeFollow {
    /// The quaternion's half angles psi/2, -phi/2, -theta/2.
    half: [SinCosFollow; 3],
}

impl AttitudeFollow {
    /// The attitude R = Rz(psi) Rx(-phi) Ry(-theta) as a unit quaternion
    /// (`attitude_from_paper_euler`) and the body rates, rad/s (`body_rates_from_paper`).
    #[inline]
    pub(crate) fn measure(&mut self, s: &VehicleState) -> (UnitQuaternion<f64>, Vector3<f64>) {
        let [phi, theta, psi] = s.euler_rad;
        let (sz, cz) = self.half[0].at(psi * 0.5);
        let (sx, cx) = self.half[1].at(-phi * 0.5);
        let (sy, cy) = self.half[2].at(-theta * 0.5);
        // (cz, 0, 0, sz) (cx, sx, 0, 0) (cy, 0, sy, 0), nalgebra's Hamilton products without their
        // products with zero (the same numbers, signed zeros aside).
        let p = [cz * cx, cz * sx, sz * sx, sz * cx];
        let q =
            Quaternion::new(p[0] * cy - p[2] * sy, p[1] * cy - p[3] * sy, p[0] * sy + p[2] * cy, p[1] * sy + p[3] * cy);
        // The rate transform's a = -phi, b = -theta from the half angles: sin 2h = 2 s c,
        // cos 2h = 1 - 2 s^2.
        let full = |s: f64, c: f64| (2.0 * s * c, 1.0 - 2.0 * s * s);
        (UnitQuaternion::new_unchecked(q), rates_with([full(sx, cx), full(sy, cy)], s.euler_rate_radps))
    }
}

impl VehicleState {
    /// The attitude as a rotation body -> world.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        attitude_from_paper_euler(self.euler_rad)
    }

    /// Body rates (FLU), rad/s.
    pub fn body_rates(&self) -> Vector3<f64> {
        body_rates_from_paper(self.euler_rad, self.euler_rate_radps)
    }
}

/// An angle wrapped into [-pi, pi).
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let turns = (a + std::f64::consts::PI) / tau;
    // An angle already in range (every sample of a yaw error) skips the `floor`, a libm call on
    // the x86-64 baseline: its floor is 0 there, and a - tau 0 is a itself (-0 included).
    if (0.0..1.0).contains(&turns) {
        return a;
    }
    a - tau * turns.floor()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_euler_follower_reads_what_paper_euler_reads_within_rounding() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(17);
        let mut f = EulerFollow::default();
        let (mut e, mut worst_e, mut worst_r, mut moved) = ([0.1, -0.2, 3.0f64], 0.0f64, 0.0f64, 0);
        for step in 0..100_000 {
            // A flown attitude: milliradians a step, a jump now and then, yaw round and round
            // (through +-pi).
            for a in &mut e {
                *a += rng.random_range(-3e-3..3e-3);
                if rng.random_range(0..500) == 0 {
                    *a = rng.random_range(-1.4..1.4);
                }
            }
            e[2] += 2e-3;
            // Roll within 70 degrees: nearer 90, asin (`paper_euler`) loses digits as 1 / cos of
            // it, and the two part by more than rounding (atan2 of the row is the better one).
            e[0] = e[0].clamp(-1.2, 1.2);
            let q = attitude_from_paper_euler(e);
            let w = Vector3::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
            let (got, got_r) = f.read(&q, &w);
            let (want, want_r) = paper_euler(&q, &w);
            for i in 0..3 {
                worst_e = worst_e.max((got[i] - want[i]).abs());
                worst_r = worst_r.max((got_r[i] - want_r[i]).abs() / (1.0 + want_r[i].abs()));
                assert!(got[i].abs() <= std::f64::consts::PI, "step {step}: angle {i} = {}", got[i]);
            }
            moved += usize::from(got != want);
        }
        // Measured: 1.6e-15 on the angles (asin's 1 / cos 70 degrees = 2.9 times its ulps), and the
        // rates the same bits (the same formulas on the same row of R).
        assert!(worst_e < 2e-15 && worst_r < 2e-14, "largest differences {worst_e:e}, {worst_r:e}");
        assert!(moved > 50_000, "only {moved} answers differ from libm's: were the series used?");
        let nan = UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
        assert!(f.read(&nan, &Vector3::zeros()).0.iter().all(|a| a.is_nan()));
        let level = UnitQuaternion::identity();
        assert_eq!(f.read(&level, &Vector3::zeros()), paper_euler(&level, &Vector3::zeros()));
    }

    #[test]
    fn wrap_pi_is_its_formula_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let formula = |a: f64| a - std::f64::consts::TAU * ((a + std::f64::consts::PI) / std::f64::consts::TAU).floor();
        let mut rng = rand::rngs::StdRng::seed_from_u64(19);
        let pi = std::f64::consts::PI;
        let specials = [0.0, -0.0, pi, -pi, 3.0 * pi, -3.0 * pi, 1e-300, -1e-300, 1e300, f64::INFINITY, f64::NAN];
        let random = (0..200_000).map(|k| rng.random_range(-20.0..20.0) * if k % 2 == 0 { 1.0 } else { 1e-3 });
        for a in specials.into_iter().chain(random) {
            assert_eq!(wrap_pi(a).to_bits(), formula(a).to_bits(), "{a}");
        }
    }

    #[test]
    fn a_state_is_finite_unless_one_component_is_not() {
        let s = VehicleState {
            position_m: [1e308, -1e308, 0.0],
            velocity_mps: [f64::MAX, f64::MIN_POSITIVE, -0.0],
            ..VehicleState::default()
        };
        assert!(s.is_finite());
        for k in 0..12 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut t = s;
                let a = [&mut t.position_m, &mut t.velocity_mps, &mut t.euler_rad, &mut t.euler_rate_radps];
                *a.into_iter().nth(k / 3).unwrap().get_mut(k % 3).unwrap() = bad;
                assert!(!t.is_finite(), "component {k} = {bad}");
            }
        }
    }

    #[test]
    fn a_followed_attitude_agrees_with_the_direct_one_within_rounding() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut f = AttitudeFollow::default();
        let (mut e, mut worst_q, mut worst_w) = ([0.1, -0.2, 3.0], 0.0f64, 0.0f64);
        for step in 0..100_000 {
            // Milliradians a step, as a flown attitude moves, with a jump now and then (a rebase),
            // and the yaw through +-pi.
            for a in &mut e {
                *a += rng.random_range(-3e-3..3e-3);
                if rng.random_range(0..500) == 0 {
                    *a = rng.random_range(-3.5..3.5);
                }
            }
            let rates = [0, 1, 2].map(|_| rng.random_range(-5.0..5.0));
            let s = VehicleState { euler_rad: e, euler_rate_radps: rates, ..VehicleState::default() };
            let ((q, w), qe, we) = (f.measure(&s), s.attitude(), s.body_rates());
            worst_q = worst_q.max((q.coords - qe.coords).amax());
            worst_w = worst_w.max((w - we).amax() / 5.0);
            assert!((q.norm() - 1.0).abs() < 1e-15, "step {step}: |q| = {}", q.norm());
        }
        // The rates: a few ulps of their scale (the full angles are derived from the half angles).
        assert!(worst_q < 1e-15 && worst_w < 4e-15, "largest differences {worst_q:e}, {worst_w:e}");
        assert!(worst_q > 0.0, "the series were never used");
        let at = |e| VehicleState { euler_rad: e, euler_rate_radps: [1.0; 3], ..VehicleState::default() };
        let (nan, _) = f.measure(&at([f64::NAN, 0.0, 0.0]));
        assert!(nan.coords.iter().any(|v| v.is_nan()));
        let (level, w) = f.measure(&at([0.0; 3]));
        assert_eq!((level, w), (attitude_from_paper_euler([0.0; 3]), body_rates_from_paper([0.0; 3], [1.0; 3])));
    }
}
