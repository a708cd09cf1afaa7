//! Backstepping's lateral chains, x-theta (eqs (37)-(59)) and y-phi (eqs (60)-(79)), switching
//! terms excluded: one formula over `lanes::Real`, so that one controller computes them on `f64`
//! and four side by side on `lanes::F64x4` (`Backstepping::update_lanes`), each lane the `f64`
//! numbers bit for bit. What depends on the angular accelerations (phi'', theta'') is kept affine
//! in them (`AJet`); the parent solves for them.

use super::{AJet, Aff, BscInternals, DJet, Jet};
use crate::lanes::{Lane, Real};
use crate::state::VehicleState;
use crate::trajectory::Reference;

/// Outputs of the x-theta and y-phi chains for given (phi'', theta''), switching terms excluded.
pub(super) struct Lateral {
    pub(super) u3x: f64,
    pub(super) u3y: f64,
    pub(super) internals: BscInternals,
}

/// What the lateral chains read of the controller: gains, nominal mass and gravity, guards. On
/// `f64` one controller's; on lanes, several controllers' side by side.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ChainParams<T> {
    pub(super) mass_kg: T,
    pub(super) gravity_mps2: T,
    pub(super) min_cos: T,
    /// The smallest |thrust|, N (`min_thrust_weights` m g).
    pub(super) thrust_floor_n: T,
    pub(super) alpha5: T,
    pub(super) k5: T,
    pub(super) k6: T,
    pub(super) k7: T,
    pub(super) beta1: T,
    pub(super) beta2: T,
    pub(super) alpha1: T,
    pub(super) k1: T,
    pub(super) k2: T,
    pub(super) k3: T,
    pub(super) beta3: T,
    pub(super) beta4: T,
}

/// What the lateral chains read of the measured state (x and y, phi and theta).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ChainState<T> {
    pub(super) position_m: [T; 2],
    pub(super) velocity_mps: [T; 2],
    pub(super) euler_rad: [T; 2],
    pub(super) euler_rate_radps: [T; 2],
}

impl ChainState<f64> {
    #[inline(always)]
    pub(super) fn of(s: &VehicleState) -> Self {
        let two = |a: [f64; 3]| [a[0], a[1]];
        ChainState {
            position_m: two(s.position_m),
            velocity_mps: two(s.velocity_mps),
            euler_rad: two(s.euler_rad),
            euler_rate_radps: two(s.euler_rate_radps),
        }
    }
}

/// Everything the lateral chains are given, of one controller (`f64`) or of several in lanes.
#[derive(Debug, Clone, Copy)]
pub(super) struct ChainInput<T> {
    pub(super) params: ChainParams<T>,
    pub(super) state: ChainState<T>,
    /// The equivalent u_z and its two derivatives.
    pub(super) uz: Jet<T>,
    /// (sin, cos) of the measured phi and theta.
    pub(super) sc: [(T, T); 2],
}

impl Default for ChainInput<f64> {
    fn default() -> Self {
        ChainInput {
            params: ChainParams::default(),
            state: ChainState::default(),
            uz: Jet::constant(0.0),
            sc: [(0.0, 1.0); 2],
        }
    }
}

impl<V: Real> ChainInput<V> {
    /// L controllers' inputs side by side, lane l from `inputs[l]`.
    #[inline(always)]
    pub(super) fn gather<const L: usize>(inputs: &[ChainInput<f64>; L]) -> Self
    where
        V: Lane<L>,
    {
        macro_rules! lanes {
            ($($f:tt)+) => {
                V::from_fn(|l| inputs[l].$($f)+)
            };
        }
        let pair = |f: fn(&ChainState<f64>) -> &[f64; 2]| -> [V; 2] {
            std::array::from_fn(|i| V::from_fn(|l| f(&inputs[l].state)[i]))
        };
        ChainInput {
            params: ChainParams {
                mass_kg: lanes!(params.mass_kg),
                gravity_mps2: lanes!(params.gravity_mps2),
                min_cos: lanes!(params.min_cos),
                thrust_floor_n: lanes!(params.thrust_floor_n),
                alpha5: lanes!(params.alpha5),
                k5: lanes!(params.k5),
                k6: lanes!(params.k6),
                k7: lanes!(params.k7),
                beta1: lanes!(params.beta1),
                beta2: lanes!(params.beta2),
                alpha1: lanes!(params.alpha1),
                k1: lanes!(params.k1),
                k2: lanes!(params.k2),
                k3: lanes!(params.k3),
                beta3: lanes!(params.beta3),
                beta4: lanes!(params.beta4),
            },
            state: ChainState {
                position_m: pair(|s| &s.position_m),
                velocity_mps: pair(|s| &s.velocity_mps),
                euler_rad: pair(|s| &s.euler_rad),
                euler_rate_radps: pair(|s| &s.euler_rate_radps),
            },
            uz: Jet::new(lanes!(uz.v), lanes!(uz.d1), lanes!(uz.d2)),
            sc: [(lanes!(sc[0].0), lanes!(sc[0].1)), (lanes!(sc[1].0), lanes!(sc[1].1))],
        }
    }
}

/// The x-theta (37)-(59) and y-phi (60)-(79) chains in one pass, as affine functions of the
/// angular accelerations (phi'', theta'') they are evaluated for (`AJet`). One formula for one
/// controller (`f64`) and for several in lanes: lane l is controller l's `f64` numbers, bit for
/// bit (the reference is shared).
#[inline(always)]
pub(super) fn chains<T: Real>(input: &ChainInput<T>, r: &Reference) -> LateralAffine<T> {
    let ChainInput { params: p, state: s, uz, sc } = *input;
    let (zero, one) = (T::splat(0.0), T::splat(1.0));
    let m = p.mass_kg;
    let mc = p.min_cos;
    let phi = AJet::new(s.euler_rad[0], s.euler_rate_radps[0], Aff([zero, one, zero]));
    let theta = AJet::new(s.euler_rad[1], s.euler_rate_radps[1], Aff([zero, zero, one]));
    let (sth, cth) = theta.sin_cos_with(sc[1]);
    let (sph, cph) = phi.sin_cos_with(sc[0]);
    // Thrust as a jet: u_s = m (g + u_z) / (cos phi cos theta), eq (30).
    let c = (cph * cth).guard_away_from_zero(mc);
    let us = ((uz + p.gravity_mps2) * m) / c;
    let us = us.guard_away_from_zero(p.thrust_floor_n);
    let inv_m = one / m;

    // ---- x-theta ----
    // Design-model accelerations x'' = -(u_s/m) sin theta, y'' = (u_s/m) cos theta sin phi, as jets.
    let ax = -(us * sth) * inv_m;
    let ay = (us * cth * sph) * inv_m;
    let xd = |k: usize, i: usize| T::splat(r.pos[k][i]);
    // The errors and the reference have second derivatives free of (phi'', theta''): plain jets.
    let jet = Jet::new;
    let e5 = jet(s.position_m[0] - xd(0, 0), s.velocity_mps[0] - xd(1, 0), ax.v - xd(2, 0));
    let e6 = jet(s.velocity_mps[0] - xd(1, 0), ax.v - xd(2, 0), ax.d1 - xd(3, 0));
    let xdd = jet(xd(2, 0), xd(3, 0), xd(4, 0));
    let (d1, d2) = (one + p.alpha5 * p.k5, p.alpha5 + p.k5);
    // eq (46): virtual input for sin(theta)
    let phi1 = -(Jet::constant(m) / us) * (xdd - e5 * d1 - e6 * d2);
    let q1 = sth - phi1;
    // eq (50)/(53): desired theta', with the beta1/beta2 cross-term factor
    let phi2 = (phi1.derivative() + DJet::from((us * inv_m) * (p.beta1 / p.beta2) * (e6 + e5 * p.alpha5))
        - DJet::from(q1 * p.k6))
        / cth.guard_away_from_zero(mc);
    let z3 = s.euler_rate_radps[1] - phi2.v;
    // eq (54)/(59), without its switching term -Delta_3 sw(z3)
    let u3x = phi2.d1 + (-p.beta2 * q1.v * cth.v - p.k7 * z3);

    // ---- y-phi ----
    let e9 = jet(s.position_m[1] - xd(0, 1), s.velocity_mps[1] - xd(1, 1), ay.v - xd(2, 1));
    let e10 = jet(s.velocity_mps[1] - xd(1, 1), ay.v - xd(2, 1), ay.d1 - xd(3, 1));
    let ydd = jet(xd(2, 1), xd(3, 1), xd(4, 1));
    let (b1, b2) = (p.k1 * p.alpha1 + one, p.k1 + p.alpha1);
    // eq (66)/(67): virtual input for sin(phi)
    let phi1y = (Jet::constant(m) / (us * cth.guard_away_from_zero(mc))) * (ydd - e9 * b1 - e10 * b2);
    let q1y = sph - phi1y;
    // eq (69)
    let phi2y = (phi1y.derivative()
        - DJet::from((us * cth * inv_m) * (p.beta3 / p.beta4) * (e10 + e9 * p.alpha1))
        - DJet::from(q1y * p.k2))
        / cph.guard_away_from_zero(mc);
    let z3y = s.euler_rate_radps[0] - phi2y.v;
    // eq (73), without its switching term -Delta_4 sw(z3y)
    let u3y = phi2y.d1 + (-p.beta4 * q1y.v * cph.v - p.k3 * z3y);
    LateralAffine {
        u3x,
        u3y,
        cos_product: c.v,
        z3,
        z3y,
        phi1: phi1.v,
        dphi1: phi1.d1,
        phi2: phi2.v,
        dphi2: phi2.d1,
        phi1y: phi1y.v,
        dphi1y: phi1y.d1,
        phi2y: phi2y.v,
        dphi2y: phi2y.d1,
    }
}

/// `chains` of L controllers side by side on lane type `V`, split back into each one's `out`.
#[inline(always)]
pub(super) fn chains_in_lanes<V: Lane<L>, const L: usize>(
    inputs: &[ChainInput<f64>; L],
    r: &Reference,
    out: &mut [LateralAffine; L],
) {
    chains(&ChainInput::<V>::gather(inputs), r).split(out)
}

/// The lateral chains, switching terms excluded, with what depends on (phi'', theta'') kept
/// affine in them: u3x, u3y and the virtual inputs' rates phi2', phi2y'.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct LateralAffine<T = f64> {
    pub(super) u3x: Aff<T>,
    pub(super) u3y: Aff<T>,
    /// cos phi cos theta, guarded away from zero (the thrust's divisor).
    pub(super) cos_product: T,
    pub(super) z3: T,
    pub(super) z3y: T,
    pub(super) phi1: T,
    pub(super) dphi1: T,
    pub(super) phi2: T,
    pub(super) dphi2: Aff<T>,
    pub(super) phi1y: T,
    pub(super) dphi1y: T,
    pub(super) phi2y: T,
    pub(super) dphi2y: Aff<T>,
}

impl<V: Real> LateralAffine<V> {
    /// Each lane's chains into `out[l]`.
    #[inline(always)]
    pub(super) fn split<const L: usize>(self, out: &mut [LateralAffine; L])
    where
        V: Lane<L>,
    {
        let one = |v: V| v.to_lanes();
        let aff = |a: Aff<V>| a.0.map(one);
        let (u3x, u3y, dphi2, dphi2y) = (aff(self.u3x), aff(self.u3y), aff(self.dphi2), aff(self.dphi2y));
        let [cos_product, z3, z3y, phi1, dphi1, phi2, phi1y, dphi1y, phi2y] = [
            self.cos_product,
            self.z3,
            self.z3y,
            self.phi1,
            self.dphi1,
            self.phi2,
            self.phi1y,
            self.dphi1y,
            self.phi2y,
        ]
        .map(one);
        let at = |a: &[[f64; L]; 3], l: usize| Aff([a[0][l], a[1][l], a[2][l]]);
        for (l, o) in out.iter_mut().enumerate() {
            *o = LateralAffine {
                u3x: at(&u3x, l),
                u3y: at(&u3y, l),
                cos_product: cos_product[l],
                z3: z3[l],
                z3y: z3y[l],
                phi1: phi1[l],
                dphi1: dphi1[l],
                phi2: phi2[l],
                dphi2: at(&dphi2, l),
                phi1y: phi1y[l],
                dphi1y: dphi1y[l],
                phi2y: phi2y[l],
                dphi2y: at(&dphi2y, l),
            };
        }
    }
}

impl LateralAffine {
    /// The chains' outputs at (phi'', theta'').
    pub(super) fn at(&self, ddphi: f64, ddtheta: f64) -> Lateral {
        let internals = BscInternals {
            surfaces: [0.0, self.z3y, self.z3, 0.0],
            phi1: self.phi1,
            dphi1: self.dphi1,
            phi2: self.phi2,
            dphi2: self.dphi2.at(ddphi, ddtheta),
            phi1y: self.phi1y,
            dphi1y: self.dphi1y,
            phi2y: self.phi2y,
            dphi2y: self.dphi2y.at(ddphi, ddtheta),
            predicted_angular_accel: [ddphi, ddtheta],
        };
        Lateral { u3x: self.u3x.at(ddphi, ddtheta), u3y: self.u3y.at(ddphi, ddtheta), internals }
    }
}
