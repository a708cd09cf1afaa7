//! Rendering typed results to Markdown and CSV, in one place: a flight's metrics, the paper
//! matrix (summary.md, summary.csv), the verdicts, robustness, the Monte Carlo rows and summary,
//! and the FBSC design sweep. Nothing here computes a result; it only writes them down.

use crate::fbsc_sweep::SweepPoint;
use crate::montecarlo::{ControllerSummary, FlightResult, FlightRow, SweepSpec, METRIC_COLUMNS};
use crate::paper::{
    self, plant_title, CaseResult, ClaimVerdict, Evidence, PaperCase, PaperController, PaperSettings, PaperTrajectory,
    RatioEvidence, SatComparison, PLANTS,
};
use crate::robustness::{RobustnessCase, RobustnessResult};
use crate::stats;
use rotorlab::metrics::Metrics;
use rotorlab::scenario::PlantKind;
use rotorlab::sim::Outcome;
use std::fmt::Write;

/// The metrics of one flight as two Markdown tables (tracking, inputs).
pub fn metrics_table(m: &Metrics) -> String {
    let mut s = String::new();
    // A flight that ended (diverged) before t_s has no steady state: "-", not zeros.
    let settled = m.duration_s > m.settle_time_s;
    let after = |v: f64| if settled { num(v) } else { "-".to_string() };
    let _ = writeln!(
        s,
        "| channel (unit u) | IAE (u s) | ISE (u^2 s) | ITAE (u s^2) | RMSE (u) | max abs (u) | IAE t>{ts} s (u s) | RMSE t>{ts} s (u) | max t>{ts} s (u) |",
        ts = m.settle_time_s
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (c, t) in m.tracking.iter() {
        let (w, a) = (&t.whole, &t.after_settle);
        let unit = if c == "psi" { "rad" } else { "m" };
        let _ = writeln!(
            s,
            "| {c} ({unit}) | {} | {} | {} | {} | {} | {} | {} | {} |",
            num(w.iae),
            num(w.ise),
            num(w.itae),
            num(w.rmse),
            num(w.max_abs),
            after(a.iae),
            after(a.rmse),
            after(a.max_abs)
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "| input (unit u) | energy (u^2 s) | total variation (u) | TV per s (u/s) | power share > {} Hz |",
        m.hf_cutoff_hz
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    for (i, x) in m.inputs.iter() {
        let unit = if i == "tau_psi" { "N m" } else { "N" };
        let _ = writeln!(
            s,
            "| {i} ({unit}) | {} | {} | {} | {:.4} |",
            num(x.energy),
            num(x.total_variation),
            num(x.total_variation_per_s),
            x.high_freq_power_share
        );
    }
    if let Some(e) = m.rotor_energy_j {
        let _ = writeln!(s, "\nrotor mechanical energy: {e:.1} J");
    }
    if !settled {
        let _ = writeln!(
            s,
            "\nthe flight ended at {:.3} s, before t_s = {} s: no steady-state columns",
            m.duration_s, m.settle_time_s
        );
    }
    s
}

/// A number for a table: 0, four decimals, or scientific where tiny or huge.
fn num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// Three significant digits, in scientific notation below 0.01.
fn sig(v: f64) -> String {
    if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

/// A float for CSV: shortest round-trip form, empty where absent or non-finite.
fn csv_num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// One CSV line (quoted as needed, newline-terminated).
pub fn csv_line(cells: &[String]) -> String {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    let _ = w.write_record(cells);
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

fn csv_text(rows: impl IntoIterator<Item = Vec<String>>) -> String {
    rows.into_iter().map(|r| csv_line(&r)).collect()
}

/// The paper's printed Tables 4 and 5 ("%", normaliser unknown): (x, y, z) for BSC, FBSC.
const TABLE4: [[&str; 2]; 3] = [["1566.2%", "10,135%"], ["287.34%", "1618.5%"], ["288.77%", "64.43%"]];
const TABLE5: [[&str; 2]; 3] = [["10,386%", "9866.3%"], ["9146.6%", "1680.7%"], ["5988.5%", "64.85%"]];

fn find(rs: &[CaseResult], plant: PlantKind, dist: bool, c: PaperController) -> Option<&CaseResult> {
    let case = PaperCase {
        plant,
        trajectory: PaperTrajectory::Helix,
        disturbed: dist,
        control_period_s: 0.001,
        controller: c,
    };
    paper::find(rs, &case)
}

/// Every run's metrics as CSV.
pub fn paper_summary_csv(rs: &[CaseResult]) -> String {
    let mut h: Vec<String> = "id,plant,trajectory,disturbed,control_period_s,controller,outcome,diverged_at_s,reason"
        .split(',')
        .map(String::from)
        .collect();
    for c in rotorlab::metrics::PerAxis::<()>::NAMES {
        h.extend([
            format!("iae_{c}"),
            format!("iae_{c}_after_ts"),
            format!("rmse_{c}_after_ts"),
            format!("max_{c}_after_ts"),
        ]);
    }
    h.push("settling_time_s".into());
    for i in rotorlab::metrics::PerInput::<()>::NAMES {
        h.extend([format!("energy_{i}"), format!("tv_{i}"), format!("tv_per_s_{i}"), format!("hf_share_{i}")]);
    }
    h.push("rotor_energy_j".into());
    let rows = rs.iter().map(|r| {
        let why = match r.outcome {
            Outcome::Completed => String::new(),
            Outcome::Diverged { why, .. } => why.to_string(),
        };
        let plant = r.case.plant.name();
        let mut row = vec![
            r.case.id(),
            plant.to_string(),
            r.case.trajectory.name().to_string(),
            r.case.disturbed.to_string(),
            r.case.control_period_s.to_string(),
            r.case.controller.name().to_string(),
            r.outcome.kind().to_string(),
            r.outcome.diverged_at_s().map(|t| t.to_string()).unwrap_or_default(),
            why,
        ];
        let m = &r.metrics;
        for (_, t) in m.tracking.iter() {
            row.extend(
                [t.whole.iae, t.after_settle.iae, t.after_settle.rmse, t.after_settle.max_abs].map(|v| v.to_string()),
            );
        }
        row.push(m.settling_time_s.map(|v| v.to_string()).unwrap_or_default());
        for (_, x) in m.inputs.iter() {
            row.extend(
                [x.energy, x.total_variation, x.total_variation_per_s, x.high_freq_power_share].map(|v| v.to_string()),
            );
        }
        row.push(m.rotor_energy_j.map(|v| v.to_string()).unwrap_or_default());
        row
    });
    csv_text(std::iter::once(h).chain(rows))
}

/// The title, the description of the matrix and section (a): Tables 4 and 5 beside ours.
pub fn paper_headline_md(rs: &[CaseResult], st: &PaperSettings) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# rotorlab paper: Abro et al. (2022) rerun\n");
    let _ = writeln!(
        s,
        "{} runs of {} s: controllers BSC (sgn), BSC-sat (boundary layer) and FBSC (fuzzy boundary layer) x nominal / disturbed (1.5 sin t on z'', phi'', theta'', psi'') x helix / circle x 1 ms / 10 ms control period x design model / rigid body. Boundary layer Phi = kappa T Delta per channel with kappa = {}; FBSC rate scale tau_d = rho min(1/k, Phi/Delta) with rho = {}. Metrics: spec section 5 (IAE in m s, energies in N^2 s, total variation in N or N m). Regenerate with `rotorlab paper`.\n",
        rs.len(),
        st.duration_s,
        st.layer_number,
        st.rate_fraction
    );
    let _ = writeln!(s, "## (a) Tables 4 and 5 of the paper beside ours\n");
    let _ = writeln!(s, "Design model, helix, 1 ms control period. IAE = int |e| dt over the whole flight, m s. The paper prints percentages with no stated normaliser, so only the ordering can be compared.\n");
    for (title, dist, printed) in
        [("Table 4 (no disturbance)", false, TABLE4), ("Table 5 (with disturbance)", true, TABLE5)]
    {
        let _ = writeln!(
            s,
            "**{title}**\n\n| | paper BSC | paper FBSC | our BSC | our BSC-sat | our FBSC |\n|---|---|---|---|---|---|"
        );
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            let v = |ctl| {
                find(rs, PlantKind::Paper, dist, ctl)
                    .map(|r| {
                        if r.outcome.diverged() {
                            "diverged".into()
                        } else {
                            num(r.metrics.tracking.position()[k].whole.iae)
                        }
                    })
                    .unwrap_or_else(|| "-".into())
            };
            let _ = writeln!(
                s,
                "| I{c}abs | {} | {} | {} | {} | {} |",
                printed[k][0],
                printed[k][1],
                v(PaperController::Bsc),
                v(PaperController::BscSat),
                v(PaperController::Fbsc)
            );
        }
        let _ = writeln!(s);
    }
    s
}

/// Section (b): every run.
pub fn paper_runs_md(rs: &[CaseResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## (b) Every run\n");
    let _ = writeln!(
        s,
        "IAE over the whole flight; after t_s = steady-state window; settling = first time after which |p - p_d| stays within 5 cm; TV/s = total variation per second summed over the four inputs; HF = mean share of input power above 5 Hz.\n"
    );
    let _ = writeln!(s, "| run | outcome | IAE x | IAE y | IAE z | IAE x+y+z after t_s | worst RMSE after t_s, m | settling, s | energy u_s | energy tau (sum) | TV/s (sum) | HF | rotor energy, J |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rs {
        let m = &r.metrics;
        let dash_if_diverged = |v: f64| if r.outcome.diverged() { "-".to_string() } else { num(v) };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} |",
            r.case.id(),
            r.outcome,
            num(m.tracking.x.whole.iae),
            num(m.tracking.y.whole.iae),
            num(m.tracking.z.whole.iae),
            dash_if_diverged(m.iae_xyz_after_settle()),
            dash_if_diverged(m.worst_rmse_after_settle_m()),
            m.settling_time_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "never".into()),
            num(m.inputs.thrust.energy),
            num(m.torque_energy()),
            num(m.tv_per_s_total()),
            m.hf_share_mean(),
            m.rotor_energy_j.map(num).unwrap_or_else(|| "-".into())
        );
    }
    s
}

/// Section (c): energy and chattering per controller, medians over the cells flown.
pub fn paper_energy_md(rs: &[CaseResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## (c) Control energy and chattering per controller\n");
    let _ =
        writeln!(s, "Medians over the cells each controller flew without diverging (and the number of divergences).\n");
    let _ = writeln!(s, "| plant | controller | flew | diverged | energy u_s | energy tau (sum) | TV/s u_s | TV/s tau_phi | TV/s tau_theta | TV/s tau_psi | HF share |\n|---|---|---|---|---|---|---|---|---|---|---|");
    for plant in PLANTS {
        for c in PaperController::ALL {
            let cells: Vec<&CaseResult> =
                rs.iter().filter(|r| r.case.plant == plant && r.case.controller == c).collect();
            let ok: Vec<&Metrics> = cells.iter().filter(|r| !r.outcome.diverged()).map(|r| &r.metrics).collect();
            let med = |f: &dyn Fn(&Metrics) -> f64| {
                let v: Vec<f64> = ok.iter().map(|m| f(m)).collect();
                if v.is_empty() {
                    "-".to_string()
                } else {
                    num(stats::median(&v))
                }
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                plant_title(plant),
                c.name(),
                ok.len(),
                cells.len() - ok.len(),
                med(&|m| m.inputs.thrust.energy),
                med(&|m| m.torque_energy()),
                med(&|m| m.inputs.thrust.total_variation_per_s),
                med(&|m| m.inputs.tau_phi.total_variation_per_s),
                med(&|m| m.inputs.tau_theta.total_variation_per_s),
                med(&|m| m.inputs.tau_psi.total_variation_per_s),
                med(&|m| m.hf_share_mean()),
            );
        }
    }
    s
}

/// The sentence behind a verdict.
pub fn evidence_text(e: &Evidence) -> String {
    match e {
        Evidence::Ratios(r) => ratio_text(r),
        Evidence::Circle { ok, total, bound_m, worst_rmse_m, diverged } => format!(
            "{ok} of {total} FBSC circle cells fly with a steady-state RMSE (t > t_s) below {:.0} cm on every axis; worst RMSE of those that flew {worst_rmse_m:.3} m{}",
            bound_m * 100.0,
            if diverged.is_empty() { String::new() } else { format!("; diverged: {}", diverged.join(", ")) }
        ),
    }
}

fn ratio_text(r: &RatioEvidence) -> String {
    let (lo, hi) = r.range();
    let mut d = format!(
        "{}, FBSC / BSC over the {} pairs where both flew: median {} (range {} to {}); FBSC better in {} of {}, worse in {} of {}",
        r.what,
        r.ratios.len(),
        sig(r.median()),
        sig(lo),
        sig(hi),
        r.better,
        r.ratios.len(),
        r.worse,
        r.ratios.len()
    );
    // Divergences are their own count, never a win or a loss of the metric.
    d.push_str(&format!(
        ". Divergences (not counted above): only BSC in {}, only FBSC in {}, both in {}",
        r.only_other_diverged, r.only_fbsc_diverged, r.both_diverged
    ));
    d
}

/// One verdict as a Markdown list item.
pub fn verdict_md(v: &ClaimVerdict) -> String {
    format!("- **{}**: {}. {}.", v.claim, v.verdict, evidence_text(&v.evidence))
}

/// Section (d): the paper's claims, FBSC against BSC-sat, and the divergences.
pub fn paper_claims_md(verdicts: &[ClaimVerdict], sat: &SatComparison, rs: &[CaseResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## (d) The paper's claims\n");
    for v in verdicts {
        let _ = writeln!(s, "{}", verdict_md(v));
    }
    let _ = writeln!(
        s,
        "- **The comparison the paper leaves out, FBSC against a plain boundary layer (BSC-sat)**: over {} cells where both flew, FBSC / BSC-sat has median IAE ratio {:.3} and median chattering ratio {:.3}.",
        sat.pairs, sat.iae_ratio, sat.chattering_ratio
    );
    let div: Vec<String> =
        rs.iter().filter(|r| r.outcome.diverged()).map(|r| format!("{} ({})", r.case.id(), r.outcome)).collect();
    let _ = writeln!(
        s,
        "\n### Divergences\n\n{}",
        if div.is_empty() {
            "None.".to_string()
        } else {
            div.iter().map(|d| format!("- {d}")).collect::<Vec<_>>().join("\n")
        }
    );
    s
}

/// The matrix part of summary.md: (a) Tables 4/5 analogue, (b) every run, (c) energy and
/// chattering per controller, (d) the verdicts (as `paper::verdicts` and `paper::fbsc_vs_sat`
/// give them).
pub fn paper_summary_md(
    rs: &[CaseResult],
    st: &PaperSettings,
    verdicts: &[ClaimVerdict],
    sat: &SatComparison,
) -> String {
    format!(
        "{}{}{}{}",
        paper_headline_md(rs, st),
        paper_runs_md(rs),
        paper_energy_md(rs),
        paper_claims_md(verdicts, sat, rs)
    )
}

// ---- robustness ----

/// robustness.md and robustness.csv.
pub fn robustness_md_csv(
    cases: &[RobustnessCase],
    res: &[RobustnessResult],
    contenders: &[crate::contenders::Contender],
    duration_s: f64,
) -> (String, String) {
    let mut md = format!(
        "# Robustness: the paper's helix on the rigid body, 1 ms, {} s\n\nEach factor alone (events at {} s). Per controller: outcome, IAE of x + y + z (m s, whole flight), worst max position error after t_s (m), control energy (sum over the four inputs), chattering (total variation per second summed over the inputs). Regenerate: `rotorlab robustness`.\n\n| factor | severity | controller | outcome | IAE x+y+z | max error after t_s, m | energy | TV/s |\n|---|---|---|---|---|---|---|---|\n",
        duration_s,
        crate::robustness::EVENT_S
    );
    let mut rows = vec![
        "factor,severity,controller,outcome,diverged_at_s,iae_xyz,max_error_after_ts_m,energy_total,tv_per_s_total,reason,max_tilt_rad,rotor_saturated_s,rms_rotor_accel_per_s,limit_cycle,attitude_cycle_rad,attitude_cycle_hz"
            .split(',')
            .map(String::from)
            .collect::<Vec<_>>(),
    ];
    for (i, c) in cases.iter().enumerate() {
        for ctl in contenders {
            let Some(r) = res.iter().find(|r| r.case == i && r.controller == ctl.label) else { continue };
            let m = &r.metrics;
            let nums = [m.iae_xyz(), m.worst_max_after_settle_m(), m.energy_total(), m.tv_per_s_total()];
            let show = |v: f64| if r.outcome.diverged() { "-".to_string() } else { format!("{v:.4}") };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                c.factor,
                c.severity,
                ctl.label,
                r.outcome,
                show(nums[0]),
                show(nums[1]),
                show(nums[2]),
                show(nums[3])
            );
            let mut row = vec![
                c.factor.to_string(),
                c.severity.clone(),
                ctl.label.clone(),
                r.outcome.kind().to_string(),
                r.outcome.diverged_at_s().map(|t| t.to_string()).unwrap_or_default(),
            ];
            // A diverged flight's integrals cover a shorter time: left blank, never compared.
            row.extend(nums.map(|v| if r.outcome.diverged() { String::new() } else { v.to_string() }));
            let v = &r.vitals;
            let flew = !r.outcome.diverged();
            let o = |x: Option<f64>| x.filter(|_| flew).map(csv_num).unwrap_or_default();
            row.extend([
                match &r.outcome {
                    Outcome::Diverged { why, .. } => why.to_string(),
                    Outcome::Completed => String::new(),
                },
                o(Some(v.max_tilt_rad)),
                o(v.rotor_saturated_s),
                o(v.rms_rotor_accel_per_s),
                if flew { v.limit_cycle.oscillates.to_string() } else { String::new() },
                o(Some(v.limit_cycle.attitude.amplitude)),
                o(Some(v.limit_cycle.attitude.frequency_hz)),
            ]);
            rows.push(row);
        }
    }
    let (b, flights) = crate::robustness::as_battery(cases, res, contenders, duration_s);
    let labels: Vec<String> = contenders.iter().map(|c| c.label.clone()).collect();
    if flights.len() == labels.len() * cases.len() {
        let v = crate::battery::verdict(&b, &labels, &flights);
        let (across, _) = battery_md_csv("## Across the cases", &b, &v, &flights);
        md.push('\n');
        md.push_str(&across);
    }
    (md, csv_text(rows))
}

// ---- Monte Carlo ----

/// The header of sweep.csv.
pub fn sweep_header(spec: &SweepSpec) -> Vec<String> {
    let mut h: Vec<String> = vec!["flight".into(), "controller".into()];
    h.extend(spec.vary.iter().map(|v| v.field.clone()));
    h.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
    h
}

/// One row of sweep.csv.
pub fn sweep_record(r: &FlightRow) -> Vec<String> {
    let mut row = vec![r.flight.to_string(), r.controller.clone()];
    row.extend(r.sampled.iter().map(|x| csv_num(*x)));
    match &r.result {
        FlightResult::Invalid(why) => {
            row.push("invalid".into());
            row.extend((2..METRIC_COLUMNS.len()).map(|_| String::new()));
            row.push(why.replace(['\n', '\r'], " "));
        }
        FlightResult::Flown(n) => {
            row.push(n.outcome.kind().into());
            row.push(n.outcome.diverged_at_s().map(csv_num).unwrap_or_default());
            match &n.outcome {
                Outcome::Completed => {
                    row.extend(n.values().map(csv_num));
                    row.push(String::new());
                }
                Outcome::Diverged { why, .. } => {
                    row.extend(n.values().map(|_| String::new()));
                    row.push(why.to_string());
                }
            }
        }
    }
    row
}

/// The sweep summary as (Markdown, CSV).
pub fn sweep_summary_md_csv(summaries: &[ControllerSummary]) -> (String, String) {
    let mut md = String::from("| controller | flew | diverged | invalid | failure rate [95 % CI] |");
    let mut h: Vec<String> = "controller,flew,diverged,invalid,failure_rate".split(',').map(String::from).collect();
    let names: Vec<&str> = summaries
        .first()
        .map(|s| s.metrics.iter().map(|m| m.0).collect())
        .unwrap_or_else(|| crate::montecarlo::SUMMARISED.iter().map(|i| METRIC_COLUMNS[*i]).collect());
    for n in &names {
        md.push_str(&format!(" {n} mean / median / p95 |"));
        h.extend(["mean", "median", "p95"].map(|s| format!("{n}_{s}")));
    }
    h.extend(["failure_ci95_lo".to_string(), "failure_ci95_hi".to_string()]);
    md.push('\n');
    md.push_str(&format!("|{}\n", "---|".repeat(5 + names.len())));
    let mut rows = vec![h];
    // Four significant digits (a Crazyflie's energies are 1e-5: fixed decimals printed 0.0000);
    // a statistic without a sample is "-", explained below the table.
    let sig = |v: f64| if v.is_finite() { Sig4(v).to_string() } else { "-".to_string() };
    let mut blank = false;
    for s in summaries {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {:.3} [{:.3}, {:.3}] |",
            s.controller, s.flew, s.diverged, s.invalid, s.failure_rate, s.failure_ci95.0, s.failure_ci95.1
        ));
        let mut row = vec![
            s.controller.clone(),
            s.flew.to_string(),
            s.diverged.to_string(),
            s.invalid.to_string(),
            csv_num(s.failure_rate),
        ];
        for (_, st) in &s.metrics {
            blank |= !(st.mean.is_finite() && st.median.is_finite() && st.p95.is_finite());
            md.push_str(&format!(" {} / {} / {} |", sig(st.mean), sig(st.median), sig(st.p95)));
            row.extend([st.mean, st.median, st.p95].map(csv_num));
        }
        row.extend([s.failure_ci95.0, s.failure_ci95.1].map(csv_num));
        md.push('\n');
        rows.push(row);
    }
    if blank {
        md.push_str("\n`-`: no value: none of that controller's flights that flew gives this metric (every flight diverged or was invalid, or the flights end before the settling time t_s that the after-t_s metrics need).\n");
    }
    (md, csv_text(rows))
}

/// A number to four significant digits, in exponent form outside [1e-3, 1e5).
struct Sig4(f64);

impl std::fmt::Display for Sig4 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v == 0.0 {
            return f.write_str("0");
        }
        let m = v.abs().log10().floor() as i32;
        if !(-3..5).contains(&m) {
            return write!(f, "{v:.3e}");
        }
        let decimals = (3 - m).max(0) as usize;
        write!(f, "{v:.decimals$}")
    }
}

// ---- FBSC design sweep ----

/// sweep.md (table) and sweep.csv of `rotorlab fbsc-sweep`.
pub fn fbsc_sweep_md_csv(points: &[SweepPoint], duration_s: f64) -> (String, String) {
    let mut t = String::from(
        "| T, ms | kappa | rho | outcome | IAE x+y+z (t > t_s) | worst RMSE (t > t_s), m | chattering / BSC (sum of 4 inputs) | energy / BSC (sum of 4 inputs) |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut rows = vec![
        "control_period_s,layer_number,rate_fraction,outcome,diverged_at_s,iae_xyz_after_settle,worst_rmse_after_settle_m,chattering_vs_bsc,energy_vs_bsc"
            .split(',')
            .map(String::from)
            .collect::<Vec<_>>(),
    ];
    for p in points {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {:.4} | {:.3e} | {:.4} | {:.4} |",
            p.control_period_s * 1000.0,
            p.layer_number,
            p.rate_fraction,
            p.outcome,
            p.iae_xyz_after_settle,
            p.worst_rmse_after_settle_m,
            p.chattering_vs_bsc,
            p.energy_vs_bsc
        );
        rows.push(vec![
            p.control_period_s.to_string(),
            p.layer_number.to_string(),
            p.rate_fraction.to_string(),
            p.outcome.kind().to_string(),
            p.outcome.diverged_at_s().map(|t| t.to_string()).unwrap_or_default(),
            p.iae_xyz_after_settle.to_string(),
            p.worst_rmse_after_settle_m.to_string(),
            p.chattering_vs_bsc.to_string(),
            p.energy_vs_bsc.to_string(),
        ]);
    }
    let md = format!(
        "# FBSC sweep: kappa x rho (Phi = kappa T Delta, tau_d = rho min(1/k, Phi/Delta))\n\nDisturbed helix, design model, {duration_s} s. Chattering and energy: per input divided by BSC-sgn's on the same flight, summed over the four inputs (BSC-sgn = 4).\n\n{t}"
    );
    (md, csv_text(rows))
}

// ---- beyond the paper ----

/// Section (e) of summary.md: every contender on the rigid body, its rows and the standings, and
/// the verdict on where FBSC ranks. Also its CSV (summary_beyond.csv).
pub fn beyond_md_csv(rows: &[crate::beyond::BeyondRow], standings: &[crate::beyond::Standing]) -> (String, String) {
    use crate::beyond::cells;
    let mut s = String::new();
    let _ = writeln!(s, "\n## (e) Beyond the paper: every contender on the rigid body\n");
    let _ = writeln!(
        s,
        "The rigid body with rotors (motor lag, speed limits, drag, gyroscopic torques), helix and circle, nominal and under the paper's disturbance, 1 ms, each cell set up as in the matrix (the circle from rest at 1 m above its centre). BSC, BSC-sat and FBSC as in the matrix; PID (PX4 cascade), SE(3) (Lee et al. 2010), SMC (boundary layer) and STSMC (super-twisting) at their documented defaults (docs/controllers.md). IAE of x + y + z over the whole flight (m s); RMSE after t_s on the worst axis (m); energy summed over the four inputs; chattering as total variation per second summed over the inputs.\n"
    );
    let _ = writeln!(s, "| cell | contender | outcome | IAE x+y+z | RMSE after t_s, m | energy | TV/s | HF |\n|---|---|---|---|---|---|---|---|");
    let mut csv_rows = vec![
        "cell,contender,outcome,diverged_at_s,iae_xyz,worst_rmse_after_ts_m,energy_total,tv_per_s_total,hf_share_mean,reason,limit_cycle,attitude_cycle_rad,attitude_cycle_hz,rms_rotor_accel_per_s"
            .split(',')
            .map(String::from)
            .collect::<Vec<_>>(),
    ];
    for cell in cells() {
        for r in rows.iter().filter(|r| r.cell == cell) {
            let m = &r.metrics;
            let d = |v: f64| if r.outcome.diverged() { "-".to_string() } else { num(v) };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {:.3} |",
                cell.name(),
                r.contender,
                r.outcome,
                d(m.iae_xyz()),
                d(m.worst_rmse_after_settle_m()),
                d(m.energy_total()),
                d(m.tv_per_s_total()),
                m.hf_share_mean()
            );
            // A diverged flight's integrals cover a shorter time: left blank, never compared.
            let c = |v: f64| if r.outcome.diverged() { String::new() } else { v.to_string() };
            let lc = &r.vitals.limit_cycle;
            csv_rows.push(vec![
                cell.name(),
                r.contender.clone(),
                r.outcome.kind().into(),
                r.outcome.diverged_at_s().map(|t| t.to_string()).unwrap_or_default(),
                c(m.iae_xyz()),
                c(m.worst_rmse_after_settle_m()),
                c(m.energy_total()),
                c(m.tv_per_s_total()),
                c(m.hf_share_mean()),
                match &r.outcome {
                    Outcome::Diverged { why, .. } => why.to_string(),
                    Outcome::Completed => String::new(),
                },
                if r.outcome.diverged() { String::new() } else { lc.oscillates.to_string() },
                c(lc.attitude.amplitude),
                c(lc.attitude.frequency_hz),
                r.vitals.rms_rotor_accel_per_s.map(c).unwrap_or_default(),
            ]);
        }
    }
    let names: Vec<String> = cells().iter().map(|c| c.name()).collect();
    let _ = writeln!(
        s,
        "\n**Standings** (rank 1 = lowest IAE x+y+z in the cell; a diverged flight ranks below every one that flew):\n\n| place | contender | mean rank | ranks ({}) | diverged | median RMSE after t_s, m | median TV/s |\n|---|---|---|---|---|---|---|",
        names.join(", ")
    );
    for (k, st) in standings.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {} | {} | {} | {} |",
            k + 1,
            st.contender,
            st.mean_rank,
            st.ranks.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(", "),
            st.diverged,
            if st.median_rmse_after_m.is_nan() { "-".into() } else { num(st.median_rmse_after_m) },
            if st.median_tv_per_s.is_nan() { "-".into() } else { num(st.median_tv_per_s) },
        );
    }
    let _ = writeln!(s, "\n{}", fbsc_rank_md(standings));
    (s, csv_text(csv_rows))
}

/// The verdict line: where FBSC ranks among the contenders.
pub fn fbsc_rank_md(standings: &[crate::beyond::Standing]) -> String {
    let Some(place) = standings.iter().position(|s| s.contender == "fbsc") else {
        return "- **Where does FBSC rank**: FBSC was not among the contenders.".into();
    };
    let f = &standings[place];
    let best = &standings[0];
    let chatter_place =
        1 + standings.iter().filter(|s| !s.median_tv_per_s.is_nan() && s.median_tv_per_s < f.median_tv_per_s).count();
    format!(
        "- **Where does FBSC rank**: {} of {} by mean IAE rank ({:.2}; ranks {} over the four cells; {} diverged), {} of {} by median chattering. The best is {} (mean rank {:.2}, median RMSE after t_s {} m, against FBSC's {} m).",
        ordinal(place + 1),
        standings.len(),
        f.mean_rank,
        f.ranks.iter().map(|r| r.to_string()).collect::<Vec<_>>().join(", "),
        f.diverged,
        ordinal(chatter_place),
        standings.len(),
        best.contender,
        best.mean_rank,
        if best.median_rmse_after_m.is_nan() { "-".into() } else { num(best.median_rmse_after_m) },
        if f.median_rmse_after_m.is_nan() { "-".into() } else { num(f.median_rmse_after_m) },
    )
}

fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (1, x) if x != 11 => "st",
        (2, x) if x != 12 => "nd",
        (3, x) if x != 13 => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}

// ---- tuning ----

/// history.csv of a tuning: every evaluation.
pub fn tune_history_csv(spec: &crate::tune::TuneSpec, h: &[crate::tune::Evaluation]) -> String {
    let mut head = vec!["evaluation".to_string(), "restart".into(), "generation".into()];
    head.extend(spec.parameters.iter().map(|p| p.name.clone()));
    head.push("cost".into());
    head.push("valid".into());
    let rows = h.iter().map(|e| {
        let mut r = vec![e.index.to_string(), e.restart.to_string(), e.generation.to_string()];
        r.extend(e.values.iter().map(|v| v.to_string()));
        r.push(e.cost.to_string());
        r.push((!e.invalid).to_string());
        r
    });
    csv_text(std::iter::once(head).chain(rows))
}

/// tune.md: the best parameters beside the start, training and test cost of both. A function of
/// the spec and its files alone (no wall time), so that a committed tune.md is regenerated to
/// the byte.
pub fn tune_md(spec: &crate::tune::TuneSpec, r: &crate::tune::TuneResult) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Tuning `{}`\n", spec.contender.label);
    let _ = writeln!(
        s,
        "CMA-ES with IPOP restarts, {} evaluations (each flies the {} training flights), seed {}. Cost per flight: {} x IAE x+y+z + {} x ISE + {} x RMSE after t_s + {} x energy + {} x TV/s; a divergence costs {} x (2 - t/T); flights combined by {:?}.\n",
        spec.budget,
        spec.train.len(),
        spec.seed,
        spec.cost.iae_xyz,
        spec.cost.ise_xyz,
        spec.cost.rmse_after,
        spec.cost.energy,
        spec.cost.tv,
        spec.divergence_penalty,
        spec.combine
    );
    let _ = writeln!(s, "| parameter | keys | range | start | tuned |\n|---|---|---|---|---|");
    for (i, p) in spec.parameters.iter().enumerate() {
        let _ = writeln!(
            s,
            "| {} | {} | [{}, {}]{} | {} | {} |",
            p.name,
            p.paths.join(", "),
            p.min,
            p.max,
            if p.log { " log" } else { "" },
            sig(r.start_values[i]),
            sig(r.best_values[i])
        );
    }
    let _ = writeln!(
        s,
        "\nThe start is each parameter's `start` where the spec gives one, else the contender's own value at the parameter's first key, clamped into its range.\n"
    );
    let invalid = r.invalid_evaluations();
    let _ = writeln!(
        s,
        "Invalid evaluations: {invalid} of {} (a point that makes a training scenario invalid is not flown and costs 2 x the divergence penalty){}",
        r.history.len(),
        if invalid > 0 {
            ": the search space holds points the contender refuses; parametrise the coupled constraint (docs/tuning.md) so that every point is valid."
        } else {
            "."
        }
    );
    let (half, tail, end, converged) = r.convergence();
    let _ = writeln!(
        s,
        "\nBest training cost after 50 % / 75 % / 100 % of the evaluations: {} / {} / {}: {}",
        sig(half),
        sig(tail),
        sig(end),
        if converged {
            format!(
                "converged (the last quarter improved it by less than {:.0} %).",
                crate::tune::run::CONVERGED_GAIN * 100.0
            )
        } else {
            format!(
                "**not converged** (the last quarter improved it by {:.1} %): raise `budget` before reading the tuned cost as this contender's best.",
                100.0 * (tail - end) / end.abs()
            )
        }
    );
    for (name, bound, which) in r.at_bounds(spec) {
        let _ = writeln!(s, "\n**Warning**: `{name}` ended at its {which} ({bound}): widen the range.");
    }
    let opt = |v: Option<f64>| v.map(sig).unwrap_or_else(|| "-".into());
    let _ = writeln!(s, "\n| cost | start | tuned |\n|---|---|---|");
    let _ = writeln!(
        s,
        "| training ({} flights) | {} | {} |",
        spec.train.len(),
        sig(r.train_cost_start),
        sig(r.train_cost_best)
    );
    let _ =
        writeln!(s, "| test ({} flights) | {} | {} |", spec.test.len(), opt(r.test_cost_start), opt(r.test_cost_best));
    let _ = writeln!(
        s,
        "\n`best.toml` is the first training flight with the tuned parameters; `rotorlab run best.toml` flies it at cost {} (the same weights). `best_contender.toml` holds the tuned controller as a `[[contender]]` for `--contenders`.",
        sig(r.best_scenario_cost)
    );
    s
}

/// best_contender.toml: the tuned controller as a contenders file.
pub fn tuned_contender_toml(label: &str, c: &rotorlab::control::ControllerConfig) -> String {
    let mut t = match toml::Value::try_from(c) {
        Ok(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    t.insert("name".into(), toml::Value::String(label.into()));
    let mut entry = toml::Table::new();
    entry.insert("label".into(), toml::Value::String(label.into()));
    for (k, v) in t {
        if k != "name" {
            entry.insert(k, v);
        }
    }
    let mut doc = toml::Table::new();
    doc.insert("contender".into(), toml::Value::Array(vec![toml::Value::Table(entry)]));
    toml::to_string(&doc).unwrap_or_default()
}

// ---- tuned on equal budget ----

/// Section (f) of summary.md: every tuned contender beside its default on the test flights, and
/// the verdict on the paper's claim after fair tuning.
/// Section (f): the tuned contenders and their defaults on the test battery (summary_tuned.csv is
/// the battery's rows).
pub fn tuned_md_csv(t: &crate::tuned::TunedSection) -> (String, String) {
    let mut s = String::new();
    let _ = writeln!(s, "\n## (f) Tuned on equal budget, judged on the test battery\n");
    let _ = writeln!(
        s,
        "{} each tuned by CMA-ES (IPOP) on the same budget: {} evaluations of the same 6 flights of the training battery ({}: the paper's vehicle on the paper's helix and circle), 8 parameters each, cost IAE x+y+z + 0.001 TV/s per flight, a divergence 100 x (2 - t/T). Each is flown below, tuned (`-tuned`) beside its default, with BSC and SMC (not tuned) at their defaults, on the test battery, whose trajectories, starts, disturbances and vehicles the training never had (docs/battery.md). The tuned controllers are `examples/tuned/contenders.toml`; `examples/tuned/regenerate.sh` regenerates them bit for bit (docs/tuning.md); `rotorlab battery` flies every contender on the same battery.\n",
        {
            let (last, rest) = crate::tuned::TUNED.split_last().expect("tuned contenders");
            format!("{} and {last}", rest.join(", "))
        },
        crate::tuned::BUDGET,
        t.train_id
    );
    let (md, csv) = battery_md_csv("### The test battery", &t.battery, &t.verdict, &t.rows);
    let _ = writeln!(s, "| contender | tuned: RMSE after t_s (m), default -> tuned | failed, default -> tuned | limit cycles, default -> tuned | the tuning's cost on the test battery, default -> tuned |\n|---|---|---|---|---|");
    let st = |label: &str| t.verdict.standings.iter().zip(&t.mean_cost).find(|(x, _)| x.contender == label);
    for c in crate::tuned::TUNED {
        if let (Some((d, dc)), Some((tu, tc))) = (st(c), st(&format!("{c}-tuned"))) {
            let f = |x: f64| if x.is_finite() { sig(x) } else { "-".into() };
            let _ = writeln!(
                s,
                "| {c} | {} -> {} | {} -> {} of {} | {} of {} -> {} of {} | {} -> {} |",
                f(d.rmse_m),
                f(tu.rmse_m),
                d.failures,
                tu.failures,
                d.flights,
                d.limit_cycles,
                d.flown,
                tu.limit_cycles,
                tu.flown,
                sig(*dc),
                sig(*tc)
            );
        }
    }
    let fb = t.verdict.standings.iter().find(|x| x.contender == "fbsc-tuned");
    let sat = t.verdict.standings.iter().find(|x| x.contender == "bsc_sat-tuned");
    if let (Some(f), Some(b)) = (fb, sat) {
        let pairs = [
            ("RMSE", f.rmse_m, b.rmse_m),
            ("effort", f.effort_per_s, b.effort_per_s),
            ("failure rate", f.failure_rate(), b.failure_rate()),
        ];
        let better: Vec<&str> = pairs.iter().filter(|p| p.1 < p.2).map(|p| p.0).collect();
        let worse: Vec<&str> = pairs.iter().filter(|p| p.1 > p.2).map(|p| p.0).collect();
        let sentence = match (better.is_empty(), worse.is_empty()) {
            (false, true) => "FBSC dominates BSC-sat (better or equal in all three)".to_string(),
            (true, false) => "BSC-sat dominates FBSC".to_string(),
            _ => format!(
                "neither dominates: FBSC is better in {}, worse in {}",
                if better.is_empty() { "none".into() } else { better.join(", ") },
                if worse.is_empty() { "none".into() } else { worse.join(", ") }
            ),
        };
        let _ = writeln!(
            s,
            "\n- **After fair tuning, FBSC against the plain boundary layer it was derived from** (both tuned, on the common flights of the test battery): RMSE {} vs {} m, effort {} vs {} 1/s, failures {} vs {} of {}, limit cycles {} vs {}: {}.",
            sig(f.rmse_m),
            sig(b.rmse_m),
            sig(f.effort_per_s),
            sig(b.effort_per_s),
            f.failures,
            b.failures,
            f.flights,
            f.limit_cycles,
            b.limit_cycles,
            sentence
        );
    }
    let _ = writeln!(s, "\n{md}");
    (s, csv)
}

/// A battery's verdict (`crate::battery::verdict`) as Markdown under `heading`, and its rows as
/// battery.csv (one line per contender and flight).
pub fn battery_md_csv(
    heading: &str,
    battery: &crate::battery::Battery,
    v: &crate::battery::Verdict,
    rows: &[crate::battery::FlightRow],
) -> (String, String) {
    use crate::battery::verdict::{CVAR_LEVELS, FAILURE_SCALE};
    let mut s = String::new();
    let ci = |c: (f64, f64)| if c.0.is_finite() { format!("[{}, {}]", sig(c.0), sig(c.1)) } else { "-".into() };
    let opt = |x: f64| if x.is_finite() { sig(x) } else { "-".into() };
    let _ = writeln!(s, "{heading}\n");
    let _ = writeln!(
        s,
        "Battery **{}**: {} ({} conditions, {} flights per contender). Tracking and effort are compared on the **{} of {} flights every contender flew** (a mean over conditions of each condition's mean, its 95 % percentile-bootstrap interval over conditions); failures count over all flights (Wilson 95 % interval). Effort is the RMS rotor acceleration over the mean rotor speed after t_s (1/s): what wears a motor. Tilt limit 45 deg (PX4's MPC_TILTMAX_AIR); a rotor within 0.5 % of its speed range of a limit is saturated; a limit cycle is a tonal, persistent oscillation after t_s above 0.5 deg in attitude or 5 % in rotor speed.\n",
        v.battery,
        battery.description,
        battery.conditions.len(),
        v.flights_per_contender,
        v.common_flights,
        v.flights_per_contender
    );
    let _ = writeln!(
        s,
        "| contender | RMSE after t_s (m) [95 %] | CVaR{:.0} / CVaR{:.0} (m) | effort (1/s) [95 %] | TV/s | failed [95 %] | limit cycles | max tilt (deg) | time tilt > 45 deg | time at a rotor limit | Pareto |\n|---|---|---|---|---|---|---|---|---|---|---|",
        CVAR_LEVELS[0] * 100.0,
        CVAR_LEVELS[1] * 100.0
    );
    for st in &v.standings {
        let _ = writeln!(
            s,
            "| {} | {} {} | {} / {} | {} {} | {} | {} of {} [{:.0}-{:.0} %] | {} of {} | {} | {:.2} % | {:.2} % | {} |",
            st.contender,
            opt(st.rmse_m),
            ci(st.rmse_ci),
            opt(st.rmse_cvar[0]),
            opt(st.rmse_cvar[1]),
            opt(st.effort_per_s),
            ci(st.effort_ci),
            opt(st.tv_per_s),
            st.failures,
            st.flights,
            100.0 * st.failure_ci.0,
            100.0 * st.failure_ci.1,
            st.limit_cycles,
            st.flown,
            if st.max_tilt_rad.is_finite() { format!("{:.1}", st.max_tilt_rad.to_degrees()) } else { "-".into() },
            100.0 * st.tilt_over_share,
            100.0 * st.saturated_share,
            if st.pareto { "yes" } else { "" }
        );
    }
    let front: Vec<&str> = v.standings.iter().filter(|s| s.pareto).map(|s| s.contender.as_str()).collect();
    let _ = writeln!(
        s,
        "\n**Pareto front** on (RMSE, effort, failure rate), each minimised: {}. No contender off the front is better than one on it in all three.\n",
        front.join(", ")
    );
    let _ = writeln!(
        s,
        "**Scalar rankings** (J = w_t RMSE / best RMSE + w_e effort / best effort + w_f failure rate / {:.0} %; lower is better), ranks under four stated weightings:\n",
        FAILURE_SCALE * 100.0
    );
    let names: Vec<String> = crate::battery::WEIGHTINGS
        .iter()
        .map(|w| format!("{} (w_t {}, w_e {}, w_f {})", w.name, w.tracking, w.effort, w.failure))
        .collect();
    let _ = writeln!(s, "| contender | {} |\n|---|{}", names.join(" | "), "---|".repeat(names.len()));
    let mut order: Vec<&crate::battery::Standing> = v.standings.iter().collect();
    order.sort_by_key(|s| s.ranks.first().copied().unwrap_or(usize::MAX));
    for st in &order {
        let cells: Vec<String> =
            st.ranks.iter().zip(&st.scores).map(|(r, j)| format!("{} ({})", ordinal(*r), sig(*j))).collect();
        let _ = writeln!(s, "| {} | {} |", st.contender, cells.join(" | "));
    }
    let _ = writeln!(
        s,
        "\n{}\n",
        if v.order_holds {
            "The order is the same under every weighting.".to_string()
        } else {
            let firsts: Vec<&str> = (0..crate::battery::WEIGHTINGS.len())
                .map(|i| v.standings.iter().find(|s| s.ranks.get(i) == Some(&1)).map_or("-", |s| s.contender.as_str()))
                .collect();
            let moved = v.standings.iter().filter(|s| s.ranks.windows(2).any(|w| w[0] != w[1])).count();
            if firsts.windows(2).all(|w| w[0] == w[1]) {
                format!(
                    "The first place holds under every weighting ({}); {moved} of {} contenders change rank between weightings: read the lower places with the Pareto front.",
                    firsts[0],
                    v.standings.len()
                )
            } else {
                let named: Vec<String> = crate::battery::WEIGHTINGS
                    .iter()
                    .zip(&firsts)
                    .map(|(w, f)| format!("{f} under {}", w.name))
                    .collect();
                format!("The first place changes with the weights ({}): no single number crowns a winner here; read the Pareto front.", named.join(", "))
            }
        }
    );
    let oscillating: Vec<String> = v
        .standings
        .iter()
        .filter(|s| s.limit_cycles > 0)
        .map(|s| format!("{} ({} of {} flights)", s.contender, s.limit_cycles, s.flown))
        .collect();
    if !oscillating.is_empty() {
        let _ = writeln!(s, "Limit cycles (a steady oscillation RMSE does not see): {}.\n", oscillating.join(", "));
    }
    // Per condition: mean RMSE of the flights flown (mm), failures and limit cycles marked.
    let labels: Vec<&str> = v.standings.iter().map(|s| s.contender.as_str()).collect();
    let _ = writeln!(
        s,
        "Per condition: mean RMSE after t_s over the flights flown, mm (`n/m div` where n of m diverged, earliest time; `LC` a limit cycle):\n"
    );
    let _ = writeln!(
        s,
        "| condition | trajectory | start | disturbance | vehicle | {} |\n|---|---|---|---|---|{}",
        labels.join(" | "),
        "---|".repeat(labels.len())
    );
    for (c, cond) in battery.conditions.iter().enumerate() {
        let cells: Vec<String> = v
            .cells
            .iter()
            .filter(|x| x.condition == c)
            .map(|x| {
                let mut t = if x.flown > 0 { format!("{:.1}", 1000.0 * x.rmse_m) } else { String::new() };
                if let Some((at, _)) = &x.first_divergence {
                    t = format!("{t} {}/{} div {:.2} s", x.flights - x.flown, x.flights, at).trim().to_string();
                }
                if x.limit_cycles > 0 {
                    t.push_str(" LC");
                }
                t
            })
            .collect();
        let _ = writeln!(s, "| {} | {} | {} |", cond.name, cond.axes.join(" | "), cells.join(" | "));
    }
    let mut csv_rows = vec![[
        "battery",
        "condition",
        "trajectory",
        "start",
        "disturbance",
        "vehicle",
        "flight",
        "contender",
        "outcome",
        "diverged_at_s",
        "reason",
        "rmse_after_m",
        "iae_xyz",
        "rotor_energy_j",
        "tv_per_s",
        "max_tilt_rad",
        "tilt_over_s",
        "rotor_saturated_s",
        "rms_rotor_accel_radps2",
        "rms_rotor_accel_per_s",
        "limit_cycle",
        "attitude_cycle_rad",
        "attitude_cycle_hz",
        "rotor_cycle",
        "rotor_cycle_hz",
    ]
    .map(String::from)
    .to_vec()];
    for r in rows {
        let cond = &battery.conditions[r.condition];
        let (at, why) = match &r.outcome {
            Outcome::Diverged { t_s, why } => (t_s.to_string(), why.to_string()),
            Outcome::Completed => (String::new(), String::new()),
        };
        let flew = r.flew();
        let m = |x: f64| if flew { csv_num(x) } else { String::new() };
        let o = |x: Option<f64>| x.filter(|_| flew).map(csv_num).unwrap_or_default();
        let lc = &r.vitals.limit_cycle;
        let mut row = vec![v.battery.clone(), cond.name.clone()];
        row.extend(cond.axes.iter().cloned());
        row.extend([
            r.flight.to_string(),
            r.contender.clone(),
            r.outcome.kind().to_string(),
            at,
            why,
            m(r.rmse_after_m()),
            m(r.metrics.iae_xyz()),
            o(r.metrics.rotor_energy_j),
            m(r.metrics.tv_per_s_total()),
            m(r.vitals.max_tilt_rad),
            m(r.vitals.tilt_over_s),
            o(r.vitals.rotor_saturated_s),
            o(r.vitals.rms_rotor_accel_radps2),
            o(r.vitals.rms_rotor_accel_per_s),
            if flew { lc.oscillates.to_string() } else { String::new() },
            m(lc.attitude.amplitude),
            m(lc.attitude.frequency_hz),
            o(lc.rotor_speed.map(|t| t.amplitude)),
            o(lc.rotor_speed.map(|t| t.frequency_hz)),
        ]);
        csv_rows.push(row);
    }
    (s, csv_text(csv_rows))
}

/// The ablation campaign as Markdown: the features, each variant's Pareto front and failures, and
/// per finding of the unchanged battery which features flip it.
pub fn ablation_md(a: &crate::ablation::Ablation) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Ablation: which plant feature drives each finding\n");
    let _ = writeln!(
        s,
        "Battery **{}** ({} flights per contender), flown unchanged and with one plant feature changed at a time. A finding is what the unchanged battery's verdict says (tracking orders on the common flights where the larger RMSE is at least {}x the smaller; failures; limit cycles; the best flier of each condition); each cell says whether it holds with the feature changed. Regenerate: `rotorlab ablate {}`.\n",
        a.battery.id(),
        a.battery.flight_count(),
        crate::ablation::MARGIN,
        a.battery.name
    );
    let _ = writeln!(
        s,
        "| feature | change | Pareto front | failures (of {} flights each) |\n|---|---|---|---|",
        a.battery.flight_count()
    );
    let front = |v: &crate::battery::Verdict| {
        v.standings.iter().filter(|s| s.pareto).map(|s| s.contender.as_str()).collect::<Vec<_>>().join(", ")
    };
    let fails = |v: &crate::battery::Verdict| {
        v.standings.iter().map(|s| format!("{} {}", s.contender, s.failures)).collect::<Vec<_>>().join(", ")
    };
    if let Some(v) = a.verdicts.first() {
        let _ = writeln!(s, "| (none) | the battery as it is | {} | {} |", front(v), fails(v));
    }
    for (f, v) in a.features.iter().zip(a.verdicts.iter().skip(1)) {
        let _ = writeln!(s, "| {} | {} | {} | {} |", f.name, f.what, front(v), fails(v));
    }
    let names: Vec<&str> = a.features.iter().map(|f| f.name).collect();
    let _ = writeln!(
        s,
        "\n| finding (unchanged battery) | flipped by | {} |\n|---|---|{}",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for f in &a.findings {
        let by = f.flipped_by(&a.features);
        let cells: Vec<String> = f
            .under
            .iter()
            .map(|(holds, v)| if *holds { format!("holds ({v})") } else { format!("**flips** ({v})") })
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            f.text,
            if by.is_empty() { "none".to_string() } else { by.join(", ") },
            cells.join(" | ")
        );
    }
    s
}
