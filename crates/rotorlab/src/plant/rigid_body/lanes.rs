//! Rigid bodies side by side (`LanePlant`): their states and their RK4 steps on lanes, compiled
//! for AVX where the CPU has it.

use super::interval::{renormalise, Interval, Stages};
use super::*;
use crate::lanes::{gather, scatter, Lane, Lanes};
use crate::ode::{rk4_lanes, SolverConfig, SolverFailure};
use crate::plant::rotor::{allocate, speed_for_force, MixerLanes};
use crate::plant::{advance_lanes_by, Command, LanePlant, LaneStep, Loads, Plant, VehicleState};
use crate::state::read_fast;

impl LanePlant for RigidBody {
    /// Whether these rigid bodies can be integrated side by side by `advance_lanes`: each on
    /// RK4 with one step size, of one frame, all with or all without products of inertia, and
    /// none with a battery, ground effect or rotor drag (those fly alone: the same results).
    fn lanes_with(&self, other: &RigidBody) -> bool {
        !self.params.has_effects()
            && !other.params.has_effects()
            && self.solver.config.lanes_with(&other.solver.config)
            && self.mixer.frame == other.mixer.frame
            && (self.params.products_of_inertia == [0.0; 3]) == (other.params.products_of_inertia == [0.0; 3])
    }

    /// `Plant::advance` of L rigid bodies at once, their states in lanes (`crate::lanes`): body
    /// l ends where its own `advance(t0, t1, &cmds[l], loads[l])` would, bit for bit, with the
    /// same solver counters (test `tests/lanes.rs`). Only the bodies with `active[l]` move; an
    /// inactive lane computes a copy of an active one and is thrown away. Every pair must be
    /// `lanes_with` each other (else each body is advanced on its own, the same result).
    /// A body whose integration fails (a non-finite state) gets the error its own `advance`
    /// returns; its state after it is unspecified (a flight ends there).
    fn advance_lanes<const L: usize>(
        bodies: &mut [RigidBody; L],
        t0: f64,
        t1: f64,
        cmds: &[Command; L],
        loads: [&dyn Loads; L],
        active: [bool; L],
    ) -> [Result<(), SolverFailure>; L] {
        advance_lanes_by(
            bodies,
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

    /// The readouts side by side: the quaternion's normalisation, the rotation matrix's entries,
    /// the three angles' series and the rates in lanes (`state::read_fast`; AVX for four on a
    /// CPU that has it); a body whose readout needs libm this period (a follower rebasing, gimbal
    /// lock, NaN) is read alone. Bit for bit each body's `state()` (test
    /// `states_in_lanes_are_each_bodys_state`).
    fn states_lanes<const L: usize>(bodies: &[RigidBody; L], active: [bool; L], out: &mut [VehicleState; L]) {
        let Some(first) = active.iter().position(|a| *a) else { return };
        #[cfg(target_arch = "x86_64")]
        if L == 4 && std::arch::is_x86_feature_detected!("avx") {
            if let (Ok(b4), Ok(a4), Ok(o4)) = (
                <&[RigidBody; 4]>::try_from(&bodies[..]),
                <[bool; 4]>::try_from(&active[..]),
                <&mut [VehicleState; 4]>::try_from(&mut out[..]),
            ) {
                // SAFETY: the CPU has AVX (checked just above), all `states_avx` asks of it.
                unsafe { states_avx(b4, a4, first, o4) };
                return;
            }
        }
        states_with::<Lanes<L>, L>(bodies, active, first, out)
    }
}

/// `states_lanes` of four bodies compiled for AVX, on `lanes::F64x4`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn states_avx(bodies: &[RigidBody; 4], active: [bool; 4], first: usize, out: &mut [VehicleState; 4]) {
    states_with::<crate::lanes::F64x4, 4>(bodies, active, first, out)
}

/// The body of `states_lanes` on lane type `V`; an inactive lane reads a copy of lane `first`
/// (thrown away: its `out` is untouched).
#[inline(always)]
pub(super) fn states_with<V: Lane<L>, const L: usize>(
    bodies: &[RigidBody; L],
    active: [bool; L],
    first: usize,
    out: &mut [VehicleState; L],
) {
    let src: [usize; L] = std::array::from_fn(|l| if active[l] { l } else { first });
    let x = |n: usize| V::from_fn(|l| bodies[src[l]].x[n]);
    let q: [V; 4] = std::array::from_fn(|n| x(QUAT.start + n));
    let w: [V; 3] = std::array::from_fn(|n| x(RATES.start + n));
    let follow: [[[f64; 3]; 3]; L] = std::array::from_fn(|l| bodies[src[l]].readout.get().bases());
    let bases: [[V; 3]; 3] = std::array::from_fn(|a| std::array::from_fn(|c| V::from_fn(|l| follow[l][a][c])));
    let fast = read_fast(q, w, bases);
    // Split into lanes by plain loops: the arrays' `map` with a closure was compiled out of line
    // (`try_map`) whenever the inliner's budget moved, four calls a readout.
    let (mut euler, mut rates) = ([[0.0; L]; 3], [[0.0; L]; 3]);
    let mut angles = [([0.0; L], [0.0; L], [0.0; L]); 3];
    for i in 0..3 {
        euler[i] = fast.euler[i].to_lanes();
        rates[i] = fast.rates[i].to_lanes();
        let (a, xr, q) = fast.angles[i];
        angles[i] = (a.to_lanes(), xr.to_lanes(), q.to_lanes());
    }
    let ca2 = fast.ca2.to_lanes();
    for l in 0..L {
        if !active[l] {
            continue;
        }
        let mut one = crate::state::FastEuler {
            euler: [euler[0][l], euler[1][l], euler[2][l]],
            rates: [rates[0][l], rates[1][l], rates[2][l]],
            ca2: ca2[l],
            angles: [(0.0, 0.0, 0.0); 3],
        };
        for (o, (a, xr, q)) in one.angles.iter_mut().zip(&angles) {
            *o = (a[l], xr[l], q[l]);
        }
        let b = &bodies[l];
        if one.taken() {
            // Field by field into place: a state built aside and copied in was read back with
            // wide loads across its narrow stores (a stalled store forward: a tenth of the
            // readout's time).
            let o = &mut out[l];
            for n in 0..3 {
                o.position_m[n] = b.x[POS.start + n];
                o.velocity_mps[n] = b.x[VEL.start + n];
                o.euler_rad[n] = one.euler[n];
                o.euler_rate_radps[n] = one.rates[n];
            }
        } else {
            out[l] = b.state();
        }
    }
}

/// `advance_lanes` of four bodies compiled for AVX, on `lanes::F64x4`: each lanes operation
/// one 256-bit instruction (the same IEEE operations, so the same numbers).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn advance_lanes_avx(bodies: &mut [RigidBody; 4], step: LaneStep<'_, 4>) -> [Result<(), SolverFailure>; 4] {
    advance_lanes_with::<crate::lanes::F64x4, 4>(bodies, step)
}

/// The body of `advance_lanes`: the per-vehicle set-up of `advance` in each lane (mixer,
/// payload, rotor health, clamps), then `Solver::advance`'s RK4 loop on the lanes.
#[inline(always)]
pub(super) fn advance_lanes_with<V: Lane<L>, const L: usize>(
    bodies: &mut [RigidBody; L],
    step: LaneStep<'_, L>,
) -> [Result<(), SolverFailure>; L] {
    let LaneStep { t0, t1, cmds, loads, active, first } = step;
    // An inactive lane flies a copy of lane `first`: finite numbers, thrown away.
    let src: [usize; L] = std::array::from_fn(|l| if active[l] { l } else { first });
    for l in 0..L {
        if active[l] {
            bodies[l].begin_loads(loads[l]);
        }
    }
    let interval = Interval::<V>::gather(std::array::from_fn(|l| &bodies[src[l]].interval));
    let range = |b: &RigidBody| (b.params.rotor.min_speed_radps, b.params.rotor.max_speed_radps);
    let wmin = V::from_fn(|l| range(&bodies[src[l]]).0);
    let wmax = V::from_fn(|l| range(&bodies[src[l]]).1);
    // The rotor speed commands of every lane at once: `speed_commands` then `begin_interval`'s
    // clamp, each lane's numbers bit for bit (the mixers' chains of divisions and square roots
    // side by side instead of one lane's after another's).
    let mixers: [MixerLanes<f64>; L] = std::array::from_fn(|l| bodies[src[l]].mixer.lanes());
    let mixer = MixerLanes::<V>::gather(&mixers);
    // Lanes built outside closures (see below).
    let c: [[f64; 4]; L] = std::array::from_fn(|l| cmds[src[l]].as_array());
    let cmd: [V; 4] =
        [V::from_fn(|l| c[l][0]), V::from_fn(|l| c[l][1]), V::from_fn(|l| c[l][2]), V::from_fn(|l| c[l][3])];
    let forces = allocate(&mixer, cmd);
    // A loop, not `map`: a closure is compiled without the AVX of the function around it, and
    // its lane operations became calls.
    let mut w_cmd = forces;
    for w in &mut w_cmd {
        *w = speed_for_force(&mixer, *w).clamp_to(wmin, wmax);
    }
    let mut x: [V; N] = gather(std::array::from_fn(|l| &bodies[src[l]].x));
    // Bodies in lanes have no ground effect or rotor drag (`lanes_with`).
    let mut f = Stages::<V, L, false>::new(std::array::from_fn(|l| loads[src[l]]), &interval, w_cmd);
    let SolverConfig::Rk4 { step_s } = bodies[first].solver.config else { unreachable!("lanes_with admits RK4 only") };
    let stats = bodies.each_mut().map(|b| &mut b.solver.stats);
    let out = rk4_lanes(&mut f, |x| renormalise(x, wmin, wmax), &mut x, t0, t1, step_s, active, stats);
    scatter(&x, active, bodies.each_mut().map(|b| &mut b.x));
    out
}
