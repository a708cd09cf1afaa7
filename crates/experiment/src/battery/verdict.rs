//! From a battery's rows to verdicts that state what they rest on: per condition and aggregated,
//! with 95 % intervals, the tail (CVaR), the failure rate (Wilson), constraint violations, effort
//! and limit cycles; a Pareto front on (tracking, effort, failure); and scalar rankings under
//! several stated weightings, so the reader sees whether an order survives a change of weights.
//!
//! Tracking and effort are compared only over the *common* flights (every contender in the
//! comparison flew them): a diverged flight's shorter integrals are never set beside a whole one,
//! and a contender is not credited for the hard flights it failed. Failures count over all flights.

use super::run::FlightRow;
use super::spec::Battery;
use crate::stats;

/// One scalar ranking: J = tracking t / t_best + effort e / e_best + failure f / 5 %, weighted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weighting {
    /// Name shown in the tables.
    pub name: &'static str,
    /// Weight of the tracking term.
    pub tracking: f64,
    /// Weight of the effort term.
    pub effort: f64,
    /// Weight of the failure term.
    pub failure: f64,
}

/// A failure rate of this much costs as much as the best tracking (or effort) does.
pub const FAILURE_SCALE: f64 = 0.05;

/// The weightings every verdict is shown under (the first is the headline).
pub const WEIGHTINGS: [Weighting; 4] = [
    Weighting { name: "balanced", tracking: 1.0, effort: 1.0, failure: 1.0 },
    Weighting { name: "tracking", tracking: 1.0, effort: 0.25, failure: 1.0 },
    Weighting { name: "gentle", tracking: 0.25, effort: 1.0, failure: 1.0 },
    Weighting { name: "safety", tracking: 1.0, effort: 1.0, failure: 4.0 },
];

/// The CVaR levels reported: the mean of the worst 50 % and 10 % of the common flights.
pub const CVAR_LEVELS: [f64; 2] = [0.5, 0.9];

/// One contender over the battery.
#[derive(Debug, Clone, PartialEq)]
pub struct Standing {
    /// The contender's label.
    pub contender: String,
    /// Flights in the battery.
    pub flights: usize,
    /// Flights that diverged.
    pub failures: usize,
    /// Wilson 95 % interval of the failure rate.
    pub failure_ci: (f64, f64),
    /// Mean over conditions of the condition's mean RMSE after t_s on the common flights, m,
    /// with the 95 % interval of that mean over conditions.
    pub rmse_m: f64,
    /// 95 % bootstrap interval of `rmse_m`, m.
    pub rmse_ci: (f64, f64),
    /// CVaR of the RMSE over the common flights at `CVAR_LEVELS`, m.
    pub rmse_cvar: [f64; 2],
    /// The same for the RMS rotor acceleration over the mean rotor speed, 1/s (the effort).
    pub effort_per_s: f64,
    /// 95 % bootstrap interval of `effort_per_s`, 1/s.
    pub effort_ci: (f64, f64),
    /// Mean chattering (TV/s of the four inputs) on the common flights.
    pub tv_per_s: f64,
    /// Over the flights it flew: the largest tilt, rad; the share of flight time above the tilt
    /// limit and with a rotor at a speed limit.
    pub max_tilt_rad: f64,
    /// Share of flight time above the tilt limit.
    pub tilt_over_share: f64,
    /// Share of flight time with a rotor at a speed limit.
    pub saturated_share: f64,
    /// Flights it flew that hold a limit cycle.
    pub limit_cycles: usize,
    /// Flights it flew (did not diverge).
    pub flown: usize,
    /// On the Pareto front of (rmse_m, effort_per_s, failure rate).
    pub pareto: bool,
    /// J under each of `WEIGHTINGS`, and the rank (1 = best) it gives.
    pub scores: Vec<f64>,
    /// Rank under each of `WEIGHTINGS`, 1 = best.
    pub ranks: Vec<usize>,
}

impl Standing {
    /// Diverged flights over all flights.
    pub fn failure_rate(&self) -> f64 {
        self.failures as f64 / self.flights.max(1) as f64
    }
}

/// One contender on one condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Index into the battery's conditions.
    pub condition: usize,
    /// The contender's label.
    pub contender: String,
    /// Flights in the condition.
    pub flights: usize,
    /// Flights it flew (did not diverge).
    pub flown: usize,
    /// Mean RMSE after t_s over the flights it flew, m (NaN when none).
    pub rmse_m: f64,
    /// Mean RMS rotor acceleration over mean rotor speed over the flights it flew, 1/s (NaN when none).
    pub effort_per_s: f64,
    /// Flights it flew that hold a limit cycle.
    pub limit_cycles: usize,
    /// The earliest divergence: time, s, and reason.
    pub first_divergence: Option<(f64, String)>,
}

/// The verdict of a battery.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// `Battery::id`.
    pub battery: String,
    /// Flights each contender flies.
    pub flights_per_contender: usize,
    /// Flights every contender flew: the common set tracking and effort are compared on.
    pub common_flights: usize,
    /// One per contender, in the contenders' order.
    pub standings: Vec<Standing>,
    /// (condition, contender) in the battery's condition order, then the contenders' order.
    pub cells: Vec<Cell>,
    /// Every weighting gives the same order.
    pub order_holds: bool,
}

/// Mean of the worst (1 - level) share of `v` (at least one value); NaN when empty.
pub fn cvar(v: &[f64], level: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = stats::sorted(v);
    s.reverse();
    let n = (((1.0 - level) * s.len() as f64).ceil() as usize).clamp(1, s.len());
    stats::mean(&s[..n])
}

/// Non-dominated points (minimising every coordinate; a NaN coordinate is left out of the
/// comparison for both points).
pub fn pareto_front(points: &[Vec<f64>]) -> Vec<bool> {
    let dominates = |a: &[f64], b: &[f64]| {
        let pairs: Vec<(f64, f64)> =
            a.iter().zip(b).filter(|(x, y)| !x.is_nan() && !y.is_nan()).map(|(x, y)| (*x, *y)).collect();
        !pairs.is_empty() && pairs.iter().all(|(x, y)| x <= y) && pairs.iter().any(|(x, y)| x < y)
    };
    points.iter().map(|p| !points.iter().any(|q| dominates(q, p))).collect()
}

/// The verdict on `rows` (from `run::fly`) of `contenders` (labels, in the rows' order).
pub fn verdict(battery: &Battery, contenders: &[String], rows: &[FlightRow]) -> Verdict {
    let per = battery.flight_count();
    let offsets: Vec<usize> = battery
        .conditions
        .iter()
        .scan(0, |o, c| {
            let at = *o;
            *o += c.flights.len();
            Some(at)
        })
        .collect();
    let row = |ci: usize, c: usize, k: usize| -> &FlightRow { &rows[ci * per + offsets[c] + k] };
    // The common flights: (condition, flight) every contender flew.
    let common: Vec<(usize, usize)> = battery
        .flights()
        .map(|(c, k, _)| (c, k))
        .filter(|&(c, k)| (0..contenders.len()).all(|ci| row(ci, c, k).flew()))
        .collect();
    let effort = |r: &FlightRow| r.vitals.rms_rotor_accel_per_s.unwrap_or(f64::NAN);
    // Mean over conditions of the condition means on the common flights, and its interval.
    let over_conditions = |ci: usize, f: &dyn Fn(&FlightRow) -> f64| -> (f64, (f64, f64)) {
        let means: Vec<f64> = (0..battery.conditions.len())
            .filter_map(|c| {
                let v: Vec<f64> = common.iter().filter(|x| x.0 == c).map(|&(c, k)| f(row(ci, c, k))).collect();
                (!v.is_empty()).then(|| stats::mean(&v))
            })
            .collect();
        if means.is_empty() {
            return (f64::NAN, (f64::NAN, f64::NAN));
        }
        let ci95 = stats::bootstrap_mean_ci95(&means);
        (stats::mean(&means), ci95)
    };
    let mut standings: Vec<Standing> = contenders
        .iter()
        .enumerate()
        .map(|(ci, label)| {
            let all: Vec<&FlightRow> = rows[ci * per..(ci + 1) * per].iter().collect();
            let flown: Vec<&FlightRow> = all.iter().copied().filter(|r| r.flew()).collect();
            let failures = all.len() - flown.len();
            let (rmse_m, rmse_ci) = over_conditions(ci, &|r| r.rmse_after_m());
            let (effort_per_s, effort_ci) = over_conditions(ci, &effort);
            let (tv_per_s, _) = over_conditions(ci, &|r| r.metrics.tv_per_s_total());
            let common_rmse: Vec<f64> = common.iter().map(|&(c, k)| row(ci, c, k).rmse_after_m()).collect();
            let time: f64 = flown.iter().map(|r| battery.conditions[r.condition].flights[r.flight].duration_s).sum();
            let share = |f: &dyn Fn(&FlightRow) -> f64| {
                if time > 0.0 {
                    flown.iter().map(|r| f(r)).sum::<f64>() / time
                } else {
                    f64::NAN
                }
            };
            Standing {
                contender: label.clone(),
                flights: all.len(),
                failures,
                failure_ci: stats::wilson_ci95(failures, all.len()),
                rmse_m,
                rmse_ci,
                rmse_cvar: CVAR_LEVELS.map(|l| cvar(&common_rmse, l)),
                effort_per_s,
                effort_ci,
                tv_per_s,
                max_tilt_rad: flown.iter().map(|r| r.vitals.max_tilt_rad).fold(f64::NAN, f64::max),
                tilt_over_share: share(&|r| r.vitals.tilt_over_s),
                saturated_share: share(&|r| r.vitals.rotor_saturated_s.unwrap_or(0.0)),
                limit_cycles: flown.iter().filter(|r| r.vitals.limit_cycle.oscillates).count(),
                flown: flown.len(),
                pareto: false,
                scores: Vec::new(),
                ranks: Vec::new(),
            }
        })
        .collect();
    let points: Vec<Vec<f64>> = standings.iter().map(|s| vec![s.rmse_m, s.effort_per_s, s.failure_rate()]).collect();
    for (s, p) in standings.iter_mut().zip(pareto_front(&points)) {
        s.pareto = p;
    }
    let best =
        |f: &dyn Fn(&Standing) -> f64| standings.iter().map(f).filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
    let (t_best, e_best) = (best(&|s| s.rmse_m), best(&|s| s.effort_per_s));
    let ratio = |v: f64, b: f64| if v.is_finite() && b.is_finite() && b > 0.0 { v / b } else { 0.0 };
    let mut orders = Vec::new();
    for w in WEIGHTINGS {
        let scores: Vec<f64> = standings
            .iter()
            .map(|s| {
                w.tracking * ratio(s.rmse_m, t_best)
                    + w.effort * ratio(s.effort_per_s, e_best)
                    + w.failure * s.failure_rate() / FAILURE_SCALE
            })
            .collect();
        let mut order: Vec<usize> = (0..standings.len()).collect();
        order.sort_by(|a, b| scores[*a].total_cmp(&scores[*b]).then(a.cmp(b)));
        for (rank, &i) in order.iter().enumerate() {
            standings[i].scores.push(scores[i]);
            standings[i].ranks.push(rank + 1);
        }
        orders.push(order);
    }
    let order_holds = orders.windows(2).all(|w| w[0] == w[1]);
    let mut cells = Vec::new();
    for (c, cond) in battery.conditions.iter().enumerate() {
        for (ci, label) in contenders.iter().enumerate() {
            let rs: Vec<&FlightRow> = (0..cond.flights.len()).map(|k| row(ci, c, k)).collect();
            let flown: Vec<&&FlightRow> = rs.iter().filter(|r| r.flew()).collect();
            let first_divergence = rs
                .iter()
                .filter_map(|r| match &r.outcome {
                    rotorlab::sim::Outcome::Diverged { t_s, why } => Some((*t_s, why.to_string())),
                    _ => None,
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            cells.push(Cell {
                condition: c,
                contender: label.clone(),
                flights: rs.len(),
                flown: flown.len(),
                rmse_m: if flown.is_empty() {
                    f64::NAN
                } else {
                    stats::mean(&flown.iter().map(|r| r.rmse_after_m()).collect::<Vec<_>>())
                },
                effort_per_s: if flown.is_empty() {
                    f64::NAN
                } else {
                    stats::mean(&flown.iter().map(|r| effort(r)).collect::<Vec<_>>())
                },
                limit_cycles: flown.iter().filter(|r| r.vitals.limit_cycle.oscillates).count(),
                first_divergence,
            });
        }
    }
    Verdict {
        battery: battery.id(),
        flights_per_contender: per,
        common_flights: common.len(),
        standings,
        cells,
        order_holds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cvar_is_the_mean_of_the_worst_share() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0, 0.0, 5.0, 6.0, 7.0, 8.0];
        assert_eq!(cvar(&v, 0.9), 10.0);
        assert_eq!(cvar(&v, 0.5), (10.0 + 8.0 + 7.0 + 6.0 + 5.0) / 5.0);
        assert!(cvar(&[], 0.5).is_nan());
    }

    #[test]
    fn the_pareto_front_keeps_every_non_dominated_point() {
        let p = vec![vec![1.0, 5.0, 0.0], vec![2.0, 2.0, 0.0], vec![3.0, 3.0, 0.0], vec![0.5, 9.0, 0.5]];
        assert_eq!(pareto_front(&p), vec![true, true, false, true]);
        // A NaN coordinate is left out of the comparison.
        let q = vec![vec![1.0, f64::NAN], vec![2.0, 1.0]];
        assert_eq!(pareto_front(&q), vec![true, false]);
    }
}
