//! INDI (`control::indi`): hover and steps against the attitude-loop design, the helix on both
//! plants within stated bounds with either feedback, and what INDI is for: a step outside torque
//! and a 30 % loss of one rotor's effectiveness rejected where the cascaded PID's and the geometric
//! controller's errors stay larger (both printed).

use rotorlab::control::indi::{Feedback, IndiConfig};
use rotorlab::control::{ControllerConfig, PidConfig, Se3Config};
use rotorlab::disturbance::{Channel, RotorLoss, SineDisturbance};
use rotorlab::scenario::{Initial, InitialState, PlantKind};
use rotorlab::trajectory::TrajectoryConfig;
use rotorlab::{fly_scenario, Scenario};

fn indi(feedback: Feedback) -> ControllerConfig {
    ControllerConfig::Indi(IndiConfig { feedback, ..IndiConfig::default() })
}

/// Hover at (0, 0, 1), 8 s, from rest there.
fn hover(plant: PlantKind, controller: ControllerConfig) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.name = "indi-hover".into();
    sc.plant.model = plant;
    sc.duration_s = 8.0;
    sc.metrics.settle_time_s = 1.0;
    sc.trajectory = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: 0.0 };
    sc.disturbance = rotorlab::disturbance::Disturbance::none();
    sc.controller = controller;
    sc
}

/// The largest tilt (|phi|, |theta|), rad, and the largest position error, m, from `from_s` on.
fn worst_after(r: &rotorlab::run::RunResult, from_s: f64) -> (f64, f64) {
    let mut tilt = 0.0f64;
    let mut pos = 0.0f64;
    for s in r.flight.log.samples.iter().filter(|s| s.t >= from_s) {
        tilt = tilt.max(s.state.euler_rad[0].abs()).max(s.state.euler_rad[1].abs());
        let e = [0, 1, 2].map(|i| s.state.position_m[i] - s.reference.pos[0][i]);
        pos = pos.max((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt());
    }
    (tilt, pos)
}

#[test]
fn a_step_settles_as_its_outer_loop_is_designed() {
    // From 0.1 m off in x and z, the PD on position (x: omega_n 2.55 rad/s, zeta 0.78; z:
    // overdamped) settles to 2 mm within 3 s on both plants, with either feedback where it applies.
    for (plant, fb) in [
        (PlantKind::Paper, Feedback::ActuatorModel),
        (PlantKind::RigidBody, Feedback::ActuatorModel),
        (PlantKind::RigidBody, Feedback::RotorSpeeds),
    ] {
        let mut sc = hover(plant, indi(fb));
        sc.initial = Initial::State(InitialState {
            position_m: [0.1, 0.0, 1.1],
            velocity_mps: [0.0; 3],
            euler_rad: [0.0; 3],
            euler_rate_radps: [0.0; 3],
        });
        let r = fly_scenario(&sc).unwrap();
        assert!(!r.flight.outcome.diverged(), "{plant:?} {fb:?}: {}", r.flight.outcome);
        let s = &r.flight.log.samples;
        // The x response of a second-order loop at zeta 0.78 overshoots about 2 %.
        let min_x = s.iter().map(|s| s.state.position_m[0]).fold(f64::INFINITY, f64::min);
        let (_, late) = worst_after(&r, 3.0);
        println!("{plant:?} {fb:?}: x undershoot {min_x:.2e} m, worst error after 3 s {late:.2e} m");
        assert!(min_x > -0.006, "{plant:?} {fb:?}: overshoot {min_x} m");
        assert!(late < 0.002, "{plant:?} {fb:?}: {late} m after 3 s");
    }
}

#[test]
fn rotor_speed_feedback_is_refused_on_the_design_model() {
    let sc = hover(PlantKind::Paper, indi(Feedback::RotorSpeeds));
    let e = sc.validate().unwrap_err();
    assert_eq!(e.key, "controller.feedback", "{e}");
    assert!(e.message.contains("rigid_body"), "{e}");
}

/// Measured RMSE after t_s of the paper's helix, 100 s, worst axis, m: bounds at about 1.3x, as
/// the other contenders' (experiment's controllers.rs).
#[test]
fn the_helix_on_both_plants_within_its_stated_bound() {
    for (plant, fb, bound) in [
        // Measured 1.70e-5, 3.49e-4, 3.49e-4 m (se3 on the rigid body: 6.8e-3, the drag it does
        // not model; INDI measures it).
        (PlantKind::Paper, Feedback::ActuatorModel, 2.2e-5),
        (PlantKind::RigidBody, Feedback::ActuatorModel, 4.6e-4),
        (PlantKind::RigidBody, Feedback::RotorSpeeds, 4.6e-4),
    ] {
        let mut sc = Scenario::paper_default();
        sc.plant.model = plant;
        sc.controller = indi(fb);
        let r = fly_scenario(&sc).unwrap();
        assert!(!r.flight.outcome.diverged(), "{plant:?} {fb:?}: {}", r.flight.outcome);
        let rmse = r.metrics.worst_rmse_after_settle_m();
        println!("INDI {plant:?} {fb:?}, helix 100 s (paper disturbance): worst-axis RMSE after t_s {rmse} m");
        assert!(rmse < bound, "{plant:?} {fb:?}: {rmse} m");
    }
}

/// Hover on the rigid body under a disturbance starting at 2 s; the worst tilt and position error
/// from then on, for INDI (both feedbacks), PID and SE(3).
fn rejection(disturb: impl Fn(&mut Scenario)) -> Vec<(String, f64, f64, f64)> {
    let contenders = [
        ("indi (actuator model)", indi(Feedback::ActuatorModel)),
        ("indi (rotor speeds)", indi(Feedback::RotorSpeeds)),
        ("pid", ControllerConfig::Pid(PidConfig::default())),
        ("se3", ControllerConfig::Se3(Se3Config::default())),
    ];
    contenders
        .into_iter()
        .map(|(name, c)| {
            let mut sc = hover(PlantKind::RigidBody, c);
            disturb(&mut sc);
            let r = fly_scenario(&sc).unwrap();
            assert!(!r.flight.outcome.diverged(), "{name}: {}", r.flight.outcome);
            let (tilt, pos) = worst_after(&r, 2.0);
            // The steady part: the last 3 s.
            let (_, steady) = worst_after(&r, 5.0);
            println!("{name}: worst tilt {tilt:.4} rad, worst position error {pos:.4} m, after 5 s {steady:.4} m");
            (name.to_string(), pos, steady, tilt)
        })
        .collect()
}

#[test]
fn a_step_outside_torque_is_rejected_where_pid_and_se3_drift() {
    // A roll acceleration of 5 rad/s^2 from t = 2 s (sin(0 t + pi/2) = 1): on the paper vehicle
    // (Ixx 0.0552 kg m^2) a 0.28 N m torque.
    let rows = rejection(|sc| {
        sc.disturbance.sine = vec![SineDisturbance {
            channels: vec![Channel::Phi],
            amplitude: 5.0,
            frequency_radps: 0.0,
            phase_rad: std::f64::consts::FRAC_PI_2,
            start_s: 2.0,
            end_s: None,
        }];
    });
    let [ia, ir, pid, se3] = [&rows[0], &rows[1], &rows[2], &rows[3]];
    for i in [ia, ir] {
        assert!(i.1 < pid.1 && i.1 < se3.1, "{} worst {} m vs pid {} m, se3 {} m", i.0, i.1, pid.1, se3.1);
        // Measured 0.0183 m at worst, 0.0000 after 5 s; the tilt 0.0113 rad (PID 0.0266).
        assert!(i.1 < 0.025 && i.2 < 1e-3, "{}: {} m, {} m in the last 3 s", i.0, i.1, i.2);
        assert!(i.3 < pid.3, "{}: worst tilt {} rad vs pid {} rad", i.0, i.3, pid.3);
    }
    // No integral on attitude: SE(3) holds a steady error (tau / (J K_R) of tilt).
    assert!(se3.2 > 10.0 * ia.2.max(1e-4), "se3 {} m", se3.2);
}

#[test]
fn a_thirty_percent_rotor_loss_is_rejected_where_pid_and_se3_drift() {
    let rows = rejection(|sc| {
        sc.disturbance.rotor_loss = vec![RotorLoss { rotor: 1, effectiveness: 0.7, time_s: 2.0 }];
    });
    let [ia, ir, pid, se3] = [&rows[0], &rows[1], &rows[2], &rows[3]];
    for i in [ia, ir] {
        assert!(i.1 < pid.1 && i.1 < se3.1, "{} worst {} m vs pid {} m, se3 {} m", i.0, i.1, pid.1, se3.1);
        // Measured 0.0184 m at worst, 0.0000 after 5 s; the tilt 0.0114 rad (PID 0.0853).
        assert!(i.1 < 0.025 && i.2 < 1e-3, "{}: {} m, {} m in the last 3 s", i.0, i.1, i.2);
        assert!(i.3 < pid.3, "{}: worst tilt {} rad vs pid {} rad", i.0, i.3, pid.3);
    }
}
