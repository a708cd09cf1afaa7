//! FBSC: backstepping whose switching term uses the fuzzy boundary layer of spec section 3,
//! `sw(s) = F(U sat(s / Phi), U sat(tau_d s' / Phi)) / U_out`, with F the paper's 7x7 system (U = U_out = 0.6), Phi the boundary-layer width and tau_d a rate
//! scale per channel. s' is the backward difference of s over the control period (the change of
//! error a sampled fuzzy controller sees; 0 at the first sample). F is evaluated by
//! rotorlab-fuzzy's compiled path when the system fits it, by the general engine otherwise.

use super::switching::Switching;
use rotorlab_fuzzy::{format, CompiledGrid2, Engine, FuzzySystem};

/// The paper's system as shipped (crates/fuzzy/assets/abro2022_fbsc.fll).
pub const PAPER_FLL: &str = include_str!("../../../fuzzy/assets/abro2022_fbsc.fll");

/// Default boundary-layer widths Phi per channel (z, phi, theta, psi): kappa T Delta with the
/// sweep's kappa = 2 at T = 1 ms and Table 3's Delta (docs/reproduction.md). At another control
/// period scale them with T.
pub const DEFAULT_BOUNDARY: [f64; 4] = [0.0072, 0.0692, 0.05, 0.0692];
/// Default rate scale as a fraction rho of min(1/k, Phi/Delta) per channel (the sweep's 0.25;
/// rho >= 0.5 chatters at 10 ms).
pub const DEFAULT_RATE_FRACTION: f64 = 0.25;

// The compiled map stays inline: it is evaluated four times per control sample.
#[allow(clippy::large_enum_variant)]
enum Map {
    Compiled(CompiledGrid2),
    General(Box<Engine>),
}

/// The fuzzy boundary layer.
pub struct FuzzyBoundaryLayer {
    map: Map,
    in_scale: [f64; 2],
    /// 1 / Phi and tau_d / Phi per channel (Phi the boundary-layer width, tau_d the rate scale),
    /// 1 / U_out: the per-step divisions as products.
    inv_boundary: [f64; 4],
    rate_per_boundary_s: [f64; 4],
    inv_out_scale: f64,
    prev: [Option<f64>; 4],
    /// Low-pass time constant on s', s (0: none), and the filtered rates.
    rate_filter_s: f64,
    rate: [f64; 4],
}

/// Why a fuzzy switching law could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FbscError {
    /// The system could not be read or parsed, or its engine not built; the message says why.
    #[error("fuzzy system: {0}")]
    Fuzzy(String),
    /// The system does not have the shape of a boundary layer.
    #[error("fuzzy system `{name}`: {what}")]
    Shape {
        /// The system's name.
        name: String,
        /// What is wrong with its shape.
        what: String,
    },
}

/// Loads the paper's system, or a user's file (.fis, .fll, .fcl).
pub fn load_system(path: Option<&str>) -> Result<FuzzySystem, FbscError> {
    match path {
        None => format::parse(PAPER_FLL, format::Format::Fll).map_err(|e| FbscError::Fuzzy(e.to_string())),
        Some(p) => format::load(std::path::Path::new(p)).map_err(|e| FbscError::Fuzzy(e.to_string())),
    }
}

impl FuzzyBoundaryLayer {
    /// The layer of `sys`, with widths Phi and rate scales tau_d (s) per channel (z, phi, theta,
    /// psi); an error unless `sys` has two inputs (s, s') and one output, each on a symmetric range.
    pub fn new(sys: FuzzySystem, boundary: [f64; 4], rate_scale_s: [f64; 4]) -> Result<Self, FbscError> {
        let shape = |what: &str| FbscError::Shape { name: sys.name.clone(), what: what.to_string() };
        if sys.inputs.len() != 2 || sys.outputs.len() != 1 {
            return Err(shape("a boundary layer needs two inputs (s, s') and one output"));
        }
        let sym = |min: f64, max: f64| (min + max).abs() <= 1e-12 * max.abs() && max > 0.0;
        for v in sys.inputs.iter().chain(&sys.outputs) {
            if !sym(v.min, v.max) {
                return Err(shape(&format!("variable `{}` must have a symmetric range [-U, U]", v.name)));
            }
        }
        let in_scale = [sys.inputs[0].max, sys.inputs[1].max];
        let out_scale = sys.outputs[0].max;
        let map = match CompiledGrid2::compile(&sys) {
            Ok(c) => Map::Compiled(c),
            Err(_) => Map::General(Box::new(Engine::new(sys).map_err(|e| FbscError::Fuzzy(e.to_string()))?)),
        };
        Ok(Self {
            map,
            in_scale,
            inv_boundary: boundary.map(|p| 1.0 / p),
            rate_per_boundary_s: std::array::from_fn(|c| rate_scale_s[c] / boundary[c]),
            inv_out_scale: 1.0 / out_scale,
            prev: [None; 4],
            rate_filter_s: 0.0,
            rate: [0.0; 4],
        })
    }

    /// Filters s' with a first-order low-pass of time constant `tau_s` (0: none).
    pub fn with_rate_filter(mut self, tau_s: f64) -> Self {
        self.rate_filter_s = tau_s.max(0.0);
        self
    }

    /// True when the compiled fast path evaluates F.
    pub fn is_compiled(&self) -> bool {
        matches!(self.map, Map::Compiled(_))
    }

    /// F(U sat(s / Phi), U sat(tau_d s_dot / Phi)) / U_out for channel `ch`, without state.
    pub fn eval(&mut self, ch: usize, s: f64, s_dot: f64) -> f64 {
        let a = self.in_scale[0] * (s * self.inv_boundary[ch]).clamp(-1.0, 1.0);
        let b = self.in_scale[1] * (s_dot * self.rate_per_boundary_s[ch]).clamp(-1.0, 1.0);
        let f = match &mut self.map {
            Map::Compiled(c) => c.eval(a, b),
            Map::General(e) => e.evaluate1(&[a, b]).unwrap_or(f64::NAN),
        };
        (f * self.inv_out_scale).clamp(-1.0, 1.0)
    }
}

impl Switching for FuzzyBoundaryLayer {
    fn value(&mut self, ch: usize, s: f64, dt_s: f64) -> f64 {
        let raw = match self.prev[ch] {
            Some(p) if dt_s > 0.0 => (s - p) / dt_s,
            _ => 0.0,
        };
        self.prev[ch] = Some(s);
        let s_dot = if self.rate_filter_s > 0.0 {
            // Discrete first-order low-pass (backward Euler): stable for any step.
            self.rate[ch] += dt_s / (self.rate_filter_s + dt_s) * (raw - self.rate[ch]);
            self.rate[ch]
        } else {
            raw
        };
        self.eval(ch, s, s_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer() -> FuzzyBoundaryLayer {
        FuzzyBoundaryLayer::new(load_system(None).unwrap(), [0.1; 4], [0.01; 4]).unwrap()
    }

    #[test]
    fn the_shipped_system_takes_the_compiled_path() {
        assert!(layer().is_compiled());
    }

    #[test]
    fn switching_function_is_odd_bounded_and_continuous() {
        let mut l = layer();
        let n = 400;
        let mut prev_row: Option<Vec<f64>> = None;
        // s over +-3 Phi, s' over +-3 Phi / tau_d: beyond the layer on both axes.
        let (smax, dmax) = (0.3, 30.0);
        let (hs, hd) = (2.0 * smax / n as f64, 2.0 * dmax / n as f64);
        for i in 0..=n {
            let s = -smax + hs * i as f64;
            let mut row = Vec::with_capacity(n + 1);
            for j in 0..=n {
                let d = -dmax + hd * j as f64;
                let v = l.eval(0, s, d);
                assert!(v.abs() <= 1.0, "|sw| <= 1 at ({s}, {d})");
                assert!((v + l.eval(0, -s, -d)).abs() < 1e-12, "odd at ({s}, {d})");
                row.push(v);
            }
            // Continuity: neighbouring samples differ by at most the map's Lipschitz bound times
            // the step (F has slope 1 in each input: (1/Phi) hs + (tau_d/Phi) hd, both 0.0075 here).
            for j in 1..=n {
                assert!((row[j] - row[j - 1]).abs() <= 0.01 / 0.1 * hd * 1.0001 + 1e-12);
            }
            if let Some(p) = &prev_row {
                for j in 0..=n {
                    assert!((row[j] - p[j]).abs() <= hs / 0.1 * 1.0001 + 1e-12);
                }
            }
            prev_row = Some(row);
        }
        // Saturates to sgn far outside the layer, and is linear at the centre.
        assert_eq!(l.eval(0, 10.0, 0.0), 1.0);
        assert_eq!(l.eval(0, -10.0, 0.0), -1.0);
        assert!((l.eval(0, 0.02, 0.0) - 0.2).abs() < 1e-12);
    }
}
