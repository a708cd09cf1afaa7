//! The scenario TOML format: vehicle, plant, controller and gains, trajectory, disturbance, solver,
//! control period, duration and output. Unknown keys, wrong types and out-of-range values are
//! errors that name the key and its line.

use crate::control::{BscGains, BscLimits, SwitchingConfig};
use crate::disturbance::Disturbance;
use crate::plant::{RigidBodyParams, VehicleState};
use crate::sim::{DivergenceLimits, SolverConfig};
use crate::trajectory::TrajectoryConfig;
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

/// The paper's helix under BSC: the default scenario, embedded.
pub const PAPER_HELIX_TOML: &str = include_str!("../../../examples/paper_helix_bsc.toml");

/// A scenario error: the key (dotted path), its line where known, and what to do.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub struct ScenarioError {
    pub key: String,
    pub line: Option<usize>,
    pub message: String,
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: `{}`: {}", self.key, self.message),
            None => write!(f, "`{}`: {}", self.key, self.message),
        }
    }
}

/// Which plant flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The paper's design model (spec section 1).
    #[default]
    Paper,
    /// Rigid body with rotors: the unmodelled dynamics are real.
    RigidBody,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    #[serde(default)]
    pub model: PlantKind,
    /// Settings of the rigid body (ignored by the paper model).
    #[serde(default)]
    pub rigid_body: RigidBodyParams,
}

/// Controller family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Backstepping (spec section 2) with the configured switching function.
    #[default]
    Backstepping,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    #[serde(default)]
    pub kind: ControllerKind,
    /// Name in tables; default from the switching function ("bsc", "bsc_sat").
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub switching: SwitchingConfig,
    #[serde(default)]
    pub gains: BscGains,
    #[serde(default)]
    pub limits: BscLimits,
    /// The controller's own model of the vehicle; absent means the plant's `[vehicle]` values.
    #[serde(default)]
    pub nominal: Option<VehicleParams>,
}

impl ControllerConfig {
    pub fn display_name(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            match self.switching {
                SwitchingConfig::Sgn => "bsc",
                SwitchingConfig::Sat { .. } => "bsc_sat",
                SwitchingConfig::Fuzzy { .. } => "fbsc",
            }
            .to_string()
        })
    }
}

/// Initial state, paper convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    pub position_m: [f64; 3],
    pub velocity_mps: [f64; 3],
    pub euler_rad: [f64; 3],
    pub euler_rate_radps: [f64; 3],
}

impl From<InitialState> for VehicleState {
    fn from(i: InitialState) -> Self {
        VehicleState {
            position_m: i.position_m,
            velocity_mps: i.velocity_mps,
            euler_rad: i.euler_rad,
            euler_rate_radps: i.euler_rate_radps,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSettings {
    /// Start of the steady-state window t_s, s.
    #[serde(default = "ten")]
    pub settle_time_s: f64,
    /// Cutoff of the chattering power share, Hz.
    #[serde(default = "five")]
    pub hf_cutoff_hz: f64,
    /// Band of the settling time (position error), m.
    #[serde(default = "five_cm")]
    pub settling_tolerance_m: f64,
}

fn five_cm() -> f64 {
    0.05
}

fn ten() -> f64 {
    10.0
}
fn five() -> f64 {
    5.0
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self { dir: None, every: 1 }
    }
}

impl Default for MetricsSettings {
    fn default() -> Self {
        Self { settle_time_s: 10.0, hf_cutoff_hz: 5.0, settling_tolerance_m: 0.05 }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Folder for timeseries.csv and metrics.json (the CLI's --out overrides it).
    #[serde(default)]
    pub dir: Option<String>,
    /// Write every n-th sample to timeseries.csv (1: all; metrics always use all samples).
    #[serde(default = "one_usize")]
    pub every: usize,
}

fn one_usize() -> usize {
    1
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Flight duration, s.
    pub duration_s: f64,
    /// Sample time of the zero-order-hold control loop, s.
    pub control_period_s: f64,
    /// The plant's true parameters.
    #[serde(default)]
    pub vehicle: VehicleParams,
    #[serde(default)]
    pub plant: PlantConfig,
    #[serde(default)]
    pub controller: ControllerConfig,
    #[serde(default)]
    pub trajectory: TrajectoryConfig,
    #[serde(default)]
    pub initial: InitialState,
    #[serde(default)]
    pub disturbance: Disturbance,
    #[serde(default)]
    pub solver: SolverConfig,
    #[serde(default)]
    pub limits: DivergenceLimits,
    #[serde(default)]
    pub metrics: MetricsSettings,
    #[serde(default)]
    pub output: OutputConfig,
}

/// The table header in force at 1-based `line`.
fn table_at(src: &str, line: usize) -> String {
    let mut current = String::new();
    for raw in src.lines().take(line) {
        let l = raw.trim();
        if let Some(h) = l.strip_prefix("[[").and_then(|l| l.split("]]").next()) {
            current = h.trim().to_string();
        } else if let Some(h) = l.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = h.trim().to_string();
        }
    }
    current
}

/// Finds the line of `key` inside table `table` (dotted; "" for the root) in TOML source.
fn locate(src: &str, table: &str, key: &str) -> Option<usize> {
    let mut current = String::new();
    let mut table_line = None;
    for (i, raw) in src.lines().enumerate() {
        let line = raw.trim();
        if let Some(h) = line.strip_prefix("[[").and_then(|l| l.split("]]").next()) {
            current = h.trim().to_string();
            if current == table {
                table_line = table_line.or(Some(i + 1));
            }
            continue;
        }
        if let Some(h) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = h.trim().to_string();
            if current == table {
                table_line = table_line.or(Some(i + 1));
            }
            continue;
        }
        if current == table {
            if let Some((k, _)) = line.split_once('=') {
                if k.trim().trim_matches('"') == key {
                    return Some(i + 1);
                }
            }
        }
    }
    table_line
}

impl Scenario {
    /// Parses and validates.
    pub fn from_toml_str(src: &str) -> Result<Self, ScenarioError> {
        let sc: Scenario = toml::from_str(src).map_err(|e| {
            let start = e.span().map(|s| s.start.min(src.len())).unwrap_or(0);
            let mut line = src[..start].matches('\n').count() + 1;
            // The span covers the offending value (wrong type) or its table (unknown field): find
            // the key's own line.
            let unknown = e.message().split("unknown field `").nth(1).and_then(|r| r.split('`').next());
            if let Some(k) = unknown {
                let found = src.lines().skip(line - 1).position(|l| l.split('=').next().is_some_and(|x| x.trim() == k));
                if let Some(off) = found {
                    line += off;
                }
            }
            let key_here = src.lines().nth(line - 1).and_then(|l| l.split_once('=')).map(|(k, _)| k.trim().to_string());
            let table = table_at(src, line);
            let key = match key_here.or(unknown.map(str::to_string)) {
                Some(k) if table.is_empty() => k,
                Some(k) => format!("{table}.{k}"),
                None => table,
            };
            ScenarioError { key, line: Some(line), message: e.message().to_string() }
        })?;
        sc.validate().map_err(|(table, key, message)| ScenarioError {
            key: if table.is_empty() { key.to_string() } else { format!("{table}.{key}") },
            line: locate(src, table, key),
            message,
        })?;
        Ok(sc)
    }

    /// The embedded default: the paper's helix under BSC on the paper model.
    pub fn paper_default() -> Self {
        // The embedded file is tested to parse; a failure here is a build defect, not user input.
        Self::from_toml_str(PAPER_HELIX_TOML).expect("embedded paper scenario is valid")
    }

    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Range checks: (table, key, message).
    pub fn validate(&self) -> Result<(), (&'static str, &'static str, String)> {
        let pos = |table: &'static str, key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err((table, key, format!("{v} must be a positive number")))
            }
        };
        pos("", "duration_s", self.duration_s)?;
        pos("", "control_period_s", self.control_period_s)?;
        if self.control_period_s > self.duration_s {
            return Err(("", "control_period_s", "must not exceed duration_s".into()));
        }
        if self.duration_s / self.control_period_s > 5.0e7 {
            return Err((
                "",
                "control_period_s",
                "more than 5e7 samples: lengthen the period or shorten the flight".into(),
            ));
        }
        self.vehicle.validate().map_err(|e| ("vehicle", e.field, format!("{} {}", e.value, e.reason)))?;
        if let Some(n) = &self.controller.nominal {
            n.validate().map_err(|e| ("controller.nominal", e.field, format!("{} {}", e.value, e.reason)))?;
        }
        self.plant.rigid_body.validate(&self.vehicle).map_err(|e| {
            let table = if e.field.contains("speed") || e.field.contains("motor") || e.field.contains("rotor_inertia") {
                "plant.rigid_body.rotor"
            } else if [
                "radius_m",
                "solidity",
                "air_density_kgpm3",
                "thrust_coeff",
                "induced_power_factor",
                "profile_drag_coeff",
            ]
            .contains(&e.field)
            {
                "plant.rigid_body.rotor.aero"
            } else {
                "plant.rigid_body"
            };
            (table, e.field, format!("{} {}", e.value, e.reason))
        })?;
        self.controller.gains.validate().map_err(|(k, m)| ("controller.gains", k, m))?;
        self.controller.limits.validate().map_err(|(k, m)| ("controller.limits", k, m))?;
        self.controller.switching.validate().map_err(|(k, m)| ("controller.switching", k, m))?;
        self.controller
            .switching
            .rate_scales(self.controller.gains.surface_gains(), self.controller.gains.deltas())
            .map_err(|(k, m)| ("controller.switching", k, m))?;
        if let SwitchingConfig::Fuzzy { system, boundary, .. } = &self.controller.switching {
            let sys = crate::control::fbsc::load_system(system.as_deref())
                .map_err(|e| ("controller.switching", "system", e.to_string()))?;
            crate::control::fbsc::FuzzyBoundaryLayer::new(sys, *boundary, [0.0; 4])
                .map_err(|e| ("controller.switching", "system", e.to_string()))?;
        }
        self.trajectory.validate().map_err(|(k, m)| ("trajectory", k, m))?;
        self.solver.validate().map_err(|(k, m)| ("solver", k, m))?;
        self.disturbance.validate()?;
        let st =
            [self.initial.position_m, self.initial.velocity_mps, self.initial.euler_rad, self.initial.euler_rate_radps];
        if st.iter().flatten().any(|v| !v.is_finite()) {
            return Err(("initial", "position_m", "initial state values must be finite".into()));
        }
        pos("limits", "max_tilt_rad", self.limits.max_tilt_rad)?;
        pos("limits", "max_position_error_m", self.limits.max_position_error_m)?;
        if !(self.metrics.settle_time_s.is_finite()
            && self.metrics.settle_time_s >= 0.0
            && self.metrics.settle_time_s < self.duration_s)
        {
            return Err((
                "metrics",
                "settle_time_s",
                format!("{} must lie in [0, duration_s)", self.metrics.settle_time_s),
            ));
        }
        pos("metrics", "hf_cutoff_hz", self.metrics.hf_cutoff_hz)?;
        pos("metrics", "settling_tolerance_m", self.metrics.settling_tolerance_m)?;
        if self.output.every == 0 {
            return Err(("output", "every", "must be at least 1 (write every n-th sample)".into()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_is_the_paper_helix() {
        let s = Scenario::paper_default();
        assert_eq!(s.vehicle, VehicleParams::default());
        assert_eq!(s.trajectory, TrajectoryConfig::default());
        assert_eq!(s.controller.gains, BscGains::default());
        assert_eq!(s.duration_s, 100.0);
    }

    #[test]
    fn examples_parse() {
        for f in [
            "paper_helix_bsc.toml",
            "paper_circle_bsc.toml",
            "paper_helix_fbsc.toml",
            "rigid_helix_wind_rotor_loss.toml",
        ] {
            let path = format!("{}/../../examples/{f}", env!("CARGO_MANIFEST_DIR"));
            let src = std::fs::read_to_string(&path).unwrap();
            Scenario::from_toml_str(&src).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }

    #[test]
    fn errors_name_key_and_line() {
        let base = PAPER_HELIX_TOML;
        let bad_mass = base.replace("mass_kg = 0.8", "mass_kg = -0.8");
        let e = Scenario::from_toml_str(&bad_mass).unwrap_err();
        assert_eq!(e.key, "vehicle.mass_kg");
        let want = base.lines().position(|l| l.starts_with("mass_kg")).unwrap() + 1;
        assert_eq!(e.line, Some(want));

        let unknown = base.replace("mass_kg = 0.8", "mass_kg = 0.8\nmas = 1.0");
        let e = Scenario::from_toml_str(&unknown).unwrap_err();
        assert!(e.message.contains("unknown field `mas`"), "{e}");
        assert_eq!(e.line, Some(want + 1));

        let wrong_type = base.replace("duration_s = 100.0", "duration_s = \"long\"");
        let e = Scenario::from_toml_str(&wrong_type).unwrap_err();
        assert!(e.line.is_some(), "{e}");

        let zero = base.replace("control_period_s = 0.001", "control_period_s = 0.0");
        let e = Scenario::from_toml_str(&zero).unwrap_err();
        assert_eq!(e.key, "control_period_s");

        let nan = base.replace("k_z = 1.0", "k_z = nan");
        let e = Scenario::from_toml_str(&nan).unwrap_err();
        assert_eq!(e.key, "controller.gains.k_z");
        assert!(e.line.is_some());
    }
}
