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
}
