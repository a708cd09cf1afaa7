//! A flight to profile: `cargo run --release -p rotorlab --example profile_flight -- [paper|rigid_body] [bsc|fbsc|se3|pid|smc] [log|nolog] [flights] [duration_s] [rk4|dopri5]`,
//! under `perf record -g` (docs/performance.md). Prints the median wall time per flight.

use rotorlab::control::{
    BacksteppingConfig, ControllerConfig, PidConfig, Se3Config, SlidingModeConfig, SwitchingConfig,
};
use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario_logging, Logging, Scenario};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, d: &'static str| args.get(i).map(String::as_str).unwrap_or(d).to_owned();
    let mut sc = Scenario::paper_default();
    sc.plant.model = match arg(0, "paper").as_str() {
        "paper" => PlantKind::Paper,
        "rigid_body" => PlantKind::RigidBody,
        other => return Err(format!("plant {other:?}: use paper or rigid_body").into()),
    };
    sc.controller = match arg(1, "bsc").as_str() {
        "bsc" => ControllerConfig::default(),
        "fbsc" => ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Fuzzy {
            boundary: rotorlab::control::backstepping::default_boundary(),
            rate_scale_s: None,
            rate_fraction: None,
            system: None,
            rate_filter_s: 0.0,
        })),
        "se3" => ControllerConfig::Se3(Se3Config::default()),
        "pid" => ControllerConfig::Pid(PidConfig::default()),
        "smc" => ControllerConfig::SlidingMode(SlidingModeConfig::default()),
        other => return Err(format!("controller {other:?}: use bsc, fbsc, se3, pid or smc").into()),
    };
    let logging = if arg(2, "nolog") == "log" { Logging::Scenario } else { Logging::Off };
    let flights: usize = arg(3, "20").parse()?;
    sc.duration_s = arg(4, "100").parse()?;
    // The solver: the scenario's RK4, or Dormand-Prince as `fly_helix_100s_dopri5` flies it.
    match arg(5, "rk4").as_str() {
        "rk4" => {}
        "dopri5" => sc.solver = rotorlab::ode::SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 },
        other => return Err(format!("solver {other:?}: use rk4 or dopri5").into()),
    }
    let mut times = Vec::with_capacity(flights);
    for _ in 0..flights {
        let t = Instant::now();
        let r = fly_scenario_logging(&sc, logging)?;
        std::hint::black_box(&r);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!("median {:.2} ms per flight of {} s", times[flights / 2] * 1e3, sc.duration_s);
    Ok(())
}
