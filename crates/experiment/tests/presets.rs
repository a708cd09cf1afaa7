//! The vehicle presets: each validates, hovers at its source's rotor speed under every contender
//! at default gains, and recovers (or not) from an offset start as docs/vehicles.md states.

use rotorlab::fly_scenario;
use rotorlab::scenario::{Initial, Scenario};
use rotorlab::vehicle::Preset;
use rotorlab_experiment::contenders;

fn scenario(preset: Preset, plant: &str) -> Scenario {
    let src = format!(
        "name = \"hover-{0}\"\nduration_s = 10.0\ncontrol_period_s = 0.001\n[metrics]\nsettle_time_s = 5.0\n\
         [vehicle]\npreset = \"{0}\"\n[plant]\nmodel = \"{plant}\"\n[trajectory]\nkind = \"hover\"\n\
         position_m = [0.0, 0.0, 1.0]\n[initial]\nposition_m = [0.0, 0.0, 1.0]\n",
        preset.name()
    );
    Scenario::from_toml_str(&src).unwrap_or_else(|e| panic!("{}: {e}", preset.name()))
}

#[test]
fn every_preset_hovers_at_its_sources_rotor_speed() {
    for p in Preset::ALL {
        let mut sc = scenario(p, "rigid_body");
        sc.duration_s = 5.0;
        sc.metrics.settle_time_s = 2.0;
        // Start 5 cm low and still, so the rotors must find the hover speed themselves.
        sc.initial = Initial::at_rest([0.0, 0.0, 0.95]);
        sc.controller = contenders::find(&contenders::defaults(), "se3").unwrap().config(sc.control_period_s);
        let r = fly_scenario(&sc).unwrap();
        assert!(!r.flight.outcome.diverged(), "{}: {}", p.name(), r.flight.outcome);
        let w = r.flight.log.samples.last().unwrap().rotor_speeds_radps.expect("rigid body has rotors");
        let mean = w.iter().sum::<f64>() / 4.0;
        println!("{}: hover {mean:.2} rad/s, source {:?}", p.name(), p.source_hover_speed_radps());
        match p.source_hover_speed_radps() {
            Some(src) => assert!((mean / src - 1.0).abs() < 0.02, "{}: hover {mean} rad/s, source {src}", p.name()),
            // The paper gives no rotors: rotorlab's 10-inch choice hovers the 0.8 kg vehicle near 4,000 rpm.
            None => assert!((380.0..470.0).contains(&mean), "{}: {mean}", p.name()),
        }
    }
}

#[test]
fn every_contender_holds_every_preset_in_hover_on_both_plants() {
    for p in Preset::ALL {
        for plant in ["paper", "rigid_body"] {
            for c in contenders::defaults() {
                let mut sc = scenario(p, plant);
                sc.controller = c.config(sc.control_period_s);
                let r = fly_scenario(&sc).unwrap();
                assert!(!r.flight.outcome.diverged(), "{} {plant} {}: {}", p.name(), c.label, r.flight.outcome);
                let worst = r
                    .flight
                    .log
                    .samples
                    .iter()
                    .map(|s| (0..3).map(|i| (s.state.position_m[i] - [0.0, 0.0, 1.0][i]).abs()).fold(0.0, f64::max))
                    .fold(0.0, f64::max);
                // The sgn laws chatter at the rigid body's rounding-level hover residual
                // (tests/controllers.rs): measured at most 1.1e-4 m (BSC on the Agilicious).
                let chatters = plant == "rigid_body" && matches!(c.label.as_str(), "bsc" | "stsmc");
                // NMPC holds hover to its solver's tolerance (tests/controllers.rs): measured
                // 7.3e-5 m (Agilicious) to 1.34e-4 m (the Crazyflie, whose weight makes the
                // 1e-4 N tolerance 3.4e-4 of it).
                let bound = if c.label == "nmpc" {
                    2e-4
                } else if chatters {
                    5e-4
                } else {
                    1e-6
                };
                if c.label == "nmpc" {
                    println!("{} {plant} nmpc: hover within {worst:.2e} m", p.name());
                }
                assert!(worst < bound, "{} {plant} {}: drifts {worst:e} m", p.name(), c.label);
            }
        }
    }
}

/// From 0.3 m, -0.2 m, -0.2 m off the hover point, at rest, 10 s, rigid body, default gains:
/// which contenders recover. The table of docs/vehicles.md, measured; `false` is a divergence
/// (tilt past 80 degrees). The paper's gains are tuned for 0.8 kg and 10-inch rotors; on the
/// Crazyflie's 72 ms motors the backstepping laws tilt past the bound within 0.8 s.
#[test]
fn offset_start_recovery_table() {
    let expected: [(Preset, [bool; 10]); 5] = [
        //                    bsc    bsc_sat fbsc   pid   se3   smc   stsmc lqr   indi  nmpc
        (Preset::Paper, [true, true, true, true, true, true, true, true, true, true]),
        (Preset::PaperPhysical, [true, true, true, true, true, true, true, true, true, true]),
        (Preset::Crazyflie, [false, false, false, true, true, true, true, true, true, true]),
        (Preset::Hummingbird, [true, true, true, true, true, true, true, true, true, true]),
        (Preset::Agilicious, [true, false, true, true, true, true, true, true, true, true]),
    ];
    let list = contenders::defaults();
    let labels: Vec<&str> = list.iter().map(|c| c.label.as_str()).collect();
    assert_eq!(labels, ["bsc", "bsc_sat", "fbsc", "pid", "se3", "smc", "stsmc", "lqr", "indi", "nmpc"]);
    for (p, flies) in expected {
        assert_eq!(flies.len(), list.len(), "one expectation per contender");
        for (c, want) in list.iter().zip(flies) {
            let mut sc = scenario(p, "rigid_body");
            sc.initial = Initial::at_rest([0.3, -0.2, 0.8]);
            sc.controller = c.config(sc.control_period_s);
            let r = fly_scenario(&sc).unwrap();
            assert_eq!(!r.flight.outcome.diverged(), want, "{} {}: {}", p.name(), c.label, r.flight.outcome);
        }
    }
}

#[test]
fn a_scenarios_own_keys_win_over_its_preset() {
    let src = "name = \"x\"\nduration_s = 1.0\ncontrol_period_s = 0.001\n[metrics]\nsettle_time_s = 0.5\n\
               [vehicle]\npreset = \"crazyflie\"\nmass_kg = 0.03\n[plant.rigid_body.rotor]\nmax_speed_radps = 2500.0\n";
    let sc = Scenario::from_toml_str(src).unwrap();
    assert_eq!(sc.vehicle.mass_kg, 0.03);
    assert_eq!(sc.vehicle.ixx, 1.395e-5);
    assert_eq!(sc.plant.rigid_body.rotor.max_speed_radps, 2500.0);
    assert_eq!(sc.plant.rigid_body.rotor.motor_time_constant_s, 0.072);
    assert_eq!(sc.plant.rigid_body.frame, rotorlab::plant::Frame::X);
    // Written back and read again, the scenario is the same (the preset's values are explicit).
    let again = Scenario::from_toml_str(&sc.to_toml_string()).unwrap();
    assert_eq!(again, sc);
}

#[test]
fn an_unknown_preset_names_the_key_and_the_choices() {
    let src = "name = \"x\"\nduration_s = 1.0\ncontrol_period_s = 0.001\n[vehicle]\npreset = \"mavic\"\n";
    let e = Scenario::from_toml_str(src).unwrap_err();
    assert_eq!(e.key, "vehicle.preset");
    assert_eq!(e.line, Some(5));
    assert!(e.message.contains("crazyflie") && e.message.contains("agilicious"), "{}", e.message);
}

/// The shipped waypoint missions (examples/vehicles/) flown by every contender at its default
/// gains: `true` flies (docs/vehicles.md has the table with the RMSE after t_s). The paper's
/// backstepping laws (bsc, bsc_sat, fbsc) are designed at psi = 0 (spec section 1: its
/// translational equations drop psi): under a heading along the velocity (the Crazyflie and
/// Agilicious missions) their lateral chain tilts the wrong way and they diverge; without the
/// heading they fly both.
#[test]
fn waypoint_missions_under_every_contender() {
    let expected: [(&str, [bool; 10]); 4] = [
        //                bsc    bsc_sat fbsc   pid   se3   smc   stsmc lqr   indi  nmpc
        ("crazyflie", [false, false, false, true, true, true, true, true, true, true]),
        ("hummingbird", [true, true, true, true, true, true, true, true, true, true]),
        ("agilicious", [false, false, false, true, true, true, true, true, true, true]),
        ("paper_physical", [true, true, true, true, true, true, true, true, true, true]),
    ];
    for (f, flies) in expected {
        let path = format!("{}/../../examples/vehicles/{f}_waypoints.toml", env!("CARGO_MANIFEST_DIR"));
        let base = Scenario::from_toml_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(flies.len(), contenders::defaults().len(), "one expectation per contender");
        for (c, want) in contenders::defaults().iter().zip(flies) {
            let mut sc = base.clone();
            sc.controller = c.config(sc.control_period_s);
            let r = fly_scenario(&sc).unwrap();
            println!(
                "{f:15} {:8} {} rmse after t_s {:.4} m",
                c.label,
                r.flight.outcome,
                r.metrics.worst_rmse_after_settle_m()
            );
            assert_eq!(!r.flight.outcome.diverged(), want, "{f} {}: {}", c.label, r.flight.outcome);
            if !want {
                // Without the heading reference the same mission flies.
                sc.yaw = None;
                let r = fly_scenario(&sc).unwrap();
                assert!(!r.flight.outcome.diverged(), "{f} {} without yaw: {}", c.label, r.flight.outcome);
            }
        }
    }
}
