//! No allocation per control step once a flight has started: a counting global allocator
//! counts what the loop allocates (`sim::fly_with` recording a thinned log and the streaming
//! metrics, and `sim::fly`) for a flight of N steps and of 2N steps; every controller,
//! both plants, both solvers, with the disturbances that keep state (Dryden turbulence, a
//! sensing delay line, a rotor loss, the paper's sine). The counts must be equal: what a flight
//! allocates (its log, the delay line) is allocated once, before the first step.

use rotorlab::control::*;
use rotorlab::disturbance::{Disturbance, RotorLoss, Sensing, WindConfig};
use rotorlab::metrics::MetricsAccumulator;
use rotorlab::ode::SolverConfig;
use rotorlab::scenario::{PlantKind, Scenario};
use rotorlab::sim::{self, LoopConfig, Thinned};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static COUNT: Cell<u64> = const { Cell::new(0) };
    static ON: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ON.with(Cell::get) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Allocations made by the loop alone, recording as `rotorlab run` does (a log, here thinned
/// to every 3rd sample, and the streaming metrics; both built before, with their room), and by
/// `sim::fly` with its full log.
fn allocations(sc: &Scenario) -> u64 {
    let tr = sc.build_trajectory().unwrap();
    let mut plant = rotorlab::run::build_plant(sc, &tr);
    let mut c = rotorlab::run::build_controller(sc).unwrap();
    let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
    let mut log = sim::new_log(plant.as_ref(), c.as_ref(), &cfg, 3);
    let mut acc =
        MetricsAccumulator::new(&rotorlab::run::metrics_config(sc), sc.control_period_s, sim::steps(&cfg) + 1);
    // On its sensors where the scenario says so (`fly_sensed`; otherwise `fly_with` itself).
    let mut avionics = rotorlab::run::build_avionics(sc);
    COUNT.with(|c| c.set(0));
    ON.with(|o| o.set(true));
    let f = sim::fly_sensed(
        plant.as_mut(),
        c.as_mut(),
        &tr,
        &sc.disturbance,
        avionics.as_mut(),
        &cfg,
        &mut (Thinned { log: &mut log, every: 3 }, &mut acc),
    );
    ON.with(|o| o.set(false));
    assert!(!f.outcome.diverged(), "{}: {}", sc.name, f.outcome);
    let streamed = COUNT.with(Cell::get);
    let mut plant = rotorlab::run::build_plant(sc, &tr);
    let mut c = rotorlab::run::build_controller(sc).unwrap();
    COUNT.with(|c| c.set(0));
    ON.with(|o| o.set(true));
    let f = sim::fly(plant.as_mut(), c.as_mut(), &tr, &sc.disturbance, &cfg);
    ON.with(|o| o.set(false));
    assert!(!f.outcome.diverged(), "{}: {}", sc.name, f.outcome);
    drop(f);
    streamed * 1000 + COUNT.with(Cell::get)
}

/// The disturbances that keep state: Dryden turbulence, a sensing delay line, a rotor loss, the
/// paper's sine.
fn disturbed() -> Disturbance {
    let mut disturbed = Disturbance::paper();
    disturbed.seed = 7;
    disturbed.wind =
        vec![WindConfig::Dryden { mean_mps: [1.0, 0.0, 0.0], w20_mps: 1.0, altitude_m: 10.0, start_s: 0.0 }];
    disturbed.rotor_loss = vec![RotorLoss { rotor: 1, effectiveness: 0.95, time_s: 0.1 }];
    disturbed.sensing = Some(Sensing { delay_s: 0.003, ..Sensing::default() });
    disturbed
}

/// A flight on every sensor (the IMU with its low-pass, late fixes with velocity, baro, mag,
/// telemetry) through each estimator: the filter is built at the first sample, once; nothing
/// after.
#[test]
fn a_flight_on_its_sensors_allocates_nothing_per_step() {
    let sensors: rotorlab::sensors::SensorsConfig = toml::from_str(
        "[imu]\npreset = \"bmi088\"\nlowpass_hz = 200.0\n[position]\npreset = \"gnss_m8n\"\nlatency_s = 0.02\nrate_hz = 100.0\n\
         [baro]\n[mag]\n[rotor_speed]\n",
    )
    .unwrap();
    for est in ["kind = \"ekf\"", "kind = \"mahony\"", "kind = \"truth\""] {
        let mut sc = Scenario::paper_default();
        sc.name = est.into();
        sc.controller = ControllerConfig::Se3(Se3Config::default());
        sc.plant.model = PlantKind::RigidBody;
        sc.sensors = Some(sensors);
        sc.estimator = Some(toml::from_str(est).unwrap());
        sc.initial = rotorlab::scenario::Initial::OnReference;
        sc.metrics.settle_time_s = 0.1;
        sc.duration_s = 0.25;
        let short = allocations(&sc);
        sc.duration_s = 0.5;
        let long = allocations(&sc);
        assert_eq!(short, long, "{est}: {short} allocations for 250 steps, {long} for 500");
    }
}

#[test]
fn a_flight_allocates_nothing_per_step() {
    let controllers = vec![
        ("bsc", ControllerConfig::default()),
        (
            "bsc_sat",
            ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Sat {
                boundary: [0.1; 4],
            })),
        ),
        (
            "fbsc",
            ControllerConfig::Backstepping(BacksteppingConfig::with_switching(SwitchingConfig::Fuzzy {
                boundary: [0.2; 4],
                rate_scale_s: None,
                rate_fraction: None,
                system: None,
                rate_filter_s: 0.0,
            })),
        ),
        ("pid", ControllerConfig::Pid(PidConfig::default())),
        ("se3", ControllerConfig::Se3(Se3Config::default())),
        ("smc", ControllerConfig::SlidingMode(SlidingModeConfig::default())),
        (
            "stsmc",
            ControllerConfig::SlidingMode(SlidingModeConfig {
                law: SlidingLaw::SuperTwisting,
                ..SlidingModeConfig::default()
            }),
        ),
    ];
    let disturbed = disturbed();
    let mut checked = 0;
    for (label, c) in &controllers {
        for plant in [PlantKind::Paper, PlantKind::RigidBody] {
            for (solver, disturbance) in [
                (SolverConfig::default(), Disturbance::none()),
                (SolverConfig::default(), disturbed.clone()),
                (SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 }, Disturbance::none()),
            ] {
                let mut sc = Scenario::paper_default();
                sc.name = format!("{label}-{plant:?}");
                sc.controller = c.clone();
                sc.plant.model = plant;
                sc.solver = solver;
                sc.disturbance = disturbance;
                sc.initial = rotorlab::scenario::Initial::OnReference;
                sc.metrics.settle_time_s = 0.1;
                sc.duration_s = 0.25;
                let short = allocations(&sc);
                sc.duration_s = 0.5;
                let long = allocations(&sc);
                // The counter counts: the log alone is one allocation.
                assert!(short >= 1, "{}: the allocator saw nothing", sc.name);
                assert_eq!(short, long, "{}, {solver:?}: {short} allocations for 250 steps, {long} for 500", sc.name);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 42);
}

/// Allocations made by `sim::fly_lanes` for four plants of `sc`'s kind (masses 0.78-0.84 kg)
/// with the streaming metrics, everything built before the count starts.
fn lane_allocations(sc: &Scenario) -> u64 {
    use rotorlab::plant::{LanePlant, PaperModel, RigidBody};
    fn count<P: LanePlant>(sc: &Scenario, build: impl Fn(rotorlab::vehicle::VehicleParams) -> P) -> u64 {
        let tr = sc.build_trajectory().unwrap();
        let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
        let mut plants: [P; 4] = std::array::from_fn(|l| {
            let mut v = sc.vehicle;
            v.mass_kg = 0.78 + 0.02 * l as f64;
            build(v)
        });
        let mut controllers: [Box<dyn Controller>; 4] =
            std::array::from_fn(|_| rotorlab::run::build_controller(sc).unwrap());
        let mut accs: [MetricsAccumulator; 4] = std::array::from_fn(|_| {
            MetricsAccumulator::new(&rotorlab::run::metrics_config(sc), sc.control_period_s, sim::steps(&cfg) + 1)
        });
        let disturbances = [&sc.disturbance; 4];
        COUNT.with(|c| c.set(0));
        ON.with(|o| o.set(true));
        let flown = sim::fly_lanes(&mut plants, &mut controllers, &tr, disturbances, &cfg, &mut accs);
        ON.with(|o| o.set(false));
        assert!(flown.iter().all(|f| !f.outcome.diverged()), "{}: {:?}", sc.name, flown.map(|f| f.outcome));
        COUNT.with(Cell::get)
    }
    let start = sc.initial_state(&sc.build_trajectory().unwrap());
    match sc.plant.model {
        PlantKind::RigidBody => count(sc, |v| RigidBody::new(v, sc.plant.rigid_body, start, sc.solver)),
        PlantKind::Paper => count(sc, |v| PaperModel::new(v, start, sc.solver)),
    }
}

#[test]
fn flights_in_lanes_allocate_nothing_per_step() {
    let disturbed = disturbed();
    for model in [PlantKind::RigidBody, PlantKind::Paper] {
        for disturbance in [Disturbance::none(), disturbed.clone()] {
            let mut sc = Scenario::paper_default();
            sc.plant.model = model;
            sc.disturbance = disturbance;
            sc.initial = rotorlab::scenario::Initial::OnReference;
            sc.metrics.settle_time_s = 0.1;
            sc.duration_s = 0.25;
            let short = lane_allocations(&sc);
            sc.duration_s = 0.5;
            let long = lane_allocations(&sc);
            assert_eq!(short, long, "{model:?}: {short} allocations for 250 steps in lanes, {long} for 500");
        }
    }
}

/// NMPC allocates per solve, not per step: one buffer of 4N floats in each solve's start, the
/// workspace of OpEn's Lipschitz estimate (`PANOCEngine::init`, not reachable from outside
/// the crate); its cache, the rollout's and the horizon's memory are allocated at construction.
/// Held to at most one allocation per solve: 0.25 s more of flight is 13 solves more at 50 Hz.
#[test]
fn nmpc_allocates_at_most_once_per_solve() {
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        let mut sc = Scenario::paper_default();
        sc.name = format!("nmpc-{plant:?}");
        sc.controller = ControllerConfig::Nmpc(nmpc::NmpcConfig::default());
        sc.plant.model = plant;
        sc.initial = rotorlab::scenario::Initial::OnReference;
        sc.metrics.settle_time_s = 0.1;
        sc.duration_s = 0.25;
        let short = allocations(&sc);
        sc.duration_s = 0.5;
        let long = allocations(&sc);
        // `allocations` gives the streamed flight's count x 1000 + the plain flight's.
        let (streamed, plain) = (long / 1000 - short / 1000, long % 1000 - short % 1000);
        println!("{plant:?}: {streamed} and {plain} allocations more for 250 steps (13 solves) more");
        assert!(streamed <= 13 && plain <= 13, "{plant:?}: {short} allocations for 250 steps, {long} for 500");
    }
}

/// A rigid body with the battery, ground effect and rotor drag on allocates nothing per step,
/// alone and in a group of four (where it flies each body alone).
#[test]
fn bodies_with_battery_ground_effect_and_rotor_drag_allocate_nothing_per_step() {
    let mut sc = Scenario::paper_default();
    sc.name = "effects".into();
    sc.controller = ControllerConfig::Se3(Se3Config::default());
    sc.plant.model = PlantKind::RigidBody;
    let rb = &mut sc.plant.rigid_body;
    rb.battery = Some(rotorlab::plant::BatteryParams {
        cells: 3,
        capacity_ah: 2.2,
        r0_ohm: 0.02,
        r1_ohm: 0.01,
        c1_f: 2000.0,
        kv_rpm_per_v: 900.0,
        esc_bits: 11,
        esc_update_period_s: 0.0025,
        ..Default::default()
    });
    rb.ground_effect = Some(rotorlab::plant::GroundEffect::default());
    rb.rotor_drag = Some(rotorlab::plant::RotorDrag { k_d: 1.19e-4, k_z: 2.32e-4, k_flap: 1e-6 });
    sc.initial = rotorlab::scenario::Initial::OnReference;
    sc.metrics.settle_time_s = 0.1;
    sc.validate().unwrap();
    sc.duration_s = 0.25;
    let (short, short_lanes) = (allocations(&sc), lane_allocations(&sc));
    sc.duration_s = 0.5;
    let (long, long_lanes) = (allocations(&sc), lane_allocations(&sc));
    assert_eq!(short, long, "{short} allocations for 250 steps, {long} for 500");
    assert_eq!(short_lanes, long_lanes, "in lanes: {short_lanes} allocations for 250 steps, {long_lanes} for 500");
}
