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
}
