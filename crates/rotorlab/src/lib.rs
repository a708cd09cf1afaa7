//! rotorlab: quadrotor simulation and robust flight control.
//!
//! One module per concept of the domain (see docs/ARCHITECTURE.md): `vehicle` (parameters),
//! `plant` (paper model, rigid body, rotors), `control` (one file per controller behind one
//! trait), `trajectory`, `disturbance`, `sim` (integrators, the sampled loop, logging), `metrics`,
//! `scenario` (the TOML format), `experiment` (campaigns).

pub mod control;
pub mod disturbance;
pub mod experiment;
pub mod metrics;
pub mod plant;
pub mod scenario;
pub mod sim;
pub mod trajectory;
pub mod vehicle;
