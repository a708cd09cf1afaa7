//! The loop and its parts, each with its workload stated. `cargo bench -p rotorlab --bench flight`.
//!
//! - `controller_update`: one control update of each contender (the scenario's gains) on 1,000
//!   states and references recorded along the first second of a BSC flight of the paper helix,
//!   rigid body; per call = median / 1000.
//! - `bsc_update_1000_four_controllers`: four BSC controllers (k5 varied) on those 1,000 samples,
//!   one after another or side by side (`control::update_lanes`); per update = median / 4000.
//! - `plant_step`: one control period (1 ms) of each plant and solver with a hover command held.
//! - `rigid_step_1000_four_bodies`: 1,000 periods of four rigid bodies, one after another or side
//!   by side in lanes.
//! - `fly_helix_100s`: a whole 100 s flight of the paper helix at 1 ms (100,001 samples), BSC and
//!   FBSC on each plant, logging every sample as `rotorlab run` does (and the streaming metrics),
//!   and with the log off (metrics only, as the campaigns fly).
//! - `fly_helix_100s_dopri5`: the same BSC flight with Dormand-Prince (rtol 1e-6, atol 1e-9).
//! - `fly_helix_100s_effects`: the rigid-body BSC flight, log off, plain or with the battery,
//!   ground effect and rotor drag on.
//! - `metrics_compute_100001_samples`: `metrics::compute` on a finished rigid-body log;
//!   `metrics_finish_100001_samples`: only what is left after a flight that streamed them.
//! - `fly_helix_100s_sensed`: the rigid-body SE(3) helix on the truth, with a BMI088 and motion
//!   capture sampled (controller on the truth), and through Mahony or the EKF.

use rotorlab::control::{BacksteppingConfig, ControllerConfig, SwitchingConfig};
use rotorlab::ode::SolverConfig;
use rotorlab::plant::Plant;
use rotorlab::scenario::PlantKind;
use rotorlab::state::{Command, VehicleState};
use rotorlab::trajectory::{Reference, Trajectory};
use rotorlab::{fly_scenario, fly_scenario_logging, Logging, Scenario};

fn main() {
    divan::main();
}

fn scenario(plant: PlantKind) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.plant.model = plant;
    sc
}

fn fbsc() -> ControllerConfig {
    ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Fuzzy {
        boundary: rotorlab::control::backstepping::default_boundary(),
        rate_scale_s: None,
        rate_fraction: None,
        system: None,
        rate_filter_s: 0.0,
    }))
}

fn contender(name: &str) -> ControllerConfig {
    use rotorlab::control::*;
    match name {
        "bsc" => ControllerConfig::default(),
        "bsc_sat" => ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Sat {
            boundary: backstepping::default_boundary(),
        })),
        "fbsc" => fbsc(),
        "pid" => ControllerConfig::Pid(PidConfig::default()),
        "se3" => ControllerConfig::Se3(Se3Config::default()),
        "smc" => ControllerConfig::SlidingMode(SlidingModeConfig::default()),
        "lqr" => ControllerConfig::Lqr(lqr::LqrConfig::default()),
        "indi" => ControllerConfig::Indi(IndiConfig::default()),
        "nmpc" => ControllerConfig::Nmpc(nmpc::NmpcConfig::default()),
        _ => ControllerConfig::SlidingMode(SlidingModeConfig {
            law: SlidingLaw::SuperTwisting,
            ..SlidingModeConfig::default()
        }),
    }
}

/// 1,000 (state, reference) pairs along the first second of a BSC flight on the rigid body.
fn recorded() -> Vec<(f64, VehicleState, Reference)> {
    let mut sc = scenario(PlantKind::RigidBody);
    sc.duration_s = 1.0;
    sc.metrics.settle_time_s = 0.5;
    let r = fly_scenario(&sc).unwrap();
    let tr = sc.build_trajectory().unwrap();
    r.flight.log.samples.iter().take(1000).map(|s| (s.t, s.state, tr.reference(s.t))).collect()
}

#[divan::bench(args = ["bsc", "bsc_sat", "fbsc", "pid", "se3", "smc", "stsmc", "lqr", "indi", "nmpc"], sample_count = 50)]
fn controller_update_1000(b: divan::Bencher, name: &str) {
    let sc = Scenario::paper_default();
    let data = recorded();
    // A new controller for each pass (built outside the timing): a pass is the first second of
    // a flight, so a controller that acts on its own clock (NMPC's solves every 20 ms) does
    // what it does in flight, not what it does when t runs backwards.
    b.with_inputs(|| contender(name).build(sc.vehicle).unwrap()).bench_local_values(|mut c| {
        let mut acc = 0.0;
        for (t, s, r) in &data {
            acc += c.update(*t, 1e-3, s, r).thrust_n;
        }
        acc
    });
}

/// Four BSC controllers (k5 varied 0.154-0.184) over the same 1,000 recorded (state, reference)
/// pairs: one after another (`Controller::update`) or side by side (`control::update_lanes`, the
/// lateral chains in lanes; the same numbers). Per controller-update = median / 4,000.
#[divan::bench(args = ["alone", "lanes"], sample_count = 50)]
fn bsc_update_1000_four_controllers(b: divan::Bencher, how: &str) {
    let sc = Scenario::paper_default();
    let data = recorded();
    let mut cs: [Box<dyn rotorlab::control::Controller>; 4] = std::array::from_fn(|l| {
        let mut cfg = BacksteppingConfig::bsc();
        cfg.gains.k5 += 0.01 * l as f64;
        ControllerConfig::Backstepping(cfg).build(sc.vehicle).unwrap()
    });
    b.bench_local(|| {
        let mut acc = 0.0;
        for (t, s, r) in &data {
            if how == "lanes" {
                let out = rotorlab::control::update_lanes(&mut cs, *t, 1e-3, [Some(s); 4], r);
                acc += out.iter().flatten().map(|c| c.thrust_n).sum::<f64>();
            } else {
                acc += cs.iter_mut().map(|c| c.update(*t, 1e-3, s, r).thrust_n).sum::<f64>();
            }
        }
        acc
    });
}

#[divan::bench(args = ["paper_rk4", "paper_dopri5", "rigid_rk4", "rigid_dopri5"], sample_count = 50)]
fn plant_step_1000(b: divan::Bencher, which: &str) {
    let mut sc = Scenario::paper_default();
    sc.plant.model = if which.starts_with("paper") { PlantKind::Paper } else { PlantKind::RigidBody };
    if which.ends_with("dopri5") {
        sc.solver = SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 };
    }
    let tr = sc.build_trajectory().unwrap();
    let cmd = Command::hover(sc.vehicle.weight_n());
    b.bench_local(|| {
        let mut p: Box<dyn Plant> = rotorlab::run::build_plant(&sc, &tr);
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            p.advance(t, t + 1e-3, &cmd, &()).unwrap();
        }
        p.state().position_m[2]
    });
}

/// Four rigid bodies (masses 0.78-0.84 kg) for 1,000 control periods with a hover command held:
/// one after another (`Plant::advance`) or side by side in lanes (`LanePlant::advance_lanes`, the
/// same numbers). Per body-step = median / 4,000.
#[divan::bench(args = ["alone", "lanes"], sample_count = 50)]
fn rigid_step_1000_four_bodies(b: divan::Bencher, how: &str) {
    use rotorlab::plant::{LanePlant, Loads, RigidBody};
    let sc = scenario(PlantKind::RigidBody);
    let tr = sc.build_trajectory().unwrap();
    let bodies: [RigidBody; 4] = std::array::from_fn(|l| {
        let mut v = sc.vehicle;
        v.mass_kg = 0.78 + 0.02 * l as f64;
        RigidBody::new(v, sc.plant.rigid_body, sc.initial_state(&tr), sc.solver)
    });
    let cmd = [Command::hover(sc.vehicle.weight_n()); 4];
    let calm: [&dyn Loads; 4] = [&(); 4];
    b.bench_local(|| {
        let mut p = bodies.clone();
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            if how == "lanes" {
                let r = RigidBody::advance_lanes(&mut p, t, t + 1e-3, &cmd, calm, [true; 4]);
                assert!(r.iter().all(Result::is_ok));
            } else {
                for (body, c) in p.iter_mut().zip(&cmd) {
                    body.advance(t, t + 1e-3, c, &()).unwrap();
                }
            }
        }
        p.iter().map(|b| b.state().position_m[2]).sum::<f64>()
    });
}

#[divan::bench(args = [
    "paper bsc log", "paper bsc nolog", "paper fbsc log", "paper fbsc nolog",
    "rigid bsc log", "rigid bsc nolog", "rigid fbsc log", "rigid fbsc nolog",
], sample_count = 10)]
fn fly_helix_100s(which: &str) -> f64 {
    let w: Vec<&str> = which.split(' ').collect();
    let mut sc = scenario(if w[0] == "paper" { PlantKind::Paper } else { PlantKind::RigidBody });
    sc.controller = contender(w[1]);
    let logging = if w[2] == "log" { Logging::Scenario } else { Logging::Off };
    fly_scenario_logging(&sc, logging).unwrap().metrics.iae_xyz()
}

/// The rigid-body BSC helix of `fly_helix_100s` (log off), plain or with a 3S battery
/// (`plant::battery`: 2.2 A h, R0 + one RC pair, 900 rpm/V, 11-bit ESCs at 400 Hz), ground effect
/// and rotor drag with flapping on: what the three effects cost a flight.
#[divan::bench(args = ["plain", "battery_aero"], sample_count = 30)]
fn fly_helix_100s_effects(which: &str) -> f64 {
    let mut sc = scenario(PlantKind::RigidBody);
    if which == "battery_aero" {
        let rb = &mut sc.plant.rigid_body;
        rb.battery = Some(rotorlab::plant::BatteryParams {
            cells: 3,
            capacity_ah: 2.2,
            r0_ohm: 0.02,
            r1_ohm: 0.01,
            c1_f: 2000.0,
            kv_rpm_per_v: 900.0,
            esc_bits: 11,
            esc_update_period_s: 0.0025,
            ..Default::default()
        });
        rb.ground_effect = Some(rotorlab::plant::GroundEffect::default());
        rb.rotor_drag = Some(rotorlab::plant::RotorDrag { k_d: 1.19e-4, k_z: 2.32e-4, k_flap: 1e-6 });
        sc.validate().unwrap();
    }
    fly_scenario_logging(&sc, Logging::Off).unwrap().metrics.iae_xyz()
}

#[divan::bench(args = [PlantKind::Paper, PlantKind::RigidBody], sample_count = 10)]
fn fly_helix_100s_dopri5(plant: PlantKind) -> f64 {
    let mut sc = scenario(plant);
    sc.solver = SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 };
    fly_scenario(&sc).unwrap().metrics.iae_xyz()
}

#[divan::bench(sample_count = 20)]
fn metrics_compute_100001_samples(b: divan::Bencher) {
    let sc = scenario(PlantKind::RigidBody);
    let r = fly_scenario(&sc).unwrap();
    let cfg = rotorlab::run::metrics_config(&sc);
    b.bench(|| rotorlab::metrics::compute(&r.flight.log, &cfg));
}

/// What a flight pays after landing now that the sums are streamed: the four spectra and the
/// assembly (`MetricsAccumulator::finish` on 100,001 folded-in samples).
#[divan::bench(sample_count = 20)]
fn metrics_finish_100001_samples(b: divan::Bencher) {
    let sc = scenario(PlantKind::RigidBody);
    let r = fly_scenario(&sc).unwrap();
    let cfg = rotorlab::run::metrics_config(&sc);
    let mut acc = rotorlab::metrics::MetricsAccumulator::new(&cfg, sc.control_period_s, r.flight.log.samples.len());
    for s in &r.flight.log.samples {
        acc.push(s);
    }
    b.bench(|| acc.finish());
}

/// The 100 s helix under the paper's disturbance (1.5 sin t on the four channels) and, on the
/// rigid body, a 3 m/s wind with Dryden turbulence: BSC, log off. The loads are evaluated per
/// integrator stage.
#[divan::bench(args = [PlantKind::Paper, PlantKind::RigidBody], sample_count = 10)]
fn fly_helix_100s_disturbed(plant: PlantKind) -> f64 {
    let mut sc = scenario(plant);
    sc.disturbance = rotorlab::disturbance::Disturbance::paper();
    if plant == PlantKind::RigidBody {
        sc.disturbance.wind = vec![rotorlab::disturbance::WindConfig::Dryden {
            mean_mps: [3.0, 0.0, 0.0],
            w20_mps: 3.0,
            altitude_m: 10.0,
            start_s: 0.0,
        }];
    }
    fly_scenario_logging(&sc, Logging::Off).unwrap().metrics.iae_xyz()
}

/// The 100 s helix on the rigid body, SE(3), log off: on the truth, on a BMI088 and motion
/// capture with the controller reading the truth (the sensors' cost alone), and through each
/// estimator (sensors + Mahony, sensors + EKF).
#[divan::bench(args = ["truth", "sensors", "mahony", "ekf"], sample_count = 10)]
fn fly_helix_100s_sensed(how: &str) -> f64 {
    use rotorlab::estimator::{EkfConfig, EstimatorConfig, MahonyConfig};
    use rotorlab::sensors::{ImuConfig, ImuPreset, PositionPreset, PositionSensorConfig, SensorsConfig};
    let mut sc = scenario(PlantKind::RigidBody);
    sc.controller = contender("se3");
    let sensors = SensorsConfig {
        imu: Some(ImuConfig { preset: Some(ImuPreset::Bmi088), ..ImuConfig::default() }),
        position: Some(PositionSensorConfig { preset: Some(PositionPreset::Mocap), ..Default::default() }),
        ..SensorsConfig::default()
    };
    match how {
        "truth" => {}
        "sensors" => sc.sensors = Some(sensors),
        "mahony" => {
            (sc.sensors, sc.estimator) = (Some(sensors), Some(EstimatorConfig::Mahony(MahonyConfig::default())))
        }
        _ => (sc.sensors, sc.estimator) = (Some(sensors), Some(EstimatorConfig::Ekf(EkfConfig::default()))),
    }
    fly_scenario_logging(&sc, Logging::Off).unwrap().metrics.iae_xyz()
}
