//! Second-order forward-mode automatic differentiation in time: a `Jet` carries a signal and its
//! first two time derivatives. Backstepping needs phi1'' inside phi2'; jets give them exactly.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// (value, d/dt, d^2/dt^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet {
    pub v: f64,
    pub d1: f64,
    pub d2: f64,
}

impl Jet {
    #[inline]
    pub const fn new(v: f64, d1: f64, d2: f64) -> Self {
        Self { v, d1, d2 }
    }
    #[inline]
    pub const fn constant(v: f64) -> Self {
        Self { v, d1: 0.0, d2: 0.0 }
    }
    /// The time derivative as a jet. Its second derivative would need a third-order jet, so it is
    /// NaN: any use of it poisons the result instead of silently being wrong.
    #[inline]
    pub fn derivative(self) -> Self {
        Self { v: self.d1, d1: self.d2, d2: f64::NAN }
    }
    #[inline]
    pub fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self { v: s, d1: c * self.d1, d2: -s * self.d1 * self.d1 + c * self.d2 }
    }
    #[inline]
    pub fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        Self { v: c, d1: -s * self.d1, d2: -c * self.d1 * self.d1 - s * self.d2 }
    }
    /// Keeps |value| >= floor (same sign, + for zero) without touching the derivatives: a guard
    /// against division by a vanishing cos or thrust that leaves the rates of the smooth signal.
    #[inline]
    pub fn guard_away_from_zero(self, floor: f64) -> Self {
        if self.v.abs() >= floor {
            self
        } else {
            Self { v: if self.v < 0.0 { -floor } else { floor }, ..self }
        }
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        Jet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}
impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        Jet::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}
impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(self) -> Jet {
        Jet::new(-self.v, -self.d1, -self.d2)
    }
}
impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        Jet::new(self.v * o.v, self.d1 * o.v + self.v * o.d1, self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2)
    }
}
impl Div for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, o: Jet) -> Jet {
        let h = self.v / o.v;
        let h1 = (self.d1 - h * o.d1) / o.v;
        let h2 = (self.d2 - 2.0 * h1 * o.d1 - h * o.d2) / o.v;
        Jet::new(h, h1, h2)
    }
}
impl Mul<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, k: f64) -> Jet {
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
impl Add<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, k: f64) -> Jet {
        Jet::new(self.v + k, self.d1, self.d2)
    }
}

/// An affine function c0 + c1 phi'' + c2 theta'' of the two angular accelerations that
/// backstepping's lateral chains are affine in (`AJet`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aff(pub [f64; 3]);

impl Aff {
    #[inline]
    pub const fn constant(c: f64) -> Self {
        Aff([c, 0.0, 0.0])
    }
    /// The value at (phi'', theta'').
    #[inline]
    pub fn at(self, ddphi: f64, ddtheta: f64) -> f64 {
        self.0[0] + self.0[1] * ddphi + self.0[2] * ddtheta
    }
}

impl Add for Aff {
    type Output = Aff;
    #[inline]
    fn add(self, o: Aff) -> Aff {
        Aff([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl Sub for Aff {
    type Output = Aff;
    #[inline]
    fn sub(self, o: Aff) -> Aff {
        Aff([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl Mul<f64> for Aff {
    type Output = Aff;
    #[inline]
    fn mul(self, k: f64) -> Aff {
        Aff([self.0[0] * k, self.0[1] * k, self.0[2] * k])
    }
}
impl Add<f64> for Aff {
    type Output = Aff;
    #[inline]
    fn add(self, k: f64) -> Aff {
        Aff([self.0[0] + k, self.0[1], self.0[2]])
    }
}

/// A `Jet` whose second derivative is kept as an affine function of (phi'', theta'') instead of
/// a number: every d2 in the chain rule is linear in the inputs' d2 with coefficients made of
/// values and first derivatives, so one pass gives what three evaluations at (0, 0), (1, 0),
/// (0, 1) gave before (and the fourth, at the solution, is `Aff::at`). Values, first
/// derivatives and the trigonometry are computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AJet {
    pub v: f64,
    pub d1: f64,
    pub d2: Aff,
}

impl From<Jet> for AJet {
    #[inline]
    fn from(j: Jet) -> Self {
        AJet { v: j.v, d1: j.d1, d2: Aff::constant(j.d2) }
    }
}

impl AJet {
    #[inline]
    pub fn new(v: f64, d1: f64, d2: Aff) -> Self {
        Self { v, d1, d2 }
    }
    #[inline]
    pub fn constant(v: f64) -> Self {
        Self { v, d1: 0.0, d2: Aff::constant(0.0) }
    }
    /// The time derivative, a first-order jet with an affine derivative.
    #[inline]
    pub fn derivative(self) -> DJet {
        DJet { v: self.d1, d1: self.d2 }
    }
    /// sin and cos of the signal together (one `sin_cos`).
    #[inline]
    pub fn sin_cos(self) -> (AJet, AJet) {
        self.sin_cos_with(self.v.sin_cos())
    }
    /// sin and cos of the signal given (sin v, cos v) of its value.
    #[inline]
    pub fn sin_cos_with(self, (s, c): (f64, f64)) -> (AJet, AJet) {
        let dd = self.d1 * self.d1;
        (
            AJet { v: s, d1: c * self.d1, d2: self.d2 * c + (-s * dd) },
            AJet { v: c, d1: -s * self.d1, d2: self.d2 * (-s) + (-c * dd) },
        )
    }
    /// As `Jet::guard_away_from_zero`.
    #[inline]
    pub fn guard_away_from_zero(self, floor: f64) -> Self {
        if self.v.abs() >= floor {
            self
        } else {
            Self { v: if self.v < 0.0 { -floor } else { floor }, ..self }
        }
    }
}

impl Add for AJet {
    type Output = AJet;
    #[inline]
    fn add(self, o: AJet) -> AJet {
        AJet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2)
    }
}
impl Sub for AJet {
    type Output = AJet;
    #[inline]
    fn sub(self, o: AJet) -> AJet {
        AJet::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2)
    }
}
impl Neg for AJet {
    type Output = AJet;
    #[inline]
    fn neg(self) -> AJet {
        self * -1.0
    }
}
impl Mul for AJet {
    type Output = AJet;
    #[inline]
    fn mul(self, o: AJet) -> AJet {
        AJet::new(self.v * o.v, self.d1 * o.v + self.v * o.d1, self.d2 * o.v + o.d2 * self.v + 2.0 * self.d1 * o.d1)
    }
}
impl Div for AJet {
    type Output = AJet;
    #[inline]
    fn div(self, o: AJet) -> AJet {
        let r = 1.0 / o.v;
        let h = self.v * r;
        let h1 = (self.d1 - h * o.d1) * r;
        let h2 = (self.d2 - o.d2 * h + (-2.0 * h1 * o.d1)) * r;
        AJet::new(h, h1, h2)
    }
}
impl Mul<f64> for AJet {
    type Output = AJet;
    #[inline]
    fn mul(self, k: f64) -> AJet {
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
impl Mul<Jet> for AJet {
    type Output = AJet;
    #[inline]
    fn mul(self, o: Jet) -> AJet {
        AJet::new(self.v * o.v, self.d1 * o.v + self.v * o.d1, self.d2 * o.v + o.d2 * self.v + 2.0 * self.d1 * o.d1)
    }
}

/// A `Jet` over an `AJet`: the same numbers as `AJet::from(self) / o` (a zero coefficient may
/// keep the other sign).
impl Div<AJet> for Jet {
    type Output = AJet;
    #[inline]
    fn div(self, o: AJet) -> AJet {
        let r = 1.0 / o.v;
        let h = self.v * r;
        let h1 = (self.d1 - h * o.d1) * r;
        // self.d2 - o.d2 h, with self.d2 on the constant term only: o.d2 (-h) + self.d2.
        let h2 = (o.d2 * -h + self.d2 + (-2.0 * h1 * o.d1)) * r;
        AJet::new(h, h1, h2)
    }
}

/// A first-order jet (value, d/dt) whose derivative is affine in (phi'', theta''): what
/// `AJet::derivative` gives, and what the chain's second virtual input phi2 is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DJet {
    pub v: f64,
    pub d1: Aff,
}

impl From<AJet> for DJet {
    #[inline]
    fn from(j: AJet) -> Self {
        DJet { v: j.v, d1: Aff::constant(j.d1) }
    }
}

impl Add for DJet {
    type Output = DJet;
    #[inline]
    fn add(self, o: DJet) -> DJet {
        DJet { v: self.v + o.v, d1: self.d1 + o.d1 }
    }
}
impl Sub for DJet {
    type Output = DJet;
    #[inline]
    fn sub(self, o: DJet) -> DJet {
        DJet { v: self.v - o.v, d1: self.d1 - o.d1 }
    }
}
impl Div<AJet> for DJet {
    type Output = DJet;
    /// Divides by a jet whose own derivative is a plain number (its d2 is not needed).
    #[inline]
    fn div(self, o: AJet) -> DJet {
        let r = 1.0 / o.v;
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
