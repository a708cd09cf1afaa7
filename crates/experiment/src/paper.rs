//! The paper's experiment matrix (spec section 4): controllers {BSC (sgn), BSC-sat, FBSC} x
//! {nominal, disturbed (1.5 sin t)} x {helix, circle} x {1 ms, 10 ms} x {paper model, rigid body},
//! and the verdicts on the paper's claims as typed rows (`report` renders them).

use crate::stats::{geomean, median};
use crate::RunError;
use rotorlab::control::{fbsc, BacksteppingConfig, BscGains, ControllerConfig, SwitchingConfig};
use rotorlab::disturbance::Disturbance;
use rotorlab::metrics::Metrics;
use rotorlab::scenario::{Initial, PlantKind, Scenario};
use rotorlab::sim::Outcome;
use rotorlab::trajectory::TrajectoryConfig;
use rotorlab::{Logging, RunResult};
use serde::Serialize;

/// The three controllers compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperController {
    /// Backstepping with the sgn switching term.
    Bsc,
    /// Backstepping with a saturated (boundary-layer) switching term.
    BscSat,
    /// Fuzzy backstepping: the switching term through the paper's 7x7 fuzzy system.
    Fbsc,
}

impl PaperController {
    /// The three, in table order.
    pub const ALL: [PaperController; 3] = [PaperController::Bsc, PaperController::BscSat, PaperController::Fbsc];
    /// Label in tables and run ids (`bsc`, `bsc_sat`, `fbsc`).
    pub fn name(self) -> &'static str {
        match self {
            PaperController::Bsc => "bsc",
            PaperController::BscSat => "bsc_sat",
            PaperController::Fbsc => "fbsc",
        }
    }
}

/// Settings of the whole campaign.
///
/// The boundary layer is sized per channel and control period as Phi_c = kappa T Delta_c: the
/// switching term can move s by about T Delta_c per sample, and a layer narrower than that
/// (kappa < 1/2) is crossed in one step and chatters like sgn (the sweep shows it). kappa is
/// dimensionless and the same at 1 ms and 10 ms.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperSettings {
    /// Flight duration, s (default 100).
    pub duration_s: f64,
    /// kappa: boundary-layer width in units of the per-sample switching step T Delta.
    pub layer_number: f64,
    /// FBSC rate scale as a fraction rho of min(1/k, Phi/Delta) per channel.
    pub rate_fraction: f64,
    /// What each run folder keeps of its log (default: one sample per `THINNED_INTERVAL_S`).
    pub logs: Logs,
    /// Keep only the written samples in memory (`output.log_every`): for a campaign that draws
    /// no figures (the report bins every sample of each flight while it is in memory).
    pub thin_logs: bool,
}

/// Default kappa and rho, chosen by the sweep of docs/reproduction.md.
pub const DEFAULT_LAYER_NUMBER: f64 = 2.0;

impl Default for PaperSettings {
    fn default() -> Self {
        Self {
            duration_s: 100.0,
            layer_number: DEFAULT_LAYER_NUMBER,
            rate_fraction: fbsc::DEFAULT_RATE_FRACTION,
            logs: Logs::Thinned,
            thin_logs: false,
        }
    }
}

impl PaperSettings {
    /// Phi per channel (z, phi, theta, psi) at control period T.
    pub fn boundary(&self, control_period_s: f64) -> [f64; 4] {
        BscGains::default().deltas().map(|d| self.layer_number * control_period_s * d)
    }
}

/// Interval of the samples kept in each run's timeseries.csv and in the comparison figures, s
/// (the metrics always use every sample).
pub const LOG_INTERVAL_S: f64 = 0.01;

/// What a campaign's run folders keep of each flight's log (`rotorlab paper --logs`); the
/// metrics, the figures and report.html never depend on it (they read the flights in memory).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Logs {
    /// No timeseries.csv: metrics.json and scenario.toml only.
    None,
    /// timeseries.csv at one sample per `THINNED_INTERVAL_S` (and the last).
    #[default]
    Thinned,
    /// timeseries.csv with every control sample.
    Full,
}

/// Interval of the samples a thinned run folder keeps, s: 10 Hz, a tenth of the 100 Hz of the
/// comparison figures (`LOG_INTERVAL_S`), enough for `rotorlab plot` and `compare` of a run.
pub const THINNED_INTERVAL_S: f64 = 0.1;

/// Keep every n-th sample at `control_period_s` for a `LOG_INTERVAL_S` log.
pub fn log_every(control_period_s: f64) -> usize {
    ((LOG_INTERVAL_S / control_period_s).round() as usize).max(1)
}

/// The trajectories of the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperTrajectory {
    /// The paper's helix.
    Helix,
    /// A circle at `CIRCLE_ALTITUDE_M`.
    Circle,
}

impl PaperTrajectory {
    /// Name in tables and run ids.
    pub fn name(self) -> &'static str {
        match self {
            PaperTrajectory::Helix => "helix",
            PaperTrajectory::Circle => "circle",
        }
    }
}

/// The axes of the matrix, in the order of its cells.
pub const PLANTS: [PlantKind; 2] = [PlantKind::Paper, PlantKind::RigidBody];
/// The trajectories, in cell order.
pub const TRAJECTORIES: [PaperTrajectory; 2] = [PaperTrajectory::Helix, PaperTrajectory::Circle];
/// The control periods, s, in cell order.
pub const PERIODS_S: [f64; 2] = [0.001, 0.01];
/// Nominal, then under the paper's disturbance.
pub const DISTURBED: [bool; 2] = [false, true];

/// Short name of a plant in run ids ("paper", "rigid").
pub fn plant_tag(p: PlantKind) -> &'static str {
    p.tag()
}

/// Name of a plant in tables ("design model", "rigid body").
pub fn plant_title(p: PlantKind) -> &'static str {
    p.title()
}

/// Altitude of the circle, m.
pub const CIRCLE_ALTITUDE_M: f64 = 1.0;

/// One cell of the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperCase {
    /// The plant flown.
    pub plant: PlantKind,
    /// The trajectory.
    pub trajectory: PaperTrajectory,
    /// Under the paper's disturbance (1.5 sin t).
    pub disturbed: bool,
    /// Control period T, s.
    pub control_period_s: f64,
    /// The controller.
    pub controller: PaperController,
}

impl PaperCase {
    /// Folder name, e.g. `paper-helix-disturbed-1ms-fbsc`.
    pub fn id(&self) -> String {
        format!(
            "{}-{}-{}-{}ms-{}",
            plant_tag(self.plant),
            self.trajectory.name(),
            if self.disturbed { "disturbed" } else { "nominal" },
            (self.control_period_s * 1000.0).round() as u32,
            self.controller.name()
        )
    }

    /// The scenario: the embedded paper default with this cell's choices.
    pub fn scenario(&self, s: &PaperSettings) -> Scenario {
        let mut sc = Scenario::paper_default();
        sc.name = self.id();
        sc.description = format!("rotorlab paper matrix: {}", self.id());
        sc.duration_s = s.duration_s;
        sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(s.duration_s / 2.0);
        sc.control_period_s = self.control_period_s;
        sc.plant.model = self.plant;
        if self.trajectory == PaperTrajectory::Circle {
            // At 1 m altitude, starting there at rest above the origin: the same 1 m lateral offset
            // as the helix. Starting on the ground instead (a 1 m climb at once) makes all three
            // controllers diverge within 0.5 s: the climb thrust triples u_s/m in the x-theta
            // cross term (beta1/beta2)(u_s/m)(e6 + alpha5 e5) and with it the demanded pitch rate
            // (measured; docs/reproduction.md).
            sc.trajectory =
                TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 0.5, altitude_m: CIRCLE_ALTITUDE_M };
            sc.initial = Initial::at_rest([0.0, 0.0, CIRCLE_ALTITUDE_M]);
        }
        sc.disturbance = if self.disturbed { Disturbance::paper() } else { Disturbance::none() };
        sc.controller = controller(self.controller, s, self.control_period_s);
        let mem = log_every(self.control_period_s);
        let file = match s.logs {
            Logs::Full => 1,
            Logs::Thinned => ((THINNED_INTERVAL_S / self.control_period_s).round() as usize).max(1),
            Logs::None => mem,
        };
        // Either the log keeps every sample and the file every n-th, or the log keeps the
        // `LOG_INTERVAL_S` samples (the vitals') and the file every n-th of those: the same
        // samples reach timeseries.csv.
        (sc.output.log_every, sc.output.every) =
            if !s.thin_logs || file == 1 { (1, file) } else { (mem, (file / mem).max(1)) };
        sc
    }

    /// The same cell under another controller.
    pub fn with(&self, controller: PaperController) -> PaperCase {
        PaperCase { controller, ..*self }
    }
}

/// A controller of the matrix as a scenario's `[controller]` under the campaign settings.
pub fn controller(c: PaperController, s: &PaperSettings, control_period_s: f64) -> ControllerConfig {
    ControllerConfig::Backstepping(BacksteppingConfig::with_switching(switching(c, s, control_period_s)))
}

/// The switching law of a controller under the campaign settings.
pub fn switching(c: PaperController, s: &PaperSettings, control_period_s: f64) -> SwitchingConfig {
    let boundary = s.boundary(control_period_s);
    match c {
        PaperController::Bsc => SwitchingConfig::Sgn,
        PaperController::BscSat => SwitchingConfig::Sat { boundary },
        // tau_d = rho min(1/k, Phi/Delta) per channel, by `SwitchingConfig::rate_scales`.
        PaperController::Fbsc => SwitchingConfig::Fuzzy {
            boundary,
            rate_scale_s: None,
            rate_fraction: Some([s.rate_fraction; 4]),
            system: None,
            rate_filter_s: 0.0,
        },
    }
}

/// The 48 cells, in a fixed order.
pub fn matrix() -> Vec<PaperCase> {
    let mut v = Vec::new();
    for plant in PLANTS {
        for trajectory in TRAJECTORIES {
            for control_period_s in PERIODS_S {
                for disturbed in DISTURBED {
                    for controller in PaperController::ALL {
                        v.push(PaperCase { plant, trajectory, disturbed, control_period_s, controller });
                    }
                }
            }
        }
    }
    v
}

/// A flown cell.
#[derive(Debug, Clone)]
pub struct CaseResult {
    /// The cell.
    pub case: PaperCase,
    /// The scenario it was flown as.
    pub scenario: Scenario,
    /// How the flight ended.
    pub outcome: Outcome,
    /// The flight's metrics.
    pub metrics: Metrics,
    /// Control samples flown.
    pub samples: usize,
}

impl CaseResult {
    /// Cell `case`, flown as `scenario`, with result `r`.
    pub fn of(case: PaperCase, scenario: &Scenario, r: &RunResult) -> Self {
        CaseResult {
            case,
            outcome: r.flight.outcome,
            metrics: r.metrics.clone(),
            samples: r.flight.samples,
            scenario: scenario.clone(),
        }
    }
}

/// Flies the cells on all cores, side by side in lanes where they share a plant, a path and a
/// timing (`crate::flights`); `each` sees every finished run (in completion order) with its
/// full result, to write it and report progress. The returned results are in the cells' order.
pub fn run_cases<F>(cases: &[PaperCase], s: &PaperSettings, each: F) -> Result<Vec<CaseResult>, RunError>
where
    F: Fn(&CaseResult, &RunResult) -> Result<(), RunError> + Sync,
{
    let scs: Vec<Scenario> = cases.iter().map(|c| c.scenario(s)).collect();
    crate::flights::fly_each(&scs, Logging::Scenario, |i, r| {
        let cr = CaseResult::of(cases[i], &scs[i], &r);
        each(&cr, &r)?;
        Ok(cr)
    })
}

/// The result of `case` among `rs`.
pub fn find<'a>(rs: &'a [CaseResult], case: &PaperCase) -> Option<&'a CaseResult> {
    rs.iter().find(|r| r.case == *case)
}

/// A verdict on one of the paper's claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The numbers support the claim.
    Holds,
    /// The numbers contradict it.
    DoesNotHold,
    /// Some cells support it, others do not.
    Mixed,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "does not hold",
            Verdict::Mixed => "mixed",
        })
    }
}

/// How FBSC fared against another controller over pairs of cells identical but for it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RatioEvidence {
    /// What was compared, in words.
    pub what: &'static str,
    /// FBSC / other per pair where both flew (< 1 favours FBSC).
    pub ratios: Vec<f64>,
    /// Pairs where both flew won by FBSC (ratio below 1) and lost.
    pub better: usize,
    /// Pairs where both flew lost by FBSC (ratio above 1).
    pub worse: usize,
    /// Pairs where only the other controller diverged, only FBSC, both.
    pub only_other_diverged: usize,
    /// Pairs where only FBSC diverged.
    pub only_fbsc_diverged: usize,
    /// Pairs where both diverged.
    pub both_diverged: usize,
}

impl RatioEvidence {
    /// Median of `ratios`.
    pub fn median(&self) -> f64 {
        median(&self.ratios)
    }
    /// (smallest, largest) of `ratios`; (inf, -inf) when empty.
    pub fn range(&self) -> (f64, f64) {
        self.ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), r| (l.min(*r), h.max(*r)))
    }
}

/// The numbers behind a verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Evidence {
    /// FBSC against another controller over paired cells.
    Ratios(RatioEvidence),
    /// FBSC's circle cells: how many fly with a steady-state RMSE below `bound_m` on every axis.
    Circle {
        /// Cells that flew within the bound.
        ok: usize,
        /// FBSC's circle cells.
        total: usize,
        /// The bound on the worst axis's RMSE after t_s, m.
        bound_m: f64,
        /// Worst-axis RMSE after t_s, largest over the cells that flew, m.
        worst_rmse_m: f64,
        /// Ids of the cells that diverged.
        diverged: Vec<String>,
    },
}

/// A claim, our verdict, and the numbers behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClaimVerdict {
    /// The paper's claim, in words.
    pub claim: &'static str,
    /// Our verdict on it.
    pub verdict: Verdict,
    /// The numbers behind the verdict.
    pub evidence: Evidence,
}

fn same_cell(a: &PaperCase, b: &PaperCase) -> bool {
    a.with(b.controller) == *b
}

/// Pairs (FBSC, other) of cells identical but for the controller.
type Pair<'a> = (&'a CaseResult, &'a CaseResult);

fn pairs(rs: &[CaseResult], other: PaperController, keep: impl Fn(&PaperCase) -> bool) -> Vec<Pair<'_>> {
    rs.iter()
        .filter(|r| r.case.controller == PaperController::Fbsc && keep(&r.case))
        .filter_map(|f| rs.iter().find(|o| o.case.controller == other && same_cell(&o.case, &f.case)).map(|o| (f, o)))
        .collect()
}

/// Verdict from per-pair ratios FBSC / other (< 1 favours FBSC), divergences counted apart.
fn ratio_verdict(
    claim: &'static str,
    what: &'static str,
    ps: &[Pair<'_>],
    ratio: impl Fn(&CaseResult, &CaseResult) -> f64,
) -> ClaimVerdict {
    let mut e = RatioEvidence {
        what,
        ratios: Vec::new(),
        better: 0,
        worse: 0,
        only_other_diverged: 0,
        only_fbsc_diverged: 0,
        both_diverged: 0,
    };
    for (f, b) in ps {
        match (f.outcome.diverged(), b.outcome.diverged()) {
            (false, false) => e.ratios.push(ratio(f, b)),
            (false, true) => e.only_other_diverged += 1,
            (true, false) => e.only_fbsc_diverged += 1,
            (true, true) => e.both_diverged += 1,
        }
    }
    // Wins and losses only where both flew: a cell where one diverged says nothing about the
    // metric (it is counted apart). A claim holds only if FBSC never diverged where BSC flew.
    e.better = e.ratios.iter().filter(|r| **r < 1.0).count();
    e.worse = e.ratios.iter().filter(|r| **r >= 1.0).count();
    let verdict = if e.worse == 0 && e.better > 0 && e.only_fbsc_diverged == 0 {
        Verdict::Holds
    } else if e.better == 0 && e.worse > 0 {
        Verdict::DoesNotHold
    } else {
        Verdict::Mixed
    };
    ClaimVerdict { claim, verdict, evidence: Evidence::Ratios(e) }
}

/// Per-input geometric mean of FBSC / BSC for a per-input metric, over the inputs the reference
/// controller used at all (an input that is exactly zero in both, as yaw torque on an undisturbed
/// design model, says nothing).
fn per_input(f: &CaseResult, b: &CaseResult, get: impl Fn(&rotorlab::metrics::InputMetrics) -> f64) -> f64 {
    let r: Vec<f64> = f
        .metrics
        .inputs
        .iter()
        .zip(b.metrics.inputs.iter())
        .filter(|(_, (_, bi))| get(bi) > 0.0)
        .map(|((_, fi), (_, bi))| get(fi) / get(bi))
        .collect();
    if r.is_empty() {
        1.0
    } else {
        geomean(&r)
    }
}

/// Steady-state RMSE bound of the circle claim, m.
pub const CIRCLE_RMSE_BOUND_M: f64 = 0.05;

/// The paper's claims, judged on the matrix.
pub fn verdicts(rs: &[CaseResult]) -> Vec<ClaimVerdict> {
    let all = pairs(rs, PaperController::Bsc, |_| true);
    let disturbed = pairs(rs, PaperController::Bsc, |c| c.disturbed);
    let mut v = vec![
        ratio_verdict(
            "FBSC lowers IAE under disturbance",
            "IAE of x + y + z over the whole flight, disturbed cells",
            &disturbed,
            |f, b| f.metrics.iae_xyz() / b.metrics.iae_xyz(),
        ),
        ratio_verdict(
            "FBSC lowers chattering",
            "total variation per second, geometric mean of FBSC / BSC over the four inputs, all cells",
            &all,
            |f, b| per_input(f, b, |i| i.total_variation_per_s),
        ),
        ratio_verdict(
            "FBSC needs less control energy",
            "control input energy (int (u_s - m g)^2 dt, int tau^2 dt), geometric mean of FBSC / BSC over the four inputs, all cells",
            &all,
            |f, b| per_input(f, b, |i| i.energy),
        ),
        ratio_verdict(
            "FBSC converges faster",
            "settling time into a 5 cm position band (never: the flight's duration), all cells",
            &all,
            |f, b| {
                let t = |r: &CaseResult| r.metrics.settling_time_s.unwrap_or(r.metrics.duration_s);
                t(f) / t(b)
            },
        ),
    ];
    // Robustness on the circle: every FBSC circle cell flies and settles within the bound.
    let circle: Vec<&CaseResult> = rs
        .iter()
        .filter(|r| r.case.controller == PaperController::Fbsc && r.case.trajectory == PaperTrajectory::Circle)
        .collect();
    let flew = || circle.iter().filter(|r| !r.outcome.diverged());
    let ok = flew().filter(|r| r.metrics.worst_rmse_after_settle_m() < CIRCLE_RMSE_BOUND_M).count();
    let worst = flew().map(|r| r.metrics.worst_rmse_after_settle_m()).fold(0.0, f64::max);
    let diverged: Vec<String> = circle.iter().filter(|r| r.outcome.diverged()).map(|r| r.case.id()).collect();
    v.push(ClaimVerdict {
        claim: "FBSC is robust on the circle",
        verdict: if ok == circle.len() && ok > 0 {
            Verdict::Holds
        } else if ok == 0 {
            Verdict::DoesNotHold
        } else {
            Verdict::Mixed
        },
        evidence: Evidence::Circle {
            ok,
            total: circle.len(),
            bound_m: CIRCLE_RMSE_BOUND_M,
            worst_rmse_m: worst,
            diverged,
        },
    });
    v
}

/// FBSC against BSC-sat, the comparison the paper leaves out: median ratios over cells where both
/// flew.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SatComparison {
    /// Median of FBSC / BSC-sat IAE (x + y + z, whole flight).
    pub iae_ratio: f64,
    /// Median of the per-input geometric mean of FBSC / BSC-sat chattering.
    pub chattering_ratio: f64,
    /// Pairs where both flew.
    pub pairs: usize,
}

/// FBSC against BSC-sat over the cells of `rs` identical but for the controller.
pub fn fbsc_vs_sat(rs: &[CaseResult]) -> SatComparison {
    let ps = pairs(rs, PaperController::BscSat, |_| true);
    let ok: Vec<_> = ps.iter().filter(|(f, s)| !f.outcome.diverged() && !s.outcome.diverged()).collect();
    let iae: Vec<f64> = ok.iter().map(|(f, s)| f.metrics.iae_xyz() / s.metrics.iae_xyz()).collect();
    let tv: Vec<f64> = ok.iter().map(|(f, s)| per_input(f, s, |i| i.total_variation_per_s)).collect();
    SatComparison { iae_ratio: median(&iae), chattering_ratio: median(&tv), pairs: ok.len() }
}
