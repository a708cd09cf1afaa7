//! The paper's design model, spec section 1 (eqs 3-8 corrected, 27, 31, 38, 61).

use super::{Command, Loads, Plant, StageLoads, VehicleState, DEFAULT_DRAG_COEFFS_NSPM};
use crate::ode::{Solver, SolverConfig, SolverFailure, SolverStats};
use crate::plant::rotor::{Mixer, RotorParams};
use crate::trig::SinCosFollow;
use crate::vehicle::{BCoeffs, VehicleParams};

/// State layout: (x, y, z, phi, theta, psi, x', y', z', phi', theta', psi').
pub const N: usize = 12;

/// The design model with the additive channel disturbance delta(t) on z, phi, theta, psi.
///
/// The unmodelled factors reach it as equivalents (it has neither rotors nor drag of its own): a
/// payload scales its mass and inertias; a rotor loss scales the rotor forces of the default
/// plus-configuration mixer and maps them back to (u_s, tau); wind adds the drag force D w / m
/// with the default airframe's drag coefficients `wind_drag_nspm` (only the wind's part, so that
/// calm air leaves the paper's model as printed).
#[derive(Debug, Clone)]
pub struct PaperModel {
    pub params: VehicleParams,
    /// Equivalent drag of the wind force, N s/m (world axes).
    pub wind_drag_nspm: [f64; 3],
    x: [f64; N],
    solver: Solver,
    mixer: Mixer,
    /// The libm bases of sin and cos of phi and theta (`trig::SinCosFollow`).
    trig: [SinCosFollow; 2],
}

impl PaperModel {
    pub fn new(params: VehicleParams, initial: VehicleState, solver: SolverConfig) -> Self {
        let mut x = [0.0; N];
        x[0..3].copy_from_slice(&initial.position_m);
        x[3..6].copy_from_slice(&initial.euler_rad);
        x[6..9].copy_from_slice(&initial.velocity_mps);
        x[9..12].copy_from_slice(&initial.euler_rate_radps);
        let mixer =
            Mixer { min_force_n: f64::NEG_INFINITY, max_force_n: f64::INFINITY, ..Mixer::new(&RotorParams::default()) };
        Self {
            params,
            wind_drag_nspm: DEFAULT_DRAG_COEFFS_NSPM,
            x,
            solver: Solver::new(solver),
            mixer,
            trig: [SinCosFollow::default(); 2],
        }
    }

    /// The time derivative of the state for a held command; `delta` = (z, phi, theta, psi) channels.
    #[inline]
    pub fn derivative(p: &VehicleParams, x: &[f64; N], cmd: &Command, delta: [f64; 4], dx: &mut [f64; N]) {
        let trig = [x[3].sin_cos(), x[4].sin_cos()];
        Self::derivative_with(p, &p.b_coeffs(), cmd.thrust_n / p.mass_kg, x, trig, cmd, delta, dx)
    }

    /// `derivative` with the B coefficients of `p` and the thrust acceleration `a` = u_s / m,
    /// m/s^2, computed once by the caller (per interval, not per stage: the division sat on
    /// every stage's chain) and the sines and cosines of phi and theta, `trig`, given.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn derivative_with(
        p: &VehicleParams,
        b: &BCoeffs,
        a: f64,
        x: &[f64; N],
        trig: [(f64, f64); 2],
        cmd: &Command,
        delta: [f64; 4],
        dx: &mut [f64; N],
    ) {
        let [(s_phi, c_phi), (s_theta, c_theta)] = trig;
        let (dphi, dtheta, dpsi) = (x[9], x[10], x[11]);
        dx[..6].copy_from_slice(&x[6..]);
        dx[6] = -a * s_theta; // x''
        dx[7] = a * c_theta * s_phi; // y''
        dx[8] = a * c_theta * c_phi - p.gravity_mps2 + delta[0]; // z'', eq (27)
        dx[9] = dtheta * dpsi * b.b5 + b.b6 * cmd.tau_phi_n + delta[1]; // phi'', eq (61)
        dx[10] = dphi * dpsi * b.b3 + b.b4 * cmd.tau_theta_n + delta[2]; // theta'', eq (38) corrected
        dx[11] = dphi * dtheta * b.b1 + b.b2 * cmd.tau_psi_nm + delta[3]; // psi'', eq (31)
    }
}

impl Plant for PaperModel {
    fn name(&self) -> &'static str {
        "paper"
    }

    fn state(&self) -> VehicleState {
        let x = &self.x;
        VehicleState {
            position_m: [x[0], x[1], x[2]],
            euler_rad: [x[3], x[4], x[5]],
            velocity_mps: [x[6], x[7], x[8]],
            euler_rate_radps: [x[9], x[10], x[11]],
        }
    }

    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, loads: &dyn Loads) -> Result<(), SolverFailure> {
        let p = loads.payload().apply_to(&self.params);
        let eta = loads.rotor_effectiveness();
        let cmd = if eta == [1.0; 4] {
            *cmd
        } else {
            let f = self.mixer.command_to_forces(cmd);
            self.mixer.forces_to_command(&std::array::from_fn(|i| f[i] * eta[i]))
        };
        let d = self.wind_drag_nspm;
        let b = p.b_coeffs();
        let a = cmd.thrust_n / p.mass_kg;
        let mut at = StageLoads::new(loads);
        // The stages stay within milliradians of the interval's start, and it within 1/16 rad of
        // a base libm was asked for at some earlier interval: their trigonometry comes from it
        // (rounding-level, crate::trig).
        let (phi0, theta0) = (self.trig[0].base_near(self.x[3]), self.trig[1].base_near(self.x[4]));
        let mut f = |t: f64, x: &[f64; N], dx: &mut [f64; N]| {
            let (accel, w) = at.at(t);
            let trig = [phi0.at(x[3]), theta0.at(x[4])];
            PaperModel::derivative_with(&p, &b, a, x, trig, &cmd, accel, dx);
            if at.has_wind() {
                for i in 0..3 {
                    dx[6 + i] += d[i] * w[i] / p.mass_kg;
                }
            }
        };
        self.solver.advance(&mut f, &mut |_| {}, t0, t1, &mut self.x)
    }

    fn solver_stats(&self) -> SolverStats {
        self.solver.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fly(plant: &mut PaperModel, cmd: Command, seconds: f64, dt: f64) {
        let n = (seconds / dt).round() as usize;
        for k in 0..n {
            plant.advance(k as f64 * dt, (k + 1) as f64 * dt, &cmd, &()).unwrap();
        }
    }

    #[test]
    fn hover_stays_put() {
        let p = VehicleParams::default();
        let mut m = PaperModel::new(p, VehicleState::at_rest([0.3, -0.2, 1.0]), SolverConfig::default());
        fly(&mut m, Command::hover(p.weight_n()), 10.0, 1e-3);
        let s = m.state();
        for (a, b) in s.position_m.iter().zip([0.3, -0.2, 1.0]) {
            assert!((a - b).abs() < 1e-9, "{s:?}");
        }
    }

    #[test]
    fn free_fall_and_climb_match_closed_forms() {
        let p = VehicleParams::default();
        for thrust in [0.0, 1.3 * p.weight_n()] {
            let mut m = PaperModel::new(p, VehicleState::at_rest([0.0; 3]), SolverConfig::default());
            let cmd = Command { thrust_n: thrust, ..Command::default() };
            fly(&mut m, cmd, 3.0, 1e-2);
            let a = thrust / p.mass_kg - p.gravity_mps2;
            let z = 0.5 * a * 9.0;
            let s = m.state();
            assert!((s.position_m[2] - z).abs() < 1e-9, "{} vs {z}", s.position_m[2]);
            assert!((s.velocity_mps[2] - 3.0 * a).abs() < 1e-9);
        }
    }
}
