//! End-to-end flights of the simulation core.

use rotorlab::control::{BacksteppingConfig, ControllerConfig, SwitchingConfig};
use rotorlab::plant::VehicleState;
use rotorlab::run::metrics_config;
use rotorlab::scenario::{Initial, InitialState, PlantKind, Scenario};
use rotorlab::sim::{Divergence, Outcome, SolverConfig};
use rotorlab::trajectory::TrajectoryConfig;
use rotorlab::{fly_scenario, RunResult};
use rotorlab_experiment::timeseries;

fn max_error_after(r: &RunResult, axis: usize, from_s: f64) -> f64 {
    r.flight
        .log
        .samples
        .iter()
        .filter(|s| s.t >= from_s)
        .map(|s| (s.state.position_m[axis] - s.reference.pos[0][axis]).abs())
        .fold(0.0, f64::max)
}

/// The x loop of Table 3 is slow and lightly damped: e'' + d2 e' + d1 e = 0 with
/// d1 = 1 + alpha5 k5 = 1.038, d2 = alpha5 + k5 = 0.399, so omega_n = 1.019 rad/s, zeta = 0.196.
/// From the 1 m initial error the envelope is e^(-zeta omega_n t) / sqrt(1 - zeta^2), 0.139 m at
/// t_s = 10 s and 4.8e-5 m at 50 s. We bound the error after t_s by that envelope (plus 2 cm for the
/// coupling of the lateral chain and the sampled sgn) and the error after 60 s by 1 cm on every axis.
fn check_helix_tracking(r: &RunResult) {
    assert_eq!(r.flight.outcome, Outcome::Completed, "{}", r.flight.outcome);
    let zeta_wn = 0.5 * (0.245 + 0.154);
    let zeta = zeta_wn / (1.0 + 0.245 * 0.154f64).sqrt();
    let envelope_10 = (-zeta_wn * 10.0f64).exp() / (1.0 - zeta * zeta).sqrt();
    assert!((0.13..0.15).contains(&envelope_10));
    let ex = max_error_after(r, 0, 10.0);
    assert!(ex < envelope_10 + 0.02, "x error after t_s {ex} above the envelope {envelope_10}");
    for axis in 0..3 {
        let e = max_error_after(r, axis, 60.0);
        assert!(e < 0.01, "axis {axis}: max error after 60 s {e}");
    }
    // y and z are fast loops: a few centimetres at most once past the transient.
    assert!(max_error_after(r, 1, 10.0) < 0.01);
}

#[test]
fn bsc_flies_the_default_helix_on_the_paper_model() {
    let sc = Scenario::paper_default();
    let r = fly_scenario(&sc).unwrap();
    check_helix_tracking(&r);
    assert!(max_error_after(&r, 2, 10.0) < 1e-3);
}

#[test]
fn bsc_flies_the_default_helix_on_the_rigid_body() {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    let r = fly_scenario(&sc).unwrap();
    // The rigid body adds motor lag, rotor limits, gyroscopic and reaction torques and drag. The
    // sgn chattering through the motor lag costs thrust (the rotor speed is the square root of
    // the force command, and the lag averages the speed): the altitude loop runs out of its
    // switching authority Delta_z and settles 4 cm low (measured). Bound: 6 cm.
    assert_eq!(r.flight.outcome, Outcome::Completed, "{}", r.flight.outcome);
    let ez = max_error_after(&r, 2, 10.0);
    assert!(ez < 0.06, "z error after t_s {ez}");
    for axis in 0..2 {
        assert!(max_error_after(&r, axis, 60.0) < 0.01);
    }
    assert!(r.metrics.rotor_energy_j.is_some_and(|e| e > 0.0));
}

#[test]
fn closed_loop_hover_stays_at_the_setpoint() {
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        let mut sc = Scenario::paper_default();
        sc.plant.model = plant;
        sc.duration_s = 10.0;
        sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(sc.duration_s / 2.0);
        sc.controller = ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Sat {
            boundary: [0.1; 4],
        }));
        sc.trajectory = TrajectoryConfig::Hover { position_m: [0.5, -0.5, 2.0], yaw_rad: 0.0 };
        sc.initial = Initial::at_rest([0.5, -0.5, 2.0]);
        let r = fly_scenario(&sc).unwrap();
        let last = r.flight.log.samples.last().unwrap();
        for i in 0..3 {
            assert!((last.state.position_m[i] - [0.5, -0.5, 2.0][i]).abs() < 1e-9, "{plant:?}: {:?}", last.state);
        }
    }
}

#[test]
fn dopri5_agrees_with_rk4_at_a_small_step_on_a_full_flight() {
    // A continuous switching law of moderate gain, so that the two runs cannot part at a sgn
    // decision. (With Phi = 0.2 the rigid body's yaw loop, 34.6 / 0.2 rad/s^2 per unit of s, limit
    // cycles through the motor lag, and the two solvers' rounding-level differences grow to 5 cm.)
    let mut sc = Scenario::paper_default();
    sc.duration_s = 30.0;
    sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(sc.duration_s / 2.0);
    sc.controller =
        ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Sat { boundary: [1.0; 4] }));
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        sc.plant.model = plant;
        sc.solver = SolverConfig::Rk4 { step_s: 2.5e-4 };
        let a = fly_scenario(&sc).unwrap();
        sc.solver = SolverConfig::Dopri5 { rtol: 1e-10, atol: 1e-12, max_step_s: 0.0 };
        let b = fly_scenario(&sc).unwrap();
        let mut worst: f64 = 0.0;
        for (x, y) in a.flight.log.samples.iter().zip(&b.flight.log.samples) {
            for i in 0..3 {
                worst = worst.max((x.state.position_m[i] - y.state.position_m[i]).abs());
                worst = worst.max((x.state.euler_rad[i] - y.state.euler_rad[i]).abs());
            }
        }
        assert!(worst < 1e-7, "{plant:?}: RK4 and Dormand-Prince differ by {worst}");
        assert!(b.flight.solver.steps > 0);
    }
}

#[test]
fn a_diverging_flight_is_typed_and_keeps_its_log() {
    // The paper's 10 ms control period on the rigid body: the sgn yaw term drives the rotors'
    // reaction torque and the heading runs away (measured).
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.control_period_s = 0.01;
    let r = fly_scenario(&sc).unwrap();
    match r.flight.outcome {
        Outcome::Diverged { t_s, why } => {
            assert!(t_s > 0.0 && t_s < sc.duration_s);
            assert!(matches!(why, Divergence::Attitude { .. } | Divergence::Position { .. } | Divergence::NonFinite));
            let last = r.flight.log.samples.last().unwrap();
            assert!((last.t - t_s).abs() < 1e-12, "the log runs up to the divergence");
            assert!(r.flight.log.samples.len() > 10);
        }
        Outcome::Completed => panic!("expected a divergence"),
    }
}

#[test]
fn the_log_round_trips_through_csv() {
    let mut sc = Scenario::paper_default();
    sc.duration_s = 2.0;
    sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(sc.duration_s / 2.0);
    sc.plant.model = PlantKind::RigidBody;
    round_trip(&sc);
    // On its sensors: the seen_*, gyro_*, accel_*, fix_* columns, and the estimation metrics.
    sc.sensors = Some(toml::from_str("[imu]\npreset = \"bmi088\"\n[position]\npreset = \"mocap\"\n").unwrap());
    sc.estimator = Some(toml::from_str("kind = \"ekf\"").unwrap());
    let r = round_trip(&sc);
    assert!(r.metrics.estimation.is_some_and(|e| e.position_rms_m > 0.0));
    let mut buf = Vec::new();
    timeseries::write_csv(&r.flight.log, &mut buf, 1).unwrap();
    let head = String::from_utf8_lossy(&buf[..buf.iter().position(|b| *b == b'\n').unwrap()]).to_string();
    assert!(head.ends_with(&timeseries::SENSED_COLUMNS.join(",")), "{head}");
}

fn round_trip(sc: &Scenario) -> rotorlab::RunResult {
    let r = fly_scenario(sc).unwrap();
    let mut buf = Vec::new();
    timeseries::write_csv(&r.flight.log, &mut buf, 1).unwrap();
    let back = timeseries::read_csv(&buf[..], "mem", sc.control_period_s).unwrap();
    assert_eq!(back.samples.len(), r.flight.log.samples.len());
    assert_eq!(back.diagnostic_names, ["s_z", "s_phi", "s_theta", "s_psi"]);
    let m2 = rotorlab::metrics::compute(&back, &metrics_config(sc));
    assert_eq!(m2, r.metrics, "metrics recomputed from the CSV equal the in-memory ones");
    // Every written value reads back to the same bits.
    let (mut a, mut b) = ([0.0; timeseries::ROW_MAX], [0.0; timeseries::ROW_MAX]);
    for (x, y) in r.flight.log.samples.iter().zip(&back.samples) {
        let n = timeseries::row(x, 4, true, &mut a);
        assert_eq!(n, timeseries::row(y, 4, true, &mut b));
        for k in 0..n {
            assert_eq!(a[k].to_bits(), b[k].to_bits(), "column {k} at t = {}", x.t);
        }
    }
    r
}

#[test]
fn initial_state_is_respected() {
    let mut sc = Scenario::paper_default();
    sc.duration_s = 0.01;
    sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(sc.duration_s / 2.0);
    let init = InitialState { position_m: [0.3, 0.2, 0.1], euler_rad: [0.1, -0.05, 0.2], ..InitialState::default() };
    sc.initial = Initial::State(init);
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        sc.plant.model = plant;
        let r = fly_scenario(&sc).unwrap();
        let s0: VehicleState = r.flight.log.samples[0].state;
        for i in 0..3 {
            assert!((s0.position_m[i] - init.position_m[i]).abs() < 1e-12);
            assert!((s0.euler_rad[i] - init.euler_rad[i]).abs() < 1e-12);
        }
    }
}

/// The CSV formatted while the vehicle flies (`fly_on_tapped` + `CsvStream`, what `rotorlab run`
/// writes) is the CSV of the finished log, to the byte: on both plants (with and without the
/// rotor columns), a completed and a diverged flight (its last sample off the stride), every row
/// and every 7th, a log thinned in memory too, and the flight itself unchanged by the tap.
#[test]
fn the_csv_streamed_during_the_flight_is_the_finished_logs_csv() {
    let mut cases = Vec::new();
    for (model, period, log_every) in
        [(PlantKind::Paper, 0.001, 1), (PlantKind::RigidBody, 0.001, 3), (PlantKind::RigidBody, 0.01, 1)]
    {
        let mut sc = Scenario::paper_default();
        sc.duration_s = 12.0;
        sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(sc.duration_s / 2.0);
        sc.plant.model = model;
        sc.control_period_s = period;
        sc.output.log_every = log_every;
        cases.push(sc);
    }
    let mut flew_to_the_end = false;
    let mut diverged = false;
    for sc in &cases {
        let tr = sc.build_trajectory().unwrap();
        let plain = rotorlab::run::fly_on(sc, &tr).unwrap();
        flew_to_the_end |= !plain.flight.outcome.diverged();
        diverged |= plain.flight.outcome.diverged();
        for every in [1, 7] {
            let mut stream = timeseries::CsvStream::new(every, Vec::new());
            let mut taps = 0usize;
            let tapped = rotorlab::run::fly_on_tapped(sc, &tr, &mut |log, s| {
                taps += 1;
                assert_eq!(log.samples.len(), taps, "the tap sees each kept sample as it is kept");
                stream.push(log, s)
            })
            .unwrap();
            assert_eq!(tapped.metrics, plain.metrics);
            assert_eq!(tapped.flight.outcome, plain.flight.outcome);
            assert_eq!(tapped.flight.log.samples.len(), plain.flight.log.samples.len());
            let mut want = Vec::new();
            timeseries::write_csv(&plain.flight.log, &mut want, every).unwrap();
            let got = stream.finish(&tapped.flight.log, every).unwrap();
            assert!(got == want, "{:?} every {every}: the streamed CSV differs", sc.plant.model);
        }
    }
    assert!(flew_to_the_end && diverged, "the cases cover a completed and a diverged flight");
    // A stream of samples that are not the log's is not trusted: the file comes from the log.
    let sc = &cases[0];
    let r = fly_scenario(sc).unwrap();
    let mut stream = timeseries::CsvStream::new(1, Vec::new());
    stream.push(&r.flight.log, &r.flight.log.samples[0]);
    let got = stream.finish(&r.flight.log, 1).unwrap();
    let mut want = Vec::new();
    timeseries::write_csv(&r.flight.log, &mut want, 1).unwrap();
    assert!(got == want);
    // Nor a stream of another stride than the file's: the sink is started over from the log.
    let mut stream = timeseries::CsvStream::new(1, Vec::new());
    for s in &r.flight.log.samples {
        stream.push(&r.flight.log, s);
    }
    let got = stream.finish(&r.flight.log, 3).unwrap();
    let mut want = Vec::new();
    timeseries::write_csv(&r.flight.log, &mut want, 3).unwrap();
    assert!(got == want, "the stride of the file asked for");
}

/// The names of the files in `d`, sorted.
fn file_names(d: &std::path::Path) -> Vec<std::ffi::OsString> {
    let mut n: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
    n.sort();
    n
}

/// `a` and `b` hold the same files (no temporary in either), each the same bytes.
fn assert_same_folders(a: &std::path::Path, b: &std::path::Path) {
    assert_eq!(file_names(a), file_names(b), "the same files and no temporary");
    for name in file_names(a) {
        let (x, y) = (std::fs::read(a.join(&name)).unwrap(), std::fs::read(b.join(&name)).unwrap());
        assert!(x == y, "{name:?} differs between {} and {}", a.display(), b.display());
    }
}

/// `rotorlab run`'s way to its folder (`stream_csv` before the flight, `write_run_streamed`
/// after it) writes the files `write_run` writes, to the byte, and leaves no temporary; a stream
/// dropped before it is finished (a flight that failed) leaves neither the temporary nor a
/// timeseries.csv.
#[test]
fn a_run_folder_written_while_flying_is_the_one_written_after() {
    let base = std::env::temp_dir().join(format!("rotorlab-streamed-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let mut sc = Scenario::paper_default();
    sc.duration_s = 9.0;
    sc.metrics.settle_time_s = 4.0;
    sc.output.log_every = 2;
    let tr = sc.build_trajectory().unwrap();
    let (streamed, written) = (base.join("streamed"), base.join("written"));
    let mut csv = rotorlab_experiment::stream_csv(&streamed, sc.output.every).unwrap();
    let r = rotorlab::run::fly_on_tapped(&sc, &tr, &mut |log, s| csv.push(log, s)).unwrap();
    rotorlab_experiment::write_run_streamed(&streamed, &sc, &r, csv).unwrap();
    rotorlab_experiment::write_run(&written, &sc, &r).unwrap();
    assert_same_folders(&streamed, &written);
    // Dropped before the flight is over: nothing of it stays.
    let dropped = base.join("dropped");
    let mut csv = rotorlab_experiment::stream_csv(&dropped, 1).unwrap();
    for s in r.flight.log.samples.iter().take(1000) {
        csv.push(&r.flight.log, s);
    }
    drop(csv);
    assert!(file_names(&dropped).is_empty(), "left {:?}", file_names(&dropped));
    let _ = std::fs::remove_dir_all(&base);
}

/// A run folder whose log is copied from its twin's (`write_run_copying`, the paper job's cells
/// beyond it that the matrix flew too) holds the files `write_run` writes, to the byte, and no
/// temporary; a twin that keeps other samples (another `output.every`), or whose folder holds no
/// log, is not copied from: the log is written from the flight.
#[test]
fn a_run_folder_copied_from_its_twin_is_the_one_written() {
    let base = std::env::temp_dir().join(format!("rotorlab-twin-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let mut twin_sc = Scenario::paper_default();
    twin_sc.duration_s = 3.0;
    twin_sc.metrics.settle_time_s = 1.0;
    let r = fly_scenario(&twin_sc).unwrap();
    let twin = base.join("twin");
    rotorlab_experiment::write_run(&twin, &twin_sc, &r).unwrap();
    let csv = |d: &std::path::Path| std::fs::read(d.join("timeseries.csv")).unwrap();
    // Another name (its metrics.json and scenario.toml differ), the same samples: copied.
    let mut sc = twin_sc.clone();
    sc.name = "beyond".into();
    let (copied, written) = (base.join("copied"), base.join("written"));
    rotorlab_experiment::write_run_copying(&copied, &sc, &r, &twin, &twin_sc).unwrap();
    rotorlab_experiment::write_run(&written, &sc, &r).unwrap();
    assert_same_folders(&copied, &written);
    // Every third sample kept: the twin's log is not this one's.
    sc.output.every = 3;
    let (copied, written) = (base.join("copied3"), base.join("written3"));
    rotorlab_experiment::write_run_copying(&copied, &sc, &r, &twin, &twin_sc).unwrap();
    rotorlab_experiment::write_run(&written, &sc, &r).unwrap();
    assert_same_folders(&copied, &written);
    assert!(csv(&copied) != csv(&twin), "a stride of 3 keeps fewer rows");
    // A twin folder without a log: written from the flight.
    sc.output.every = 1;
    let (copied, written) = (base.join("copied-nothing"), base.join("written-nothing"));
    rotorlab_experiment::write_run_copying(&copied, &sc, &r, &base.join("no-such-run"), &twin_sc).unwrap();
    rotorlab_experiment::write_run(&written, &sc, &r).unwrap();
    assert_same_folders(&copied, &written);
    let _ = std::fs::remove_dir_all(&base);
}

/// A sink that fails part of the way through: `finish` reports its error (no file is claimed to
/// be whole), whichever chunk it failed on.
#[test]
fn a_csv_stream_whose_sink_fails_reports_it() {
    struct Failing {
        left: usize,
    }
    impl std::io::Write for Failing {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if buf.len() > self.left {
                return Err(std::io::Error::other("disk full"));
            }
            self.left -= buf.len();
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl timeseries::CsvSink for Failing {
        fn start_over(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut sc = Scenario::paper_default();
    sc.duration_s = 3.0;
    sc.metrics.settle_time_s = 1.0;
    let r = fly_scenario(&sc).unwrap();
    let mut whole = Vec::new();
    timeseries::write_csv(&r.flight.log, &mut whole, 1).unwrap();
    for left in [10, 200_000, whole.len() - 10] {
        let mut stream = timeseries::CsvStream::new(1, Failing { left });
        for s in &r.flight.log.samples {
            stream.push(&r.flight.log, s);
        }
        let e = stream.finish(&r.flight.log, 1).err().expect("the sink failed");
        assert_eq!(e.to_string(), "disk full", "with {left} bytes of room");
    }
    // With room for all of it, it is whole.
    let mut stream = timeseries::CsvStream::new(1, Failing { left: whole.len() });
    for s in &r.flight.log.samples {
        stream.push(&r.flight.log, s);
    }
    assert!(stream.finish(&r.flight.log, 1).is_ok());
}
