//! Beyond the paper: every contender on the rigid body, along the helix and the circle, nominal and
//! under the paper's disturbance, at 1 ms, each cell set up as in the paper matrix. Typed rows and
//! the ranking behind the verdict "where does FBSC rank".

use crate::contenders::Contender;
use crate::paper::{PaperCase, PaperController, PaperSettings, PaperTrajectory, DISTURBED, TRAJECTORIES};
use crate::RunError;
use rotorlab::metrics::Metrics;
use rotorlab::scenario::{PlantKind, Scenario};
use rotorlab::sim::Outcome;
use rotorlab::{Logging, RunResult};

/// Control period of the comparison, s.
pub const PERIOD_S: f64 = 0.001;

/// One cell: a trajectory, with or without the disturbance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeyondCell {
    /// The paper's trajectory flown.
    pub trajectory: PaperTrajectory,
    /// Under the paper's disturbance.
    pub disturbed: bool,
}

impl BeyondCell {
    /// "helix nominal", "circle disturbed", ...
    pub fn name(&self) -> String {
        format!("{} {}", self.trajectory.name(), if self.disturbed { "disturbed" } else { "nominal" })
    }
}

/// The cells, in order.
pub fn cells() -> Vec<BeyondCell> {
    TRAJECTORIES
        .iter()
        .flat_map(|&trajectory| DISTURBED.map(|disturbed| BeyondCell { trajectory, disturbed }))
        .collect()
}

/// A flown (cell, contender).
#[derive(Debug, Clone)]
pub struct BeyondRow {
    /// The cell flown.
    pub cell: BeyondCell,
    /// The contender's label.
    pub contender: String,
    /// How the flight ended.
    pub outcome: Outcome,
    /// The flight's metrics.
    pub metrics: Metrics,
    /// Tilt, rotor saturation and acceleration, limit cycle, from the flight's 100 Hz log
    /// (`paper::LOG_INTERVAL_S`: the samples the run folder keeps, whatever the log held).
    pub vitals: rotorlab::vitals::Vitals,
}

/// The vitals of a beyond flight on its 100 Hz samples (the same numbers with or without figures).
fn vitals_of(sc: &Scenario, r: &RunResult) -> rotorlab::vitals::Vitals {
    let every = crate::paper::log_every(PERIOD_S);
    let cfg = rotorlab::vitals::VitalsConfig::new(sc.metrics.settle_time_s, sc.plant.rotor_speed_range_radps());
    if sc.output.log_every == 1 && every > 1 {
        rotorlab::vitals::assess(&r.flight.log.decimated(every), &cfg)
    } else {
        rotorlab::vitals::assess(&r.flight.log, &cfg)
    }
}

/// The cells as a battery (one condition per cell, one flight each) and the rows as its flights,
/// for `battery::verdict`: failures, limit cycles, effort, the Pareto front and the weightings.
pub fn as_battery(
    rows: &[BeyondRow],
    contenders: &[Contender],
    settings: &PaperSettings,
) -> (crate::battery::Battery, Vec<crate::battery::FlightRow>) {
    let cs = cells();
    let conditions = cs
        .iter()
        .map(|cell| crate::battery::Condition {
            name: cell.name(),
            axes: [
                cell.trajectory.name().to_string(),
                "paper".into(),
                if cell.disturbed { "sine" } else { "calm" }.into(),
                "paper".into(),
            ],
            flights: contenders.first().map(|c| vec![scenario(*cell, c, settings)]).unwrap_or_default(),
        })
        .collect();
    let battery = crate::battery::Battery {
        name: "beyond".into(),
        version: 1,
        description: "the paper's helix and circle on the rigid body, nominal and under the paper's sine, 1 ms".into(),
        conditions,
        fingerprint: crate::fs::fingerprint(&format!("beyond|{settings:?}")),
    };
    let mut out = Vec::new();
    for c in contenders {
        for (i, cell) in cs.iter().enumerate() {
            if let Some(r) = rows.iter().find(|r| r.cell == *cell && r.contender == c.label) {
                out.push(crate::battery::FlightRow {
                    contender: c.label.clone(),
                    condition: i,
                    flight: 0,
                    outcome: r.outcome,
                    metrics: r.metrics.clone(),
                    vitals: r.vitals,
                });
            }
        }
    }
    (battery, out)
}

impl BeyondRow {
    /// Folder name, e.g. `rigid-helix-disturbed-1ms-se3`.
    pub fn id(&self) -> String {
        format!(
            "rigid-{}-{}-1ms-{}",
            self.cell.trajectory.name(),
            if self.cell.disturbed { "disturbed" } else { "nominal" },
            self.contender
        )
    }
}

/// The scenario of a cell under a contender: the paper matrix's rigid-body cell at 1 ms.
pub fn scenario(cell: BeyondCell, c: &Contender, settings: &PaperSettings) -> Scenario {
    let case = PaperCase {
        plant: PlantKind::RigidBody,
        trajectory: cell.trajectory,
        disturbed: cell.disturbed,
        control_period_s: PERIOD_S,
        controller: PaperController::Bsc,
    };
    let mut sc = case.scenario(settings);
    sc.controller = c.config(PERIOD_S);
    sc.name = format!(
        "rigid-{}-{}-1ms-{}",
        cell.trajectory.name(),
        if cell.disturbed { "disturbed" } else { "nominal" },
        c.label
    );
    sc.description = format!("rotorlab paper, beyond the paper: {}", sc.name);
    sc
}

/// Flies every cell with every contender on all cores (side by side in lanes, `crate::flights`);
/// `each` sees each run (to write it).
pub fn run<F>(contenders: &[Contender], settings: &PaperSettings, each: F) -> Result<Vec<BeyondRow>, RunError>
where
    F: Fn(&BeyondRow, &Scenario, &RunResult) -> Result<(), RunError> + Sync,
{
    let jobs: Vec<(BeyondCell, &Contender)> =
        cells().into_iter().flat_map(|cell| contenders.iter().map(move |c| (cell, c))).collect();
    let scs: Vec<Scenario> = jobs.iter().map(|(cell, c)| scenario(*cell, c, settings)).collect();
    crate::flights::fly_each(&scs, Logging::Scenario, |i, r| {
        let (cell, c) = jobs[i];
        let row = BeyondRow {
            cell,
            contender: c.label.clone(),
            outcome: r.flight.outcome,
            metrics: r.metrics.clone(),
            vitals: vitals_of(&scs[i], &r),
        };
        each(&row, &scs[i], &r)?;
        Ok(row)
    })
}

/// Whether two scenarios fly the same flight: equal but for their name, their description and
/// the controller's label where that label is what the controller would be called anyway (it
/// names the log's controller column, nothing else).
pub fn same_flight(a: &Scenario, b: &Scenario) -> bool {
    let norm = |s: &Scenario| {
        let mut s = s.clone();
        s.name.clear();
        s.description.clear();
        let label = s.controller.label();
        s.controller.set_name(&label);
        s
    };
    norm(a) == norm(b)
}

/// Who asked for a flight: a case of the matrix or a job beyond it (indices into their lists).
#[derive(Debug, Clone, Copy)]
enum Asker {
    Matrix(usize),
    Beyond(usize),
}

/// The paper matrix (`paper::run_cases`) and the flights beyond it (`run`) on all cores at once,
/// with each callback seeing each of its runs. A flight both ask for (the rigid-body cells at
/// 1 ms of the contenders that are also the paper's: BSC, BSC-sat, FBSC, when their settings are
/// the built-ins) is flown once and handed to both while it is in memory: the same results as
/// the two calls in turn, with 12 of the 76 flights not flown twice and no wait between them.
/// `each_beyond`'s last argument is then the matrix's case of that flight, which `each_case`
/// was handed just before on the same thread (a run folder it wrote can be copied from, not
/// written again: `run_folder::write_run_copying`); `None` for a flight the matrix did not ask for.
pub fn run_with_matrix<F, G>(
    cases: &[PaperCase],
    contenders: &[Contender],
    settings: &PaperSettings,
    each_case: F,
    each_beyond: G,
) -> Result<(Vec<crate::paper::CaseResult>, Vec<BeyondRow>), RunError>
where
    F: Fn(&crate::paper::CaseResult, &RunResult) -> Result<(), RunError> + Sync,
    G: Fn(&BeyondRow, &Scenario, &RunResult, Option<&crate::paper::CaseResult>) -> Result<(), RunError> + Sync,
{
    let matrix: Vec<Scenario> = cases.iter().map(|c| c.scenario(settings)).collect();
    let jobs: Vec<(BeyondCell, &Contender)> =
        cells().into_iter().flat_map(|cell| contenders.iter().map(move |c| (cell, c))).collect();
    let beyond: Vec<Scenario> = jobs.iter().map(|(cell, c)| scenario(*cell, c, settings)).collect();
    // The distinct flights, each with everyone who asked for it (in the order asked).
    let mut flights: Vec<(&Scenario, Vec<Asker>)> = Vec::new();
    let asked = matrix.iter().enumerate().map(|(i, sc)| (sc, Asker::Matrix(i)));
    for (sc, who) in asked.chain(beyond.iter().enumerate().map(|(j, sc)| (sc, Asker::Beyond(j)))) {
        match flights.iter_mut().find(|(flown, _)| same_flight(flown, sc)) {
            Some((_, askers)) => askers.push(who),
            None => flights.push((sc, vec![who])),
        }
    }
    // 76 values, each moved once: their size does not matter.
    #[allow(clippy::large_enum_variant)]
    enum Done {
        Case(usize, crate::paper::CaseResult),
        Row(usize, BeyondRow),
    }
    // Side by side in lanes where they may share them (`crate::flights`).
    let distinct: Vec<Scenario> = flights.iter().map(|(sc, _)| (*sc).clone()).collect();
    let done: Vec<Vec<Done>> = crate::flights::fly_each(&distinct, Logging::Scenario, |f, r| {
        // The matrix asks first (`asked` above): its case is there for the rows after it.
        let mut twin: Option<usize> = None;
        let mut done: Vec<Done> = Vec::with_capacity(flights[f].1.len());
        for who in &flights[f].1 {
            match *who {
                Asker::Matrix(i) => {
                    let cr = crate::paper::CaseResult::of(cases[i], &matrix[i], &r);
                    each_case(&cr, &r)?;
                    twin = Some(done.len());
                    done.push(Done::Case(i, cr));
                }
                Asker::Beyond(j) => {
                    let (cell, c) = jobs[j];
                    let row = BeyondRow {
                        cell,
                        contender: c.label.clone(),
                        outcome: r.flight.outcome,
                        metrics: r.metrics.clone(),
                        vitals: vitals_of(&beyond[j], &r),
                    };
                    let case = match twin.map(|k| &done[k]) {
                        Some(Done::Case(_, cr)) => Some(cr),
                        _ => None,
                    };
                    each_beyond(&row, &beyond[j], &r, case)?;
                    done.push(Done::Row(j, row));
                }
            }
        }
        Ok(done)
    })?;
    let mut results: Vec<Option<crate::paper::CaseResult>> = (0..cases.len()).map(|_| None).collect();
    let mut rows: Vec<Option<BeyondRow>> = (0..jobs.len()).map(|_| None).collect();
    for d in done.into_iter().flatten() {
        match d {
            Done::Case(i, cr) => results[i] = Some(cr),
            Done::Row(j, row) => rows[j] = Some(row),
        }
    }
    // Every case and job was asked for exactly once above.
    Ok((results.into_iter().flatten().collect(), rows.into_iter().flatten().collect()))
}

/// A contender's standing over the cells: ranks by IAE of x + y + z (1 best; a diverged flight
/// ranks below every flight that flew, ties among diverged flights by how long they flew).
#[derive(Debug, Clone, PartialEq)]
pub struct Standing {
    /// The contender's label.
    pub contender: String,
    /// Rank in each cell, in `cells()` order.
    pub ranks: Vec<usize>,
    /// Mean of `ranks`.
    pub mean_rank: f64,
    /// Cells in which it diverged.
    pub diverged: usize,
    /// Median over the cells flown of the RMSE after t_s (worst axis), m.
    pub median_rmse_after_m: f64,
    /// Median over the cells flown of the chattering (TV/s summed over the inputs).
    pub median_tv_per_s: f64,
}

/// Standings, best mean rank first.
pub fn standings(rows: &[BeyondRow], contenders: &[Contender]) -> Vec<Standing> {
    let cs = cells();
    let mut out: Vec<Standing> = contenders
        .iter()
        .map(|c| {
            let mine: Vec<&BeyondRow> = rows.iter().filter(|r| r.contender == c.label).collect();
            let ranks: Vec<usize> = cs
                .iter()
                .map(|cell| {
                    let key = |r: &BeyondRow| match r.outcome {
                        Outcome::Completed => (0, r.metrics.iae_xyz()),
                        Outcome::Diverged { t_s, .. } => (1, -t_s),
                    };
                    let in_cell: Vec<&BeyondRow> = rows.iter().filter(|r| r.cell == *cell).collect();
                    let me = in_cell.iter().find(|r| r.contender == c.label).map(|r| key(r));
                    match me {
                        None => in_cell.len(),
                        Some(k) => {
                            1 + in_cell
                                .iter()
                                .filter(|r| {
                                    let o = key(r);
                                    o.0 < k.0 || (o.0 == k.0 && o.1 < k.1)
                                })
                                .count()
                        }
                    }
                })
                .collect();
            let flew: Vec<&&BeyondRow> = mine.iter().filter(|r| !r.outcome.diverged()).collect();
            let rm: Vec<f64> = flew.iter().map(|r| r.metrics.worst_rmse_after_settle_m()).collect();
            let tv: Vec<f64> = flew.iter().map(|r| r.metrics.tv_per_s_total()).collect();
            Standing {
                contender: c.label.clone(),
                mean_rank: ranks.iter().sum::<usize>() as f64 / ranks.len().max(1) as f64,
                ranks,
                diverged: mine.len() - flew.len(),
                median_rmse_after_m: crate::stats::median(&rm),
                median_tv_per_s: crate::stats::median(&tv),
            }
        })
        .collect();
    out.sort_by(|a, b| a.mean_rank.total_cmp(&b.mean_rank));
    out
}
