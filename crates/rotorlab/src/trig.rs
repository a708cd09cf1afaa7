//! Sine and cosine of an angle near one whose sine and cosine are known.
//!
//! The stages of a Runge-Kutta step sit within (angular rate) x (step) of the step's start, a few
//! milliradians at 1 ms. There sin(a0 + d) = s0 cos d + c0 sin d, with cos d and sin d from their
//! Taylor series: a dozen multiply-adds instead of a call to libm's sincos (two of which per stage
//! were a quarter of a design-model flight). The result differs from libm's by rounding only (a few
//! 1e-17 absolute, `tests::near_a_known_angle_agrees_with_libm`); at d = 0 it is s0, c0 exactly.
//!
//! A measured or integrated attitude angle moves milliradians per control period, so the base
//! need not be the step's own: `SinCosFollow` keeps one libm base until the angle has wandered
//! past the series' range (the design model's stages and the backstepping laws' angles ask it).

/// Past this |d| libm is asked instead (every step of a flight that tumbles or a long step). Here
/// the first neglected terms, d^11/11! and d^12/12!, are below 2^-80.
const MAX_OFFSET_RAD: f64 = 1.0 / 16.0;

use crate::lanes::{Lane, Real};

/// sin and cos of `a0`, and a cheap way to both near it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SinCosNear {
    a0: f64,
    s0: f64,
    c0: f64,
}

impl SinCosNear {
    #[inline(always)]
    pub(crate) fn new(a0: f64) -> Self {
        let (s0, c0) = a0.sin_cos();
        Self { a0, s0, c0 }
    }

    /// (sin a, cos a).
    #[inline(always)]
    pub(crate) fn at(&self, a: f64) -> (f64, f64) {
        let d = a - self.a0;
        if d == 0.0 {
            return (self.s0, self.c0);
        }
        if d.abs() > MAX_OFFSET_RAD {
            return a.sin_cos();
        }
        near(self.s0, self.c0, d)
    }
}

/// (sin, cos) of a0 + d from (sin a0, cos a0) = (s0, c0), for 0 < |d| <= `MAX_OFFSET_RAD`: the
/// one formula of `SinCosNear::at`, on one angle or on lanes of them (the same IEEE operations,
/// so each lane is the scalar result bit for bit).
#[inline(always)]
fn near<T: Real>(s0: T, c0: T, d: T) -> (T, T) {
    let k = T::splat;
    let d2 = d * d;
    // sin d = d - d^3/3! + ... + d^9/9!, cos d = 1 - d^2/2! + ... + d^10/10! in Horner form
    // with the coefficients as constants (a division in the chain would cost as much as libm);
    // the error of each is below its first neglected term.
    const S: [f64; 4] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0];
    const C: [f64; 5] = [-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0];
    let sd = d + d * d2 * (k(S[0]) + d2 * (k(S[1]) + d2 * (k(S[2]) + d2 * k(S[3]))));
    let cd = k(1.0) + d2 * (k(C[0]) + d2 * (k(C[1]) + d2 * (k(C[2]) + d2 * (k(C[3]) + d2 * k(C[4])))));
    // The angle-addition formulas.
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

/// `SinCosNear` of L angles side by side (one base per lane): `at` gives in lane l what
/// `near[l].at(a[l])` gives, bit for bit. Where a lane sits on its base or past the cut-over
/// (rare: a rebase, a tumble) that lane is answered by its scalar `at`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SinCosNearLanes<V, const L: usize> {
    near: [SinCosNear; L],
    a0: V,
    s0: V,
    c0: V,
}

impl<V: Lane<L>, const L: usize> SinCosNearLanes<V, L> {
    #[inline(always)]
    pub(crate) fn new(near: [SinCosNear; L]) -> Self {
        Self { near, a0: V::from_fn(|l| near[l].a0), s0: V::from_fn(|l| near[l].s0), c0: V::from_fn(|l| near[l].c0) }
    }

    /// (sin a, cos a), lane by lane.
    #[inline(always)]
    pub(crate) fn at(&self, a: V) -> (V, V) {
        let d = a - self.a0;
        let (s, c) = near(self.s0, self.c0, d);
        let dl = d.to_lanes();
        // NaN fails the test too: its lane goes to the scalar `at`, as it would alone.
        if dl.iter().all(|d| *d != 0.0 && d.abs() <= MAX_OFFSET_RAD) {
            return (s, c);
        }
        let (mut sl, mut cl, al) = (s.to_lanes(), c.to_lanes(), a.to_lanes());
        for l in 0..L {
            if !(dl[l] != 0.0 && dl[l].abs() <= MAX_OFFSET_RAD) {
                (sl[l], cl[l]) = self.near[l].at(al[l]);
            }
        }
        (V::from_lanes(sl), V::from_lanes(cl))
    }
}

/// sin and cos of an angle that moves little between calls (a measured attitude angle, one
/// control period apart): answered near the last angle libm was asked for, and libm is asked
/// again (and the base moved there) once the angle has wandered past `MAX_OFFSET_RAD`. The base
/// is always a libm value, so the answers never drift: each is within rounding of libm's.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SinCosFollow {
    near: SinCosNear,
}

impl Default for SinCosFollow {
    fn default() -> Self {
        // A base no finite angle is near: the first call asks libm.
        Self { near: SinCosNear { a0: f64::INFINITY, s0: f64::NAN, c0: f64::NAN } }
    }
}

impl SinCosFollow {
    /// (sin a, cos a).
    #[inline(always)]
    pub(crate) fn at(&mut self, a: f64) -> (f64, f64) {
        self.base_near(a).at(a)
    }

    /// The libm base that answers for `a` (moved to `a` when `a` is past the cut-over): the
    /// stages of a step that starts at `a` ask it for theirs.
    #[inline(always)]
    pub(crate) fn base_near(&mut self, a: f64) -> SinCosNear {
        // Written so that a NaN a or base rebases too: libm answers (NaN) for a NaN, and the
        // next finite angle rebases again.
        let near = (a - self.near.a0).abs() <= MAX_OFFSET_RAD;
        if !near {
            self.near = SinCosNear::new(a);
        }
        self.near
    }
}

/// Past this |tan d| (d: the angle's offset from its base) `Atan2Follow` asks libm instead. Here
/// the first neglected term of the arctangent's series, q^15/15, is below 2^-59 of q.
pub(crate) const MAX_TAN_OFFSET: f64 = 1.0 / 16.0;

/// atan2 of a point whose angle moves little between calls (a rigid body's attitude angles read
/// off its rotation matrix, one control period apart): the point is turned back by the last
/// angle libm was asked for, a0, and the small remainder d = atan(y'/x') comes from its series,
/// a dozen multiply-adds and a division instead of libm's atan2 (a twentieth of a rigid-body
/// flight). libm is asked again, and the base moved there, once |tan d| passes
/// `MAX_TAN_OFFSET` or a0 + d would leave [-pi, pi]. The base is always a libm value, so the
/// answers never drift: each is within rounding of libm's (a few 1e-17 absolute near zero,
/// `tests::an_atan2_follower_stays_within_rounding_of_libm`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Atan2Follow {
    a0: f64,
    s0: f64,
    c0: f64,
}

impl Default for Atan2Follow {
    fn default() -> Self {
        // NaN fails every test of `at`: the first call asks libm.
        Self { a0: f64::NAN, s0: f64::NAN, c0: f64::NAN }
    }
}

impl Atan2Follow {
    /// atan2(y, x), in [-pi, pi].
    #[inline(always)]
    pub(crate) fn at(&mut self, y: f64, x: f64) -> f64 {
        let (a, xr, q) = atan2_near(y, x, self.base());
        // Written so that a NaN (input or base) fails the tests and asks libm.
        if near_enough(a, xr, q) {
            return a;
        }
        let a = y.atan2(x);
        (self.s0, self.c0) = a.sin_cos();
        self.a0 = a;
        a
    }

    /// The base (a0, sin a0, cos a0).
    #[inline(always)]
    pub(crate) fn base(&self) -> [f64; 3] {
        [self.a0, self.s0, self.c0]
    }
}

/// `Atan2Follow::at`'s series, on one number or on lanes: (a0 + atan(y'/x'), x', y'/x') for
/// (x', y') = (x, y) turned by -a0, the base `[a0, sin a0, cos a0]`. The angle is atan2(y, x)
/// where `near_enough` holds of the three.
#[inline(always)]
pub(crate) fn atan2_near<T: Real>(y: T, x: T, [a0, s0, c0]: [T; 3]) -> (T, T, T) {
    // (x', y') = (x, y) turned by -a0: atan2(y, x) = a0 + atan(y' / x') for x' > 0.
    let yr = y * c0 - x * s0;
    let xr = x * c0 + y * s0;
    let q = yr / xr;
    (a0 + atan_small(q), xr, q)
}

/// Whether `atan2_near`'s (a, x', q) is atan2's angle to rounding: x' > 0, |q| within the
/// series' reach and a within [-pi, pi] (false for a NaN anywhere).
#[inline(always)]
pub(crate) fn near_enough(a: f64, xr: f64, q: f64) -> bool {
    xr > 0.0 && q.abs() <= MAX_TAN_OFFSET && a.abs() <= std::f64::consts::PI
}

/// atan q for |q| <= `MAX_TAN_OFFSET`: q - q^3/3 + ... + q^13/13 in Horner form.
#[inline(always)]
fn atan_small<T: Real>(q: T) -> T {
    const A: [f64; 6] = [-1.0 / 3.0, 1.0 / 5.0, -1.0 / 7.0, 1.0 / 9.0, -1.0 / 11.0, 1.0 / 13.0];
    let a = A.map(T::splat);
    let q2 = q * q;
    q + q * q2 * (a[0] + q2 * (a[1] + q2 * (a[2] + q2 * (a[3] + q2 * (a[4] + q2 * a[5])))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn near_a_known_angle_agrees_with_libm() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut worst: f64 = 0.0;
        for _ in 0..200_000 {
            let a0 = rng.random_range(-4.0..4.0);
            // Offsets from zero to past the cut-over, where libm answers itself.
            let d = rng.random_range(-0.1..0.1) * 10f64.powi(-rng.random_range(0..6));
            let a = a0 + d;
            let (s, c) = SinCosNear::new(a0).at(a);
            let (se, ce) = (a.sin(), a.cos());
            worst = worst.max((s - se).abs()).max((c - ce).abs());
        }
        // libm itself is within half an ulp (1.1e-16 near 1): a few ulps at most apart.
        assert!(worst < 4.5e-16, "largest difference {worst:e}");
        assert!(worst > 0.0, "the series were never used");
    }

    #[test]
    fn at_the_known_angle_it_returns_libm_values_exactly() {
        for a0 in [-3.0, -0.2, 0.0, 1e-9, 0.7, 2.5] {
            let n = SinCosNear::new(a0);
            assert_eq!(n.at(a0), (a0.sin(), a0.cos()));
        }
    }

    #[test]
    fn a_follower_stays_within_rounding_of_libm_and_rebases_past_the_cut_over() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut f = SinCosFollow::default();
        // The first call asks libm.
        assert_eq!(f.at(0.4), (0.4f64.sin(), 0.4f64.cos()));
        let (mut a, mut worst, mut rebased) = (0.4f64, 0.0f64, 0);
        for k in 0..100_000 {
            // A measured angle: small moves a control period apart, now and then a jump.
            a += if k % 5000 == 4999 { rng.random_range(-1.0..1.0) } else { rng.random_range(-2e-3..2e-3) };
            let base = f.near.a0;
            let (s, c) = f.at(a);
            if f.near.a0 != base {
                rebased += 1;
                assert_eq!((s, c), (a.sin(), a.cos()), "a rebase answers with libm's values");
                assert!((a - base).abs() > MAX_OFFSET_RAD);
            }
            worst = worst.max((s - a.sin()).abs()).max((c - a.cos()).abs());
        }
        assert!(worst < 4.5e-16, "largest difference {worst:e}");
        // Every jump and every 1/16 rad of drift rebases; most calls do not.
        assert!((20..5000).contains(&rebased), "{rebased} rebases");
        // A NaN answers NaN, and the next finite angle is libm's again.
        assert!(f.at(f64::NAN).0.is_nan());
        assert_eq!(f.at(1.0), (1.0f64.sin(), 1.0f64.cos()));
    }

    #[test]
    fn far_from_the_known_angle_it_is_libm() {
        let n = SinCosNear::new(0.3);
        for a in [0.3 + 0.07, -1.0, 3.0] {
            assert_eq!(n.at(a), (a.sin(), a.cos()));
        }
    }
    #[test]
    fn an_atan2_follower_stays_within_rounding_of_libm() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(13);
        let mut f = Atan2Follow::default();
        assert_eq!(f.at(0.3, 0.8), 0.3f64.atan2(0.8), "the first call asks libm");
        let (mut a, mut worst, mut worst_small, mut rebased, mut series) = (0.3f64, 0.0f64, 0.0f64, 0, 0);
        for k in 0..200_000 {
            // An attitude angle: small moves a control period apart, a jump now and then, and
            // through +-pi (the yaw of a vehicle turning on a circle).
            a += if k % 5000 == 4999 { rng.random_range(-2.0..2.0) } else { rng.random_range(-2e-3..2e-3) };
            if k % 20_000 == 10_000 {
                a = rng.random_range(-1e-3..1e-3);
            }
            // The point's radius varies (a row of a rotation matrix: cos of another angle).
            let r = rng.random_range(0.05..1.0);
            let (y, x) = (r * a.sin(), r * a.cos());
            let base = f.a0;
            let got = f.at(y, x);
            let want = y.atan2(x);
            if f.a0 != base || base.is_nan() {
                rebased += 1;
                assert_eq!(got, want, "a rebase answers with libm's value");
            } else {
                series += 1;
            }
            assert!(got.abs() <= std::f64::consts::PI);
            worst = worst.max((got - want).abs());
            if want.abs() < 0.1 {
                worst_small = worst_small.max((got - want).abs());
            }
        }
        // libm itself is within an ulp (4.4e-16 near pi); measured: 4.4e-16, and 4.2e-17 below 0.1 rad.
        assert!(worst < 1.0e-15, "largest difference {worst:e}");
        assert!(worst_small < 1.0e-16, "largest difference near zero {worst_small:e}");
        assert!(worst > 0.0, "the series were never used");
        assert!(series > 150_000 && rebased > 40, "{series} from the series, {rebased} rebases");
        // A NaN answers NaN, and the next finite point is libm's again; so is the origin.
        assert!(f.at(f64::NAN, 1.0).is_nan());
        assert_eq!(f.at(0.5, -0.5), 0.5f64.atan2(-0.5));
        assert_eq!(f.at(0.0, 0.0), 0.0);
        // Across -pi: the answers stay in [-pi, pi] (libm's range).
        let mut f = Atan2Follow::default();
        for k in 0..200 {
            let a = std::f64::consts::PI - 0.05 + k as f64 * 1e-3;
            let got = f.at(a.sin(), a.cos());
            let want = a.sin().atan2(a.cos());
            assert!((got - want).abs() < 1e-15, "{a}: {got} vs {want}");
        }
    }
}
