//! docs/scenario.md documents every key a scenario has, and nothing else: every key of scenarios
//! covering every variant (controllers, switching laws, trajectories, solvers, every disturbance
//! entry) is in its tables, and every key in its tables is one of them.

use rotorlab::control::*;
use rotorlab::disturbance::*;
use rotorlab::ode::SolverConfig;
use rotorlab::scenario::{Initial, OutputConfig, Scenario};
use rotorlab::trajectory::TrajectoryConfig;
use std::collections::BTreeSet;

fn flatten(prefix: &str, v: &toml::Value, out: &mut BTreeSet<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let p = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                flatten(&p, x, out);
            }
        }
        toml::Value::Array(a) if a.first().is_some_and(|x| x.is_table()) => {
            for x in a {
                flatten(&format!("{prefix}[]"), x, out);
            }
        }
        _ => {
            out.insert(prefix.to_string());
        }
    }
}

fn variants() -> Vec<Scenario> {
    let base = Scenario::paper_default();
    let mut v = Vec::new();
    let controllers = vec![
        ControllerConfig::Backstepping(BacksteppingConfig {
            nominal: Some(base.vehicle),
            name: Some("x".into()),
            ..BacksteppingConfig::with_switching(SwitchingConfig::Sat { boundary: [0.1; 4] })
        }),
        ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Fuzzy {
            boundary: [0.1; 4],
            rate_scale_s: Some([0.001; 4]),
            rate_fraction: None,
            system: Some("my.fis".into()),
            rate_filter_s: 0.0,
        })),
        ControllerConfig::Pid(PidConfig {
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            loop_rates_hz: Some(rotorlab::control::pid::LoopRates::PX4),
            ..PidConfig::default()
        }),
        ControllerConfig::Se3(Se3Config {
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            loop_rates_hz: Some(rotorlab::control::pid::LoopRates::CRAZYFLIE),
            ..Se3Config::default()
        }),
        ControllerConfig::SlidingMode(SlidingModeConfig {
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            ..SlidingModeConfig::default()
        }),
        ControllerConfig::Lqr(rotorlab::control::lqr::LqrConfig {
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            ..Default::default()
        }),
        ControllerConfig::Indi(rotorlab::control::IndiConfig {
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            actuator_time_constant_s: Some(0.02),
            loop_rates_hz: Some(rotorlab::control::pid::LoopRates::PX4),
            ..Default::default()
        }),
        ControllerConfig::Nmpc(rotorlab::control::nmpc::NmpcConfig {
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            ..Default::default()
        }),
        ControllerConfig::External(rotorlab::control::ExternalConfig {
            controller: "x".into(),
            name: Some("x".into()),
            nominal: Some(base.vehicle),
            params: toml::from_str("KEY = 1.0").expect("a table"),
        }),
    ];
    let trajectories = vec![
        TrajectoryConfig::Hover { position_m: [0.0; 3], yaw_rad: 0.0 },
        TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 0.5, altitude_m: 1.0 },
        TrajectoryConfig::FigureEight { amplitude_m: 1.0, angular_rate_radps: 0.5, altitude_m: 1.0 },
        TrajectoryConfig::Lissajous {
            amplitude_m: [1.0; 3],
            angular_rate_radps: [0.5; 3],
            phase_rad: [0.0; 3],
            center_m: [0.0; 3],
        },
        TrajectoryConfig::Waypoints(rotorlab::trajectory::min_snap::WaypointsConfig {
            points_m: vec![[0.0; 3], [1.0; 3]],
            times_s: Some(vec![0.0, 2.0]),
            mean_speed_mps: 1.0,
            max_speed_mps: Some(1.0),
            max_accel_mps2: Some(1.0),
            corridor_m: Some(0.1),
        }),
        TrajectoryConfig::Csv(rotorlab::trajectory::spline::CsvConfig {
            file: "path.csv".into(),
            data: None,
            knot_spacing_s: Some(0.05),
            smoothing: 1e-4,
        }),
        TrajectoryConfig::Csv(rotorlab::trajectory::spline::CsvConfig {
            file: String::new(),
            data: Some("t,x,y,z\n0,0,0,1\n".into()),
            knot_spacing_s: None,
            smoothing: 1e-4,
        }),
    ];
    let mut d = Disturbance::paper();
    d.sine[0].end_s = Some(5.0);
    d.wind = vec![
        WindConfig::Constant { velocity_mps: [1.0, 0.0, 0.0], start_s: 0.0, end_s: Some(2.0) },
        WindConfig::Ramp { velocity_mps: [1.0, 0.0, 0.0], start_s: 0.0, ramp_s: 1.0 },
        WindConfig::Gust { peak_mps: [1.0, 0.0, 0.0], start_s: 0.0, length_s: 1.0 },
        WindConfig::Dryden { mean_mps: [1.0, 0.0, 0.0], w20_mps: 1.0, altitude_m: 10.0, start_s: 0.0 },
    ];
    d.payload =
        vec![PayloadChange { time_s: 1.0, mass_fraction: 0.1, inertia_fraction: Some(0.1), com_offset_m: [0.0; 3] }];
    d.rotor_loss = vec![RotorLoss { rotor: 1, effectiveness: 0.9, time_s: 1.0 }];
    d.mismatch = Some(Mismatch::default());
    d.sensing = Some(Sensing::default());
    d.actuation = Some(Actuation::default());
    let mut full = base.clone();
    full.disturbance = d;
    full.solver = SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 };
    full.output = OutputConfig { dir: Some("out/x".into()), every: 1, log_every: 2 };
    full.computation_delay_s = 0.002;
    v.push(full);
    v.push(base.clone());
    let mut preset = base.clone();
    preset.vehicle.preset = Some(rotorlab::vehicle::Preset::Crazyflie);
    preset.plant.rigid_body.frame = rotorlab::plant::Frame::X;
    preset.plant.rigid_body.rotor_offsets_m = Some([0.1, 0.1]);
    preset.plant.rigid_body.rotor.thrust_constant_ns2 = Some(1e-8);
    preset.plant.rigid_body.rotor.torque_constant_nms2 = Some(1e-10);
    v.push(preset);
    // Every sensor with every key written, under each estimator with every key written.
    let all: rotorlab::sensors::SensorsConfig = toml::from_str(
        "[imu]\npreset = \"bmi088\"\nrate_hz = 1000.0\nlowpass_hz = 100.0\n\
         [imu.gyro]\nnoise_density = 1.0\nbias_random_walk = 1.0\nbias_instability = 1.0\nbias_correlation_s = 1.0\nturn_on_bias = 1.0\nscale_factor = 0.1\n\
         [imu.accel]\nnoise_density = 1.0\nbias_random_walk = 1.0\nbias_instability = 1.0\nbias_correlation_s = 1.0\nturn_on_bias = 1.0\nscale_factor = 0.1\n\
         [position]\npreset = \"mocap\"\nrate_hz = 100.0\nlatency_s = 0.0\nposition_noise_m = [0.0, 0.0, 0.0]\nvelocity_noise_mps = [0.0, 0.0, 0.0]\n\
         [baro]\nrate_hz = 50.0\nnoise_m = 0.1\noffset_m = 0.0\n\
         [mag]\nrate_hz = 50.0\nnoise = 0.01\ninclination_rad = 1.0\n\
         [rotor_speed]\nrate_hz = 1000.0\nnoise_radps = 0.0\n",
    )
    .expect("every sensor key");
    for est in [
        "kind = \"mahony\"\nkp = 1.0\nki = 0.0\naccel_gate = 0.1\nmag_weight = 1.0\naccel_noise_density = 1.0\n",
        "kind = \"ekf\"\ngyro_noise_density = 1.0\naccel_noise_density = 1.0\ngyro_bias_random_walk = 1.0\n\
         accel_bias_random_walk = 1.0\nposition_noise_m = [1.0, 1.0, 1.0]\nvelocity_noise_mps = [1.0, 1.0, 1.0]\n\
         baro_noise_m = 1.0\nheading_noise_rad = 1.0\ninitial_position_sd_m = 0.01\ninitial_velocity_sd_mps = 0.01\n\
         initial_attitude_sd_rad = 0.01\ninitial_gyro_bias_sd_radps = 0.01\ninitial_accel_bias_sd_mps2 = 0.01\n",
    ] {
        let mut s = base.clone();
        s.sensors = Some(all);
        s.estimator = Some(toml::from_str(est).expect("every estimator key"));
        v.push(s);
    }
    let mut effects = base.clone();
    effects.plant.rigid_body.battery = Some(rotorlab::plant::BatteryParams {
        pack: Some(rotorlab::plant::battery::BatteryPack::Crazyflie250mah1s),
        ..Default::default()
    });
    effects.plant.rigid_body.ground_effect = Some(rotorlab::plant::GroundEffect::default());
    effects.plant.rigid_body.rotor_drag = Some(rotorlab::plant::RotorDrag::default());
    v.push(effects);
    for y in [
        rotorlab::trajectory::YawConfig::Constant { yaw_rad: 0.0 },
        rotorlab::trajectory::YawConfig::Rate { start_rad: 0.0, rate_radps: 0.1 },
        rotorlab::trajectory::YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.0 },
    ] {
        let mut s = base.clone();
        s.yaw = Some(y);
        v.push(s);
    }
    for c in controllers {
        let mut s = base.clone();
        s.controller = c;
        v.push(s);
    }
    for t in trajectories {
        let mut s = base.clone();
        s.trajectory = t;
        s.initial = Initial::OnReference;
        v.push(s);
    }
    v
}

fn parsed_keys() -> BTreeSet<String> {
    let mut keys = BTreeSet::new();
    for s in variants() {
        let v = toml::Value::try_from(&s).unwrap();
        flatten("", &v, &mut keys);
    }
    keys
}

fn documented_keys() -> BTreeSet<String> {
    let doc = include_str!("../../../docs/scenario.md");
    doc.lines().filter_map(|l| l.strip_prefix("| `")).filter_map(|l| l.split('`').next()).map(str::to_string).collect()
}

#[test]
fn every_key_is_documented_and_every_documented_key_exists() {
    let parsed = parsed_keys();
    let documented = documented_keys();
    let undocumented: Vec<&String> = parsed.difference(&documented).collect();
    let stale: Vec<&String> = documented.difference(&parsed).collect();
    assert!(undocumented.is_empty(), "keys docs/scenario.md does not document: {undocumented:#?}");
    assert!(stale.is_empty(), "keys docs/scenario.md documents that no scenario has: {stale:#?}");
}
