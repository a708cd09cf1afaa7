//! The sampled control loop: zero-order hold at a fixed control period, the plant integrated
//! between samples (by `crate::ode`), every sample handed to a `Recorder` (a log in memory, the
//! streaming metrics, or both), divergence detected and typed.

pub mod log;

pub use crate::ode::{Solver, SolverConfig, SolverStats};
pub use log::{FlightLog, LoggedReference, Recorder, Sample, Thinned};

use crate::control::{Controller, MAX_DIAGNOSTICS};
use crate::disturbance::{Disturbance, Environment};
use crate::plant::Plant;
use crate::trajectory::Trajectory;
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Divergence {
    /// A NaN or infinity in the state or the command.
    NonFinite,
    /// Tilt past the bound.
    Attitude { tilt_rad: f64 },
    /// Position error past the bound.
    Position { error_m: f64 },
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    Completed,
    Diverged {
        t_s: f64,
        #[serde(flatten)]
        why: Divergence,
    },
}

impl Outcome {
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
    pub duration_s: f64,
    pub control_period_s: f64,
    pub limits: DivergenceLimits,
}

/// A finished (or ended) flight.
#[derive(Debug, Clone)]
pub struct Flight {
    /// The samples the caller chose to keep (all, every n-th, or none).
    pub log: FlightLog,
    pub outcome: Outcome,
    pub solver: SolverStats,
    /// Control samples flown (the log may hold fewer).
    pub samples: usize,
}

/// How a flight ended, whatever was recorded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flown {
    pub outcome: Outcome,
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
    let dt = cfg.control_period_s;
    let n = steps(cfg);
    let n_diag = controller.diagnostic_names().len().min(MAX_DIAGNOSTICS);
    let mut outcome = Outcome::Completed;
    let mut env = Environment::new(disturbance, dt);
    let mut k = 0;
    loop {
        let t = k as f64 * dt;
        if k > 0 {
            env.begin_sample(t);
        }
        let state = plant.state();
        let reference = trajectory.reference(t);
        // The controller sees the sensors' view; the plant and the log keep the truth.
        let measured = env.measure(&state);
        let cmd = env.saturate(controller.update(t, dt, &measured, &reference));
        let mut diagnostics = [0.0; MAX_DIAGNOSTICS];
        controller.diagnostics(&mut diagnostics[..n_diag]);
        let sample = Sample {
            t,
            state,
            reference: (&reference).into(),
            command: cmd,
            delivered: plant.delivered(),
            rotor_speeds_radps: plant.rotor_speeds_radps(),
            diagnostics,
        };
        recorder.record(k, &sample);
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
            outcome = Outcome::Diverged { t_s: t, why };
            recorder.finish(k, &sample);
            break;
        }
        if k == n {
            recorder.finish(k, &sample);
            break;
        }
        if plant.advance(t, t + dt, &cmd, &env).is_err() {
            // Log what the plant reached; the solver's last state may be non-finite.
            outcome = Outcome::Diverged { t_s: t + dt, why: Divergence::Solver };
            recorder.finish(k, &sample);
            break;
        }
        k += 1;
    }
    Flown { outcome, solver: plant.solver_stats(), samples: k + 1 }
}
