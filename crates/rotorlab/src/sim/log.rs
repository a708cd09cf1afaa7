//! The flight log: one row per control sample, kept in memory. Writing it to disk (CSV) is the
//! experiment crate's business.

use crate::control::MAX_DIAGNOSTICS;
use crate::state::{Command, VehicleState};
use crate::trajectory::Reference;
use serde::Serialize;

/// One control sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    pub t: f64,
    pub state: VehicleState,
    pub reference: Reference,
    /// The command computed at t and held until the next sample (what the actuators received).
    pub command: Command,
    /// The wrench the rotors deliver at the sample, at their actual speeds (rigid body only).
    pub delivered: Option<Command>,
    pub rotor_speeds_radps: Option<[f64; 4]>,
    /// The controller's internal signals, named by `FlightLog::diagnostic_names` (the first
    /// `diagnostic_names.len()` entries are used).
    pub diagnostics: [f64; MAX_DIAGNOSTICS],
}

/// All samples of one flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLog {
    pub plant: String,
    pub controller: String,
    /// Names of the controller's diagnostic channels (`Sample::diagnostics`).
    pub diagnostic_names: Vec<String>,
    pub control_period_s: f64,
    pub samples: Vec<Sample>,
}

impl FlightLog {
    pub fn with_capacity(
        plant: &str,
        controller: &str,
        diagnostic_names: &[&str],
        control_period_s: f64,
        n: usize,
    ) -> Self {
        Self {
            plant: plant.into(),
            controller: controller.into(),
            diagnostic_names: diagnostic_names.iter().map(|s| s.to_string()).collect(),
            control_period_s,
            samples: Vec::with_capacity(n),
        }
    }

    pub fn push(&mut self, s: Sample) {
        self.samples.push(s);
    }

    /// Every n-th sample and the last one (for figures and files of long flights).
    pub fn decimated(&self, every: usize) -> FlightLog {
        let every = every.max(1);
        let last = self.samples.len().saturating_sub(1);
        let samples =
            self.samples.iter().enumerate().filter(|(k, _)| k % every == 0 || *k == last).map(|(_, s)| *s).collect();
        FlightLog { samples, control_period_s: self.control_period_s * every as f64, ..self.clone_header() }
    }

    /// Everything but the samples.
    pub fn clone_header(&self) -> FlightLog {
        FlightLog {
            plant: self.plant.clone(),
            controller: self.controller.clone(),
            diagnostic_names: self.diagnostic_names.clone(),
            control_period_s: self.control_period_s,
            samples: Vec::new(),
        }
    }

    pub fn has_rotors(&self) -> bool {
        self.samples.first().is_some_and(|s| s.rotor_speeds_radps.is_some())
    }
}
