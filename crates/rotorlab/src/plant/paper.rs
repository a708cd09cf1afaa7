//! The paper's design model, spec section 1 (eqs 3-8 corrected, 27, 31, 38, 61).

use super::DEFAULT_DRAG_COEFFS_NSPM;
use super::{advance_lanes_by, Command, LanePlant, LaneStep, Loads, Plant, StageLoads, VehicleState};
use crate::lanes::{gather, scatter, Lane, Lanes, Real};
use crate::ode::{rk4_lanes, Solver, SolverConfig, SolverFailure, SolverStats};
use crate::plant::rotor::{Mixer, RotorParams};
use crate::trig::{SinCosFollow, SinCosNear, SinCosNearLanes};
use crate::vehicle::VehicleParams;

/// State layout: (x, y, z, phi, theta, psi, x', y', z', phi', theta', psi').
pub const N: usize = 12;

/// The design model with the additive channel disturbance delta(t) on z, phi, theta, psi.
///
/// The unmodelled factors reach it as equivalents (it has neither rotors nor drag of its own): a
/// payload scales its mass and inertias; a rotor loss scales the rotor forces of the default
/// plus-configuration mixer and maps them back to (u_s, tau); wind adds the drag force D w / m
/// with the default airframe's drag coefficients `wind_drag_nspm` (only the wind's part, so that
/// calm air leaves the paper's model as printed).
#[derive(Debug, Clone)]
pub struct PaperModel {
    /// The true vehicle parameters, without payload (a payload is applied on top of them per
    /// control interval).
    pub params: VehicleParams,
    /// Equivalent drag of the wind force, N s/m (world axes).
    pub wind_drag_nspm: [f64; 3],
    x: [f64; N],
    solver: Solver,
    mixer: Mixer,
    /// The libm bases of sin and cos of phi and theta (`trig::SinCosFollow`).
    trig: [SinCosFollow; 2],
}

impl PaperModel {
    /// Starts at `initial`, integrated by `solver`, with the default airframe's wind drag.
    pub fn new(params: VehicleParams, initial: VehicleState, solver: SolverConfig) -> Self {
        let mut x = [0.0; N];
        x[0..3].copy_from_slice(&initial.position_m);
        x[3..6].copy_from_slice(&initial.euler_rad);
        x[6..9].copy_from_slice(&initial.velocity_mps);
        x[9..12].copy_from_slice(&initial.euler_rate_radps);
        let mixer =
            Mixer { min_force_n: f64::NEG_INFINITY, max_force_n: f64::INFINITY, ..Mixer::new(&RotorParams::default()) };
        Self {
            params,
            wind_drag_nspm: DEFAULT_DRAG_COEFFS_NSPM,
            x,
            solver: Solver::new(solver),
            mixer,
            trig: [SinCosFollow::default(); 2],
        }
    }

    /// The time derivative of the state for a held command; `delta` = (z, phi, theta, psi) channels.
    #[inline]
    pub fn derivative(p: &VehicleParams, x: &[f64; N], cmd: &Command, delta: [f64; 4], dx: &mut [f64; N]) {
        let trig = [x[3].sin_cos(), x[4].sin_cos()];
        Interval::new(p, cmd, [0.0; 3]).derivative(x, trig, delta, dx);
    }

    /// The set-up of one control interval: the payload's and the rotors' effect on the command,
    /// the interval's constants, and the trigonometry bases of phi and theta. The stages stay
    /// within milliradians of the interval's start, and it within 1/16 rad of a base libm was
    /// asked for at some earlier interval: their trigonometry comes from it (rounding-level,
    /// crate::trig).
    #[inline(always)]
    fn begin_interval(&mut self, cmd: &Command, loads: &dyn Loads) -> (Interval, [SinCosNear; 2]) {
        let p = loads.payload().apply_to(&self.params);
        let eta = loads.rotor_effectiveness();
        let cmd = if eta == [1.0; 4] {
            *cmd
        } else {
            let f = self.mixer.command_to_forces(cmd);
            self.mixer.forces_to_command(&std::array::from_fn(|i| f[i] * eta[i]))
        };
        let bases = [self.trig[0].base_near(self.x[3]), self.trig[1].base_near(self.x[4])];
        (Interval::new(&p, &cmd, self.wind_drag_nspm), bases)
    }
}

/// What the derivative of one control interval needs, of one vehicle (`T = f64`) or of L side by
/// side in lanes (`T: Lane<L>`, each lane the scalar numbers bit for bit).
#[derive(Debug, Clone, Copy)]
struct Interval<T = f64> {
    /// The thrust acceleration u_s / m, m/s^2, computed once per interval (the division sat on
    /// every stage's chain).
    accel_mps2: T,
    gravity_mps2: T,
    /// B1..B6 (spec section 1).
    b: [T; 6],
    /// (tau_phi, tau_theta, tau_psi) held, N m.
    tau_nm: [T; 3],
    /// Equivalent drag of the wind force, N s/m, and the mass it accelerates, kg.
    wind_drag_nspm: [T; 3],
    mass_kg: T,
}

impl Interval {
    fn new(p: &VehicleParams, cmd: &Command, wind_drag_nspm: [f64; 3]) -> Self {
        let b = p.b_coeffs();
        Self {
            accel_mps2: cmd.thrust_n / p.mass_kg,
            gravity_mps2: p.gravity_mps2,
            b: [b.b1, b.b2, b.b3, b.b4, b.b5, b.b6],
            tau_nm: [cmd.tau_phi_n, cmd.tau_theta_n, cmd.tau_psi_nm],
            wind_drag_nspm,
            mass_kg: p.mass_kg,
        }
    }
}

impl<T: Real> Interval<T> {
    /// L intervals side by side.
    #[inline(always)]
    fn gather<const L: usize>(iv: &[Interval; L]) -> Self
    where
        T: Lane<L>,
    {
        Self {
            accel_mps2: T::from_fn(|l| iv[l].accel_mps2),
            gravity_mps2: T::from_fn(|l| iv[l].gravity_mps2),
            b: std::array::from_fn(|i| T::from_fn(|l| iv[l].b[i])),
            tau_nm: std::array::from_fn(|i| T::from_fn(|l| iv[l].tau_nm[i])),
            wind_drag_nspm: std::array::from_fn(|i| T::from_fn(|l| iv[l].wind_drag_nspm[i])),
            mass_kg: T::from_fn(|l| iv[l].mass_kg),
        }
    }

    /// The time derivative with the sines and cosines of phi and theta, `trig`, given.
    #[inline(always)]
    fn derivative(&self, x: &[T; N], trig: [(T, T); 2], delta: [T; 4], dx: &mut [T; N]) {
        let [(s_phi, c_phi), (s_theta, c_theta)] = trig;
        let (dphi, dtheta, dpsi) = (x[9], x[10], x[11]);
        let (a, b, tau) = (self.accel_mps2, &self.b, &self.tau_nm);
        dx[..6].copy_from_slice(&x[6..]);
        dx[6] = -a * s_theta; // x''
        dx[7] = a * c_theta * s_phi; // y''
        dx[8] = a * c_theta * c_phi - self.gravity_mps2 + delta[0]; // z'', eq (27)
        dx[9] = dtheta * dpsi * b[4] + b[5] * tau[0] + delta[1]; // phi'', eq (61)
        dx[10] = dphi * dpsi * b[2] + b[3] * tau[1] + delta[2]; // theta'', eq (38) corrected
        dx[11] = dphi * dtheta * b[0] + b[1] * tau[2] + delta[3]; // psi'', eq (31)
    }

    /// The wind's drag acceleration D w / m on x'', y'', z''.
    #[inline(always)]
    fn add_wind(&self, wind_mps: [T; 3], dx: &mut [T; N]) {
        for i in 0..3 {
            dx[6 + i] += self.wind_drag_nspm[i] * wind_mps[i] / self.mass_kg;
        }
    }
}

/// The design model as a plant kind (`plant.model = "paper"`).
pub struct Kind;

impl super::PlantSpec for Kind {
    const NAME: &'static str = "paper";
    const TAG: &'static str = "paper";
    const TITLE: &'static str = "design model";
    type Plant = PaperModel;
    fn build(
        _: &super::PlantConfig,
        vehicle: VehicleParams,
        initial: VehicleState,
        solver: SolverConfig,
    ) -> PaperModel {
        PaperModel::new(vehicle, initial, solver)
    }
}

impl Plant for PaperModel {
    fn name(&self) -> &'static str {
        "paper"
    }

    fn state(&self) -> VehicleState {
        let x = &self.x;
        VehicleState {
            position_m: [x[0], x[1], x[2]],
            euler_rad: [x[3], x[4], x[5]],
            velocity_mps: [x[6], x[7], x[8]],
            euler_rate_radps: [x[9], x[10], x[11]],
        }
    }

    fn advance(&mut self, t0: f64, t1: f64, cmd: &Command, loads: &dyn Loads) -> Result<(), SolverFailure> {
        let (iv, [phi0, theta0]) = self.begin_interval(cmd, loads);
        let mut at = StageLoads::new(loads);
        let mut f = |t: f64, x: &[f64; N], dx: &mut [f64; N]| {
            let (accel, w) = at.at(t);
            let trig = [phi0.at(x[3]), theta0.at(x[4])];
            iv.derivative(x, trig, accel, dx);
            if at.has_wind() {
                iv.add_wind(w, dx);
            }
        };
        self.solver.advance(&mut f, &mut |_| {}, t0, t1, &mut self.x)
    }

    fn solver_stats(&self) -> SolverStats {
        self.solver.stats
    }
}

impl LanePlant for PaperModel {
    /// Whether these design models can be integrated side by side: both on RK4 with one step.
    fn lanes_with(&self, other: &PaperModel) -> bool {
        self.solver.config.lanes_with(&other.solver.config)
    }

    /// `Plant::advance` of L design models at once, their states in lanes (`crate::lanes`):
    /// model l ends where its own `advance(t0, t1, &cmds[l], loads[l])` would, bit for bit, with
    /// the same solver counters and trigonometry bases (test `tests/lanes.rs`). Only the models
    /// with `active[l]` move. Models that are not `lanes_with` each other are advanced one by one.
    fn advance_lanes<const L: usize>(
        models: &mut [PaperModel; L],
        t0: f64,
        t1: f64,
        cmds: &[Command; L],
        loads: [&dyn Loads; L],
        active: [bool; L],
    ) -> [Result<(), SolverFailure>; L] {
        advance_lanes_by(
            models,
            t0,
            t1,
            cmds,
            loads,
            active,
            #[cfg(target_arch = "x86_64")]
            advance_lanes_avx,
            advance_lanes_with::<Lanes<L>, L>,
        )
    }
}

/// `advance_lanes` of four models compiled for AVX, on `lanes::F64x4`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn advance_lanes_avx(models: &mut [PaperModel; 4], step: LaneStep<'_, 4>) -> [Result<(), SolverFailure>; 4] {
    advance_lanes_with::<crate::lanes::F64x4, 4>(models, step)
}

/// The right-hand side of one control interval of L models in lanes: each lane's loads at the
/// stage time (asked lane by lane, where any lane's loads vary), the trigonometry near each
/// lane's bases, the derivative, and the wind's drag in the lanes that have wind (a lane without
/// wind adds nothing, as its model alone adds nothing: not even a zero, which would turn a -0.0
/// into a +0.0).
struct Stages<'a, V: Real, const L: usize> {
    loads: [StageLoads<'a>; L],
    varies: bool,
    wind: [bool; L],
    interval: Interval<V>,
    trig: [SinCosNearLanes<V, L>; 2],
}

impl<V: Lane<L>, const L: usize> crate::ode::Rhs<V, N> for Stages<'_, V, L> {
    #[inline(always)]
    fn eval(&mut self, t: f64, x: &[V; N], dx: &mut [V; N]) {
        let (accel, wind) = StageLoads::lanes_at(&mut self.loads, self.varies, t);
        let trig = [self.trig[0].at(x[3]), self.trig[1].at(x[4])];
        self.interval.derivative(x, trig, accel, dx);
        if self.wind.iter().all(|w| *w) {
            self.interval.add_wind(wind, dx);
        } else if self.wind.iter().any(|w| *w) {
            let mut with = *dx;
            self.interval.add_wind(wind, &mut with);
            for i in 6..9 {
                let (w, d) = (with[i].to_lanes(), dx[i].to_lanes());
                dx[i] = V::from_fn(|l| if self.wind[l] { w[l] } else { d[l] });
            }
        }
    }
}

/// The body of `advance_lanes`: each lane's set-up of `advance`, then `Solver::advance`'s RK4
/// loop on the lanes.
#[inline(always)]
fn advance_lanes_with<V: Lane<L>, const L: usize>(
    models: &mut [PaperModel; L],
    step: LaneStep<'_, L>,
) -> [Result<(), SolverFailure>; L] {
    let LaneStep { t0, t1, cmds, loads, active, first } = step;
    // An inactive lane flies a copy of lane `first` (finite numbers, thrown away); its model's
    // trigonometry bases are not moved.
    let src: [usize; L] = std::array::from_fn(|l| if active[l] { l } else { first });
    let mut set_up: [Option<(Interval, [SinCosNear; 2])>; L] = [None; L];
    for l in (0..L).filter(|l| active[*l]) {
        set_up[l] = Some(models[l].begin_interval(&cmds[l], loads[l]));
    }
    let set_up: [(Interval, [SinCosNear; 2]); L] =
        std::array::from_fn(|l| set_up[src[l]].expect("an active lane was set up"));
    let interval = Interval::<V>::gather(&std::array::from_fn(|l| set_up[l].0));
    // Not `[0, 1].map(..)`: a closure is compiled without the AVX of the function around it, and
    // the lanes it built were calls.
    let trig = [
        SinCosNearLanes::new(std::array::from_fn(|l| set_up[l].1[0])),
        SinCosNearLanes::new(std::array::from_fn(|l| set_up[l].1[1])),
    ];
    let stage_loads: [StageLoads<'_>; L] = std::array::from_fn(|l| StageLoads::new(loads[src[l]]));
    let varies = stage_loads.iter().any(StageLoads::varies);
    let wind = std::array::from_fn(|l| stage_loads[l].has_wind());
    let mut f = Stages { loads: stage_loads, varies, wind, interval, trig };
    let mut x: [V; N] = gather(std::array::from_fn(|l| &models[src[l]].x));
    let SolverConfig::Rk4 { step_s } = models[first].solver.config else { unreachable!("lanes_with admits RK4 only") };
    let stats = models.each_mut().map(|m| &mut m.solver.stats);
    let out = rk4_lanes(&mut f, |_| {}, &mut x, t0, t1, step_s, active, stats);
    scatter(&x, active, models.each_mut().map(|m| &mut m.x));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fly(plant: &mut PaperModel, cmd: Command, seconds: f64, dt: f64) {
        let n = (seconds / dt).round() as usize;
        for k in 0..n {
            plant.advance(k as f64 * dt, (k + 1) as f64 * dt, &cmd, &()).unwrap();
        }
    }

    #[test]
    fn hover_stays_put() {
        let p = VehicleParams::default();
        let mut m = PaperModel::new(p, VehicleState::at_rest([0.3, -0.2, 1.0]), SolverConfig::default());
        fly(&mut m, Command::hover(p.weight_n()), 10.0, 1e-3);
        let s = m.state();
        for (a, b) in s.position_m.iter().zip([0.3, -0.2, 1.0]) {
            assert!((a - b).abs() < 1e-9, "{s:?}");
        }
    }

    #[test]
    fn free_fall_and_climb_match_closed_forms() {
        let p = VehicleParams::default();
        for thrust in [0.0, 1.3 * p.weight_n()] {
            let mut m = PaperModel::new(p, VehicleState::at_rest([0.0; 3]), SolverConfig::default());
            let cmd = Command { thrust_n: thrust, ..Command::default() };
            fly(&mut m, cmd, 3.0, 1e-2);
            let a = thrust / p.mass_kg - p.gravity_mps2;
            let z = 0.5 * a * 9.0;
            let s = m.state();
            assert!((s.position_m[2] - z).abs() < 1e-9, "{} vs {z}", s.position_m[2]);
            assert!((s.velocity_mps[2] - 3.0 * a).abs() < 1e-9);
        }
    }
}
