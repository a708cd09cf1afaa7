//! The switching function sw(s) of the robust term Delta sw(s) (spec section 2): sgn for the
//! paper's BSC, sat(s / Phi) for the boundary-layer baseline. The fuzzy law (FBSC) lives in
//! `fbsc.rs`; the scenario form of all three, `SwitchingConfig`, in `backstepping.rs`.

/// A switching law; may keep state (a fuzzy law differentiates s).
pub trait Switching: Send {
    /// sw(s) for channel `ch` (0 z, 1 phi, 2 theta, 3 psi), given the control period.
    fn value(&mut self, ch: usize, s: f64, dt_s: f64) -> f64;
}

/// sgn with sgn(0) = 0.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sgn;

impl Switching for Sgn {
    #[inline]
    fn value(&mut self, _ch: usize, s: f64, _dt_s: f64) -> f64 {
        if s > 0.0 {
            1.0
        } else if s < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
}

/// sat(s / Phi).
#[derive(Debug, Clone, Copy)]
pub struct Sat {
    pub boundary: [f64; 4],
}

impl Switching for Sat {
    #[inline]
    fn value(&mut self, ch: usize, s: f64, _dt_s: f64) -> f64 {
        (s / self.boundary[ch]).clamp(-1.0, 1.0)
    }
}
