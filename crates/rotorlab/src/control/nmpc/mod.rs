//! Nonlinear model predictive control (NMPC) on the thrust-and-body-rate model of agile-flight
//! MPC: Sun, Foehn, Wu, Falanga and Scaramuzza, "A Comparative Study of Nonlinear MPC and
//! Differential-Flatness-Based Control for Quadrotor Agile Flight", IEEE T-RO 2022 (their
//! sec. III-B, "NMPC with body rates"), and the MPC of Foehn et al., "Agilicious: Open-source
//! and open-hardware agile quadrotor for vision-based flight", Science Robotics 2022.
//!
//! Model, state x = (p, v, q) (10; q the unit quaternion body -> world, body FLU, world z up),
//! input u = (T, omega) (4; collective thrust, N, and body rates, rad/s):
//!
//! ```text
//! p' = v,   v' = (T / m) R(q) e3 - g e3,   q' = 1/2 q (x) (0, omega)       (Sun et al., eq. 2)
//! ```
//!
//! with the nominal mass m and gravity g of the vehicle the controller is built on. The rates
//! are the input (not the torque): the attitude dynamics are left to an inner body-rate loop at
//! the control rate, torque = J k_rate (omega_cmd - omega) + omega x J omega, as in Sun et al.
//! and Agilicious, so the horizon's 50 ms knots need not resolve the fast rate dynamics.
//!
//! Discretisation: `knots` intervals of dt = horizon_s / knots (defaults 1 s, 20: 50 ms), the
//! input held over each (zero-order hold), one classical RK4 step per interval, q renormalised
//! after each step. One RK4 step and not substeps: the attitude's kinematics under a held rate
//! are linear with eigenvalues +-i omega / 2, so a step's error is about (omega dt / 2)^5 / 5!:
//! at the rate bound (10 rad/s, 50 ms) 8e-6 of the quaternion (1.6e-5 rad measured, test
//! `rk4_error_at_the_rate_bound`), on the helix (body rates about 0.013 rad/s) nothing
//! measurable; the translation under a held thrust is smooth in the attitude and gets the same
//! order. Explicit Euler would need thousands of substeps for that at the rate bound. The same discrete model is what the CasADi cross-check solves
//! (tools/crosscheck/nmpc_casadi.py).
//!
//! Cost, over the knots k = 1..N of the predicted states and k = 0..N-1 of the inputs:
//!
//! ```text
//! J = sum_k [ (p_k - p_r)' Q_p (p_k - p_r) + (v_k - v_r)' Q_v (v_k - v_r) + e_k' Q_q e_k ] w_k
//!   + sum_k (u_k - u_r,k)' R (u_k - u_r,k),          w_k = 1, w_N = terminal_factor,
//! e_k = vec(q_r,k^* (x) q_k)                          (the quaternion error's vector part)
//! ```
//!
//! e is sin(angle / 2) times the error's axis in the reference body frame: per-axis weights
//! (roll, pitch, yaw), smooth, and the same for q and -q (its squares are). The reference
//! attitude q_r is the flatness one (Mellinger and Kumar, ICRA 2011): body z along a_r + g e3,
//! body x towards the reference heading (`geometry::attitude_from_thrust_sc`); the reference
//! input u_r is that attitude's thrust m |a_r + g e3| and body rates from the jerk and heading
//! rate (`geometry::flatness_rates`), clamped to the input box.
//!
//! The reference over the horizon: the controller sees the reference at t only, so it is
//! extrapolated by its Taylor polynomials, position to 4th order (pos, vel, acc, jerk, snap) and
//! heading to 2nd (yaw, rate, acceleration). Its error is the polynomial's remainder: on the
//! paper's helix (R = 1 m, w = 0.5 rad/s) at most R (w tau)^5 / 5! = 2.6e-4 m of position at
//! the horizon's end (tau = 1 s), 1.3e-3 m/s of velocity and 5.2e-3 m/s^2 of acceleration;
//! the first knots, which the applied input depends on most, far less (8e-8 m at 0.2 s; test
//! `the_taylor_reference_on_the_helix_within_its_remainder`). A
//! trajectory with a corner inside the horizon (a minimum-snap waypoint, a step) is not seen
//! until it is reached.
//!
//! Solver: PANOC (Stella, Themelis, Sopasakis and Patrinos, CDC 2017) of the `optimization_engine`
//! crate (Sopasakis, Fresk and Patrinos, "OpEn", IFAC 2020) on the single-shooting problem (the
//! inputs are the 4N unknowns, the states the rollout), with the inputs' box
//! (`constraints::Rectangle`) as its constraint set. The gradient is analytic: the adjoint of
//! the discretised rollout (backpropagation through each RK4 step and the renormalisation),
//! checked against central differences in this file's tests. The PANOC cache, the rollout's and
//! the horizon's memory are allocated once, at construction (what remains is one buffer of 4N
//! floats at each solve's start, OpEn's Lipschitz estimate's workspace, out of reach: per solve,
//! not per step, `tests/no_alloc.rs`); each solve is warm-started from the previous solution shifted by the time
//! since it (one knot when the solve period is the knot spacing; linearly interpolated between
//! knots otherwise), and bounded by iterations only: no wall-clock limit, so a flight reruns bit
//! for bit. A solve that stops on its iteration budget is counted (`NmpcStats::unconverged`,
//! diagnostic `nmpc_unconverged`); one whose numbers fail (non-finite) is counted as well, and
//! its inputs fall back to the reference's.
//!
//! Rates: a solve every `solve_period_s` of the simulation time given to `update` (the first at
//! the first update; every update where the control period is longer), its first input held
//! until the next; the body-rate loop at every update.

// Indexed loops over the model's few coordinates read as the equations they are.
#![allow(clippy::needless_range_loop)]

mod rti;

use super::geometry::{attitude_from_thrust_sc, command_from_wrench, flatness_rates};
use super::optimizer::{OptimizerReport, SolveTimes, TimeQuantiles};
use super::Controller;
use crate::error::{non_negative, non_negative_each, positive, positive_each, FieldError, Within};
use crate::state::{Command, VehicleState};
use crate::trajectory::Reference;
use crate::vehicle::VehicleParams;
use nalgebra::{UnitQuaternion, Vector3};
use optimization_engine::constraints::Rectangle;
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// States of the prediction model: p (3), v (3), q (4: w, x, y, z).
pub const NX: usize = 10;
/// Inputs of the prediction model: T, omega_x, omega_y, omega_z.
pub const NU: usize = 4;

/// How each solve is made (`controller.solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NmpcSolver {
    /// PANOC (OpEn), iterated to `tolerance` within `max_iterations` (module doc).
    #[default]
    Panoc,
    /// One Gauss-Newton QP per solve, solved by clarabel within `max_iterations` interior-point
    /// iterations (`rti.rs`): the real-time iteration.
    Rti,
}

/// `[controller] kind = "nmpc"`.
///
/// Defaults: horizon 1 s in 20 knots (Sun et al.'s 1 s / 20 at 50 ms, enough to see a second of
/// the helix, short enough for 80 unknowns). Weights, as 1 / (acceptable deviation)^2 in the
/// spirit of Bryson's rule, per knot: position 200 (x, y) and 500 (z) 1/m^2 (about 7 and 4.5 cm
/// per knot over 20 knots), velocity 1 s^2/m^2 (a damping term: 1 m/s), attitude 1 (a 2 rad
/// error-vector, about 1 rad: the tilt is the position loop's means, so it is weighted lightly,
/// as Sun et al.'s 5e-1..5), heading 2; inputs 0.1 1/N^2 of thrust (3 N) and 0.5 s^2/rad^2 of
/// rate (1.4 rad/s), the inputs' deviation from the flatness reference's (which track the
/// reference exactly in the model); terminal factor 5 (the last knot stands for the rest of
/// the trajectory). Measured on the rigid-body helix: `tests/nmpc.rs` (printed). Thrust range
/// 0.05 to 4 m g as the other baselines; rate bounds 10, 10, 5 rad/s (roll, pitch, yaw: an agile
/// but not acrobatic envelope, yaw slower as its torque is the rotors' drag); the rate loop at
/// 40, 40, 20 1/s (the other baselines' rate gain, below the 50 rad/s of the rigid body's 20 ms
/// motor lag). Solver: tolerance 1e-4 on PANOC's fixed-point residual (in the inputs' units, N
/// and rad/s), at most 100 iterations (measured on the rigid-body helix: 1e-5 takes the median
/// solve from 10 to 23 iterations for 3.7 -> 3.1 mm of RMSE), L-BFGS memory 20 (measured there:
/// 10 leaves the first 6 solves, from 1 m off the path, on the budget, 20 only the first, at the
/// same RMSE; a deeper memory costs 2 x 80 products per pair, little beside a rollout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NmpcConfig {
    /// Name in tables (default "nmpc").
    pub name: Option<String>,
    /// Prediction horizon, s.
    pub horizon_s: f64,
    /// Intervals of the horizon (the knots after the current state).
    pub knots: usize,
    /// Time between solves, s (of the simulation's time; each update where the control period
    /// is longer).
    pub solve_period_s: f64,
    /// Position weight (x, y, z), 1/m^2.
    pub weight_position: [f64; 3],
    /// Velocity weight (x, y, z), s^2/m^2.
    pub weight_velocity: [f64; 3],
    /// Attitude weight on the quaternion error's vector part (roll, pitch, yaw axes of the
    /// reference body frame), dimensionless.
    pub weight_attitude: [f64; 3],
    /// Weight on the thrust's deviation from the reference thrust, 1/N^2.
    pub weight_thrust: f64,
    /// Weight on the body rates' deviation from the reference rates, s^2/rad^2.
    pub weight_rate: [f64; 3],
    /// Factor on the last knot's state weights (the terminal weight).
    pub terminal_factor: f64,
    /// Smallest thrust, multiples of the nominal weight m g.
    pub min_thrust_weights: f64,
    /// Largest thrust, multiples of the nominal weight m g.
    pub max_thrust_weights: f64,
    /// Largest body rate magnitude per axis (x, y, z), rad/s.
    pub max_rate_radps: [f64; 3],
    /// Body-rate loop gain (x, y, z), 1/s.
    pub k_rate: [f64; 3],
    /// PANOC's tolerance on its fixed-point residual, in the inputs' units (N, rad/s).
    pub tolerance: f64,
    /// PANOC's iteration budget per solve.
    pub max_iterations: usize,
    /// L-BFGS memory of PANOC.
    pub lbfgs_memory: usize,
    /// The solver: PANOC (default) or a Gauss-Newton real-time iteration on clarabel (`rti`).
    pub solver: NmpcSolver,
    /// The controller's own model of the vehicle; absent: the plant's `[vehicle]`.
    pub nominal: Option<VehicleParams>,
}

impl Default for NmpcConfig {
    fn default() -> Self {
        Self {
            name: None,
            horizon_s: 1.0,
            knots: 20,
            solve_period_s: 0.02,
            weight_position: [200.0, 200.0, 500.0],
            weight_velocity: [1.0; 3],
            weight_attitude: [1.0, 1.0, 2.0],
            weight_thrust: 0.1,
            weight_rate: [0.5; 3],
            terminal_factor: 5.0,
            min_thrust_weights: 0.05,
            max_thrust_weights: 4.0,
            max_rate_radps: [10.0, 10.0, 5.0],
            k_rate: [40.0, 40.0, 20.0],
            tolerance: 1e-4,
            max_iterations: 100,
            lbfgs_memory: 20,
            solver: NmpcSolver::Panoc,
            nominal: None,
        }
    }
}

impl NmpcConfig {
    /// The name in tables: `name`, else "nmpc".
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| "nmpc".into())
    }

    /// Keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let Some(n) = &self.nominal {
            n.validate().within("nominal")?;
        }
        positive("horizon_s", self.horizon_s)?;
        if self.horizon_s > 10.0 {
            return Err(FieldError::new("horizon_s", format!("{} s: at most 10 s (the reference is extrapolated from t by its Taylor polynomial, useless that far)", self.horizon_s)));
        }
        if !(1..=200).contains(&self.knots) {
            return Err(FieldError::new("knots", format!("{}: between 1 and 200", self.knots)));
        }
        positive("solve_period_s", self.solve_period_s)?;
        non_negative_each("weight_position", &self.weight_position)?;
        non_negative_each("weight_velocity", &self.weight_velocity)?;
        non_negative_each("weight_attitude", &self.weight_attitude)?;
        non_negative("weight_thrust", self.weight_thrust)?;
        non_negative_each("weight_rate", &self.weight_rate)?;
        non_negative("terminal_factor", self.terminal_factor)?;
        positive("min_thrust_weights", self.min_thrust_weights)?;
        if !(self.max_thrust_weights.is_finite() && self.max_thrust_weights > self.min_thrust_weights) {
            return Err(FieldError::new(
                "max_thrust_weights",
                format!("{} must exceed min_thrust_weights ({})", self.max_thrust_weights, self.min_thrust_weights),
            ));
        }
        positive_each("max_rate_radps", &self.max_rate_radps)?;
        positive_each("k_rate", &self.k_rate)?;
        positive("tolerance", self.tolerance)?;
        if !(1..=100_000).contains(&self.max_iterations) {
            return Err(FieldError::new("max_iterations", format!("{}: between 1 and 100000", self.max_iterations)));
        }
        if !(1..=100).contains(&self.lbfgs_memory) {
            return Err(FieldError::new("lbfgs_memory", format!("{}: between 1 and 100", self.lbfgs_memory)));
        }
        Ok(())
    }

    /// The controller on `nominal`. Keys relative to `[controller]`.
    pub fn build(&self, nominal: VehicleParams) -> Result<Nmpc, FieldError> {
        self.validate()?;
        let n = self.knots;
        let ocp = Ocp::new(self, &nominal);
        let (mut lower, mut upper) = (Vec::with_capacity(NU * n), Vec::with_capacity(NU * n));
        for _ in 0..n {
            lower.extend_from_slice(&ocp.u_min);
            upper.extend_from_slice(&ocp.u_max);
        }
        Ok(Nmpc {
            cache: PANOCCache::new(NU * n, self.tolerance, self.lbfgs_memory),
            cfg: self.clone(),
            label: self.label(),
            nominal,
            scratch: RefCell::new(Scratch::new(n)),
            refs: HorizonReference::new(n),
            ocp,
            lower,
            upper,
            u: vec![0.0; NU * n],
            shifted: vec![0.0; NU * n],
            last_solve_t: None,
            held: [nominal.weight_n(), 0.0, 0.0, 0.0],
            last: LastSolve::default(),
            stats: NmpcStats { iteration_counts: vec![0; self.max_iterations + 1], ..NmpcStats::default() },
            times: SolveTimes::default(),
            rti: (self.solver == NmpcSolver::Rti).then(|| rti::RtiWork::new(n)),
        })
    }
}

/// The discretised optimal-control problem: model constants, weights and bounds.
#[derive(Debug, Clone)]
struct Ocp {
    n: usize,
    dt: f64,
    mass: f64,
    gravity: f64,
    q_p: [f64; 3],
    q_v: [f64; 3],
    q_q: [f64; 3],
    r_u: [f64; 4],
    terminal: f64,
    u_min: [f64; 4],
    u_max: [f64; 4],
}

impl Ocp {
    fn new(c: &NmpcConfig, v: &VehicleParams) -> Self {
        let w = v.weight_n();
        let r = c.max_rate_radps;
        Ocp {
            n: c.knots,
            dt: c.horizon_s / c.knots as f64,
            mass: v.mass_kg,
            gravity: v.gravity_mps2,
            q_p: c.weight_position,
            q_v: c.weight_velocity,
            q_q: c.weight_attitude,
            r_u: [c.weight_thrust, c.weight_rate[0], c.weight_rate[1], c.weight_rate[2]],
            terminal: c.terminal_factor,
            u_min: [c.min_thrust_weights * w, -r[0], -r[1], -r[2]],
            u_max: [c.max_thrust_weights * w, r[0], r[1], r[2]],
        }
    }

    /// The model's x' = f(x, u) (module doc).
    #[inline]
    fn f(&self, x: &[f64; NX], u: &[f64]) -> [f64; NX] {
        let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
        let (t, wx, wy, wz) = (u[0], u[1], u[2], u[3]);
        let a = t / self.mass;
        // R(q) e3, the body z axis in the world.
        let bz = [2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)];
        [
            x[3],
            x[4],
            x[5],
            a * bz[0],
            a * bz[1],
            a * bz[2] - self.gravity,
            0.5 * (-qx * wx - qy * wy - qz * wz),
            0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx),
            0.5 * (qw * wz + qx * wy - qy * wx),
        ]
    }

    /// The vector-Jacobian product of `f` at (x, u): lam' df/dx into `xbar` (overwritten), lam'
    /// df/du added to `ubar`.
    #[inline]
    fn f_vjp(&self, x: &[f64; NX], u: &[f64], lam: &[f64; NX], xbar: &mut [f64; NX], ubar: &mut [f64; NU]) {
        let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
        let (t, wx, wy, wz) = (u[0], u[1], u[2], u[3]);
        let (lv, lq) = ([lam[3], lam[4], lam[5]], [lam[6], lam[7], lam[8], lam[9]]);
        let a = t / self.mass;
        let bz = [2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)];
        // d(R e3)/dq_i, i = w, x, y, z.
        let dot = |d: [f64; 3]| lv[0] * d[0] + lv[1] * d[1] + lv[2] * d[2];
        let dbw = dot([2.0 * qy, -2.0 * qx, 0.0]);
        let dbx = dot([2.0 * qz, -2.0 * qw, -4.0 * qx]);
        let dby = dot([2.0 * qw, 2.0 * qz, -4.0 * qy]);
        let dbz = dot([2.0 * qx, 2.0 * qy, 0.0]);
        xbar[0] = 0.0;
        xbar[1] = 0.0;
        xbar[2] = 0.0;
        xbar[3] = lam[0];
        xbar[4] = lam[1];
        xbar[5] = lam[2];
        // q' = 1/2 M(omega) q: the transpose of M on lam_q.
        xbar[6] = a * dbw + 0.5 * (wx * lq[1] + wy * lq[2] + wz * lq[3]);
        xbar[7] = a * dbx + 0.5 * (-wx * lq[0] - wz * lq[2] + wy * lq[3]);
        xbar[8] = a * dby + 0.5 * (-wy * lq[0] + wz * lq[1] - wx * lq[3]);
        xbar[9] = a * dbz + 0.5 * (-wz * lq[0] - wy * lq[1] + wx * lq[2]);
        ubar[0] += dot(bz) / self.mass;
        // q' = 1/2 G(q) omega: the transpose of G on lam_q.
        ubar[1] += 0.5 * (-qx * lq[0] + qw * lq[1] + qz * lq[2] - qy * lq[3]);
        ubar[2] += 0.5 * (-qy * lq[0] - qz * lq[1] + qw * lq[2] + qx * lq[3]);
        ubar[3] += 0.5 * (-qz * lq[0] + qy * lq[1] - qx * lq[2] + qw * lq[3]);
    }

    /// One RK4 step of dt from `x` under `u`, the stage points kept in `stages` (for the adjoint);
    /// the result before renormalisation.
    #[inline]
    fn rk4(&self, x: &[f64; NX], u: &[f64], stages: &mut [[f64; NX]; 4]) -> [f64; NX] {
        let h = self.dt;
        let axpy = |x: &[f64; NX], s: f64, k: &[f64; NX]| -> [f64; NX] { std::array::from_fn(|i| x[i] + s * k[i]) };
        stages[0] = *x;
        let k1 = self.f(&stages[0], u);
        stages[1] = axpy(x, 0.5 * h, &k1);
        let k2 = self.f(&stages[1], u);
        stages[2] = axpy(x, 0.5 * h, &k2);
        let k3 = self.f(&stages[2], u);
        stages[3] = axpy(x, h, &k3);
        let k4 = self.f(&stages[3], u);
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
    }

    /// The adjoint of `rk4`: given ybar = dJ/dy, dJ/dx into `xbar` and dJ/du added to `ubar`.
    fn rk4_vjp(
        &self,
        stages: &[[f64; NX]; 4],
        u: &[f64],
        ybar: &[f64; NX],
        xbar: &mut [f64; NX],
        ubar: &mut [f64; NU],
    ) {
        let h = self.dt;
        let mut tmp = [0.0; NX];
        *xbar = *ybar;
        let mut kbar: [f64; NX] = std::array::from_fn(|i| h / 6.0 * ybar[i]); // k4's
                                                                              // k4 = f(x + h k3): its point's adjoint feeds x and k3.
        self.f_vjp(&stages[3], u, &kbar, &mut tmp, ubar);
        for i in 0..NX {
            xbar[i] += tmp[i];
            kbar[i] = h / 3.0 * ybar[i] + h * tmp[i]; // k3's
        }
        self.f_vjp(&stages[2], u, &kbar, &mut tmp, ubar);
        for i in 0..NX {
            xbar[i] += tmp[i];
            kbar[i] = h / 3.0 * ybar[i] + 0.5 * h * tmp[i]; // k2's
        }
        self.f_vjp(&stages[1], u, &kbar, &mut tmp, ubar);
        for i in 0..NX {
            xbar[i] += tmp[i];
            kbar[i] = h / 6.0 * ybar[i] + 0.5 * h * tmp[i]; // k1's
        }
        self.f_vjp(&stages[0], u, &kbar, &mut tmp, ubar);
        for i in 0..NX {
            xbar[i] += tmp[i];
        }
    }

    /// The state's stage cost at knot k (weight `w`), its gradient added to `g` if given.
    #[inline]
    fn state_cost(&self, x: &[f64; NX], r: &HorizonReference, k: usize, w: f64, g: Option<&mut [f64; NX]>) -> f64 {
        let (p, v, qr) = (&r.p[k], &r.v[k], &r.q[k]);
        let ep: [f64; 3] = std::array::from_fn(|i| x[i] - p[i]);
        let ev: [f64; 3] = std::array::from_fn(|i| x[3 + i] - v[i]);
        let rows = error_rows(qr);
        let q = [x[6], x[7], x[8], x[9]];
        let e: [f64; 3] = std::array::from_fn(|i| rows[i].iter().zip(&q).map(|(a, b)| a * b).sum());
        let mut c = 0.0;
        for i in 0..3 {
            c += self.q_p[i] * ep[i] * ep[i] + self.q_v[i] * ev[i] * ev[i] + self.q_q[i] * e[i] * e[i];
        }
        if let Some(g) = g {
            for i in 0..3 {
                g[i] += 2.0 * w * self.q_p[i] * ep[i];
                g[3 + i] += 2.0 * w * self.q_v[i] * ev[i];
                for j in 0..4 {
                    g[6 + j] += 2.0 * w * self.q_q[i] * e[i] * rows[i][j];
                }
            }
        }
        w * c
    }

    /// The knot's state weight: 1, the last `terminal`.
    fn knot_weight(&self, k: usize) -> f64 {
        if k == self.n {
            self.terminal
        } else {
            1.0
        }
    }

    /// The cost J(u) from `x0` (module doc), the rollout left in `s`; with `grad`, its gradient.
    fn cost(&self, x0: &[f64; NX], r: &HorizonReference, u: &[f64], s: &mut Scratch, grad: Option<&mut [f64]>) -> f64 {
        let n = self.n;
        s.x[0] = *x0;
        let mut j = 0.0;
        for k in 0..n {
            let uk = &u[NU * k..NU * k + NU];
            let y = self.rk4(&s.x[k], uk, &mut s.stages[k]);
            let norm = (y[6] * y[6] + y[7] * y[7] + y[8] * y[8] + y[9] * y[9]).sqrt();
            s.norms[k] = norm;
            let mut x = y;
            for c in &mut x[6..] {
                *c /= norm;
            }
            s.x[k + 1] = x;
            j += self.state_cost(&s.x[k + 1], r, k + 1, self.knot_weight(k + 1), None);
            for i in 0..NU {
                let d = uk[i] - r.u[k][i];
                j += self.r_u[i] * d * d;
            }
        }
        let Some(g) = grad else { return j };
        // Backward: lam = dJ/dx_{k+1}, through the renormalisation and the RK4 step to x_k.
        let mut lam = [0.0; NX];
        self.state_cost(&s.x[n], r, n, self.knot_weight(n), Some(&mut lam));
        let mut xbar = [0.0; NX];
        for k in (0..n).rev() {
            let uk = &u[NU * k..NU * k + NU];
            // x_q = y_q / |y_q|: ybar_q = (lam_q - x_q (x_q . lam_q)) / |y_q|.
            let xq = &s.x[k + 1][6..];
            let proj: f64 = (0..4).map(|i| xq[i] * lam[6 + i]).sum();
            let mut ybar = lam;
            for i in 0..4 {
                ybar[6 + i] = (lam[6 + i] - xq[i] * proj) / s.norms[k];
            }
            let mut ubar = [0.0; NU];
            self.rk4_vjp(&s.stages[k], uk, &ybar, &mut xbar, &mut ubar);
            for i in 0..NU {
                g[NU * k + i] = ubar[i] + 2.0 * self.r_u[i] * (uk[i] - r.u[k][i]);
            }
            lam = xbar;
            if k > 0 {
                self.state_cost(&s.x[k], r, k, self.knot_weight(k), Some(&mut lam));
            }
        }
        j
    }
}

/// The quaternion error e = vec(conj(q_r) (x) q) as a matrix on q: the vector-part rows of the
/// left-multiplication matrix of conj(q_r) (q_r as w, x, y, z).
fn error_rows(qr: &[f64; 4]) -> [[f64; 4]; 3] {
    let (aw, ax, ay, az) = (qr[0], -qr[1], -qr[2], -qr[3]);
    [[ax, aw, -az, ay], [ay, az, aw, -ax], [az, -ay, ax, aw]]
}

/// The rollout's memory, allocated once.
#[derive(Debug, Clone)]
struct Scratch {
    /// x_0..x_N.
    x: Vec<[f64; NX]>,
    /// Each step's four RK4 points.
    stages: Vec<[[f64; NX]; 4]>,
    /// |y_q| of each step before renormalisation.
    norms: Vec<f64>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Scratch { x: vec![[0.0; NX]; n + 1], stages: vec![[[0.0; NX]; 4]; n], norms: vec![1.0; n] }
    }
}

/// The reference over the horizon at the knots: positions, velocities and attitudes (w, x, y,
/// z) at k = 0..N, inputs (T, omega) at k = 0..N-1.
#[derive(Debug, Clone)]
struct HorizonReference {
    p: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    q: Vec<[f64; 4]>,
    u: Vec<[f64; 4]>,
}

impl HorizonReference {
    fn new(n: usize) -> Self {
        HorizonReference {
            p: vec![[0.0; 3]; n + 1],
            v: vec![[0.0; 3]; n + 1],
            q: vec![[1.0, 0.0, 0.0, 0.0]; n + 1],
            u: vec![[0.0; 4]; n],
        }
    }

    /// The Taylor extrapolation of `r` at the knots (module doc), and the flatness attitude and
    /// inputs along it.
    fn fill(&mut self, ocp: &Ocp, r: &Reference) {
        let [p0, v0, a0, j0, s0] = r.pos;
        let [y0, y1, y2, ..] = r.yaw;
        let e3 = Vector3::z();
        for k in 0..=ocp.n {
            let tau = k as f64 * ocp.dt;
            let (t2, t3, t4) = (tau * tau / 2.0, tau * tau * tau / 6.0, tau * tau * tau * tau / 24.0);
            let at = |i: usize| -> [f64; 4] {
                [
                    p0[i] + v0[i] * tau + a0[i] * t2 + j0[i] * t3 + s0[i] * t4,
                    v0[i] + a0[i] * tau + j0[i] * t2 + s0[i] * t3,
                    a0[i] + j0[i] * tau + s0[i] * t2,
                    j0[i] + s0[i] * tau,
                ]
            };
            let (x, y, z) = (at(0), at(1), at(2));
            self.p[k] = [x[0], y[0], z[0]];
            self.v[k] = [x[1], y[1], z[1]];
            let yaw = y0 + y1 * tau + y2 * t2;
            let yaw_rate = y1 + y2 * tau;
            let mut f = Vector3::new(x[2], y[2], z[2]) + e3 * ocp.gravity;
            if f.norm() < 1e-6 {
                f = e3; // free fall: no thrust direction; keep level.
            }
            let rd = attitude_from_thrust_sc(f, yaw.sin_cos());
            let q = UnitQuaternion::from_rotation_matrix(&rd);
            self.q[k] = [q.w, q.i, q.j, q.k];
            if k < ocp.n {
                let thrust = ocp.mass * f.norm();
                let w = flatness_rates(&rd, Vector3::new(x[3], y[3], z[3]), yaw_rate, ocp.mass, thrust);
                let u = [thrust, w.x, w.y, w.z];
                self.u[k] = std::array::from_fn(|i| u[i].clamp(ocp.u_min[i], ocp.u_max[i]));
            }
        }
    }
}

/// The last solve's outcome.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LastSolve {
    /// PANOC's iterations.
    pub iterations: usize,
    /// The cost at the solution.
    pub cost: f64,
    /// Whether it met the tolerance within the budget.
    pub converged: bool,
}

/// Counts of the solves so far (no wall-clock times: a flight is to rerun bit for bit).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NmpcStats {
    /// Solves so far.
    pub solves: u64,
    /// Solves that stopped on the iteration budget (`max_iterations`) or whose numbers failed.
    pub unconverged: u64,
    /// Of those, solves whose numbers failed (non-finite cost or gradient): the reference's
    /// inputs were applied instead.
    pub failed: u64,
    /// `iteration_counts[i]`: solves that took i iterations (i = 0..=max_iterations).
    pub iteration_counts: Vec<u64>,
}

impl NmpcStats {
    /// The median of the iterations per solve (the lower median), 0 before any solve.
    pub fn median_iterations(&self) -> usize {
        self.quantile_iterations(0.5)
    }

    /// The smallest i such that at least fraction `q` of the solves took at most i iterations.
    pub fn quantile_iterations(&self, q: f64) -> usize {
        let need = (q * self.solves as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (i, c) in self.iteration_counts.iter().enumerate() {
            seen += c;
            if seen >= need {
                return i;
            }
        }
        0
    }

    /// The most iterations any solve took, 0 before any solve.
    pub fn max_iterations(&self) -> usize {
        self.iteration_counts.iter().rposition(|&c| c > 0).unwrap_or(0)
    }

    /// The mean of the iterations per solve.
    pub fn mean_iterations(&self) -> f64 {
        let total: u64 = self.iteration_counts.iter().enumerate().map(|(i, c)| i as u64 * c).sum();
        total as f64 / self.solves.max(1) as f64
    }
}

/// The NMPC controller (module doc).
pub struct Nmpc {
    cfg: NmpcConfig,
    label: String,
    nominal: VehicleParams,
    ocp: Ocp,
    cache: PANOCCache,
    scratch: RefCell<Scratch>,
    refs: HorizonReference,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The last solution (u_0..u_{N-1}), the next solve's warm start after shifting.
    u: Vec<f64>,
    shifted: Vec<f64>,
    last_solve_t: Option<f64>,
    /// The first input of the last solution (T, omega), held between solves.
    held: [f64; 4],
    last: LastSolve,
    stats: NmpcStats,
    /// Wall-clock time of each solve (the machine's; never read by the law).
    times: SolveTimes,
    /// The RTI's memory, where `solver = "rti"`.
    rti: Option<rti::RtiWork>,
}

const DIAGNOSTICS: [&str; 8] = [
    "nmpc_iterations",
    "nmpc_unconverged",
    "nmpc_solves",
    "nmpc_cost",
    "nmpc_thrust_cmd_n",
    "nmpc_rate_cmd_x_radps",
    "nmpc_rate_cmd_y_radps",
    "nmpc_rate_cmd_z_radps",
];

/// The measured state as the model's x = (p, v, q (w, x, y, z)).
fn model_state(s: &VehicleState) -> [f64; NX] {
    let q = s.attitude();
    let (p, v) = (s.position_m, s.velocity_mps);
    [p[0], p[1], p[2], v[0], v[1], v[2], q.w, q.i, q.j, q.k]
}

impl Nmpc {
    /// The solve statistics so far.
    pub fn stats(&self) -> &NmpcStats {
        &self.stats
    }

    /// The last solve's outcome.
    pub fn last_solve(&self) -> LastSolve {
        self.last
    }

    /// The last solution, u_0..u_{N-1} as (T N, omega_x, omega_y, omega_z rad/s) per knot.
    pub fn solution(&self) -> &[f64] {
        &self.u
    }

    /// The reference's inputs over the horizon (the flatness thrust and rates of its Taylor
    /// extrapolation, clamped to the box) from `reference`, the same layout as `solution`.
    pub fn reference_inputs(&mut self, reference: &Reference) -> Vec<f64> {
        self.refs.fill(&self.ocp, reference);
        self.refs.u.iter().flatten().copied().collect()
    }

    /// One solve from `measured` along `reference`, cold-started from the reference's inputs
    /// (what the cross-check against an independent solver compares): the whole input sequence.
    /// Counts in `stats` as any solve.
    pub fn solve_from(&mut self, measured: &VehicleState, reference: &Reference) -> &[f64] {
        self.refs.fill(&self.ocp, reference);
        for (k, u) in self.refs.u.iter().enumerate() {
            self.u[NU * k..NU * k + NU].copy_from_slice(u);
        }
        self.solve(&model_state(measured));
        &self.u
    }

    /// The cost of the input sequence `u` (as `solution`) from `measured` along `reference`.
    pub fn cost_of(&mut self, measured: &VehicleState, reference: &Reference, u: &[f64]) -> f64 {
        self.refs.fill(&self.ocp, reference);
        self.ocp.cost(&model_state(measured), &self.refs, u, &mut self.scratch.borrow_mut(), None)
    }

    /// Shifts the last solution by `elapsed_s` along the horizon (linear interpolation between
    /// knots, the last knot repeated): the warm start.
    fn shift(&mut self, elapsed_s: f64) {
        let n = self.ocp.n;
        for k in 0..n {
            let j = k as f64 + elapsed_s / self.ocp.dt;
            let i = (j.floor() as usize).min(n - 1);
            let frac = if i + 1 < n { j - i as f64 } else { 0.0 };
            let i1 = (i + 1).min(n - 1);
            for c in 0..NU {
                self.shifted[NU * k + c] = (1.0 - frac) * self.u[NU * i + c] + frac * self.u[NU * i1 + c];
            }
        }
        std::mem::swap(&mut self.u, &mut self.shifted);
    }

    /// PANOC from the warm start in `self.u`, along `self.refs`, from `x0`.
    fn solve(&mut self, x0: &[f64; NX]) {
        let started = std::time::Instant::now();
        let outcome = if self.rti.is_some() { self.rti_step(x0) } else { self.panoc_step(x0) };
        self.times.record(started.elapsed().as_secs_f64());
        let max = self.cfg.max_iterations;
        let stats = &mut self.stats;
        stats.solves += 1;
        match outcome {
            Some(last) => {
                stats.iteration_counts[last.iterations.min(max)] += 1;
                if !last.converged {
                    stats.unconverged += 1;
                }
                self.last = last;
            }
            None => {
                // Non-finite numbers: fall back to the reference's inputs (and warm start).
                stats.iteration_counts[max] += 1;
                stats.unconverged += 1;
                stats.failed += 1;
                for (k, r) in self.refs.u.iter().enumerate() {
                    self.u[NU * k..NU * k + NU].copy_from_slice(r);
                }
                self.last = LastSolve { iterations: max, cost: f64::NAN, converged: false };
            }
        }
    }

    /// PANOC from the warm start in `self.u`; `None` where its numbers failed.
    fn panoc_step(&mut self, x0: &[f64; NX]) -> Option<LastSolve> {
        let Nmpc { ocp, cache, scratch, refs, lower, upper, u, cfg, .. } = self;
        let (ocp, refs, scratch) = (&*ocp, &*refs, &*scratch);
        let bounds = Rectangle::new(Some(lower), Some(upper));
        let cost = |u: &[f64], c: &mut f64| -> Result<(), SolverError> {
            *c = ocp.cost(x0, refs, u, &mut scratch.borrow_mut(), None);
            Ok(())
        };
        let grad = |u: &[f64], g: &mut [f64]| -> Result<(), SolverError> {
            ocp.cost(x0, refs, u, &mut scratch.borrow_mut(), Some(g));
            Ok(())
        };
        let problem = Problem::new(&bounds, grad, cost);
        // Iterations only: no `with_max_duration` (determinism, module doc).
        let mut panoc =
            PANOCOptimizer::new(problem, cache).with_tolerance(cfg.tolerance).with_max_iter(cfg.max_iterations);
        let status = panoc.solve(u).ok()?;
        Some(LastSolve {
            iterations: status.iterations(),
            cost: status.cost_value(),
            converged: status.exit_status() == ExitStatus::Converged,
        })
    }

    /// One real-time-iteration step from the warm start in `self.u`; `None` where its numbers
    /// failed (a QP clarabel did not solve is an unconverged step, its inputs kept).
    fn rti_step(&mut self, x0: &[f64; NX]) -> Option<LastSolve> {
        let work = self.rti.as_mut()?;
        let scratch = &mut self.scratch.borrow_mut();
        let st = rti::step(&self.ocp, x0, &self.refs, &mut self.u, scratch, work, self.cfg.max_iterations);
        st.cost.is_finite().then_some(LastSolve { iterations: st.iterations, cost: st.cost, converged: st.solved })
    }
}

impl Controller for Nmpc {
    fn label(&self) -> &str {
        &self.label
    }

    fn diagnostic_names(&self) -> &'static [&'static str] {
        &DIAGNOSTICS
    }

    fn diagnostics(&self, out: &mut [f64]) {
        let h = self.held;
        out[..8].copy_from_slice(&[
            self.last.iterations as f64,
            self.stats.unconverged as f64,
            self.stats.solves as f64,
            self.last.cost,
            h[0],
            h[1],
            h[2],
            h[3],
        ]);
    }

    fn optimizer_report(&self) -> Option<OptimizerReport> {
        let s = &self.stats;
        Some(OptimizerReport {
            solves: s.solves,
            unconverged: s.unconverged,
            failed: s.failed,
            iterations_median: s.median_iterations(),
            iterations_p99: s.quantile_iterations(0.99),
            iterations_max: s.max_iterations(),
            iterations_mean: s.mean_iterations(),
            solve_time: TimeQuantiles::from(&self.times),
        })
    }

    fn update(&mut self, t: f64, _dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
        // A solve where the solve period has passed on the simulation's time (a nanosecond's
        // slack for the sum of control periods); each update where the control period is longer.
        let due = match self.last_solve_t {
            None => true,
            Some(t0) => t - t0 >= self.cfg.solve_period_s - 1e-9,
        };
        if due {
            self.refs.fill(&self.ocp, r);
            match self.last_solve_t {
                Some(t0) => self.shift(t - t0),
                None => {
                    for (k, u) in self.refs.u.iter().enumerate() {
                        self.u[NU * k..NU * k + NU].copy_from_slice(u);
                    }
                }
            }
            self.solve(&model_state(s));
            self.last_solve_t = Some(t);
            self.held.copy_from_slice(&self.u[..NU]);
        }
        // The body-rate loop: torque = J k_rate (omega_cmd - omega) + omega x J omega.
        let p = &self.nominal;
        let omega = s.body_rates();
        let j = Vector3::new(p.ixx, p.iyy, p.izz);
        let w_cmd = Vector3::new(self.held[1], self.held[2], self.held[3]);
        let alpha = Vector3::from(self.cfg.k_rate).component_mul(&(w_cmd - omega));
        let torque = j.component_mul(&alpha) + omega.cross(&j.component_mul(&omega));
        command_from_wrench(self.held[0], torque, p.arm_m)
    }
}

impl super::ControllerSpec for NmpcConfig {
    fn label(&self) -> String {
        NmpcConfig::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        NmpcConfig::validate(self)
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn super::Controller>, FieldError> {
        Ok(Box::new(NmpcConfig::build(self, nominal)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::VehicleState;

    /// A state and reference away from hover, and inputs inside the box but away from the
    /// reference, where every term of the cost is active.
    fn case() -> (Nmpc, [f64; NX], Vec<f64>) {
        let mut c = NmpcConfig::default().build(VehicleParams::default()).unwrap();
        let s = VehicleState {
            position_m: [0.3, -0.2, 1.1],
            velocity_mps: [0.5, 0.1, -0.2],
            euler_rad: [0.2, -0.15, 0.7],
            euler_rate_radps: [0.3, -0.2, 0.1],
        };
        let r = Reference {
            pos: [[1.0, 0.0, 1.0], [0.0, 0.5, 0.2], [-0.25, 0.0, 0.0], [0.0, -0.125, 0.0], [0.0625, 0.0, 0.0]],
            yaw: [0.3, 0.2, -0.1, 0.0, 0.0],
        };
        c.refs.fill(&c.ocp, &r);
        let n = c.ocp.n;
        let u: Vec<f64> = (0..NU * n)
            .map(|i| {
                let k = (i / NU) as f64;
                match i % NU {
                    0 => 7.0 + 0.3 * (0.7 * k).sin(),
                    1 => 0.4 * (0.3 * k).cos(),
                    2 => -0.3 + 0.05 * k,
                    _ => 0.2 * (0.5 * k).sin(),
                }
            })
            .collect();
        (c, model_state(&s), u)
    }

    /// The adjoint gradient against central differences, step 1e-6 (truncation O(h^2 f''') and
    /// rounding O(eps J / h) both about 1e-8 relative here): agreement within 1e-6 relative to
    /// the gradient's largest entry (measured worst: printed).
    #[test]
    fn the_adjoint_gradient_is_the_central_difference() {
        let (c, x0, u) = case();
        let mut s = Scratch::new(c.ocp.n);
        let mut g = vec![0.0; u.len()];
        let j = c.ocp.cost(&x0, &c.refs, &u, &mut s, Some(&mut g));
        assert!(j.is_finite() && j > 0.0);
        let j_plain = c.ocp.cost(&x0, &c.refs, &u, &mut s, None);
        assert_eq!(j, j_plain);
        let scale = g.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let h = 1e-6;
        let mut worst = 0.0f64;
        for i in 0..u.len() {
            let (mut up, mut dn) = (u.clone(), u.clone());
            up[i] += h;
            dn[i] -= h;
            let fd =
                (c.ocp.cost(&x0, &c.refs, &up, &mut s, None) - c.ocp.cost(&x0, &c.refs, &dn, &mut s, None)) / (2.0 * h);
            let rel = (fd - g[i]).abs() / scale;
            worst = worst.max(rel);
            assert!(rel < 1e-6, "d J / d u[{i}]: adjoint {} vs central difference {fd} ({rel:e})", g[i]);
        }
        println!("adjoint vs central differences: worst {worst:e} of the largest entry {scale:e}");
    }

    #[test]
    fn rk4_keeps_the_quaternion_unit_and_hover_in_place() {
        let (c, _, _) = case();
        let mut st = [[0.0; NX]; 4];
        let x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let y = c.ocp.rk4(&x, &[c.ocp.mass * c.ocp.gravity, 0.0, 0.0, 0.0], &mut st);
        assert!(y.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-15), "{y:?}");
        // A pure yaw rate: the step's rotation angle is omega dt within RK4's error.
        let y = c.ocp.rk4(&x, &[c.ocp.mass * c.ocp.gravity, 0.0, 0.0, 2.0], &mut st);
        let n = (y[6] * y[6] + y[9] * y[9]).sqrt();
        let angle = 2.0 * (y[9] / n).atan2(y[6] / n);
        assert!((angle - 2.0 * c.ocp.dt).abs() < 1e-8, "{angle}");
    }

    /// A step at the rate bound about one axis against the exact rotation: the RK4 error
    /// (omega dt / 2)^5 / 5! of the half-angle, 2 x 8.1e-6 rad of angle at 10 rad/s, 50 ms.
    #[test]
    fn rk4_error_at_the_rate_bound() {
        let (c, _, _) = case();
        let mut st = [[0.0; NX]; 4];
        let x = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let y = c.ocp.rk4(&x, &[c.ocp.mass * c.ocp.gravity, 10.0, 0.0, 0.0], &mut st);
        let n = (y[6] * y[6] + y[7] * y[7]).sqrt();
        let err = (2.0 * (y[7] / n).atan2(y[6] / n) - 10.0 * c.ocp.dt).abs();
        println!("RK4 angle error at 10 rad/s over {} s: {err:e} rad", c.ocp.dt);
        assert!(err < 2e-5, "{err}");
    }

    /// The Taylor extrapolation of the paper's helix (R 1 m, w 0.5 rad/s, v_z 0.2 m/s) against
    /// the curve over the horizon, from several times: within the remainder R (w tau)^5 / 5!.
    #[test]
    fn the_taylor_reference_on_the_helix_within_its_remainder() {
        let (mut c, _, _) = case();
        let (rad, w, vz) = (1.0f64, 0.5f64, 0.2);
        let at = |t: f64| {
            let (s, co) = (w * t).sin_cos();
            let w2 = w * w;
            Reference {
                pos: [
                    [rad * co, rad * s, vz * t],
                    [-rad * w * s, rad * w * co, vz],
                    [-rad * w2 * co, -rad * w2 * s, 0.0],
                    [rad * w2 * w * s, -rad * w2 * w * co, 0.0],
                    [rad * w2 * w2 * co, rad * w2 * w2 * s, 0.0],
                ],
                yaw: [0.0; 5],
            }
        };
        let mut worst_end = 0.0f64;
        for t0 in [0.0, 1.3, 7.0, 42.0] {
            c.refs.fill(&c.ocp, &at(t0));
            for k in 0..=c.ocp.n {
                let tau = k as f64 * c.ocp.dt;
                let exact = at(t0 + tau).pos[0];
                let e = (0..3).map(|i| (c.refs.p[k][i] - exact[i]).powi(2)).sum::<f64>().sqrt();
                let bound = rad * (w * tau).powi(5) / 120.0;
                assert!(e <= bound * (1.0 + 1e-6) + 1e-15, "t0 {t0}, tau {tau}: {e} > {bound}");
                if k == c.ocp.n {
                    worst_end = worst_end.max(e);
                }
            }
        }
        println!("Taylor reference on the helix, position error at the horizon's end: {worst_end:e} m");
    }

    /// The real-time iteration's Gauss-Newton steps, repeated from the same state, reach the
    /// optimum PANOC reaches at a tight tolerance (a stationary point of the same cost within
    /// the same box): the RTI's linearisation and Hessian are those of this problem. Within 1e-6
    /// of each input's range after 30 steps (measured: printed).
    #[test]
    fn repeated_rti_steps_reach_panocs_optimum() {
        let (c, x0, _) = case();
        let tight = NmpcConfig { tolerance: 1e-10, max_iterations: 20_000, ..NmpcConfig::default() };
        let mut p = tight.build(VehicleParams::default()).unwrap();
        p.refs = c.refs.clone();
        for (k, r) in p.refs.u.iter().enumerate() {
            p.u[NU * k..NU * k + NU].copy_from_slice(r);
        }
        p.solve(&x0);
        assert!(p.last.converged);
        let mut u: Vec<f64> = c.refs.u.iter().flatten().copied().collect();
        let mut work = rti::RtiWork::new(c.ocp.n);
        let mut sc = Scratch::new(c.ocp.n);
        let range = [c.ocp.u_max[0] - c.ocp.u_min[0], 20.0, 20.0, 10.0];
        let mut worst = f64::INFINITY;
        for _ in 0..30 {
            let st = rti::step(&c.ocp, &x0, &c.refs, &mut u, &mut sc, &mut work, 100);
            assert!(st.solved);
            worst = (0..u.len()).map(|i| (u[i] - p.u[i]).abs() / range[i % NU]).fold(0.0, f64::max);
        }
        println!("RTI after 30 steps against tight PANOC: {worst:e} of the range");
        assert!(worst < 1e-6, "{worst}");
    }

    #[test]
    fn bad_settings_name_their_key() {
        let bad = |f: &dyn Fn(&mut NmpcConfig)| {
            let mut c = NmpcConfig::default();
            f(&mut c);
            c.validate().unwrap_err().key
        };
        assert_eq!(bad(&|c| c.knots = 0), "knots");
        assert_eq!(bad(&|c| c.solve_period_s = 0.0), "solve_period_s");
        assert_eq!(bad(&|c| c.weight_position[1] = -1.0), "weight_position[1]");
        assert_eq!(bad(&|c| c.max_thrust_weights = 0.01), "max_thrust_weights");
        assert_eq!(bad(&|c| c.max_rate_radps[2] = 0.0), "max_rate_radps[2]");
        assert_eq!(bad(&|c| c.max_iterations = 0), "max_iterations");
        assert_eq!(bad(&|c| c.weight_thrust = f64::NAN), "weight_thrust");
    }

    #[test]
    fn warm_start_shifts_by_the_elapsed_time() {
        let (mut c, _, u) = case();
        c.u.copy_from_slice(&u);
        c.shift(c.ocp.dt);
        let n = c.ocp.n;
        assert_eq!(&c.u[..NU * (n - 1)], &u[NU..]);
        assert_eq!(&c.u[NU * (n - 1)..], &u[NU * (n - 1)..]);
    }
}
