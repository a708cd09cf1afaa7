//! The paper's experiment matrix (spec section 4): controllers {BSC (sgn), BSC-sat, FBSC} x
//! {nominal, disturbed (1.5 sin t)} x {helix, circle} x {1 ms, 10 ms} x {paper model, rigid body},
//! plus the Phi / tau_d sweep behind FBSC's defaults, and the verdicts on the paper's claims.

use super::{run, RunResult};
use crate::control::SwitchingConfig;
use crate::disturbance::Disturbance;
use crate::metrics::{Metrics, INPUTS};
use crate::scenario::{PlantKind, Scenario};
use crate::sim::Outcome;
use crate::trajectory::TrajectoryConfig;
use rayon::prelude::*;
use serde::Serialize;

/// The three controllers compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PaperController {
    Bsc,
    BscSat,
    Fbsc,
}

impl PaperController {
    pub const ALL: [PaperController; 3] = [PaperController::Bsc, PaperController::BscSat, PaperController::Fbsc];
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
    pub duration_s: f64,
    /// kappa: boundary-layer width in units of the per-sample switching step T Delta.
    pub layer_number: f64,
    /// FBSC rate scale as a fraction rho of min(1/k, Phi/Delta) per channel.
    pub rate_fraction: f64,
    /// Write every sample of each run (default: one per 10 ms).
    pub full_rate: bool,
}

/// Default kappa and rho, chosen by the sweep of docs/reproduction.md.
pub const DEFAULT_LAYER_NUMBER: f64 = 2.0;

impl Default for PaperSettings {
    fn default() -> Self {
        Self {
            duration_s: 100.0,
            layer_number: DEFAULT_LAYER_NUMBER,
            rate_fraction: crate::control::fbsc::DEFAULT_RATE_FRACTION,
            full_rate: false,
        }
    }
}

impl PaperSettings {
    /// Phi per channel (z, phi, theta, psi) at control period T.
    pub fn boundary(&self, control_period_s: f64) -> [f64; 4] {
        crate::control::BscGains::default().deltas().map(|d| self.layer_number * control_period_s * d)
    }
}

/// Altitude of the circle, m.
pub const CIRCLE_ALTITUDE_M: f64 = 1.0;

/// One cell of the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperCase {
    pub plant: PlantKind,
    pub trajectory: &'static str,
    pub disturbed: bool,
    pub control_period_s: f64,
    pub controller: PaperController,
}

impl PaperCase {
    /// Folder name, e.g. `paper-helix-disturbed-1ms-fbsc`.
    pub fn id(&self) -> String {
        let plant = match self.plant {
            PlantKind::Paper => "paper",
            PlantKind::RigidBody => "rigid",
        };
        format!(
            "{plant}-{}-{}-{}ms-{}",
            self.trajectory,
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
        if self.trajectory == "circle" {
            // At 1 m altitude, starting there at rest above the origin: the same 1 m lateral offset
            // as the helix. Starting on the ground instead (a 1 m climb at once) makes all three
            // controllers diverge within 0.5 s: the climb thrust triples u_s/m in the x-theta
            // cross term (beta1/beta2)(u_s/m)(e6 + alpha5 e5) and with it the demanded pitch rate
            // (measured; docs/reproduction.md).
            sc.trajectory =
                TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 0.5, altitude_m: CIRCLE_ALTITUDE_M };
            sc.initial.position_m = [0.0, 0.0, CIRCLE_ALTITUDE_M];
        }
        sc.disturbance = if self.disturbed { Disturbance::paper() } else { Disturbance::none() };
        sc.controller.switching = switching(self.controller, s, self.control_period_s);
        sc.output.every = if s.full_rate { 1 } else { ((0.01 / self.control_period_s).round() as usize).max(1) };
        sc
    }
}

/// The switching law of a controller under the campaign settings.
pub fn switching(c: PaperController, s: &PaperSettings, control_period_s: f64) -> SwitchingConfig {
    let boundary = s.boundary(control_period_s);
    match c {
        PaperController::Bsc => SwitchingConfig::Sgn,
        PaperController::BscSat => SwitchingConfig::Sat { boundary },
        PaperController::Fbsc => {
            let g = crate::control::BscGains::default();
            let (k, d) = (g.surface_gains(), g.deltas());
            let tau = std::array::from_fn(|c| s.rate_fraction * (1.0 / k[c]).min(boundary[c] / d[c]));
            SwitchingConfig::Fuzzy { boundary, rate_scale_s: Some(tau), system: None, rate_filter_s: 0.0 }
        }
    }
}

/// The 48 cells, in a fixed order.
pub fn matrix() -> Vec<PaperCase> {
    let mut v = Vec::new();
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        for trajectory in ["helix", "circle"] {
            for control_period_s in [0.001, 0.01] {
                for disturbed in [false, true] {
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
    pub case: PaperCase,
    pub scenario: Scenario,
    pub outcome: Outcome,
    pub metrics: Metrics,
    pub samples: usize,
}

/// Flies the cells on all cores; `each` sees every finished run (in completion order) with its
/// full result, to write it and report progress. The returned results are in the cells' order.
pub fn run_cases<F>(cases: &[PaperCase], s: &PaperSettings, each: F) -> Result<Vec<CaseResult>, String>
where
    F: Fn(&CaseResult, &RunResult) -> Result<(), String> + Sync,
{
    cases
        .par_iter()
        .map(|c| {
            let sc = c.scenario(s);
            let r = run(&sc)?;
            let cr = CaseResult {
                case: *c,
                outcome: r.flight.outcome,
                metrics: r.metrics.clone(),
                samples: r.flight.log.samples.len(),
                scenario: sc,
            };
            each(&cr, &r)?;
            Ok(cr)
        })
        .collect()
}

/// Position IAE after t_s summed over x, y, z.
pub fn iae_xyz(m: &Metrics, after_settle: bool) -> f64 {
    ["x", "y", "z"]
        .iter()
        .map(|c| if after_settle { m.tracking[*c].after_settle.iae } else { m.tracking[*c].whole.iae })
        .sum()
}

/// Largest steady-state RMSE over x, y, z, m.
pub fn worst_rmse_after(m: &Metrics) -> f64 {
    ["x", "y", "z"].iter().map(|c| m.tracking[*c].after_settle.rmse).fold(0.0, f64::max)
}

/// One point of the kappa / rho sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    pub control_period_s: f64,
    pub layer_number: f64,
    pub rate_fraction: f64,
    pub outcome: String,
    pub iae_xyz_after_settle: f64,
    pub worst_rmse_after_settle_m: f64,
    /// Sum over the four inputs of total variation per second, each divided by BSC-sgn's.
    pub chattering_vs_bsc: f64,
    /// Sum over the four inputs of energy, each divided by BSC-sgn's.
    pub energy_vs_bsc: f64,
}

/// The sweep behind FBSC's defaults: the disturbed helix on the design model at each control
/// period, kappa x rho, against BSC-sgn on the same flight.
pub fn fbsc_sweep(
    duration_s: f64,
    periods: &[f64],
    numbers: &[f64],
    fractions: &[f64],
) -> Result<Vec<SweepPoint>, String> {
    let base = PaperSettings { duration_s, ..PaperSettings::default() };
    let cell = |controller, control_period_s| PaperCase {
        plant: PlantKind::Paper,
        trajectory: "helix",
        disturbed: true,
        control_period_s,
        controller,
    };
    let bsc: Vec<Metrics> = periods
        .iter()
        .map(|&t| run(&cell(PaperController::Bsc, t).scenario(&base)).map(|r| r.metrics))
        .collect::<Result<_, _>>()?;
    let mut grid = Vec::new();
    for (pi, &t) in periods.iter().enumerate() {
        for &kappa in numbers {
            for &rho in fractions {
                grid.push((pi, t, kappa, rho));
            }
        }
    }
    grid.par_iter()
        .map(|&(pi, t, kappa, rho)| {
            let s = PaperSettings { layer_number: kappa, rate_fraction: rho, ..base.clone() };
            let r = run(&cell(PaperController::Fbsc, t).scenario(&s))?;
            let m = &r.metrics;
            let b = &bsc[pi];
            let ratio = |get: &dyn Fn(&Metrics, &str) -> f64| -> f64 {
                INPUTS.iter().map(|i| get(m, i) / get(b, i).max(1e-300)).sum::<f64>()
            };
            Ok(SweepPoint {
                control_period_s: t,
                layer_number: kappa,
                rate_fraction: rho,
                outcome: r.flight.outcome.to_string(),
                iae_xyz_after_settle: iae_xyz(m, true),
                worst_rmse_after_settle_m: worst_rmse_after(m),
                chattering_vs_bsc: ratio(&|m, i| m.inputs[i].total_variation_per_s),
                energy_vs_bsc: ratio(&|m, i| m.inputs[i].energy),
            })
        })
        .collect()
}

/// A verdict on one of the paper's claims.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Holds,
    DoesNotHold,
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

/// A claim, our verdict, and the numbers behind it.
#[derive(Debug, Clone, Serialize)]
pub struct ClaimVerdict {
    pub claim: &'static str,
    pub verdict: Verdict,
    pub detail: String,
}

fn same_cell(a: &PaperCase, b: &PaperCase) -> bool {
    a.plant == b.plant
        && a.trajectory == b.trajectory
        && a.disturbed == b.disturbed
        && a.control_period_s == b.control_period_s
}

/// Pairs (FBSC, other) of cells identical but for the controller.
type Pair<'a> = (&'a CaseResult, &'a CaseResult);

fn pairs(rs: &[CaseResult], other: PaperController, keep: impl Fn(&PaperCase) -> bool) -> Vec<Pair<'_>> {
    rs.iter()
        .filter(|r| r.case.controller == PaperController::Fbsc && keep(&r.case))
        .filter_map(|f| rs.iter().find(|o| o.case.controller == other && same_cell(&o.case, &f.case)).map(|o| (f, o)))
        .collect()
}

/// Three significant digits, in scientific notation below 0.01.
fn sig(v: f64) -> String {
    if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn geomean(v: &[f64]) -> f64 {
    (v.iter().map(|x| x.max(1e-300).ln()).sum::<f64>() / v.len().max(1) as f64).exp()
}

/// Verdict from ratios FBSC / BSC (< 1 favours FBSC), with divergences counted apart.
fn ratio_verdict(
    claim: &'static str,
    what: &str,
    ps: &[(&CaseResult, &CaseResult)],
    metric: impl Fn(&CaseResult) -> f64,
) -> ClaimVerdict {
    let mut ratios = Vec::new();
    let (mut fbsc_only, mut bsc_only, mut both) = (0, 0, 0);
    for (f, b) in ps {
        match (f.outcome.diverged(), b.outcome.diverged()) {
            (false, false) => ratios.push(metric(f) / metric(b)),
            (false, true) => fbsc_only += 1,
            (true, false) => bsc_only += 1,
            (true, true) => both += 1,
        }
    }
    let better = ratios.iter().filter(|r| **r < 1.0).count() + fbsc_only;
    let worse = ratios.iter().filter(|r| **r >= 1.0).count() + bsc_only;
    let verdict = if worse == 0 && better > 0 {
        Verdict::Holds
    } else if better == 0 {
        Verdict::DoesNotHold
    } else {
        Verdict::Mixed
    };
    let (lo, hi) = ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), r| (l.min(*r), h.max(*r)));
    let mut detail = format!(
        "{what}, FBSC / BSC over {} pairs where both flew: median {} (range {} to {}); FBSC better in {better}, worse in {worse}",
        ratios.len(),
        sig(median(ratios.clone())),
        sig(lo),
        sig(hi)
    );
    if fbsc_only + bsc_only + both > 0 {
        detail.push_str(&format!("; only BSC diverged in {fbsc_only}, only FBSC in {bsc_only}, both in {both}"));
    }
    ClaimVerdict { claim, verdict, detail }
}

/// Per-input geometric mean of FBSC / BSC for a per-input metric, over the inputs the reference
/// controller used at all (an input that is exactly zero in both, as yaw torque on an undisturbed
/// design model, says nothing).
fn per_input(f: &CaseResult, b: &CaseResult, get: impl Fn(&Metrics, &str) -> f64) -> f64 {
    let r: Vec<f64> =
        INPUTS.iter().filter(|i| get(&b.metrics, i) > 0.0).map(|i| get(&f.metrics, i) / get(&b.metrics, i)).collect();
    if r.is_empty() {
        1.0
    } else {
        geomean(&r)
    }
}

/// The paper's claims, judged on the matrix.
pub fn verdicts(rs: &[CaseResult]) -> Vec<ClaimVerdict> {
    let all = |_: &PaperCase| true;
    let f_vs_b = pairs(rs, PaperController::Bsc, all);
    let disturbed = pairs(rs, PaperController::Bsc, |c| c.disturbed);
    let mut v = vec![
        ratio_verdict("FBSC lowers IAE under disturbance", "IAE of x + y + z over the whole flight, disturbed cells", &disturbed, |r| {
            iae_xyz(&r.metrics, false)
        }),
        ratio_verdict_pairs(
            "FBSC lowers chattering",
            "total variation per second, geometric mean of FBSC / BSC over the four inputs, all cells",
            &f_vs_b,
            |f, b| per_input(f, b, |m, i| m.inputs[i].total_variation_per_s),
        ),
        ratio_verdict_pairs(
            "FBSC needs less control energy",
            "control input energy (int (u_s - m g)^2 dt, int tau^2 dt), geometric mean of FBSC / BSC over the four inputs, all cells",
            &f_vs_b,
            |f, b| per_input(f, b, |m, i| m.inputs[i].energy),
        ),
        ratio_verdict_pairs(
            "FBSC converges faster",
            "settling time into a 5 cm position band (never: the flight's duration), all cells",
            &f_vs_b,
            |f, b| {
                let t = |r: &CaseResult| r.metrics.settling_time_s.unwrap_or(r.metrics.duration_s);
                t(f) / t(b)
            },
        ),
    ];
    // Robustness on the circle: every FBSC circle cell flies and settles within 5 cm.
    let circle: Vec<&CaseResult> =
        rs.iter().filter(|r| r.case.controller == PaperController::Fbsc && r.case.trajectory == "circle").collect();
    let ok = circle.iter().filter(|r| !r.outcome.diverged() && worst_rmse_after(&r.metrics) < 0.05).count();
    let worst =
        circle.iter().filter(|r| !r.outcome.diverged()).map(|r| worst_rmse_after(&r.metrics)).fold(0.0, f64::max);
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
        detail: format!(
            "{ok} of {} FBSC circle cells fly with a steady-state RMSE (t > t_s) below 5 cm on every axis; worst RMSE of those that flew {:.3} m{}",
            circle.len(),
            worst,
            if diverged.is_empty() { String::new() } else { format!("; diverged: {}", diverged.join(", ")) }
        ),
    });
    v
}

fn ratio_verdict_pairs(
    claim: &'static str,
    what: &str,
    ps: &[(&CaseResult, &CaseResult)],
    ratio: impl Fn(&CaseResult, &CaseResult) -> f64,
) -> ClaimVerdict {
    // ratio_verdict takes metric(f) / metric(b); feed it the pair ratio through a lookup.
    let table: Vec<(String, f64)> = ps.iter().map(|(f, b)| (f.case.id(), ratio(f, b))).collect();
    let lookup = |r: &CaseResult| {
        if r.case.controller == PaperController::Fbsc {
            table.iter().find(|(id, _)| *id == r.case.id()).map(|x| x.1).unwrap_or(f64::NAN)
        } else {
            1.0
        }
    };
    ratio_verdict(claim, what, ps, lookup)
}

/// FBSC against BSC-sat, the comparison the paper leaves out: median ratios of IAE (x+y+z,
/// whole flight) and of chattering, over cells where both flew.
pub fn fbsc_vs_sat(rs: &[CaseResult]) -> (f64, f64, usize) {
    let ps = pairs(rs, PaperController::BscSat, |_| true);
    let ok: Vec<_> = ps.iter().filter(|(f, s)| !f.outcome.diverged() && !s.outcome.diverged()).collect();
    let iae = median(ok.iter().map(|(f, s)| iae_xyz(&f.metrics, false) / iae_xyz(&s.metrics, false)).collect());
    let tv = median(ok.iter().map(|(f, s)| per_input(f, s, |m, i| m.inputs[i].total_variation_per_s)).collect());
    (iae, tv, ok.len())
}
