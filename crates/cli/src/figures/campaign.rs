//! Figures of the campaigns: robustness (IAE and the largest error after the event, per factor
//! and severity, per contender; a diverged flight is a "div" mark, not an empty slot) and the
//! Monte Carlo sweep (the empirical CDF of each summarised metric per controller, and the
//! failure rate with its Wilson 95 % interval).

use super::plot::{Figure, Panel, Series, PALETTE};
use rotorlab_experiment::montecarlo::ControllerSummary;
use rotorlab_experiment::robustness::{RobustnessCase, RobustnessResult};

/// log10 of a positive value (the bars of quantities spanning decades); NaN stays NaN.
fn lg(v: f64) -> f64 {
    if v.is_finite() {
        v.max(1e-12).log10()
    } else {
        f64::NAN
    }
}

pub fn robustness(cases: &[RobustnessCase], results: &[RobustnessResult], contenders: &[String]) -> Figure {
    let groups: Vec<String> = cases.iter().map(|c| format!("{} {}", c.factor, c.severity)).collect();
    let panel = |title: &str, ylabel: &str, get: &dyn Fn(&RobustnessResult) -> f64| {
        Panel::bars(title, "factor and severity", ylabel, groups.clone(), contenders, |k, g| {
            results.iter().find(|r| r.case == g && r.controller == contenders[k] && !r.outcome.diverged()).map(get)
        })
    };
    let mut f = Figure::new(
        "robustness: each unmodelled factor alone, rigid body helix, 1 ms (log10; div = diverged)",
        1,
        vec![
            panel("IAE of x + y + z over the whole flight", "log10 IAE (m s)", &|r| lg(r.metrics.iae_xyz())),
            panel("largest position error after t_s", "log10 max |e| (m)", &|r| {
                lg(r.metrics.worst_max_after_settle_m())
            }),
        ],
    );
    f.width = (180 + 70 * cases.len() as u32).max(900);
    f
}

/// The unit of a sweep.csv metric column, for the CDF's axis.
fn metric_unit(name: &str) -> &'static str {
    match name {
        n if n.starts_with("iae_") => "m s",
        "worst_rmse_after_ts_m" | "worst_max_after_ts_m" => "m",
        "settling_time_s" | "diverged_at_s" => "s",
        // The paper's sum over its four inputs: N^2 s for u_s, tau_phi, tau_theta; (N m)^2 s for tau_psi.
        "energy_total" => "N^2 s and (N m)^2 s summed",
        "tv_per_s_total" => "input units per s, summed",
        "rotor_energy_j" => "J",
        _ => "-",
    }
}

/// The empirical CDF of each summarised metric (log10 of the value where it spans more than two
/// decades), and the failure rate with its interval.
pub fn sweep(summaries: &[ControllerSummary]) -> Figure {
    // One label per controller in every panel: the figure's one legend, below its panels.
    let label = |s: &ControllerSummary| {
        format!("{}: {} flew, {} of {} diverged", s.controller, s.flew, s.diverged, s.flew + s.diverged)
    };
    let names: Vec<&str> = summaries.first().map(|s| s.metrics.iter().map(|m| m.0).collect()).unwrap_or_default();
    let mut panels = Vec::new();
    for (j, name) in names.iter().enumerate() {
        let all: Vec<f64> = summaries
            .iter()
            .flat_map(|s| s.values.get(j).cloned().unwrap_or_default())
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
        let log = lo > 0.0 && hi / lo > 100.0;
        let series = summaries
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let mut v: Vec<f64> =
                    s.values.get(j).cloned().unwrap_or_default().into_iter().filter(|v| v.is_finite()).collect();
                v.sort_by(f64::total_cmp);
                let n = v.len().max(1) as f64;
                let pts = v.iter().enumerate().flat_map(|(i, x)| {
                    let x = if log { x.log10() } else { *x };
                    [(x, i as f64 / n), (x, (i + 1) as f64 / n)]
                });
                Series::new(label(s), PALETTE[k % PALETTE.len()], pts.collect())
            })
            .collect();
        let unit = metric_unit(name);
        let xlabel = if log { format!("log10 {name} ({unit})") } else { format!("{name} ({unit})") };
        panels.push(Panel::lines(
            format!("{name}: CDF over the flights that flew"),
            xlabel,
            "fraction of flights",
            series,
        ));
    }
    // Failure rate: the rate with a vertical bar for its 95 % interval, per controller.
    let series = summaries
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let x = k as f64;
            let (a, b) = s.failure_ci95;
            let pts = if a.is_finite() {
                vec![(x, a), (x, b), (x, s.failure_rate), (x - 0.15, s.failure_rate), (x + 0.15, s.failure_rate)]
            } else {
                Vec::new()
            };
            Series::new(label(s), PALETTE[k % PALETTE.len()], pts)
        })
        .collect();
    panels.push(Panel::lines(
        "failure rate, Wilson 95 % interval",
        format!("controller: {}", summaries.iter().map(|s| s.controller.as_str()).collect::<Vec<_>>().join(", ")),
        "failure rate",
        series,
    ));
    Figure::new("Monte Carlo sweep: distributions per controller", 2, panels)
}

/// A battery's standings as points: RMSE after t_s against effort and against the failure rate
/// (log10 where positive), each contender's 95 % interval of the RMSE as a vertical bar; the
/// legend says which are on the Pareto front.
pub fn pareto(v: &rotorlab_experiment::battery::Verdict) -> Figure {
    let point = |x: f64, s: &rotorlab_experiment::battery::Standing| {
        let y = lg(s.rmse_m);
        let (lo, hi) = if s.rmse_ci.0 > 0.0 { (lg(s.rmse_ci.0), lg(s.rmse_ci.1)) } else { (y, y) };
        vec![(x, lo), (x, y), (x, hi)]
    };
    let series = |x: &dyn Fn(&rotorlab_experiment::battery::Standing) -> f64| {
        v.standings
            .iter()
            .enumerate()
            .filter(|(_, s)| s.rmse_m.is_finite())
            .map(|(k, s)| {
                let label = format!(
                    "{}{} ({:.0} % failed)",
                    s.contender,
                    if s.pareto { " [front]" } else { "" },
                    100.0 * s.failure_rate()
                );
                Series::new(label, PALETTE[k % PALETTE.len()], point(x(s), s))
            })
            .collect::<Vec<_>>()
    };
    let mut f = Figure::new(
        format!("battery {}: tracking against effort and failure ({} common flights)", v.battery, v.common_flights),
        2,
        vec![
            Panel::lines(
                "RMSE after t_s against effort (bars: 95 % interval over conditions)",
                "log10 RMS rotor acceleration / mean rotor speed (1/s)",
                "log10 RMSE (m)",
                series(&|s| lg(s.effort_per_s)),
            ),
            Panel::lines(
                "RMSE after t_s against the failure rate",
                "failure rate (share of all flights)",
                "log10 RMSE (m)",
                series(&|s| s.failure_rate()),
            ),
        ],
    );
    f.width = 1400;
    f
}

/// The committed tunings' convergence curves side by side: the best training cost after each
/// evaluation (log10), one line per contender (the equal budget made visible).
pub fn tuned_convergence(curves: &[(String, Vec<f64>)]) -> Figure {
    let series = curves
        .iter()
        .enumerate()
        .map(|(k, (name, c))| {
            let pts = c.iter().enumerate().map(|(i, v)| (i as f64, lg(*v))).collect();
            Series::new(name.clone(), PALETTE[k % PALETTE.len()], pts)
        })
        .collect();
    let mut f = Figure::new(
        "tuned on equal budget: the best training cost after each evaluation",
        1,
        vec![Panel::lines(
            "convergence of each tuning (examples/tuned/results/*/history.csv)",
            "evaluation",
            "log10 best training cost",
            series,
        )],
    );
    f.width = 1000;
    f
}

#[cfg(test)]
mod unit_tests {
    /// Every metric a sweep summarises names its unit on the CDF's axis.
    #[test]
    fn every_summarised_metric_has_a_unit() {
        use rotorlab_experiment::montecarlo::{METRIC_COLUMNS, SUMMARISED};
        for i in SUMMARISED {
            assert_ne!(super::metric_unit(METRIC_COLUMNS[i]), "-", "{}", METRIC_COLUMNS[i]);
        }
    }
}
