//! The sweep behind FBSC's defaults: the disturbed helix on the design model at each control
//! period, over the boundary-layer number kappa (Phi = kappa T Delta) and the rate fraction rho
//! (tau_d = rho min(1/k, Phi/Delta)), each point against BSC-sgn on the same flight.

use crate::paper::{PaperCase, PaperController, PaperSettings, PaperTrajectory};
use crate::RunError;
use rotorlab::metrics::{InputMetrics, Metrics};
use rotorlab::scenario::{PlantKind, Scenario};
use rotorlab::sim::Outcome;
use rotorlab::Logging;
use serde::Serialize;

/// The grid of `rotorlab fbsc-sweep`.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepGrid {
    /// Control periods T, s.
    pub periods_s: Vec<f64>,
    /// kappa values.
    pub layer_numbers: Vec<f64>,
    /// rho values.
    pub rate_fractions: Vec<f64>,
}

impl Default for SweepGrid {
    fn default() -> Self {
        Self {
            periods_s: vec![0.001, 0.01],
            layer_numbers: vec![0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0],
            rate_fractions: vec![0.0, 0.25, 0.5, 0.9],
        }
    }
}

/// One point of the kappa / rho sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// Control period T, s.
    pub control_period_s: f64,
    /// Boundary-layer number kappa (Phi = kappa T Delta).
    pub layer_number: f64,
    /// Rate fraction rho (tau_d = rho min(1/k, Phi/Delta)).
    pub rate_fraction: f64,
    /// How the flight ended.
    pub outcome: Outcome,
    /// IAE of x + y + z after t_s, m s.
    pub iae_xyz_after_settle: f64,
    /// Largest RMSE over x, y, z after t_s, m.
    pub worst_rmse_after_settle_m: f64,
    /// Sum over the four inputs of total variation per second, each divided by BSC-sgn's.
    pub chattering_vs_bsc: f64,
    /// Sum over the four inputs of energy, each divided by BSC-sgn's.
    pub energy_vs_bsc: f64,
}

fn cell(controller: PaperController, control_period_s: f64) -> PaperCase {
    PaperCase {
        plant: PlantKind::Paper,
        trajectory: PaperTrajectory::Helix,
        disturbed: true,
        control_period_s,
        controller,
    }
}

/// Sum over the inputs of FBSC's value divided by BSC's.
fn ratio_sum(m: &Metrics, b: &Metrics, get: impl Fn(&InputMetrics) -> f64) -> f64 {
    m.inputs.iter().zip(b.inputs.iter()).map(|((_, mi), (_, bi))| get(mi) / get(bi).max(1e-300)).sum()
}

impl SweepGrid {
    /// Flights the sweep makes: one BSC baseline per period and one FBSC per grid point.
    pub fn flights(&self) -> usize {
        self.periods_s.len() * (1 + self.layer_numbers.len() * self.rate_fractions.len())
    }
}

/// Flies the grid on all cores, side by side in lanes (`crate::flights`); points in grid order
/// (period, kappa, rho). `each` is told of every finished flight (for progress).
pub fn run(duration_s: f64, grid: &SweepGrid, each: &(dyn Fn(&str) + Sync)) -> Result<Vec<SweepPoint>, RunError> {
    let base = PaperSettings { duration_s, ..PaperSettings::default() };
    let mut points = Vec::new();
    for (pi, &t) in grid.periods_s.iter().enumerate() {
        for &kappa in &grid.layer_numbers {
            for &rho in &grid.rate_fractions {
                points.push((pi, t, kappa, rho));
            }
        }
    }
    // The BSC baseline of each period, then every point's FBSC flight.
    let baselines = grid.periods_s.len();
    let scs: Vec<Scenario> = grid
        .periods_s
        .iter()
        .map(|&t| cell(PaperController::Bsc, t).scenario(&base))
        .chain(points.iter().map(|&(_, t, kappa, rho)| {
            let s = PaperSettings { layer_number: kappa, rate_fraction: rho, ..base.clone() };
            cell(PaperController::Fbsc, t).scenario(&s)
        }))
        .collect();
    let flown = crate::flights::fly_each(&scs, Logging::Off, |i, r| {
        match i.checked_sub(baselines) {
            None => each(&format!("bsc at {} ms", grid.periods_s[i] * 1e3)),
            Some(j) => {
                let (_, t, kappa, rho) = points[j];
                each(&format!("fbsc kappa {kappa} rho {rho} at {} ms: {}", t * 1e3, r.flight.outcome));
            }
        }
        Ok((r.flight.outcome, r.metrics))
    })?;
    let (bsc, fbsc) = flown.split_at(baselines);
    Ok(points
        .iter()
        .zip(fbsc)
        .map(|(&(pi, t, kappa, rho), (outcome, m))| {
            let b = &bsc[pi].1;
            SweepPoint {
                control_period_s: t,
                layer_number: kappa,
                rate_fraction: rho,
                outcome: *outcome,
                iae_xyz_after_settle: m.iae_xyz_after_settle(),
                worst_rmse_after_settle_m: m.worst_rmse_after_settle_m(),
                chattering_vs_bsc: ratio_sum(m, b, |i| i.total_variation_per_s),
                energy_vs_bsc: ratio_sum(m, b, |i| i.energy),
            }
        })
        .collect())
}
