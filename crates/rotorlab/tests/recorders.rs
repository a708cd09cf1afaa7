//! The recorders of a flight agree with what is computed afterwards: the streaming metrics give
//! the same bits as `metrics::compute` on the full log, a thinned log holds the samples
//! `FlightLog::decimated` keeps, and `Logging::Off` changes nothing but the log.

use rotorlab::metrics::{self, MetricsAccumulator};
use rotorlab::scenario::{PlantKind, Scenario};
use rotorlab::sim::{self, LoopConfig, Thinned};
use rotorlab::{fly_scenario, fly_scenario_logging, Logging};

fn scenarios() -> Vec<Scenario> {
    let mut v = Vec::new();
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        let mut sc = Scenario::paper_default();
        sc.plant.model = plant;
        sc.duration_s = 12.5;
        sc.disturbance = rotorlab::disturbance::Disturbance::paper();
        v.push(sc);
    }
    // A flight that diverges: the recorders see its last sample too.
    let mut sc = Scenario::paper_default();
    sc.plant.model = PlantKind::RigidBody;
    sc.initial = rotorlab::scenario::Initial::at_rest([0.0, 0.0, 0.0]);
    sc.trajectory =
        rotorlab::trajectory::TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 0.5, altitude_m: 1.0 };
    sc.duration_s = 5.0;
    sc.metrics.settle_time_s = 2.0;
    v.push(sc);
    v
}

#[test]
fn streamed_metrics_equal_those_of_the_log_bit_for_bit() {
    let mut diverged = 0;
    for sc in scenarios() {
        let r = fly_scenario(&sc).unwrap();
        diverged += r.flight.outcome.diverged() as usize;
        let after = metrics::compute(&r.flight.log, &rotorlab::run::metrics_config(&sc));
        assert_eq!(format!("{:?}", r.metrics), format!("{after:?}"), "{:?}", sc.plant.model);
        assert_eq!(r.flight.samples, r.flight.log.samples.len());
        let off = fly_scenario_logging(&sc, Logging::Off).unwrap();
        assert_eq!(format!("{:?}", off.metrics), format!("{after:?}"));
        assert_eq!(off.flight.outcome, r.flight.outcome);
        assert_eq!(off.flight.samples, r.flight.samples);
        assert!(off.flight.log.samples.is_empty());
    }
    assert_eq!(diverged, 1, "the third scenario diverges, the others fly");
}

#[test]
fn a_thinned_log_keeps_what_decimation_keeps() {
    for sc in scenarios() {
        for every in [1, 7, 10, 1000] {
            let full = fly_scenario(&sc).unwrap();
            let mut thin_sc = sc.clone();
            thin_sc.output.log_every = every;
            let thin = fly_scenario(&thin_sc).unwrap();
            let want = full.flight.log.decimated(every);
            assert_eq!(thin.flight.log.samples, want.samples, "every {every}");
            assert_eq!(thin.flight.log.control_period_s, want.control_period_s);
            assert_eq!(format!("{:?}", thin.metrics), format!("{:?}", full.metrics));
        }
    }
}

#[test]
fn recording_into_a_tuple_feeds_both() {
    let sc = &scenarios()[0];
    let tr = sc.build_trajectory().unwrap();
    let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
    let mut plant = rotorlab::run::build_plant(sc, &tr);
    let mut c = rotorlab::run::build_controller(sc).unwrap();
    let mut log = sim::new_log(plant.as_ref(), c.as_ref(), &cfg, 1);
    let mut acc = MetricsAccumulator::new(&rotorlab::run::metrics_config(sc), sc.control_period_s, 0);
    let f = sim::fly_with(
        plant.as_mut(),
        c.as_mut(),
        &tr,
        &sc.disturbance,
        &cfg,
        &mut (Thinned { log: &mut log, every: 1 }, &mut acc),
    );
    assert_eq!(log.samples.len(), f.samples);
    assert_eq!(
        format!("{:?}", acc.finish()),
        format!("{:?}", metrics::compute(&log, &rotorlab::run::metrics_config(sc)))
    );
}

/// Every call a recorder gets: (k, t of the sample, whether it was `finish`).
#[derive(Default)]
struct Calls(Vec<(usize, f64, bool)>);

impl sim::Recorder for Calls {
    fn record(&mut self, k: usize, s: &sim::Sample) {
        self.0.push((k, s.t, false));
    }
    fn finish(&mut self, k: usize, last: &sim::Sample) {
        self.0.push((k, last.t, true));
    }
}

/// A plant whose solver fails in the interval that starts at `fail_at_s`.
struct FailingPlant {
    inner: Box<dyn rotorlab::plant::Plant>,
    fail_at_s: f64,
}

impl rotorlab::plant::Plant for FailingPlant {
    fn name(&self) -> &'static str {
        "failing"
    }
    fn state(&self) -> rotorlab::state::VehicleState {
        self.inner.state()
    }
    fn advance(
        &mut self,
        t0: f64,
        t1: f64,
        cmd: &rotorlab::state::Command,
        loads: &dyn rotorlab::plant::Loads,
    ) -> Result<(), rotorlab::ode::SolverFailure> {
        if t0 >= self.fail_at_s {
            return Err(rotorlab::ode::SolverFailure::NonFinite { t: t0 });
        }
        self.inner.advance(t0, t1, cmd, loads)
    }
    fn solver_stats(&self) -> rotorlab::ode::SolverStats {
        self.inner.solver_stats()
    }
}

/// The loop records sample k a control period late (after the stores that wrote it), so its
/// recorders must still see record(0), record(1), ..., record(k) and then finish(k), each
/// sample with its own time, however the flight ends: completed, diverged, or the plant's
/// solver failing after the last sample was concluded.
#[test]
fn recorders_see_every_sample_once_in_order_and_then_the_last_again() {
    let check = |calls: &Calls, flown: &sim::Flown, dt: f64, why: &str| {
        let n = flown.samples;
        assert_eq!(calls.0.len(), n + 1, "{why}: {n} samples and one finish");
        for (k, &(got_k, t, fin)) in calls.0[..n].iter().enumerate() {
            assert_eq!((got_k, fin), (k, false), "{why}: call {k}");
            assert_eq!(t, k as f64 * dt, "{why}: sample {k}'s time");
        }
        assert_eq!(calls.0[n], (n - 1, (n - 1) as f64 * dt, true), "{why}: the finish");
    };
    let mut outcomes = Vec::new();
    for sc in scenarios() {
        let tr = sc.build_trajectory().unwrap();
        let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
        let mut plant = rotorlab::run::build_plant(&sc, &tr);
        let mut c = rotorlab::run::build_controller(&sc).unwrap();
        let mut calls = Calls::default();
        let f = sim::fly_with(plant.as_mut(), c.as_mut(), &tr, &sc.disturbance, &cfg, &mut calls);
        check(&calls, &f, sc.control_period_s, &format!("{:?}", f.outcome));
        outcomes.push(f.outcome);
    }
    assert!(outcomes.iter().any(|o| o.diverged()) && outcomes.iter().any(|o| !o.diverged()));

    // The solver fails in the interval after sample 250.
    let sc = &scenarios()[0];
    let tr = sc.build_trajectory().unwrap();
    let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
    let inner = rotorlab::run::build_plant(sc, &tr);
    let mut plant = FailingPlant { inner, fail_at_s: 250.0 * sc.control_period_s - 1e-9 };
    let mut c = rotorlab::run::build_controller(sc).unwrap();
    let mut calls = Calls::default();
    let f = sim::fly_with(&mut plant, c.as_mut(), &tr, &sc.disturbance, &cfg, &mut calls);
    assert!(matches!(f.outcome, sim::Outcome::Diverged { why: sim::Divergence::Solver, .. }), "{:?}", f.outcome);
    assert_eq!(f.samples, 251);
    check(&calls, &f, sc.control_period_s, "solver failure");
}

/// A recorder that reads only the core of a sample (the metrics) beside one that reads all
/// (the log) gets all: the parts a flight fills are those any of its recorders reads. Alone,
/// the metrics leave the controller's diagnostics and the delivered wrench unasked, and their
/// numbers do not move.
#[test]
fn the_parts_filled_are_those_some_recorder_reads() {
    use rotorlab::sim::{Recorder, SampleParts};
    let sc = &scenarios()[1]; // the rigid body: it has a delivered wrench
    let tr = sc.build_trajectory().unwrap();
    let cfg = LoopConfig { duration_s: 2.0, control_period_s: sc.control_period_s, limits: sc.limits };
    let mut log = {
        let plant = rotorlab::run::build_plant(sc, &tr);
        let c = rotorlab::run::build_controller(sc).unwrap();
        sim::new_log(plant.as_ref(), c.as_ref(), &cfg, 1)
    };
    let mcfg = rotorlab::run::metrics_config(sc);
    let mut alone = MetricsAccumulator::new(&mcfg, sc.control_period_s, 0);
    let mut beside = MetricsAccumulator::new(&mcfg, sc.control_period_s, 0);
    assert_eq!(alone.reads(), SampleParts::CORE);
    assert_eq!(().reads(), SampleParts::CORE);
    assert_eq!((&mut alone, ()).reads(), SampleParts::CORE);
    assert_eq!((Thinned { log: &mut log, every: 1 }, &mut beside).reads(), SampleParts::ALL);
    let fly = |rec: &mut dyn Recorder| {
        let mut plant = rotorlab::run::build_plant(sc, &tr);
        let mut c = rotorlab::run::build_controller(sc).unwrap();
        sim::fly_with(plant.as_mut(), c.as_mut(), &tr, &sc.disturbance, &cfg, rec)
    };
    fly(&mut alone);
    fly(&mut (Thinned { log: &mut log, every: 1 }, &mut beside));
    assert_eq!(format!("{:?}", alone.finish()), format!("{:?}", beside.finish()));
    let last = log.samples.last().unwrap();
    assert!(last.delivered.is_some() && last.diagnostics[..4].iter().any(|d| *d != 0.0), "{last:?}");
}
