//! The example `examples/vehicles/crazyflie_battery_sag.toml`: the Crazyflie on its 250 mAh pack
//! for 100 s. The battery sags: the terminal voltage, the state of charge and the top rotor speed
//! at full duty fall; the energy the pack gave, (soc0 - soc1) Q times the mean of the start's and
//! the end's terminal voltage, is the rotors' mechanical energy (metrics `rotor_energy_j`) over
//! the ESC efficiency within 3 % (the voltage's mean taken from two readings); and the vehicle
//! still flies its circle (the firmware's voltage compensation keeps the thrust).

use rotorlab::sim::{LoopConfig, Outcome};
use rotorlab::Scenario;

#[test]
fn a_100_s_crazyflie_flight_sags_its_battery() {
    let sc = Scenario::from_toml_str(include_str!("../../../examples/vehicles/crazyflie_battery_sag.toml"))
        .expect("the example parses");
    let tr = sc.build_trajectory().expect("builds");
    let mut plant = rotorlab::run::build_plant(&sc, &tr);
    let mut controller = rotorlab::run::build_controller(&sc).expect("builds");
    let start = plant.battery().expect("a battery");
    let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
    let flight = rotorlab::sim::fly(plant.as_mut(), controller.as_mut(), &tr, &sc.disturbance, &cfg);
    assert!(matches!(flight.outcome, Outcome::Completed), "{:?}", flight.outcome);
    let end = plant.battery().expect("a battery");
    let b = sc.plant.rigid_body.battery.expect("a battery");
    let charge_c = (start.soc - end.soc) * b.capacity_ah * 3600.0;
    let electric_j = charge_c * 0.5 * (start.voltage_v + end.voltage_v);
    let m = rotorlab::metrics::compute(&flight.log, &rotorlab::run::metrics_config(&sc));
    let mechanical_j = m.rotor_energy_j.expect("rotors");
    let worst_rmse = m.tracking.position().iter().map(|c| c.after_settle.rmse).fold(0.0, f64::max);
    eprintln!(
        "start: {:.4} V, {:.3} A, soc {:.4}, top speed {:.1} rad/s\nend:   {:.4} V, {:.3} A, soc {:.4}, top speed {:.1} rad/s\ncharge {charge_c:.2} C, electric {electric_j:.1} J, mechanical / eta {:.1} J, worst-axis RMSE after 5 s {worst_rmse:.5} m",
        start.voltage_v,
        start.current_a,
        start.soc,
        start.max_rotor_speed_radps,
        end.voltage_v,
        end.current_a,
        end.soc,
        end.max_rotor_speed_radps,
        mechanical_j / b.esc_efficiency,
    );
    assert!(end.voltage_v < start.voltage_v - 0.05, "{start:?} -> {end:?}");
    assert!(end.soc < start.soc - 0.1, "{start:?} -> {end:?}");
    assert!(end.max_rotor_speed_radps < start.max_rotor_speed_radps - 20.0, "{start:?} -> {end:?}");
    let ratio = electric_j / (mechanical_j / b.esc_efficiency);
    assert!((ratio - 1.0).abs() < 0.03, "electric / (mechanical / eta) = {ratio}");
    assert!(worst_rmse < 0.05, "{worst_rmse} m");
}

/// Each named pack on its airframe (the pack's file says which): hovering at full charge, the
/// top speed at full duty is the airframe's own top speed the pack's Kv was fitted to (within
/// 0.5 %), and the hover draws a current whose flight time is that of its class (4-40 minutes).
#[test]
fn each_pack_gives_its_airframe_its_top_speed_at_full_charge() {
    for (pack, preset, top_radps) in
        [("crazyflie_250mah_1s", "crazyflie", 2268.9), ("agilicious_1800mah_4s", "agilicious", 2800.0)]
    {
        let sc = Scenario::from_toml_str(&format!(
            "name = \"pack\"\nduration_s = 2.0\ncontrol_period_s = 0.001\ninitial = \"on_reference\"\n[vehicle]\npreset = \"{preset}\"\n[plant]\nmodel = \"rigid_body\"\n[plant.rigid_body.battery]\npack = \"{pack}\"\n[controller]\nkind = \"se3\"\n[trajectory]\nkind = \"hover\"\nposition_m = [0.0, 0.0, 1.0]\n[metrics]\nsettle_time_s = 1.0\n"
        ))
        .expect("parses");
        let r = rotorlab::fly_scenario_logging(&sc, rotorlab::Logging::Scenario).expect("flies");
        assert!(!r.flight.outcome.diverged(), "{pack}: {}", r.flight.outcome);
        let b = r.flight.log.samples[1000].battery.expect("a battery reading");
        let capacity_ah = sc.plant.rigid_body.battery.expect("a battery").capacity_ah;
        let minutes = capacity_ah / b.current_a * 60.0;
        eprintln!(
            "{pack}: {:.3} V, {:.2} A at hover ({minutes:.1} min), top speed {:.1} rad/s",
            b.voltage_v, b.current_a, b.max_rotor_speed_radps
        );
        assert!((b.max_rotor_speed_radps / top_radps - 1.0).abs() < 0.005, "{pack}: {b:?}");
        assert!((4.0..40.0).contains(&minutes), "{pack}: {minutes} min");
    }
}
