//! The sampled control loop: zero-order hold at a fixed control period, the plant integrated
//! between samples (by `crate::ode`), every sample handed to a `Recorder` (a log in memory, the
//! streaming metrics, or both), divergence detected and typed.

pub mod log;

pub use crate::ode::{Solver, SolverConfig, SolverStats};
pub use log::{FlightLog, LoggedReference, Recorder, Sample, SampleParts, Sensed, Thinned};

use crate::control::{update_lanes, Controller, Telemetry, MAX_DIAGNOSTICS};
use crate::disturbance::{Disturbance, Environment};
use crate::estimator::Avionics;
use crate::plant::{LanePlant, Loads, Plant};
use crate::state::{Command, VehicleState};
use crate::trajectory::{PathFollow, Trajectory};
use serde::{Deserialize, Serialize};

/// Bounds past which a flight is declared diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DivergenceLimits {
    /// Largest |phi| or |theta|, rad (default 80 deg: past it the laws' cos guards engage).
    pub max_tilt_rad: f64,
    /// Largest distance from the reference, m.
    pub max_position_error_m: f64,
}

impl Default for DivergenceLimits {
    fn default() -> Self {
        Self { max_tilt_rad: 80f64.to_radians(), max_position_error_m: 50.0 }
    }
}

/// Why a flight ended early.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Divergence {
    /// A NaN or infinity in the state or the command.
    NonFinite,
    /// Tilt past the bound.
    Attitude {
        /// max(|phi|, |theta|) at the sample, rad.
        tilt_rad: f64,
    },
    /// Position error past the bound.
    Position {
        /// Distance from the reference position at the sample, m.
        error_m: f64,
    },
    /// The integrator could not proceed.
    Solver,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Divergence::NonFinite => write!(f, "non-finite state or command"),
            Divergence::Attitude { tilt_rad } => {
                write!(f, "tilt {:.1} deg past the bound", tilt_rad.to_degrees())
            }
            Divergence::Position { error_m } => {
                write!(f, "position error {error_m:.2} m past the bound")
            }
            Divergence::Solver => write!(f, "integrator failure"),
        }
    }
}

/// How a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    /// Flown to the end time.
    Completed,
    /// Ended early.
    Diverged {
        /// When, s: the sample's time (a solver failure: the end of the step it failed on).
        t_s: f64,
        /// Why.
        #[serde(flatten)]
        why: Divergence,
    },
}

impl Outcome {
    /// Whether the flight ended early.
    pub fn diverged(&self) -> bool {
        matches!(self, Outcome::Diverged { .. })
    }

    /// "flew" or "diverged": the outcome column of every CSV.
    pub fn kind(&self) -> &'static str {
        match self {
            Outcome::Completed => "flew",
            Outcome::Diverged { .. } => "diverged",
        }
    }

    /// When the flight ended early, s.
    pub fn diverged_at_s(&self) -> Option<f64> {
        match self {
            Outcome::Completed => None,
            Outcome::Diverged { t_s, .. } => Some(*t_s),
        }
    }
}

/// The one human-readable form: "flew", or "diverged at 0.73 s (tilt 80.2 deg past the bound)".
impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Completed => write!(f, "flew"),
            Outcome::Diverged { t_s, why } => write!(f, "diverged at {t_s:.2} s ({why})"),
        }
    }
}

/// Timing of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Flight duration, s.
    pub duration_s: f64,
    /// Control period T, s: each command is held for one period (zero-order hold).
    pub control_period_s: f64,
    /// Bounds past which the flight is declared diverged.
    pub limits: DivergenceLimits,
}

/// A finished (or ended) flight.
#[derive(Debug, Clone)]
pub struct Flight {
    /// The samples the caller chose to keep (all, every n-th, or none).
    pub log: FlightLog,
    /// How it ended.
    pub outcome: Outcome,
    /// What the integrator did.
    pub solver: SolverStats,
    /// Control samples flown (the log may hold fewer).
    pub samples: usize,
}

/// How a flight ended, whatever was recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flown {
    /// How it ended.
    pub outcome: Outcome,
    /// What the integrator did.
    pub solver: SolverStats,
    /// Control samples flown.
    pub samples: usize,
}

/// Flies `controller` on `plant` along `trajectory`, keeping every sample in the returned log.
/// Sample k is at t = k T; the command computed there (from the measured state, after the
/// actuator limits) is held over [k T, (k+1) T). The last sample is at the end time (its command
/// unapplied).
pub fn fly(
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    trajectory: &dyn Trajectory,
    disturbance: &Disturbance,
    cfg: &LoopConfig,
) -> Flight {
    let mut log = new_log(plant, controller, cfg, 1);
    let f = fly_with(plant, controller, trajectory, disturbance, cfg, &mut log);
    Flight { log, outcome: f.outcome, solver: f.solver, samples: f.samples }
}

/// The number of control periods of a flight (samples: one more).
pub fn steps(cfg: &LoopConfig) -> usize {
    (cfg.duration_s / cfg.control_period_s).round() as usize
}

/// An empty log for this plant and controller with room for every `every`-th sample of the
/// flight `cfg` describes (and its last one), allocated once, before the first step.
pub fn new_log(plant: &dyn Plant, controller: &dyn Controller, cfg: &LoopConfig, every: usize) -> FlightLog {
    let every = every.max(1);
    let names = controller.diagnostic_names();
    let names = &names[..names.len().min(MAX_DIAGNOSTICS)];
    let n = steps(cfg);
    FlightLog::with_capacity(
        plant.name(),
        controller.label(),
        names,
        cfg.control_period_s * every as f64,
        n / every + 2,
    )
}

/// The loop itself: every sample goes to `recorder` (`Recorder::record`, then
/// `Recorder::finish` with the last one), nothing is kept here. No allocation per step.
pub fn fly_with<R: Recorder + ?Sized>(
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    trajectory: &dyn Trajectory,
    disturbance: &Disturbance,
    cfg: &LoopConfig,
    recorder: &mut R,
) -> Flown {
    fly_loop::<R, false>(plant, controller, trajectory, disturbance, None, cfg, recorder)
}

/// `fly_with` on the vehicle's onboard computer (`avionics`: `[sensors]`, `[estimator]`,
/// `computation_delay_s`): at each sample the sensors read the true state, the estimator takes
/// their readings, and the controller sees the estimate (with `estimator.kind = "truth"`, the true state through
/// `disturbance.sensing`, as `fly_with`); rotor-speed telemetry comes through the sensors. Each
/// sample's `Sample::sensed` keeps what the controller saw and the last readings; its command
/// reaches the actuators after the computation delay. Without avionics, `fly_with` itself.
pub fn fly_sensed<R: Recorder + ?Sized>(
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    trajectory: &dyn Trajectory,
    disturbance: &Disturbance,
    avionics: Option<&mut Avionics>,
    cfg: &LoopConfig,
    recorder: &mut R,
) -> Flown {
    match avionics {
        None => fly_loop::<R, false>(plant, controller, trajectory, disturbance, None, cfg, recorder),
        av => fly_loop::<R, true>(plant, controller, trajectory, disturbance, av, cfg, recorder),
    }
}

/// The one loop of `fly_with` and `fly_sensed`, compiled apart for each (`SENSED`): the flight
/// on the truth carries no trace of the onboard computer's code (its branch and its sample
/// stores cost 5-10 % of a flight when compiled in).
#[allow(clippy::too_many_arguments)]
fn fly_loop<R: Recorder + ?Sized, const SENSED: bool>(
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    trajectory: &dyn Trajectory,
    disturbance: &Disturbance,
    mut avionics: Option<&mut Avionics>,
    cfg: &LoopConfig,
    recorder: &mut R,
) -> Flown {
    let dt = cfg.control_period_s;
    let n = steps(cfg);
    let schedule = Schedule { n, fill: SampleFill::of(controller, recorder.reads(), &*plant), cfg };
    let mut env = Environment::new(disturbance, dt);
    let mut k = 0;
    let mut sample = Sample::default();
    // Where the sensors' view is written (`Environment::measured`).
    let mut measured = VehicleState::default();
    let mut path = PathFollow::default();
    let telemetry = controller.reads_telemetry();
    let mut seen = Sensed::default();
    let outcome = loop {
        let t = k as f64 * dt;
        if k > 0 {
            env.begin_sample(t);
        }
        let reference = trajectory.reference_following(t, &mut path);
        let state = plant.state();
        let raw = match avionics.as_deref_mut().filter(|_| SENSED) {
            None => {
                if telemetry {
                    controller.telemetry(&Telemetry { rotor_speeds_radps: plant.rotor_speeds_radps() });
                }
                // The controller sees the sensors' view; the plant and the log keep the truth.
                controller.update(t, dt, env.measured(&state, &mut measured), &reference)
            }
            Some(av) => {
                let readings = av.step(k, &state);
                if let Some(imu) = readings.imu {
                    (seen.gyro_radps, seen.accel_mps2) = (imu.gyro_radps, imu.accel_mps2);
                }
                if let Some(fix) = readings.position {
                    seen.fix_m = fix.position_m;
                }
                if let Some(z) = readings.baro_m {
                    seen.baro_m = z;
                }
                if let Some(m) = readings.mag {
                    seen.mag = m;
                }
                if telemetry {
                    let rotor_speeds_radps = av.rotor_speeds(k, plant.rotor_speeds_radps());
                    controller.telemetry(&Telemetry { rotor_speeds_radps });
                }
                seen.seen = if av.estimates() { *av.view() } else { *env.measured(&state, &mut measured) };
                let computed = controller.update(t, dt, &seen.seen, &reference);
                av.delayed(computed)
            }
        };
        let sensed = (SENSED && avionics.is_some()).then_some(&seen);
        let at = At { k, t, state, raw, reference: &LoggedReference::from(&reference), sensed };
        if let Some(ended) = conclude_sample(at, &schedule, &*plant, controller, &mut env, recorder, &mut sample) {
            break ended;
        }
        if plant.advance(t, t + dt, &sample.command, &env).is_err() {
            // Log what the plant reached; the solver's last state may be non-finite.
            record_last(k, &sample, recorder);
            break Outcome::Diverged { t_s: t + dt, why: Divergence::Solver };
        }
        k += 1;
    };
    Flown { outcome, solver: plant.solver_stats(), samples: k + 1 }
}

/// What `conclude_sample` fills beyond the loop's own needs, for the recorders of a flight
/// (`Recorder::reads`): how many diagnostics (none where no recorder reads them), and whether
/// the delivered wrench.
#[derive(Debug, Clone, Copy)]
struct SampleFill {
    diagnostics: usize,
    delivered: bool,
    /// Whether the plant has a battery (asked once: a plant without one leaves the sample's
    /// `battery` at `None`, not asked every sample).
    battery: bool,
}

impl SampleFill {
    fn of(controller: &dyn Controller, reads: SampleParts, plant: &dyn Plant) -> Self {
        let n = controller.diagnostic_names().len().min(MAX_DIAGNOSTICS);
        SampleFill {
            diagnostics: if reads.diagnostics { n } else { 0 },
            delivered: reads.delivered,
            battery: plant.battery().is_some(),
        }
    }
}

/// Sample k of a flight at t = k T: the plant's state then, the controller's raw command for its
/// measured view, and the reference the log keeps.
#[derive(Clone, Copy)]
struct At<'a> {
    k: usize,
    t: f64,
    state: VehicleState,
    raw: Command,
    reference: &'a LoggedReference,
    /// What the sensors read and the controller saw (`fly_sensed`).
    sensed: Option<&'a Sensed>,
}

/// What a flight's samples are concluded by: its last sample's index, what its recorders read,
/// its limits.
#[derive(Clone, Copy)]
struct Schedule<'a> {
    n: usize,
    fill: SampleFill,
    cfg: &'a LoopConfig,
}

/// One control sample of a flight at t = k T, after the controller: its command (`raw`, for the
/// measured view of `state`, the plant's state at t) through the actuator limits into `sample`
/// with everything the log keeps (the previous sample, k - 1, recorded first), the flight's end
/// decided. Returns how the flight ended, if it ends here (sample k then went to
/// `Recorder::record` and `Recorder::finish`); otherwise sample k's command is to be held over
/// the next period and the sample is recorded by the next call (or `record_last`). The one body of `fly_with` and
/// `fly_lanes`. (An out-parameter: a returned sample was copied, 64 instructions a step.)
#[inline(always)]
fn conclude_sample<R: Recorder + ?Sized>(
    at: At<'_>,
    flight: &Schedule<'_>,
    plant: &dyn Plant,
    controller: &dyn Controller,
    env: &mut Environment,
    recorder: &mut R,
    sample: &mut Sample,
) -> Option<Outcome> {
    let At { k, t, state, raw, reference, sensed } = at;
    let Schedule { n, fill, cfg } = *flight;
    let cmd = env.saturate(raw);
    // Sample k - 1 is recorded now, a control period after it was written, not the moment its
    // narrow stores were made: the recorders' wide loads of it (the log's copy, the metrics)
    // waited on those stores (store-forwarding stalls, a tenth of a logged rigid flight). The
    // recorders see the same calls in the same order; sample k is recorded on the next call,
    // or here if the flight ends here, or by `record_last` if the plant fails after it.
    if k > 0 {
        recorder.record(k - 1, sample);
    }
    // Field by field into place: a sample built aside and copied in was read back with wide
    // loads over the narrow stores that built it. Only the first `fill.diagnostics` are ever
    // written, so the rest keep the zeros they started with.
    sample.t = t;
    sample.state = state;
    sample.reference = *reference;
    sample.command = cmd;
    // Written only on a flight on its sensors: elsewhere it stays `None` (a 176-byte store a
    // sample cost 5 % of a flight).
    if let Some(x) = sensed {
        sample.sensed = Some(*x);
    }
    if fill.delivered {
        sample.delivered = plant.delivered();
    }
    sample.rotor_speeds_radps = plant.rotor_speeds_radps();
    if fill.battery {
        sample.battery = plant.battery();
    }
    if fill.diagnostics > 0 {
        controller.diagnostics(&mut sample.diagnostics[..fill.diagnostics]);
    }
    let why = if !state.is_finite() || !cmd.is_finite() {
        Some(Divergence::NonFinite)
    } else {
        let tilt = state.euler_rad[0].abs().max(state.euler_rad[1].abs());
        let err = (0..3).map(|i| (state.position_m[i] - reference.pos[0][i]).powi(2)).sum::<f64>().sqrt();
        if tilt > cfg.limits.max_tilt_rad {
            Some(Divergence::Attitude { tilt_rad: tilt })
        } else if err > cfg.limits.max_position_error_m {
            Some(Divergence::Position { error_m: err })
        } else {
            None
        }
    };
    if let Some(why) = why {
        record_last(k, sample, recorder);
        return Some(Outcome::Diverged { t_s: t, why });
    }
    if k == n {
        record_last(k, sample, recorder);
        return Some(Outcome::Completed);
    }
    None
}

/// The flight ended at sample k (concluded by `conclude_sample`, not yet recorded): recorded,
/// and the recorder told it was the last.
#[inline]
fn record_last<R: Recorder + ?Sized>(k: usize, sample: &Sample, recorder: &mut R) {
    recorder.record(k, sample);
    recorder.finish(k, sample);
}

/// The number of flights `fly_lanes` flies side by side: four f64 fill a 256-bit register.
pub const LANES: usize = 4;

/// `fly_with` for L flights side by side, their plants integrated in lanes
/// (`LanePlant::advance_lanes`) and the reference read once per sample for all of them: flight
/// l's samples, recorder calls and `Flown` are those `fly_with(plants[l], controllers[l],
/// trajectory, disturbances[l], cfg, recorders[l])` gives, bit for bit (tests/lanes.rs). Each
/// flight ends on its own terms; the others fly on.
pub fn fly_lanes<P: LanePlant, const L: usize, R: Recorder>(
    plants: &mut [P; L],
    controllers: &mut [Box<dyn Controller>; L],
    trajectory: &dyn Trajectory,
    disturbances: [&Disturbance; L],
    cfg: &LoopConfig,
    recorders: &mut [R; L],
) -> [Flown; L] {
    fly_lanes_live(plants, controllers, trajectory, disturbances, cfg, recorders, L)
        .map(|f| f.expect("every lane is live"))
}

/// `fly_lanes` where only the first `live` lanes fly: the others are padding (a group of fewer
/// than L flights in registers of L lanes). A padding lane's plant never moves, its controller
/// is never asked and its recorder never called; it needs only to be a plant that lanes with
/// lane 0 (a clone of it will do). Returns `Some` for the live lanes, in order, `None` after.
pub fn fly_lanes_live<P: LanePlant, const L: usize, R: Recorder>(
    plants: &mut [P; L],
    controllers: &mut [Box<dyn Controller>; L],
    trajectory: &dyn Trajectory,
    disturbances: [&Disturbance; L],
    cfg: &LoopConfig,
    recorders: &mut [R; L],
    live: usize,
) -> [Option<Flown>; L] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX (checked just above), all `fly_lanes_avx` asks of it.
        return unsafe { fly_lanes_avx(plants, controllers, trajectory, disturbances, cfg, recorders, live) };
    }
    fly_lanes_body(plants, controllers, trajectory, disturbances, cfg, recorders, live)
}

/// `fly_lanes_live` compiled for AVX: the loop's own work per lane (the samples' conclusion,
/// the divergence checks) in AVX's three-operand code (the same IEEE operations, so the same
/// numbers).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn fly_lanes_avx<P: LanePlant, const L: usize, R: Recorder>(
    plants: &mut [P; L],
    controllers: &mut [Box<dyn Controller>; L],
    trajectory: &dyn Trajectory,
    disturbances: [&Disturbance; L],
    cfg: &LoopConfig,
    recorders: &mut [R; L],
    live: usize,
) -> [Option<Flown>; L] {
    fly_lanes_body(plants, controllers, trajectory, disturbances, cfg, recorders, live)
}

/// The body of `fly_lanes_live`.
#[inline(always)]
fn fly_lanes_body<P: LanePlant, const L: usize, R: Recorder>(
    plants: &mut [P; L],
    controllers: &mut [Box<dyn Controller>; L],
    trajectory: &dyn Trajectory,
    disturbances: [&Disturbance; L],
    cfg: &LoopConfig,
    recorders: &mut [R; L],
    live: usize,
) -> [Option<Flown>; L] {
    let dt = cfg.control_period_s;
    let n = steps(cfg);
    let schedules: [Schedule<'_>; L] = std::array::from_fn(|l| Schedule {
        n,
        fill: SampleFill::of(controllers[l].as_ref(), recorders[l].reads(), &plants[l]),
        cfg,
    });
    let mut env: [Environment; L] = std::array::from_fn(|l| Environment::new(disturbances[l], dt));
    let telemetry: [bool; L] = std::array::from_fn(|l| controllers[l].reads_telemetry());
    // A padding lane starts as ended (its placeholder is dropped at the end).
    let padding = Flown { outcome: Outcome::Completed, solver: SolverStats::default(), samples: 0 };
    let mut ended: [Option<Flown>; L] = std::array::from_fn(|l| (l >= live).then_some(padding));
    let mut samples = [Sample::default(); L];
    // Each flying lane's state and measured view, rewritten every sample.
    let (mut states, mut measured) = ([VehicleState::default(); L], [VehicleState::default(); L]);
    let mut k = 0;
    // One reference a sample for the group, asked as each flight alone asks it.
    let mut path = PathFollow::default();
    while ended.iter().any(Option::is_none) {
        let t = k as f64 * dt;
        let reference = trajectory.reference_following(t, &mut path);
        // Each flight's state and the view its controller is given; then the controllers, side by
        // side where they can be (`control::update_lanes`); then each sample concluded.
        let flying: [bool; L] = std::array::from_fn(|l| ended[l].is_none());
        if k > 0 {
            for l in (0..L).filter(|l| flying[*l]) {
                env[l].begin_sample(t);
            }
        }
        P::states_lanes(plants, flying, &mut states);
        for l in (0..L).filter(|l| flying[*l] && telemetry[*l]) {
            controllers[l].telemetry(&Telemetry { rotor_speeds_radps: plants[l].rotor_speeds_radps() });
        }
        // The controller sees the sensors' view; the plant and the log keep the truth.
        let mut shown: [Option<&VehicleState>; L] = [None; L];
        for (l, (view, scratch)) in shown.iter_mut().zip(measured.iter_mut()).enumerate() {
            if flying[l] {
                *view = Some(env[l].measured(&states[l], scratch));
            }
        }
        let raw = update_lanes(controllers, t, dt, shown, &reference);
        // What the log keeps of the reference, once for the group.
        let logged = LoggedReference::from(&reference);
        for l in 0..L {
            let Some(raw) = raw[l] else { continue };
            let (plant, controller) = (&plants[l], controllers[l].as_ref());
            let (env, rec, sample) = (&mut env[l], &mut recorders[l], &mut samples[l]);
            let at = At { k, t, state: states[l], raw, reference: &logged, sensed: None };
            if let Some(outcome) = conclude_sample(at, &schedules[l], plant, controller, env, rec, sample) {
                ended[l] = Some(Flown { outcome, solver: plants[l].solver_stats(), samples: k + 1 });
            }
        }
        let active: [bool; L] = std::array::from_fn(|l| ended[l].is_none());
        let cmds: [Command; L] = std::array::from_fn(|l| samples[l].command);
        let loads: [&dyn Loads; L] = std::array::from_fn(|l| &env[l] as &dyn Loads);
        let results = P::advance_lanes(plants, t, t + dt, &cmds, loads, active);
        for l in 0..L {
            if active[l] && results[l].is_err() {
                record_last(k, &samples[l], &mut recorders[l]);
                let outcome = Outcome::Diverged { t_s: t + dt, why: Divergence::Solver };
                ended[l] = Some(Flown { outcome, solver: plants[l].solver_stats(), samples: k + 1 });
            }
        }
        k += 1;
    }
    std::array::from_fn(|l| if l < live { ended[l] } else { None })
}
