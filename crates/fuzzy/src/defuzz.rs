//! Defuzzification: of a sampled aggregated set (Mamdani), or weighting (Takagi-Sugeno).

/// The defuzzifiers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Defuzzifier {
    /// Centre of gravity: sum x mu / sum mu on the grid.
    Centroid,
    /// The first grid point where the running sum of mu reaches half the total (MATLAB).
    Bisector,
    /// Mean of the grid points where mu is maximal.
    MeanOfMaximum,
    /// Smallest x (by value, as fuzzylite and IEC 61131-7 LM) where mu is maximal.
    SmallestOfMaximum,
    /// Largest x where mu is maximal.
    LargestOfMaximum,
    /// Takagi-Sugeno: sum w z / sum w.
    WeightedAverage,
    /// Takagi-Sugeno: sum w z.
    WeightedSum,
}

/// Where the output range is sampled for Mamdani defuzzification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Grid {
    /// `points` samples including both ends (MATLAB: linspace(min, max, 101)).
    Inclusive,
    /// `points` cell midpoints min + (i + 1/2) dx, dx = (max - min) / points (fuzzylite).
    Midpoint,
}

/// Sampling of the output range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Resolution {
    /// Number of samples.
    pub points: usize,
    /// Where the samples lie.
    pub grid: Grid,
}

impl Default for Resolution {
    /// MATLAB's 101-point inclusive grid.
    fn default() -> Self {
        Self { points: 101, grid: Grid::Inclusive }
    }
}

impl Resolution {
    /// The sample points on [min, max], in increasing order.
    pub fn sample_points(&self, min: f64, max: f64) -> Vec<f64> {
        let n = self.points;
        match self.grid {
            Grid::Inclusive => (0..n).map(|i| min + (max - min) * i as f64 / (n - 1) as f64).collect(),
            Grid::Midpoint => {
                let dx = (max - min) / n as f64;
                (0..n).map(|i| min + (i as f64 + 0.5) * dx).collect()
            }
        }
    }
}

/// Defuzzifies a sampled set. None when the set is empty (all zero).
pub fn defuzzify(d: Defuzzifier, x: &[f64], mu: &[f64]) -> Option<f64> {
    match d {
        Defuzzifier::Centroid => {
            let (mut num, mut den) = (0.0, 0.0);
            for (xi, m) in x.iter().zip(mu) {
                num += xi * m;
                den += m;
            }
            (den > 0.0).then(|| num / den)
        }
        Defuzzifier::Bisector => {
            let total: f64 = mu.iter().sum();
            if total <= 0.0 {
                return None;
            }
            let mut acc = 0.0;
            for (xi, m) in x.iter().zip(mu) {
                acc += m;
                if acc >= total / 2.0 {
                    return Some(*xi);
                }
            }
            x.last().copied()
        }
        Defuzzifier::MeanOfMaximum | Defuzzifier::SmallestOfMaximum | Defuzzifier::LargestOfMaximum => {
            let top = mu.iter().copied().fold(0.0, f64::max);
            if top <= 0.0 {
                return None;
            }
            let (mut sum, mut n, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
            for (xi, m) in x.iter().zip(mu) {
                if *m == top {
                    sum += xi;
                    n += 1;
                    lo = lo.min(*xi);
                    hi = hi.max(*xi);
                }
            }
            Some(match d {
                Defuzzifier::MeanOfMaximum => sum / n as f64,
                Defuzzifier::SmallestOfMaximum => lo,
                _ => hi,
            })
        }
        Defuzzifier::WeightedAverage | Defuzzifier::WeightedSum => None,
    }
}
