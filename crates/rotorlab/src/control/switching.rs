//! The switching function sw(s) of the robust term Delta sw(s) (spec section 2): sgn for the
//! paper's BSC, sat(s / Phi) for the boundary-layer baseline.

use serde::{Deserialize, Serialize};

/// Scenario form of the switching function. Channels are ordered (z, phi, theta, psi).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SwitchingConfig {
    /// sgn(s): the paper's BSC (discontinuous; chatters when sampled).
    #[default]
    Sgn,
    /// sat(s / Phi) with a boundary-layer width Phi per channel.
    Sat {
        #[serde(default = "default_boundary")]
        boundary: [f64; 4],
    },
}

/// Boundary-layer widths of the sat baseline, per channel (z, phi, theta, psi).
pub fn default_boundary() -> [f64; 4] {
    [0.1, 0.1, 0.1, 0.1]
}

impl SwitchingConfig {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if let SwitchingConfig::Sat { boundary } = self {
            for b in boundary {
                if !(b.is_finite() && *b > 0.0) {
                    return Err((
                        "boundary",
                        format!("{b} must be a positive width (one per channel z, phi, theta, psi)"),
                    ));
                }
            }
        }
        Ok(())
    }
}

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

impl SwitchingConfig {
    pub fn build(&self) -> Box<dyn Switching> {
        match self {
            SwitchingConfig::Sgn => Box::new(Sgn),
            SwitchingConfig::Sat { boundary } => Box::new(Sat { boundary: *boundary }),
        }
    }
}
