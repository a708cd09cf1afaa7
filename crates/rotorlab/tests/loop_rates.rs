//! Multi-rate loops: the PID cascade with PX4's and the Crazyflie's loop rates.

use rotorlab::control::pid::LoopRates;
use rotorlab::control::{ControllerConfig, PidConfig};
use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario_logging, Logging, Scenario};

fn pid(rates: Option<LoopRates>) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.duration_s = 30.0;
    sc.controller = ControllerConfig::Pid(PidConfig { loop_rates_hz: rates, ..PidConfig::default() });
    sc
}

/// Every loop at the control rate is the single-rate cascade bit for bit; PX4's rates (position
/// 50 Hz, attitude 250 Hz) and the Crazyflie's (100, 500 Hz) fly the helix with the command's
/// outer parts held between their runs (the velocity integrator, a diagnostic, changes only on
/// the position loop's samples), and the tracking stays within a few times the single-rate error.
#[test]
fn firmware_loop_rates_hold_the_outer_loops_and_still_fly() {
    let base = fly_scenario_logging(&pid(None), Logging::Scenario).unwrap();
    let same =
        fly_scenario_logging(&pid(Some(LoopRates { position: 1000.0, attitude: 1000.0 })), Logging::Scenario).unwrap();
    assert_eq!(base.flight.log, same.flight.log, "all loops at the control rate: the same flight");
    let e0 = base.metrics.worst_rmse_after_settle_m();
    for rates in [LoopRates::PX4, LoopRates::CRAZYFLIE] {
        let r = fly_scenario_logging(&pid(Some(rates)), Logging::Scenario).unwrap();
        assert!(!r.flight.outcome.diverged(), "{rates:?}: {}", r.flight.outcome);
        let e = r.metrics.worst_rmse_after_settle_m();
        eprintln!("PID at {rates:?}: worst RMSE after t_s {e:.3e} m (single rate {e0:.3e} m)");
        assert!(e < 3.0 * e0 + 1e-3, "{rates:?}: {e:e} against {e0:e}");
        assert!(r.flight.log != base.flight.log, "the rates changed the flight");
        let every = (1000.0 / rates.position).round() as usize;
        let changes: Vec<usize> = (1..r.flight.log.samples.len())
            .filter(|&k| r.flight.log.samples[k].diagnostics[0] != r.flight.log.samples[k - 1].diagnostics[0])
            .collect();
        assert!(changes.len() > 100, "the integrator moves ({} changes)", changes.len());
        assert!(changes.iter().all(|k| k % every == 0), "{rates:?}: a change off the position loop's samples");
    }
}

#[test]
fn an_outer_loop_faster_than_its_inner_one_is_refused_by_name() {
    let sc = pid(Some(LoopRates { position: 500.0, attitude: 250.0 }));
    let e = sc.validate().unwrap_err();
    assert_eq!(e.key, "controller.loop_rates_hz.position", "{e:?}");
}

/// A computation delay of d periods: the first command is held for d + 1 samples, then each
/// sample applies what was computed d samples before (checked against the controller's own
/// commands replayed on the delayed flight's states); 0 is the flight without one.
#[test]
fn a_computation_delay_applies_each_command_d_samples_late() {
    let mut sc = pid(None);
    sc.duration_s = 3.0;
    sc.metrics.settle_time_s = 1.0;
    sc.computation_delay_s = 0.003;
    let r = fly_scenario_logging(&sc, Logging::Scenario).unwrap();
    assert!(!r.flight.outcome.diverged(), "{}", r.flight.outcome);
    // Replay the controller on the states the delayed flight's controller saw.
    let mut c = rotorlab::run::build_controller(&sc).unwrap();
    let tr = sc.build_trajectory().unwrap();
    let log = &r.flight.log.samples;
    let mut path = rotorlab::trajectory::PathFollow::default();
    let computed: Vec<_> = log
        .iter()
        .map(|s| {
            let seen = s.sensed.expect("a delayed flight logs what its controller saw").seen;
            let reference = rotorlab::trajectory::Trajectory::reference_following(&tr, s.t, &mut path);
            c.update(s.t, sc.control_period_s, &seen, &reference)
        })
        .collect();
    for k in 0..log.len() - 1 {
        let want = computed[k.saturating_sub(3)];
        assert_eq!(log[k].command, want, "sample {k}");
    }
    sc.computation_delay_s = 0.0;
    let plain = fly_scenario_logging(&sc, Logging::Scenario).unwrap();
    assert!(plain.flight.log.samples[0].sensed.is_none());
    assert_ne!(plain.flight.log.samples[100].state, log[100].state, "the delay changed the flight");
}
