//! LQR about hover: the linear baseline. The paper's design model (spec section 1) linearised
//! about hover at the reference heading psi_r, in the heading frame (world x, y turned by -psi_r):
//!
//! ```text
//! x'' = -g theta,  y'' = g phi,  z'' = du_s / m,
//! phi'' = (l / Ix) tau_phi,  theta'' = (l / Iy) tau_theta,  psi'' = tau_psi / Iz,
//! ```
//!
//! state e = (p, v, (phi, theta, psi), (phi', theta', psi')) - reference (12), input
//! (du_s, tau_phi, tau_theta, tau_psi) (4). The gain K = R^-1 B^T X of the continuous algebraic
//! Riccati equation A^T X + X A - X B R^-1 B^T X + Q = 0 (Anderson and Moore, "Optimal Control:
//! Linear Quadratic Methods", 1990, ch. 3), solved here by the matrix sign function of the
//! Hamiltonian (Roberts 1971; Byers 1987, with determinant scaling) and checked against scipy's
//! `solve_continuous_are` (tests/lqr.rs, tools/crosscheck/lqr_scipy.py). Q and R by Bryson's
//! rule: Q_ii = 1 / (largest acceptable error of state i)^2, R_jj = 1 / (largest acceptable
//! input j)^2 (Bryson and Ho, "Applied Optimal Control", 1975, sec. 5.4), the inputs' given as
//! the accelerations they make on the nominal vehicle (m/s^2 of thrust beyond m g, rad/s^2 of
//! roll, pitch, yaw): so the same tolerances give the same closed loop on every vehicle, as the
//! other baselines' gains (accelerations per error) do.
//!
//! The reference enters through the same linear model (its flatness about hover): phi_r =
//! a_y / g, theta_r = -a_x / g and their rates from the jerk, the torques' feed-forward from the
//! snap, u_s = m (g + a_z), all in the heading frame. The command is u_ff - K e, its thrust
//! clamped to the shared range and the reference tilt to `max_tilt_rad`.

use super::geometry::thrust_and_tilt;
use super::Controller;
use crate::error::{positive, positive_each, FieldError, Within};
use crate::state::{wrap_pi, Command, VehicleState};
use crate::trajectory::Reference;
use crate::vehicle::VehicleParams;
use nalgebra::{DMatrix, SMatrix};
use serde::{Deserialize, Serialize};

/// States and inputs of the hover model.
const N: usize = 12;
const M: usize = 4;

/// `[controller] kind = "lqr"`: the largest acceptable errors and inputs of Bryson's rule.
///
/// Defaults, chosen so that the loops sit where the other baselines' do (closed-loop poles,
/// from the solved gain: lateral about -20 (attitude), -3.4 +- 2.0j, -3.2 rad/s; vertical -4.3 +-
/// 2.5j; yaw about -5.8 +- 4.4j; `tests/lqr.rs` prints them), the attitude pole well below the
/// 50 rad/s of the paper vehicle's 20 ms motor lag: 0.2 m horizontally and 0.1 m vertically, 0.5
/// m/s, 0.2 rad of tilt and 0.1 rad of heading, 1 rad/s of rate; inputs 2.5 m/s^2 of thrust and
/// 21, 21, 5.4 rad/s^2 (on the paper's vehicle 2 N, 1 N and 1 N of rotor-force difference,
/// 0.2 N m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrConfig {
    /// Name in tables (default "lqr").
    pub name: Option<String>,
    /// Largest acceptable position error (x, y, z), m.
    pub max_position_error_m: [f64; 3],
    /// Largest acceptable velocity error (x, y, z), m/s.
    pub max_velocity_error_mps: [f64; 3],
    /// Largest acceptable attitude error (phi, theta, psi), rad.
    pub max_attitude_error_rad: [f64; 3],
    /// Largest acceptable Euler-rate error (phi', theta', psi'), rad/s.
    pub max_rate_error_radps: [f64; 3],
    /// Largest acceptable inputs, as the accelerations they make on the nominal vehicle: thrust
    /// beyond m g (m/s^2), roll, pitch, yaw (rad/s^2).
    pub max_input_accel: [f64; 4],
    /// Largest tilt of the reference attitude fed forward, rad.
    pub max_tilt_rad: f64,
    /// Smallest thrust, multiples of the nominal weight m g.
    pub min_thrust_weights: f64,
    /// Largest thrust, multiples of the nominal weight m g.
    pub max_thrust_weights: f64,
    /// The controller's own model of the vehicle; absent: the plant's `[vehicle]`.
    pub nominal: Option<VehicleParams>,
}

impl Default for LqrConfig {
    fn default() -> Self {
        Self {
            name: None,
            max_position_error_m: [0.2, 0.2, 0.1],
            max_velocity_error_mps: [0.5; 3],
            max_attitude_error_rad: [0.2, 0.2, 0.1],
            max_rate_error_radps: [1.0; 3],
            max_input_accel: [2.5, 21.0, 21.0, 5.4],
            max_tilt_rad: 45f64.to_radians(),
            min_thrust_weights: 0.05,
            max_thrust_weights: 4.0,
            nominal: None,
        }
    }
}

/// The hover model's (A, B) for vehicle `v`, state and input order as in the module's doc.
pub fn hover_model(v: &VehicleParams) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut a = DMatrix::zeros(N, N);
    let mut b = DMatrix::zeros(N, M);
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0; // p' = v
        a[(6 + i, 9 + i)] = 1.0; // angles' = rates
    }
    a[(3, 7)] = -v.gravity_mps2; // x'' = -g theta
    a[(4, 6)] = v.gravity_mps2; // y'' = g phi
    b[(5, 0)] = 1.0 / v.mass_kg; // z'' = du_s / m
    b[(9, 1)] = v.arm_m / v.ixx; // eq (6)
    b[(10, 2)] = v.arm_m / v.iyy; // eq (7)
    b[(11, 3)] = 1.0 / v.izz; // eq (8)
    (a, b)
}

/// Why a Riccati equation has no stabilising solution here.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CareError {
    /// The matrices' shapes do not fit.
    #[error("shapes: A {a:?}, B {b:?}, Q {q:?}, R {r:?}")]
    Shape {
        /// A's (rows, columns).
        a: (usize, usize),
        /// B's.
        b: (usize, usize),
        /// Q's.
        q: (usize, usize),
        /// R's.
        r: (usize, usize),
    },
    /// R is singular, or the Hamiltonian has eigenvalues on the imaginary axis (the pair is not
    /// stabilisable or detectable), so the sign iteration met a singular matrix or did not settle.
    #[error("no stabilising solution: {0}")]
    NoSolution(&'static str),
}

/// The stabilising solution X of A^T X + X A - X B R^-1 B^T X + Q = 0, by the matrix sign
/// function of H = [A, -B R^-1 B^T; -Q, -A^T] (Byers 1987): Z <- (c Z + (c Z)^-1) / 2 with
/// c = |det Z|^(-1/2n), until it settles; then [W12; W22 + I] X = -[W11 + I; W21] in least
/// squares. X is symmetrised.
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, CareError> {
    let n = a.nrows();
    let m = b.ncols();
    let fits = a.ncols() == n && b.nrows() == n && q.shape() == (n, n) && r.shape() == (m, m);
    if !fits {
        return Err(CareError::Shape { a: a.shape(), b: b.shape(), q: q.shape(), r: r.shape() });
    }
    let r_inv = r.clone().try_inverse().ok_or(CareError::NoSolution("R is singular"))?;
    let g = b * r_inv * b.transpose();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-&g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut settled = false;
    for _ in 0..100 {
        let det = z.determinant().abs();
        if !(det.is_finite() && det > 0.0) {
            return Err(CareError::NoSolution("the sign iteration met a singular matrix"));
        }
        let c = det.powf(-1.0 / (2 * n) as f64);
        let zc = &z * c;
        let inv = zc.clone().try_inverse().ok_or(CareError::NoSolution("the sign iteration met a singular matrix"))?;
        let next = (zc + inv) * 0.5;
        let change = (&next - &z).norm();
        let size = next.norm();
        z = next;
        if change <= 1e-13 * size {
            settled = true;
            break;
        }
    }
    if !settled {
        return Err(CareError::NoSolution("the sign iteration did not settle in 100 steps"));
    }
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(z.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(z.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-z.view((n, 0), (n, n))));
    // Least squares through the normal equations: lhs has full column rank for a stabilising X.
    let normal = lhs.transpose() * &lhs;
    let x = normal
        .lu()
        .solve(&(lhs.transpose() * rhs))
        .ok_or(CareError::NoSolution("the invariant subspace is singular"))?;
    let x = (&x + x.transpose()) * 0.5;
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(CareError::NoSolution("a non-finite solution"))
    }
}

impl LqrConfig {
    /// Name in tables.
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| "lqr".into())
    }

    /// Keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let Some(n) = &self.nominal {
            n.validate().within("nominal")?;
        }
        positive_each("max_position_error_m", &self.max_position_error_m)?;
        positive_each("max_velocity_error_mps", &self.max_velocity_error_mps)?;
        positive_each("max_attitude_error_rad", &self.max_attitude_error_rad)?;
        positive_each("max_rate_error_radps", &self.max_rate_error_radps)?;
        positive_each("max_input_accel", &self.max_input_accel)?;
        let tolerances = [
            ("max_position_error_m", &self.max_position_error_m[..]),
            ("max_velocity_error_mps", &self.max_velocity_error_mps[..]),
            ("max_attitude_error_rad", &self.max_attitude_error_rad[..]),
            ("max_rate_error_radps", &self.max_rate_error_radps[..]),
            ("max_input_accel", &self.max_input_accel[..]),
        ];
        for (key, v) in tolerances {
            for (i, x) in v.iter().enumerate() {
                // Bryson's weights are 1 / x^2: keep them and the Riccati solve well scaled.
                if !(1e-4..=1e4).contains(x) {
                    return Err(FieldError::new(format!("{key}[{i}]"), format!("{x} must lie in [1e-4, 1e4]")));
                }
            }
        }
        positive("max_tilt_rad", self.max_tilt_rad)?;
        thrust_and_tilt(self.min_thrust_weights, self.max_thrust_weights, self.max_tilt_rad)
    }

    /// The largest acceptable inputs on `v`: thrust beyond m g (N), tau_phi, tau_theta (N),
    /// tau_psi (N m), from `max_input_accel` through eqs (6)-(8).
    pub fn max_input(&self, v: &VehicleParams) -> [f64; 4] {
        let a = self.max_input_accel;
        [v.mass_kg * a[0], v.ixx / v.arm_m * a[1], v.iyy / v.arm_m * a[2], v.izz * a[3]]
    }

    /// Bryson's Q (12 x 12) and R (4 x 4) on `v`.
    pub fn weights(&self, v: &VehicleParams) -> (DMatrix<f64>, DMatrix<f64>) {
        let tol: Vec<f64> = [
            self.max_position_error_m,
            self.max_velocity_error_mps,
            self.max_attitude_error_rad,
            self.max_rate_error_radps,
        ]
        .concat();
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(N, tol.iter().map(|t| 1.0 / (t * t))));
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(M, self.max_input(v).map(|t| 1.0 / (t * t))));
        (q, r)
    }

    /// The gain K (4 x 12) on `nominal`.
    pub fn gain(&self, nominal: &VehicleParams) -> Result<SMatrix<f64, M, N>, FieldError> {
        let (a, b) = hover_model(nominal);
        let (q, r) = self.weights(nominal);
        let x = solve_care(&a, &b, &q, &r).map_err(|e| FieldError::new("", format!("the Riccati equation: {e}")))?;
        let r_inv = r.try_inverse().ok_or_else(|| FieldError::new("max_input_accel", "R is singular"))?;
        let k = r_inv * b.transpose() * x;
        Ok(SMatrix::<f64, M, N>::from_fn(|i, j| k[(i, j)]))
    }

    /// The controller on `nominal`.
    pub fn build(&self, nominal: VehicleParams) -> Result<Lqr, FieldError> {
        Ok(Lqr { k: self.gain(&nominal)?, cfg: self.clone(), label: self.label(), nominal })
    }
}

impl super::ControllerSpec for LqrConfig {
    fn label(&self) -> String {
        LqrConfig::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        LqrConfig::validate(self)
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
        Ok(Box::new(LqrConfig::build(self, nominal)?))
    }
}

/// The LQR controller.
pub struct Lqr {
    cfg: LqrConfig,
    label: String,
    nominal: VehicleParams,
    /// K = R^-1 B^T X, 4 x 12.
    k: SMatrix<f64, M, N>,
}

impl Lqr {
    /// The gain K (4 x 12).
    pub fn gain(&self) -> &SMatrix<f64, M, N> {
        &self.k
    }
}

impl Controller for Lqr {
    fn label(&self) -> &str {
        &self.label
    }

    fn update(&mut self, _t: f64, _dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
        let v = &self.nominal;
        let g = v.gravity_mps2;
        let (sin, cos) = r.yaw[0].sin_cos();
        // World x, y into the heading frame (turned by -psi_r).
        let h = |w: [f64; 3]| [cos * w[0] + sin * w[1], -sin * w[0] + cos * w[1], w[2]];
        let [a, j, sn] = [h(r.pos[2]), h(r.pos[3]), h(r.pos[4])];
        let tilt = self.cfg.max_tilt_rad;
        // The reference's flatness about hover: attitude from the acceleration, its rates from
        // the jerk, the torques from the snap.
        let phi_r = (a[1] / g).clamp(-tilt, tilt);
        let theta_r = (-a[0] / g).clamp(-tilt, tilt);
        let d = |x: f64, y: f64| x - y;
        let ep = h([0, 1, 2].map(|i| d(s.position_m[i], r.pos[0][i])));
        let ev = h([0, 1, 2].map(|i| d(s.velocity_mps[i], r.pos[1][i])));
        let e = SMatrix::<f64, N, 1>::from_column_slice(&[
            ep[0],
            ep[1],
            ep[2],
            ev[0],
            ev[1],
            ev[2],
            s.euler_rad[0] - phi_r,
            s.euler_rad[1] - theta_r,
            wrap_pi(s.euler_rad[2] - r.yaw[0]),
            s.euler_rate_radps[0] - j[1] / g,
            s.euler_rate_radps[1] + j[0] / g,
            s.euler_rate_radps[2] - r.yaw[1],
        ]);
        let u = self.k * e;
        let w = v.weight_n();
        let thrust =
            (v.mass_kg * (g + a[2]) - u[0]).clamp(self.cfg.min_thrust_weights * w, self.cfg.max_thrust_weights * w);
        Command {
            thrust_n: thrust,
            tau_phi_n: v.ixx / v.arm_m * sn[1] / g - u[1],
            tau_theta_n: -v.iyy / v.arm_m * sn[0] / g - u[2],
            tau_psi_nm: v.izz * r.yaw[2] - u[3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_riccati_solution_solves_its_equation_and_stabilises() {
        let v = VehicleParams::default();
        let (a, b) = hover_model(&v);
        let (q, r) = LqrConfig::default().weights(&v);
        let x = solve_care(&a, &b, &q, &r).unwrap();
        let r_inv = r.clone().try_inverse().unwrap();
        let res = a.transpose() * &x + &x * &a - &x * &b * &r_inv * b.transpose() * &x + &q;
        assert!(res.norm() <= 1e-9 * x.norm(), "residual {}", res.norm());
        let closed = &a - &b * (r_inv * b.transpose() * &x);
        let worst = closed.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max);
        assert!(worst < -1.0, "slowest closed-loop pole {worst}");
        // The scalar case: 0 + 0 - x^2 + 1 = 0, x = 1.
        let one = DMatrix::from_element(1, 1, 1.0);
        let x1 = solve_care(&DMatrix::zeros(1, 1), &one, &one, &one).unwrap();
        assert!((x1[(0, 0)] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn an_uncontrollable_unstable_pair_has_no_solution() {
        let a = DMatrix::from_element(1, 1, 1.0);
        let b = DMatrix::zeros(1, 1);
        let one = DMatrix::from_element(1, 1, 1.0);
        assert!(solve_care(&a, &b, &one, &one).is_err());
        assert!(matches!(solve_care(&a, &DMatrix::zeros(2, 1), &one, &one), Err(CareError::Shape { .. })));
    }
}
