//! Controllers, one file each, behind one trait. A controller sees only the measured state, the
//! reference and its own nominal vehicle parameters: `Controller::update` is given nothing else,
//! and `ControllerConfig::build` only the nominal `VehicleParams`, so no controller can read the
//! plant.
//!
//! Adding a controller: a file here owning its config (serde, documented defaults), validation
//! (keys relative to `[controller]`), construction and label, its config implementing
//! `ControllerSpec`, and one line in `controller_kinds!` below (plus its `pub mod`). A controller
//! defined outside the library (another crate, Python) registers itself instead (`external`).

pub mod backstepping;
pub mod external;
pub mod fbsc;
pub mod geometry;
pub mod indi;
pub mod jet;
pub mod loop_rates;
pub mod lqr;
pub mod nmpc;
pub mod optimizer;
pub mod pid;
pub mod se3;
pub mod sliding_mode;
pub mod switching;

pub use backstepping::{Backstepping, BacksteppingConfig, BscGains, BscInternals, BscLimits, SwitchingConfig};
pub use external::{ExternalConfig, ExternalKind};
pub use indi::{Indi, IndiConfig};
pub use pid::{Pid, PidConfig};
pub use se3::{Se3, Se3Config};
pub use sliding_mode::{SlidingLaw, SlidingMode, SlidingModeConfig};
pub use switching::Switching;

use crate::error::FieldError;
use crate::plant::RigidBodyParams;
use crate::state::{Command, VehicleState};
use crate::trajectory::Reference;
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

/// The most diagnostic channels a controller may log per sample.
pub const MAX_DIAGNOSTICS: usize = 8;

/// What a controller is told beyond the measured `VehicleState`, each sample, where it asks
/// (`Controller::reads_telemetry`): the seam where sensors beyond the state reach a controller.
/// Rotor speeds are the plant's (telemetry of the truth: no noise, no delay, no rate of its own).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Telemetry {
    /// Rotor speeds, rad/s, where the plant has rotors.
    pub rotor_speeds_radps: Option<[f64; 4]>,
}

/// What a controller is built for beyond its nominal vehicle: the airframe's rotors (the nominal
/// rotor model of a law that works on rotor level, such as INDI) and the control period.
#[derive(Debug, Clone, Copy)]
pub struct BuildContext<'a> {
    /// The airframe's rotors, where the plant has rotors (`PlantConfig::rotors`).
    pub rotors: Option<&'a RigidBodyParams>,
    /// The control period, s.
    pub control_period_s: f64,
}

/// A sampled controller: called once per control period, its command is held until the next call.
///
/// A controller sees the measured state, the reference and what it was built with, never the
/// plant. A hover law of one's own, flown on the rigid body by the library's loop:
///
/// ```
/// use rotorlab::control::Controller;
/// use rotorlab::sim::{fly, LoopConfig};
/// use rotorlab::state::{Command, VehicleState};
/// use rotorlab::trajectory::Reference;
/// use rotorlab::Scenario;
///
/// /// Altitude PD, attitude PD toward level (the paper's inputs: thrust N, tau_phi and
/// /// tau_theta N, tau_psi N m).
/// struct Hover { mass_kg: f64, g: f64 }
///
/// impl Controller for Hover {
///     fn label(&self) -> &str { "hover-pd" }
///     fn update(&mut self, _t: f64, _dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
///         let ez = s.position_m[2] - r.pos[0][2];
///         let dez = s.velocity_mps[2] - r.pos[1][2];
///         let level = |a: f64, da: f64| -0.5 * a - 0.1 * da;
///         Command {
///             thrust_n: self.mass_kg * (self.g - 4.0 * ez - 4.0 * dez),
///             tau_phi_n: level(s.euler_rad[0], s.euler_rate_radps[0]),
///             tau_theta_n: level(s.euler_rad[1], s.euler_rate_radps[1]),
///             tau_psi_nm: 0.1 * level(s.euler_rad[2], s.euler_rate_radps[2]),
///         }
///     }
/// }
///
/// let mut sc = Scenario::from_toml_str(
///     "name = \"hover\"\nduration_s = 5.0\ncontrol_period_s = 0.001\n[initial]\nposition_m = [0.0, 0.0, 0.8]\n\
///      [plant]\nmodel = \"rigid_body\"\n[trajectory]\nkind = \"hover\"\nposition_m = [0.0, 0.0, 1.0]\n\
///      [metrics]\nsettle_time_s = 4.0\n",
/// )?;
/// sc.validate()?;
/// let tr = sc.build_trajectory()?;
/// let mut plant = rotorlab::run::build_plant(&sc, &tr);
/// let mut hover = Hover { mass_kg: sc.vehicle.mass_kg, g: sc.vehicle.gravity_mps2 };
/// let cfg = LoopConfig { duration_s: sc.duration_s, control_period_s: sc.control_period_s, limits: sc.limits };
/// let flight = fly(plant.as_mut(), &mut hover, &tr, &sc.disturbance, &cfg);
/// assert!(!flight.outcome.diverged());
/// let z = flight.log.samples.last().map(|s| s.state.position_m[2]);
/// assert!((z.unwrap_or(0.0) - 1.0).abs() < 0.02, "{z:?}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Controller: Send {
    /// Name in tables ("bsc", "bsc_sat", "fbsc", or the scenario's `name`).
    fn label(&self) -> &str;
    /// The command for this sample. `dt_s` is the control period.
    fn update(&mut self, t: f64, dt_s: f64, measured: &VehicleState, reference: &Reference) -> Command;
    /// Names of the internal signals this controller logs (at most `MAX_DIAGNOSTICS`), as log
    /// columns: backstepping logs its sliding variables.
    fn diagnostic_names(&self) -> &'static [&'static str] {
        &[]
    }
    /// Writes the signals of the last update into `out[..diagnostic_names().len()]`.
    fn diagnostics(&self, _out: &mut [f64]) {}
    /// Whether the loop is to call `telemetry` before each `update` (INDI's rotor speeds).
    fn reads_telemetry(&self) -> bool {
        false
    }
    /// This sample's telemetry, given just before `update` where `reads_telemetry`.
    fn telemetry(&mut self, _telemetry: &Telemetry) {}
    /// What an online optimiser did over the flight so far (NMPC); `None` for a control law.
    fn optimizer_report(&self) -> Option<optimizer::OptimizerReport> {
        None
    }
    /// This controller as backstepping, where it is: the one law that `update_lanes` computes
    /// for several controllers at once.
    fn as_backstepping_mut(&mut self) -> Option<&mut Backstepping> {
        None
    }
}

/// `Controller::update` of the controllers whose lane is given a measured state (`Some`), at
/// one time and period along one reference; `None` back for the others. Where at least two are
/// given and every one given is backstepping, their lateral chains are computed side by side in
/// lanes (`Backstepping::update_lanes`); otherwise each updates alone. Each command, and each
/// controller's state afterwards, is what its own `update` gives, bit for bit.
pub fn update_lanes<const L: usize>(
    controllers: &mut [Box<dyn Controller>; L],
    t: f64,
    dt_s: f64,
    measured: [Option<&VehicleState>; L],
    reference: &Reference,
) -> [Option<Command>; L] {
    let given = measured.iter().filter(|m| m.is_some()).count();
    let all_backstepping = (0..L).all(|l| measured[l].is_none() || controllers[l].as_backstepping_mut().is_some());
    let mut each = controllers.iter_mut().zip(measured);
    match measured.iter().flatten().next() {
        Some(&first) if given >= 2 && all_backstepping => {
            // A padding lane's chains read the first given state (thrown away).
            let states = measured.map(|m| m.unwrap_or(first));
            let lanes = std::array::from_fn(|_| each.next().and_then(|(c, m)| m.and(c.as_backstepping_mut())));
            Backstepping::update_lanes(lanes, dt_s, states, reference)
        }
        _ => std::array::from_fn(|_| each.next().and_then(|(c, m)| m.map(|s| c.update(t, dt_s, s, reference)))),
    }
}

/// What every controller's config is: its label, its own vehicle model, its validation and its
/// construction, and what its design assumes of the heading. Each controller's file implements it
/// for its config; `ControllerConfig` dispatches to it in one place (`controller_kinds!`).
pub trait ControllerSpec {
    /// The name in tables: the scenario's `name`, else the controller's own.
    fn label(&self) -> String;
    /// Sets the name in tables (a contender's label).
    fn set_name(&mut self, name: Option<String>);
    /// The controller's own vehicle model where the scenario gives one (else the plant's).
    fn nominal(&self) -> Option<VehicleParams>;
    /// Keys relative to `[controller]`.
    fn validate(&self) -> Result<(), FieldError>;
    /// Builds the controller on `nominal`, its model of the vehicle. Keys relative to `[controller]`.
    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn Controller>, FieldError>;
    /// Builds the controller on `nominal` for the airframe and loop of `ctx` (what a scenario
    /// flies). Default: `build`, for controllers that need neither.
    fn build_for(&self, nominal: VehicleParams, ctx: BuildContext<'_>) -> Result<Box<dyn Controller>, FieldError> {
        let _ = ctx;
        self.build(nominal)
    }
    /// What `validate` cannot check alone: the settings against the airframe and loop of `ctx`
    /// (keys relative to `[controller]`). Default: nothing more.
    fn validate_for(&self, ctx: BuildContext<'_>) -> Result<(), FieldError> {
        let _ = ctx;
        Ok(())
    }
    /// What this controller's design assumes of the heading, where it assumes something.
    fn heading_assumption(&self) -> Option<&'static str> {
        None
    }
}

/// The scenario's `[controller]` (one variant per controller, chosen by `kind`) and the one match
/// on it: a new controller is its file (its config implementing `ControllerSpec`) and one line here.
macro_rules! controller_kinds {
    ($($(#[$doc:meta])* $variant:ident($config:ty),)*) => {
        /// The scenario's `[controller]`: one variant per controller, chosen by `kind`.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "kind", rename_all = "snake_case")]
        pub enum ControllerConfig {
            $($(#[$doc])* $variant($config),)*
        }

        impl ControllerConfig {
            /// The config behind the kind.
            pub fn spec(&self) -> &dyn ControllerSpec {
                match self {
                    $(ControllerConfig::$variant(c) => c,)*
                }
            }

            /// The config behind the kind, to change it.
            pub fn spec_mut(&mut self) -> &mut dyn ControllerSpec {
                match self {
                    $(ControllerConfig::$variant(c) => c,)*
                }
            }
        }
    };
}

controller_kinds! {
    /// Backstepping (spec section 2) with a switching function: BSC, BSC-sat, FBSC.
    Backstepping(BacksteppingConfig),
    /// Cascaded PID as in PX4.
    Pid(PidConfig),
    /// Geometric tracking control on SE(3) (Lee, Leok, McClamroch 2010).
    Se3(Se3Config),
    /// Sliding-mode control: boundary layer or super-twisting.
    SlidingMode(SlidingModeConfig),
    /// LQR about hover (the linear baseline).
    Lqr(lqr::LqrConfig),
    /// Incremental nonlinear dynamic inversion (Smeur et al. 2016; Tal and Karaman 2021).
    Indi(IndiConfig),
    /// Nonlinear MPC on thrust and body rates, solved by PANOC (Sun et al. 2022; Foehn et al. 2022).
    Nmpc(nmpc::NmpcConfig),
    /// A kind registered from outside the library (`external::register`, Python).
    External(ExternalConfig),
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig::Backstepping(BacksteppingConfig::default())
    }
}

impl ControllerConfig {
    /// The name in tables.
    pub fn label(&self) -> String {
        self.spec().label()
    }

    /// Sets the name in tables (a contender's label).
    pub fn set_name(&mut self, name: &str) {
        self.spec_mut().set_name(Some(name.to_string()))
    }

    /// What this controller's design assumes of the heading, where it assumes something (the
    /// paper's backstepping: psi = 0).
    pub fn heading_assumption(&self) -> Option<&'static str> {
        self.spec().heading_assumption()
    }

    /// The controller's own vehicle model where the scenario gives one (else the plant's).
    pub fn nominal(&self) -> Option<VehicleParams> {
        self.spec().nominal()
    }

    /// The backstepping settings, where this is backstepping.
    pub fn as_backstepping(&self) -> Option<&BacksteppingConfig> {
        match self {
            ControllerConfig::Backstepping(b) => Some(b),
            _ => None,
        }
    }

    /// The backstepping settings, where this is backstepping, to change them.
    pub fn as_backstepping_mut(&mut self) -> Option<&mut BacksteppingConfig> {
        match self {
            ControllerConfig::Backstepping(b) => Some(b),
            _ => None,
        }
    }

    /// Keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.spec().validate()
    }

    /// The settings against the airframe and loop of `ctx`. Keys relative to `[controller]`.
    pub fn validate_for(&self, ctx: BuildContext<'_>) -> Result<(), FieldError> {
        self.spec().validate_for(ctx)
    }

    /// Builds the controller on `nominal`, its model of the vehicle. Keys relative to `[controller]`.
    pub fn build(&self, nominal: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
        self.spec().build(nominal)
    }

    /// Builds the controller on `nominal` for the airframe and loop of `ctx` (what a scenario
    /// flies). Keys relative to `[controller]`.
    pub fn build_for(&self, nominal: VehicleParams, ctx: BuildContext<'_>) -> Result<Box<dyn Controller>, FieldError> {
        self.spec().build_for(nominal, ctx)
    }
}
