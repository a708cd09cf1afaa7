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
    /// FBSC: the fuzzy boundary layer F(U sat(s/Phi), U sat(tau_d s'/Phi)) / U (spec section 3).
    Fuzzy {
        /// Boundary-layer width Phi per channel (z, phi, theta, psi).
        #[serde(default = "default_boundary")]
        boundary: [f64; 4],
        /// Rate scale tau_d per channel, s; absent means rho / k per channel with the default rho
        /// (k = k_z, k3, k7, k_psi), which keeps tau_d k < 1.
        #[serde(default)]
        rate_scale_s: Option<[f64; 4]>,
        /// A fuzzy system file (.fis, .fll, .fcl) with two inputs and one output on symmetric
        /// ranges; absent means the paper's 7x7 system as shipped. Relative to the working folder.
        #[serde(default)]
        system: Option<String>,
        /// Time constant of a first-order low-pass filter on s' (the backward difference), s; 0
        /// (default, the paper's FBSC as we read it): no filter. Sensor noise reaches s' amplified
        /// by 1/T; the filter trades that for lag.
        #[serde(default)]
        rate_filter_s: f64,
    },
}

/// Boundary-layer widths Phi per channel (z, phi, theta, psi): FBSC's defaults (kappa T Delta at
/// 1 ms, `control::fbsc::DEFAULT_BOUNDARY`), for BSC-sat too so the two compare like for like.
pub fn default_boundary() -> [f64; 4] {
    crate::control::fbsc::DEFAULT_BOUNDARY
}

impl SwitchingConfig {
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let boundary = match self {
            SwitchingConfig::Sgn => return Ok(()),
            SwitchingConfig::Sat { boundary } | SwitchingConfig::Fuzzy { boundary, .. } => boundary,
        };
        for b in boundary {
            if !(b.is_finite() && *b > 0.0) {
                return Err(("boundary", format!("{b} must be a positive width (one per channel z, phi, theta, psi)")));
            }
        }
        if let SwitchingConfig::Fuzzy { rate_filter_s, .. } = self {
            if !(rate_filter_s.is_finite() && *rate_filter_s >= 0.0) {
                return Err(("rate_filter_s", format!("{rate_filter_s} must be >= 0 s (0: no filter)")));
            }
        }
        if let SwitchingConfig::Fuzzy { rate_scale_s: Some(r), .. } = self {
            for t in r {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(("rate_scale_s", format!("{t} must be >= 0 s (one per channel z, phi, theta, psi)")));
                }
            }
        }
        Ok(())
    }

    /// The rate scales tau_d per channel for the surface gains k = (k_z, k3, k7, k_psi) and the
    /// switching gains Delta (z, phi, theta, psi), checking both stability limits of the layer:
    /// - tau_d k < 1 (spec section 3: with s' ~ -k s the layer's slope is (1 - tau_d k)/Phi);
    /// - tau_d Delta / Phi < 1 (ours: sampled, s' is the backward difference, and the switching
    ///   term itself moves s by T Delta sw per period; the loop s[n+1] = (1 - a - b) s[n] + b s[n-1]
    ///   with b = tau_d Delta / Phi has a root outside the unit circle once b > 1).
    ///
    /// Absent `rate_scale_s` means tau_d = rho min(1/k, Phi/Delta) with the default rho.
    pub fn rate_scales(&self, k: [f64; 4], delta: [f64; 4]) -> Result<[f64; 4], (&'static str, String)> {
        let SwitchingConfig::Fuzzy { rate_scale_s, boundary, .. } = self else { return Ok([0.0; 4]) };
        let rho = crate::control::fbsc::DEFAULT_RATE_FRACTION;
        let tau = rate_scale_s.unwrap_or(std::array::from_fn(|c| {
            let by_delta = if delta[c] > 0.0 { boundary[c] / delta[c] } else { f64::INFINITY };
            rho * (1.0 / k[c]).min(by_delta)
        }));
        for c in 0..4 {
            let ch = ["z", "phi", "theta", "psi"][c];
            let t = tau[c];
            if t * k[c] >= 1.0 {
                return Err((
                    "rate_scale_s",
                    format!("channel {ch}: tau_d k = {t} x {} = {:.3} must stay below 1 (with s' ~ -k s the layer's slope is (1 - tau_d k)/Phi)", k[c], t * k[c]),
                ));
            }
            if t * delta[c] / boundary[c] >= 1.0 {
                return Err((
                    "rate_scale_s",
                    format!(
                        "channel {ch}: tau_d Delta / Phi = {t} x {} / {} = {:.3} must stay below 1 (the sampled rate term then feeds the switching back on itself and chatters)",
                        delta[c],
                        boundary[c],
                        t * delta[c] / boundary[c]
                    ),
                ));
            }
        }
        Ok(tau)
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
    /// Builds the law; `k` and `delta` are the surface and switching gains per channel, for the
    /// fuzzy rate scales.
    pub fn build(&self, k: [f64; 4], delta: [f64; 4]) -> Result<Box<dyn Switching>, String> {
        Ok(match self {
            SwitchingConfig::Sgn => Box::new(Sgn),
            SwitchingConfig::Sat { boundary } => Box::new(Sat { boundary: *boundary }),
            SwitchingConfig::Fuzzy { boundary, system, rate_filter_s, .. } => {
                let tau = self.rate_scales(k, delta).map_err(|(_, m)| m)?;
                let sys = crate::control::fbsc::load_system(system.as_deref()).map_err(|e| e.to_string())?;
                let layer =
                    crate::control::fbsc::FuzzyBoundaryLayer::new(sys, *boundary, tau).map_err(|e| e.to_string())?;
                Box::new(layer.with_rate_filter(*rate_filter_s))
            }
        })
    }
}
