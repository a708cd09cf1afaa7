//! Campaigns: flying a scenario end to end (build plant and controller, fly, measure, write), and
//! the paper's experiment matrix.

pub mod paper;
pub mod robustness;
pub mod sweep;

use crate::control::{Backstepping, Controller};
use crate::metrics::{self, Metrics, MetricsConfig};
use crate::plant::{Mixer, PaperModel, Plant, RigidBody};
use crate::scenario::{ControllerKind, PlantKind, Scenario};
use crate::sim::log::{write_atomic, LogError};
use crate::sim::{self, Flight, LoopConfig, Outcome};
use serde::Serialize;
use std::path::Path;

/// The plant a scenario asks for, with the plant's true parameters.
pub fn build_plant(sc: &Scenario) -> Box<dyn Plant> {
    let initial = sc.initial.into();
    match sc.plant.model {
        PlantKind::Paper => Box::new(PaperModel::new(sc.vehicle, initial, sc.solver)),
        PlantKind::RigidBody => Box::new(RigidBody::new(sc.vehicle, sc.plant.rigid_body, initial, sc.solver)),
    }
}

/// The controller a scenario asks for. It gets only its nominal parameters. Fails only where a
/// fuzzy system file cannot be read (validation already tried it).
pub fn build_controller(sc: &Scenario) -> Result<Box<dyn Controller>, String> {
    let c = &sc.controller;
    let nominal = sc.disturbance.nominal_for_controller(c.nominal.unwrap_or(sc.vehicle));
    let switching = c.switching.build(c.gains.surface_gains(), c.gains.deltas())?;
    Ok(match c.kind {
        ControllerKind::Backstepping => {
            Box::new(Backstepping::new(c.display_name(), nominal, c.gains, c.limits, switching))
        }
    })
}

/// A flown scenario with its metrics.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub flight: Flight,
    pub metrics: Metrics,
}

/// What metrics.json holds.
#[derive(Debug, Serialize)]
pub struct RunSummary<'a> {
    pub scenario: &'a str,
    pub plant: &'a str,
    pub controller: &'a str,
    pub control_period_s: f64,
    #[serde(flatten)]
    pub outcome: Outcome,
    pub samples: usize,
    /// timeseries.csv holds every n-th sample (metrics always use all of them).
    pub timeseries_every: usize,
    pub solver: crate::sim::SolverStats,
    pub metrics: &'a Metrics,
}

pub fn metrics_config(sc: &Scenario) -> MetricsConfig {
    let nominal = sc.controller.nominal.unwrap_or(sc.vehicle);
    MetricsConfig {
        settle_time_s: sc.metrics.settle_time_s,
        hf_cutoff_hz: sc.metrics.hf_cutoff_hz,
        weight_n: nominal.weight_n(),
        rotor_torque_constant: matches!(sc.plant.model, PlantKind::RigidBody)
            .then(|| Mixer::new(&sc.plant.rigid_body.rotor).km),
        settling_tolerance_m: sc.metrics.settling_tolerance_m,
    }
}

/// Flies a validated scenario.
pub fn run(sc: &Scenario) -> Result<RunResult, String> {
    let mut plant = build_plant(sc);
    let mut controller = build_controller(sc)?;
    let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
    let flight = sim::fly(plant.as_mut(), controller.as_mut(), &sc.trajectory, &sc.disturbance, &cfg);
    let metrics = metrics::compute(&flight.log, &metrics_config(sc));
    Ok(RunResult { flight, metrics })
}

/// Writes timeseries.csv, metrics.json and the scenario as flown (scenario.toml) into `dir`,
/// each atomically.
pub fn write_run(dir: &Path, sc: &Scenario, r: &RunResult) -> Result<(), LogError> {
    let every = sc.output.every.max(1);
    write_atomic(&dir.join("timeseries.csv"), |f| {
        let w = std::io::BufWriter::new(f);
        r.flight.log.write_csv_every(w, every).map_err(std::io::Error::other)
    })?;
    let summary = RunSummary {
        scenario: &sc.name,
        plant: &r.flight.log.plant,
        controller: &r.flight.log.controller,
        control_period_s: sc.control_period_s,
        outcome: r.flight.outcome,
        samples: r.flight.log.samples.len(),
        timeseries_every: every,
        solver: r.flight.solver,
        metrics: &r.metrics,
    };
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| LogError::Io { path: "metrics.json".into(), source: e.into() })?;
    write_atomic(&dir.join("metrics.json"), |f| std::io::Write::write_all(f, json.as_bytes()))?;
    let toml = sc.to_toml_string();
    write_atomic(&dir.join("scenario.toml"), |f| std::io::Write::write_all(f, toml.as_bytes()))
}
