//! The alternative solver of the same problem: a Gauss-Newton real-time iteration (RTI; Diehl,
//! Bock and Schloeder, "A real-time iteration scheme for nonlinear optimization in optimal
//! feedback control", SIAM J. Control Optim. 2005), one box-constrained QP per solve, solved by
//! the interior-point method of `clarabel` (Goulart and Chen, 2024). `solver = "rti"`.
//!
//! Each solve linearises the discretised rollout about the warm start u (the last solution
//! shifted), condensed onto the inputs (single shooting, as PANOC's problem):
//!
//! ```text
//! x_{k+1} = F(x_k, u_k) (an RK4 step, q renormalised),  S_{k+1} = A_k S_k + [0 .. B_k .. 0],
//! A_k = dF/dx, B_k = dF/du  (exact: the rows of the step's adjoint, `Ocp::rk4_vjp`)
//! ```
//!
//! The cost's residuals are linear in the state (p - p_r, v - v_r, and the quaternion error
//! vec(q_r^* (x) q) = C_r q), so the Gauss-Newton Hessian is the cost's own with the dynamics
//! linearised: H = 2 sum_k w_k (D_k S_k)' Q (D_k S_k) + 2 R, the gradient the adjoint's. The step
//! d minimises 1/2 d' H d + g' d within the box u_min - u <= d <= u_max - u; u + d is applied
//! and kept. One QP a solve, never iterated to convergence (the RTI's premise: the next solve
//! goes on from here): "unconverged" counts the QPs that clarabel did not solve.
//!
//! Unlike PANOC's path, a solve allocates (clarabel builds its solver and KKT factorisation
//! each call); the condensed problem's own memory (`RtiWork`) is allocated once. Measured
//! against PANOC: docs/controllers.md (30x the time per solve, 15 % less error on the helix).

use super::{HorizonReference, Ocp, Scratch, NU, NX};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// What one RTI step did.
pub(super) struct RtiStep {
    /// clarabel's interior-point iterations.
    pub iterations: usize,
    /// The cost at the linearisation point (the warm start).
    pub cost: f64,
    /// Whether clarabel solved the QP.
    pub solved: bool,
}

/// The memory of the condensed problem, allocated once.
#[derive(Debug, Clone)]
pub(super) struct RtiWork {
    /// The sensitivity dx_k/du, column-major: `s[c]` is column c (10 rows), 4N columns.
    s: Vec<[f64; NX]>,
    /// The Gauss-Newton Hessian, dense, row-major, 4N x 4N.
    h: Vec<f64>,
    /// The gradient at u.
    g: Vec<f64>,
    /// A knot's nine weighted residual rows over the inputs, row-major, 9 x 4N.
    rows: Vec<f64>,
}

impl RtiWork {
    pub(super) fn new(n: usize) -> Self {
        let m = NU * n;
        RtiWork { s: vec![[0.0; NX]; m], h: vec![0.0; m * m], g: vec![0.0; m], rows: vec![0.0; 9 * m] }
    }
}

/// One Gauss-Newton RTI step from `x0` about `u` (updated in place), along `r`.
pub(super) fn step(
    ocp: &Ocp,
    x0: &[f64; NX],
    r: &HorizonReference,
    u: &mut [f64],
    sc: &mut Scratch,
    w: &mut RtiWork,
    max_iterations: usize,
) -> RtiStep {
    let n = ocp.n;
    let m = NU * n;
    // The rollout (kept in `sc`) and the adjoint gradient at u.
    let cost = ocp.cost(x0, r, u, sc, Some(&mut w.g));
    if !cost.is_finite() || w.g.iter().any(|g| !g.is_finite()) {
        return RtiStep { iterations: 0, cost, solved: false };
    }
    w.h.fill(0.0);
    for c in &mut w.s {
        *c = [0.0; NX];
    }
    // The input weights: 2 R on the diagonal.
    for k in 0..n {
        for i in 0..NU {
            w.h[(NU * k + i) * m + NU * k + i] += 2.0 * ocp.r_u[i];
        }
    }
    let mut ybar;
    let mut xbar = [[0.0; NX]; NX];
    let mut ubar = [[0.0; NU]; NX];
    let mut residual = [[0.0; NX]; 9];
    let rows = &mut w.rows;
    for k in 0..n {
        let uk = &u[NU * k..NU * k + NU];
        // Rows i of [A_k B_k]: the adjoint of the step (and of the renormalisation: x_q = y_q /
        // |y_q|, whose Jacobian (I - x_q x_q') / |y_q| is symmetric) on the unit vector e_i.
        let xq: [f64; 4] = std::array::from_fn(|j| sc.x[k + 1][6 + j]);
        for i in 0..NX {
            ybar = [0.0; NX];
            if i < 6 {
                ybar[i] = 1.0;
            } else {
                for j in 0..4 {
                    let delta = if i - 6 == j { 1.0 } else { 0.0 };
                    ybar[6 + j] = (delta - xq[i - 6] * xq[j]) / sc.norms[k];
                }
            }
            ubar[i] = [0.0; NU];
            ocp.rk4_vjp(&sc.stages[k], uk, &ybar, &mut xbar[i], &mut ubar[i]);
        }
        // S_{k+1} = A_k S_k on the columns of u_0..u_{k-1}, B_k on those of u_k.
        for c in 0..NU * k {
            let col = w.s[c];
            w.s[c] = std::array::from_fn(|i| (0..NX).map(|j| xbar[i][j] * col[j]).sum());
        }
        for c in 0..NU {
            w.s[NU * k + c] = std::array::from_fn(|i| ubar[i][c]);
        }
        // The knot's weighted residual rows, sqrt(2 w Q) C S over the columns 0..4(k+1).
        let kw = 2.0 * ocp.knot_weight(k + 1);
        let cq = super::error_rows(&r.q[k + 1]);
        for (i, res) in residual.iter_mut().enumerate() {
            *res = [0.0; NX];
            match i {
                0..=2 => res[i] = (kw * ocp.q_p[i]).sqrt(),
                3..=5 => res[i] = (kw * ocp.q_v[i - 3]).sqrt(),
                _ => {
                    let s = (kw * ocp.q_q[i - 6]).sqrt();
                    for j in 0..4 {
                        res[6 + j] = s * cq[i - 6][j];
                    }
                }
            }
        }
        let cols = NU * (k + 1);
        for (i, res) in residual.iter().enumerate() {
            for c in 0..cols {
                rows[i * m + c] = (0..NX).map(|j| res[j] * w.s[c][j]).sum();
            }
        }
        // H += rows' rows (upper triangle; the columns beyond k + 1 knots are zero).
        for a in 0..cols {
            for b in a..cols {
                let mut acc = 0.0;
                for i in 0..9 {
                    acc += rows[i * m + a] * rows[i * m + b];
                }
                w.h[a * m + b] += acc;
            }
        }
    }
    // The QP: P = H (upper triangle, CSC), q = g; A d <= b as [I; -I] d <= [u_max - u; u - u_min].
    let (mut colptr, mut rowval, mut nzval) = (Vec::with_capacity(m + 1), Vec::new(), Vec::new());
    colptr.push(0);
    for c in 0..m {
        for rr in 0..=c {
            let v = w.h[rr * m + c];
            if v != 0.0 {
                rowval.push(rr);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(m, m, colptr, rowval, nzval);
    let a = CscMatrix::new(
        2 * m,
        m,
        (0..=m).map(|c| 2 * c).collect(),
        (0..m).flat_map(|c| [c, m + c]).collect(),
        (0..m).flat_map(|_| [1.0, -1.0]).collect(),
    );
    let b: Vec<f64> = (0..m)
        .map(|i| ocp.u_max[i % NU] - u[i])
        .chain((0..m).map(|i| u[i] - ocp.u_min[i % NU]))
        .map(|v| v.max(0.0))
        .collect();
    let cones = [SupportedConeT::NonnegativeConeT(2 * m)];
    let Ok(settings) = DefaultSettingsBuilder::default().verbose(false).max_iter(max_iterations as u32).build() else {
        return RtiStep { iterations: 0, cost, solved: false };
    };
    let Ok(mut solver) = DefaultSolver::new(&p, &w.g, &a, &b, &cones, settings) else {
        return RtiStep { iterations: 0, cost, solved: false };
    };
    solver.solve();
    let sol = &solver.solution;
    let solved = matches!(sol.status, SolverStatus::Solved) && sol.x.iter().all(|d| d.is_finite());
    if solved {
        for i in 0..m {
            u[i] = (u[i] + sol.x[i]).clamp(ocp.u_min[i % NU], ocp.u_max[i % NU]);
        }
    }
    RtiStep { iterations: sol.iterations as usize, cost, solved }
}
