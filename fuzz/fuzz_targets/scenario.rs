//! Scenarios: parse, round trip through TOML, fly when short.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rotorlab::Scenario;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(sc) = Scenario::from_toml_str(text) else { return };
    let again = Scenario::from_toml_str(&sc.to_toml_string()).expect("a written scenario reads back");
    assert_eq!(again.to_toml_string(), sc.to_toml_string());
    // Fly only what is cheap: at most 2,000 samples and 20,000 integrator steps.
    let samples = sc.duration_s / sc.control_period_s;
    let cheap_solver = match sc.solver {
        rotorlab::ode::SolverConfig::Rk4 { step_s } => sc.duration_s / step_s <= 20_000.0,
        _ => false,
    };
    if samples <= 2_000.0 && cheap_solver {
        let _ = rotorlab::fly_scenario(&sc);
    }
});
