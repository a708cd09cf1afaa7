//! What flows between plant, controller and log: the vehicle's state as sensors report it and the
//! four inputs of the paper. Plain data, SI units, the paper's convention (docs/conventions.md).

use crate::lanes::Real;
use crate::trig::{atan2_near, near_enough, Atan2Follow, SinCosFollow};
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
    /// Total thrust u_s, N.
    pub thrust_n: f64,
    /// Roll input tau_phi (a rotor-force difference), N.
    pub tau_phi_n: f64,
    /// Pitch input tau_theta (a rotor-force difference), N.
    pub tau_theta_n: f64,
    /// Yaw torque tau_psi, N m.
    pub tau_psi_nm: f64,
}

impl Command {
    /// Thrust equal to `weight_n` (N), no torques.
    pub fn hover(weight_n: f64) -> Self {
        Self { thrust_n: weight_n, ..Self::default() }
    }
    /// (u_s, tau_phi, tau_theta, tau_psi).
    pub fn as_array(&self) -> [f64; 4] {
        [self.thrust_n, self.tau_phi_n, self.tau_theta_n, self.tau_psi_nm]
    }
    /// From (u_s, tau_phi, tau_theta, tau_psi).
    pub fn from_array(a: [f64; 4]) -> Self {
        Self { thrust_n: a[0], tau_phi_n: a[1], tau_theta_n: a[2], tau_psi_nm: a[3] }
    }
    /// True if every input is finite.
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

impl EulerFollow {
    /// The three angles' bases (a0, sin a0, cos a0) (`trig::Atan2Follow::base`).
    #[inline(always)]
    pub(crate) fn bases(&self) -> [[f64; 3]; 3] {
        // Not `map` with a closure: that was compiled out of line (`try_map`) in the lanes'
        // readout whenever the inliner's budget moved.
        [self.angles[0].base(), self.angles[1].base(), self.angles[2].base()]
    }
}

/// What `EulerFollow::read` computes where it needs no libm, on one body or on lanes of bodies
/// (`plant::RigidBody`'s lanes readout): `FastEuler::taken` says, lane by lane, whether `read`
/// takes this road; there `euler` and `rates` are its answer, bit for bit, and its followers do
/// not move.
#[derive(Debug, Clone, Copy)]
pub(crate) struct FastEuler<T> {
    pub euler: [T; 3],
    pub rates: [T; 3],
    /// r20^2 + r22^2 (`read` hands gimbal lock to `paper_euler`).
    pub ca2: T,
    /// Each angle's (a, x', q) of `trig::atan2_near`.
    pub angles: [(T, T, T); 3],
}

impl FastEuler<f64> {
    /// Whether `EulerFollow::read` answers with these numbers: no gimbal lock, every angle within
    /// its follower's reach.
    #[inline(always)]
    pub(crate) fn taken(&self) -> bool {
        !(self.ca2.is_nan() || self.ca2 <= 1e-300) && self.angles.iter().all(|&(a, xr, q)| near_enough(a, xr, q))
    }
}

/// `EulerFollow::read(&UnitQuaternion::from_quaternion(q), w)`'s arithmetic for a raw state
/// quaternion `q` = (w, i, j, k), body rates `w` and the followers' `bases`, in nalgebra's order
/// of operations: the norm as its dot of four ((ii + kk) + (jj + ww)) added to zero, each
/// coordinate divided by it; the rotation matrix's entries as `to_rotation_matrix`; the angles
/// (`trig::atan2_near`) and the rates (`rates_off_the_row`) as `read` (test
/// `the_fast_readout_is_read_where_read_takes_it`).
#[inline(always)]
pub(crate) fn read_fast<T: Real>(q: [T; 4], w: [T; 3], bases: [[T; 3]; 3]) -> FastEuler<T> {
    let [qw, qi, qj, qk] = q;
    let sq = T::splat(0.0) + ((qi * qi + qk * qk) + (qj * qj + qw * qw));
    let n = sq.sqrt();
    let (i, j, k, w4) = (qi / n, qj / n, qk / n, qw / n);
    let two = T::splat(2.0);
    let (ww, ii, jj, kk) = (w4 * w4, i * i, j * j, k * k);
    let (ij, wk, wj) = (i * j * two, w4 * k * two, w4 * j * two);
    let (ik, jk, wi) = (i * k * two, j * k * two, w4 * i * two);
    let r01 = ij - wk;
    let r11 = ww - ii + jj - kk;
    let r20 = ik - wj;
    let r21 = wi + jk;
    let r22 = ww - ii - jj + kk;
    let ca2 = r20 * r20 + r22 * r22;
    let ca = ca2.sqrt();
    let sa = r21.clamp_to(T::splat(-1.0), T::splat(1.0));
    let a = atan2_near(sa, ca, bases[0]); // Rx angle
    let b = atan2_near(-r20, r22, bases[1]); // Ry angle
    let psi = atan2_near(-r01, r11, bases[2]);
    // rates_off_the_row
    let da = (r22 * w[0] - r20 * w[2]) / ca;
    let dpsi = (r20 * w[0] + r22 * w[2]) / ca2;
    let db = w[1] - sa * dpsi;
    FastEuler { euler: [-a.0, -b.0, psi.0], rates: [-da, -db, dpsi], ca2, angles: [a, b, psi] }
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

    /// `read_fast` against `EulerFollow::read` of the normalised quaternion: where `taken`, the
    /// same angles and rates bit for bit and the followers unmoved by `read`; and `read` takes
    /// that road for most of a flown attitude. Quaternions off unit length (as integrated), near
    /// gimbal lock, NaN; followers fresh, near and far.
    #[test]
    fn the_fast_readout_is_read_where_read_takes_it() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(23);
        let mut f = EulerFollow::default();
        let (mut e, mut taken) = ([0.1, -0.2, 3.0f64], 0);
        let n = 50_000;
        for step in 0..n {
            for a in &mut e {
                *a += rng.random_range(-3e-3..3e-3);
                if rng.random_range(0..500) == 0 {
                    *a = rng.random_range(-1.6..1.6);
                }
            }
            e[2] += 2e-3;
            let unit = attitude_from_paper_euler(e);
            let scale = 1.0 + rng.random_range(-1e-9..1e-9);
            let mut raw = [unit.w, unit.i, unit.j, unit.k].map(|c| c * scale);
            if step % 10_007 == 5 {
                raw = [f64::NAN, 0.0, 0.0, 0.0];
            }
            if step % 9_001 == 7 {
                // Gimbal lock: roll at 90 degrees.
                let g = attitude_from_paper_euler([std::f64::consts::FRAC_PI_2, 0.3, 0.1]);
                raw = [g.w, g.i, g.j, g.k];
            }
            let w = [0; 3].map(|_| rng.random_range(-5.0..5.0));
            let fast = read_fast(raw, w, f.bases());
            let before = f.bases().map(|b| b.map(f64::to_bits));
            let q = UnitQuaternion::from_quaternion(Quaternion::new(raw[0], raw[1], raw[2], raw[3]));
            let (want, want_r) = f.read(&q, &Vector3::from(w));
            if fast.taken() {
                taken += 1;
                let bits = |a: [f64; 3]| a.map(f64::to_bits);
                assert_eq!(bits(fast.euler), bits(want), "step {step}");
                assert_eq!(bits(fast.rates), bits(want_r), "step {step}");
                assert_eq!(f.bases().map(|b| b.map(f64::to_bits)), before, "step {step}: a follower moved");
            }
        }
        assert!(taken > n * 9 / 10, "only {taken} of {n} readouts on the fast road");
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
