//! What flows between plant, controller and log: the vehicle's state as sensors report it and the
//! four inputs of the paper. Plain data, SI units, the paper's convention (docs/conventions.md).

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
    pub fn is_finite(&self) -> bool {
        self.as_array().iter().all(|v| v.is_finite())
    }
}

/// An angle wrapped into [-pi, pi).
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * ((a + std::f64::consts::PI) / tau).floor()
}
