//! Running a tuning: each generation's candidates flown in parallel on every training flight,
//! the costs combined, the optimiser told, a checkpoint written; at the end the best point on the
//! training and the test flights beside the starting point.

use super::cmaes::{CmaesSettings, CmaesState};
use super::spec::{Combine, CostWeights, TuneSpec};
use crate::fs::write_text_durable;
use crate::RunError;
use rotorlab::metrics::Metrics;
use rotorlab::sim::Outcome;
use rotorlab::{fly_scenario_logging, Logging, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The cost of one flight: the weighted metrics if it flew; if it diverged at t of T, the penalty
/// times (2 - t / T), so that a longer flight still ranks better; a candidate whose scenario is
/// invalid costs twice the penalty.
pub fn flight_cost(w: &CostWeights, penalty: f64, outcome: &Outcome, m: &Metrics, duration_s: f64) -> f64 {
    match outcome {
        Outcome::Diverged { t_s, .. } => penalty * (2.0 - (t_s / duration_s).clamp(0.0, 1.0)),
        Outcome::Completed => {
            let ise: f64 = m.tracking.position().iter().map(|c| c.whole.ise).sum();
            w.iae_xyz * m.iae_xyz()
                + w.ise_xyz * ise
                + w.rmse_after * m.worst_rmse_after_settle_m()
                + w.energy * m.energy_total()
                + w.tv * m.tv_per_s_total()
        }
    }
}

/// Combines per-flight costs.
pub fn combine(c: Combine, costs: &[f64]) -> f64 {
    if costs.is_empty() {
        return f64::INFINITY;
    }
    match c {
        Combine::Mean => costs.iter().sum::<f64>() / costs.len() as f64,
        Combine::Worst => costs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        Combine::Cvar(a) => {
            let mut s = costs.to_vec();
            s.sort_by(|x, y| y.total_cmp(x));
            let k = ((a * s.len() as f64).ceil() as usize).clamp(1, s.len());
            s[..k].iter().sum::<f64>() / k as f64
        }
    }
}

/// The cost of a point on a set of flights: (combined, per flight). The flights go to
/// `evaluate_all` (side by side in lanes on all cores; the same numbers as one by one).
pub fn evaluate(spec: &TuneSpec, flights: &[Scenario], x: &[f64]) -> (f64, Vec<f64>) {
    let p = evaluate_all(spec, flights, &[x.to_vec()]).pop().expect("one result per point");
    (p.cost, p.per_flight)
}

/// What a point costs on a set of flights.
#[derive(Debug, Clone, PartialEq)]
pub struct PointCost {
    /// The per-flight costs combined (`spec.combine`).
    pub cost: f64,
    /// Flight k's cost.
    pub per_flight: Vec<f64>,
    /// Flights whose scenario the point made invalid (each costs twice the divergence penalty).
    pub invalid_flights: usize,
}

/// The costs of points on a set of flights: for each point, flight k's cost that of
/// `spec.scenario(&flights[k], x)` flown alone (`flight_cost`; a flight that cannot be built or
/// flown costs twice the divergence penalty). The points' flights on one path fly side by side
/// in lanes whatever the point, on all cores (`crate::flights`): a generation of candidates fills
/// the lanes that one candidate's three flights per path could not.
pub fn evaluate_all(spec: &TuneSpec, flights: &[Scenario], xs: &[Vec<f64>]) -> Vec<PointCost> {
    let values: Vec<Vec<f64>> = xs.iter().map(|x| spec.values(x)).collect();
    evaluate_values(spec, flights, &values)
}

/// `evaluate_all` of points given by their parameter values (`TuneSpec::values`).
pub fn evaluate_values(spec: &TuneSpec, flights: &[Scenario], xs: &[Vec<f64>]) -> Vec<PointCost> {
    if flights.is_empty() {
        return xs
            .iter()
            .map(|_| PointCost { cost: combine(spec.combine, &[]), per_flight: Vec::new(), invalid_flights: 0 })
            .collect();
    }
    let built: Vec<Option<Scenario>> =
        xs.iter().flat_map(|v| flights.iter().map(move |base| spec.scenario_with(base, v).ok())).collect();
    let scs: Vec<Scenario> = built.iter().flatten().cloned().collect();
    let cost = |sc: &Scenario, r: Result<rotorlab::RunResult, _>| match r {
        Ok(r) => flight_cost(&spec.cost, spec.divergence_penalty, &r.flight.outcome, &r.metrics, sc.duration_s),
        Err(_) => 2.0 * spec.divergence_penalty,
    };
    let mut flown = crate::flights::fly_each_result(&scs, rotorlab::Logging::Off, |i, r| Ok(cost(&scs[i], r)))
        .expect("`each` returns no error: every flight gets its cost")
        .into_iter();
    // A flight was flown only for a scenario that was built: an invalid one takes no cost from
    // `flown` (`and_then`, lazily; an eager `and` would hand every later point its successor's).
    let per: Vec<f64> =
        built.iter().map(|b| b.as_ref().and_then(|_| flown.next()).unwrap_or(2.0 * spec.divergence_penalty)).collect();
    debug_assert!(flown.next().is_none(), "every flown cost is credited to its own point");
    per.chunks(flights.len())
        .zip(built.chunks(flights.len()))
        .map(|(p, b)| PointCost {
            cost: combine(spec.combine, p),
            per_flight: p.to_vec(),
            invalid_flights: b.iter().filter(|s| s.is_none()).count(),
        })
        .collect()
}

/// One evaluation, as history.csv records it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Evaluation number, 0-based.
    pub index: usize,
    /// Restart it belongs to.
    pub restart: usize,
    /// Generation within that restart.
    pub generation: usize,
    /// Parameter values (not unit coordinates), in spec order.
    pub values: Vec<f64>,
    /// Its combined training cost.
    pub cost: f64,
    /// The point made a training scenario invalid (it was not flown; its cost is the penalty).
    #[serde(default)]
    pub invalid: bool,
}

/// Progress of one generation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenerationReport {
    /// Current restart.
    pub restart: usize,
    /// Generation within it.
    pub generation: usize,
    /// Evaluations so far.
    pub evaluations: usize,
    /// Best cost so far.
    pub best_so_far: f64,
    /// Median cost of this generation.
    pub generation_median: f64,
    /// Step size after this generation, in units of the cube.
    pub sigma: f64,
}

/// What the checkpoint holds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint {
    /// A fingerprint of the spec: a resume under another spec is refused.
    pub fingerprint: String,
    /// The optimiser between generations.
    pub state: CmaesState,
    /// Every evaluation so far.
    pub history: Vec<Evaluation>,
}

/// The result of a tuning.
#[derive(Debug, Clone)]
pub struct TuneResult {
    /// Every evaluation, in order.
    pub history: Vec<Evaluation>,
    /// Best point, parameter values in spec order.
    pub best_values: Vec<f64>,
    /// Best point, unit-cube coordinates.
    pub best_unit: Vec<f64>,
    /// Starting point, parameter values.
    pub start_values: Vec<f64>,
    /// Training cost of the best point.
    pub train_cost_best: f64,
    /// Training cost of the starting point.
    pub train_cost_start: f64,
    /// Test cost of the best point, if the spec has test flights.
    pub test_cost_best: Option<f64>,
    /// Test cost of the starting point, if the spec has test flights.
    pub test_cost_start: Option<f64>,
    /// The best point on the first training flight alone: the cost `best.toml` reproduces.
    pub best_scenario: Scenario,
    /// Cost of `best_scenario`.
    pub best_scenario_cost: f64,
}

/// The largest checkpoint.json a resume reads (a 1,000,000-evaluation history of 100
/// parameters is about 2 GB: far past any spec; 256 MiB holds 100,000 evaluations of 50).
pub const MAX_CHECKPOINT_BYTES: u64 = 256 << 20;

/// A checkpoint's history: one evaluation per evaluation counted, in order, each with the spec's
/// parameter count and finite values and a cost that is not NaN.
fn check_history(h: &[Evaluation], st: &CmaesState, spec: &TuneSpec) -> Result<(), String> {
    if h.len() != st.evaluations {
        return Err(format!("its history has {} evaluations where its state counts {}", h.len(), st.evaluations));
    }
    for (i, e) in h.iter().enumerate() {
        if e.index != i {
            return Err(format!("history entry {i} is numbered {}", e.index));
        }
        if e.values.len() != spec.parameters.len() || e.values.iter().any(|v| !v.is_finite()) || e.cost.is_nan() {
            return Err(format!(
                "history entry {i} has {} values (the spec tunes {}) or a value that is not a number",
                e.values.len(),
                spec.parameters.len()
            ));
        }
    }
    Ok(())
}

/// A fingerprint of the spec's source text, the contender and every training and test flight as
/// parsed (so the contents of every file the spec names, scenarios, sweeps, a battery and the
/// recorded paths inlined in it, not their paths: a resume after editing one is refused).
pub fn fingerprint(spec_text: &str, spec: &TuneSpec) -> String {
    crate::fs::fingerprint(&format!("{spec_text}{:?}{:?}{:?}", spec.contender, spec.train, spec.test))
}

/// Tunes; writes `dir/checkpoint.json` after each generation (atomically) and resumes from it when
/// `resume` is set. `progress` sees each generation.
pub fn tune(
    spec: &TuneSpec,
    fingerprint: &str,
    dir: &Path,
    resume: bool,
    progress: &(dyn Fn(&GenerationReport) + Sync),
) -> Result<TuneResult, RunError> {
    tune_until(spec, fingerprint, dir, resume, None, progress)?.ok_or_else(|| RunError::Input("stopped".into()))
}

/// As `tune`, stopping after `stop_after` generations of this call (an interruption, for tests):
/// then `None`, with the checkpoint written.
pub fn tune_until(
    spec: &TuneSpec,
    fingerprint: &str,
    dir: &Path,
    resume: bool,
    stop_after: Option<usize>,
    progress: &(dyn Fn(&GenerationReport) + Sync),
) -> Result<Option<TuneResult>, RunError> {
    let ck_path = dir.join("checkpoint.json");
    let x0: Vec<f64> = spec.parameters.iter().map(|p| p.unit(p.start)).collect();
    let settings = CmaesSettings { sigma0: spec.sigma0, ..CmaesSettings::new(x0.clone(), spec.budget, spec.seed) };
    let (mut st, mut history) = if resume && ck_path.exists() {
        let bad = |m: String| RunError::Input(format!("{}: {m}; remove it or drop --resume", ck_path.display()));
        let meta = std::fs::metadata(&ck_path).map_err(|e| RunError::io(&ck_path, e))?;
        if !meta.is_file() || meta.len() > MAX_CHECKPOINT_BYTES {
            return Err(bad(format!("not a regular file of at most {MAX_CHECKPOINT_BYTES} bytes")));
        }
        let text = std::fs::read_to_string(&ck_path).map_err(|e| RunError::io(&ck_path, e))?;
        let ck: Checkpoint =
            serde_json::from_str(&text).map_err(|e| bad(format!("not a rotorlab tuning checkpoint ({e})")))?;
        if ck.fingerprint != fingerprint {
            return Err(bad("written for another spec (or another version of a file it names)".into()));
        }
        ck.state.check(&settings).map_err(bad)?;
        check_history(&ck.history, &ck.state, spec).map_err(bad)?;
        (ck.state, ck.history)
    } else {
        (CmaesState::new(settings), Vec::new())
    };
    let mut generations = 0;
    while !st.done() {
        if stop_after.is_some_and(|n| generations >= n) {
            return Ok(None);
        }
        generations += 1;
        let (xs, _) = st.ask();
        let points = evaluate_all(spec, &spec.train, &xs);
        let costs: Vec<f64> = points.iter().map(|p| p.cost).collect();
        for (x, p) in xs.iter().zip(&points) {
            history.push(Evaluation {
                index: history.len(),
                restart: st.restart,
                generation: st.generation,
                values: spec.parameters.iter().zip(x).map(|(p, u)| p.value(*u)).collect(),
                cost: p.cost,
                invalid: p.invalid_flights > 0,
            });
        }
        let (restart, generation) = (st.restart, st.generation);
        st.tell(&xs, &costs);
        let ck = Checkpoint { fingerprint: fingerprint.to_string(), state: st.clone(), history: history.clone() };
        let json = serde_json::to_string(&ck).map_err(|e| RunError::io(&ck_path, std::io::Error::other(e)))?;
        write_text_durable(&ck_path, &json)?;
        progress(&GenerationReport {
            restart,
            generation,
            evaluations: st.evaluations,
            best_so_far: st.best_f,
            generation_median: crate::stats::median(&costs),
            sigma: st.sigma,
        });
    }
    let best_unit = st.best_x.clone();
    // The start flies the parameters' start values exactly: the contender as it is shipped.
    let (start, best) = (spec.start_values(), spec.values(&best_unit));
    let cost_on = |flights: &[Scenario], v: &[f64]| evaluate_values(spec, flights, &[v.to_vec()]).remove(0).cost;
    let (train_cost_start, train_cost_best) = (cost_on(&spec.train, &start), cost_on(&spec.train, &best));
    let (test_cost_best, test_cost_start) = if spec.test.is_empty() {
        (None, None)
    } else {
        (Some(cost_on(&spec.test, &best)), Some(cost_on(&spec.test, &start)))
    };
    let best_scenario = spec.scenario_with(&spec.train[0], &best).map_err(RunError::Input)?;
    let best_scenario_cost = cost_on(&spec.train[..1], &best);
    Ok(Some(TuneResult {
        history,
        start_values: start,
        best_values: best,
        best_unit,
        train_cost_best,
        train_cost_start,
        test_cost_best,
        test_cost_start,
        best_scenario,
        best_scenario_cost,
    }))
}

/// The convergence test: the best training cost may improve by at most this share over the last
/// `CONVERGED_TAIL` of the evaluations.
pub const CONVERGED_GAIN: f64 = 0.01;
/// Share of the evaluations, at the end, over which `CONVERGED_GAIN` is measured.
pub const CONVERGED_TAIL: f64 = 0.25;

impl TuneResult {
    /// The best training cost after each evaluation (the convergence curve).
    pub fn best_so_far(&self) -> Vec<f64> {
        let mut best = f64::INFINITY;
        self.history
            .iter()
            .map(|e| {
                best = best.min(e.cost);
                best
            })
            .collect()
    }

    /// (best after 50 % of the evaluations, after 75 %, at the end, converged): converged when the
    /// last quarter improved the best by less than `CONVERGED_GAIN` of it.
    pub fn convergence(&self) -> (f64, f64, f64, bool) {
        let b = self.best_so_far();
        let at = |f: f64| b.get(((f * b.len() as f64).ceil() as usize).saturating_sub(1)).copied().unwrap_or(f64::NAN);
        let (half, tail, end) = (at(0.5), at(1.0 - CONVERGED_TAIL), at(1.0));
        (half, tail, end, tail - end <= CONVERGED_GAIN * end.abs())
    }

    /// Evaluations whose point made a training scenario invalid (flown at no cost but the penalty).
    pub fn invalid_evaluations(&self) -> usize {
        self.history.iter().filter(|e| e.invalid).count()
    }

    /// Tuned parameters that end within 1 % of their range's width of a bound: (name, the bound's
    /// value, "min" or "max"). The optimum may lie outside the range: widen it.
    pub fn at_bounds<'a>(&self, spec: &'a TuneSpec) -> Vec<(&'a str, f64, &'static str)> {
        spec.parameters
            .iter()
            .zip(&self.best_unit)
            .filter_map(|(p, u)| {
                if *u <= AT_BOUND {
                    Some((p.name.as_str(), p.min, "min"))
                } else if *u >= 1.0 - AT_BOUND {
                    Some((p.name.as_str(), p.max, "max"))
                } else {
                    None
                }
            })
            .collect()
    }
}

/// A tuned parameter this close to a bound, in unit coordinates (on the log scale where the
/// search is), is reported as ending at it.
pub const AT_BOUND: f64 = 0.01;

/// The cost of a written scenario (best.toml) under the spec's weights: what `tune.md` reports
/// for it.
pub fn scenario_cost(spec: &TuneSpec, sc: &Scenario) -> Result<f64, RunError> {
    let r = fly_scenario_logging(sc, Logging::Off)?;
    Ok(flight_cost(&spec.cost, spec.divergence_penalty, &r.flight.outcome, &r.metrics, sc.duration_s))
}
