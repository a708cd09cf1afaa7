//! A rigid body with four rotors: unit-quaternion attitude, body rates, full 3x3 inertia, Euler's
//! equation with the rotors' gyroscopic and reaction torques, first-order motor lag, speed limits,
//! thrust k_f w^2 and drag torque k_m w^2, linear body drag. Body frame FLU (x forward, y left,
//! z up), world frame z up. The paper's Euler angles are read off the attitude (conventions.md):
//! with the Z-X-Y sequence R = Rz(psi) Rx(a) Ry(b), phi = -a and theta = -b.
//!
//! Here the body and its `Plant` impl; `params` its parameters and effects, `interval` the state
//! derivative over one control interval, `lanes` bodies side by side.

use super::battery::{BatteryReading, PowerTrain};
use super::rotor::{allocate, speed_for_force, Mixer};
use super::{Command, Loads, Payload, Plant, VehicleState};
use crate::ode::{Solver, SolverConfig, SolverFailure, SolverStats};
use crate::state::EulerFollow;
pub use crate::state::{attitude_from_paper_euler, body_rates_from_paper, paper_euler};
use crate::vehicle::VehicleParams;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::cell::Cell;
use std::ops::Range;

/// Length of the state vector.
pub const N: usize = 17;
/// World position, m.
pub const POS: Range<usize> = 0..3;
/// World velocity, m/s.
pub const VEL: Range<usize> = 3..6;
/// Attitude quaternion (w, x, y, z), body to world.
pub const QUAT: Range<usize> = 6..10;
/// Body rates, rad/s.
pub const RATES: Range<usize> = 10..13;
/// Rotor speeds, rad/s.
pub const ROTORS: Range<usize> = 13..17;
// The layout `Interval::derivative_value` writes its array literal in.
const _: () = assert!(
    POS.start == 0 && VEL.start == 3 && QUAT.start == 6 && RATES.start == 10 && ROTORS.start == 13 && ROTORS.end == N
);

mod interval;
mod lanes;
mod params;

use interval::{renormalise, Interval, Stages};
use params::inertia_tensor;
pub use params::{GroundEffect, RigidBodyParams, RotorDrag};

/// The rigid-body plant.
#[derive(Debug, Clone)]
pub struct RigidBody {
    // Private, read through `vehicle()`, `params()`, `mixer()`: `interval` is built from them.
    vehicle: VehicleParams,
    params: RigidBodyParams,
    mixer: Mixer,
    inertia: Matrix3<f64>,
    inertia_inv: Matrix3<f64>,
    x: [f64; N],
    solver: Solver,
    /// The payload the inertia (and its inverse) were last built for.
    payload: Payload,
    eta: [f64; 4],
    /// `Interval::of(self)`, rebuilt only where the payload or the rotors' effectiveness moved
    /// (a payload drop or a rotor fault: once or twice a flight). Built fresh every control
    /// period it was a twentieth of a side-by-side flight's time (two divisions, the layout).
    interval: Interval,
    /// The libm bases of the readout's attitude angles (`state::EulerFollow`): a cache that
    /// `state` moves, so a `Cell` (the state stays a function of `x`, within rounding).
    readout: Cell<EulerFollow>,
    /// The battery, motors and ESCs, where `params.battery` is set.
    power: Option<PowerTrain>,
}

impl RigidBody {
    /// Starts at `initial` with every rotor spinning at hover speed.
    pub fn new(vehicle: VehicleParams, params: RigidBodyParams, initial: VehicleState, solver: SolverConfig) -> Self {
        let inertia = inertia_tensor(&vehicle, &params.products_of_inertia);
        // Positive definite by validation; fall back to the diagonal inverse otherwise.
        let inertia_inv = inertia.try_inverse().unwrap_or_else(|| {
            Matrix3::from_diagonal(&Vector3::new(1.0 / vehicle.ixx, 1.0 / vehicle.iyy, 1.0 / vehicle.izz))
        });
        let mixer = params.mixer(vehicle.arm_m);
        let q = attitude_from_paper_euler(initial.euler_rad);
        let w = body_rates_from_paper(initial.euler_rad, initial.euler_rate_radps);
        let w_hover = mixer.speed_for_force(vehicle.weight_n() / 4.0);
        let mut x = [0.0; N];
        x[POS].copy_from_slice(&initial.position_m);
        x[VEL].copy_from_slice(&initial.velocity_mps);
        x[QUAT].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        x[RATES].copy_from_slice(w.as_slice());
        x[ROTORS].fill(w_hover.clamp(params.rotor.min_speed_radps, params.rotor.max_speed_radps));
        let mut rb = Self {
            vehicle,
            params,
            mixer,
            inertia,
            inertia_inv,
            x,
            solver: Solver::new(solver),
            payload: Payload::default(),
            eta: [1.0; 4],
            interval: Interval::placeholder(),
            readout: Cell::new(EulerFollow::default()),
            power: params.battery.map(|b| PowerTrain::new(b, mixer.km)),
        };
        rb.interval = Interval::of(&rb);
        rb
    }

    /// The nominal vehicle this body is built from.
    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    /// The airframe's parameters beyond the design model.
    pub fn params(&self) -> &RigidBodyParams {
        &self.params
    }

    /// The rotors' mixer.
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// The power train, where the body has a battery.
    pub fn power(&self) -> Option<&PowerTrain> {
        self.power.as_ref()
    }

    /// Rebuilds the inertia and its inverse for a payload state, only when it changed; returns
    /// whether it did.
    fn set_payload(&mut self, p: Payload) -> bool {
        if p == self.payload {
            return false;
        }
        self.payload = p;
        self.inertia = inertia_tensor(&self.vehicle, &self.params.products_of_inertia) * p.inertia_scale;
        if let Some(inv) = self.inertia.try_inverse() {
            self.inertia_inv = inv;
        }
        true
    }

    /// The state derivative now (tests of the physical effects).
    pub fn derivative_now(&self, wind: [f64; 3]) -> [f64; N] {
        let w = self.rotor_speeds();
        let mut dx = [0.0; N];
        Interval::of(self).derivative(&self.x, &w, [0.0; 4], wind, &mut dx);
        dx
    }

    /// Applies the payload and rotor state of `loads` without integrating (tests).
    pub fn settle(&mut self, loads: &dyn Loads) {
        self.begin_loads(loads);
    }

    /// Sets the rotor speeds directly (tests: a torque-free body has them at zero).
    pub fn set_rotor_speeds(&mut self, w: [f64; 4]) {
        self.x[ROTORS].copy_from_slice(&w);
    }

    /// Sets body rates, rad/s (tests).
    pub fn set_body_rates(&mut self, w: [f64; 3]) {
        self.x[RATES].copy_from_slice(&w);
    }

    /// Attitude, body to world.
    pub fn attitude(&self) -> UnitQuaternion<f64> {
        let [w, i, j, k] = [0, 1, 2, 3].map(|n| self.x[QUAT.start + n]);
        UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k))
    }

    /// Body rates (x, y, z in the body frame), rad/s.
    pub fn body_rates(&self) -> Vector3<f64> {
        Vector3::from_column_slice(&self.x[RATES])
    }

    /// Rotor speeds, rad/s.
    pub fn rotor_speeds(&self) -> [f64; 4] {
        [0, 1, 2, 3].map(|n| self.x[ROTORS.start + n])
    }

    /// Inertia tensor in body axes, kg m^2, scaled by the current payload.
    pub fn inertia(&self) -> Matrix3<f64> {
        self.inertia
    }

    /// Rotational kinetic energy, J (rotors excluded).
    pub fn rotational_energy(&self) -> f64 {
        let w = self.body_rates();
        0.5 * w.dot(&(self.inertia * w))
    }

    /// Angular momentum of the airframe in the world frame, N m s (rotors excluded).
    pub fn angular_momentum_world(&self) -> Vector3<f64> {
        self.attitude() * (self.inertia * self.body_rates())
    }

    /// Applies the loads' payload and rotor health for the interval ahead and clamps the rotor
    /// speed commands to the rotors' range (a motor cannot be asked to lag toward a speed it
    /// cannot reach): what every integration of one control interval starts from.
    /// The interval's own is then `self.interval`.
    #[inline(always)]
    fn begin_interval(&mut self, w_cmd: [f64; 4], loads: &dyn Loads) -> [f64; 4] {
        self.begin_loads(loads);
        let (wmin, wmax) = (self.params.rotor.min_speed_radps, self.params.rotor.max_speed_radps);
        w_cmd.map(|w| w.clamp(wmin, wmax))
    }

    /// The interval's payload and rotor health from `loads`, and what the derivative reads
    /// (`Interval::of` this body, rebuilt where either moved: the payload as `set_payload`
    /// takes it, the effectiveness bit for bit, so a -0.0 for a 0.0 is a move too).
    #[inline(always)]
    fn begin_loads(&mut self, loads: &dyn Loads) -> &Interval {
        let moved = self.set_payload(loads.payload());
        let eta = loads.rotor_effectiveness();
        if moved || eta.map(f64::to_bits) != self.eta.map(f64::to_bits) {
            self.eta = eta;
            self.interval = Interval::of(self);
        }
        &self.interval
    }

    /// Integrates with the rotor speed commands held. A command outside the rotors' speed range
    /// is clamped first.
    pub fn advance_with_speed_commands(
        &mut self,
        t0: f64,
        t1: f64,
        w_cmd: [f64; 4],
        loads: &dyn Loads,
    ) -> Result<(), SolverFailure> {
        let mut w_cmd = self.begin_interval(w_cmd, loads);
        let (wmin, wmax) = (self.params.rotor.min_speed_radps, self.params.rotor.max_speed_radps);
        // With a battery the rotors lag toward what the ESCs' duty reaches on the pack's
        // terminal voltage (`plant::battery`), not toward the command itself.
        if self.power.is_some() {
            let speeds = self.rotor_speeds();
            if let Some(p) = &mut self.power {
                w_cmd = p.step(t0, t1, w_cmd, &speeds).map(|w| w.clamp(wmin, wmax));
            }
        }
        if self.interval.ground_effect || self.interval.rotor_drag {
            self.advance_stages::<true>(t0, t1, w_cmd, loads)
        } else {
            self.advance_stages::<false>(t0, t1, w_cmd, loads)
        }
    }

    /// The solver over one interval, the aerodynamic effects compiled in or out (`AERO`).
    fn advance_stages<const AERO: bool>(
        &mut self,
        t0: f64,
        t1: f64,
        w_cmd: [f64; 4],
        loads: &dyn Loads,
    ) -> Result<(), SolverFailure> {
        let (wmin, wmax) = (self.params.rotor.min_speed_radps, self.params.rotor.max_speed_radps);
        // The kept interval borrowed, not copied (two `memcpy` calls of it a period before).
        let mut stages = Stages::<f64, 1, AERO>::new([loads], &self.interval, w_cmd);
        // A closure around the stages: the solver calls it out of line (inlining the derivative
        // into each of RK4's and Dormand-Prince's stages measured 2 % more instructions a step).
        let mut f = |t: f64, s: &[f64; N], ds: &mut [f64; N]| crate::ode::Rhs::eval(&mut stages, t, s, ds);
        let mut post = |s: &mut [f64; N]| renormalise(s, wmin, wmax);
        self.solver.advance(&mut f, &mut post, t0, t1, &mut self.x)
    }

    /// The rotor speed commands of a command, through the mixer (allocation, then speed for force).
    fn speed_commands(&self, cmd: &Command) -> [f64; 4] {
        let m = self.mixer.lanes();
        allocate(&m, cmd.as_array()).map(|f| speed_for_force(&m, f))
    }
}

/// The rigid body as a plant kind (`plant.model = "rigid_body"`).
pub struct Kind;

impl super::PlantSpec for Kind {
    const NAME: &'static str = "rigid_body";
    const TAG: &'static str = "rigid";
    const TITLE: &'static str = "rigid body";
    type Plant = RigidBody;
    fn build(
        cfg: &super::PlantConfig,
        vehicle: VehicleParams,
        initial: VehicleState,
        solver: SolverConfig,
    ) -> RigidBody {
        RigidBody::new(vehicle, cfg.rigid_body, initial, solver)
    }
    fn rotors(cfg: &super::PlantConfig) -> Option<&RigidBodyParams> {
        Some(&cfg.rigid_body)
    }
}

impl Plant for RigidBody {
    fn name(&self) -> &'static str {
        "rigid_body"
    }

    fn state(&self) -> VehicleState {
        let mut readout = self.readout.get();
        let (euler, rates) = readout.read(&self.attitude(), &self.body_rates());
        self.readout.set(readout);
        VehicleState {
            position_m: [0, 1, 2].map(|n| self.x[POS.start + n]),
            velocity_mps: [0, 1, 2].map(|n| self.x[VEL.start + n]),
            euler_rad: euler,
            euler_rate_radps: rates,
        }
    }

    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, loads: &dyn Loads) -> Result<(), SolverFailure> {
        self.advance_with_speed_commands(t0, t1, self.speed_commands(cmd), loads)
    }

    fn rotor_speeds_radps(&self) -> Option<[f64; 4]> {
        Some(self.rotor_speeds())
    }

    /// The wrench of the rotors at their present speeds (k_f w^2 per rotor through the mixer):
    /// with motor lag and saturation it differs from the command. Ground effect and rotor drag
    /// are not in it (what the rotor speeds alone tell).
    fn delivered(&self) -> Option<Command> {
        let w = self.rotor_speeds();
        let f: [f64; 4] = std::array::from_fn(|i| self.eta[i] * self.mixer.kf * w[i] * w[i]);
        Some(self.mixer.forces_to_command(&f))
    }

    fn solver_stats(&self) -> SolverStats {
        self.solver.stats
    }

    fn battery(&self) -> Option<BatteryReading> {
        self.power.map(|p| p.reading(&self.rotor_speeds()))
    }
}

#[cfg(test)]
mod tests;
