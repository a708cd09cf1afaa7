//! Wind: constant, ramp, the discrete (1 - cos) gust, and Dryden turbulence (MIL-F-8785C low
//! altitude form). World frame, m/s. Wind acts through the air-relative velocity: drag on the
//! rigid body, an equivalent force on the paper model (see `Environment`).

use nalgebra::{Matrix2, Matrix4, Vector2};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// One wind entry. Scenario key `[[disturbance.wind]]` with `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum WindConfig {
    /// A constant wind from `start_s` to `end_s` (absent: to the end).
    Constant {
        /// Wind velocity, world frame, m/s.
        velocity_mps: [f64; 3],
        /// Start, s.
        #[serde(default)]
        start_s: f64,
        /// End, s; absent: the whole flight.
        #[serde(default)]
        end_s: Option<f64>,
    },
    /// A ramp from zero at `start_s` to `velocity_mps` at `start_s + ramp_s`, held after (a step if
    /// `ramp_s` = 0).
    Ramp {
        /// Final wind velocity, world frame, m/s.
        velocity_mps: [f64; 3],
        /// Start of the ramp, s.
        #[serde(default)]
        start_s: f64,
        /// Duration of the ramp, s.
        #[serde(default)]
        ramp_s: f64,
    },
    /// The discrete gust of MIL-F-8785C: v = peak (1 - cos(2 pi (t - start) / length)) / 2 over
    /// `length_s`.
    Gust {
        /// Peak wind velocity, world frame, m/s.
        peak_mps: [f64; 3],
        /// Start of the gust, s.
        start_s: f64,
        /// Duration of the gust, s.
        length_s: f64,
    },
    /// Dryden turbulence about a mean wind (MIL-F-8785C / MIL-HDBK-1797, low altitude): intensity
    /// from the wind speed at 20 ft, scale lengths from the altitude, forming filters driven by
    /// seeded white noise, held over each control period.
    Dryden {
        /// Mean wind, m/s (also sets the turbulence axes: u along its horizontal direction).
        #[serde(default)]
        mean_mps: [f64; 3],
        /// Wind speed at 20 ft (6.1 m), m/s: sigma_w = 0.1 W20.
        w20_mps: f64,
        /// Altitude used for the scale lengths, m (clamped to [3 m, 304.8 m]).
        #[serde(default = "ten")]
        altitude_m: f64,
        /// Start of the turbulence, s.
        #[serde(default)]
        start_s: f64,
    },
}

fn ten() -> f64 {
    10.0
}

impl WindConfig {
    /// Range checks; keys relative to the entry.
    pub fn validate(&self) -> Result<(), crate::error::FieldError> {
        let fin = |k: &'static str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(crate::error::FieldError::new(k, format!("{v:?} must be finite")))
            }
        };
        match self {
            WindConfig::Constant { velocity_mps, start_s, end_s } => {
                fin("velocity_mps", velocity_mps)?;
                fin("start_s", &[*start_s])?;
                if let Some(e) = end_s {
                    if !(e.is_finite() && e >= start_s) {
                        return Err(crate::error::FieldError::new(
                            "end_s",
                            format!("{e} must be finite and not before start_s"),
                        ));
                    }
                }
            }
            WindConfig::Ramp { velocity_mps, start_s, ramp_s } => {
                fin("velocity_mps", velocity_mps)?;
                fin("start_s", &[*start_s])?;
                if !(ramp_s.is_finite() && *ramp_s >= 0.0) {
                    return Err(crate::error::FieldError::new("ramp_s", format!("{ramp_s} must be >= 0")));
                }
            }
            WindConfig::Gust { peak_mps, start_s, length_s } => {
                fin("peak_mps", peak_mps)?;
                fin("start_s", &[*start_s])?;
                if !(length_s.is_finite() && *length_s > 0.0) {
                    return Err(crate::error::FieldError::new("length_s", format!("{length_s} must be > 0")));
                }
            }
            WindConfig::Dryden { mean_mps, w20_mps, altitude_m, start_s } => {
                fin("mean_mps", mean_mps)?;
                fin("start_s", &[*start_s])?;
                if !(w20_mps.is_finite() && *w20_mps >= 0.0) {
                    return Err(crate::error::FieldError::new("w20_mps", format!("{w20_mps} must be >= 0")));
                }
                if !(altitude_m.is_finite() && *altitude_m > 0.0) {
                    return Err(crate::error::FieldError::new("altitude_m", format!("{altitude_m} must be > 0")));
                }
            }
        }
        Ok(())
    }

    /// The deterministic part of this entry at time t.
    pub fn deterministic(&self, t: f64) -> [f64; 3] {
        match self {
            WindConfig::Constant { velocity_mps, start_s, end_s } => {
                if t >= *start_s && end_s.is_none_or(|e| t < e) {
                    *velocity_mps
                } else {
                    [0.0; 3]
                }
            }
            WindConfig::Ramp { velocity_mps, start_s, ramp_s } => {
                let f = if t < *start_s {
                    0.0
                } else if *ramp_s <= 0.0 {
                    1.0
                } else {
                    ((t - start_s) / ramp_s).min(1.0)
                };
                velocity_mps.map(|v| v * f)
            }
            WindConfig::Gust { peak_mps, start_s, length_s } => {
                if t < *start_s || t > start_s + length_s {
                    [0.0; 3]
                } else {
                    let f = 0.5 * (1.0 - (2.0 * std::f64::consts::PI * (t - start_s) / length_s).cos());
                    peak_mps.map(|v| v * f)
                }
            }
            WindConfig::Dryden { mean_mps, start_s, .. } => {
                if t >= *start_s {
                    *mean_mps
                } else {
                    [0.0; 3]
                }
            }
        }
    }
}

const FT: f64 = 0.3048;

/// Dryden parameters at altitude h (MIL-F-8785C low altitude, h in ft inside):
/// L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2; sigma_w = 0.1 W20,
/// sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4. Returns ((sigma_u, sigma_v, sigma_w)
/// m/s, (L_u, L_v, L_w) m).
pub fn dryden_parameters(w20_mps: f64, altitude_m: f64) -> ([f64; 3], [f64; 3]) {
    let h = (altitude_m / FT).clamp(10.0, 1000.0);
    let k = 0.177 + 0.000823 * h;
    let lw = h * FT;
    let lu = h / k.powf(1.2) * FT;
    let sw = 0.1 * w20_mps;
    let su = sw / k.powf(0.4);
    ([su, su, sw], [lu, lu, lw])
}

/// One axis of the forming filter, discretised exactly at the control period, its gain scaled so
/// that the output variance is sigma^2.
#[derive(Debug, Clone)]
pub struct FormingFilter {
    a: Matrix2<f64>,
    /// Cholesky factor of the discrete process-noise covariance.
    l: Matrix2<f64>,
    c: Vector2<f64>,
    x: Vector2<f64>,
}

impl FormingFilter {
    /// `second_order`: the v/w filter (1 + sqrt(3) tau s) / (1 + tau s)^2; else the u filter
    /// 1 / (1 + tau s). tau = L / V.
    pub fn new(sigma: f64, tau: f64, dt: f64, second_order: bool) -> Self {
        let tau = tau.max(1e-6);
        // Continuous state space with unit white noise on the last state.
        let (ac, b, c) = if second_order {
            (
                Matrix2::new(0.0, 1.0, -1.0 / (tau * tau), -2.0 / tau),
                Vector2::new(0.0, 1.0 / (tau * tau)),
                Vector2::new(1.0, 3f64.sqrt() * tau),
            )
        } else {
            (Matrix2::new(-1.0 / tau, 0.0, 0.0, -1.0), Vector2::new(1.0 / tau, 0.0), Vector2::new(1.0, 0.0))
        };
        // Van Loan: exp([[-A, B B^T], [0, A^T]] dt) = [[., F12], [0, F22]]; Ad = F22^T, Q = Ad F12.
        let bbt = b * b.transpose();
        let mut m = Matrix4::zeros();
        m.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-ac));
        m.fixed_view_mut::<2, 2>(0, 2).copy_from(&bbt);
        m.fixed_view_mut::<2, 2>(2, 2).copy_from(&ac.transpose());
        let e = (m * dt).exp();
        let ad = e.fixed_view::<2, 2>(2, 2).transpose();
        let q = ad * e.fixed_view::<2, 2>(0, 2);
        let q = 0.5 * (q + q.transpose()) + Matrix2::identity() * 1e-300;
        // Steady covariance P = Ad P Ad^T + Q by doubling.
        let (mut p, mut a_k) = (q, ad);
        for _ in 0..64 {
            p += a_k * p * a_k.transpose();
            a_k *= a_k;
            if a_k.norm() < 1e-18 {
                break;
            }
        }
        let var = (c.transpose() * p * c)[0].max(1e-300);
        let scale = sigma / var.sqrt();
        let l = q.cholesky().map(|ch| ch.l()).unwrap_or_else(|| {
            Matrix2::from_diagonal(&Vector2::new(q[(0, 0)].max(0.0).sqrt(), q[(1, 1)].max(0.0).sqrt()))
        });
        Self { a: ad, l, c: c * scale, x: Vector2::zeros() }
    }

    /// Starts in the stationary distribution (no warm-up transient).
    pub fn start(&mut self, rng: &mut ChaCha8Rng) {
        for _ in 0..2000 {
            self.step(rng);
        }
    }

    /// One control period: the new output.
    pub fn step(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        let n = Vector2::new(rng.sample::<f64, _>(StandardNormal), rng.sample::<f64, _>(StandardNormal));
        self.x = self.a * self.x + self.l * n;
        self.c.dot(&self.x)
    }
}

/// The runtime state of one Dryden entry.
#[derive(Debug, Clone)]
pub struct Dryden {
    filters: [FormingFilter; 3],
    /// Unit vectors of the turbulence axes u, v (horizontal) and w (up), world frame.
    axes: [[f64; 3]; 3],
    /// Start of the turbulence, s.
    pub start_s: f64,
    /// The output held over the current control period, world frame, m/s.
    pub held: [f64; 3],
}

impl Dryden {
    /// V is the mean wind speed, at least 1 m/s (Taylor's frozen-turbulence hypothesis needs a
    /// carrier speed; a hovering vehicle has none of its own).
    pub fn new(mean_mps: [f64; 3], w20_mps: f64, altitude_m: f64, start_s: f64, dt: f64, rng: &mut ChaCha8Rng) -> Self {
        let (sigma, l) = dryden_parameters(w20_mps, altitude_m);
        let speed = (mean_mps[0].powi(2) + mean_mps[1].powi(2) + mean_mps[2].powi(2)).sqrt().max(1.0);
        let h = (mean_mps[0].powi(2) + mean_mps[1].powi(2)).sqrt();
        let u = if h > 1e-9 { [mean_mps[0] / h, mean_mps[1] / h, 0.0] } else { [1.0, 0.0, 0.0] };
        let v = [-u[1], u[0], 0.0];
        let mut filters = [
            FormingFilter::new(sigma[0], l[0] / speed, dt, false),
            FormingFilter::new(sigma[1], l[1] / speed, dt, true),
            FormingFilter::new(sigma[2], l[2] / speed, dt, true),
        ];
        for f in &mut filters {
            f.start(rng);
        }
        Self { filters, axes: [u, v, [0.0, 0.0, 1.0]], start_s, held: [0.0; 3] }
    }

    /// Advances one control period from t and holds the new turbulence.
    pub fn step(&mut self, t: f64, rng: &mut ChaCha8Rng) {
        let g = [self.filters[0].step(rng), self.filters[1].step(rng), self.filters[2].step(rng)];
        self.held = if t >= self.start_s {
            std::array::from_fn(|i| g[0] * self.axes[0][i] + g[1] * self.axes[1][i] + g[2] * self.axes[2][i])
        } else {
            [0.0; 3]
        };
    }

    /// Turbulence components along (u, v, w) of the held value (tests).
    pub fn components(&self) -> [f64; 3] {
        let d = |a: &[f64; 3]| a[0] * self.held[0] + a[1] * self.held[1] + a[2] * self.held[2];
        [d(&self.axes[0]), d(&self.axes[1]), d(&self.axes[2])]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn deterministic_shapes() {
        let g = WindConfig::Gust { peak_mps: [4.0, 0.0, 0.0], start_s: 1.0, length_s: 2.0 };
        assert_eq!(g.deterministic(0.5), [0.0; 3]);
        assert!((g.deterministic(2.0)[0] - 4.0).abs() < 1e-12);
        assert!((g.deterministic(1.5)[0] - 2.0).abs() < 1e-12);
        let r = WindConfig::Ramp { velocity_mps: [0.0, 2.0, 0.0], start_s: 1.0, ramp_s: 4.0 };
        assert_eq!(r.deterministic(3.0), [0.0, 1.0, 0.0]);
        assert_eq!(r.deterministic(9.0), [0.0, 2.0, 0.0]);
    }

    /// Variance and autocorrelation of each axis against the Dryden forms over a long seeded run:
    /// u is first order, R(xi) = sigma^2 e^(-xi/L); v and w have R(xi) = sigma^2 (1 - xi/(2L)) e^(-xi/L).
    #[test]
    fn dryden_variance_and_spectrum_shape() {
        let dt = 0.01;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (sigma, l) = dryden_parameters(8.0, 10.0);
        // A carrier speed at which the longest scale (L_u = 67 m at 10 m altitude) lasts 3.4 s,
        // so that 10,000 s hold about 3000 correlation times (estimator error about 0.03).
        let speed = 20.0;
        let mut d = Dryden::new([speed, 0.0, 0.0], 8.0, 10.0, 0.0, dt, &mut rng);
        let n = 1_000_000;
        let mut xs = vec![[0.0; 3]; n];
        for (k, x) in xs.iter_mut().enumerate() {
            d.step(k as f64 * dt, &mut rng);
            *x = d.components();
        }
        for axis in 0..3 {
            let mean = xs.iter().map(|x| x[axis]).sum::<f64>() / n as f64;
            let var = xs.iter().map(|x| (x[axis] - mean).powi(2)).sum::<f64>() / n as f64;
            // Sampling error of a variance estimate over T / tau independent stretches: a few %.
            assert!(
                (var / sigma[axis].powi(2) - 1.0).abs() < 0.06,
                "axis {axis}: variance {var} vs {}",
                sigma[axis].powi(2)
            );
            let tau = l[axis] / speed;
            for frac in [0.5, 1.0, 2.0] {
                let lag = (frac * tau / dt).round() as usize;
                let r = (0..n - lag).map(|k| (xs[k][axis] - mean) * (xs[k + lag][axis] - mean)).sum::<f64>()
                    / (n - lag) as f64
                    / var;
                let xi = lag as f64 * dt / tau;
                let want = if axis == 0 { (-xi).exp() } else { (1.0 - xi / 2.0) * (-xi).exp() };
                assert!((r - want).abs() < 0.06, "axis {axis} lag {frac} tau: rho {r} vs Dryden {want}");
            }
        }
    }
}
