//! LQR about hover (`control::lqr`): its gain against scipy's Riccati solver, its step against
//! its own linear closed loop, the helix on the rigid body within a stated bound.

use nalgebra::{DMatrix, SMatrix};
use rotorlab::control::lqr::{hover_model, LqrConfig};
use rotorlab::control::ControllerConfig;
use rotorlab::scenario::{Initial, InitialState, PlantKind};
use rotorlab::trajectory::TrajectoryConfig;
use rotorlab::vehicle::VehicleParams;
use rotorlab::{fly_scenario, Scenario};

/// The tolerances of a golden case, in `LqrConfig`'s order (12 states, 4 input accelerations).
fn config_of(tol: &[f64]) -> LqrConfig {
    let t3 = |i: usize| [tol[i], tol[i + 1], tol[i + 2]];
    LqrConfig {
        max_position_error_m: t3(0),
        max_velocity_error_mps: t3(3),
        max_attitude_error_rad: t3(6),
        max_rate_error_radps: t3(9),
        max_input_accel: [tol[12], tol[13], tol[14], tol[15]],
        ..LqrConfig::default()
    }
}

/// Agreement of a gain with scipy's, relative to the largest entry of its row (rows are inputs
/// of different units): both solve the same well-conditioned equation, the difference is
/// rounding (measured worst: printed).
const GAIN_RELATIVE: f64 = 1e-8;

#[test]
fn the_gain_is_scipys_solve_continuous_are() {
    let golden = include_str!("golden/lqr_gains_scipy.csv");
    let mut worst = 0.0f64;
    let mut cases = 0;
    // Plain CSV: no field holds a comma or a quote.
    for line in golden.lines().skip(1) {
        let rec: Vec<&str> = line.split(',').collect();
        let num = |i: usize| rec[i].parse::<f64>().unwrap();
        let v = VehicleParams {
            mass_kg: num(1),
            arm_m: num(2),
            gravity_mps2: num(3),
            ixx: num(4),
            iyy: num(5),
            izz: num(6),
            allow_nonphysical_inertia: true,
            ..VehicleParams::default()
        };
        let tol: Vec<f64> = rec[7].split(' ').map(|x| x.parse().unwrap()).collect();
        let want = SMatrix::<f64, 4, 12>::from_row_iterator((8..56).map(num));
        let got = config_of(&tol).gain(&v).unwrap();
        for i in 0..4 {
            let scale = (0..12).map(|j| want[(i, j)].abs()).fold(0.0, f64::max);
            for j in 0..12 {
                let rel = (got[(i, j)] - want[(i, j)]).abs() / scale;
                worst = worst.max(rel);
                assert!(
                    rel <= GAIN_RELATIVE,
                    "{} K[{i}][{j}]: {} vs scipy {} ({rel:e})",
                    rec[0],
                    got[(i, j)],
                    want[(i, j)]
                );
            }
        }
        cases += 1;
    }
    assert_eq!(cases, 4);
    println!("worst relative difference from scipy: {worst:e}");
}

#[test]
fn the_same_tolerances_give_the_same_closed_loop_on_every_vehicle() {
    let poles = |v: &VehicleParams| {
        let (a, b) = hover_model(v);
        let k = LqrConfig::default().gain(v).unwrap();
        let k = DMatrix::from_fn(4, 12, |i, j| k[(i, j)]);
        let mut p: Vec<(f64, f64)> = (a - b * k).complex_eigenvalues().iter().map(|l| (l.re, l.im)).collect();
        p.sort_by(|x, y| x.partial_cmp(y).unwrap());
        p
    };
    let paper = poles(&VehicleParams::default());
    let crazyflie = VehicleParams {
        mass_kg: 0.027,
        arm_m: 0.028093352,
        gravity_mps2: 9.8,
        ixx: 1.395e-5,
        iyy: 1.436e-5,
        izz: 2.173e-5,
        allow_nonphysical_inertia: false,
        ..VehicleParams::default()
    };
    for (a, b) in paper.iter().zip(poles(&crazyflie)) {
        assert!((a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6, "{a:?} vs {b:?}");
    }
    println!("closed-loop poles (re, im), rad/s: {paper:.2?}");
    assert!(paper.iter().all(|p| p.0 < -3.0 && p.0 > -25.0), "{paper:?}");
}

/// The design model hovering at (0, 0, 1) from a start 0.1 m off in x and z.
fn step(plant: PlantKind) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.name = "lqr-step".into();
    sc.plant.model = plant;
    sc.duration_s = 6.0;
    sc.metrics.settle_time_s = 4.0;
    sc.trajectory = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: 0.0 };
    sc.initial = Initial::State(InitialState {
        position_m: [0.1, 0.0, 1.1],
        velocity_mps: [0.0; 3],
        euler_rad: [0.0; 3],
        euler_rate_radps: [0.0; 3],
    });
    sc.controller = ControllerConfig::Lqr(LqrConfig::default());
    sc
}

/// The linear closed loop e' = (A - B K) e from `e0`, sampled every `dt_s` for `n` samples (RK4
/// at a tenth of the sample: its own error far below what is compared).
fn linear(e0: [f64; 12], dt_s: f64, n: usize) -> Vec<[f64; 12]> {
    let v = VehicleParams::default();
    let (a, b) = hover_model(&v);
    let k = LqrConfig::default().gain(&v).unwrap();
    let k = DMatrix::from_fn(4, 12, |i, j| k[(i, j)]);
    let f = a - b * k;
    let h = dt_s / 10.0;
    let mut e = nalgebra::DVector::from_row_slice(&e0);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(std::array::from_fn(|i| e[i]));
        for _ in 0..10 {
            let k1 = &f * &e;
            let k2 = &f * (&e + &k1 * (h / 2.0));
            let k3 = &f * (&e + &k2 * (h / 2.0));
            let k4 = &f * (&e + &k3 * h);
            e += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
    }
    out
}

#[test]
fn a_step_on_the_design_model_follows_the_linear_closed_loop() {
    let sc = step(PlantKind::Paper);
    let r = fly_scenario(&sc).unwrap();
    assert!(!r.flight.outcome.diverged(), "{}", r.flight.outcome);
    let samples = &r.flight.log.samples;
    let mut e0 = [0.0; 12];
    e0[0] = 0.1;
    e0[2] = 0.1;
    let lin = linear(e0, sc.control_period_s, samples.len());
    // The loop holds each command over 1 ms and the model is nonlinear in the tilt (cos terms of
    // a few mrad): both far below 1 % of the step (measured worst: printed).
    let mut worst = 0.0f64;
    for (s, l) in samples.iter().zip(&lin) {
        for (i, axis) in [(0, "x"), (2, "z")] {
            let flown = s.state.position_m[i] - [0.0, 0.0, 1.0][i];
            let d = (flown - l[i]).abs();
            worst = worst.max(d);
            assert!(d < 1e-3, "{axis} at t = {}: flown {flown}, linear {}", s.t, l[i]);
        }
    }
    println!("largest distance from the linear closed loop: {worst:e} m (step 0.1 m)");
    // Settled: within 2 % of the step by 3 s (the slowest poles are at -3.2 rad/s).
    let late = samples.iter().filter(|s| s.t >= 3.0);
    for s in late {
        assert!((s.state.position_m[0]).abs() < 0.002 && (s.state.position_m[2] - 1.0).abs() < 0.002, "t = {}", s.t);
    }
}

#[test]
fn the_helix_on_the_rigid_body_within_its_stated_bound() {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.controller = ControllerConfig::Lqr(LqrConfig::default());
    let r = fly_scenario(&sc).unwrap();
    assert!(!r.flight.outcome.diverged(), "{}", r.flight.outcome);
    let rmse = r.metrics.worst_rmse_after_settle_m();
    println!("LQR, rigid-body helix, 100 s: worst-axis RMSE after t_s {rmse} m");
    // Measured 0.0102 m: bound at about 1.3x, as the other contenders' (experiment's controllers.rs).
    assert!(rmse < 0.0133, "RMSE after t_s {rmse} m");
}
