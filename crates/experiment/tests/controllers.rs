//! Every contender (the paper's three and the baselines) on both plants: hover, steps, the helix,
//! actuator limits. Bounds are derived from each controller's gains where a linear estimate
//! exists (stated next to each), and otherwise stated as measured with a margin.

use rotorlab::control::ControllerConfig;
use rotorlab::disturbance::{Actuation, Disturbance};
use rotorlab::scenario::{Initial, PlantKind, Scenario};
use rotorlab::trajectory::TrajectoryConfig;
use rotorlab::{fly_scenario, RunResult};
use rotorlab_experiment::contenders::{self, Contender};

const PLANTS: [PlantKind; 2] = [PlantKind::Paper, PlantKind::RigidBody];

fn scenario(c: &Contender, plant: PlantKind, traj: TrajectoryConfig, start: [f64; 3], duration_s: f64) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.plant.model = plant;
    sc.trajectory = traj;
    sc.initial = Initial::at_rest(start);
    sc.duration_s = duration_s;
    sc.metrics.settle_time_s = (duration_s / 2.0).min(10.0);
    sc.controller = c.config(sc.control_period_s);
    sc
}

fn fly(sc: &Scenario) -> RunResult {
    fly_scenario(sc).unwrap()
}

/// Laws with a discontinuous term (BSC's sgn, the sgn inside super-twisting's integral) react
/// to the rigid body's rounding-level hover residual (the rotor speeds that balance the weight
/// are exact only to 1e-16) with their full switching gain, so they hold hover to the chattering
/// amplitude (measured 5.8e-5 m and 1.7e-5 m), not to a micrometre.
fn discontinuous(c: &Contender) -> bool {
    matches!(c.label.as_str(), "bsc" | "stsmc")
}

#[test]
fn every_contender_holds_hover_on_both_plants() {
    for c in contenders::defaults() {
        for plant in PLANTS {
            let hover = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: 0.0 };
            let r = fly(&scenario(&c, plant, hover, [0.0, 0.0, 1.0], 10.0));
            assert!(!r.flight.outcome.diverged(), "{} on {plant:?}: {}", c.label, r.flight.outcome);
            let worst = r
                .flight
                .log
                .samples
                .iter()
                .map(|s| {
                    let e = (0..3).map(|i| (s.state.position_m[i] - [0.0, 0.0, 1.0][i]).abs()).fold(0.0, f64::max);
                    e.max(s.state.euler_rad[2].abs())
                })
                .fold(0.0, f64::max);
            // NMPC holds hover to its solver's tolerance (1e-4 on PANOC's fixed-point residual,
            // in N: a warm start closer than that is converged; measured 9.8e-5 m).
            let bound = if c.label == "nmpc" {
                2e-4
            } else if plant == PlantKind::RigidBody && discontinuous(&c) {
                1e-4
            } else {
                1e-6
            };
            assert!(worst < bound, "{} on {plant:?}: hover drifts by {worst:e} (bound {bound:e})", c.label);
        }
    }
}

/// Overshoot (fraction of the step, 0 if none) and 2 % settling time of a step of `size` on
/// channel `ch` (0..3 position, 3 yaw).
fn step_response(r: &RunResult, ch: usize, size: f64) -> (f64, f64) {
    let err = |s: &rotorlab::sim::Sample| {
        if ch < 3 {
            s.state.position_m[ch] - s.reference.pos[0][ch]
        } else {
            rotorlab::state::wrap_pi(s.state.euler_rad[2] - s.reference.yaw[0])
        }
    };
    let samples = &r.flight.log.samples;
    // The error starts at -size and rises to 0: overshoot is how far it goes past 0.
    let over = samples.iter().map(|s| err(s) / size).fold(0.0, f64::max);
    let settle = samples.iter().rposition(|s| (err(s) / size).abs() > 0.02).map(|k| samples[k].t).unwrap_or(0.0);
    (over, settle)
}

/// Overshoot and 2 % settling of a second-order loop s^2 + 2 zeta wn s + wn^2: for zeta < 1,
/// exp(-pi zeta / sqrt(1 - zeta^2)) and 4 / (zeta wn); overdamped, no overshoot and 4 over the
/// slow root.
fn second_order(c1: f64, c0: f64) -> (f64, f64) {
    let wn = c0.sqrt();
    let zeta = c1 / (2.0 * wn);
    if zeta < 1.0 {
        ((-std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp(), 4.0 / (zeta * wn))
    } else {
        (0.0, 4.0 / (wn * (zeta - (zeta * zeta - 1.0).sqrt())))
    }
}

/// Overshoot and 2 % settling of LQR's own linear closed loop e' = (A - B K) e (the paper's
/// vehicle) from a unit error on channel `ch`, stepped by RK4 at 1 ms for 30 s.
fn lqr_linear_step(l: &rotorlab::control::lqr::LqrConfig, ch: usize) -> (f64, f64) {
    use nalgebra::{DMatrix, DVector};
    let v = rotorlab::vehicle::VehicleParams::default();
    let (a, b) = rotorlab::control::lqr::hover_model(&v);
    let k = l.gain(&v).unwrap();
    let f = a - b * DMatrix::from_fn(4, 12, |i, j| k[(i, j)]);
    let mut e = DVector::zeros(12);
    let at = if ch < 3 { ch } else { 8 };
    e[at] = -1.0;
    let (h, mut over, mut settle) = (1e-3, 0.0f64, 0.0);
    for step in 0..30_000 {
        over = over.max(e[at]);
        if e[at].abs() > 0.02 {
            settle = step as f64 * h;
        }
        let k1 = &f * &e;
        let k2 = &f * (&e + &k1 * (h / 2.0));
        let k3 = &f * (&e + &k2 * (h / 2.0));
        let k4 = &f * (&e + &k3 * h);
        e += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    (over, settle)
}

/// The linear estimate of each contender's closed loop on channel `ch`, from its gains.
fn expected(c: &ControllerConfig, ch: usize) -> (f64, f64) {
    match c {
        ControllerConfig::Backstepping(b) => {
            let g = &b.gains;
            // spec section 2: e'' + (alpha + k) e' + (1 + alpha k) e = 0 on each chain.
            let (a, k) = [(g.alpha5, g.k5), (g.alpha1, g.k1), (g.alpha6, g.k_z), (g.alpha7, g.k_psi)][ch];
            second_order(a + k, 1.0 + a * k)
        }
        ControllerConfig::Indi(s) => {
            // The outer PD on the increments' (ideal) double integrator; yaw through the inner
            // loop, which (with matched filters) responds as the actuator does.
            if ch < 3 {
                second_order(s.kd_pos[ch], s.kp_pos[ch])
            } else {
                second_order(s.k_rate[2], s.k_att[2])
            }
        }
        ControllerConfig::Se3(s) => {
            if ch < 3 {
                second_order(s.kd_pos[ch], s.kp_pos[ch])
            } else {
                second_order(s.k_rate[2], s.k_att[2])
            }
        }
        ControllerConfig::Pid(p) => {
            if ch < 3 {
                // velocity P around position P: e'' + vel_p e' + vel_p pos_p e = 0.
                second_order(p.vel_p[ch], p.vel_p[ch] * p.pos_p[ch])
            } else {
                // yaw: rate P around attitude P, the error scaled by the yaw weight.
                second_order(p.rate_p[2], p.rate_p[2] * p.att_p[2] * p.yaw_weight)
            }
        }
        ControllerConfig::SlidingMode(m) => {
            // Outside the layer the surface is reached at rate k (time (|s0| - Phi) / k), then
            // inside it e'' + (lambda + k / Phi) e' + lambda k / Phi e = 0. The super-twisting
            // law has no layer: it reaches the surface in finite time; use the same estimate.
            let (l, k, phi, s0) = if ch < 3 {
                (m.lambda_pos[ch], m.k_pos[ch], m.boundary_pos[ch], m.lambda_pos[ch] * 1.0)
            } else {
                (m.lambda_att[2], m.k_att[2], m.boundary_att[2], m.lambda_att[2] * std::f64::consts::FRAC_PI_2)
            };
            let (o, ts) = second_order(l + k / phi, l * k / phi);
            (o, ts + ((s0 - phi) / k).max(0.0))
        }
        ControllerConfig::Lqr(l) => lqr_linear_step(l, ch),
        // No gains to read a linear loop from: the receding-horizon optimum of its weights,
        // measured (x, y: 5.7 % and 1.05 s on the design model; z 3.2 %, 0.76 s; yaw 0, 4.8 s: its
        // heading weight is light), the
        // same margins as the others' estimates.
        ControllerConfig::Nmpc(_) => [(0.06, 1.1), (0.06, 1.1), (0.035, 0.8), (0.0, 5.0)][ch],
        ControllerConfig::External(_) => panic!("the built-in contenders only: an external kind has no gains here"),
    }
}

#[test]
fn steps_in_x_y_z_and_yaw_settle_within_the_bounds_of_each_controllers_gains() {
    let steps: [(usize, [f64; 3], f64); 4] = [
        (0, [1.0, 0.0, 1.0], 0.0),
        (1, [0.0, 1.0, 1.0], 0.0),
        (2, [0.0, 0.0, 2.0], 0.0),
        (3, [0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2),
    ];
    for c in contenders::defaults() {
        let backstepping = c.config(0.001).as_backstepping().is_some();
        for plant in PLANTS {
            for (ch, mut target, yaw) in steps {
                // Table 3's y-phi chain demands (beta3 / beta4)(u_s / m) alpha1 = 22.7 rad/s of
                // roll rate per metre of y error (the x chain: 1.7): from a 1 m y step all three
                // backstepping laws tip past 80 deg within 0.25 s (tested below); BSC-sgn on the rigid body
                // already at 0.5 m (at 0.89 s); 0.25 m flies.
                if backstepping && ch == 1 {
                    target[1] = 0.25;
                }
                // The design model's translation assumes psi ~ 0 (spec section 1): at a heading
                // of 90 degrees its tilts push along the other axis than every heading-aware law
                // expects, and the lateral loop is unstable (test below); only a flight that
                // never leaves the hover exactly survives it. NMPC's solver tolerance does leave
                // it: its yaw step is flown on the rigid body only.
                if c.label == "nmpc" && plant == PlantKind::Paper && ch == 3 {
                    continue;
                }
                let cfg = c.config(0.001);
                let (o_lin, ts_lin) = expected(&cfg, ch);
                let duration = (3.0 * ts_lin + 5.0).min(80.0);
                let hover = TrajectoryConfig::Hover { position_m: target, yaw_rad: yaw };
                let r = fly(&scenario(&c, plant, hover, [0.0, 0.0, 1.0], duration));
                assert!(!r.flight.outcome.diverged(), "{} on {plant:?}, step on {ch}: {}", c.label, r.flight.outcome);
                let size = if ch < 3 { target[ch] - [0.0, 0.0, 1.0][ch] } else { yaw };
                let (over, settle) = step_response(&r, ch, size);
                println!(
                    "{:8} {:10} ch {ch}: overshoot {over:.3} (linear {o_lin:.3}), settled {settle:.2} s (linear {ts_lin:.2} s)",
                    c.label,
                    format!("{plant:?}")
                );
                // Margins: the inner loops, the motor lag and saturation add lag and a little
                // overshoot to the outer loop's linear estimate.
                assert!(over <= o_lin + 0.1, "{} {plant:?} ch {ch}: overshoot {over} vs {o_lin}", c.label);
                assert!(
                    settle <= 1.5 * ts_lin + 2.0,
                    "{} {plant:?} ch {ch}: settled at {settle} s vs {ts_lin}",
                    c.label
                );
            }
        }
    }
}

/// The design model's translation drops the heading (spec section 1: x'' = -(u_s/m) sin theta,
/// y'' = (u_s/m) cos theta sin phi, whatever psi). A law that reads the heading (every baseline
/// but the paper's three) tilts for world x along its body x: at psi = 90 degrees that pushes
/// the design model along y, and from 5 cm off the hover point each diverges (or drifts off); the same flights
/// on the rigid body (which turns the thrust by psi) hold. A limit of the paper's model, not of
/// the laws: flights on it at a large heading say nothing of a heading-aware law.
#[test]
fn the_design_model_at_a_ninety_degree_heading_defeats_every_heading_aware_law() {
    let yaw = std::f64::consts::FRAC_PI_2;
    for c in contenders::defaults() {
        if c.config(0.001).as_backstepping().is_some() {
            continue;
        }
        for plant in PLANTS {
            let hover = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: yaw };
            let mut sc = scenario(&c, plant, hover, [0.05, 0.0, 1.0], 30.0);
            if let Initial::State(s) = &mut sc.initial {
                s.euler_rad[2] = yaw;
            }
            let r = fly(&sc);
            let worst = r.metrics.worst_max_after_settle_m();
            println!("{} on {plant:?}: {}; worst error after t_s {worst:.3e} m", c.label, r.flight.outcome);
            if plant == PlantKind::Paper {
                // Measured: every one diverges within 10 s but smc, 33 m away after 30 s.
                assert!(r.flight.outcome.diverged() || worst > 1.0, "{} on {plant:?}: held", c.label);
            } else {
                // Measured: at most 4.1 mm (stsmc's chattering).
                assert!(!r.flight.outcome.diverged() && worst < 0.01, "{} on {plant:?}: {worst} m", c.label);
            }
        }
    }
}

#[test]
fn table_3_backstepping_cannot_recover_a_one_metre_y_error() {
    for c in contenders::paper_three() {
        for plant in PLANTS {
            let hover = TrajectoryConfig::Hover { position_m: [0.0, 1.0, 1.0], yaw_rad: 0.0 };
            let r = fly(&scenario(&c, plant, hover, [0.0, 0.0, 1.0], 5.0));
            let t = r.flight.outcome.diverged_at_s();
            assert!(t.is_some_and(|t| t < 0.3), "{} on {plant:?}: {}", c.label, r.flight.outcome);
        }
    }
}

/// RMSE after t_s on the worst axis, rigid body, calm helix, 100 s: measured (m) and the bound
/// each contender is held to. SE(3) below 1 cm as documented; the rest at about 1.3x measured.
const HELIX_RMSE: [(&str, f64, f64); 10] = [
    ("bsc", 0.0406, 0.06),
    ("bsc_sat", 0.2663, 0.35),
    ("fbsc", 0.3715, 0.45),
    ("pid", 0.0275, 0.04),
    ("se3", 0.0068, 0.01),
    ("smc", 0.0056, 0.0075),
    ("stsmc", 0.0028, 0.004),
    ("lqr", 0.0102, 0.0133),
    ("indi", 0.00035, 0.00046),
    ("nmpc", 0.0037, 0.0048),
];

#[test]
fn the_helix_on_the_rigid_body_within_each_contenders_stated_bound() {
    for c in contenders::defaults() {
        let (_, measured, bound) = HELIX_RMSE.iter().find(|(l, _, _)| *l == c.label).copied().unwrap();
        let mut sc = Scenario::paper_default();
        sc.plant.model = PlantKind::RigidBody;
        sc.controller = c.config(sc.control_period_s);
        let r = fly(&sc);
        assert!(!r.flight.outcome.diverged(), "{}: {}", c.label, r.flight.outcome);
        let rmse = r.metrics.worst_rmse_after_settle_m();
        assert!(rmse < bound, "{}: RMSE after t_s {rmse} m (measured {measured}, bound {bound})", c.label);
    }
}

#[test]
fn no_command_outside_the_actuator_limits_reaches_the_plant() {
    let limits = Actuation { max_thrust_n: 12.0, max_tau_phi_n: 1.0, max_tau_theta_n: 1.0, max_tau_psi_nm: 0.05 };
    for c in contenders::defaults() {
        for plant in PLANTS {
            let mut sc = Scenario::paper_default();
            sc.plant.model = plant;
            sc.duration_s = 20.0;
            sc.disturbance = Disturbance { actuation: Some(limits), ..Disturbance::paper() };
            sc.controller = c.config(sc.control_period_s);
            let r = fly(&sc);
            let rp = sc.plant.rigid_body.rotor;
            for s in &r.flight.log.samples {
                let u = s.command;
                assert!(u.thrust_n >= 0.0 && u.thrust_n <= limits.max_thrust_n, "{}: {u:?}", c.label);
                assert!(u.tau_phi_n.abs() <= 1.0 && u.tau_theta_n.abs() <= 1.0 && u.tau_psi_nm.abs() <= 0.05);
                if let Some(w) = s.rotor_speeds_radps {
                    assert!(
                        w.iter().all(|w| *w >= rp.min_speed_radps && *w <= rp.max_speed_radps),
                        "{}: {w:?}",
                        c.label
                    );
                }
            }
        }
    }
}

#[test]
fn starting_on_the_reference_removes_the_initial_transient() {
    let src =
        std::fs::read_to_string(format!("{}/../../examples/rigid_figure_eight_se3.toml", env!("CARGO_MANIFEST_DIR")))
            .unwrap();
    let sc = Scenario::from_toml_str(&src).unwrap();
    assert_eq!(sc.initial, Initial::OnReference);
    let r = fly(&sc);
    assert!(!r.flight.outcome.diverged());
    let s0 = &r.flight.log.samples[0];
    for i in 0..3 {
        assert!((s0.state.position_m[i] - s0.reference.pos[0][i]).abs() < 1e-12);
        assert!((s0.state.velocity_mps[i] - s0.reference.pos[1][i]).abs() < 1e-12);
    }
    // The attitude points the thrust along the reference's a + g e3 at t = 0.
    let q = s0.state.attitude();
    let want = (nalgebra::Vector3::from(s0.reference.pos[2])
        + nalgebra::Vector3::new(0.0, 0.0, sc.vehicle.gravity_mps2))
    .normalize();
    assert!((q * nalgebra::Vector3::z() - want).norm() < 1e-12);
    // Without a transient, the whole flight stays within 2 cm (measured 1.7 cm, all drag).
    let worst = r.metrics.tracking.position().iter().map(|c| c.whole.max_abs).fold(0.0, f64::max);
    assert!(worst < 0.02, "max error {worst} m");
    // The same flight from rest at the first reference point starts 1.5 m/s off: far larger.
    let mut rest = sc.clone();
    rest.initial = Initial::at_rest(s0.reference.pos[0]);
    let r2 = fly(&rest);
    let worst2 = r2.metrics.tracking.position().iter().map(|c| c.whole.max_abs).fold(0.0, f64::max);
    assert!(worst2 > 5.0 * worst, "from rest {worst2} m vs on the reference {worst} m");
}
