//! Aggregating a sweep.csv per controller: counts, failure rate, and mean / median / p95 of each
//! summarised metric over the flights that flew.

use super::{METRIC_COLUMNS, SUMMARISED};
use crate::stats::{self, Summary};
use crate::RunError;

/// One controller's line of the summary.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSummary {
    /// The controller's label.
    pub controller: String,
    /// Flights flown to the end.
    pub flew: usize,
    /// Flights that diverged.
    pub diverged: usize,
    /// Flights whose sampled scenario was invalid (not flown).
    pub invalid: usize,
    /// diverged / (flew + diverged); NaN when nothing was flown.
    pub failure_rate: f64,
    /// (column, statistics) for each of `SUMMARISED`, in that order.
    pub metrics: Vec<(&'static str, Summary)>,
    /// The flown values of each of `SUMMARISED` (the distributions the figures draw).
    pub values: Vec<Vec<f64>>,
    /// Wilson 95 % interval of the failure rate.
    pub failure_ci95: (f64, f64),
}

/// The summary of a sweep CSV, controllers in order of first appearance.
pub fn summarize(csv_text: &str) -> Result<Vec<ControllerSummary>, RunError> {
    let bad = |what: String| RunError::Format { path: "sweep.csv".into(), line: 1, what };
    let mut rd = csv::ReaderBuilder::new().from_reader(csv_text.as_bytes());
    let header: Vec<String> = rd.headers().map_err(|e| bad(e.to_string()))?.iter().map(str::to_string).collect();
    let col = |n: &str| header.iter().position(|h| h == n).ok_or_else(|| bad(format!("no column `{n}`")));
    let (c_ctl, c_out) = (col("controller")?, col("outcome")?);
    let mcols: Vec<usize> = SUMMARISED.iter().map(|i| col(METRIC_COLUMNS[*i])).collect::<Result<_, _>>()?;
    let mut order: Vec<ControllerSummary> = Vec::new();
    let mut values: Vec<Vec<Vec<f64>>> = Vec::new();
    for (li, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| RunError::Format { path: "sweep.csv".into(), line: li + 2, what: e.to_string() })?;
        let c = rec.get(c_ctl).unwrap_or("").to_string();
        let i = match order.iter().position(|s| s.controller == c) {
            Some(i) => i,
            None => {
                order.push(ControllerSummary {
                    controller: c,
                    flew: 0,
                    diverged: 0,
                    invalid: 0,
                    failure_rate: f64::NAN,
                    metrics: Vec::new(),
                    values: Vec::new(),
                    failure_ci95: (f64::NAN, f64::NAN),
                });
                values.push(vec![Vec::new(); mcols.len()]);
                order.len() - 1
            }
        };
        match rec.get(c_out).unwrap_or("") {
            "flew" => {
                order[i].flew += 1;
                for (j, &mc) in mcols.iter().enumerate() {
                    if let Some(v) = rec.get(mc).and_then(|s| s.parse::<f64>().ok()) {
                        values[i][j].push(v);
                    }
                }
            }
            "diverged" => order[i].diverged += 1,
            _ => order[i].invalid += 1,
        }
    }
    for (s, vals) in order.iter_mut().zip(values) {
        let n = s.flew + s.diverged;
        s.failure_rate = if n > 0 { s.diverged as f64 / n as f64 } else { f64::NAN };
        s.failure_ci95 = stats::wilson_ci95(s.diverged, n);
        s.metrics = SUMMARISED.iter().zip(&vals).map(|(&k, v)| (METRIC_COLUMNS[k], stats::summary(v))).collect();
        s.values = vals;
    }
    Ok(order)
}
