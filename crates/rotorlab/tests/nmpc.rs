//! NMPC (`control::nmpc`): hover on both plants, a 0.1 m step, the paper's helix on the rigid
//! body within a stated bound, every command within the thrust range, the solver's iterations
//! and its solve time (printed only), and its solutions against CasADi + IPOPT on the same
//! discretised problem (tools/crosscheck/nmpc_casadi.py).

use rotorlab::control::nmpc::{Nmpc, NmpcConfig, NmpcSolver, NU};
use rotorlab::control::{Controller, ControllerConfig};
use rotorlab::run::RunResult;
use rotorlab::scenario::{Initial, InitialState, PlantKind};
use rotorlab::state::VehicleState;
use rotorlab::trajectory::{PathFollow, Reference, Trajectory, TrajectoryConfig};
use rotorlab::vehicle::VehicleParams;
use rotorlab::{fly_scenario, Scenario};

fn nmpc() -> ControllerConfig {
    ControllerConfig::Nmpc(NmpcConfig::default())
}

/// Hover at (0, 0, 1), 5 s, from `start`.
fn hover(plant: PlantKind, start: [f64; 3]) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.name = "nmpc-hover".into();
    sc.plant.model = plant;
    sc.duration_s = 5.0;
    sc.metrics.settle_time_s = 1.0;
    sc.trajectory = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: 0.0 };
    sc.disturbance = rotorlab::disturbance::Disturbance::none();
    sc.initial = Initial::State(InitialState {
        position_m: start,
        velocity_mps: [0.0; 3],
        euler_rad: [0.0; 3],
        euler_rate_radps: [0.0; 3],
    });
    sc.controller = nmpc();
    sc
}

/// The largest position error, m, from `from_s` on.
fn worst_after(r: &RunResult, from_s: f64) -> f64 {
    let mut pos = 0.0f64;
    for s in r.flight.log.samples.iter().filter(|s| s.t >= from_s) {
        let e = [0, 1, 2].map(|i| s.state.position_m[i] - s.reference.pos[0][i]);
        pos = pos.max((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt());
    }
    pos
}

/// The column of diagnostic `name`.
fn column(r: &RunResult, name: &str) -> Vec<f64> {
    let log = &r.flight.log;
    let i = log.diagnostic_names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no diagnostic {name}"));
    log.samples.iter().map(|s| s.diagnostics[i]).collect()
}

/// Iterations of each solve (the samples where `nmpc_solves` moved), and the unconverged count.
fn solves(r: &RunResult) -> (Vec<f64>, f64) {
    let (n, it, un) = (column(r, "nmpc_solves"), column(r, "nmpc_iterations"), column(r, "nmpc_unconverged"));
    let mut per = Vec::new();
    let mut last = 0.0;
    for k in 0..n.len() {
        if n[k] != last {
            per.push(it[k]);
            last = n[k];
        }
    }
    (per, un.last().copied().unwrap_or(0.0))
}

fn median_max(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    (v[v.len() / 2], v[v.len() - 1])
}

/// Every logged command's thrust within [min, max] x m g (the nominal is the plant's vehicle).
fn thrust_within_bounds(r: &RunResult, v: &VehicleParams) {
    let c = NmpcConfig::default();
    let (lo, hi) = (c.min_thrust_weights * v.weight_n(), c.max_thrust_weights * v.weight_n());
    for s in &r.flight.log.samples {
        let t = s.command.thrust_n;
        assert!(t >= lo && t <= hi, "t = {}: thrust {t} N outside [{lo}, {hi}]", s.t);
    }
}

#[test]
fn hover_holds_on_both_plants() {
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        let sc = hover(plant, [0.0, 0.0, 1.0]);
        let r = fly_scenario(&sc).unwrap();
        assert!(!r.flight.outcome.diverged(), "{plant:?}: {}", r.flight.outcome);
        thrust_within_bounds(&r, &sc.vehicle);
        let worst = worst_after(&r, 0.0);
        let (per, un) = solves(&r);
        let (med, max) = median_max(per);
        println!("{plant:?} hover: worst position error {worst:.3e} m; iterations per solve median {med}, max {max}; unconverged {un}");
        // Measured 8.9e-5 m on both: the dead band of the solver's tolerance (1e-4 on PANOC's
        // fixed-point residual: a warm start whose altitude is off by less is already converged,
        // and the first solve's Lipschitz probe leaves the thrust 1e-6 relative above m g). A
        // 30 s hover stays within 1e-4 m. Bound at about 2x.
        assert!(worst < 2e-4, "{plant:?}: {worst} m");
    }
}

#[test]
fn a_step_settles() {
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        let sc = hover(plant, [0.1, 0.0, 1.1]);
        let r = fly_scenario(&sc).unwrap();
        assert!(!r.flight.outcome.diverged(), "{plant:?}: {}", r.flight.outcome);
        thrust_within_bounds(&r, &sc.vehicle);
        let s = &r.flight.log.samples;
        let min_x = s.iter().map(|s| s.state.position_m[0]).fold(f64::INFINITY, f64::min);
        let late = worst_after(&r, 2.0);
        let (per, un) = solves(&r);
        let (med, max) = median_max(per);
        println!(
            "{plant:?} 0.1 m step: x undershoot {min_x:.2e} m, worst error after 2 s {late:.2e} m; iterations median {med}, max {max}; unconverged {un}"
        );
        // Measured: overshoot 6.1 mm (paper) and 4.3 mm (rigid body), 1.3e-4 m after 2 s (the
        // tolerance's dead band, as in hover).
        assert!(min_x > -0.008, "{plant:?}: overshoot {min_x} m");
        assert!(late < 3e-4, "{plant:?}: {late} m after 2 s");
    }
}

#[test]
fn the_helix_on_the_rigid_body_within_its_stated_bound() {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.controller = nmpc();
    let r = fly_scenario(&sc).unwrap();
    assert!(!r.flight.outcome.diverged(), "{}", r.flight.outcome);
    thrust_within_bounds(&r, &sc.vehicle);
    let rmse = r.metrics.worst_rmse_after_settle_m();
    let (per, un) = solves(&r);
    let n = per.len();
    let (med, max) = median_max(per);
    println!(
        "NMPC, rigid-body helix, 100 s: worst-axis RMSE after t_s {rmse} m; {n} solves, iterations median {med}, max {max}; unconverged {un}"
    );
    // Measured 3.67e-3 m (se3 6.8e-3, lqr 1.02e-2: the rotors' drag, which none models): bound at
    // about 1.3x, as the other contenders'.
    assert!(rmse < 4.8e-3, "RMSE after t_s {rmse} m");
    // All but the first solves (1 m off the path at rest) converge.
    assert!(un <= 10.0, "{un} unconverged solves");
    replay_and_time(&sc, &r);
}

/// Replays the flight's measured states and references through a new controller: the same
/// commands bit for bit (no wall clock in the loop), and the wall-clock time of each update,
/// printed only (never asserted: it is the machine's). The solves' times are the updates that
/// solved; the others are the body-rate loop alone.
fn replay_and_time(sc: &Scenario, r: &RunResult) {
    let tr = sc.build_trajectory().unwrap();
    let mut c = NmpcConfig::default().build(sc.vehicle).unwrap();
    let (mut solve_s, mut loop_s) = (Vec::new(), Vec::new());
    let samples = &r.flight.log.samples;
    // The flight's own way of asking its path (within rounding of `reference(t)`).
    let mut follow = PathFollow::default();
    let start = std::time::Instant::now();
    for s in samples {
        let reference = tr.reference_following(s.t, &mut follow);
        let before = c.stats().solves;
        let t0 = std::time::Instant::now();
        let cmd = c.update(s.t, sc.control_period_s, &s.state, &reference);
        let dt = t0.elapsed().as_secs_f64();
        assert_eq!(cmd, s.command, "t = {}: the replay differs", s.t);
        if c.stats().solves > before {
            solve_s.push(dt);
        } else {
            loop_s.push(dt);
        }
    }
    let total = start.elapsed().as_secs_f64();
    let st = c.stats();
    let q = |v: &mut Vec<f64>, f: f64| {
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v[((v.len() - 1) as f64 * f).round() as usize]
    };
    println!(
        "replay: {} solves, iterations median {}, p99 {}, max {}, mean {:.1}; unconverged {}",
        st.solves,
        st.median_iterations(),
        st.quantile_iterations(0.99),
        st.max_iterations(),
        st.mean_iterations(),
        st.unconverged
    );
    println!(
        "wall clock per solve (incl. its update): median {:.1} us, p99 {:.1} us, max {:.1} us; body-rate loop alone median {:.2} us; mean per update (incl. reference) {:.2} us",
        q(&mut solve_s, 0.5) * 1e6,
        q(&mut solve_s, 0.99) * 1e6,
        q(&mut solve_s, 1.0) * 1e6,
        q(&mut loop_s, 0.5) * 1e6,
        total / samples.len() as f64 * 1e6
    );
}

/// The largest input range (thrust, N; rates, rad/s) of the defaults, per input.
fn input_range(v: &VehicleParams) -> [f64; NU] {
    let c = NmpcConfig::default();
    let r = c.max_rate_radps;
    [(c.max_thrust_weights - c.min_thrust_weights) * v.weight_n(), 2.0 * r[0], 2.0 * r[1], 2.0 * r[2]]
}

/// The golden cases: (name, measured state, reference, IPOPT's cost, IPOPT's inputs).
fn golden() -> Vec<(String, VehicleState, Reference, f64, Vec<f64>)> {
    let text = include_str!("golden/nmpc_casadi.csv");
    // Plain CSV: no field holds a comma or a quote.
    text.lines()
        .skip(1)
        .map(|line| {
            let rec: Vec<&str> = line.split(',').collect();
            let num = |i: usize| rec[i].parse::<f64>().unwrap();
            let v3 = |i: usize| [num(i), num(i + 1), num(i + 2)];
            let s =
                VehicleState { position_m: v3(1), velocity_mps: v3(4), euler_rad: v3(7), euler_rate_radps: [0.0; 3] };
            let r =
                Reference { pos: [v3(10), v3(13), v3(16), v3(19), v3(22)], yaw: [num(25), num(26), num(27), 0.0, 0.0] };
            (rec[0].to_string(), s, r, num(28), (29..rec.len()).map(num).collect())
        })
        .collect()
}

/// rotorlab's solutions from the golden cases' states against CasADi + IPOPT's (exact Hessian,
/// interior point: an independent solver and derivative of the same discretised problem,
/// tools/crosscheck/nmpc_casadi.py). Measured worst of each: printed.
///
/// - The problem: rotorlab's cost of IPOPT's inputs is IPOPT's optimal cost, within 1e-9
///   relative (measured 7.7e-16).
/// - The solver, to a tight tolerance (1e-10, at most 20,000 iterations): every input of the
///   sequence within 1e-6 of its range of IPOPT's (measured 9.6e-9).
/// - The default tolerance (1e-4), cold-started from the reference inputs with a budget that
///   lets every case converge (1,000; they take 53 to 467): the first input, the one applied,
///   within 0.5 % of its range (measured 3.1e-3: the tolerance is on PANOC's fixed-point
///   residual, in N and rad/s, not on the distance to the optimum).
/// - The default budget (100) from a cold start leaves three of the four cases, far off their
///   paths, unconverged (first input off by 0.4 %, 3.2 % and 52 % of its range): counted as such
///   (in a flight each next solve goes on from the last, warm-started; on the helix only the
///   first solve of 5,001 stops on the budget).
#[test]
fn the_solutions_are_casadi_ipopts() {
    let v = VehicleParams::default();
    let range = input_range(&v);
    let off = |got: &[f64], want: &[f64], n: usize| {
        (0..n).map(|i| (got[i] - want[i]).abs() / range[i % NU]).fold(0.0, f64::max)
    };
    let tight = NmpcConfig { tolerance: 1e-10, max_iterations: 20_000, ..NmpcConfig::default() };
    let (mut worst_cost, mut worst_tight, mut worst_first) = (0.0f64, 0.0f64, 0.0f64);
    let mut budget_stopped = 0;
    let cases = golden();
    assert_eq!(cases.len(), 4);
    for (name, s, r, cost, want) in &cases {
        let mut c: Nmpc = tight.build(v).unwrap();
        let ours_of_theirs = c.cost_of(s, r, want);
        let rel = (ours_of_theirs - cost).abs() / cost;
        worst_cost = worst_cost.max(rel);
        assert!(rel < 1e-9, "{name}: rotorlab's cost of IPOPT's inputs {ours_of_theirs} vs IPOPT's {cost}");
        let got = c.solve_from(s, r).to_vec();
        let d = off(&got, want, want.len());
        worst_tight = worst_tight.max(d);
        assert!(d < 1e-6, "{name}: PANOC (tight) {got:?} vs IPOPT {want:?} ({d:e} of the range)");
        let tight_it = c.last_solve().iterations;

        let mut c: Nmpc = NmpcConfig { max_iterations: 1000, ..NmpcConfig::default() }.build(v).unwrap();
        let got = c.solve_from(s, r).to_vec();
        let d0 = off(&got, want, NU);
        let converged_it = c.last_solve().iterations;
        assert!(c.last_solve().converged, "{name}: no convergence in 1000 iterations");
        worst_first = worst_first.max(d0);
        assert!(d0 < 5e-3, "{name}: first input {:?} vs IPOPT {:?} ({d0:e} of the range)", &got[..NU], &want[..NU]);

        let mut c: Nmpc = NmpcConfig::default().build(v).unwrap();
        let got = c.solve_from(s, r).to_vec();
        let d100 = off(&got, want, NU);
        let last = c.last_solve();
        assert_eq!(c.stats().unconverged, u64::from(!last.converged), "{name}: an unconverged solve is counted");
        budget_stopped += usize::from(!last.converged);
        println!(
            "{name}: tight {tight_it} iterations; tolerance 1e-4: {converged_it} iterations, first input off by {d0:.2e} of its range; budget 100: converged {}, off by {d100:.2e}",
            last.converged
        );
    }
    println!(
        "against IPOPT, worst: cost of its inputs {worst_cost:.1e} relative; tight sequence {worst_tight:.1e} of the range; converged first input {worst_first:.1e} of the range; {budget_stopped} of 4 cold starts stop on the default budget"
    );
}

/// The alternative solver on the same flight (`solver = "rti"`: one Gauss-Newton QP a solve,
/// clarabel): its tracking beside PANOC's, and both solvers' work and wall-clock times, printed
/// (times never asserted: the machine's). Measured: docs/controllers.md.
#[test]
fn the_real_time_iteration_flies_the_helix_as_panoc_does() {
    let mut rmse = Vec::new();
    for solver in [NmpcSolver::Panoc, NmpcSolver::Rti] {
        let mut sc = Scenario::paper_default();
        sc.plant.model = PlantKind::RigidBody;
        sc.controller = ControllerConfig::Nmpc(NmpcConfig { solver, ..NmpcConfig::default() });
        let r = fly_scenario(&sc).unwrap();
        assert!(!r.flight.outcome.diverged(), "{solver:?}: {}", r.flight.outcome);
        thrust_within_bounds(&r, &sc.vehicle);
        let o = r.optimizer.expect("NMPC reports its solves");
        let e = r.metrics.worst_rmse_after_settle_m();
        println!(
            "{solver:?}: RMSE after t_s {e:.4e} m; {} solves, {} unconverged; iterations median {}, p99 {}, max {}; wall clock per solve median {:.1} us, p99 {:.1} us, max {:.1} us",
            o.solves,
            o.unconverged,
            o.iterations_median,
            o.iterations_p99,
            o.iterations_max,
            o.solve_time.median_s * 1e6,
            o.solve_time.p99_s * 1e6,
            o.solve_time.max_s * 1e6
        );
        assert_eq!(o.solves, 5001, "{solver:?}: a solve every 20 ms of 100 s");
        rmse.push(e);
    }
    // The RTI takes one Gauss-Newton step per solve where PANOC converges: within 20 % of
    // PANOC's RMSE on this smooth path (measured: docs/controllers.md).
    assert!(rmse[1] < 1.2 * rmse[0], "RTI {} m vs PANOC {} m", rmse[1], rmse[0]);
}
