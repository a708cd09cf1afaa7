//! rotorlab: quadrotor simulation and robust flight control, the lean library.
//!
//! One module per concept of the domain (docs/ARCHITECTURE.md): `vehicle` (parameters), `state`
//! (what flows between plant and controller), `plant` (paper model, rigid body, rotors; takes
//! outside loads as data), `ode` (integrators), `control` (one file per controller behind one
//! trait), `trajectory`, `disturbance` (descriptions and the per-flight runtime), `sim` (the
//! sampled loop and its in-memory log), `metrics` (typed), `scenario` (the TOML format), `run`
//! (a scenario built and flown), `feasibility` (can the vehicle follow the reference, before
//! flight), `error` (the one shape of a user-input error). Campaigns, files
//! on disk and reports live in `rotorlab-experiment`.
#![warn(missing_docs)]

pub mod control;
pub mod disturbance;
pub mod error;
pub mod estimator;
pub mod feasibility;
pub mod lanes;
pub mod limit_cycle;
pub mod metrics;
pub mod ode;
pub mod plant;
pub mod run;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub(crate) mod spare;
pub mod state;
pub mod trajectory;
pub(crate) mod trig;
pub mod vehicle;
pub mod vitals;

pub use error::FieldError;
pub use run::{fly_all, fly_all_off, fly_many, fly_many_off, fly_scenario, fly_scenario_logging, Logging, RunResult};
pub use scenario::{Scenario, ScenarioError};
