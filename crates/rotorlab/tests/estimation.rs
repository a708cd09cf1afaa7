//! The estimators against an analytic flight: noise-free sensors are tracked to the bounds of
//! their integration, and with noise the EKF is consistent (its NEES averaged over seeds within
//! the chi-square interval of its dimension).

use nalgebra::Vector3;
use rotorlab::estimator::{Avionics, EkfConfig, EstimatorConfig, MahonyConfig};
use rotorlab::sensors::{ImuConfig, PositionSensorConfig, SensorsConfig};
use rotorlab::state::VehicleState;

const H: f64 = 1e-3;

/// A smooth analytic flight: a 3-D Lissajous path at up to 1.1 m/s and tilts to 0.2 rad with a
/// turning heading (state and its exact derivatives).
fn truth(t: f64) -> VehicleState {
    let (w1, w2) = (0.7, 1.1);
    VehicleState {
        position_m: [1.0 * (w1 * t).sin(), 0.5 * (w2 * t).sin(), 1.0 + 0.3 * (0.5 * t).sin()],
        velocity_mps: [w1 * (w1 * t).cos(), 0.5 * w2 * (w2 * t).cos(), 0.15 * (0.5 * t).cos()],
        euler_rad: [0.2 * (1.3 * t).sin(), 0.15 * (0.9 * t + 1.0).sin(), 0.4 * t],
        euler_rate_radps: [0.26 * (1.3 * t).cos(), 0.135 * (0.9 * t + 1.0).cos(), 0.4],
    }
}

fn avionics(sensors: &SensorsConfig, est: EstimatorConfig, seed: u64) -> Avionics {
    Avionics::new(sensors, &est, H, seed, 9.81)
}

fn ideal_sensors() -> SensorsConfig {
    SensorsConfig {
        imu: Some(ImuConfig::default()),
        position: Some(PositionSensorConfig { rate_hz: Some(100.0), ..Default::default() }),
        ..Default::default()
    }
}

/// Largest errors of the estimate over `secs`: position (m), velocity (m/s), attitude (rad).
fn worst_errors(av: &mut Avionics, secs: f64) -> [f64; 3] {
    let mut worst = [0.0f64; 3];
    for k in 0..=(secs / H) as usize {
        let s = truth(k as f64 * H);
        av.step(k, &s);
        let e = av.estimate().expect("an estimator runs");
        worst[0] = worst[0].max((e.position_m - Vector3::from(s.position_m)).norm());
        worst[1] = worst[1].max((e.velocity_mps - Vector3::from(s.velocity_mps)).norm());
        worst[2] = worst[2].max(e.attitude.angle_to(&s.attitude()));
    }
    worst
}

/// Noise-free sensors. Without fixes (one at t = 0 only) the EKF's attitude and velocity follow
/// the truth to the rounding of 20,000 steps (its prediction integrates the readings' means
/// exactly: measured 2.2e-14 rad, 1.3e-12 m/s) and its position drifts by the trapezoid rule's
/// error alone (6.5e-8 m in 20 s). With fixes at 100 Hz the filter spreads the fixes' view of
/// that drift over its states through their covariances (measured 5.3e-9 m, 8.5e-8 m/s,
/// 9.9e-8 rad). Mahony's attitude is off by what its accelerometer correction makes of the
/// acceleration (the filter's known bias), and exact without that correction.
#[test]
fn noise_free_sensors_are_tracked_to_the_integration_bounds() {
    let mut once = ideal_sensors();
    once.position = Some(PositionSensorConfig { rate_hz: Some(0.01), ..Default::default() });
    let mut av = avionics(&once, EstimatorConfig::Ekf(EkfConfig::default()), 1);
    let [p, v, a] = worst_errors(&mut av, 20.0);
    eprintln!("EKF noise-free, no fixes: position {p:.2e} m, velocity {v:.2e} m/s, attitude {a:.2e} rad");
    assert!(a < 1e-12 && v < 1e-10, "attitude {a:e} velocity {v:e}");
    assert!(p < 2e-7, "position {p:e}");
    assert!(p > 1e-9, "the premise: the trapezoid rule is not exact on this path ({p:e})");

    let mut av = avionics(&ideal_sensors(), EstimatorConfig::Ekf(EkfConfig::default()), 1);
    let [p, v, a] = worst_errors(&mut av, 20.0);
    eprintln!("EKF noise-free, fixes at 100 Hz: position {p:.2e} m, velocity {v:.2e} m/s, attitude {a:.2e} rad");
    assert!(p < 1e-7 && v < 1e-6 && a < 1e-6, "position {p:e} velocity {v:e} attitude {a:e}");

    let mut av = avionics(&ideal_sensors(), EstimatorConfig::Mahony(MahonyConfig::default()), 1);
    let [p, v, a] = worst_errors(&mut av, 20.0);
    eprintln!("Mahony noise-free: position {p:.2e} m, velocity {v:.2e} m/s, attitude {a:.2e} rad");
    // The filter takes the specific force for "up": its error is bounded by the largest angle
    // between the specific force and the vertical on the path (measured 0.053 rad against 0.078).
    let lean = (0..=20_000)
        .map(|k| {
            let t = k as f64 * H;
            let dv = (Vector3::from(truth(t + 1e-4).velocity_mps) - Vector3::from(truth(t - 1e-4).velocity_mps)) / 2e-4;
            (dv + Vector3::new(0.0, 0.0, 9.81)).angle(&Vector3::z())
        })
        .fold(0.0, f64::max);
    eprintln!("largest lean of the specific force {lean:.3} rad");
    assert!(a < lean && a > 0.1 * lean, "attitude {a:e} against the lean {lean:e}");
    assert!(p < 2e-3 && v < 0.05, "position {p:e} velocity {v:e}");
    let mut still =
        avionics(&ideal_sensors(), EstimatorConfig::Mahony(MahonyConfig { kp: 0.0, ki: 0.0, ..Default::default() }), 1);
    let [_, _, a0] = worst_errors(&mut still, 20.0);
    assert!(a0 < 1e-8, "without its accelerometer correction Mahony integrates the gyro exactly: {a0:e}");
}

/// The normalised estimation error squared of (p, v, theta, b_a, b_g), averaged over 40 seeds at
/// t = 10 and 20 s, lies within the two-sided 99 % chi-square interval of 40 x 15 degrees of
/// freedom (the filter's covariance is its error's, Bar-Shalom et al. 2001, section 5.4.2); the
/// sensors' noise is what the filter assumes (white noise, bias random walk, turn-on bias).
#[test]
fn the_ekf_is_consistent_over_seeds() {
    let imu: ImuConfig = toml::from_str(
        "[gyro]\nnoise_density = 2.4e-4\nbias_random_walk = 2e-5\nturn_on_bias = 5e-3\n\
         [accel]\nnoise_density = 1.7e-3\nbias_random_walk = 2e-4\nturn_on_bias = 0.05\n",
    )
    .unwrap();
    let sensors = SensorsConfig {
        imu: Some(imu),
        position: Some(PositionSensorConfig {
            rate_hz: Some(100.0),
            position_noise_m: Some([1e-3; 3]),
            ..Default::default()
        }),
        ..Default::default()
    };
    let runs = 40;
    let checks = [10.0, 20.0];
    let mut nees = vec![0.0; checks.len()];
    for seed in 0..runs {
        let mut av = avionics(&sensors, EstimatorConfig::Ekf(EkfConfig::default()), seed);
        let mut c = 0;
        for k in 0..=(20.0 / H) as usize {
            let s = truth(k as f64 * H);
            av.step(k, &s);
            if c < checks.len() && (k as f64 * H - checks[c]).abs() < 0.5 * H {
                let ekf = av.ekf().expect("the EKF runs");
                let e = ekf.estimate();
                let (ba, bg) = ekf.biases();
                let imu = av.sensors().imu().expect("an IMU");
                let dtheta = (e.attitude.inverse() * s.attitude()).scaled_axis();
                let err: Vec<f64> = (e.position_m - Vector3::from(s.position_m))
                    .iter()
                    .map(|x| -x)
                    .chain((Vector3::from(s.velocity_mps) - e.velocity_mps).iter().copied())
                    .chain(dtheta.iter().copied())
                    .chain((Vector3::from(imu.accel_bias()) - ba).iter().copied())
                    .chain((Vector3::from(imu.gyro_bias()) - bg).iter().copied())
                    .collect();
                let x = nalgebra::SVector::<f64, 15>::from_column_slice(&err);
                let p_inv = ekf.covariance().try_inverse().expect("a positive covariance");
                nees[c] += (x.transpose() * p_inv * x)[(0, 0)];
                c += 1;
            }
        }
    }
    // chi2(600) two-sided 99 %: 600 -+ 2.576 sqrt(1200) (the normal approximation, within 1 % of
    // the exact quantiles at 600 degrees of freedom), over 40 runs.
    let (lo, hi) = ((600.0 - 2.576 * 1200f64.sqrt()) / 40.0, (600.0 + 2.576 * 1200f64.sqrt()) / 40.0);
    for (t, n) in checks.iter().zip(&nees) {
        let mean = n / runs as f64;
        eprintln!("mean NEES at {t} s: {mean:.2} (15 states; interval {lo:.2}-{hi:.2})");
        assert!((lo..=hi).contains(&mean), "mean NEES {mean:.2} at {t} s outside [{lo:.2}, {hi:.2}]");
    }
}

/// A fix that arrives late is moved forward by the estimated velocity: with 20 ms latency the
/// EKF's position error stays near the noise-free bound, without that it would be v x 20 ms.
#[test]
fn late_fixes_are_moved_forward() {
    let mut s = ideal_sensors();
    s.position = Some(PositionSensorConfig { rate_hz: Some(100.0), latency_s: Some(0.02), ..Default::default() });
    let mut av = avionics(&s, EstimatorConfig::Ekf(EkfConfig::default()), 1);
    let [p, _, _] = worst_errors(&mut av, 10.0);
    // v x latency would be up to 1.1 m/s x 20 ms = 22 mm; the velocity extrapolation leaves the
    // acceleration's a tau^2 / 2 = 0.2 mm.
    assert!(p < 1e-3, "position {p:e}");
}

/// The attitude quaternion helper agrees with the state's own.
#[test]
fn estimates_read_back_in_the_papers_convention() {
    let s = truth(3.3);
    let e = rotorlab::estimator::Estimate::of(&s).state();
    for i in 0..3 {
        assert!((e.euler_rad[i] - s.euler_rad[i]).abs() < 1e-12);
        assert!((e.euler_rate_radps[i] - s.euler_rate_radps[i]).abs() < 1e-12);
    }
}

/// Sensors with the controller on the truth (`estimator.kind = "truth"`, or no `[estimator]`):
/// the flight is the one without sensors, bit for bit (the sensors draw from their own stream
/// and the controller reads what it read before); only `Sample::sensed` is added.
#[test]
fn sensors_read_by_no_estimator_leave_the_flight_as_it_was() {
    let mut sc = rotorlab::Scenario::paper_default();
    sc.plant.model = rotorlab::scenario::PlantKind::RigidBody;
    sc.duration_s = 5.0;
    sc.metrics.settle_time_s = 1.0;
    sc.disturbance.seed = 3;
    sc.disturbance.sensing = Some(rotorlab::disturbance::Sensing::white_noise(0.01, 0.005));
    let bare = rotorlab::fly_scenario(&sc).unwrap();
    sc.sensors = Some(toml::from_str("[imu]\npreset = \"bmi088\"\n[position]\npreset = \"mocap\"\n").unwrap());
    for est in [None, Some(EstimatorConfig::Truth)] {
        sc.estimator = est;
        let sensed = rotorlab::fly_scenario(&sc).unwrap();
        assert_eq!(bare.flight.log.samples.len(), sensed.flight.log.samples.len());
        for (a, b) in bare.flight.log.samples.iter().zip(&sensed.flight.log.samples) {
            assert_eq!((a.state, a.command), (b.state, b.command), "t = {}", a.t);
            assert!(a.sensed.is_none() && b.sensed.is_some());
        }
        let e = sensed.metrics.estimation.expect("the seen state is logged");
        assert!(e.position_rms_m > 0.005, "the controller saw disturbance.sensing's noise: {e:?}");
        assert_eq!(bare.metrics.tracking, sensed.metrics.tracking);
    }
}
