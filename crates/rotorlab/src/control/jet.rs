//! Second-order forward-mode automatic differentiation in time: a `Jet` carries a signal and its
//! first two time derivatives. Backstepping needs phi1'' inside phi2'; jets give them exactly.
//!
//! Every jet is over a `lanes::Real`: `f64` for one controller, lanes for several side by side
//! (`Backstepping::update_lanes`), each lane the `f64` jet's numbers bit for bit (the same IEEE
//! operations in the same order, one formula).

use crate::lanes::Real;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// (value, d/dt, d^2/dt^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<T = f64> {
    /// The value.
    pub v: T,
    /// Its first time derivative.
    pub d1: T,
    /// Its second time derivative.
    pub d2: T,
}

impl<T: Real> Jet<T> {
    /// The jet (v, d1, d2).
    #[inline(always)]
    pub const fn new(v: T, d1: T, d2: T) -> Self {
        Self { v, d1, d2 }
    }
    /// A signal constant in time: both derivatives zero.
    #[inline(always)]
    pub fn constant(v: T) -> Self {
        Self { v, d1: T::splat(0.0), d2: T::splat(0.0) }
    }
    /// The time derivative as a jet. Its second derivative would need a third-order jet, so it is
    /// NaN: any use of it poisons the result instead of silently being wrong.
    #[inline(always)]
    pub fn derivative(self) -> Self {
        Self { v: self.d1, d1: self.d2, d2: T::splat(f64::NAN) }
    }
    /// Keeps |value| >= floor (same sign, + for zero) without touching the derivatives: a guard
    /// against division by a vanishing cos or thrust that leaves the rates of the smooth signal.
    #[inline(always)]
    pub fn guard_away_from_zero(self, floor: T) -> Self {
        Self { v: self.v.guard_away_from_zero(floor), ..self }
    }
}

impl Jet {
    /// sin of the signal, with its derivatives by the chain rule.
    #[inline]
    pub fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self { v: s, d1: c * self.d1, d2: -s * self.d1 * self.d1 + c * self.d2 }
    }
    /// cos of the signal, with its derivatives by the chain rule.
    #[inline]
    pub fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self { v: c, d1: -s * self.d1, d2: -c * self.d1 * self.d1 - s * self.d2 }
    }
}

impl<T: Real> Add for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Jet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}
impl<T: Real> Sub for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Jet::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}
impl<T: Real> Neg for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Jet::new(-self.v, -self.d1, -self.d2)
    }
}
impl<T: Real> Mul for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let two = T::splat(2.0);
        Jet::new(self.v * o.v, self.d1 * o.v + self.v * o.d1, self.d2 * o.v + two * self.d1 * o.d1 + self.v * o.d2)
    }
}
impl<T: Real> Div for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let h = self.v / o.v;
        let h1 = (self.d1 - h * o.d1) / o.v;
        let h2 = (self.d2 - T::splat(2.0) * h1 * o.d1 - h * o.d2) / o.v;
        Jet::new(h, h1, h2)
    }
}
impl<T: Real> Mul<T> for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: T) -> Self {
        Jet::new(self.v * k, self.d1 * k, self.d2 * k)
    }
}
impl Mul<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn mul(self, j: Jet) -> Jet {
        j * self
    }
}
impl<T: Real> Add<T> for Jet<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, k: T) -> Self {
        Jet::new(self.v + k, self.d1, self.d2)
    }
}

/// An affine function c0 + c1 phi'' + c2 theta'' of the two angular accelerations that
/// backstepping's lateral chains are affine in (`AJet`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Aff<T = f64>(pub [T; 3]);

impl<T: Real> Aff<T> {
    /// The constant function c (both coefficients zero).
    #[inline(always)]
    pub fn constant(c: T) -> Self {
        Aff([c, T::splat(0.0), T::splat(0.0)])
    }
    /// The value at (phi'', theta'').
    #[inline(always)]
    pub fn at(self, ddphi: T, ddtheta: T) -> T {
        self.0[0] + self.0[1] * ddphi + self.0[2] * ddtheta
    }
}

impl<T: Real> Add for Aff<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Aff([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl<T: Real> Sub for Aff<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Aff([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl<T: Real> Mul<T> for Aff<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: T) -> Self {
        Aff([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }
}
impl<T: Real> Add<T> for Aff<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, k: T) -> Self {
        Aff([self.0[0] + k, self.0[1], self.0[2]])
    }
}

/// A `Jet` whose second derivative is kept as an affine function of (phi'', theta'') instead of
/// a number: every d2 in the chain rule is linear in the inputs' d2 with coefficients made of
/// values and first derivatives, so one pass gives what three evaluations at (0, 0), (1, 0),
/// (0, 1) gave before (and the fourth, at the solution, is `Aff::at`). Values, first
/// derivatives and the trigonometry are computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AJet<T = f64> {
    /// The value.
    pub v: T,
    /// Its first time derivative.
    pub d1: T,
    /// Its second time derivative, affine in (phi'', theta'').
    pub d2: Aff<T>,
}

impl<T: Real> From<Jet<T>> for AJet<T> {
    #[inline(always)]
    fn from(j: Jet<T>) -> Self {
        AJet { v: j.v, d1: j.d1, d2: Aff::constant(j.d2) }
    }
}

impl<T: Real> AJet<T> {
    /// The jet (v, d1, d2).
    #[inline(always)]
    pub fn new(v: T, d1: T, d2: Aff<T>) -> Self {
        Self { v, d1, d2 }
    }
    /// A signal constant in time: both derivatives zero.
    #[inline(always)]
    pub fn constant(v: T) -> Self {
        Self { v, d1: T::splat(0.0), d2: Aff::constant(T::splat(0.0)) }
    }
    /// The time derivative, a first-order jet with an affine derivative.
    #[inline(always)]
    pub fn derivative(self) -> DJet<T> {
        DJet { v: self.d1, d1: self.d2 }
    }
    /// sin and cos of the signal given (sin v, cos v) of its value.
    #[inline(always)]
    pub fn sin_cos_with(self, (s, c): (T, T)) -> (Self, Self) {
        let dd = self.d1 * self.d1;
        (
            AJet { v: s, d1: c * self.d1, d2: self.d2 * c + (-s * dd) },
            AJet { v: c, d1: -s * self.d1, d2: self.d2 * (-s) + (-c * dd) },
        )
    }
    /// As `Jet::guard_away_from_zero`.
    #[inline(always)]
    pub fn guard_away_from_zero(self, floor: T) -> Self {
        Self { v: self.v.guard_away_from_zero(floor), ..self }
    }
}

impl AJet {
    /// sin and cos of the signal together (one `sin_cos`).
    #[inline]
    pub fn sin_cos(self) -> (AJet, AJet) {
        self.sin_cos_with(self.v.sin_cos())
    }
}

impl<T: Real> Add for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        AJet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}
impl<T: Real> Sub for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        AJet::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}
impl<T: Real> Neg for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self * T::splat(-1.0)
    }
}
impl<T: Real> Mul for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let two = T::splat(2.0);
        AJet::new(self.v * o.v, self.d1 * o.v + self.v * o.d1, self.d2 * o.v + o.d2 * self.v + two * self.d1 * o.d1)
    }
}
impl<T: Real> Div for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let r = T::splat(1.0) / o.v;
        let h = self.v * r;
        let h1 = (self.d1 - h * o.d1) * r;
        let h2 = (self.d2 - o.d2 * h + (T::splat(-2.0) * h1 * o.d1)) * r;
        AJet::new(h, h1, h2)
    }
}
impl<T: Real> Mul<T> for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: T) -> Self {
        AJet::new(self.v * k, self.d1 * k, self.d2 * k)
    }
}
impl Mul<AJet> for f64 {
    type Output = AJet;
    #[inline]
    fn mul(self, j: AJet) -> AJet {
        j * self
    }
}

/// An `AJet` times a `Jet`: a jet whose second derivative is a plain number, an affine one with
/// zero coefficients, whose products with them are left out. The same numbers as
/// `self * AJet::from(o)` (a zero coefficient may keep the other sign).
impl<T: Real> Mul<Jet<T>> for AJet<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Jet<T>) -> Self {
        let two = T::splat(2.0);
        AJet::new(self.v * o.v, self.d1 * o.v + self.v * o.d1, self.d2 * o.v + o.d2 * self.v + two * self.d1 * o.d1)
    }
}

/// A `Jet` over an `AJet`: the same numbers as `AJet::from(self) / o` (a zero coefficient may
/// keep the other sign).
impl<T: Real> Div<AJet<T>> for Jet<T> {
    type Output = AJet<T>;
    #[inline(always)]
    fn div(self, o: AJet<T>) -> AJet<T> {
        let r = T::splat(1.0) / o.v;
        let h = self.v * r;
        let h1 = (self.d1 - h * o.d1) * r;
        // self.d2 - o.d2 h, with self.d2 on the constant term only: o.d2 (-h) + self.d2.
        let h2 = (o.d2 * -h + self.d2 + (T::splat(-2.0) * h1 * o.d1)) * r;
        AJet::new(h, h1, h2)
    }
}

/// A first-order jet (value, d/dt) whose derivative is affine in (phi'', theta''): what
/// `AJet::derivative` gives, and what the chain's second virtual input phi2 is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DJet<T = f64> {
    /// The value.
    pub v: T,
    /// Its time derivative, affine in (phi'', theta'').
    pub d1: Aff<T>,
}

impl<T: Real> From<AJet<T>> for DJet<T> {
    #[inline(always)]
    fn from(j: AJet<T>) -> Self {
        DJet { v: j.v, d1: Aff::constant(j.d1) }
    }
}

impl<T: Real> Add for DJet<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        DJet { v: self.v + o.v, d1: self.d1 + o.d1 }
    }
}
impl<T: Real> Sub for DJet<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        DJet { v: self.v - o.v, d1: self.d1 - o.d1 }
    }
}
impl<T: Real> Div<AJet<T>> for DJet<T> {
    type Output = Self;
    /// Divides by a jet whose own derivative is a plain number (its d2 is not needed).
    #[inline(always)]
    fn div(self, o: AJet<T>) -> Self {
        let r = T::splat(1.0) / o.v;
        let h = self.v * r;
        DJet { v: h, d1: (self.d1 + (-h * o.d1)) * r }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_rule_against_closed_form() {
        // f(t) = sin(t^2) / (2 + cos t) at t = 0.7
        let t = 0.7;
        let tj = Jet::new(t, 1.0, 0.0);
        let f = (tj * tj).sin() / (tj.cos() + 2.0);
        let g = |t: f64| (t * t).sin() / (2.0 + t.cos());
        let h = 1e-4;
        let d1 = (g(t + h) - g(t - h)) / (2.0 * h);
        let d2 = (g(t + h) - 2.0 * g(t) + g(t - h)) / (h * h);
        assert!((f.v - g(t)).abs() < 1e-15);
        assert!((f.d1 - d1).abs() < 1e-7);
        assert!((f.d2 - d2).abs() < 1e-5);
    }

    /// The affine jets give, for any (phi'', theta''), what the plain jets give with those as the
    /// inputs' second derivatives.
    #[test]
    fn affine_jets_evaluate_to_the_plain_jets() {
        for (a, b) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (-3.7, 12.5)] {
            let (p, t) = (Jet::new(0.3, -0.7, a), Jet::new(-0.2, 0.4, b));
            let (pa, ta) = (AJet::new(0.3, -0.7, Aff([0.0, 1.0, 0.0])), AJet::new(-0.2, 0.4, Aff([0.0, 0.0, 1.0])));
            let f = (p.sin() * t.cos() + Jet::new(1.5, 0.2, 0.1)) / (t.cos() * 2.0);
            let (sp, _) = pa.sin_cos();
            let (_, ct) = ta.sin_cos();
            let fa = (sp * ct + AJet::from(Jet::new(1.5, 0.2, 0.1))) / (ct * 2.0);
            assert!((f.v - fa.v).abs() < 1e-15 && (f.d1 - fa.d1).abs() < 1e-14);
            assert!((f.d2 - fa.d2.at(a, b)).abs() < 1e-12 * (1.0 + f.d2.abs()), "{} vs {}", f.d2, fa.d2.at(a, b));
            let g = (f.derivative() + p) / t.cos();
            let ga = (fa.derivative() + DJet::from(pa)) / ta.sin_cos().1;
            assert!((g.v - ga.v).abs() < 1e-14 && (g.d1 - ga.d1.at(a, b)).abs() < 1e-12 * (1.0 + g.d1.abs()));
        }
    }
}
