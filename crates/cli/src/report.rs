//! Text tables for the terminal and Markdown reports.

use rotorlab::metrics::{Metrics, CHANNELS, INPUTS};
use std::fmt::Write;

/// The metrics of one flight as two Markdown tables (tracking, inputs).
pub fn metrics_table(m: &Metrics) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| channel | IAE | ISE | ITAE | RMSE | max | IAE t>{ts} | RMSE t>{ts} | max t>{ts} |",
        ts = m.settle_time_s
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for c in CHANNELS {
        let (w, a) = (&m.tracking[c].whole, &m.tracking[c].after_settle);
        let _ = writeln!(
            s,
            "| {c} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3e} | {:.3e} |",
            w.iae, w.ise, w.itae, w.rmse, w.max_abs, a.iae, a.rmse, a.max_abs
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "| input | energy | total variation | TV per s | power share > {} Hz |", m.hf_cutoff_hz);
    let _ = writeln!(s, "|---|---|---|---|---|");
    for i in INPUTS {
        let x = &m.inputs[i];
        let _ = writeln!(
            s,
            "| {i} | {:.4e} | {:.4e} | {:.4e} | {:.4} |",
            x.energy, x.total_variation, x.total_variation_per_s, x.high_freq_power_share
        );
    }
    if let Some(e) = m.rotor_energy_j {
        let _ = writeln!(s, "\nrotor mechanical energy: {e:.1} J");
    }
    s
}

use rotorlab::experiment::paper::{self, CaseResult, PaperController, PaperSettings};
use rotorlab::scenario::PlantKind;
use rotorlab::sim::Outcome;

/// The paper's printed Tables 4 and 5 ("%", normaliser unknown): (x, y, z) for BSC, FBSC.
const TABLE4: [[&str; 2]; 3] = [["1566.2%", "10,135%"], ["287.34%", "1618.5%"], ["288.77%", "64.43%"]];
const TABLE5: [[&str; 2]; 3] = [["10,386%", "9866.3%"], ["9146.6%", "1680.7%"], ["5988.5%", "64.85%"]];

fn find<'a>(
    rs: &'a [CaseResult],
    plant: PlantKind,
    traj: &str,
    dist: bool,
    t: f64,
    c: PaperController,
) -> Option<&'a CaseResult> {
    rs.iter().find(|r| {
        r.case.plant == plant
            && r.case.trajectory == traj
            && r.case.disturbed == dist
            && r.case.control_period_s == t
            && r.case.controller == c
    })
}

fn outcome_cell(o: &Outcome) -> String {
    match o {
        Outcome::Completed => "flew".into(),
        Outcome::Diverged { t_s, why } => format!("diverged at {t_s:.2} s ({why})"),
    }
}

fn num(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

/// Every run's metrics as CSV.
pub fn paper_summary_csv(rs: &[CaseResult]) -> String {
    let mut s = String::from("id,plant,trajectory,disturbed,control_period_s,controller,outcome,diverged_at_s,reason");
    for c in ["x", "y", "z", "psi"] {
        s.push_str(&format!(",iae_{c},iae_{c}_after_ts,rmse_{c}_after_ts,max_{c}_after_ts"));
    }
    s.push_str(",settling_time_s");
    for i in rotorlab::metrics::INPUTS {
        s.push_str(&format!(",energy_{i},tv_{i},tv_per_s_{i},hf_share_{i}"));
    }
    s.push_str(",rotor_energy_j\n");
    for r in rs {
        let (oc, at, why) = match r.outcome {
            Outcome::Completed => ("flew", String::new(), String::new()),
            Outcome::Diverged { t_s, why } => ("diverged", t_s.to_string(), why.to_string()),
        };
        let plant = match r.case.plant {
            PlantKind::Paper => "paper",
            PlantKind::RigidBody => "rigid_body",
        };
        s.push_str(&format!(
            "{},{plant},{},{},{},{},{oc},{at},\"{why}\"",
            r.case.id(),
            r.case.trajectory,
            r.case.disturbed,
            r.case.control_period_s,
            r.case.controller.name()
        ));
        let m = &r.metrics;
        for c in ["x", "y", "z", "psi"] {
            let t = &m.tracking[c];
            s.push_str(&format!(
                ",{},{},{},{}",
                t.whole.iae, t.after_settle.iae, t.after_settle.rmse, t.after_settle.max_abs
            ));
        }
        s.push_str(&format!(",{}", m.settling_time_s.map(|v| v.to_string()).unwrap_or_default()));
        for i in rotorlab::metrics::INPUTS {
            let x = &m.inputs[i];
            s.push_str(&format!(
                ",{},{},{},{}",
                x.energy, x.total_variation, x.total_variation_per_s, x.high_freq_power_share
            ));
        }
        s.push_str(&format!(",{}\n", m.rotor_energy_j.map(|v| v.to_string()).unwrap_or_default()));
    }
    s
}

/// summary.md: (a) Tables 4/5 analogue, (b) every run, (c) energy and chattering per controller,
/// (d) verdicts.
pub fn paper_summary_md(rs: &[CaseResult], st: &PaperSettings) -> String {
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
            let v =
                |ctl| {
                    find(rs, PlantKind::Paper, "helix", dist, 0.001, ctl)
                        .map(|r| {
                            if r.outcome.diverged() {
                                "diverged".into()
                            } else {
                                num(r.metrics.tracking[*c].whole.iae)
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
    let _ = writeln!(s, "## (b) Every run\n");
    let _ = writeln!(
        s,
        "IAE over the whole flight; after t_s = steady-state window; settling = first time after which |p - p_d| stays within 5 cm; TV/s = total variation per second summed over the four inputs; HF = mean share of input power above 5 Hz.\n"
    );
    let _ = writeln!(s, "| run | outcome | IAE x | IAE y | IAE z | IAE x+y+z after t_s | worst RMSE after t_s, m | settling, s | energy u_s | energy tau (sum) | TV/s (sum) | HF | rotor energy, J |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rs {
        let m = &r.metrics;
        let tau_e: f64 = ["tau_phi", "tau_theta", "tau_psi"].iter().map(|i| m.inputs[*i].energy).sum();
        let tv: f64 = rotorlab::metrics::INPUTS.iter().map(|i| m.inputs[*i].total_variation_per_s).sum();
        let hf: f64 = rotorlab::metrics::INPUTS.iter().map(|i| m.inputs[*i].high_freq_power_share).sum::<f64>() / 4.0;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} |",
            r.case.id(),
            outcome_cell(&r.outcome),
            num(m.tracking["x"].whole.iae),
            num(m.tracking["y"].whole.iae),
            num(m.tracking["z"].whole.iae),
            if r.outcome.diverged() { "-".to_string() } else { num(paper::iae_xyz(m, true)) },
            if r.outcome.diverged() { "-".to_string() } else { num(paper::worst_rmse_after(m)) },
            m.settling_time_s.map(|t| format!("{t:.2}")).unwrap_or_else(|| "never".into()),
            num(m.inputs["u_s"].energy),
            num(tau_e),
            num(tv),
            hf,
            m.rotor_energy_j.map(num).unwrap_or_else(|| "-".into())
        );
    }
    let _ = writeln!(s, "\n## (c) Control energy and chattering per controller\n");
    let _ =
        writeln!(s, "Medians over the cells each controller flew without diverging (and the number of divergences).\n");
    let _ = writeln!(s, "| plant | controller | flew | diverged | energy u_s | energy tau (sum) | TV/s u_s | TV/s tau_phi | TV/s tau_theta | TV/s tau_psi | HF share |\n|---|---|---|---|---|---|---|---|---|---|---|");
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        for c in PaperController::ALL {
            let cells: Vec<&CaseResult> =
                rs.iter().filter(|r| r.case.plant == plant && r.case.controller == c).collect();
            let ok: Vec<&&CaseResult> = cells.iter().filter(|r| !r.outcome.diverged()).collect();
            let med = |f: &dyn Fn(&CaseResult) -> f64| {
                let mut v: Vec<f64> = ok.iter().map(|r| f(r)).collect();
                v.sort_by(f64::total_cmp);
                if v.is_empty() {
                    "-".to_string()
                } else {
                    num(v[v.len() / 2])
                }
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                if plant == PlantKind::Paper { "design model" } else { "rigid body" },
                c.name(),
                ok.len(),
                cells.len() - ok.len(),
                med(&|r| r.metrics.inputs["u_s"].energy),
                med(&|r| ["tau_phi", "tau_theta", "tau_psi"].iter().map(|i| r.metrics.inputs[*i].energy).sum()),
                med(&|r| r.metrics.inputs["u_s"].total_variation_per_s),
                med(&|r| r.metrics.inputs["tau_phi"].total_variation_per_s),
                med(&|r| r.metrics.inputs["tau_theta"].total_variation_per_s),
                med(&|r| r.metrics.inputs["tau_psi"].total_variation_per_s),
                med(&|r| rotorlab::metrics::INPUTS
                    .iter()
                    .map(|i| r.metrics.inputs[*i].high_freq_power_share)
                    .sum::<f64>()
                    / 4.0),
            );
        }
    }
    let _ = writeln!(s, "\n## (d) The paper's claims\n");
    for v in paper::verdicts(rs) {
        let _ = writeln!(s, "- **{}**: {}. {}.", v.claim, v.verdict, v.detail);
    }
    let (iae, tv, n) = paper::fbsc_vs_sat(rs);
    let _ = writeln!(
        s,
        "- **The comparison the paper leaves out, FBSC against a plain boundary layer (BSC-sat)**: over {n} cells where both flew, FBSC / BSC-sat has median IAE ratio {iae:.3} and median chattering ratio {tv:.3}."
    );
    let div: Vec<String> = rs
        .iter()
        .filter(|r| r.outcome.diverged())
        .map(|r| format!("{} ({})", r.case.id(), outcome_cell(&r.outcome)))
        .collect();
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
