//! What a controller that optimises online (NMPC) did over a flight: its solves, those that
//! stopped on their budget, the iterations per solve, and the wall-clock time per solve.
//!
//! The counts and iterations are the flight's and rerun bit for bit (a solve is bounded by
//! iterations, never by time). The solve times are the machine's: they never enter a command,
//! a metric or a file that is to rerun bit for bit (run folders keep them apart in timing.json).

use serde::Serialize;

/// Wall-clock solve times in a histogram of fixed memory (allocated once, at construction):
/// bins 1 % wide on a log scale from 100 ns to 100 s, so that a quantile is read within 1 % of
/// the measured value; the largest kept exactly.
#[derive(Debug, Clone)]
pub struct SolveTimes {
    counts: Vec<u64>,
    max_s: f64,
    total: u64,
}

/// The histogram's range and resolution.
const LOWEST_S: f64 = 1e-7;
const RATIO: f64 = 1.01;
/// Bins from 1e-7 s to 1e2 s at 1 % each: ln(1e9) / ln(1.01) = 2083, plus one below and above.
const BINS: usize = 2085;

impl Default for SolveTimes {
    fn default() -> Self {
        SolveTimes { counts: vec![0; BINS], max_s: 0.0, total: 0 }
    }
}

impl SolveTimes {
    /// Counts one solve's time, s.
    pub fn record(&mut self, seconds: f64) {
        let i = if seconds <= LOWEST_S {
            0
        } else {
            (((seconds / LOWEST_S).ln() / RATIO.ln()).floor() as usize + 1).min(BINS - 1)
        };
        self.counts[i] += 1;
        self.total += 1;
        self.max_s = self.max_s.max(seconds);
    }

    /// The solves timed.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// The upper edge of the bin holding the q-quantile (the smallest time such that at least a
    /// fraction q of the solves took at most it), at most the largest time; 0 before any solve.
    pub fn quantile_s(&self, q: f64) -> f64 {
        if self.total == 0 {
            return 0.0;
        }
        let need = ((q * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= need {
                let upper = LOWEST_S * RATIO.powi(i as i32);
                return upper.min(self.max_s);
            }
        }
        self.max_s
    }

    /// The longest solve, s.
    pub fn max_s(&self) -> f64 {
        self.max_s
    }
}

/// Median, 99th percentile and largest of a flight's solve times, s (the machine's).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct TimeQuantiles {
    /// Median, s.
    pub median_s: f64,
    /// 99th percentile, s.
    pub p99_s: f64,
    /// Largest, s.
    pub max_s: f64,
}

impl From<&SolveTimes> for TimeQuantiles {
    fn from(t: &SolveTimes) -> Self {
        TimeQuantiles { median_s: t.quantile_s(0.5), p99_s: t.quantile_s(0.99), max_s: t.max_s() }
    }
}

/// A flight's online optimisation (`Controller::optimizer_report`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OptimizerReport {
    /// Solves.
    pub solves: u64,
    /// Solves that stopped on their iteration budget or whose numbers failed (counted events,
    /// never a silent fallback).
    pub unconverged: u64,
    /// Of those, solves whose numbers were not finite (the reference's inputs applied).
    pub failed: u64,
    /// Median iterations per solve.
    pub iterations_median: usize,
    /// 99th percentile of the iterations per solve.
    pub iterations_p99: usize,
    /// Most iterations of any solve.
    pub iterations_max: usize,
    /// Mean iterations per solve.
    pub iterations_mean: f64,
    /// Wall-clock time per solve (the machine's: not serialised with the rest, which reruns
    /// bit for bit).
    #[serde(skip)]
    pub solve_time: TimeQuantiles,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_within_one_percent_and_the_max_exact() {
        let mut t = SolveTimes::default();
        // 1..=1000 us: median 500 us, p99 990 us.
        for i in 1..=1000 {
            t.record(i as f64 * 1e-6);
        }
        let q = TimeQuantiles::from(&t);
        assert!((q.median_s / 500e-6 - 1.0).abs() < 0.011, "{}", q.median_s);
        assert!((q.p99_s / 990e-6 - 1.0).abs() < 0.011, "{}", q.p99_s);
        assert_eq!(q.max_s, 1e-3);
        assert_eq!(t.count(), 1000);
        // Out of range on both sides lands in the end bins.
        t.record(0.0);
        t.record(1e6);
        assert_eq!(t.max_s(), 1e6);
        assert_eq!(SolveTimes::default().quantile_s(0.5), 0.0);
    }
}
