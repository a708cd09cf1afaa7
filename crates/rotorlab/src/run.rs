//! A scenario built and flown: the plant and controller it names, the loop, the metrics. The one
//! entry point the experiment crate, the CLI and the bindings fly through.

use crate::control::optimizer::OptimizerReport;
use crate::control::Controller;
use crate::error::{FieldError, Within};
use crate::estimator::Avionics;
use crate::metrics::{Metrics, MetricsAccumulator, MetricsConfig};
use crate::plant::{LanePlant, Plant};
use crate::scenario::Scenario;
use crate::sim::{self, Flight, FlightLog, LoopConfig, Recorder, Sample, Thinned, LANES};
use crate::trajectory::{BuiltTrajectory, Trajectory};

/// The plant a scenario asks for, with the plant's true parameters, at the scenario's start on
/// `trajectory` (its built trajectory).
pub fn build_plant(sc: &Scenario, trajectory: &dyn Trajectory) -> Box<dyn Plant> {
    sc.plant.build(sc.vehicle, sc.initial_state(trajectory), sc.solver)
}

/// The controller a scenario asks for, on its nominal parameters only. Fails only where a fuzzy
/// system file cannot be read (validation already tried it); the key is the full dotted one.
pub fn build_controller(sc: &Scenario) -> Result<Box<dyn Controller>, FieldError> {
    let ctx = crate::control::BuildContext { rotors: sc.plant.rotors(), control_period_s: sc.control_period_s };
    sc.controller.build_for(sc.controller_nominal(), ctx).within("controller")
}

/// The metrics settings of a scenario. The thrust's energy is of its deviation from the weight
/// of the vehicle that flies (the plant's `[vehicle]`), whatever the controller believes (its
/// own `nominal`, a `[disturbance.mismatch]`): contenders on one vehicle are measured from one
/// offset.
pub fn metrics_config(sc: &Scenario) -> MetricsConfig {
    MetricsConfig {
        settle_time_s: sc.metrics.settle_time_s,
        hf_cutoff_hz: sc.metrics.hf_cutoff_hz,
        weight_n: sc.vehicle.weight_n(),
        rotor_torque_constant: sc.plant.rotor_torque_constant(),
        settling_tolerance_m: sc.metrics.settling_tolerance_m,
    }
}

/// A flown scenario with its metrics and what building its trajectory had to say.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The flight; its log holds the samples `Logging` asked for (none for `Logging::Off`).
    pub flight: Flight,
    /// Always from every control sample, whatever the log keeps.
    pub metrics: Metrics,
    /// Warnings of the trajectory's build (a CSV file's derivatives, a limit not met).
    pub warnings: Vec<String>,
    /// What the controller's online optimiser did (NMPC), where it has one.
    pub optimizer: Option<OptimizerReport>,
}

/// What the flight log keeps. The metrics are folded in from every control sample while the
/// vehicle flies, whatever the log keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Logging {
    /// Every `output.log_every`-th sample of the scenario and the last one (the default: all).
    Scenario,
    /// No samples: a flight flown for its outcome and metrics (Monte Carlo, tuning).
    Off,
}

/// Validates and flies a scenario (the limits on its size and work are checked before anything
/// is allocated), keeping the samples `output.log_every` asks for.
///
/// ```
/// use rotorlab::{fly_scenario, Scenario};
/// // The paper's helix under BSC on its design model, shortened to 5 s.
/// let mut sc = Scenario::paper_default();
/// sc.duration_s = 5.0;
/// sc.metrics.settle_time_s = 2.0;
/// let r = fly_scenario(&sc)?;
/// assert!(!r.flight.outcome.diverged());
/// assert_eq!(r.flight.log.samples.len(), 5001); // every 1 ms sample and t = 0
/// println!("worst-axis RMSE after t_s: {:.4} m", r.metrics.worst_rmse_after_settle_m());
/// # Ok::<(), rotorlab::FieldError>(())
/// ```
pub fn fly_scenario(sc: &Scenario) -> Result<RunResult, FieldError> {
    fly_scenario_logging(sc, Logging::Scenario)
}

/// `fly_scenario` with the log's content chosen by the caller.
pub fn fly_scenario_logging(sc: &Scenario, logging: Logging) -> Result<RunResult, FieldError> {
    sc.validate()?;
    let trajectory: BuiltTrajectory = sc.build_trajectory()?;
    fly_on_logging(sc, &trajectory, logging)
}

/// Flies a validated scenario on its already built trajectory (`Scenario::build_trajectory`):
/// for a caller that checks or draws the trajectory too and should not solve or read it twice.
pub fn fly_on(sc: &Scenario, trajectory: &BuiltTrajectory) -> Result<RunResult, FieldError> {
    fly_on_logging(sc, trajectory, Logging::Scenario)
}

/// `fly_on`, handing `tap` each sample the log keeps at the moment it keeps it (in the log's
/// order, with the log so far beside it for its header): a caller can start on what it makes
/// of the log (`rotorlab run` formats the CSV rows on another core) while the vehicle still
/// flies. The flight, its log and its metrics are those of `fly_on`, bit for bit.
pub fn fly_on_tapped(
    sc: &Scenario,
    trajectory: &BuiltTrajectory,
    tap: &mut dyn FnMut(&FlightLog, &Sample),
) -> Result<RunResult, FieldError> {
    fly_kept(sc, trajectory, Logging::Scenario, Some(tap))
}

/// `fly_on` with the log's content chosen by the caller.
pub fn fly_on_logging(sc: &Scenario, trajectory: &BuiltTrajectory, logging: Logging) -> Result<RunResult, FieldError> {
    fly_kept(sc, trajectory, logging, None)
}

/// What `fly_on_tapped` hands each kept sample to.
type Tap<'t> = &'t mut dyn FnMut(&FlightLog, &Sample);

/// Hands the log's newly kept sample to a tap after `Thinned` keeps it.
struct Tapped<'a, 't> {
    thinned: Thinned<'a>,
    tap: Tap<'t>,
}

impl Tapped<'_, '_> {
    fn pass_on(&mut self, before: usize) {
        let log = &*self.thinned.log;
        if let (true, Some(s)) = (log.samples.len() > before, log.samples.last()) {
            (self.tap)(log, s);
        }
    }
}

impl Recorder for Tapped<'_, '_> {
    fn record(&mut self, k: usize, s: &Sample) {
        let before = self.thinned.log.samples.len();
        self.thinned.record(k, s);
        self.pass_on(before);
    }
    fn finish(&mut self, k: usize, last: &Sample) {
        let before = self.thinned.log.samples.len();
        self.thinned.finish(k, last);
        self.pass_on(before);
    }
}

fn fly_kept(
    sc: &Scenario,
    trajectory: &BuiltTrajectory,
    logging: Logging,
    tap: Option<Tap<'_>>,
) -> Result<RunResult, FieldError> {
    let mut plant = build_plant(sc, trajectory);
    let mut controller = build_controller(sc)?;
    let mut avionics = build_avionics(sc);
    let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
    let n = sim::steps(&cfg) + 1;
    let mut acc = MetricsAccumulator::new(&metrics_config(sc), sc.control_period_s, n);
    let (log, flown) = match logging {
        Logging::Off => {
            let log = sim::new_log(plant.as_ref(), controller.as_ref(), &LoopConfig { duration_s: 0.0, ..cfg }, 1);
            let av = avionics.as_mut();
            let f =
                sim::fly_sensed(plant.as_mut(), controller.as_mut(), trajectory, &sc.disturbance, av, &cfg, &mut acc);
            (log, f)
        }
        Logging::Scenario => {
            let every = sc.output.log_every.max(1);
            let mut log = sim::new_log(plant.as_ref(), controller.as_ref(), &cfg, every);
            let thinned = Thinned { log: &mut log, every };
            // Without a tap the loop records as it always did (no check per sample).
            let f = match tap {
                None => {
                    let mut rec = (thinned, &mut acc);
                    let av = avionics.as_mut();
                    sim::fly_sensed(
                        plant.as_mut(),
                        controller.as_mut(),
                        trajectory,
                        &sc.disturbance,
                        av,
                        &cfg,
                        &mut rec,
                    )
                }
                Some(tap) => {
                    let mut rec = (Tapped { thinned, tap }, &mut acc);
                    let av = avionics.as_mut();
                    sim::fly_sensed(
                        plant.as_mut(),
                        controller.as_mut(),
                        trajectory,
                        &sc.disturbance,
                        av,
                        &cfg,
                        &mut rec,
                    )
                }
            };
            (log, f)
        }
    };
    let metrics = acc.finish();
    let flight = Flight { log, outcome: flown.outcome, solver: flown.solver, samples: flown.samples };
    let optimizer = controller.optimizer_report();
    Ok(RunResult { flight, metrics, warnings: trajectory.warnings.clone(), optimizer })
}

/// Flies validated scenarios on one built trajectory: result i is `fly_on_logging(&scs[i],
/// trajectory, logging)`'s, bit for bit. Consecutive groups of `sim::LANES` plants of one kind
/// (rigid bodies or design models) on one loop timing and RK4 step fly side by side
/// (`sim::fly_lanes`: their plants integrated in lanes, the reference read once for the
/// group), and so does a last group of `MIN_LIVE_LANES` or more (its empty lanes padding);
/// every other scenario flies on its own.
/// What campaigns call for many flights on one path.
pub fn fly_many(
    scs: &[Scenario],
    trajectory: &BuiltTrajectory,
    logging: Logging,
) -> Vec<Result<RunResult, FieldError>> {
    let mut out = Vec::with_capacity(scs.len());
    for group in scs.chunks(LANES) {
        match fly_group_in_lanes(group, trajectory, logging) {
            Some(rs) => out.extend(rs),
            None => out.extend(group.iter().map(|sc| fly_on_logging(sc, trajectory, logging))),
        }
    }
    out
}

/// `fly_many` for outcome and metrics only (`Logging::Off`): what Monte Carlo and tuning call.
pub fn fly_many_off(scs: &[Scenario], trajectory: &BuiltTrajectory) -> Vec<Result<RunResult, FieldError>> {
    fly_many(scs, trajectory, Logging::Off)
}

/// Validates and flies scenarios: result i is `fly_scenario_logging(&scs[i], logging)`'s, bit
/// for bit (its error too).
/// A run of consecutive valid scenarios with one trajectory (the same
/// `trajectory`, `yaw` and `duration_s`) builds it once and flies through `fly_many`: plants of
/// one kind side by side in lanes. What a campaign calls for the flights of one path (Monte
/// Carlo's vehicles, a tuning candidate's training flights, a cell's contenders).
///
/// ```
/// use rotorlab::run::fly_all;
/// use rotorlab::{Logging, Scenario};
/// // Four vehicles of other masses on one path: they fly side by side in lanes.
/// let scs: Vec<Scenario> = [0.7, 0.8, 0.9, 1.0]
///     .iter()
///     .map(|&m| {
///         let mut sc = Scenario::paper_default();
///         sc.duration_s = 3.0;
///         sc.metrics.settle_time_s = 1.0;
///         sc.vehicle.mass_kg = m;
///         sc
///     })
///     .collect();
/// let results = fly_all(&scs, Logging::Off);
/// assert_eq!(results.len(), 4);
/// for r in results {
///     assert!(r?.flight.log.samples.is_empty()); // Logging::Off: outcome and metrics only
/// }
/// # Ok::<(), rotorlab::FieldError>(())
/// ```
pub fn fly_all(scs: &[Scenario], logging: Logging) -> Vec<Result<RunResult, FieldError>> {
    let mut out: Vec<Result<RunResult, FieldError>> = Vec::with_capacity(scs.len());
    let mut i = 0;
    while i < scs.len() {
        if let Err(e) = scs[i].validate() {
            out.push(Err(e));
            i += 1;
            continue;
        }
        // The valid scenarios from i on that share scs[i]'s trajectory.
        let mut j = i + 1;
        while j < scs.len() && same_path(&scs[i], &scs[j]) && scs[j].validate().is_ok() {
            j += 1;
        }
        match scs[i].build_trajectory() {
            Ok(trajectory) => out.extend(fly_many(&scs[i..j], &trajectory, logging)),
            Err(e) => out.extend(std::iter::repeat_n(Err(e), j - i)),
        }
        i = j;
    }
    out
}

/// `fly_all` for outcome and metrics only (`Logging::Off`).
pub fn fly_all_off(scs: &[Scenario]) -> Vec<Result<RunResult, FieldError>> {
    fly_all(scs, Logging::Off)
}

/// Whether two scenarios fly one built trajectory (what `fly_all` builds once for a run of them).
pub fn same_path(a: &Scenario, b: &Scenario) -> bool {
    a.trajectory == b.trajectory && a.yaw == b.yaw && a.duration_s == b.duration_s
}

/// Whether two scenarios can fly side by side in lanes, as far as the scenario tells (the plants
/// built must still agree, `LanePlant::lanes_with`): one path, one plant kind, one loop timing.
/// A campaign orders its flights by this to fill the lanes.
/// A flight on its sensors (`[sensors]` or `[estimator]`) flies alone (`sim::fly_sensed`).
pub fn may_share_lanes(a: &Scenario, b: &Scenario) -> bool {
    same_path(a, b)
        && a.plant.model == b.plant.model
        && loop_config(a) == loop_config(b)
        && !flies_on_sensors(a)
        && !flies_on_sensors(b)
}

/// Whether the scenario flies on its onboard computer (`sim::fly_sensed`): sensors, an
/// estimator or a computation delay.
pub fn flies_on_sensors(sc: &Scenario) -> bool {
    sc.sensors.is_some() || sc.estimator.is_some() || sc.computation_delay_s > 0.0
}

/// The flight's sensors and estimator, where the scenario has them.
pub fn build_avionics(sc: &Scenario) -> Option<Avionics> {
    flies_on_sensors(sc).then(|| {
        Avionics::new(
            &sc.sensors.unwrap_or_default(),
            &sc.estimator.unwrap_or_default(),
            sc.control_period_s,
            sc.disturbance.seed,
            sc.vehicle.gravity_mps2,
        )
        .with_delay(sc.computation_delay_s, sc.control_period_s)
    })
}

/// The scenarios' indices in groups that `fly_all` flies side by side in lanes: the scenarios
/// that may share lanes with each other (`may_share_lanes`) in order of first appearance, each
/// such class cut into groups of `LANES` (its last group shorter). A campaign that flies its
/// flights in any order (each result is its own flight's) hands `fly_all` one group at a time.
/// A scenario is looked for among the `LANE_CLASSES_SEARCHED` classes seen last (so that many
/// scenarios on as many paths cost no quadratic time; one whose class is older starts a new one:
/// fewer shared lanes, the same results).
pub fn lane_groups(scs: &[&Scenario]) -> Vec<Vec<usize>> {
    let mut classes: Vec<Vec<usize>> = Vec::new();
    for (i, sc) in scs.iter().enumerate() {
        let recent = classes.len().saturating_sub(LANE_CLASSES_SEARCHED);
        match classes[recent..].iter_mut().rev().find(|c| may_share_lanes(scs[c[0]], sc)) {
            Some(c) => c.push(i),
            None => classes.push(vec![i]),
        }
    }
    classes.iter().flat_map(|c| c.chunks(LANES).map(<[usize]>::to_vec)).collect()
}

/// How many of the latest classes `lane_groups` looks a scenario up in.
pub const LANE_CLASSES_SEARCHED: usize = 32;

/// The smallest group flown in lanes: fewer flights gain nothing over flying alone (measured:
/// docs/performance.md, eighth pass).
pub const MIN_LIVE_LANES: usize = 3;

fn loop_config(sc: &Scenario) -> LoopConfig {
    LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits }
}

/// A group of up to `LANES` scenarios flown in lanes, or None where they cannot be (fewer than
/// `MIN_LIVE_LANES`; another plant, timing or solver; a controller that does not build: each then
/// flies, or fails, alone). The lanes past the group's end are padding: copies of its first
/// flight that never move.
fn fly_group_in_lanes(
    group: &[Scenario],
    trajectory: &BuiltTrajectory,
    logging: Logging,
) -> Option<Vec<Result<RunResult, FieldError>>> {
    let first = group.first()?;
    if group.iter().any(|sc| sc.plant.model != first.plant.model || flies_on_sensors(sc)) {
        return None;
    }
    first.plant.with_lane_plant(GroupInLanes { group, trajectory, logging })
}

/// `fly_group_in_lanes`'s work, handed the group's plant type by `plant/` (the one place that
/// matches on plant kinds).
struct GroupInLanes<'a> {
    group: &'a [Scenario],
    trajectory: &'a BuiltTrajectory,
    logging: Logging,
}

impl crate::plant::LaneJob for GroupInLanes<'_> {
    type Out = Option<Vec<Result<RunResult, FieldError>>>;
    fn run<P: LanePlant + 'static>(
        self,
        build: impl Fn(
            &crate::plant::PlantConfig,
            crate::vehicle::VehicleParams,
            crate::state::VehicleState,
            crate::ode::SolverConfig,
        ) -> P,
    ) -> Self::Out {
        let trajectory = self.trajectory;
        fly_group_of(self.group, trajectory, self.logging, |sc| {
            build(&sc.plant, sc.vehicle, sc.initial_state(trajectory), sc.solver)
        })
    }
}

/// `fly_group_in_lanes` on plants of one kind, `build` making each (as `PlantConfig::build` does).
fn fly_group_of<P: LanePlant>(
    group: &[Scenario],
    trajectory: &BuiltTrajectory,
    logging: Logging,
    build: impl Fn(&Scenario) -> P,
) -> Option<Vec<Result<RunResult, FieldError>>> {
    let live = group.len();
    if !(MIN_LIVE_LANES..=LANES).contains(&live) {
        return None;
    }
    let cfg = loop_config(&group[0]);
    if group.iter().any(|sc| loop_config(sc) != cfg) {
        return None;
    }
    // Lane l flies group[l]; a padding lane holds group[0] again.
    let sc_of = |l: usize| &group[if l < live { l } else { 0 }];
    let mut plants: [P; LANES] = std::array::from_fn(|l| build(sc_of(l)));
    if !plants.iter().all(|p| p.lanes_with(&plants[0])) {
        return None;
    }
    let built: Vec<Box<dyn Controller>> =
        (0..LANES).map(|l| build_controller(sc_of(l))).collect::<Result<_, _>>().ok()?;
    let mut controllers: [Box<dyn Controller>; LANES] = built.try_into().ok()?;
    let every: [usize; LANES] = std::array::from_fn(|l| sc_of(l).output.log_every.max(1));
    let mut logs: [FlightLog; LANES] = std::array::from_fn(|l| {
        // As `fly_kept` makes them: room for the kept samples, or an empty log at the loop's rate.
        match logging {
            Logging::Scenario if l < live => sim::new_log(&plants[l], controllers[l].as_ref(), &cfg, every[l]),
            _ => sim::new_log(&plants[l], controllers[l].as_ref(), &LoopConfig { duration_s: 0.0, ..cfg }, 1),
        }
    });
    let n = sim::steps(&cfg) + 1;
    let mut accs: [MetricsAccumulator; LANES] = std::array::from_fn(|l| {
        let capacity = if l < live { n } else { 0 };
        MetricsAccumulator::new(&metrics_config(sc_of(l)), cfg.control_period_s, capacity)
    });
    let disturbances = std::array::from_fn(|l| &sc_of(l).disturbance);
    let flown = match logging {
        Logging::Off => {
            sim::fly_lanes_live(&mut plants, &mut controllers, trajectory, disturbances, &cfg, &mut accs, live)
        }
        Logging::Scenario => {
            let (mut logs_each, mut accs_each) = (logs.each_mut().into_iter(), accs.each_mut().into_iter());
            let mut recorders: [(Thinned<'_>, &mut MetricsAccumulator); LANES] = std::array::from_fn(|l| {
                let log = logs_each.next().expect("one log per lane");
                (Thinned { log, every: every[l] }, accs_each.next().expect("one accumulator per lane"))
            });
            sim::fly_lanes_live(&mut plants, &mut controllers, trajectory, disturbances, &cfg, &mut recorders, live)
        }
    };
    let results = logs.into_iter().zip(accs).zip(flown).zip(&controllers).take(live).map(|(((log, acc), f), c)| {
        let f = f.expect("a live lane has flown");
        let flight = Flight { log, outcome: f.outcome, solver: f.solver, samples: f.samples };
        let optimizer = c.optimizer_report();
        Ok(RunResult { flight, metrics: acc.finish(), warnings: trajectory.warnings.clone(), optimizer })
    });
    Some(results.collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{ControllerConfig, PidConfig};

    /// The one vehicle of a scenario's metrics is the plant's; the controller's own model (its
    /// `nominal`, the mismatch entry) is what `controller_nominal` builds it on.
    #[test]
    fn the_metrics_measure_the_vehicle_that_flies_and_the_controller_builds_on_its_belief() {
        let mut sc = Scenario::paper_default();
        let truth = sc.vehicle.weight_n();
        sc.disturbance.mismatch =
            Some(crate::disturbance::Mismatch { mass_fraction: 0.2, inertia_fraction: 0.0, arm_fraction: 0.0 });
        assert_eq!(metrics_config(&sc).weight_n, truth);
        assert!((sc.controller_nominal().weight_n() - 1.2 * truth).abs() < 1e-12);
        let mut own = sc.vehicle;
        own.mass_kg *= 0.5;
        sc.controller = ControllerConfig::Pid(PidConfig { nominal: Some(own), ..PidConfig::default() });
        assert_eq!(sc.controller.spec().nominal(), Some(own));
        assert_eq!(metrics_config(&sc).weight_n, truth, "a contender's own model moves no offset");
        assert!((sc.controller_nominal().weight_n() - 0.6 * truth).abs() < 1e-12);
    }
}
