//! FBSC on the paper's disturbed helix, against BSC-sgn.

use rotorlab::control::SwitchingConfig;
use rotorlab::scenario::PlantKind;
use rotorlab::{fly_scenario, RunResult};
use rotorlab_experiment::paper::{PaperCase, PaperController, PaperSettings, PaperTrajectory};

fn fly(c: PaperController) -> RunResult {
    let case = PaperCase {
        plant: PlantKind::Paper,
        trajectory: PaperTrajectory::Helix,
        disturbed: true,
        control_period_s: 0.001,
        controller: c,
    };
    fly_scenario(&case.scenario(&PaperSettings::default())).unwrap()
}

#[test]
fn fbsc_chatters_far_less_than_bsc_on_every_input() {
    let (f, b) = (fly(PaperController::Fbsc), fly(PaperController::Bsc));
    assert!(!f.flight.outcome.diverged() && !b.flight.outcome.diverged());
    for ((i, fi), (_, bi)) in f.metrics.inputs.iter().zip(b.metrics.inputs.iter()) {
        let (tf, tb) = (fi.total_variation, bi.total_variation);
        // Measured ratios are 1.3e-5 (tau_psi) to 2.1e-4 (u_s): the boundary layer removes the sample-rate switching.
        // The stated factor, 100, leaves an order of magnitude of margin.
        assert!(tf * 100.0 < tb, "{i}: FBSC total variation {tf} vs BSC {tb}");
    }
}

#[test]
fn fbsc_steady_state_iae_on_the_disturbed_helix_is_bounded() {
    let m = fly(PaperController::Fbsc).metrics;
    // z: inside the layer the residual surface is s ~ Phi_z delta / Delta_z and e_z ~ s / alpha6:
    // 0.0072 x 1.5 / 3.6 / 14.6 = 2e-4 m, times the 90 s window = 0.019 m s; bound 0.05.
    let z = m.tracking.z.after_settle.iae;
    assert!(z < 0.05, "z {z}");
    // x: the slow, lightly damped x loop of Table 3 (omega_n 1.02, zeta 0.196) still decays from
    // its 1 m start: int_10^inf e^(-zeta omega_n t) / sqrt(1 - zeta^2) dt = 0.69 m s; bound 0.7.
    let x = m.tracking.x.after_settle.iae;
    assert!(x < 0.7, "x {x}");
    // y: a fast loop, centimetre-seconds.
    let y = m.tracking.y.after_settle.iae;
    assert!(y < 0.05, "y {y}");
}

#[test]
fn the_shipped_fuzzy_files_fly_alike() {
    // A user can swap in the .fis or .fcl of the same system: identical flights.
    let case = PaperCase {
        plant: PlantKind::Paper,
        trajectory: PaperTrajectory::Helix,
        disturbed: true,
        control_period_s: 0.001,
        controller: PaperController::Fbsc,
    };
    let mut sc = case.scenario(&PaperSettings { duration_s: 5.0, ..PaperSettings::default() });
    let base = fly_scenario(&sc).unwrap();
    for ext in ["fis", "fcl", "fll"] {
        if let Some(SwitchingConfig::Fuzzy { system, .. }) =
            sc.controller.as_backstepping_mut().map(|b| &mut b.switching)
        {
            *system = Some(format!("{}/../fuzzy/assets/abro2022_fbsc.{ext}", env!("CARGO_MANIFEST_DIR")));
        }
        let r = fly_scenario(&sc).unwrap();
        assert_eq!(r.metrics, base.metrics, "{ext}");
    }
}

#[test]
fn a_low_pass_on_the_rate_input_rescues_fbsc_under_sensor_noise() {
    // Measured: the unfiltered backward difference amplifies 1 cm / 0.3 deg noise by 1/T and the
    // rigid body diverges within 3 s; a 20 ms first-order filter flies the whole helix.
    use rotorlab::disturbance::{Disturbance, Sensing};
    let case = PaperCase {
        plant: PlantKind::RigidBody,
        trajectory: PaperTrajectory::Helix,
        disturbed: false,
        control_period_s: 0.001,
        controller: PaperController::Fbsc,
    };
    let mut sc = case.scenario(&PaperSettings { duration_s: 40.0, ..PaperSettings::default() });
    sc.disturbance = Disturbance { seed: 1, sensing: Some(Sensing::white_noise(0.01, 0.005)), ..Disturbance::none() };
    let raw = fly_scenario(&sc).unwrap();
    assert!(raw.flight.outcome.diverged(), "{}", raw.flight.outcome);
    if let Some(SwitchingConfig::Fuzzy { rate_filter_s, .. }) =
        sc.controller.as_backstepping_mut().map(|b| &mut b.switching)
    {
        *rate_filter_s = 0.02;
    }
    let filtered = fly_scenario(&sc).unwrap();
    assert!(!filtered.flight.outcome.diverged(), "{}", filtered.flight.outcome);
}
