//! The start check's calibration: circles started from rest at the origin on the paper model,
//! flown by BSC (the paper's gains, 5 s). Where the check flags the start, BSC diverges; where BSC
//! flies, the check does not flag it. One divergence is missed (listed).

use rotorlab::feasibility;
use rotorlab::scenario::Scenario;
use rotorlab::trajectory::TrajectoryConfig;

#[test]
fn flagged_starts_are_the_ones_bsc_diverges_from() {
    let mut misses = Vec::new();
    for altitude_m in [0.0, 0.25, 0.5, 0.75, 1.0] {
        for radius_m in [0.5, 1.0, 1.5] {
            let mut sc = Scenario::paper_default();
            sc.duration_s = 5.0;
            sc.metrics.settle_time_s = 2.0;
            sc.trajectory = TrajectoryConfig::Circle { radius_m, angular_rate_radps: 0.5, altitude_m };
            let tr = sc.build_trajectory().unwrap();
            let f = feasibility::check(&sc, &tr);
            assert!(f.shortfalls.is_empty(), "{f}");
            let diverged = rotorlab::fly_scenario(&sc).unwrap().flight.outcome.diverged();
            let flagged = !f.start.ok;
            assert!(!flagged || diverged, "altitude {altitude_m} radius {radius_m}: flagged, but BSC flew it\n{f}");
            if diverged && !flagged {
                misses.push((altitude_m, radius_m));
            }
        }
    }
    assert_eq!(misses, [(0.25, 1.0)], "the misses changed");
}
