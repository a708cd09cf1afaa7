//! Multi-rate loops: the PID, SE(3) and INDI cascades with PX4's and the Crazyflie's loop rates.

use rotorlab::control::loop_rates::LoopRates;
use rotorlab::control::{ControllerConfig, IndiConfig, PidConfig, Se3Config};
use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario_logging, Logging, Scenario};

fn with(controller: ControllerConfig) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.duration_s = 30.0;
    sc.controller = controller;
    sc
}

fn pid(rates: Option<LoopRates>) -> Scenario {
    with(ControllerConfig::Pid(PidConfig { loop_rates_hz: rates, ..PidConfig::default() }))
}

/// The three cascades at `rates`, each with the diagnostic channels that only its position loop
/// and only its attitude loop write.
fn cascades(rates: Option<LoopRates>) -> [(Scenario, Option<usize>, Option<usize>); 3] {
    [
        // PID: the velocity integrator (position loop); the attitude loop has no diagnostic.
        (pid(rates), Some(0), None),
        // SE(3): e_R (attitude loop).
        (with(ControllerConfig::Se3(Se3Config { loop_rates_hz: rates, ..Se3Config::default() })), None, Some(0)),
        // INDI: the outside-acceleration estimate (position loop), e_R (attitude loop).
        (with(ControllerConfig::Indi(IndiConfig { loop_rates_hz: rates, ..IndiConfig::default() })), Some(3), Some(0)),
    ]
}

/// Every loop at the control rate is the single-rate cascade bit for bit; PX4's rates (position
/// 50 Hz, attitude 250 Hz) and the Crazyflie's (100, 500 Hz) fly the helix with each cascade's
/// outer parts held between their runs (a diagnostic written by one loop changes only on that
/// loop's samples), and the tracking stays within a few times the single-rate error.
#[test]
fn firmware_loop_rates_hold_the_outer_loops_and_still_fly() {
    let single = cascades(None);
    let all_fast = cascades(Some(LoopRates { position: 1000.0, attitude: 1000.0 }));
    for ((sc, pos_diag, att_diag), (fast, _, _)) in single.iter().zip(&all_fast) {
        let name = sc.controller.label();
        let base = fly_scenario_logging(sc, Logging::Scenario).unwrap();
        let same = fly_scenario_logging(fast, Logging::Scenario).unwrap();
        assert_eq!(base.flight.log, same.flight.log, "{name}, all loops at the control rate: the same flight");
        let e0 = base.metrics.worst_rmse_after_settle_m();
        for rates in [LoopRates::PX4, LoopRates::CRAZYFLIE] {
            let mut sc = sc.clone();
            match &mut sc.controller {
                ControllerConfig::Pid(c) => c.loop_rates_hz = Some(rates),
                ControllerConfig::Se3(c) => c.loop_rates_hz = Some(rates),
                ControllerConfig::Indi(c) => c.loop_rates_hz = Some(rates),
                _ => unreachable!(),
            }
            let r = fly_scenario_logging(&sc, Logging::Scenario).unwrap();
            assert!(!r.flight.outcome.diverged(), "{name} {rates:?}: {}", r.flight.outcome);
            let e = r.metrics.worst_rmse_after_settle_m();
            eprintln!("{name} at {rates:?}: worst RMSE after t_s {e:.3e} m (single rate {e0:.3e} m)");
            assert!(e < 3.0 * e0 + 1e-3, "{name} {rates:?}: {e:e} against {e0:e}");
            assert!(r.flight.log != base.flight.log, "{name}: the rates changed the flight");
            let samples = &r.flight.log.samples;
            for (channel, hz) in [(*pos_diag, rates.position), (*att_diag, rates.attitude)] {
                let Some(ch) = channel else { continue };
                let every = (1000.0 / hz).round() as usize;
                let changes: Vec<usize> = (1..samples.len())
                    .filter(|&k| samples[k].diagnostics[ch] != samples[k - 1].diagnostics[ch])
                    .collect();
                assert!(changes.len() > 100, "{name}: diagnostic {ch} moves ({} changes)", changes.len());
                assert!(
                    changes.iter().all(|k| k % every == 0),
                    "{name} {rates:?}: diagnostic {ch} changed off its loop's samples"
                );
            }
        }
    }
}

#[test]
fn an_outer_loop_faster_than_its_inner_one_is_refused_by_name() {
    for (sc, _, _) in cascades(Some(LoopRates { position: 500.0, attitude: 250.0 })) {
        let e = sc.validate().unwrap_err();
        assert_eq!(e.key, "controller.loop_rates_hz.position", "{e:?}");
    }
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
