//! Building and evaluating trajectories, and the feasibility check: what `rotorlab check` and
//! the start of every flight pay. `cargo bench -p rotorlab --bench trajectory`.

use rotorlab::trajectory::min_snap::WaypointsConfig;
use rotorlab::trajectory::spline::{Samples, SplinePath};
use rotorlab::trajectory::{Trajectory, TrajectoryConfig, YawConfig};
use rotorlab::Scenario;

fn main() {
    divan::main();
}

/// A closed mission of n waypoints on a 3 m circle with altitude steps.
fn mission(n: usize) -> WaypointsConfig {
    let points_m = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / (n - 1) as f64;
            [3.0 * a.cos(), 3.0 * a.sin(), 1.0 + 0.5 * (k % 2) as f64]
        })
        .collect();
    WaypointsConfig {
        points_m,
        times_s: None,
        mean_speed_mps: 1.5,
        max_speed_mps: None,
        max_accel_mps2: None,
        corridor_m: None,
    }
}

#[divan::bench(args = [5, 20, 100])]
fn min_snap_solve(n: usize) -> f64 {
    mission(n).build().unwrap().0.duration_s()
}

#[divan::bench]
fn min_snap_with_limits_and_corridor_20(b: divan::Bencher) {
    let mut w = mission(20);
    w.max_speed_mps = Some(1.5);
    w.max_accel_mps2 = Some(2.0);
    w.corridor_m = Some(0.2);
    b.bench(|| w.build().unwrap().0.duration_s());
}

#[divan::bench]
fn min_snap_reference_1000_evaluations(b: divan::Bencher) {
    let (m, _) = mission(20).build().unwrap();
    let t_end = m.duration_s();
    b.bench(|| (0..1000).map(|k| m.reference(t_end * k as f64 / 1000.0).pos[4][0]).sum::<f64>());
}

fn helix_samples() -> Samples {
    let tr = TrajectoryConfig::default().build(None, 100.0).unwrap();
    let mut s = Samples::default();
    for k in 0..=10_000 {
        let t = k as f64 * 0.01;
        let r = tr.reference(t);
        s.t_s.push(t);
        for i in 0..3 {
            s.pos_m[i].push(r.pos[0][i]);
        }
    }
    s
}

#[divan::bench(sample_count = 20)]
fn spline_fit_100s_at_100hz(b: divan::Bencher) {
    let s = helix_samples();
    b.bench(|| SplinePath::fit(&s, None, 1e-4, 100.0).unwrap().1.len());
}

#[divan::bench]
fn spline_reference_1000_evaluations(b: divan::Bencher) {
    let (p, _) = SplinePath::fit(&helix_samples(), None, 1e-4, 100.0).unwrap();
    b.bench(|| (0..1000).map(|k| p.reference(0.1 * k as f64).pos[4][0]).sum::<f64>());
}

#[divan::bench]
fn along_velocity_yaw_1000_evaluations(b: divan::Bencher) {
    let tr = TrajectoryConfig::FigureEight { amplitude_m: 1.0, angular_rate_radps: 0.5, altitude_m: 1.0 }
        .build(Some(&YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.0 }), 100.0)
        .unwrap();
    b.bench(|| (0..1000).map(|k| tr.reference(0.1 * k as f64).yaw[2]).sum::<f64>());
}

/// The default scenario's check (`rotorlab run`): the design model, no actuator limits, so no
/// torques to check and one reference sample per instant instead of three.
#[divan::bench(sample_count = 20)]
fn feasibility_check_design_model_helix_100s(b: divan::Bencher) {
    let sc = Scenario::paper_default();
    let tr = sc.build_trajectory().unwrap();
    b.bench(|| rotorlab::feasibility::check(&sc, &tr).peaks.thrust_n);
}

#[divan::bench(sample_count = 20)]
fn feasibility_check_paper_helix_100s(b: divan::Bencher) {
    let mut sc = Scenario::paper_default();
    sc.plant.model = rotorlab::scenario::PlantKind::RigidBody;
    let tr = sc.build_trajectory().unwrap();
    b.bench(|| rotorlab::feasibility::check(&sc, &tr).peaks.thrust_n);
}
