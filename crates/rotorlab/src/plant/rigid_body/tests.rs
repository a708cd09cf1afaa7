//! The rigid body against nalgebra's formulas, analytic cases and its lanes.

use super::interval::*;
use super::*;
use crate::lanes::{Lane, Lanes, Real};
use crate::plant::battery::BatteryParams;
use crate::plant::rotor::{Frame, RotorParams, SPIN};
use crate::plant::PaperModel;
use crate::plant::{LanePlant, Plant};
use serde::Deserialize;

/// Loads that give a payload and rotor effectiveness, nothing else.
struct Held(Payload, [f64; 4]);

impl Loads for Held {
    fn payload(&self) -> Payload {
        self.0
    }
    fn rotor_effectiveness(&self) -> [f64; 4] {
        self.1
    }
}

/// The interval a body keeps is the one `Interval::of` builds from it now, whatever the
/// loads did since: payloads and rotor faults that come and go, a -0.0 effectiveness where a
/// 0.0 was, a NaN, the same loads twice (no rebuild, nothing stale).
#[test]
fn the_kept_interval_is_the_one_built_fresh() {
    let v = VehicleParams::default();
    let params = RigidBodyParams { products_of_inertia: [1e-4, -2e-4, 3e-5], ..RigidBodyParams::default() };
    let mut rb = RigidBody::new(v, params, VehicleState::default(), SolverConfig::default());
    let heavy = Payload { mass_scale: 1.3, inertia_scale: 1.2, com_offset_m: [0.01, -0.02, 0.005] };
    let nan = Payload { mass_scale: f64::NAN, ..Payload::default() };
    let loads = [
        Held(Payload::default(), [1.0; 4]),
        Held(heavy, [1.0; 4]),
        Held(heavy, [1.0; 4]),
        Held(heavy, [1.0, 0.0, 1.0, 1.0]),
        Held(heavy, [1.0, -0.0, 1.0, 1.0]),
        Held(heavy, [1.0, f64::NAN, 1.0, 1.0]),
        Held(heavy, [1.0, f64::NAN, 1.0, 1.0]),
        Held(Payload::default(), [0.6, 1.0, 1.0, 1.0]),
        Held(nan, [0.6, 1.0, 1.0, 1.0]),
        Held(nan, [0.6, 1.0, 1.0, 1.0]),
        Held(Payload::default(), [1.0; 4]),
    ];
    let fresh = |rb: &RigidBody| format!("{:?}", Interval::of(rb));
    assert_eq!(format!("{:?}", rb.interval), fresh(&rb), "as built");
    for (k, l) in loads.iter().enumerate() {
        let kept = format!("{:?}", rb.begin_loads(l));
        assert_eq!(kept, fresh(&rb), "after loads {k}");
        assert_eq!(rb.eta.map(f64::to_bits), l.1.map(f64::to_bits), "loads {k}");
    }
    // And through whole control periods, alone and in lanes.
    let mut alone = rb.clone();
    let mut lanes = [rb.clone(), rb.clone(), rb.clone(), rb];
    for (k, l) in loads.iter().enumerate() {
        let (t0, t1) = (k as f64 * 1e-3, (k + 1) as f64 * 1e-3);
        let cmd = Command::hover(v.weight_n());
        let _ = alone.advance(t0, t1, &cmd, l);
        let _ = RigidBody::advance_lanes(&mut lanes, t0, t1, &[cmd; 4], [l as &dyn Loads; 4], [true; 4]);
        assert_eq!(format!("{:?}", alone.interval), fresh(&alone), "alone, period {k}");
        for b in &lanes {
            assert_eq!(format!("{:?}", b.interval), fresh(b), "lanes, period {k}");
        }
    }
}

fn none() -> &'static dyn Loads {
    &()
}

#[test]
fn euler_round_trip() {
    for e in [[0.1, -0.2, 0.3], [-0.5, 0.4, -2.0], [0.0, 0.0, 3.0]] {
        let r = [0.3, -0.7, 0.2];
        let q = attitude_from_paper_euler(e);
        let w = body_rates_from_paper(e, r);
        let (e2, r2) = paper_euler(&q, &w);
        for i in 0..3 {
            assert!((e[i] - e2[i]).abs() < 1e-12, "{e:?} {e2:?}");
            assert!((r[i] - r2[i]).abs() < 1e-12, "{r:?} {r2:?}");
        }
    }
}

#[test]
fn thrust_direction_matches_paper_convention() {
    let (phi, theta) = (0.3, -0.2);
    let q = attitude_from_paper_euler([phi, theta, 0.0]);
    let d = q.transform_vector(&Vector3::z());
    let want = Vector3::new(-theta.sin(), theta.cos() * phi.sin(), theta.cos() * phi.cos());
    assert!((d - want).norm() < 1e-14, "{d} vs {want}");
}

/// Bodies tumbling at different rates, read side by side (`states_lanes`: AVX for four, the
/// portable lanes for three and five) and each alone: the same states bit for bit, the same
/// readout caches after (followers rebasing now and then, an inactive lane skipped).
#[test]
fn states_in_lanes_are_each_bodys_state() {
    fn check<const L: usize>() {
        let start = |l: usize| {
            let initial = VehicleState {
                euler_rad: [0.2 * l as f64, -0.1, 0.5 * l as f64],
                ..VehicleState::at_rest([0.0, 0.0, 1.0])
            };
            let mut b = RigidBody::new(
                VehicleParams::default(),
                RigidBodyParams::default(),
                initial,
                SolverConfig::Rk4 { step_s: 1e-3 },
            );
            b.set_body_rates([0.7 + 0.3 * l as f64, -0.4, 2.0 - 0.5 * l as f64]);
            b
        };
        let mut together: [RigidBody; L] = std::array::from_fn(start);
        let alone: [RigidBody; L] = std::array::from_fn(start);
        let mut alone = alone;
        let mut taken = 0;
        for k in 0..4000 {
            let active: [bool; L] = std::array::from_fn(|l| !(l == 1 && k % 3 == 0));
            // An inactive lane's state is left as it was.
            let untouched = VehicleState { position_m: [-7.0, k as f64, 0.5], ..VehicleState::default() };
            let mut got = [untouched; L];
            RigidBody::states_lanes(&together, active, &mut got);
            for l in 0..L {
                if !active[l] {
                    assert_eq!(format!("{:?}", got[l]), format!("{untouched:?}"), "inactive body {l}, step {k}");
                }
                if active[l] {
                    let want = alone[l].state();
                    assert_eq!(format!("{:?}", got[l]), format!("{want:?}"), "body {l} of {L}, step {k}");
                    taken += 1;
                }
                assert_eq!(
                    format!("{:?}", together[l].readout.get()),
                    format!("{:?}", alone[l].readout.get()),
                    "body {l} of {L}, step {k}"
                );
            }
            let t = k as f64 * 1e-3;
            for b in together.iter_mut().chain(alone.iter_mut()) {
                b.advance(t, t + 1e-3, &Command::hover(b.vehicle.weight_n()), none()).unwrap();
            }
        }
        assert!(taken > 3000 * L);
    }
    check::<4>();
    check::<3>();
    check::<5>();
}

/// T_IGE / T_OGE at z/R = 1, 2, 4 is Cheeseman and Bennett's 1 / (1 - (R / 4z)^2): 1.0667,
/// 1.0159, 1.0039, both in the formula and in the body's vertical acceleration at rest
/// (level, rotors at hover speed, no drag), to 1e-12; below z/R = 0.5 the clamp holds 4/3.
#[test]
fn ground_effect_is_cheeseman_and_bennetts() {
    let v = VehicleParams::default();
    let params = RigidBodyParams {
        drag_coeffs_nspm: [0.0; 3],
        ground_effect: Some(GroundEffect::default()),
        ..RigidBodyParams::default()
    };
    let r = params.rotor.aero.radius_m;
    let ge = GroundEffect::default();
    for (z_over_r, want) in [(1.0, 1.0667), (2.0, 1.0159), (4.0, 1.0039), (0.3, 4.0 / 3.0), (-1.0, 4.0 / 3.0)] {
        let ratio = ge.thrust_ratio(z_over_r * r, r);
        assert!((ratio - want).abs() < 5e-5, "z/R {z_over_r}: {ratio} vs {want}");
        let rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, z_over_r * r]), SolverConfig::default());
        let dx = rb.derivative_now([0.0; 3]);
        // At hover speed out of ground effect the thrust is m g: in it, ratio m g.
        let got = (dx[5] + v.gravity_mps2) / v.gravity_mps2;
        assert!((got - ratio).abs() < 1e-12, "z/R {z_over_r}: body {got} vs {ratio}");
    }
    // Far above the ground it is gone.
    assert!((ge.thrust_ratio(100.0 * r, r) - 1.0).abs() < 1e-5);
    // A tilted body: each rotor at its own height, so a roll moment toward the lower side.
    let st = VehicleState { euler_rad: [0.2, 0.0, 0.0], ..VehicleState::at_rest([0.0, 0.0, 0.2]) };
    let rb = RigidBody::new(v, params, st, SolverConfig::default());
    let plain = RigidBody::new(v, RigidBodyParams { ground_effect: None, ..params }, st, SolverConfig::default());
    let (a, b) = (rb.derivative_now([0.0; 3]), plain.derivative_now([0.0; 3]));
    assert!((a[10] - b[10]).abs() > 1e-3, "roll acceleration {} vs {}", a[10], b[10]);
}

/// With every effect that is off by default left off, a flight is the same bits as before
/// they existed; with rotor drag and ground effect on but their coefficients zero and the
/// ground far below, the same numbers to rounding.
#[test]
fn zero_rotor_drag_changes_nothing_and_drag_opposes_the_airspeed() {
    let v = VehicleParams::default();
    let st = VehicleState { velocity_mps: [2.0, -1.0, 0.5], ..VehicleState::at_rest([0.0, 0.0, 100.0]) };
    let plain = RigidBody::new(v, RigidBodyParams::default(), st, SolverConfig::default());
    let zero = RigidBodyParams { rotor_drag: Some(RotorDrag::default()), ..RigidBodyParams::default() };
    let rb = RigidBody::new(v, zero, st, SolverConfig::default());
    let (a, b) = (plain.derivative_now([0.0; 3]), rb.derivative_now([0.0; 3]));
    assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12), "{a:?}\n{b:?}");
    let drag = RigidBodyParams {
        drag_coeffs_nspm: [0.0; 3],
        rotor_drag: Some(RotorDrag { k_d: 1e-4, k_z: 5e-5, k_flap: 0.0 }),
        ..RigidBodyParams::default()
    };
    let rb = RigidBody::new(v, drag, st, SolverConfig::default());
    let dx = rb.derivative_now([0.0; 3]);
    // Level: -4 k_d w (vx, vy) / m in the plane, and -4 k_z w vz / m beside the hover thrust.
    let w = rb.rotor_speeds()[0];
    let want = [-4.0 * 1e-4 * w * 2.0 / v.mass_kg, 4.0 * 1e-4 * w / v.mass_kg, -4.0 * 5e-5 * w * 0.5 / v.mass_kg];
    for i in 0..3 {
        assert!((dx[3 + i] - want[i]).abs() < 1e-9, "axis {i}: {} vs {}", dx[3 + i], want[i]);
    }
}

fn cf_battery() -> BatteryParams {
    let t: toml::Table = toml::from_str(crate::plant::battery::BatteryPack::Crazyflie250mah1s.toml()).unwrap();
    BatteryParams::deserialize(toml::Value::Table(t)).unwrap()
}

fn crazyflie() -> (VehicleParams, RigidBodyParams) {
    let sc = crate::scenario::Scenario::from_toml_str(
        "name = \"cf\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[vehicle]\npreset = \"crazyflie\"\n[plant]\nmodel = \"rigid_body\"",
    )
    .unwrap();
    (sc.vehicle, sc.plant.rigid_body)
}

/// The largest rotor speed falls as the pack drains: at full duty under hover load from
/// soc 1, 0.5, 0.1 and 0, and a flight at a held command spins slower on a drained pack
/// (an uncompensated ESC).
#[test]
fn rotor_max_speed_falls_with_state_of_charge() {
    let (v, rbp) = crazyflie();
    let mut last = f64::INFINITY;
    let mut reached = Vec::new();
    for soc in [1.0, 0.5, 0.1, 0.0] {
        let b = BatteryParams { initial_soc: soc, voltage_compensation: false, ..cf_battery() };
        let params = RigidBodyParams { battery: Some(b), ..rbp };
        params.validate(&v).unwrap();
        let top = RigidBodyParams { rotor: RotorParams { max_speed_radps: 1e5, ..params.rotor }, ..params }
            .available_max_speed_radps(&v);
        assert!(top < last, "soc {soc}: {top} rad/s, not below {last}");
        last = top;
        let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, 10.0]), SolverConfig::default());
        for k in 0..500 {
            rb.advance_with_speed_commands(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, [1516.0; 4], none()).unwrap();
        }
        let r = rb.battery().unwrap();
        assert!(r.voltage_v.is_finite() && r.soc <= soc, "{r:?}");
        reached.push((rb.rotor_speeds()[0], r.voltage_v));
    }
    assert!(reached.windows(2).all(|w| w[1].0 < w[0].0), "{reached:?}");
    // The duty was set for the full pack's 4.2 V: the speed reached is the command scaled by
    // the sagging terminal voltage, within the 8-bit duty step (4.2 V / 255 / Ke = 9.3 rad/s)
    // and the lag's remainder after 0.5 s (e^(-0.5 / 0.072) of it).
    for (w, volts) in &reached {
        assert!((w - 1516.0 * volts / 4.2).abs() < 10.0, "{w} rad/s at {volts} V");
    }
    // With the duty referred to the present terminal voltage (the pack's own setting, as
    // the Crazyflie firmware compensates) the command is reached at any charge within the
    // duty step, until the top speed falls below it.
    for soc in [1.0, 0.5, 0.1] {
        let params = RigidBodyParams { battery: Some(BatteryParams { initial_soc: soc, ..cf_battery() }), ..rbp };
        let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, 10.0]), SolverConfig::default());
        for k in 0..500 {
            rb.advance_with_speed_commands(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, [1516.0; 4], none()).unwrap();
        }
        let w = rb.rotor_speeds()[0];
        let step = rb.battery().unwrap().voltage_v / 255.0 / cf_battery().back_emf_constant();
        assert!((w - 1516.0).abs() < step, "soc {soc}: {w} rad/s, duty step {step} rad/s");
    }
}

#[test]
fn hover_stays_put() {
    let v = VehicleParams::default();
    let p0 = [1.0, 2.0, 3.0];
    let mut rb = RigidBody::new(v, RigidBodyParams::default(), VehicleState::at_rest(p0), SolverConfig::default());
    let cmd = Command::hover(v.weight_n());
    for k in 0..10_000 {
        rb.advance(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, &cmd, none()).unwrap();
    }
    let s = rb.state();
    for (a, b) in s.position_m.iter().zip(p0) {
        assert!((a - b).abs() < 1e-9, "{s:?}");
    }
}

#[test]
fn free_fall_and_constant_thrust_climb_match_closed_forms() {
    let v = VehicleParams::default();
    let params = RigidBodyParams { drag_coeffs_nspm: [0.0; 3], ..RigidBodyParams::default() };
    for factor in [0.0, 1.3] {
        let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0; 3]), SolverConfig::default());
        let w = rb.mixer.speed_for_force(factor * v.weight_n() / 4.0);
        rb.set_rotor_speeds([w; 4]);
        for k in 0..300 {
            rb.advance_with_speed_commands(k as f64 * 0.01, (k + 1) as f64 * 0.01, [w; 4], none()).unwrap();
        }
        let a = (factor - 1.0) * v.gravity_mps2;
        let s = rb.state();
        assert!((s.position_m[2] - 0.5 * a * 9.0).abs() < 1e-9, "{factor}: z {} vs {}", s.position_m[2], 0.5 * a * 9.0);
        assert!((s.velocity_mps[2] - 3.0 * a).abs() < 1e-9);
        assert!(s.position_m[0].abs() < 1e-12 && s.euler_rad.iter().all(|e| e.abs() < 1e-12));
    }
}

#[test]
fn translational_acceleration_matches_paper_model() {
    // Same attitude and thrust, no drag, rotors at the speeds that deliver the command.
    let v = VehicleParams::default();
    let params = RigidBodyParams { drag_coeffs_nspm: [0.0; 3], ..RigidBodyParams::default() };
    for (phi, theta) in [(0.2, -0.1), (-0.3, 0.25), (0.0, 0.4)] {
        let st = VehicleState { euler_rad: [phi, theta, 0.0], ..VehicleState::at_rest([0.0; 3]) };
        let rb = RigidBody::new(v, params, st, SolverConfig::default());
        let cmd = Command { thrust_n: 9.0, ..Command::default() };
        let w = rb.mixer.allocate(&cmd).map(|f| rb.mixer.speed_for_force(f));
        let mut x = rb.x;
        x[ROTORS].copy_from_slice(&w);
        let mut dx = [0.0; N];
        Interval::of(&rb).derivative(&x, &w, [0.0; 4], [0.0; 3], &mut dx);
        let mut xp = [0.0; crate::plant::paper::N];
        xp[3] = phi;
        xp[4] = theta;
        let mut dxp = [0.0; crate::plant::paper::N];
        PaperModel::derivative(&v, &xp, &cmd, [0.0; 4], &mut dxp);
        for i in 0..3 {
            assert!((dx[3 + i] - dxp[6 + i]).abs() < 1e-12, "axis {i}: {} vs {}", dx[3 + i], dxp[6 + i]);
        }
    }
}

#[test]
fn torques_match_paper_model_signs() {
    // A small tau_phi / tau_theta / tau_psi gives the paper model's angular accelerations at rest.
    let v = VehicleParams::default();
    let rb = RigidBody::new(v, RigidBodyParams::default(), VehicleState::at_rest([0.0; 3]), SolverConfig::default());
    let cmd = Command { thrust_n: 8.0, tau_phi_n: 0.3, tau_theta_n: -0.2, tau_psi_nm: 0.01 };
    let w = rb.mixer.allocate(&cmd).map(|f| rb.mixer.speed_for_force(f));
    let mut x = rb.x;
    x[ROTORS].copy_from_slice(&w);
    let mut dx = [0.0; N];
    Interval::of(&rb).derivative(&x, &w, [0.0; 4], [0.0; 3], &mut dx);
    let mut dxp = [0.0; crate::plant::paper::N];
    PaperModel::derivative(&v, &[0.0; 12], &cmd, [0.0; 4], &mut dxp);
    // Paper rates: phi' = -w_x, theta' = -w_y, psi' = w_z at level attitude.
    assert!((-dx[10] - dxp[9]).abs() < 1e-9, "{} {}", -dx[10], dxp[9]);
    assert!((-dx[11] - dxp[10]).abs() < 1e-9);
    assert!((dx[12] - dxp[11]).abs() < 1e-9);
}

#[test]
fn torque_free_tumble_conserves_energy_and_momentum() {
    // Intermediate-axis (Dzhanibekov) tumble, then the same with a full, non-diagonal tensor.
    let v = VehicleParams::new(1.0, 0.2, 9.8, 0.01, 0.02, 0.028).unwrap();
    for products in [[0.0; 3], [0.001, -0.0005, 0.0008]] {
        let params = RigidBodyParams { products_of_inertia: products, ..RigidBodyParams::default() };
        params.validate(&v).unwrap();
        let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0; 3]), SolverConfig::Rk4 { step_s: 2.5e-4 });
        rb.set_rotor_speeds([0.0; 4]);
        rb.set_body_rates([0.05, 3.0, 0.05]);
        let e0 = rb.rotational_energy();
        let l0 = rb.angular_momentum_world();
        let mut min_wy = f64::INFINITY;
        // Free fall too: gravity does not couple into rotation.
        for k in 0..1000 {
            rb.advance_with_speed_commands(k as f64 * 0.01, (k + 1) as f64 * 0.01, [0.0; 4], none()).unwrap();
            min_wy = min_wy.min(rb.body_rates().y);
        }
        let e1 = rb.rotational_energy();
        let l1 = rb.angular_momentum_world();
        assert!(((e1 - e0) / e0).abs() < 1e-9, "energy drift {}", (e1 - e0) / e0);
        assert!((l1 - l0).norm() / l0.norm() < 1e-9, "momentum drift {}", (l1 - l0).norm() / l0.norm());
        if products == [0.0; 3] {
            // It did tumble: the spin about the intermediate axis reverses.
            assert!(min_wy < -2.0, "min w_y {min_wy}");
        }
    }
}

#[test]
fn speed_commands_beyond_the_limit_are_clamped_before_the_lag() {
    // From hover, a 1100 rad/s command on a 1000 rad/s motor must follow the lag toward
    // 1000 rad/s: w(t) = 1000 - (1000 - w0) e^(-t / tau), not toward 1100 clipped afterwards.
    let v = VehicleParams::default();
    let params = RigidBodyParams::default();
    let mut rb = RigidBody::new(v, params, VehicleState::at_rest([0.0, 0.0, 100.0]), SolverConfig::default());
    let w0 = rb.rotor_speeds()[0];
    for k in 0..35 {
        rb.advance_with_speed_commands(k as f64 * 1e-3, (k + 1) as f64 * 1e-3, [1100.0; 4], none()).unwrap();
    }
    let tau = params.rotor.motor_time_constant_s;
    let want = 1000.0 - (1000.0 - w0) * (-0.035 / tau).exp();
    let got = rb.rotor_speeds()[0];
    // RK4 at 1 ms on a 20 ms lag is exact to about 1e-5 rad/s; lagging toward the unclipped
    // 1100 would give 982 rad/s.
    assert!((got - want).abs() < 1e-3, "w(35 ms) = {got}, want {want}");
    assert!(got < 1000.0);
}

/// The derivative as it was written on nalgebra's types (before it ran on lanes too): the
/// oracle the generic one must equal bit for bit.
fn nalgebra_derivative(iv: &Interval, x: &[f64; N], w_cmd: &[f64; 4], delta: [f64; 4], wind: Vector3<f64>) -> [f64; N] {
    let m = |a: &[[f64; 3]; 3]| Matrix3::from_fn(|r, c| a[c][r]);
    let times = |a: &[[f64; 3]; 3], v: &Vector3<f64>| {
        if iv.diagonal {
            Vector3::new(a[0][0] * v.x, a[1][1] * v.y, a[2][2] * v.z)
        } else {
            m(a) * v
        }
    };
    let v = Vector3::from_column_slice(&x[VEL]);
    let [qw, qi, qj, qk] = [0, 1, 2, 3].map(|n| x[QUAT.start + n]);
    let q = UnitQuaternion::new_unchecked(Quaternion::new(qw, qi, qj, qk));
    let w = Vector3::from_column_slice(&x[RATES]);
    let speeds: [f64; 4] = std::array::from_fn(|i| x[ROTORS.start + i]);
    let dspeeds: [f64; 4] = std::array::from_fn(|i| (w_cmd[i] - speeds[i]) * iv.inv_motor_time_constant);
    let forces: [f64; 4] = std::array::from_fn(|i| iv.thrust_per_w2[i] * speeds[i] * speeds[i]);
    let yaw: [f64; 4] = std::array::from_fn(|i| iv.yaw_per_w2[i] * speeds[i] * speeds[i]);
    let thrust = forces[0] + forces[1] + forces[2] + forces[3];
    let drag_yaw = yaw[0] + yaw[1] + yaw[2] + yaw[3];
    let r = iv.com_offset_m;
    let com_moment = Vector3::new(-r[0], -r[1], -r[2]).cross(&Vector3::new(0.0, 0.0, thrust));
    let mixer = Mixer { frame: iv.frame, ..Mixer::new(&RotorParams::default()) };
    let (tau_x, tau_y) = mixer.roll_pitch_torques(&forces, iv.arm_m, iv.offsets_m);
    let tau = Vector3::new(tau_x, tau_y, drag_yaw) + com_moment;
    let jr = iv.rotor_inertia_kgm2;
    let h_rotor = (SPIN[0] * speeds[0] + SPIN[1] * speeds[1] + SPIN[2] * speeds[2] + SPIN[3] * speeds[3]) * jr;
    let dh_rotor = (SPIN[0] * dspeeds[0] + SPIN[1] * dspeeds[1] + SPIN[2] * dspeeds[2] + SPIN[3] * dspeeds[3]) * jr;
    let h = times(&iv.inertia, &w) + Vector3::new(0.0, 0.0, h_rotor);
    let dw = times(&iv.inertia_inv, &(tau - w.cross(&h) - Vector3::new(0.0, 0.0, dh_rotor)))
        + Vector3::new(-delta[1], -delta[2], delta[3]);
    let v_air_body = q.inverse_transform_vector(&(v - wind));
    let d = &iv.drag_coeffs_nspm;
    let drag_body = Vector3::new(-d[0] * v_air_body.x, -d[1] * v_air_body.y, -d[2] * v_air_body.z);
    let f_world = q.transform_vector(&(Vector3::new(0.0, 0.0, thrust) + drag_body));
    let acc = f_world * iv.inv_mass + Vector3::new(0.0, 0.0, -iv.gravity_mps2 + delta[0]);
    let dq = q.quaternion() * Quaternion::new(0.0, w.x, w.y, w.z) * 0.5;
    let mut dx = [0.0; N];
    dx[POS].copy_from_slice(v.as_slice());
    dx[VEL].copy_from_slice(acc.as_slice());
    dx[QUAT].copy_from_slice(&[dq.w, dq.i, dq.j, dq.k]);
    dx[RATES].copy_from_slice(dw.as_slice());
    dx[ROTORS].copy_from_slice(&dspeeds);
    dx
}

/// Where the nalgebra formula's is finite, ours equals it (`==`: the sign of a zero may
/// differ, from its products with zero left out); where that is not finite, neither is ours.
fn same_but_zero_signs(got: &[f64; N], want: &[f64; N]) -> bool {
    got.iter().zip(want).all(|(g, w)| if w.is_finite() { g == w } else { !g.is_finite() })
}

/// The generic derivative is the nalgebra formula's (`same_but_zero_signs`), and in lanes each
/// lane the scalar one's bits, on both frames, with and without products of inertia, a
/// shifted centre of mass, wind, channel disturbances, a weakened rotor, and states from
/// ordinary to extreme (signed zeros, 1e150, infinities).
#[test]
fn the_derivative_is_nalgebras_but_for_the_sign_of_zero() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let v = VehicleParams::default();
    let mut checked = 0;
    for frame in [Frame::Plus, Frame::X] {
        for products in [[0.0; 3], [1e-4, -2e-4, 3e-5]] {
            let params = RigidBodyParams {
                frame,
                products_of_inertia: products,
                rotor_offsets_m: (frame == Frame::X).then_some([0.17, 0.21]),
                ..RigidBodyParams::default()
            };
            let mut rb = RigidBody::new(v, params, VehicleState::default(), SolverConfig::default());
            rb.eta = [1.0, 0.7, 1.0, 0.95];
            rb.payload = Payload { mass_scale: 1.3, inertia_scale: 1.0, com_offset_m: [0.01, -0.02, 0.005] };
            let iv = Interval::of(&rb);
            let mut lanes_in = Vec::new();
            for trial in 0..400 {
                let scale = [1.0, 1e-3, 1e3, 1e150][trial % 4];
                let mut x: [f64; N] = std::array::from_fn(|_| rng.random_range(-1.0..1.0) * scale);
                if trial % 7 == 0 {
                    x[1] = -0.0;
                    x[11] = 0.0;
                }
                if trial % 53 == 0 {
                    x[4] = f64::INFINITY;
                }
                let w_cmd: [f64; 4] = std::array::from_fn(|_| rng.random_range(0.0..900.0));
                let delta: [f64; 4] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
                let wind: [f64; 3] =
                    if trial % 2 == 0 { [0.0; 3] } else { std::array::from_fn(|_| rng.random_range(-5.0..5.0)) };
                let want = nalgebra_derivative(&iv, &x, &w_cmd, delta, Vector3::from(wind));
                let mut got = [0.0; N];
                iv.derivative(&x, &w_cmd, delta, wind, &mut got);
                assert!(
                    same_but_zero_signs(&got, &want),
                    "{frame:?} {products:?} trial {trial}: {x:?}\n{got:?}\n{want:?}"
                );
                lanes_in.push((x, w_cmd, delta, wind));
                checked += 1;
            }
            // Four at a time in lanes: each lane the scalar numbers.
            for c in lanes_in.chunks_exact(4) {
                let ivl = Interval::<Lanes<4>>::gather([&iv; 4]);
                let x: [Lanes<4>; N] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].0[i]));
                let w_cmd: [Lanes<4>; 4] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].1[i]));
                let delta: [Lanes<4>; 4] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].2[i]));
                let wind: [Lanes<4>; 3] = std::array::from_fn(|i| Lanes::from_fn(|l| c[l].3[i]));
                let mut dx = [Lanes::splat(0.0); N];
                ivl.derivative(&x, &w_cmd, delta, wind, &mut dx);
                for (l, lane) in c.iter().enumerate() {
                    let mut got = [0.0; N];
                    iv.derivative(&lane.0, &lane.1, lane.2, lane.3, &mut got);
                    assert_eq!(dx.map(|d| d.0[l].to_bits()), got.map(f64::to_bits), "lane {l}: the scalar bits");
                }
            }
        }
    }
    assert_eq!(checked, 1600);
}
