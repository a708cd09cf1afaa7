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
