//! Plants: the paper's design model and a rigid body with rotors, behind one trait.
//!
//! Both report the state in the paper's convention (docs/conventions.md): world z up, Euler angles
//! (phi, theta, psi) such that at psi = 0 the thrust direction is
//! (-sin theta, cos theta sin phi, cos theta cos phi). A plant never knows which controller flies
//! it, and it receives the outside world as data: `Loads` (wind, external accelerations, payload,
//! rotor effectiveness), implemented by the disturbance runtime and by `()` for calm air.

pub mod battery;
pub mod paper;
pub mod rigid_body;
pub mod rotor;

pub use battery::{BatteryParams, BatteryReading};
pub use paper::PaperModel;
pub use rigid_body::{GroundEffect, RigidBody, RigidBodyParams, RotorDrag};
pub use rotor::{Frame, Mixer, RotorParams};

pub use crate::state::{Command, VehicleState};

use crate::lanes::Lane;
use crate::ode::{SolverConfig, SolverFailure, SolverStats};
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

/// Linear drag coefficients along body x, y, z, N s/m, of the default airframe. The rigid body's
/// default, and the design model's equivalent wind force D w / m (it has no drag of its own).
pub const DEFAULT_DRAG_COEFFS_NSPM: [f64; 3] = [0.1, 0.1, 0.15];

/// What a plant kind is: its names, its plant on a scenario's settings, and its rotors. Each kind's
/// file implements it on a unit type (`paper::Kind`, `rigid_body::Kind`), and `plant_kinds!`
/// below dispatches to it in the one match on `PlantKind`: a new plant is its file, its `pub mod`
/// and one line there.
pub trait PlantSpec {
    /// The scenario's spelling (`plant.model`), serde's snake_case of the variant.
    const NAME: &'static str;
    /// Short name in run ids.
    const TAG: &'static str;
    /// Name in tables.
    const TITLE: &'static str;
    /// The plant; every kind flies in lanes (`LanePlant`; one that cannot gain from them says so
    /// in `lanes_with` and is advanced alone, with the same results).
    type Plant: LanePlant + 'static;
    /// The plant with the vehicle's true parameters, starting at `initial`.
    fn build(cfg: &PlantConfig, vehicle: VehicleParams, initial: VehicleState, solver: SolverConfig) -> Self::Plant;
    /// The airframe's rotors, where the plant has rotors (mixer, speed range, torque constant:
    /// the feasibility check's rotor limits, the vitals' saturation, the rotors' energy).
    fn rotors(cfg: &PlantConfig) -> Option<&RigidBodyParams> {
        let _ = cfg;
        None
    }
}

/// A campaign's work on a group of plants of one kind, handed that kind's plant type and its
/// construction by `PlantConfig::with_lane_plant` (the lane dispatch stays here, in `plant/`).
pub(crate) trait LaneJob {
    type Out;
    fn run<P: LanePlant + 'static>(
        self,
        build: impl Fn(&PlantConfig, VehicleParams, VehicleState, SolverConfig) -> P,
    ) -> Self::Out;
}

/// The plant kinds (`PlantKind`, serde-tagged by `plant.model`) and the one match on them.
macro_rules! plant_kinds {
    ($($(#[$attr:meta])* $variant:ident($spec:ty),)*) => {
        /// Which plant flies.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
        #[serde(rename_all = "snake_case")]
        pub enum PlantKind {
            $($(#[$attr])* $variant,)*
        }

        impl PlantKind {
            /// Every kind, in declaration order.
            pub const ALL: &'static [PlantKind] = &[$(PlantKind::$variant,)*];

            /// The scenario's spelling (`plant.model`): "paper", "rigid_body".
            pub fn name(self) -> &'static str {
                match self {
                    $(PlantKind::$variant => <$spec as PlantSpec>::NAME,)*
                }
            }

            /// Short name in run ids: "paper", "rigid".
            pub fn tag(self) -> &'static str {
                match self {
                    $(PlantKind::$variant => <$spec as PlantSpec>::TAG,)*
                }
            }

            /// Name in tables: "design model", "rigid body".
            pub fn title(self) -> &'static str {
                match self {
                    $(PlantKind::$variant => <$spec as PlantSpec>::TITLE,)*
                }
            }
        }

        impl PlantConfig {
            /// The plant, with the vehicle's true parameters, starting at `initial`.
            pub fn build(&self, vehicle: VehicleParams, initial: VehicleState, solver: SolverConfig) -> Box<dyn Plant> {
                match self.model {
                    $(PlantKind::$variant => Box::new(<$spec as PlantSpec>::build(self, vehicle, initial, solver)),)*
                }
            }

            /// The airframe's rotors, where the plant has rotors.
            pub fn rotors(&self) -> Option<&RigidBodyParams> {
                match self.model {
                    $(PlantKind::$variant => <$spec as PlantSpec>::rotors(self),)*
                }
            }

            /// `job` on this kind's plant type.
            pub(crate) fn with_lane_plant<J: LaneJob>(&self, job: J) -> J::Out {
                match self.model {
                    $(PlantKind::$variant => job.run(<$spec as PlantSpec>::build),)*
                }
            }
        }
    };
}

plant_kinds! {
    /// The paper's design model (spec section 1).
    #[default]
    Paper(paper::Kind),
    /// Rigid body with rotors: the unmodelled dynamics are real.
    RigidBody(rigid_body::Kind),
}

/// The scenario's `[plant]`: which plant flies and the rigid body's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Which plant (`plant.model`).
    #[serde(default)]
    pub model: PlantKind,
    /// Settings of the rigid body (ignored by the paper model).
    #[serde(default)]
    pub rigid_body: RigidBodyParams,
}

impl PlantConfig {
    /// The rotors' mixer with moment arm `arm_m`, where the plant has rotors (the feasibility
    /// check's rotor limits).
    pub fn mixer(&self, arm_m: f64) -> Option<rotor::Mixer> {
        self.rotors().map(|r| r.mixer(arm_m))
    }

    /// The mixer as at the start of a flight: with a battery, its largest force that of the
    /// largest speed the battery gives at its initial charge under hover load
    /// (`RigidBodyParams::available_max_speed_radps`; the feasibility check's limits).
    pub fn mixer_available(&self, vehicle: &VehicleParams) -> Option<rotor::Mixer> {
        self.rotors().map(|r| {
            let mut m = r.mixer(vehicle.arm_m);
            let w = r.available_max_speed_radps(vehicle);
            m.max_force_n = m.kf * w * w;
            m
        })
    }

    /// The rotors' speed range (min, max), rad/s, where the plant has rotors.
    pub fn rotor_speed_range_radps(&self) -> Option<(f64, f64)> {
        self.rotors().map(|r| (r.rotor.min_speed_radps, r.rotor.max_speed_radps))
    }

    /// k_m of the rotors, where the plant has rotors (for their mechanical energy).
    pub fn rotor_torque_constant(&self) -> Option<f64> {
        self.rotors().map(|r| r.rotor.torque_constant())
    }

    /// Keys relative to `[plant]`.
    pub fn validate(&self, vehicle: &VehicleParams) -> Result<(), crate::error::FieldError> {
        crate::error::Within::within(self.rigid_body.validate(vehicle), "rigid_body")
    }
}

/// The payload carried: scales of the nominal mass and principal inertias, and a shift of the
/// centre of mass in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    /// Mass with the payload over the nominal mass.
    pub mass_scale: f64,
    /// Each principal inertia with the payload over its nominal value.
    pub inertia_scale: f64,
    /// Shift of the centre of mass, body frame, m.
    pub com_offset_m: [f64; 3],
}

impl Default for Payload {
    fn default() -> Self {
        Self { mass_scale: 1.0, inertia_scale: 1.0, com_offset_m: [0.0; 3] }
    }
}

impl Payload {
    /// The vehicle's mass and principal inertias with this payload on board.
    pub fn apply_to(&self, v: &VehicleParams) -> VehicleParams {
        VehicleParams {
            mass_kg: v.mass_kg * self.mass_scale,
            ixx: v.ixx * self.inertia_scale,
            iyy: v.iyy * self.inertia_scale,
            izz: v.izz * self.inertia_scale,
            ..*v
        }
    }
}

/// What the outside world does to a plant, as physical data. The defaults are calm air.
pub trait Loads {
    /// Wind velocity, world frame, m/s, at t.
    fn wind_mps(&self, _t: f64) -> [f64; 3] {
        [0.0; 3]
    }
    /// False when there is no wind at all (a plant may then skip the air-relative terms).
    fn has_wind(&self) -> bool {
        false
    }
    /// Additive accelerations on (z'', phi'', theta'', psi'') at t, m/s^2 and rad/s^2: the
    /// paper's delta(t), or any external force and torque per unit mass and inertia.
    fn external_accel(&self, _t: f64) -> [f64; 4] {
        [0.0; 4]
    }
    /// False when `external_accel` is zero at every t (a plant may then skip asking for it).
    fn has_external_accel(&self) -> bool {
        true
    }
    /// The payload on board now.
    fn payload(&self) -> Payload {
        Payload::default()
    }
    /// Each rotor's effectiveness now, in [0, 1] (thrust and drag torque scale with it).
    fn rotor_effectiveness(&self) -> [f64; 4] {
        [1.0; 4]
    }
}

/// Calm air, no payload, healthy rotors.
impl Loads for () {
    fn has_external_accel(&self) -> bool {
        false
    }
}

/// The time-varying loads at the last stage time asked, kept: RK4's two midpoint stages share
/// their time (and Dormand-Prince's last stage is the next step's first), so a step evaluates the
/// paper's sine and the wind three times instead of four. The same values, bit for bit.
pub(crate) struct StageLoads<'a> {
    loads: &'a dyn Loads,
    wind: bool,
    accel: bool,
    t: f64,
    accel_now: [f64; 4],
    wind_mps: [f64; 3],
}

impl<'a> StageLoads<'a> {
    pub(crate) fn new(loads: &'a dyn Loads) -> Self {
        Self {
            loads,
            wind: loads.has_wind(),
            accel: loads.has_external_accel(),
            t: f64::NAN,
            accel_now: [0.0; 4],
            wind_mps: [0.0; 3],
        }
    }

    /// External accelerations and wind at stage time `t`.
    #[inline]
    pub(crate) fn at(&mut self, t: f64) -> ([f64; 4], [f64; 3]) {
        if t != self.t && (self.accel || self.wind) {
            self.t = t;
            if self.accel {
                self.accel_now = self.loads.external_accel(t);
            }
            if self.wind {
                self.wind_mps = self.loads.wind_mps(t);
            }
        }
        (self.accel_now, self.wind_mps)
    }

    /// The external accelerations and wind of L lanes at stage time `t`, asked lane by lane
    /// where `varies` (any lane's loads vary), else zeros (no lane's do).
    #[inline(always)]
    pub(crate) fn lanes_at<V: Lane<L>, const L: usize>(
        loads: &mut [StageLoads<'_>; L],
        varies: bool,
        t: f64,
    ) -> ([V; 4], [V; 3]) {
        if !varies {
            return ([V::splat(0.0); 4], [V::splat(0.0); 3]);
        }
        let mut a = [[0.0; L]; 4];
        let mut w = [[0.0; L]; 3];
        for (l, at) in loads.iter_mut().enumerate() {
            let (al, wl) = at.at(t);
            for i in 0..4 {
                a[i][l] = al[i];
            }
            for i in 0..3 {
                w[i][l] = wl[i];
            }
        }
        (a.map(V::from_lanes), w.map(V::from_lanes))
    }

    /// Whether there is wind at all.
    #[inline]
    pub(crate) fn has_wind(&self) -> bool {
        self.wind
    }

    /// Whether anything here changes with time (else `at` gives zeros at every t).
    #[inline]
    pub(crate) fn varies(&self) -> bool {
        self.wind || self.accel
    }
}

/// A simulated vehicle. `advance` integrates with the command held (zero-order hold).
///
/// The plant never knows who flies it: it takes commands and the outside loads (`Loads`; `()` is
/// calm air) as data. Stepping the paper's design model at hover thrust by hand:
///
/// ```
/// use rotorlab::plant::Plant;
/// use rotorlab::state::Command;
/// let sc = rotorlab::Scenario::paper_default();
/// let tr = sc.build_trajectory()?;
/// let mut plant = rotorlab::run::build_plant(&sc, &tr);
/// let start = plant.state();
/// let hover = Command::hover(sc.vehicle.weight_n());
/// for k in 0..1000 {
///     let (t0, t1) = (k as f64 * 1e-3, (k + 1) as f64 * 1e-3);
///     plant.advance(t0, t1, &hover, &()).map_err(|e| format!("{e:?}"))?;
/// }
/// // Level and at rest, the weight held: after 1 s it has not moved.
/// let end = plant.state();
/// assert!((end.position_m[2] - start.position_m[2]).abs() < 1e-9);
/// assert!(end.velocity_mps.iter().all(|v| v.abs() < 1e-9));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait Plant: Send {
    /// Short name for logs ("paper", "rigid_body").
    fn name(&self) -> &'static str;
    /// The true state, paper convention.
    fn state(&self) -> VehicleState;
    /// Integrates from t0 to t1 with `cmd` held and the outside `loads` acting.
    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, loads: &dyn Loads) -> Result<(), SolverFailure>;
    /// Rotor speeds, rad/s, where the plant has rotors.
    fn rotor_speeds_radps(&self) -> Option<[f64; 4]> {
        None
    }
    /// The wrench the actuators deliver now (after motor lag and saturation), paper inputs.
    fn delivered(&self) -> Option<Command> {
        None
    }
    /// Integrator counters.
    fn solver_stats(&self) -> SolverStats;
    /// The battery now (terminal voltage, current, state of charge, the largest rotor speed it
    /// gives under the present load), where the plant has one (`plant.rigid_body.battery`).
    fn battery(&self) -> Option<BatteryReading> {
        None
    }
}

/// One control interval of L plants side by side: from `t0` to `t1`, each active plant's command
/// and loads; `first` is the first active lane (an inactive lane computes a copy of it).
#[derive(Clone, Copy)]
pub(crate) struct LaneStep<'a, const L: usize> {
    pub t0: f64,
    pub t1: f64,
    pub cmds: &'a [Command; L],
    pub loads: [&'a dyn Loads; L],
    pub active: [bool; L],
    pub first: usize,
}

/// Each lane's `Plant::advance` result.
pub(crate) type LaneResults<const L: usize> = [Result<(), SolverFailure>; L];

/// What every `LanePlant::advance_lanes` does around its lanes: nothing without an active lane;
/// each active plant alone (`Plant::advance`) where they are not all `lanes_with` the first;
/// four plants through `avx` (a function compiled for AVX, on `lanes::F64x4`) on a CPU that has
/// it; otherwise `portable` (on `lanes::Lanes<L>`). The same numbers on every path.
#[allow(clippy::too_many_arguments)]
pub(crate) fn advance_lanes_by<P: LanePlant, const L: usize>(
    plants: &mut [P; L],
    t0: f64,
    t1: f64,
    cmds: &[Command; L],
    loads: [&dyn Loads; L],
    active: [bool; L],
    #[cfg(target_arch = "x86_64")] avx: unsafe fn(&mut [P; 4], LaneStep<'_, 4>) -> LaneResults<4>,
    portable: fn(&mut [P; L], LaneStep<'_, L>) -> LaneResults<L>,
) -> LaneResults<L> {
    let mut out = [Ok(()); L];
    let Some(first) = active.iter().position(|a| *a) else { return out };
    if !plants.iter().all(|p| p.lanes_with(&plants[first])) {
        for l in (0..L).filter(|l| active[*l]) {
            out[l] = plants[l].advance(t0, t1, &cmds[l], loads[l]);
        }
        return out;
    }
    #[cfg(target_arch = "x86_64")]
    if L == 4 && std::arch::is_x86_feature_detected!("avx") {
        if let (Ok(p4), Ok(c4), Ok(l4), Ok(a4)) = (
            <&mut [P; 4]>::try_from(&mut plants[..]),
            <&[Command; 4]>::try_from(&cmds[..]),
            <[&dyn Loads; 4]>::try_from(&loads[..]),
            <[bool; 4]>::try_from(&active[..]),
        ) {
            let step = LaneStep { t0, t1, cmds: c4, loads: l4, active: a4, first };
            // SAFETY: the CPU has AVX (checked just above), all `avx` asks of it.
            let r = unsafe { avx(p4, step) };
            return std::array::from_fn(|l| r[l]);
        }
    }
    portable(plants, LaneStep { t0, t1, cmds, loads, active, first })
}

/// A plant of which several flights can be integrated at once, side by side in lanes
/// (`crate::lanes`; `sim::fly_lanes` flies them): what Monte Carlo and tuning need many of.
pub trait LanePlant: Plant + Sized {
    /// `Plant::advance` of the plants with `active[l]`, each ending where its own
    /// `advance(t0, t1, &cmds[l], loads[l])` would, bit for bit, with the same result and solver
    /// counters; the inactive ones do not move. After a failure a plant's state is unspecified
    /// (its flight ends there).
    fn advance_lanes<const L: usize>(
        plants: &mut [Self; L],
        t0: f64,
        t1: f64,
        cmds: &[Command; L],
        loads: [&dyn Loads; L],
        active: [bool; L],
    ) -> [Result<(), SolverFailure>; L];

    /// Whether `advance_lanes` can put these two side by side (else it advances each alone:
    /// the same results, no gain).
    fn lanes_with(&self, other: &Self) -> bool;

    /// `Plant::state` of the plants with `active[l]` into `out[l]`, each what its own `state()`
    /// gives, bit for bit, and leaving what its own leaves (a readout's cache); the others'
    /// `out[l]` untouched. Each alone unless a plant reads several at once. (An out-parameter:
    /// the returned array was copied with wide loads right over the narrow stores that wrote it.)
    fn states_lanes<const L: usize>(plants: &[Self; L], active: [bool; L], out: &mut [VehicleState; L]) {
        for l in 0..L {
            if active[l] {
                out[l] = plants[l].state();
            }
        }
    }
}

#[cfg(test)]
mod kind_tests {
    use super::*;

    #[test]
    fn every_kind_is_spelled_as_serde_spells_it() {
        for &k in PlantKind::ALL {
            let spelled = toml::Value::try_from(k).expect("serialises");
            assert_eq!(spelled.as_str(), Some(k.name()), "{k:?}");
            let back: PlantKind = toml::Value::String(k.name().into()).try_into().expect("parses");
            assert_eq!(back, k);
        }
    }
}
