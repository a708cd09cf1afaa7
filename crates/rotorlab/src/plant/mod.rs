//! Plants: the paper's design model and a rigid body with rotors, behind one trait.
//!
//! Both report the state in the paper's convention (docs/conventions.md): world z up, Euler angles
//! (phi, theta, psi) such that at psi = 0 the thrust direction is
//! (-sin theta, cos theta sin phi, cos theta cos phi). A plant never knows which controller flies it.

pub mod paper;
pub mod rigid_body;
pub mod rotor;

pub use paper::PaperModel;
pub use rigid_body::{RigidBody, RigidBodyParams};
pub use rotor::{Mixer, RotorParams};

use crate::disturbance::Environment;
use crate::sim::integrator::SolverFailure;
use serde::Serialize;

/// The vehicle's state as sensors report it, in the paper's convention. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct VehicleState {
    /// World position (x, y, z), m; z up.
    pub position_m: [f64; 3],
    /// World velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Euler angles (phi, theta, psi), rad, paper convention.
    pub euler_rad: [f64; 3],
    /// Euler-angle rates (phi', theta', psi'), rad/s.
    pub euler_rate_radps: [f64; 3],
}

impl VehicleState {
    /// At rest at `position_m`, level.
    pub fn at_rest(position_m: [f64; 3]) -> Self {
        Self { position_m, ..Self::default() }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.position_m
            .iter()
            .chain(&self.velocity_mps)
            .chain(&self.euler_rad)
            .chain(&self.euler_rate_radps)
            .all(|v| v.is_finite())
    }
}

/// The four inputs of the paper: total thrust u_s, N; tau_phi and tau_theta, N (the body torque is
/// l tau, eqs 7-8: they are rotor-force differences); tau_psi, N m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Command {
    pub thrust_n: f64,
    pub tau_phi_n: f64,
    pub tau_theta_n: f64,
    pub tau_psi_nm: f64,
}

impl Command {
    pub fn hover(weight_n: f64) -> Self {
        Self { thrust_n: weight_n, ..Self::default() }
    }
    pub fn as_array(&self) -> [f64; 4] {
        [self.thrust_n, self.tau_phi_n, self.tau_theta_n, self.tau_psi_nm]
    }
    pub fn from_array(a: [f64; 4]) -> Self {
        Self { thrust_n: a[0], tau_phi_n: a[1], tau_theta_n: a[2], tau_psi_nm: a[3] }
    }
}

/// A simulated vehicle. `advance` integrates with the command held (zero-order hold).
pub trait Plant: Send {
    /// Short name for logs ("paper", "rigid_body").
    fn name(&self) -> &'static str;
    /// The true state, paper convention.
    fn state(&self) -> VehicleState;
    /// Integrates from t0 to t1 with `cmd` held and the environment (disturbances, payload, rotor
    /// losses, wind) acting.
    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, env: &Environment) -> Result<(), SolverFailure>;
    /// Rotor speeds, rad/s, where the plant has rotors.
    fn rotor_speeds_radps(&self) -> Option<[f64; 4]> {
        None
    }
    /// The wrench the actuators deliver now (after motor lag and saturation), paper inputs.
    fn delivered(&self) -> Option<Command> {
        None
    }
    /// Integrator counters.
    fn solver_stats(&self) -> crate::sim::integrator::SolverStats;
}
