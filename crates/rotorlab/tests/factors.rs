//! Each unmodelled factor has its physical effect, and only where it belongs.

use rotorlab::control::Controller;
use rotorlab::disturbance::*;
use rotorlab::plant::Loads;
use rotorlab::plant::{Command, PaperModel, Plant, RigidBody, RigidBodyParams, VehicleState};
use rotorlab::sim::{self, DivergenceLimits, LoopConfig, SolverConfig};
use rotorlab::trajectory::{Reference, TrajectoryConfig};
use rotorlab::vehicle::VehicleParams;

fn hover_body() -> RigidBody {
    RigidBody::new(
        VehicleParams::default(),
        RigidBodyParams::default(),
        VehicleState::at_rest([0.0, 0.0, 1.0]),
        SolverConfig::default(),
    )
}

#[test]
fn constant_wind_gives_the_drag_force_the_model_predicts() {
    let d = Disturbance {
        wind: vec![WindConfig::Constant { velocity_mps: [3.0, -2.0, 0.5], start_s: 0.0, end_s: None }],
        ..Disturbance::none()
    };
    let env = Environment::new(&d, 1e-3);
    let w = env.wind_mps(0.5);
    assert_eq!(w, [3.0, -2.0, 0.5]);
    // Rigid body at rest, level: F = D (w - v), D = diag(0.1, 0.1, 0.15) N s/m, a = F / m.
    let rb = hover_body();
    let dx = rb.derivative_now(w);
    let m = 0.8;
    let want = [0.1 * 3.0 / m, 0.1 * -2.0 / m, 0.15 * 0.5 / m];
    for i in 0..3 {
        // z also carries thrust - gravity, zero at hover.
        assert!((dx[3 + i] - want[i]).abs() < 1e-12, "axis {i}: {} vs {}", dx[3 + i], want[i]);
    }
    // The paper model gets the same force as an equivalent acceleration.
    let mut p =
        PaperModel::new(VehicleParams::default(), VehicleState::at_rest([0.0, 0.0, 1.0]), SolverConfig::default());
    p.advance(0.0, 0.01, &Command::hover(VehicleParams::default().weight_n()), &env).unwrap();
    let v = p.state().velocity_mps;
    for i in 0..3 {
        assert!((v[i] - want[i] * 0.01).abs() < 1e-9, "paper model axis {i}: {}", v[i]);
    }
}

#[test]
fn gust_and_ramp_follow_their_shapes_in_the_environment() {
    let d = Disturbance {
        wind: vec![
            WindConfig::Gust { peak_mps: [0.0, 6.0, 0.0], start_s: 2.0, length_s: 2.0 },
            WindConfig::Ramp { velocity_mps: [4.0, 0.0, 0.0], start_s: 0.0, ramp_s: 4.0 },
        ],
        ..Disturbance::none()
    };
    let env = Environment::new(&d, 0.01);
    assert_eq!(env.wind_mps(3.0), [3.0, 6.0, 0.0]);
    assert_eq!(env.wind_mps(10.0), [4.0, 0.0, 0.0]);
}

#[test]
fn a_payload_step_changes_the_plants_acceleration_and_not_the_controllers_model() {
    let d = Disturbance {
        payload: vec![PayloadChange {
            time_s: 1.0,
            mass_fraction: 0.5,
            inertia_fraction: None,
            com_offset_m: [0.0; 3],
        }],
        ..Disturbance::none()
    };
    let mut env = Environment::new(&d, 0.01);
    let mut rb = hover_body();
    rb.settle(&env);
    assert!(rb.derivative_now([0.0; 3])[5].abs() < 1e-12, "hover before the pick-up");
    env.begin_sample(1.0);
    rb.settle(&env);
    // Hover thrust m g now lifts 1.5 m: z'' = g / 1.5 - g = -g / 3.
    let g = 9.8;
    assert!((rb.derivative_now([0.0; 3])[5] + g / 3.0).abs() < 1e-12);
    // The controller keeps its nominal values: only a mismatch entry changes them.
    let v = VehicleParams::default();
    assert_eq!(d.nominal_for_controller(v), v);
    let mm = Disturbance {
        mismatch: Some(Mismatch { mass_fraction: 0.2, inertia_fraction: -0.1, arm_fraction: 0.05 }),
        ..Disturbance::none()
    };
    let n = mm.nominal_for_controller(v);
    assert!((n.mass_kg - 0.96).abs() < 1e-12 && (n.ixx - 0.014904).abs() < 1e-12 && (n.arm_m - 0.3675).abs() < 1e-12);
}

#[test]
fn a_centre_of_mass_offset_makes_thrust_pitch_the_body() {
    let d = Disturbance {
        payload: vec![PayloadChange {
            time_s: 0.0,
            mass_fraction: 0.0,
            inertia_fraction: Some(0.0),
            com_offset_m: [0.02, 0.0, 0.0],
        }],
        ..Disturbance::none()
    };
    let env = Environment::new(&d, 0.01);
    let mut rb = hover_body();
    rb.settle(&env);
    // Thrust T acts 2 cm behind the CoM: moment (-r) x (0, 0, T) = (0, r_x T, 0) about +y_b.
    let dx = rb.derivative_now([0.0; 3]);
    let t = 0.8 * 9.8;
    assert!((dx[11] - 0.02 * t / 0.01656).abs() < 1e-9, "w_y' = {}", dx[11]);
}

#[test]
fn a_rotor_loss_changes_thrust_and_yaw_torque_as_the_mixer_predicts() {
    let d = Disturbance {
        rotor_loss: vec![RotorLoss { rotor: 1, effectiveness: 0.75, time_s: 0.0 }],
        ..Disturbance::none()
    };
    let env = Environment::new(&d, 0.01);
    let mut rb = hover_body();
    let before = rb.delivered().unwrap();
    rb.settle(&env);
    let after = rb.delivered().unwrap();
    let f = 0.8 * 9.8 / 4.0;
    let want = rb.mixer().forces_to_command(&[0.75 * f, f, f, f]);
    assert!(
        (after.thrust_n - want.thrust_n).abs() < 1e-9 && (after.thrust_n - (before.thrust_n - 0.25 * f)).abs() < 1e-9
    );
    assert!((after.tau_theta_n - want.tau_theta_n).abs() < 1e-9 && after.tau_theta_n < 0.0);
    assert!(
        (after.tau_psi_nm - want.tau_psi_nm).abs() < 1e-12 && after.tau_psi_nm > 0.0,
        "losing CCW rotor 1 leaves net CW reaction: +z yaw torque"
    );
    // The rigid body's dynamics see the same: z'' drops by 0.25 f / m.
    let dz = rb.derivative_now([0.0; 3])[5];
    assert!((dz + 0.25 * f / 0.8).abs() < 1e-9);
}

/// A controller that always asks for hover and records what it was shown.
struct Recorder {
    seen: Vec<VehicleState>,
    cmd: Command,
}

impl Controller for Recorder {
    fn label(&self) -> &str {
        "recorder"
    }
    fn update(&mut self, _t: f64, _dt: f64, m: &VehicleState, _r: &Reference) -> Command {
        self.seen.push(*m);
        self.cmd
    }
}

#[test]
fn sensor_noise_bias_and_delay_reach_the_controller_and_not_the_plant() {
    let sensing = Sensing {
        position_noise_m: 0.05,
        attitude_noise_rad: 0.01,
        position_bias_m: [0.2, 0.0, 0.0],
        delay_s: 0.05,
        ..Sensing::default()
    };
    let noisy = Disturbance { seed: 3, sensing: Some(sensing), ..Disturbance::none() };
    let traj = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: 0.0 }.build(None, 20.0).unwrap();
    let cfg = LoopConfig { duration_s: 20.0, control_period_s: 0.01, limits: DivergenceLimits::default() };
    let fly = |d: &Disturbance| {
        let mut p =
            PaperModel::new(VehicleParams::default(), VehicleState::at_rest([0.0, 0.0, 1.0]), SolverConfig::default());
        let mut c = Recorder { seen: Vec::new(), cmd: Command::hover(VehicleParams::default().weight_n()) };
        let f = sim::fly(&mut p, &mut c, &traj, d, &cfg);
        (f, c.seen)
    };
    let (clean, seen_clean) = fly(&Disturbance::none());
    let (dirty, seen) = fly(&noisy);
    // The plant flew exactly the same (open loop): the noise never touched it.
    assert_eq!(
        clean.log.samples.iter().map(|s| s.state).collect::<Vec<_>>(),
        dirty.log.samples.iter().map(|s| s.state).collect::<Vec<_>>()
    );
    assert_eq!(seen_clean[10], clean.log.samples[10].state);
    // The controller saw bias and noise of the stated size.
    let n = seen.len() as f64;
    let ex: Vec<f64> = seen.iter().map(|m| m.position_m[0]).collect();
    let mean = ex.iter().sum::<f64>() / n;
    let sd = (ex.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!((mean - 0.2).abs() < 0.01, "bias {mean}");
    assert!((sd - 0.05).abs() < 0.005, "noise sd {sd}");
    // Delay: 5 samples. Fly a moving plant (free fall) and compare what was seen with the truth.
    let delayed = Disturbance { sensing: Some(Sensing { delay_s: 0.05, ..Sensing::default() }), ..Disturbance::none() };
    let mut p =
        PaperModel::new(VehicleParams::default(), VehicleState::at_rest([0.0, 0.0, 100.0]), SolverConfig::default());
    let mut c = Recorder { seen: Vec::new(), cmd: Command::default() };
    let f = sim::fly(
        &mut p,
        &mut c,
        &traj,
        &delayed,
        &LoopConfig {
            duration_s: 1.0,
            control_period_s: 0.01,
            limits: DivergenceLimits { max_position_error_m: 1e9, ..DivergenceLimits::default() },
        },
    );
    for k in 5..c.seen.len() {
        assert_eq!(c.seen[k], f.log.samples[k - 5].state, "sample {k}");
    }
}

#[test]
fn actuation_limits_clip_what_the_plant_receives() {
    let d = Disturbance {
        actuation: Some(Actuation {
            max_thrust_n: 10.0,
            max_tau_phi_n: 0.5,
            max_tau_theta_n: 0.0,
            max_tau_psi_nm: 0.05,
        }),
        ..Disturbance::none()
    };
    let env = Environment::new(&d, 0.01);
    let c = env.saturate(Command { thrust_n: 30.0, tau_phi_n: -2.0, tau_theta_n: 3.0, tau_psi_nm: 0.2 });
    assert_eq!(c, Command { thrust_n: 10.0, tau_phi_n: -0.5, tau_theta_n: 3.0, tau_psi_nm: 0.05 });
}

#[test]
fn same_seed_same_flight_different_seed_different_flight() {
    let mk = |seed| Disturbance {
        seed,
        wind: vec![WindConfig::Dryden { mean_mps: [3.0, 0.0, 0.0], w20_mps: 5.0, altitude_m: 10.0, start_s: 0.0 }],
        ..Disturbance::none()
    };
    let mut a = Environment::new(&mk(1), 0.01);
    let mut b = Environment::new(&mk(1), 0.01);
    let mut c = Environment::new(&mk(2), 0.01);
    let mut differ = false;
    for k in 1..100 {
        let t = k as f64 * 0.01;
        a.begin_sample(t);
        b.begin_sample(t);
        c.begin_sample(t);
        assert_eq!(a.wind_mps(t), b.wind_mps(t));
        differ |= a.wind_mps(t) != c.wind_mps(t);
    }
    assert!(differ);
}
