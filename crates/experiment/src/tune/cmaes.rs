//! CMA-ES with restarts of increasing population (IPOP) and box bounds, written for rotorlab
//! (Hansen, "The CMA Evolution Strategy: A Tutorial", arXiv:1604.00772, 2016, section B;
//! Auger and Hansen, "A restart CMA evolution strategy with increasing population size", CEC
//! 2005). It optimises in the unit cube; a candidate outside it is mirrored back (so bounds are
//! never violated) and the mirrored point is what is evaluated and what the update learns from.
//!
//! Determinism: every random draw of generation g of restart r comes from a ChaCha stream seeded by
//! (seed, r, g), so the history is a function of the seed alone, a checkpoint needs no RNG state,
//! and a resumed run continues exactly.

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Settings of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesSettings {
    /// Dimension n.
    pub dim: usize,
    /// Starting mean in the unit cube.
    pub x0: Vec<f64>,
    /// Initial step size, in units of the cube (0.3: a third of each range).
    pub sigma0: f64,
    /// Total evaluations.
    pub budget: usize,
    /// Seed of the sampling.
    pub seed: u64,
    /// Population of the first run; absent: 4 + floor(3 ln n). IPOP doubles it at each restart.
    pub lambda0: Option<usize>,
    /// A restart happens when the best of a generation has not improved by more than this
    /// (relative) over `stall_generations`, or sigma falls below `min_sigma`.
    pub tol_fun: f64,
    /// Generations without improvement that trigger a restart.
    pub stall_generations: usize,
    /// Step size below which a restart happens.
    pub min_sigma: f64,
}

impl CmaesSettings {
    /// Settings for `x0`, `budget` and `seed`, the rest at their defaults (sigma0 0.3, tol_fun 1e-12,
    /// 30 stall generations, min_sigma 1e-10, lambda0 from n).
    pub fn new(x0: Vec<f64>, budget: usize, seed: u64) -> Self {
        Self {
            dim: x0.len(),
            x0,
            sigma0: 0.3,
            budget,
            seed,
            lambda0: None,
            tol_fun: 1e-12,
            stall_generations: 30,
            min_sigma: 1e-10,
        }
    }
}

/// The state of one run between generations: everything a checkpoint needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CmaesState {
    /// The run's settings.
    pub settings: CmaesSettings,
    /// Restarts so far (0 in the first run).
    pub restart: usize,
    /// Generation within the current restart.
    pub generation: usize,
    /// Evaluations so far, over all restarts.
    pub evaluations: usize,
    /// Population of the current restart.
    pub lambda: usize,
    /// Distribution mean, unit cube.
    pub mean: Vec<f64>,
    /// Step size, in units of the cube.
    pub sigma: f64,
    /// Covariance, row-major n x n.
    pub cov: Vec<f64>,
    /// Evolution path of the step size.
    pub p_sigma: Vec<f64>,
    /// Evolution path of the covariance.
    pub p_c: Vec<f64>,
    /// Best point and value over all restarts.
    pub best_x: Vec<f64>,
    /// Value at `best_x`.
    pub best_f: f64,
    /// Best value of each recent generation of this restart (stall detection).
    pub recent_best: Vec<f64>,
}

/// Mirrors a coordinate into [0, 1] (a triangle wave of period 2).
pub fn mirror(v: f64) -> f64 {
    if !v.is_finite() {
        return 0.5;
    }
    let r = v.rem_euclid(2.0);
    if r > 1.0 {
        2.0 - r
    } else {
        r
    }
}

struct Weights {
    mu: usize,
    w: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
}

fn weights(n: usize, lambda: usize) -> Weights {
    let nf = n as f64;
    let mu = lambda / 2;
    let raw: Vec<f64> = (0..mu).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln()).collect();
    let s: f64 = raw.iter().sum();
    let w: Vec<f64> = raw.iter().map(|x| x / s).collect();
    let mu_eff = 1.0 / w.iter().map(|x| x * x).sum::<f64>();
    let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
    let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
    let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
    let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
    let c_mu = (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
    let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
    Weights { mu, w, mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n }
}

impl CmaesState {
    /// A fresh run.
    pub fn new(settings: CmaesSettings) -> Self {
        let n = settings.dim;
        let lambda = settings.lambda0.unwrap_or(4 + (3.0 * (n as f64).ln()).floor() as usize).max(4);
        let mut s = Self {
            restart: 0,
            generation: 0,
            evaluations: 0,
            lambda,
            mean: settings.x0.iter().map(|v| mirror(*v)).collect(),
            sigma: settings.sigma0,
            cov: identity(n),
            p_sigma: vec![0.0; n],
            p_c: vec![0.0; n],
            best_x: settings.x0.iter().map(|v| mirror(*v)).collect(),
            best_f: f64::INFINITY,
            recent_best: Vec::new(),
            settings,
        };
        s.sigma = s.settings.sigma0;
        s
    }

    /// Checks a state read back (a checkpoint) against the settings this run would start with:
    /// the same settings, every vector and matrix of the dimension, every number finite and in
    /// its range, the evaluations within the budget. A state that fails is refused, never used
    /// (a wrong length would panic in nalgebra; a budget of 1e12 would run for ever).
    pub fn check(&self, expected: &CmaesSettings) -> Result<(), String> {
        if &self.settings != expected {
            return Err("its settings (dimension, start, step, budget, seed) are not this spec's".into());
        }
        let n = expected.dim;
        let vecs: [(&str, &Vec<f64>, usize); 5] = [
            ("mean", &self.mean, n),
            ("cov", &self.cov, n * n),
            ("p_sigma", &self.p_sigma, n),
            ("p_c", &self.p_c, n),
            ("best_x", &self.best_x, n),
        ];
        for (name, v, len) in vecs {
            if v.len() != len {
                return Err(format!("`state.{name}` has {} entries where dimension {n} needs {len}", v.len()));
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(format!("`state.{name}` holds a number that is not finite"));
            }
        }
        if (0..n).any(|i| (0..n).any(|j| self.cov[i * n + j] != self.cov[j * n + i])) {
            return Err("`state.cov` is not symmetric".into());
        }
        if (0..n).any(|i| self.cov[i * n + i] <= 0.0) {
            return Err("`state.cov` has a diagonal entry <= 0".into());
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(format!("`state.sigma` = {}: must be finite and > 0", self.sigma));
        }
        if self.best_f.is_nan() {
            return Err("`state.best_f` is NaN".into());
        }
        if self.evaluations > expected.budget {
            return Err(format!("`state.evaluations` = {} exceeds the budget {}", self.evaluations, expected.budget));
        }
        // IPOP doubles the population at each restart: lambda = lambda0 2^restart exactly, and a
        // restart needs at least one generation (so at most one per evaluation, and < 64).
        let lambda0 = CmaesState::new(expected.clone()).lambda;
        let want = (self.restart < 64).then(|| lambda0.checked_mul(1 << self.restart)).flatten();
        if self.restart > self.evaluations || want != Some(self.lambda) {
            return Err(format!(
                "`state.lambda` = {} with `state.restart` = {}: IPOP gives {lambda0} x 2^restart",
                self.lambda, self.restart
            ));
        }
        if self.recent_best.len() > expected.stall_generations + 1 || self.recent_best.iter().any(|v| v.is_nan()) {
            return Err("`state.recent_best` is longer than the stall window or holds NaN".into());
        }
        Ok(())
    }

    /// True when the budget is spent.
    pub fn done(&self) -> bool {
        self.evaluations >= self.settings.budget
    }

    /// The candidates of the next generation (in the unit cube; at most the budget left), with
    /// the steps that drew them (for `tell`).
    pub fn ask(&self) -> (Vec<Vec<f64>>, Vec<DVector<f64>>) {
        let n = self.settings.dim;
        let lambda = self.lambda.min(self.settings.budget - self.evaluations).max(1);
        let seed = self.settings.seed
            ^ (self.restart as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (self.generation as u64).wrapping_mul(0xD1B5_4A32_D192_ED03).rotate_left(29);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (b, d) = self.eigen();
        let mut xs = Vec::with_capacity(lambda);
        let mut ys = Vec::with_capacity(lambda);
        for _ in 0..lambda {
            let z = DVector::<f64>::from_fn(n, |_, _| StandardNormal.sample(&mut rng));
            let y = &b * DVector::from_fn(n, |i, _| d[i] * z[i]);
            let x: Vec<f64> = (0..n).map(|i| mirror(self.mean[i] + self.sigma * y[i])).collect();
            xs.push(x);
            ys.push(y);
        }
        (xs, ys)
    }

    fn eigen(&self) -> (DMatrix<f64>, Vec<f64>) {
        let n = self.settings.dim;
        let c = DMatrix::from_row_slice(n, n, &self.cov);
        let e = SymmetricEigen::new(c);
        let d = e.eigenvalues.iter().map(|v| v.max(1e-300).sqrt()).collect();
        (e.eigenvectors, d)
    }

    /// Updates with the values `f` of the candidates `xs` (as returned by `ask`, possibly mirrored);
    /// restarts with a doubled population when the run has converged or stalled.
    pub fn tell(&mut self, xs: &[Vec<f64>], f: &[f64]) {
        let n = self.settings.dim;
        self.evaluations += xs.len();
        let mut order: Vec<usize> = (0..xs.len()).collect();
        order.sort_by(|a, b| f[*a].total_cmp(&f[*b]).then(a.cmp(b)));
        if f[order[0]] < self.best_f {
            self.best_f = f[order[0]];
            self.best_x = xs[order[0]].clone();
        }
        self.recent_best.push(f[order[0]]);
        // A short generation (the budget's tail) only records its candidates.
        if xs.len() < self.lambda {
            self.generation += 1;
            return;
        }
        let wt = weights(n, self.lambda);
        let old = DVector::from_vec(self.mean.clone());
        // The steps of the mirrored points: what was evaluated is what the update learns from.
        let steps: Vec<DVector<f64>> =
            order[..wt.mu].iter().map(|&k| (DVector::from_vec(xs[k].clone()) - &old) / self.sigma).collect();
        let y_w = steps.iter().zip(&wt.w).fold(DVector::zeros(n), |acc, (y, w)| acc + y * *w);
        let mean = &old + &y_w * self.sigma;
        let (b, d) = self.eigen();
        // C^(-1/2) y_w = B D^-1 B^T y_w
        let bt_y = b.transpose() * &y_w;
        let c_inv_half_y = &b * DVector::from_fn(n, |i, _| bt_y[i] / d[i]);
        let p_sigma = DVector::from_vec(self.p_sigma.clone()) * (1.0 - wt.c_sigma)
            + c_inv_half_y * (wt.c_sigma * (2.0 - wt.c_sigma) * wt.mu_eff).sqrt();
        let gen = (self.generation + 1) as f64;
        let ps_norm = p_sigma.norm();
        let h_sigma =
            ps_norm / (1.0 - (1.0 - wt.c_sigma).powf(2.0 * gen)).sqrt() / wt.chi_n < 1.4 + 2.0 / (n as f64 + 1.0);
        let hs = if h_sigma { 1.0 } else { 0.0 };
        let p_c = DVector::from_vec(self.p_c.clone()) * (1.0 - wt.c_c)
            + &y_w * (hs * (wt.c_c * (2.0 - wt.c_c) * wt.mu_eff).sqrt());
        let c_old = DMatrix::from_row_slice(n, n, &self.cov);
        let rank_mu = steps.iter().zip(&wt.w).fold(DMatrix::zeros(n, n), |acc, (y, w)| acc + y * y.transpose() * *w);
        let delta_h = (1.0 - hs) * wt.c_c * (2.0 - wt.c_c);
        let c_new = &c_old * (1.0 - wt.c_1 - wt.c_mu + wt.c_1 * delta_h)
            + (&p_c * p_c.transpose()) * wt.c_1
            + rank_mu * wt.c_mu;
        // Symmetrise against rounding.
        let c_new = (&c_new + c_new.transpose()) * 0.5;
        self.sigma *= ((wt.c_sigma / wt.d_sigma) * (ps_norm / wt.chi_n - 1.0)).exp();
        self.sigma = self.sigma.min(1.0);
        self.mean = mean.iter().map(|v| mirror(*v)).collect();
        self.cov = c_new.transpose().as_slice().to_vec();
        self.p_sigma = p_sigma.as_slice().to_vec();
        self.p_c = p_c.as_slice().to_vec();
        self.generation += 1;
        if self.should_restart() {
            self.restart_larger();
        }
    }

    fn should_restart(&self) -> bool {
        let k = self.settings.stall_generations;
        let stalled = self.recent_best.len() > k && {
            let recent = &self.recent_best[self.recent_best.len() - k..];
            let lo = recent.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = recent.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            hi - lo <= self.settings.tol_fun * lo.abs().max(1e-300)
        };
        let (_, d) = self.eigen();
        let tiny = self.sigma * d.iter().cloned().fold(0.0, f64::max) < self.settings.min_sigma;
        stalled || tiny || !self.sigma.is_finite()
    }

    /// IPOP: a new run from a fresh mean... from the best point so far, population doubled.
    fn restart_larger(&mut self) {
        let n = self.settings.dim;
        self.restart += 1;
        self.generation = 0;
        self.lambda *= 2;
        self.mean = self.best_x.clone();
        self.sigma = self.settings.sigma0;
        self.cov = identity(n);
        self.p_sigma = vec![0.0; n];
        self.p_c = vec![0.0; n];
        self.recent_best.clear();
    }
}

fn identity(n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        c[i * n + i] = 1.0;
    }
    c
}

/// Every (point, value) of a run, in evaluation order.
pub type History = Vec<(Vec<f64>, f64)>;

/// Minimises `f` over the unit cube within the budget: (best point, best value, history).
/// Candidates of one generation are evaluated by `batch`.
pub fn minimise(settings: CmaesSettings, mut batch: impl FnMut(&[Vec<f64>]) -> Vec<f64>) -> (Vec<f64>, f64, History) {
    let mut st = CmaesState::new(settings);
    let mut history = Vec::new();
    while !st.done() {
        let (xs, _) = st.ask();
        let f = batch(&xs);
        history.extend(xs.iter().cloned().zip(f.iter().cloned()));
        st.tell(&xs, &f);
    }
    (st.best_x, st.best_f, history)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Test functions on the cube with their optimum moved inside it.
    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| (v - 0.3) * (v - 0.3)).sum()
    }
    fn rosenbrock(x: &[f64]) -> f64 {
        // optimum at 0.5 + 0.25 (1, ..., 1)
        let y: Vec<f64> = x.iter().map(|v| (v - 0.5) * 4.0).collect();
        (0..y.len() - 1).map(|i| 100.0 * (y[i + 1] - y[i] * y[i]).powi(2) + (1.0 - y[i]).powi(2)).sum()
    }
    fn rotated_ellipsoid(x: &[f64]) -> f64 {
        // f = sum 1e6^(i/(n-1)) (Q (x - 0.4))_i^2 with Q a fixed rotation (Householder).
        let n = x.len();
        let v: Vec<f64> = (0..n).map(|i| ((i + 1) as f64).sin()).collect();
        let vn: f64 = v.iter().map(|a| a * a).sum();
        let d: Vec<f64> = x.iter().map(|a| a - 0.4).collect();
        let dot: f64 = v.iter().zip(&d).map(|(a, b)| a * b).sum();
        let y: Vec<f64> = (0..n).map(|i| d[i] - 2.0 * v[i] * dot / vn).collect();
        (0..n).map(|i| 1e6f64.powf(i as f64 / (n - 1) as f64) * y[i] * y[i]).sum()
    }

    fn run(f: fn(&[f64]) -> f64, n: usize, budget: usize, seed: u64) -> (Vec<f64>, f64, History) {
        minimise(CmaesSettings::new(vec![0.8; n], budget, seed), |xs| xs.iter().map(|x| f(x)).collect())
    }

    #[test]
    fn reaches_the_optimum_of_the_standard_functions_within_the_budget() {
        let (_, fs, _) = run(sphere, 10, 3000, 1);
        assert!(fs < 1e-10, "sphere 10-D, 3000 evaluations: {fs}");
        let (x, fr, _) = run(rosenbrock, 5, 8000, 2);
        assert!(fr < 1e-8, "Rosenbrock 5-D, 8000 evaluations: {fr} at {x:?}");
        let (_, fe, _) = run(rotated_ellipsoid, 6, 8000, 3);
        assert!(fe < 1e-6, "rotated ellipsoid 6-D (condition 1e6), 8000 evaluations: {fe}");
    }

    #[test]
    fn bounds_hold_the_budget_is_exact_and_the_seed_fixes_the_history() {
        // The optimum of this one lies outside the cube: candidates press on the bound.
        let f = |x: &[f64]| x.iter().map(|v| (v + 2.0).powi(2)).sum::<f64>();
        let (xb, _, h) = minimise(CmaesSettings::new(vec![0.5; 4], 700, 9), |xs| xs.iter().map(|x| f(x)).collect());
        assert_eq!(h.len(), 700);
        assert!(h.iter().all(|(x, _)| x.iter().all(|v| (0.0..=1.0).contains(v))));
        assert!(xb.iter().all(|v| *v < 1e-3), "{xb:?}");
        let (_, _, h2) = minimise(CmaesSettings::new(vec![0.5; 4], 700, 9), |xs| xs.iter().map(|x| f(x)).collect());
        assert!(h == h2, "same seed, another history");
        let (_, _, h3) = minimise(CmaesSettings::new(vec![0.5; 4], 700, 10), |xs| xs.iter().map(|x| f(x)).collect());
        assert!(h != h3, "another seed, the same history");
    }

    #[test]
    fn a_run_resumed_from_its_checkpoint_equals_an_uninterrupted_one() {
        let s = CmaesSettings::new(vec![0.7; 3], 500, 4);
        let (_, _, whole) = minimise(s.clone(), |xs| xs.iter().map(|x| rosenbrock(x)).collect());
        let mut st = CmaesState::new(s);
        let mut h = Vec::new();
        for _ in 0..7 {
            let (xs, _) = st.ask();
            let f: Vec<f64> = xs.iter().map(|x| rosenbrock(x)).collect();
            h.extend(xs.iter().cloned().zip(f.iter().cloned()));
            st.tell(&xs, &f);
        }
        let json = serde_json::to_string(&st).unwrap();
        let mut st: CmaesState = serde_json::from_str(&json).unwrap();
        while !st.done() {
            let (xs, _) = st.ask();
            let f: Vec<f64> = xs.iter().map(|x| rosenbrock(x)).collect();
            h.extend(xs.iter().cloned().zip(f.iter().cloned()));
            st.tell(&xs, &f);
        }
        assert!(h == whole, "the resumed history differs");
    }
}
