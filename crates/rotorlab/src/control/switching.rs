//! The switching function sw(s) of the robust term Delta sw(s) (spec section 2): sgn for the
//! paper's BSC, sat(s / Phi) for the boundary-layer baseline. The fuzzy law (FBSC) lives in
//! `fbsc.rs`; the scenario form of all three, `SwitchingConfig`, in `backstepping.rs`.

/// A switching law; may keep state (a fuzzy law differentiates s).
pub trait Switching: Send {
    /// sw(s) for channel `ch` (0 z, 1 phi, 2 theta, 3 psi), given the control period.
    fn value(&mut self, ch: usize, s: f64, dt_s: f64) -> f64;

    /// This law as a stateless `Fixed` one, if it is one: a controller may then evaluate it
    /// itself (`Fixed::value`, the same numbers) instead of through the trait object.
    fn fixed(&self) -> Option<Fixed> {
        None
    }
}

/// The stateless laws, evaluated without a virtual call (four a backstepping update; in a
/// group of four in lanes sixteen calls a step, 2 % of a rigid-body flight).
#[derive(Debug, Clone, Copy)]
pub enum Fixed {
    /// sgn(s), as `Sgn`.
    Sgn,
    /// sat(s / Phi) with the width Phi per channel (z, phi, theta, psi), as `Sat`.
    Sat([f64; 4]),
}

impl Fixed {
    /// `Sgn::value` or `Sat::value`.
    #[inline(always)]
    pub fn value(&self, ch: usize, s: f64) -> f64 {
        match self {
            Fixed::Sgn => sgn(s),
            Fixed::Sat(boundary) => sat(s, boundary[ch]),
        }
    }
}

/// sgn with sgn(0) = 0 (`f64::signum` gives 1 at +0): on the surface a law does nothing.
#[inline(always)]
pub(crate) fn sgn(s: f64) -> f64 {
    if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The boundary layer's saturation: s / boundary, clamped to [-1, 1].
#[inline(always)]
pub(crate) fn sat(s: f64, boundary: f64) -> f64 {
    (s / boundary).clamp(-1.0, 1.0)
}

/// sgn with sgn(0) = 0.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sgn;

impl Switching for Sgn {
    #[inline]
    fn value(&mut self, _ch: usize, s: f64, _dt_s: f64) -> f64 {
        sgn(s)
    }

    fn fixed(&self) -> Option<Fixed> {
        Some(Fixed::Sgn)
    }
}

/// sat(s / Phi).
#[derive(Debug, Clone, Copy)]
pub struct Sat {
    /// Boundary-layer width Phi per channel (z, phi, theta, psi), in the units of the channel's
    /// sliding variable (m/s for z, rad/s for the others).
    pub boundary: [f64; 4],
}

impl Switching for Sat {
    #[inline]
    fn value(&mut self, ch: usize, s: f64, _dt_s: f64) -> f64 {
        sat(s, self.boundary[ch])
    }

    fn fixed(&self) -> Option<Fixed> {
        Some(Fixed::Sat(self.boundary))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a controller evaluates itself (`Fixed::value`) is the law's own `value`, bit for
    /// bit: signed zeros, NaN, infinities, tiny and huge surfaces, each channel's boundary
    /// (fails if `Sat` hands over another boundary or `Sgn` another sign of zero).
    #[test]
    fn fixed_laws_are_the_laws_themselves() {
        let boundary = [0.1, 0.25, 3.0, 1e-9];
        let laws: [(Box<dyn Switching>, &str); 2] = [(Box::new(Sgn), "sgn"), (Box::new(Sat { boundary }), "sat")];
        let mut surfaces = vec![0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 5e-324, -5e-324, 1e300];
        for k in 0..2_000 {
            let x = (k as f64 * 0.618_033_988_749_895).fract() - 0.5;
            surfaces.push(x * 10f64.powi(k % 13 - 6));
        }
        for (mut law, name) in laws {
            let fixed = law.fixed().unwrap_or_else(|| panic!("{name} is a fixed law"));
            for &s in &surfaces {
                for ch in 0..4 {
                    let (want, got) = (law.value(ch, s, 1e-3), fixed.value(ch, s));
                    assert_eq!(got.to_bits(), want.to_bits(), "{name} channel {ch} at s = {s:e}");
                }
            }
        }
    }
}
