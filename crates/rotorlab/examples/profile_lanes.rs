//! Flights side by side in lanes against the same flights one by one, to profile:
//! `cargo run --release -p rotorlab --example profile_lanes -- [lanes|alone] [flights] [duration_s] [bsc|fbsc] [rigid_body|paper]`
//! (the paper helix on the rigid body or the design model, the vehicle's mass varied per flight). Prints the wall time
//! per flight; under `valgrind --tool=callgrind` the instructions per flight (docs/performance.md).

use rotorlab::control::{BacksteppingConfig, ControllerConfig, SwitchingConfig};
use rotorlab::run::{fly_on_logging, Logging};
use rotorlab::scenario::PlantKind;
use rotorlab::{fly_many_off, Scenario};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, d: &'static str| args.get(i).map(String::as_str).unwrap_or(d).to_owned();
    let lanes = match arg(0, "lanes").as_str() {
        "lanes" => true,
        "alone" => false,
        other => return Err(format!("{other:?}: use lanes or alone").into()),
    };
    let flights: usize = arg(1, "8").parse()?;
    let mut base = Scenario::paper_default();
    base.plant.model = match arg(4, "rigid_body").as_str() {
        "rigid_body" => PlantKind::RigidBody,
        "paper" => PlantKind::Paper,
        other => return Err(format!("{other:?}: use rigid_body or paper").into()),
    };
    base.duration_s = arg(2, "30").parse()?;
    if arg(3, "bsc") == "fbsc" {
        base.controller = ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Fuzzy {
            boundary: rotorlab::control::backstepping::default_boundary(),
            rate_scale_s: None,
            rate_fraction: None,
            system: None,
            rate_filter_s: 0.0,
        }));
    }
    let scs: Vec<Scenario> = (0..flights)
        .map(|k| {
            let mut sc = base.clone();
            sc.vehicle.mass_kg = 0.78 + 0.005 * k as f64;
            sc
        })
        .collect();
    let trajectory = base.build_trajectory()?;
    let t = Instant::now();
    let iae: f64 = if lanes {
        fly_many_off(&scs, &trajectory).into_iter().map(|r| r.map(|r| r.metrics.iae_xyz())).sum::<Result<f64, _>>()?
    } else {
        scs.iter()
            .map(|sc| fly_on_logging(sc, &trajectory, Logging::Off).map(|r| r.metrics.iae_xyz()))
            .sum::<Result<f64, _>>()?
    };
    let per = t.elapsed().as_secs_f64() / flights as f64;
    println!(
        "{} flights {}: {:.2} ms per flight of {} s (sum of IAE {iae:.6})",
        flights,
        if lanes { "in lanes" } else { "one by one" },
        per * 1e3,
        base.duration_s
    );
    Ok(())
}
