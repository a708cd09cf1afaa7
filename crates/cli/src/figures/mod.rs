//! Figures: a small plotting layer (`plot`), one flight (`flight`), comparisons (`compare`),
//! fuzzy systems (`fuzzy`), the self-contained HTML report (`report`) and the data of its
//! interactive views (`explore`).

pub mod compare;
pub mod explore;
pub mod flight;
pub mod fuzzy;
pub mod plot;
pub mod report;

use anyhow::Result;
use std::path::{Path, PathBuf};

/// Draws every figure of one flight into `dir/figures/` as PNG and SVG.
pub fn write_flight(dir: &Path, name: &str, log: &rotorlab::sim::FlightLog) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for (stem, fig) in flight::all(name, log) {
        files.extend(plot::save(&fig, &dir.join("figures"), &stem)?);
    }
    Ok(files)
}
