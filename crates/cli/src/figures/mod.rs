//! Figures: a small plotting layer (`plot`), one flight (`flight`), comparisons (`compare`),
//! fuzzy systems (`fuzzy`), the self-contained HTML report (`report`) and the data of its
//! interactive views (`explore`), and the campaigns' figures (`campaign`).

pub mod campaign;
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
) -> Result<Vec<PathBuf>> {
    let dt = (duration_s / 10_000.0).max(log.control_period_s);
    let reference = flight::reference_log(trajectory, duration_s, dt);
    let mut files = Vec::new();
    for (stem, fig) in flight::all(name, log, &reference) {
        files.extend(plot::save(&fig, &dir.join("figures"), &stem)?);
    }
    Ok(files)
}
