//! Several flights' numbers side by side. `Lanes<L>` holds L `f64`s that add, subtract,
//! multiply, divide and take square roots lane by lane, each lane's result the scalar
//! operation's bit for bit (IEEE 754 basic operations; Rust never fuses a multiply and an add on
//! its own). A formula written once over `Real` therefore computes one vehicle on `f64` and L
//! vehicles at once on `Lanes<L>`, lane l exactly what `f64` gives for vehicle l: the compiler
//! turns the lanes' loops into vector instructions (AVX on x86-64 where the CPU has it, see
//! `plant::rigid_body::advance_lanes`).
//!
//! Only basic arithmetic lives here: a libm function (sin, atan2) rounds in its own way and is
//! called per lane by whoever needs it, so lanes stay bit for bit the scalar flight.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A number the plant's equations can run on: `f64` (one vehicle) or `Lanes<L>` (L vehicles).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + std::fmt::Debug
    + 'static
{
    /// `v` in every lane.
    fn splat(v: f64) -> Self;
    /// Square root, lane by lane.
    fn sqrt(self) -> Self;
    /// `f64::clamp` lane by lane (NaN stays NaN); `lo <= hi` in every lane (not checked: a lane
    /// where it fails gets a number to throw away, never a panic).
    fn clamp_to(self, lo: Self, hi: Self) -> Self;
    /// Lane by lane `o` where `o > self` or `self` is NaN, else `self`: `f64::max` as this
    /// target computes it, written out so that every lane type agrees on it, signed zeros
    /// included (`max_of(-0.0, 0.0)` is -0.0).
    fn max_of(self, o: Self) -> Self;
    /// Lane by lane `o` where `o < self` or `self` is NaN, else `self` (`f64::min`, likewise).
    fn min_of(self, o: Self) -> Self;
    /// Lane by lane `then` where `self <= b`, else `otherwise` (NaN: `otherwise`).
    fn where_le(self, b: Self, then: Self, otherwise: Self) -> Self;
    /// Lane by lane: the number where `|x| >= floor`, else `-floor` where `x < 0`, else `floor`
    /// (NaN and +-0 become `floor`): a divisor kept away from zero (`control::jet`).
    fn guard_away_from_zero(self, floor: Self) -> Self;
}

#[inline(always)]
fn clamp_one(x: f64, lo: f64, hi: f64) -> f64 {
    // f64::clamp without its assertion.
    let mut x = x;
    if x < lo {
        x = lo;
    }
    if x > hi {
        x = hi;
    }
    x
}

#[inline(always)]
fn max_one(a: f64, b: f64) -> f64 {
    if b > a || a.is_nan() {
        b
    } else {
        a
    }
}

#[inline(always)]
fn min_one(a: f64, b: f64) -> f64 {
    if b < a || a.is_nan() {
        b
    } else {
        a
    }
}

/// `Real::guard_away_from_zero` of one number.
#[inline(always)]
fn guard_one(x: f64, floor: f64) -> f64 {
    if x.abs() >= floor {
        x
    } else if x < 0.0 {
        -floor
    } else {
        floor
    }
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        clamp_one(self, lo, hi)
    }
    #[inline(always)]
    fn guard_away_from_zero(self, floor: Self) -> Self {
        guard_one(self, floor)
    }
    #[inline(always)]
    fn max_of(self, o: Self) -> Self {
        max_one(self, o)
    }
    #[inline(always)]
    fn min_of(self, o: Self) -> Self {
        min_one(self, o)
    }
    #[inline(always)]
    fn where_le(self, b: Self, then: Self, otherwise: Self) -> Self {
        if self <= b {
            then
        } else {
            otherwise
        }
    }
}

/// L numbers, one per flight; aligned for 256-bit vector loads.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes<const L: usize>(pub [f64; L]);

impl<const L: usize> Lanes<L> {
    /// True in the lanes holding a finite number.
    #[inline(always)]
    pub fn finite(&self) -> [bool; L] {
        self.0.map(f64::is_finite)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, rhs: Self) -> Self {
                Lanes(std::array::from_fn(|i| self.0[i] $op rhs.0[i]))
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Lanes(self.0.map(|v| -v))
    }
}

impl<const L: usize> AddAssign for Lanes<L> {
    #[inline(always)]
    fn add_assign(&mut self, rhs: Self) {
        *self = *self + rhs;
    }
}

impl<const L: usize> Real for Lanes<L> {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Lanes([v; L])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Lanes(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        Lanes(std::array::from_fn(|i| clamp_one(self.0[i], lo.0[i], hi.0[i])))
    }
    #[inline(always)]
    fn max_of(self, o: Self) -> Self {
        Lanes(std::array::from_fn(|i| max_one(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn min_of(self, o: Self) -> Self {
        Lanes(std::array::from_fn(|i| min_one(self.0[i], o.0[i])))
    }
    #[inline(always)]
    fn where_le(self, b: Self, then: Self, otherwise: Self) -> Self {
        Lanes(std::array::from_fn(|i| if self.0[i] <= b.0[i] { then.0[i] } else { otherwise.0[i] }))
    }
    #[inline(always)]
    fn guard_away_from_zero(self, floor: Self) -> Self {
        Lanes(std::array::from_fn(|i| guard_one(self.0[i], floor.0[i])))
    }
}

/// What a plant integrating lanes needs of a lane type besides arithmetic: L numbers in and out.
pub trait Lane<const L: usize>: Real {
    /// The value with these lanes.
    fn from_lanes(a: [f64; L]) -> Self;
    /// The lanes of this value.
    fn to_lanes(self) -> [f64; L];
    /// Lane `i` of each.
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Self::from_lanes(std::array::from_fn(f))
    }
}

/// L states side by side: element i of lane l is `xs[l][i]`.
#[inline(always)]
pub(crate) fn gather<V: Lane<L>, const L: usize, const N: usize>(xs: [&[f64; N]; L]) -> [V; N] {
    std::array::from_fn(|i| V::from_fn(|l| xs[l][i]))
}

/// Lane l of `x` into `into[l]`, for the lanes with `active[l]` (the others are left as they were).
#[inline(always)]
pub(crate) fn scatter<V: Lane<L>, const L: usize, const N: usize>(
    x: &[V; N],
    active: [bool; L],
    into: [&mut [f64; N]; L],
) {
    for (i, v) in x.iter().enumerate() {
        let v = v.to_lanes();
        for l in 0..L {
            if active[l] {
                into[l][i] = v[l];
            }
        }
    }
}

/// One vehicle is one lane: the scalar flight runs the lanes' code on `f64`.
impl Lane<1> for f64 {
    #[inline(always)]
    fn from_lanes(a: [f64; 1]) -> Self {
        a[0]
    }
    #[inline(always)]
    fn to_lanes(self) -> [f64; 1] {
        [self]
    }
}

impl<const L: usize> Lane<L> for Lanes<L> {
    #[inline(always)]
    fn from_lanes(a: [f64; L]) -> Self {
        Lanes(a)
    }
    #[inline(always)]
    fn to_lanes(self) -> [f64; L] {
        self.0
    }
}

/// Four lanes in one AVX register, each operation one AVX instruction (`Lanes<4>` leaves the
/// vectorising to the compiler, which lays the vectors across the wrong dimension of an
/// unrolled formula: three times the instructions). The same IEEE operations lane by lane as
/// `f64`, so the same numbers (test `avx_lanes_are_the_scalar_operations`).
///
/// Crate-private, and only for code that runs inside a `#[target_feature(enable = "avx")]`
/// function entered after `is_x86_feature_detected!("avx")` (the plants' lanes):
/// elsewhere its instructions could be missing from the CPU.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
#[repr(transparent)]
pub(crate) struct F64x4(std::arch::x86_64::__m256d);

#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{F64x4, Lane, Real};
    use std::arch::x86_64::*;
    use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

    // SAFETY (every `unsafe` below): an `F64x4` exists only where the CPU has AVX (see the type).
    macro_rules! avx_op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for F64x4 {
                type Output = Self;
                #[inline(always)]
                fn $f(self, rhs: Self) -> Self {
                    F64x4(unsafe { $intr(self.0, rhs.0) })
                }
            }
        };
    }
    avx_op!(Add, add, _mm256_add_pd);
    avx_op!(Sub, sub, _mm256_sub_pd);
    avx_op!(Mul, mul, _mm256_mul_pd);
    avx_op!(Div, div, _mm256_div_pd);

    impl Neg for F64x4 {
        type Output = Self;
        /// The sign bit flipped, as `-x` on an f64 (NaN included).
        #[inline(always)]
        fn neg(self) -> Self {
            F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl AddAssign for F64x4 {
        #[inline(always)]
        fn add_assign(&mut self, rhs: Self) {
            *self = *self + rhs;
        }
    }

    impl Real for F64x4 {
        #[inline(always)]
        fn splat(v: f64) -> Self {
            F64x4(unsafe { _mm256_set1_pd(v) })
        }
        /// Correctly rounded, as `f64::sqrt`.
        #[inline(always)]
        fn sqrt(self) -> Self {
            F64x4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        /// `f64::clamp`: below `lo` becomes `lo`, then above `hi` becomes `hi` (ordered
        /// comparisons: NaN stays NaN).
        #[inline(always)]
        fn clamp_to(self, lo: Self, hi: Self) -> Self {
            unsafe {
                let x = _mm256_blendv_pd(self.0, lo.0, _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, lo.0));
                F64x4(_mm256_blendv_pd(x, hi.0, _mm256_cmp_pd::<_CMP_GT_OQ>(x, hi.0)))
            }
        }
        /// `o > self` (ordered) or `self` unordered takes `o`.
        #[inline(always)]
        fn max_of(self, o: Self) -> Self {
            unsafe {
                let take = _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_GT_OQ>(o.0, self.0),
                    _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, self.0),
                );
                F64x4(_mm256_blendv_pd(self.0, o.0, take))
            }
        }
        #[inline(always)]
        fn min_of(self, o: Self) -> Self {
            unsafe {
                let take = _mm256_or_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(o.0, self.0),
                    _mm256_cmp_pd::<_CMP_UNORD_Q>(self.0, self.0),
                );
                F64x4(_mm256_blendv_pd(self.0, o.0, take))
            }
        }
        #[inline(always)]
        fn where_le(self, b: Self, then: Self, otherwise: Self) -> Self {
            unsafe { F64x4(_mm256_blendv_pd(otherwise.0, then.0, _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, b.0))) }
        }
        /// `|x| >= floor` (ordered: false for NaN) keeps x; else the floor with x's sign where
        /// `x < 0` (ordered: false for NaN and -0).
        #[inline(always)]
        fn guard_away_from_zero(self, floor: Self) -> Self {
            unsafe {
                let sign = _mm256_set1_pd(-0.0);
                let abs = _mm256_andnot_pd(sign, self.0);
                let negative = _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, _mm256_setzero_pd());
                let floored = _mm256_blendv_pd(floor.0, _mm256_xor_pd(floor.0, sign), negative);
                F64x4(_mm256_blendv_pd(floored, self.0, _mm256_cmp_pd::<_CMP_GE_OQ>(abs, floor.0)))
            }
        }
    }

    impl Lane<4> for F64x4 {
        /// Built in registers (`_mm256_setr_pd`), not loaded from the array: a 256-bit load of
        /// four 64-bit values just stored one by one cannot be forwarded from the stores and
        /// waits for them to reach the cache (the first version spent a third of its time so).
        #[inline(always)]
        fn from_lanes(a: [f64; 4]) -> Self {
            F64x4(unsafe { _mm256_setr_pd(a[0], a[1], a[2], a[3]) })
        }
        #[inline(always)]
        fn to_lanes(self) -> [f64; 4] {
            let mut a = [0.0; 4];
            unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) };
            a
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            any::<f64>(),
            -1e3..1e3f64,
            Just(0.0),
            Just(-0.0),
            Just(f64::INFINITY),
            Just(f64::NAN),
            Just(f64::MIN_POSITIVE / 4.0)
        ]
    }

    /// Every operation of lane type `V` on lanes `a` and `b` against the scalar operation, bit
    /// for bit (NaN payloads included).
    fn lanes_are_the_scalar_operations<V: Lane<4>>(a: [f64; 4], b: [f64; 4]) -> Result<(), TestCaseError> {
        let (x, y) = (V::from_lanes(a), V::from_lanes(b));
        let bits = |v: V| v.to_lanes().map(f64::to_bits);
        let want = |f: fn(f64, f64) -> f64| std::array::from_fn::<u64, 4, _>(|i| f(a[i], b[i]).to_bits());
        prop_assert_eq!(bits(x + y), want(|p, q| p + q));
        prop_assert_eq!(bits(x - y), want(|p, q| p - q));
        prop_assert_eq!(bits(x * y), want(|p, q| p * q));
        prop_assert_eq!(bits(x / y), want(|p, q| p / q));
        prop_assert_eq!(bits(-x), want(|p, _| -p));
        prop_assert_eq!(bits(Real::sqrt(x)), want(|p, _| p.sqrt()));
        let mut z = x;
        z += y;
        prop_assert_eq!(bits(z), want(|p, q| p + q));
        let (lo, hi) = (V::splat(-2.5), V::splat(7.0));
        prop_assert_eq!(bits(x.clamp_to(lo, hi)), want(|p, _| p.clamp(-2.5, 7.0)));
        // The floor from b where b is a positive number (as the guards' floors are), else 0.17.
        fn floor(q: f64) -> f64 {
            if q.is_finite() && q > 0.0 {
                q
            } else {
                0.17
            }
        }
        fn guarded(p: f64, q: f64) -> f64 {
            let f = floor(q);
            if p.abs() >= f {
                p
            } else if p < 0.0 {
                -f
            } else {
                f
            }
        }
        prop_assert_eq!(bits(x.guard_away_from_zero(V::from_lanes(b.map(floor)))), want(guarded));
        prop_assert_eq!(bits(x.guard_away_from_zero(V::splat(0.17))), want(|p, _| guarded(p, 0.17)));
        prop_assert_eq!(bits(V::splat(a[0])), [a[0].to_bits(); 4]);
        // max_of / min_of are f64::max / f64::min as this target computes them (NaN: the other),
        // and the same on every lane type, signed zeros included.
        let mx = |p: f64, q: f64| if q > p || p.is_nan() { q } else { p };
        let mn = |p: f64, q: f64| if q < p || p.is_nan() { q } else { p };
        prop_assert_eq!(bits(x.max_of(y)), want(mx));
        prop_assert_eq!(bits(x.min_of(y)), want(mn));
        for i in 0..4 {
            if !(a[i] == 0.0 && b[i] == 0.0) {
                prop_assert_eq!(mx(a[i], b[i]).to_bits(), a[i].max(b[i]).to_bits());
                prop_assert_eq!(mn(a[i], b[i]).to_bits(), a[i].min(b[i]).to_bits());
            }
        }
        let (t, o) = (V::splat(1.5), V::splat(-2.0));
        prop_assert_eq!(bits(x.where_le(y, t, o)), want(|p, q| if p <= q { 1.5 } else { -2.0 }));
        Ok(())
    }

    proptest! {
        /// Every lane of every operation is the scalar operation, bit for bit.
        #[test]
        fn each_lane_is_the_scalar_operation(a in prop::array::uniform4(number()), b in prop::array::uniform4(number())) {
            lanes_are_the_scalar_operations::<Lanes<4>>(a, b)?;
            prop_assert_eq!(Lanes(a).finite(), a.map(f64::is_finite));
        }

        /// The AVX lanes too (where this CPU has AVX).
        #[test]
        fn avx_lanes_are_the_scalar_operations(a in prop::array::uniform4(number()), b in prop::array::uniform4(number())) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                lanes_are_the_scalar_operations::<F64x4>(a, b)?;
            }
        }
    }
}
