//! Monte Carlo sweeps: distributions over any numeric scenario field, N flights on all cores,
//! seeded so that flight k is the same whatever the thread count, streamed to CSV in flight order
//! (an interrupted sweep keeps what finished; `resume` continues it), sharded for clusters and
//! merged back. `spec` parses, `path` sets fields, `sampling` draws flight k, `run` flies and
//! streams, `summary` aggregates, `merge` joins shards; `report` renders rows and summaries.

pub mod merge;
pub mod path;
pub mod run;
pub mod sampling;
pub mod spec;
pub mod summary;

pub use merge::merge;
pub use run::{fly_row, fly_rows, run_sweep, shard_range, SweepOptions};
pub use spec::{apply_set, Dist, SweepSpec, Vary, BASE};
pub use summary::{summarize, ControllerSummary};

use rotorlab::metrics::Metrics;
use rotorlab::sim::Outcome;

/// Columns after the sampled values, in sweep.csv.
/// A diverged flight's metrics cover a shorter time: sweep.csv leaves them blank (its outcome,
/// time and `reason` say what happened), so no sort of the file ranks it by them.
pub const METRIC_COLUMNS: [&str; 13] = [
    "outcome",
    "diverged_at_s",
    "iae_x",
    "iae_y",
    "iae_z",
    "iae_xyz",
    "worst_rmse_after_ts_m",
    "worst_max_after_ts_m",
    "settling_time_s",
    "energy_total",
    "tv_per_s_total",
    "rotor_energy_j",
    "reason",
];

/// The metrics summarised per controller (indices into METRIC_COLUMNS).
pub const SUMMARISED: [usize; 8] = [5, 2, 3, 4, 6, 7, 9, 10];

/// The numbers sweep.csv keeps of a flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlownNumbers {
    /// How the flight ended.
    pub outcome: Outcome,
    /// IAE of x, y, z over the whole flight, m s.
    pub iae: [f64; 3],
    /// IAE of x + y + z over the whole flight, m s.
    pub iae_xyz: f64,
    /// Largest RMSE over x, y, z after t_s, m.
    pub worst_rmse_after_ts_m: f64,
    /// Largest |error| over x, y, z after t_s, m.
    pub worst_max_after_ts_m: f64,
    /// Settling time, s; None if the error never stays in its band.
    pub settling_time_s: Option<f64>,
    /// Control energy summed over the four inputs (as [`Metrics::energy_total`]).
    pub energy_total: f64,
    /// Total variation per second summed over the four inputs.
    pub tv_per_s_total: f64,
    /// Mechanical rotor energy, J (rigid body only).
    pub rotor_energy_j: Option<f64>,
}

impl FlownNumbers {
    /// The numbers of a flight with this outcome and these metrics.
    pub fn new(outcome: Outcome, m: &Metrics) -> Self {
        let [x, y, z] = m.tracking.position().map(|c| c.whole.iae);
        Self {
            outcome,
            iae: [x, y, z],
            iae_xyz: x + y + z,
            worst_rmse_after_ts_m: m.worst_rmse_after_settle_m(),
            worst_max_after_ts_m: m.worst_max_after_settle_m(),
            settling_time_s: m.settling_time_s,
            energy_total: m.energy_total(),
            tv_per_s_total: m.tv_per_s_total(),
            rotor_energy_j: m.rotor_energy_j,
        }
    }

    /// The values of METRIC_COLUMNS[2..] (NaN where absent).
    pub fn values(&self) -> [f64; 10] {
        [
            self.iae[0],
            self.iae[1],
            self.iae[2],
            self.iae_xyz,
            self.worst_rmse_after_ts_m,
            self.worst_max_after_ts_m,
            self.settling_time_s.unwrap_or(f64::NAN),
            self.energy_total,
            self.tv_per_s_total,
            self.rotor_energy_j.unwrap_or(f64::NAN),
        ]
    }
}

/// What came of one (flight, controller).
#[derive(Debug, Clone, PartialEq)]
pub enum FlightResult {
    /// The sampled values make a scenario that validation refuses (why).
    Invalid(String),
    /// The flight was flown (it may have diverged: see its outcome).
    Flown(FlownNumbers),
}

/// One row of sweep.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightRow {
    /// Flight index in the sweep, 0-based (it seeds the flight's samples).
    pub flight: usize,
    /// The controller's label.
    pub controller: String,
    /// The sampled value of each `vary` entry, in spec order.
    pub sampled: Vec<f64>,
    /// What came of it.
    pub result: FlightResult,
}
