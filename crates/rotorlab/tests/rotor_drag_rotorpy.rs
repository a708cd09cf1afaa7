//! Rotor drag and blade flapping against RotorPy (`tools/crosscheck/rotor_drag_rotorpy.py`):
//! RotorPy 3.0.0's `Multirotor` with `aero = True` flown open loop, rotorlab's rigid body with
//! `[plant.rigid_body.rotor_drag]` on the same vehicle and rotor speed commands. Held within
//! 1e-9 (m, m/s, quaternion components, rad/s) over the 2 s of the golden file: RotorPy
//! integrates each 1 ms step by RK45 at rtol 1e-10, rotorlab by RK4 at 0.1 ms, so what remains
//! is the two integrators' error (measured 1.1e-12 when written; the test prints it).

use rotorlab::ode::SolverConfig;
use rotorlab::plant::{Plant, RigidBody, RigidBodyParams, RotorDrag, RotorParams, VehicleState};
use rotorlab::vehicle::VehicleParams;

const GOLDEN: &str = include_str!("golden/rotor_drag_rotorpy.csv");

fn body(rotor_drag: Option<RotorDrag>) -> RigidBody {
    let v = VehicleParams { gravity_mps2: 9.81, ..VehicleParams::default() };
    let params = RigidBodyParams {
        drag_coeffs_nspm: [0.0; 3],
        rotor: RotorParams { rotor_inertia_kgm2: 0.0, ..RotorParams::default() },
        rotor_drag,
        ..RigidBodyParams::default()
    };
    params.validate(&v).unwrap();
    // Level, moving, rotors at hover speed; the body rates set as the script's.
    let start = VehicleState { velocity_mps: [3.0, -2.0, 0.5], ..VehicleState::at_rest([0.0, 0.0, 10.0]) };
    let mut rb = RigidBody::new(v, params, start, SolverConfig::Rk4 { step_s: 1e-4 });
    rb.set_body_rates([0.2, -0.1, 0.3]);
    rb
}

fn commands(w_hover: f64, t: f64) -> [f64; 4] {
    let (freq, phase) = ([1.0, 1.3, 0.7, 1.9], [0.0, 1.0, 2.0, 3.0]);
    std::array::from_fn(|i| w_hover * (1.0 + 0.02 * (std::f64::consts::TAU * freq[i] * t + phase[i]).sin()))
}

/// The largest difference from the golden rows over the flight, for these rotor drag settings.
fn worst(rotor_drag: Option<RotorDrag>) -> f64 {
    let mut rb = body(rotor_drag);
    let w_hover = rb.rotor_speeds()[0];
    let rows: Vec<Vec<f64>> =
        GOLDEN.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().expect("a number")).collect()).collect();
    assert_eq!(rows.len(), 201);
    let mut worst: f64 = 0.0;
    let mut k = 0;
    for row in &rows {
        let target = (row[0] * 1000.0).round() as usize;
        while k < target {
            let t = k as f64 * 1e-3;
            rb.advance_with_speed_commands(t, t + 1e-3, commands(w_hover, t), &()).unwrap();
            k += 1;
        }
        let s = rb.state();
        let q = rb.attitude();
        let w = rb.body_rates();
        let ours = [
            s.position_m[0],
            s.position_m[1],
            s.position_m[2],
            s.velocity_mps[0],
            s.velocity_mps[1],
            s.velocity_mps[2],
            q.w,
            q.i,
            q.j,
            q.k,
            w.x,
            w.y,
            w.z,
        ];
        for (a, b) in ours.iter().zip(&row[1..]) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

#[test]
fn rotor_drag_and_flapping_agree_with_rotorpy() {
    let on = worst(Some(RotorDrag { k_d: 1.19e-4, k_z: 2.32e-4, k_flap: 2e-6 }));
    eprintln!("largest difference from RotorPy: {on:e}");
    assert!(on < 1e-9, "largest difference {on}");
    // Without the rotor aerodynamics the same commands fly elsewhere: the file is sensitive.
    let off = worst(None);
    eprintln!("without rotor drag: {off:e}");
    assert!(off > 1e-2, "without rotor drag only {off} away");
    let no_flap = worst(Some(RotorDrag { k_d: 1.19e-4, k_z: 2.32e-4, k_flap: 0.0 }));
    eprintln!("without flapping: {no_flap:e}");
    assert!(no_flap > 1e-3, "without flapping only {no_flap} away");
}
