//! The statistics every table uses, defined once: mean, quantiles (linear interpolation between
//! closest ranks, Hyndman-Fan type 7, as numpy's default), the median as the 0.5 quantile (the
//! mean of the middle pair for an even count), geometric mean, and 95 % confidence intervals.
//! Empty input gives NaN (a table shows it as "-").

/// Arithmetic mean.
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// The values sorted (total order: NaN last).
pub fn sorted(v: &[f64]) -> Vec<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s
}

/// Quantile `p` in [0, 1] of already sorted values (type 7).
pub fn quantile_sorted(s: &[f64], p: f64) -> f64 {
    if s.is_empty() {
        return f64::NAN;
    }
    let x = p.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < s.len() {
        s[i] * (1.0 - f) + s[i + 1] * f
    } else {
        s[i]
    }
}

/// Quantile `p` in [0, 1] (type 7).
pub fn quantile(v: &[f64], p: f64) -> f64 {
    quantile_sorted(&sorted(v), p)
}

/// The median: the middle value, or the mean of the middle pair.
pub fn median(v: &[f64]) -> f64 {
    quantile(v, 0.5)
}

/// Geometric mean of positive values (a value at or below zero counts as 1e-300).
pub fn geomean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x.max(1e-300).ln()).sum::<f64>() / v.len() as f64).exp()
}

/// Sample standard deviation (n - 1).
pub fn std_dev(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return f64::NAN;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// 95 % confidence interval of the mean, normal approximation (mean +- 1.96 s / sqrt(n)).
pub fn mean_ci95(v: &[f64]) -> (f64, f64) {
    let (m, h) = (mean(v), 1.96 * std_dev(v) / (v.len() as f64).sqrt());
    (m - h, m + h)
}

/// Distribution-free 95 % confidence interval of the median: the order statistics at ranks
/// n/2 -+ 1.96 sqrt(n)/2 (normal approximation of the binomial), clamped to the sample.
pub fn median_ci95(v: &[f64]) -> (f64, f64) {
    let s = sorted(v);
    if s.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = s.len() as f64;
    let h = 1.96 * n.sqrt() / 2.0;
    let lo = ((n / 2.0 - h).floor().max(1.0) as usize).min(s.len()) - 1;
    let hi = ((n / 2.0 + h).ceil().max(1.0) as usize).min(s.len()) - 1;
    (s[lo], s[hi])
}

/// Mean, median and 95th percentile: the three numbers of a sweep summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Arithmetic mean.
    pub mean: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

/// (The mean is summed in sorted order: the same bits whatever order the rows came in.)
/// Wilson score 95 % interval of a proportion k / n (failure rates of small samples: it stays
/// inside [0, 1] and is not degenerate at 0 or n). (NaN, NaN) when n = 0.
pub fn wilson_ci95(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let (z, nf) = (1.959_963_984_540_054_f64, n as f64);
    let p = k as f64 / nf;
    let den = 1.0 + z * z / nf;
    let centre = (p + z * z / (2.0 * nf)) / den;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / den;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Mean, median and 95th percentile of `v`.
pub fn summary(v: &[f64]) -> Summary {
    let s = sorted(v);
    Summary { mean: mean(&s), median: quantile_sorted(&s, 0.5), p95: quantile_sorted(&s, 0.95) }
}

/// Resamples of `bootstrap_mean_ci95`.
pub const BOOTSTRAP_RESAMPLES: usize = 4000;

/// Percentile-bootstrap 95 % interval of the mean (`BOOTSTRAP_RESAMPLES` resamples with
/// replacement from a fixed SplitMix64 stream: the same interval on every run). It stays inside
/// the data's range, unlike the normal approximation on a few skewed values (the conditions of a
/// battery). (NaN, NaN) for fewer than two values.
pub fn bootstrap_mean_ci95(v: &[f64]) -> (f64, f64) {
    if v.len() < 2 {
        return (f64::NAN, f64::NAN);
    }
    let mut state = 0x5eed_u64;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let n = v.len();
    let means: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| (0..n).map(|_| v[(next() % n as u64) as usize]).sum::<f64>() / n as f64)
        .collect();
    let s = sorted(&means);
    (quantile_sorted(&s, 0.025), quantile_sorted(&s, 0.975))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_known_values() {
        // 0 of 20: [0, 0.1611]; 5 of 20: [0.1119, 0.4687] (Wilson 1927; textbook values).
        let (lo, hi) = wilson_ci95(0, 20);
        assert!(lo == 0.0 && (hi - 0.16113).abs() < 1e-4, "{lo} {hi}");
        let (lo, hi) = wilson_ci95(5, 20);
        assert!((lo - 0.11186).abs() < 1e-4 && (hi - 0.46869).abs() < 1e-4, "{lo} {hi}");
        assert!(wilson_ci95(0, 0).0.is_nan());
    }

    #[test]
    fn quantiles_follow_type_7() {
        let v: Vec<f64> = (1..=101).map(|x| x as f64).collect();
        let s = summary(&v);
        assert_eq!((s.mean, s.median, s.p95), (51.0, 51.0, 96.0));
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(quantile(&[0.0, 10.0], 0.25), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn geomean_and_intervals() {
        assert!((geomean(&[1.0, 100.0]) - 10.0).abs() < 1e-12);
        let v: Vec<f64> = (0..1000).map(|k| (k % 10) as f64).collect();
        let (lo, hi) = mean_ci95(&v);
        assert!(lo < 4.5 && hi > 4.5 && hi - lo < 0.4);
        let (lo, hi) = median_ci95(&v);
        assert!(lo <= median(&v) && median(&v) <= hi);
    }
}
