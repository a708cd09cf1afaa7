//! Every contender on every flight of a battery: one typed row per (contender, condition, flight),
//! with the tracking, effort, constraint and limit-cycle measures the verdicts are built from.

use super::spec::Battery;
use crate::contenders::Contender;
use crate::RunError;
use rotorlab::metrics::Metrics;
use rotorlab::sim::Outcome;
use rotorlab::vitals::{self, Vitals, VitalsConfig};
use rotorlab::{Logging, Scenario};

/// One contender on one flight of a battery.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightRow {
    /// The contender's label.
    pub contender: String,
    /// Index into the battery's conditions.
    pub condition: usize,
    /// The flight within its condition.
    pub flight: usize,
    /// How the flight ended.
    pub outcome: Outcome,
    /// The flight's metrics.
    pub metrics: Metrics,
    /// Tilt, rotor saturation and effort, limit cycle.
    pub vitals: Vitals,
}

impl FlightRow {
    /// True if the flight did not diverge.
    pub fn flew(&self) -> bool {
        !self.outcome.diverged()
    }

    /// RMSE of the 3-D position error after t_s, m (sqrt of the sum of the axes' mean squares).
    pub fn rmse_after_m(&self) -> f64 {
        self.metrics.tracking.position().iter().map(|a| a.after_settle.rmse.powi(2)).sum::<f64>().sqrt()
    }
}

/// The scenario of `contender` on a battery flight.
pub fn scenario(flight: &Scenario, contender: &Contender) -> Scenario {
    let mut sc = flight.clone();
    sc.controller = contender.config(sc.control_period_s);
    sc
}

/// How many flights `fly` flies.
pub fn flight_count(battery: &Battery, contenders: &[Contender]) -> usize {
    battery.flight_count() * contenders.len()
}

/// Flies every contender on every flight, calling `each` with the contender's label as each flight
/// lands (from any thread); rows in (contender, condition, flight) order. The flights are logged at
/// the full control rate for the rotor accelerations and the limit-cycle detector, each log
/// dropped as soon as it is read.
pub fn fly(
    battery: &Battery,
    contenders: &[Contender],
    each: impl Fn(&str) + Sync,
) -> Result<Vec<FlightRow>, RunError> {
    let index: Vec<(usize, usize, usize)> =
        contenders.iter().enumerate().flat_map(|(ci, _)| battery.flights().map(move |(c, k, _)| (ci, c, k))).collect();
    let scs: Vec<Scenario> = index
        .iter()
        .map(|&(ci, c, k)| {
            let mut sc = scenario(&battery.conditions[c].flights[k], &contenders[ci]);
            sc.output.log_every = 1;
            sc
        })
        .collect();
    crate::flights::fly_each(&scs, Logging::Scenario, |i, r| {
        let (ci, c, k) = index[i];
        let sc = &scs[i];
        let rotors = sc.plant.rotor_speed_range_radps();
        let v = vitals::assess(&r.flight.log, &VitalsConfig::new(sc.metrics.settle_time_s, rotors));
        each(&contenders[ci].label);
        Ok(FlightRow {
            contender: contenders[ci].label.clone(),
            condition: c,
            flight: k,
            outcome: r.flight.outcome,
            metrics: r.metrics,
            vitals: v,
        })
    })
}
