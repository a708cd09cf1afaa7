//! Figures: a small plotting layer (`plot`), one flight (`flight`), comparisons (`compare`),
//! fuzzy systems (`fuzzy`), the self-contained HTML report (`report`) and the data of its
//! interactive views (`explore`), and the campaigns' figures (`campaign`).

pub mod campaign;
#[cfg(test)]
mod checks;
pub mod compare;
pub mod explore;
pub mod flight;
pub mod fuzzy;
pub mod plot;
pub mod report;

use anyhow::Result;
use std::path::{Path, PathBuf};

/// Draws every figure of one flight into `dir/figures/` as PNG and SVG; the reference is drawn
/// from `trajectory` over the whole `duration_s` (a diverged flight's log ends early).
pub fn write_flight(
    dir: &Path,
    name: &str,
    log: &rotorlab::sim::FlightLog,
    trajectory: &dyn rotorlab::trajectory::Trajectory,
    duration_s: f64,
    events: &[(f64, String)],
    waypoints: &[[f64; 3]],
) -> Result<Vec<PathBuf>> {
    let dt = (duration_s / 10_000.0).max(log.control_period_s);
    let reference = flight::reference_log(trajectory, duration_s, dt);
    let mut files = Vec::new();
    for (stem, mut fig) in flight::all(name, log, &reference, waypoints) {
        // The flight's events on every time axis.
        for p in fig.panels.iter_mut().filter(|p| p.xlabel == "t (s)") {
            p.events = events.to_vec();
        }
        files.extend(plot::save(&fig, &dir.join("figures"), &stem)?);
    }
    Ok(files)
}

/// The events of a scenario's disturbance, for the time axes: payload changes, rotor losses, gusts.
pub fn events(d: &rotorlab::disturbance::Disturbance) -> Vec<(f64, String)> {
    use rotorlab::disturbance::WindConfig;
    let mut v: Vec<(f64, String)> = Vec::new();
    for p in &d.payload {
        v.push((p.time_s, format!("payload {:+.0} %", p.mass_fraction * 100.0)));
    }
    for r in &d.rotor_loss {
        v.push((r.time_s, format!("rotor {} at {:.0} %", r.rotor, r.effectiveness * 100.0)));
    }
    for w in &d.wind {
        if let WindConfig::Gust { start_s, .. } = w {
            v.push((*start_s, "gust".to_string()));
        }
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}
