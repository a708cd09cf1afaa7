//! Cross-check of the SE(3) controller against an independent implementation: RotorPy's
//! `SE3Control` flying RotorPy's `Multirotor` with rotorlab's vehicle and gains, recorded by
//! `tools/crosscheck/se3_rotorpy.py` into `golden/se3_rotorpy_helix.csv` (the script says what is
//! matched and why the flight starts on the reference).

use rotorlab::control::{ControllerConfig, Se3Config};
use rotorlab::fly_scenario;
use rotorlab::scenario::{Initial, PlantKind, Scenario};
use rotorlab::trajectory::{Trajectory, TrajectoryConfig};

#[test]
fn se3_agrees_with_rotorpy_on_the_same_vehicle_and_reference() {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.vehicle.gravity_mps2 = 9.81;
    sc.plant.rigid_body.drag_coeffs_nspm = [0.0; 3];
    sc.plant.rigid_body.rotor.rotor_inertia_kgm2 = 0.0;
    sc.trajectory =
        TrajectoryConfig::Helix { radius_m: 1.0, angular_rate_radps: 0.5, climb_rate_mps: 0.2, start_altitude_m: 1.0 };
    sc.initial = Initial::OnReference;
    sc.duration_s = 20.0;
    sc.metrics.settle_time_s = 10.0;
    sc.controller = ControllerConfig::Se3(Se3Config { rate_feedforward: false, ..Se3Config::default() });
    let r = fly_scenario(&sc).unwrap();
    assert!(!r.flight.outcome.diverged());
    let golden = include_str!("golden/se3_rotorpy_helix.csv");
    let (mut worst, mut peak, mut n) = (0.0f64, 0.0f64, 0);
    let trajectory = sc.build_trajectory().unwrap();
    for line in golden.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let k = (v[0] / sc.control_period_s).round() as usize;
        let s = &r.flight.log.samples[k];
        let reference = trajectory.reference(v[0]);
        for i in 0..3 {
            let e_ours = s.state.position_m[i] - reference.pos[0][i];
            let e_theirs = v[1 + i] - reference.pos[0][i];
            worst = worst.max((e_ours - e_theirs).abs());
            peak = peak.max(e_theirs.abs());
        }
        n += 1;
    }
    assert_eq!(n, 2001);
    println!("largest difference of the position errors {worst:e} m; largest error {peak:e} m");
    // Measured: the position errors agree to 3.7e-13 m where they peak at 1.9e-3 m (RK4 at 1 ms
    // here, RK45 at rtol 1e-10 there). Bound: 1e-6 m, 5e-4 of the error's size.
    assert!(peak > 1e-3, "the flight must have something to compare: largest error {peak} m");
    assert!(worst < 1e-6, "position errors differ by {worst} m (largest error {peak} m)");
}
