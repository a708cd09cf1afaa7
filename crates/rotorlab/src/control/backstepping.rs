//! Conventional backstepping (BSC), spec section 2: integrator backstepping with Lyapunov redesign
//! for the matched disturbance, written in tracking form for all four subsystems. The switching
//! function is pluggable: sgn (the paper's BSC), sat (boundary layer), or fuzzy (FBSC).
//!
//! Derivatives: phi1', phi2' and their y twins are exact total time derivatives along the
//! closed loop of the design model, by second-order forward-mode AD (`Jet`). The angular
//! accelerations phi'', theta'' that enter phi2' (through u_s'' and sin/cos terms) depend on the
//! torques being computed; since the laws are affine in them, they are solved for exactly from
//! three evaluations (the design model gives theta'' = u3x, phi'' = u3y).
//!
//! Switching terms are held while differentiating (spec section 2), and more: the predicted
//! accelerations inside the derivatives, and the thrust the lateral chains divide by, are those of
//! the equivalent (switching-free) closed loop. With sgn the switching part of u_z flips every
//! sample; fed into u_s' and u_s'' it kicked phi2, phi2y by several rad/s per sample and coupled
//! the altitude's chattering into roll and pitch (measured: a 0.5 rad roll swing in the first
//! second on the design model, and divergence of the rigid body). Its average, which is what moves
//! the vehicle, is the equivalent control. With Delta = 0 both readings coincide and the derivatives
//! are exact (tested against finite differences).

mod chains;

use super::fbsc::{self, FuzzyBoundaryLayer};
use super::jet::{AJet, Aff, DJet, Jet};
use super::switching::{Fixed, Sat, Sgn, Switching};
use super::Controller;
use crate::error::{FieldError, Within};
use crate::lanes::{Lane, Lanes};
use crate::state::{wrap_pi, Command, VehicleState};
use crate::trajectory::Reference;
use crate::trig::SinCosFollow;
use crate::vehicle::{BCoeffs, VehicleParams};
use chains::{chains, chains_in_lanes, ChainInput, ChainParams, ChainState, LateralAffine};
use serde::{Deserialize, Serialize};

/// Scenario form of backstepping, `[controller] kind = "backstepping"`: BSC with `sgn`, BSC-sat
/// with `sat`, FBSC with `fuzzy` switching.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct BacksteppingConfig {
    /// Name in tables; default from the switching function ("bsc", "bsc_sat", "fbsc").
    #[serde(default)]
    pub name: Option<String>,
    /// Switching function of the robust terms Delta sw(s); default sgn (the paper's BSC).
    #[serde(default)]
    pub switching: SwitchingConfig,
    /// Gains of the four subsystems; default Table 3 as restored in the spec.
    #[serde(default)]
    pub gains: BscGains,
    /// Guards against the laws' singularities.
    #[serde(default)]
    pub limits: BscLimits,
    /// The controller's own model of the vehicle; absent means the plant's `[vehicle]` values.
    #[serde(default)]
    pub nominal: Option<VehicleParams>,
}

impl BacksteppingConfig {
    /// The paper's BSC (sgn switching) with Table 3's gains.
    pub fn bsc() -> Self {
        Self::default()
    }

    /// The same law with another switching function.
    pub fn with_switching(switching: SwitchingConfig) -> Self {
        Self { switching, ..Self::default() }
    }

    /// The name in tables: `name`, else "bsc", "bsc_sat" or "fbsc" after the switching function.
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            match self.switching {
                SwitchingConfig::Sgn => "bsc",
                SwitchingConfig::Sat { .. } => "bsc_sat",
                SwitchingConfig::Fuzzy { .. } => "fbsc",
            }
            .to_string()
        })
    }

    /// Checks gains, limits and the switching law (its fuzzy system is loaded and checked);
    /// keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if let Some(n) = &self.nominal {
            n.validate().within("nominal")?;
        }
        self.gains.validate().within("gains")?;
        self.limits.validate().within("limits")?;
        self.switching.validate().within("switching")?;
        self.switching.rate_scales(self.gains.surface_gains(), self.gains.deltas()).within("switching")?;
        if let SwitchingConfig::Fuzzy { system, boundary, .. } = &self.switching {
            let sys = fbsc::load_system(system.as_deref())
                .map_err(|e| FieldError::new("system", e.to_string()))
                .within("switching")?;
            FuzzyBoundaryLayer::new(sys, *boundary, [0.0; 4])
                .map_err(|e| FieldError::new("system", e.to_string()))
                .within("switching")?;
        }
        Ok(())
    }

    /// The controller, on the nominal vehicle parameters it is given.
    pub fn build(&self, nominal: VehicleParams) -> Result<Backstepping, FieldError> {
        let switching = self.switching.build(self.gains.surface_gains(), self.gains.deltas()).within("switching")?;
        Ok(Backstepping::new(self.label(), nominal, self.gains, self.limits, switching))
    }
}

/// Scenario form of the switching function. Channels are ordered (z, phi, theta, psi).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SwitchingConfig {
    /// sgn(s): the paper's BSC (discontinuous; chatters when sampled).
    #[default]
    Sgn,
    /// sat(s / Phi) with a boundary-layer width Phi per channel.
    Sat {
        /// Boundary-layer width Phi per channel (z, phi, theta, psi), in the units of the
        /// channel's sliding variable: m/s for z, rad/s for the others.
        #[serde(default = "default_boundary")]
        boundary: [f64; 4],
    },
    /// FBSC: the fuzzy boundary layer F(U sat(s/Phi), U sat(tau_d s'/Phi)) / U (spec section 3).
    Fuzzy {
        /// Boundary-layer width Phi per channel (z, phi, theta, psi).
        #[serde(default = "default_boundary")]
        boundary: [f64; 4],
        /// Rate scale tau_d per channel, s; absent means `rate_fraction` (or its default).
        #[serde(default)]
        rate_scale_s: Option<[f64; 4]>,
        /// Rate scale as a fraction rho in (0, 1) of its stability limit per channel:
        /// tau_d = rho min(1/k, Phi/Delta) (k = k_z, k3, k7, k_psi), so that both limits of
        /// `rate_scales` hold by construction (a tuner searches this box, not `rate_scale_s`).
        /// Absent (and no `rate_scale_s`): rho = 0.25 on every channel. Not with `rate_scale_s`.
        #[serde(default)]
        rate_fraction: Option<[f64; 4]>,
        /// A fuzzy system file (.fis, .fll, .fcl) with two inputs and one output on symmetric
        /// ranges; absent means the paper's 7x7 system as shipped. Relative to the working folder.
        #[serde(default)]
        system: Option<String>,
        /// Time constant of a first-order low-pass filter on s' (the backward difference), s; 0
        /// (default, the paper's FBSC as we read it): no filter. Sensor noise reaches s' amplified
        /// by 1/T; the filter trades that for lag.
        #[serde(default)]
        rate_filter_s: f64,
    },
}

/// Boundary-layer widths Phi per channel (z, phi, theta, psi): FBSC's defaults (kappa T Delta at
/// 1 ms, `control::fbsc::DEFAULT_BOUNDARY`), for BSC-sat too so the two compare like for like.
pub fn default_boundary() -> [f64; 4] {
    fbsc::DEFAULT_BOUNDARY
}

impl SwitchingConfig {
    /// Keys relative to `[controller.switching]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let boundary = match self {
            SwitchingConfig::Sgn => return Ok(()),
            SwitchingConfig::Sat { boundary } | SwitchingConfig::Fuzzy { boundary, .. } => boundary,
        };
        for (i, b) in boundary.iter().enumerate() {
            if !(b.is_finite() && *b > 0.0) {
                return Err(FieldError::new(
                    format!("boundary[{i}]"),
                    format!("{b} must be a positive width (one per channel z, phi, theta, psi)"),
                ));
            }
        }
        if let SwitchingConfig::Fuzzy { rate_filter_s, .. } = self {
            if !(rate_filter_s.is_finite() && *rate_filter_s >= 0.0) {
                return Err(FieldError::new("rate_filter_s", format!("{rate_filter_s} must be >= 0 s (0: no filter)")));
            }
        }
        if let SwitchingConfig::Fuzzy { rate_fraction: Some(f), rate_scale_s, .. } = self {
            if rate_scale_s.is_some() {
                return Err(FieldError::new(
                    "rate_fraction",
                    "give rate_scale_s (seconds) or rate_fraction (of the stability limit), not both",
                ));
            }
            for (i, r) in f.iter().enumerate() {
                if !(r.is_finite() && *r > 0.0 && *r < 1.0) {
                    return Err(FieldError::new(
                        format!("rate_fraction[{i}]"),
                        format!("{r} must lie in (0, 1): tau_d = rate_fraction x min(1/k, Phi/Delta), one per channel z, phi, theta, psi"),
                    ));
                }
            }
        }
        if let SwitchingConfig::Fuzzy { rate_scale_s: Some(r), .. } = self {
            for (i, t) in r.iter().enumerate() {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(FieldError::new(
                        format!("rate_scale_s[{i}]"),
                        format!("{t} must be >= 0 s (one per channel z, phi, theta, psi)"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The rate scales tau_d per channel for the surface gains k = (k_z, k3, k7, k_psi) and the
    /// switching gains Delta (z, phi, theta, psi), checking both stability limits of the layer:
    /// - tau_d k < 1 (spec section 3: with s' ~ -k s the layer's slope is (1 - tau_d k)/Phi);
    /// - tau_d Delta / Phi < 1 (ours: sampled, s' is the backward difference, and the switching
    ///   term itself moves s by T Delta sw per period; the loop s[n+1] = (1 - a - b) s[n] + b s[n-1]
    ///   with b = tau_d Delta / Phi has a root outside the unit circle once b > 1).
    ///
    /// Absent `rate_scale_s` means tau_d = rho min(1/k, Phi/Delta) with rho `rate_fraction`
    /// (default 0.25 per channel).
    pub fn rate_scales(&self, k: [f64; 4], delta: [f64; 4]) -> Result<[f64; 4], FieldError> {
        let SwitchingConfig::Fuzzy { rate_scale_s, rate_fraction, boundary, .. } = self else { return Ok([0.0; 4]) };
        let rho = rate_fraction.unwrap_or([fbsc::DEFAULT_RATE_FRACTION; 4]);
        let tau = rate_scale_s.unwrap_or(std::array::from_fn(|c| {
            let by_delta = if delta[c] > 0.0 { boundary[c] / delta[c] } else { f64::INFINITY };
            rho[c] * (1.0 / k[c]).min(by_delta)
        }));
        for c in 0..4 {
            let ch = ["z", "phi", "theta", "psi"][c];
            let t = tau[c];
            if t * k[c] >= 1.0 {
                return Err(FieldError::new(
                    format!("rate_scale_s[{c}]"),
                    format!("channel {ch}: tau_d k = {t} x {} = {:.3} must stay below 1 (with s' ~ -k s the layer's slope is (1 - tau_d k)/Phi)", k[c], t * k[c]),
                ));
            }
            if t * delta[c] / boundary[c] >= 1.0 {
                return Err(FieldError::new(
                    format!("rate_scale_s[{c}]"),
                    format!(
                        "channel {ch}: tau_d Delta / Phi = {t} x {} / {} = {:.3} must stay below 1 (the sampled rate term then feeds the switching back on itself and chatters)",
                        delta[c],
                        boundary[c],
                        t * delta[c] / boundary[c]
                    ),
                ));
            }
        }
        Ok(tau)
    }
}

impl SwitchingConfig {
    /// Builds the law; `k` and `delta` are the surface and switching gains per channel, for the
    /// fuzzy rate scales.
    /// Keys of errors relative to `[controller.switching]`.
    pub fn build(&self, k: [f64; 4], delta: [f64; 4]) -> Result<Box<dyn Switching>, FieldError> {
        Ok(match self {
            SwitchingConfig::Sgn => Box::new(Sgn),
            SwitchingConfig::Sat { boundary } => Box::new(Sat { boundary: *boundary }),
            SwitchingConfig::Fuzzy { boundary, system, rate_filter_s, .. } => {
                let tau = self.rate_scales(k, delta)?;
                let sys = fbsc::load_system(system.as_deref()).map_err(|e| FieldError::new("system", e.to_string()))?;
                let layer = FuzzyBoundaryLayer::new(sys, *boundary, tau)
                    .map_err(|e| FieldError::new("system", e.to_string()))?;
                Box::new(layer.with_rate_filter(*rate_filter_s))
            }
        })
    }
}

/// Table 3 gains (as best read; spec section 2), per subsystem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BscGains {
    // altitude, eqs (27)-(30)
    /// Altitude switching gain Delta_z, m/s^2.
    pub delta_z: f64,
    /// Altitude surface slope, 1/s: s_z = e_z' + alpha6 e_z.
    pub alpha6: f64,
    /// Altitude surface gain, 1/s: near the surface s_z' ~ -k_z s_z.
    pub k_z: f64,
    // yaw, eqs (31)-(36)
    /// Yaw switching gain Delta_psi, rad/s^2.
    pub delta_psi: f64,
    /// Yaw surface slope, 1/s: s_psi = e_psi' + alpha7 e_psi.
    pub alpha7: f64,
    /// Yaw surface gain, 1/s: near the surface s_psi' ~ -k_psi s_psi.
    pub k_psi: f64,
    // x-theta, eqs (37)-(59)
    /// Pitch switching gain Delta_3, rad/s^2.
    pub delta_3: f64,
    /// x error slope, 1/s: the x error closes as e'' + (alpha5 + k5) e' + (1 + alpha5 k5) e = 0.
    pub alpha5: f64,
    /// x virtual-input gain, 1/s (eq 46).
    pub k5: f64,
    /// Gain on the sin(theta) tracking error q1 = sin theta - phi1, 1/s.
    pub k6: f64,
    /// Pitch-rate surface gain on z3 = theta' - phi2, 1/s.
    pub k7: f64,
    /// Numerator of the x-theta cross-term weight beta1 / beta2 in phi2.
    pub beta1: f64,
    /// Denominator of the x-theta cross-term weight beta1 / beta2; also weighs q1 cos theta in the
    /// pitch law.
    pub beta2: f64,
    // y-phi, eqs (60)-(79)
    /// Roll switching gain Delta_4, rad/s^2.
    pub delta_4: f64,
    /// y error slope, 1/s: the y error closes as e'' + (alpha1 + k1) e' + (1 + alpha1 k1) e = 0.
    pub alpha1: f64,
    /// y virtual-input gain, 1/s (eq 66).
    pub k1: f64,
    /// Gain on the sin(phi) tracking error q1y = sin phi - phi1y, 1/s.
    pub k2: f64,
    /// Roll-rate surface gain on z3y = phi' - phi2y, 1/s.
    pub k3: f64,
    /// Numerator of the y-phi cross-term weight beta3 / beta4 in phi2y (eq 69).
    pub beta3: f64,
    /// Denominator of the y-phi cross-term weight beta3 / beta4; also weighs q1y cos phi in the
    /// roll law (eq 73).
    pub beta4: f64,
}

impl Default for BscGains {
    fn default() -> Self {
        Self {
            delta_z: 3.6,
            alpha6: 14.6,
            k_z: 1.0,
            delta_psi: 34.6,
            alpha7: 13.5,
            k_psi: 65.4,
            delta_3: 25.0,
            alpha5: 0.245,
            k5: 0.154,
            k6: 0.245,
            k7: 1.4,
            beta1: 0.5,
            beta2: 0.7,
            delta_4: 34.6,
            alpha1: 1.45,
            k1: 0.5,
            k2: 0.7,
            k3: 1.67,
            beta3: 0.8,
            beta4: 0.5,
        }
    }
}

impl BscGains {
    /// Every gain finite; the Delta bounds >= 0; the rest positive (the Lyapunov argument needs it).
    pub fn validate(&self) -> Result<(), FieldError> {
        let g = self;
        let all = [
            ("delta_z", g.delta_z, true),
            ("alpha6", g.alpha6, false),
            ("k_z", g.k_z, false),
            ("delta_psi", g.delta_psi, true),
            ("alpha7", g.alpha7, false),
            ("k_psi", g.k_psi, false),
            ("delta_3", g.delta_3, true),
            ("alpha5", g.alpha5, false),
            ("k5", g.k5, false),
            ("k6", g.k6, false),
            ("k7", g.k7, false),
            ("beta1", g.beta1, false),
            ("beta2", g.beta2, false),
            ("delta_4", g.delta_4, true),
            ("alpha1", g.alpha1, false),
            ("k1", g.k1, false),
            ("k2", g.k2, false),
            ("k3", g.k3, false),
            ("beta3", g.beta3, false),
            ("beta4", g.beta4, false),
        ];
        for (name, v, may_be_zero) in all {
            if !v.is_finite() {
                return Err(FieldError::new(name, format!("{v} must be a finite number")));
            }
            if v < 0.0 || (!may_be_zero && v == 0.0) {
                let want = if may_be_zero { ">= 0" } else { "> 0" };
                return Err(FieldError::new(name, format!("{v} must be {want}")));
            }
        }
        Ok(())
    }

    /// Switching gains per channel (z, phi, theta, psi).
    pub fn deltas(&self) -> [f64; 4] {
        [self.delta_z, self.delta_4, self.delta_3, self.delta_psi]
    }

    /// The gain k of each channel's last step (z, phi, theta, psi): k_z, k3, k7, k_psi. Near the
    /// surface s' ~ -k s.
    pub fn surface_gains(&self) -> [f64; 4] {
        [self.k_z, self.k3, self.k7, self.k_psi]
    }
}

/// Guards against the singularities of the laws (documented in docs/conventions.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BscLimits {
    /// Smallest |cos| used as a divisor (cos theta, cos phi, cos phi cos theta): 0.17 is 80 deg.
    pub min_cos: f64,
    /// Thrust range of the command, as multiples of the nominal weight m g.
    pub min_thrust_weights: f64,
    /// Largest commanded thrust, in multiples of m g.
    pub max_thrust_weights: f64,
}

impl Default for BscLimits {
    fn default() -> Self {
        Self { min_cos: 0.17, min_thrust_weights: 0.05, max_thrust_weights: 4.0 }
    }
}

impl BscLimits {
    /// min_cos in (0, 1) and 0 < min_thrust_weights < max_thrust_weights < infinity; keys relative
    /// to `[controller.limits]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(self.min_cos > 0.0 && self.min_cos < 1.0) {
            return Err(FieldError::new("min_cos", format!("{} must lie in (0, 1)", self.min_cos)));
        }
        if !(self.min_thrust_weights > 0.0
            && self.min_thrust_weights < self.max_thrust_weights
            && self.max_thrust_weights.is_finite())
        {
            return Err(FieldError::new(
                "min_thrust_weights",
                format!(
                    "need 0 < min_thrust_weights ({}) < max_thrust_weights ({})",
                    self.min_thrust_weights, self.max_thrust_weights
                ),
            ));
        }
        Ok(())
    }
}

/// What the controller computed at the last sample: the virtual inputs and their derivatives, for
/// tests and logs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct BscInternals {
    /// Sliding variables (s_z, z3y, z3, s_psi).
    pub surfaces: [f64; 4],
    /// Virtual input for sin(theta) of the x-theta chain (eq 46).
    pub phi1: f64,
    /// Its time derivative, 1/s.
    pub dphi1: f64,
    /// Desired pitch rate theta' (eqs 50, 53), rad/s.
    pub phi2: f64,
    /// Its time derivative, rad/s^2.
    pub dphi2: f64,
    /// Virtual input for sin(phi) of the y-phi chain (eqs 66, 67).
    pub phi1y: f64,
    /// Its time derivative, 1/s.
    pub dphi1y: f64,
    /// Desired roll rate phi' (eq 69), rad/s.
    pub phi2y: f64,
    /// Its time derivative, rad/s^2.
    pub dphi2y: f64,
    /// Angular accelerations (phi'', theta'') the design model predicts for this command.
    pub predicted_angular_accel: [f64; 2],
}

/// Names of the diagnostic channels: the sliding variables of the four channels.
const DIAGNOSTICS: [&str; 4] = ["s_z", "s_phi", "s_theta", "s_psi"];

/// Backstepping controller with a pluggable switching function.
pub struct Backstepping {
    name: String,
    /// The controller's model of the vehicle (its inertia coefficients B are taken from it once,
    /// in `new`).
    pub nominal: VehicleParams,
    b: BCoeffs,
    /// Gains, read at every update.
    pub gains: BscGains,
    /// Singularity guards, read at every update.
    pub limits: BscLimits,
    switching: Law,
    /// What the last update computed.
    pub last: BscInternals,
    /// sin and cos of the measured phi and theta, near the last step's (`trig::SinCosFollow`).
    trig: [SinCosFollow; 2],
}

/// The switching law, as `Switching::fixed` answered at construction: a stateless one (sgn,
/// sat) evaluated in the law itself, without a virtual call; any other through its trait object.
enum Law {
    Fixed(Fixed),
    Stateful(Box<dyn Switching>),
}

/// What precedes the lateral chains in an update: the altitude and yaw laws and the attitude's
/// sines and cosines.
#[derive(Debug, Clone, Copy, Default)]
struct Prelude {
    /// The applied u_z (with its switching term), m/s^2.
    uz_applied: f64,
    s_z: f64,
    s_psi: f64,
    tau_psi: f64,
}

impl Backstepping {
    /// The controller named `name` (its label) on the nominal vehicle, with these gains, guards and
    /// switching law.
    pub fn new(
        name: impl Into<String>,
        nominal: VehicleParams,
        gains: BscGains,
        limits: BscLimits,
        switching: Box<dyn Switching>,
    ) -> Self {
        Self {
            name: name.into(),
            b: nominal.b_coeffs(),
            nominal,
            gains,
            limits,
            switching: match switching.fixed() {
                Some(f) => Law::Fixed(f),
                None => Law::Stateful(switching),
            },
            last: BscInternals::default(),
            trig: [SinCosFollow::default(); 2],
        }
    }

    /// Thrust as a jet: u_s = m (g + u_z) / (cos phi cos theta), eq (30), with u_z's jet.
    #[cfg(test)] // the oracle's; `chains` and `update` compute the same inline
    fn thrust_jet(&self, uz: Jet, phi: Jet, theta: Jet) -> Jet {
        let m = self.nominal.mass_kg;
        let c = (phi.cos() * theta.cos()).guard_away_from_zero(self.limits.min_cos);
        let us = (m * (uz + self.nominal.gravity_mps2)) / c;
        us.guard_away_from_zero(self.limits.min_thrust_weights * self.nominal.weight_n())
    }

    /// sw(s) of channel `ch`: the switching law's value (a stateless one evaluated here).
    #[inline(always)]
    fn sw(&mut self, ch: usize, s: f64, dt_s: f64) -> f64 {
        match &mut self.switching {
            Law::Fixed(f) => f.value(ch, s),
            Law::Stateful(law) => law.value(ch, s, dt_s),
        }
    }

    /// The chains' parameters from the gains, the nominal vehicle and the limits (read at every
    /// update: the fields are public).
    #[inline(always)]
    fn chain_params(&self) -> ChainParams<f64> {
        let g = &self.gains;
        ChainParams {
            mass_kg: self.nominal.mass_kg,
            gravity_mps2: self.nominal.gravity_mps2,
            min_cos: self.limits.min_cos,
            thrust_floor_n: self.limits.min_thrust_weights * self.nominal.weight_n(),
            alpha5: g.alpha5,
            k5: g.k5,
            k6: g.k6,
            k7: g.k7,
            beta1: g.beta1,
            beta2: g.beta2,
            alpha1: g.alpha1,
            k1: g.k1,
            k2: g.k2,
            k3: g.k3,
            beta3: g.beta3,
            beta4: g.beta4,
        }
    }

    /// The lateral chains of this controller (`chains` on `f64`).
    /// `sc`: (sin, cos) of the measured phi and theta.
    #[cfg(test)]
    fn lateral(&self, s: &VehicleState, r: &Reference, uz: Jet, sc: [(f64, f64); 2]) -> LateralAffine {
        chains(&ChainInput { params: self.chain_params(), state: ChainState::of(s), uz, sc }, r)
    }

    /// The altitude (27)-(30) and yaw (31)-(36) laws, their switching terms (channels z, psi)
    /// asked, and the chains' input into `chains`.
    #[inline(always)]
    fn prelude(&mut self, dt_s: f64, s: &VehicleState, r: &Reference, chains: &mut ChainInput<f64>) -> Prelude {
        let g = self.gains;
        let b = self.b;
        let [dphi, dtheta, dpsi] = s.euler_rate_radps;

        // ---- altitude, eqs (27)-(30) ----
        let e_z = s.position_m[2] - r.pos[0][2];
        let de_z = s.velocity_mps[2] - r.pos[1][2];
        let s_z = de_z + g.alpha6 * e_z;
        let sw_z = self.sw(0, s_z, dt_s);
        let (c1, c2) = (1.0 + g.alpha6 * g.k_z, g.alpha6 + g.k_z);
        // Equivalent (switching-free) u_z and its derivatives: along that closed loop z'' = u_z,eq,
        // so e_z'' = u_z,eq - z_d'' and e_z''' = u_z,eq' - z_d'''.
        let uz_v = r.pos[2][2] - c1 * e_z - c2 * de_z;
        let dde_z = uz_v - r.pos[2][2];
        let uz_d1 = r.pos[3][2] - c1 * de_z - c2 * dde_z;
        let ddde_z = uz_d1 - r.pos[3][2];
        let uz_d2 = r.pos[4][2] - c1 * dde_z - c2 * ddde_z;
        let uz_eq = Jet::new(uz_v, uz_d1, uz_d2);

        // ---- yaw, eqs (31)-(36) ----
        let e_psi = wrap_pi(s.euler_rad[2] - r.yaw[0]);
        let de_psi = dpsi - r.yaw[1];
        let s_psi = de_psi + g.alpha7 * e_psi;
        let sw_psi = self.sw(3, s_psi, dt_s);
        let u_psi =
            r.yaw[2] - (1.0 + g.alpha7 * g.k_psi) * e_psi - (g.alpha7 + g.k_psi) * de_psi - g.delta_psi * sw_psi;
        let tau_psi = (u_psi - b.b1 * dphi * dtheta) / b.b2;

        let sc = [self.trig[0].at(s.euler_rad[0]), self.trig[1].at(s.euler_rad[1])];
        *chains = ChainInput { params: self.chain_params(), state: ChainState::of(s), uz: uz_eq, sc };
        Prelude {
            // eq (30): the applied u_z carries the switching term
            uz_applied: uz_v - g.delta_z * sw_z,
            s_z,
            s_psi,
            tau_psi,
        }
    }

    /// After the chains: (phi'', theta'') solved for, the switching terms of channels phi and
    /// theta asked, the torques and the thrust.
    #[inline(always)]
    fn conclude(&mut self, dt_s: f64, s: &VehicleState, pre: &Prelude, lat: &LateralAffine) -> Command {
        let g = self.gains;
        let b = self.b;
        let [dphi, dtheta, dpsi] = s.euler_rate_radps;
        // The laws are affine in (phi'', theta''); the design model closes the loop with
        // phi'' = u3y, theta'' = u3x (switching-free). Solve the 2x2 system (I - J) a = f0, with
        // f0 and J the affine chains' constant terms and coefficients (one pass, `AJet`).
        let ([f0y, j11, j12], [f0x, j21, j22]) = (lat.u3y.0, lat.u3x.0);
        let (a11, a12, a21, a22) = (1.0 - j11, -j12, -j21, 1.0 - j22);
        let det = a11 * a22 - a12 * a21;
        let (ddphi, ddtheta) = if det.abs() > 1e-6 && det.is_finite() {
            ((a22 * f0y - a12 * f0x) / det, (a11 * f0x - a21 * f0y) / det)
        } else {
            (f0y, f0x)
        };
        let sol = lat.at(ddphi, ddtheta);
        let sw_phi = self.sw(1, sol.internals.surfaces[1], dt_s);
        let sw_theta = self.sw(2, sol.internals.surfaces[2], dt_s);
        let u3x = sol.u3x - g.delta_3 * sw_theta;
        let u3y = sol.u3y - g.delta_4 * sw_phi;
        let tau_theta = (u3x - b.b3 * dphi * dpsi) / b.b4; // (1/B4)[...], the printed 0.5 B4 |.| is a typo
        let tau_phi = (u3y - b.b5 * dtheta * dpsi) / b.b6; // eq (70)

        // ---- thrust, eq (30): u_s = m (g + u_z) / (cos phi cos theta), the chains' guarded
        // cosine product reused (the same operations as `thrust_jet`'s value, bit for bit) ----
        let w = self.nominal.weight_n();
        let us = ((pre.uz_applied + self.nominal.gravity_mps2) * self.nominal.mass_kg) / lat.cos_product;
        let floor = self.limits.min_thrust_weights * w;
        let us = if us.abs() >= floor {
            us
        } else if us < 0.0 {
            -floor
        } else {
            floor
        };
        let thrust = us.clamp(self.limits.min_thrust_weights * w, self.limits.max_thrust_weights * w);

        let mut internals = sol.internals;
        internals.surfaces[0] = pre.s_z;
        internals.surfaces[3] = pre.s_psi;
        self.last = internals;
        Command { thrust_n: thrust, tau_phi_n: tau_phi, tau_theta_n: tau_theta, tau_psi_nm: pre.tau_psi }
    }

    /// `Controller::update` of the controllers given (`Some`), each on its own measured state,
    /// at one time and period along one reference: their lateral chains side by side in lanes
    /// (`chains` on `lanes::F64x4` for four on a CPU with AVX, else on `lanes::Lanes<L>`), the
    /// rest each alone. Each controller's command and state afterwards are what its own `update`
    /// gives, bit for bit (test `lanes_of_controllers_are_each_controller_alone`); a lane given
    /// `None` is padding (its chains compute a copy of a given one's, thrown away). `None` back
    /// for those.
    pub fn update_lanes<const L: usize>(
        controllers: [Option<&mut Backstepping>; L],
        dt_s: f64,
        measured: [&VehicleState; L],
        r: &Reference,
    ) -> [Option<Command>; L] {
        Self::update_lanes_with(controllers, dt_s, measured, r, false)
    }

    /// `update_lanes`; `portable`: on the portable lanes whatever the CPU (the tests' oracle of
    /// the AVX path).
    #[inline(always)]
    fn update_lanes_with<const L: usize>(
        mut controllers: [Option<&mut Backstepping>; L],
        dt_s: f64,
        measured: [&VehicleState; L],
        r: &Reference,
        portable: bool,
    ) -> [Option<Command>; L] {
        let mut out = [None; L];
        #[cfg(target_arch = "x86_64")]
        if !portable && L == 4 && std::arch::is_x86_feature_detected!("avx") {
            if let (Ok(c4), Ok(m4), Ok(o4)) = (
                <&mut [Option<&mut Backstepping>; 4]>::try_from(&mut controllers[..]),
                <&[&VehicleState; 4]>::try_from(&measured[..]),
                <&mut [Option<Command>; 4]>::try_from(&mut out[..]),
            ) {
                // SAFETY: the CPU has AVX (checked just above), all `update_lanes_avx` asks of it.
                unsafe { update_lanes_avx(c4, dt_s, m4, r, o4) };
                return out;
            }
        }
        update_lanes_body::<Lanes<L>, L>(&mut controllers, dt_s, &measured, r, &mut out);
        out
    }
}

/// `update_lanes` of four controllers compiled for AVX, the chains on `lanes::F64x4`: each
/// lanes operation one 256-bit instruction, and the controllers' own parts (prelude,
/// conclusion) in AVX's three-operand scalar code, a tenth fewer instructions than the x86-64
/// baseline's (the same IEEE operations, so the same numbers).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn update_lanes_avx(
    controllers: &mut [Option<&mut Backstepping>; 4],
    dt_s: f64,
    measured: &[&VehicleState; 4],
    r: &Reference,
    out: &mut [Option<Command>; 4],
) {
    update_lanes_body::<crate::lanes::F64x4, 4>(controllers, dt_s, measured, r, out)
}

/// The body of `update_lanes` on lane type `V`: each controller's prelude, the chains side by
/// side, each one's conclusion.
#[inline(always)]
fn update_lanes_body<V: Lane<L>, const L: usize>(
    controllers: &mut [Option<&mut Backstepping>; L],
    dt_s: f64,
    measured: &[&VehicleState; L],
    r: &Reference,
    out: &mut [Option<Command>; L],
) {
    let Some(first) = controllers.iter().position(Option::is_some) else { return };
    // Plain loops and out-parameters: closures over arrays of these structs were not inlined
    // and copied them (memcpy was a tenth of a flight's instructions).
    let mut inputs = [ChainInput::default(); L];
    let mut pre = [Prelude::default(); L];
    for l in 0..L {
        if let Some(c) = controllers[l].as_mut() {
            pre[l] = c.prelude(dt_s, measured[l], r, &mut inputs[l]);
        }
    }
    for l in 0..L {
        if controllers[l].is_none() {
            inputs[l] = inputs[first];
        }
    }
    let mut lat = [LateralAffine::default(); L];
    chains_in_lanes::<V, L>(&inputs, r, &mut lat);
    for l in 0..L {
        if let Some(c) = controllers[l].as_mut() {
            out[l] = Some(c.conclude(dt_s, measured[l], &pre[l], &lat[l]));
        }
    }
}

impl Controller for Backstepping {
    fn label(&self) -> &str {
        &self.name
    }

    fn diagnostic_names(&self) -> &'static [&'static str] {
        &DIAGNOSTICS
    }

    fn diagnostics(&self, out: &mut [f64]) {
        out[..4].copy_from_slice(&self.last.surfaces);
    }

    fn update(&mut self, _t: f64, dt_s: f64, s: &VehicleState, r: &Reference) -> Command {
        let mut input = ChainInput::default();
        let pre = self.prelude(dt_s, s, r, &mut input);
        let lat = chains(&input, r);
        self.conclude(dt_s, s, &pre, &lat)
    }

    fn as_backstepping_mut(&mut self) -> Option<&mut Backstepping> {
        Some(self)
    }
}

impl super::ControllerSpec for BacksteppingConfig {
    fn label(&self) -> String {
        BacksteppingConfig::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        BacksteppingConfig::validate(self)
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn super::Controller>, FieldError> {
        Ok(Box::new(BacksteppingConfig::build(self, nominal)?))
    }

    // The paper's backstepping is derived with psi = 0 (spec section 1: its translational
    // equations drop psi; psi_d = 0 in every flight of the paper).
    fn heading_assumption(&self) -> Option<&'static str> {
        Some("the paper's backstepping (bsc, bsc_sat, fbsc) is designed at psi = 0 (its translational equations drop psi): under a yaw reference that leaves 0 its lateral chain tilts the wrong way and it may diverge (the Crazyflie and Agilicious missions with the heading along the velocity do)")
    }
}

#[cfg(test)]
mod tests {
    use super::chains::Lateral;
    use super::*;
    use crate::ode::SolverConfig;
    use crate::plant::{PaperModel, Plant};
    use crate::trajectory::{Trajectory, TrajectoryConfig};

    #[test]
    fn wrap_pi_wraps() {
        assert!(
            (wrap_pi(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12
                || (wrap_pi(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12
        );
        assert!((wrap_pi(0.1) - 0.1).abs() < 1e-15);
        assert!((wrap_pi(-0.1 - std::f64::consts::TAU) + 0.1).abs() < 1e-12);
    }

    /// phi1', phi2', phi1y', phi2y' against central differences along a closed-loop flight at a
    /// 0.1 ms control period. The jets hold the switching terms constant (spec section 2), so the
    /// check flies with Delta = 0, where that is exact.
    #[test]
    fn virtual_input_derivatives_match_finite_differences() {
        let p = VehicleParams::default();
        let traj = TrajectoryConfig::default().build(None, 100.0).unwrap();
        let gains = BscGains { delta_z: 0.0, delta_psi: 0.0, delta_3: 0.0, delta_4: 0.0, ..BscGains::default() };
        let mut c = Backstepping::new("bsc_sat", p, gains, BscLimits::default(), Box::new(Sat { boundary: [1.0; 4] }));
        let start = VehicleState::at_rest([0.9, 0.1, 0.05]);
        let mut plant = PaperModel::new(p, start, SolverConfig::Rk4 { step_s: 1e-4 });
        let dt = 1e-4;
        let mut log: Vec<BscInternals> = Vec::new();
        for k in 0..30_000 {
            let t = k as f64 * dt;
            let cmd = c.update(t, dt, &plant.state(), &traj.reference(t));
            log.push(c.last);
            plant.advance(t, t + dt, &cmd, &()).unwrap();
        }
        let mut worst = [0.0f64; 4];
        let mut scale = [0.0f64; 4];
        for k in (100..log.len() - 1).step_by(97) {
            let (a, b, m) = (&log[k - 1], &log[k + 1], &log[k]);
            let fd = |f: fn(&BscInternals) -> f64| (f(b) - f(a)) / (2.0 * dt);
            let pairs = [
                (fd(|i| i.phi1), m.dphi1),
                (fd(|i| i.phi2), m.dphi2),
                (fd(|i| i.phi1y), m.dphi1y),
                (fd(|i| i.phi2y), m.dphi2y),
            ];
            for (j, (f, an)) in pairs.iter().enumerate() {
                worst[j] = worst[j].max((f - an).abs());
                scale[j] = scale[j].max(an.abs());
            }
        }
        for j in 0..4 {
            // Relative to the signal's size. The residual is the zero-order hold's O(dt): measured 6.1e-4
            // at dt = 1e-4 and 3.1e-4 at dt = 5e-5 (worst of the four), so the jets are exact.
            assert!(worst[j] <= 2e-3 * scale[j].max(1e-3), "derivative {j}: worst {} vs scale {}", worst[j], scale[j]);
        }
    }

    impl Backstepping {
        /// The chains as they were computed before the affine jets: one evaluation per assumed
        /// (phi'', theta'') with plain jets (the oracle of the one-pass `lateral`).
        #[allow(clippy::too_many_arguments)]
        fn lateral_reference(&self, s: &VehicleState, r: &Reference, uz: Jet, ddphi: f64, ddtheta: f64) -> Lateral {
            let g = &self.gains;
            let m = self.nominal.mass_kg;
            let mc = self.limits.min_cos;
            let phi = Jet::new(s.euler_rad[0], s.euler_rate_radps[0], ddphi);
            let theta = Jet::new(s.euler_rad[1], s.euler_rate_radps[1], ddtheta);
            let us = self.thrust_jet(uz, phi, theta);
            let (sth, cth) = (theta.sin(), theta.cos());
            let (sph, cph) = (phi.sin(), phi.cos());

            // ---- x-theta ----
            // Design-model accelerations x'' = -(u_s/m) sin theta, y'' = (u_s/m) cos theta sin phi, as jets.
            let ax = -(us * sth) * (1.0 / m);
            let ay = (us * cth * sph) * (1.0 / m);
            let xd = |k: usize, i: usize| r.pos[k][i];
            let e5 = Jet::new(s.position_m[0] - xd(0, 0), s.velocity_mps[0] - xd(1, 0), ax.v - xd(2, 0));
            let e6 = Jet::new(s.velocity_mps[0] - xd(1, 0), ax.v - xd(2, 0), ax.d1 - xd(3, 0));
            let xdd = Jet::new(xd(2, 0), xd(3, 0), xd(4, 0));
            let (d1, d2) = (1.0 + g.alpha5 * g.k5, g.alpha5 + g.k5);
            // eq (46): virtual input for sin(theta)
            let phi1 = -(Jet::constant(m) / us) * (xdd - d1 * e5 - d2 * e6);
            let q1 = sth - phi1;
            // eq (50)/(53): desired theta', with the beta1/beta2 cross-term factor
            let phi2 = (phi1.derivative() + (g.beta1 / g.beta2) * (us * (1.0 / m)) * (e6 + g.alpha5 * e5) - g.k6 * q1)
                / cth.guard_away_from_zero(mc);
            let z3 = s.euler_rate_radps[1] - phi2.v;
            // eq (54)/(59), without its switching term -Delta_3 sw(z3)
            let u3x = phi2.d1 - g.beta2 * q1.v * cth.v - g.k7 * z3;

            // ---- y-phi ----
            let e9 = Jet::new(s.position_m[1] - xd(0, 1), s.velocity_mps[1] - xd(1, 1), ay.v - xd(2, 1));
            let e10 = Jet::new(s.velocity_mps[1] - xd(1, 1), ay.v - xd(2, 1), ay.d1 - xd(3, 1));
            let ydd = Jet::new(xd(2, 1), xd(3, 1), xd(4, 1));
            let (b1, b2) = (g.k1 * g.alpha1 + 1.0, g.k1 + g.alpha1);
            // eq (66)/(67): virtual input for sin(phi)
            let phi1y = (Jet::constant(m) / (us * cth.guard_away_from_zero(mc))) * (ydd - b1 * e9 - b2 * e10);
            let q1y = sph - phi1y;
            // eq (69)
            let phi2y = (phi1y.derivative()
                - (g.beta3 / g.beta4) * (us * cth * (1.0 / m)) * (e10 + g.alpha1 * e9)
                - g.k2 * q1y)
                / cph.guard_away_from_zero(mc);
            let z3y = s.euler_rate_radps[0] - phi2y.v;
            // eq (73), without its switching term -Delta_4 sw(z3y)
            let u3y = phi2y.d1 - g.beta4 * q1y.v * cph.v - g.k3 * z3y;

            let internals = BscInternals {
                surfaces: [0.0, z3y, z3, 0.0],
                phi1: phi1.v,
                dphi1: phi1.d1,
                phi2: phi2.v,
                dphi2: phi2.d1,
                phi1y: phi1y.v,
                dphi1y: phi1y.d1,
                phi2y: phi2y.v,
                dphi2y: phi2y.d1,
                predicted_angular_accel: [ddphi, ddtheta],
            };
            Lateral { u3x, u3y, internals }
        }
    }

    /// The one-pass affine chains against the plain-jet evaluation at the three points the
    /// controller used to evaluate and at the solution, over random states, references and
    /// altitude commands: equal to rounding (relative 1e-10 of the signal's size).
    #[test]
    fn one_pass_affine_chains_equal_separate_evaluations() {
        use rand::{Rng, SeedableRng};
        let p = VehicleParams::default();
        let c = Backstepping::new("bsc", p, BscGains::default(), BscLimits::default(), Box::new(Sgn));
        let traj = TrajectoryConfig::default().build(None, 100.0).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut u = |a: f64| rng.random_range(-a..a);
        let mut worst = 0.0f64;
        for _ in 0..2000 {
            let s = VehicleState {
                position_m: [u(2.0), u(2.0), 1.0 + u(1.0)],
                velocity_mps: [u(1.0), u(1.0), u(1.0)],
                euler_rad: [u(1.2), u(1.2), u(0.5)],
                euler_rate_radps: [u(3.0), u(3.0), u(1.0)],
            };
            let r = traj.reference(u(50.0).abs());
            let uz = Jet::new(u(5.0), u(20.0), u(100.0));
            let lat = c.lateral(&s, &r, uz, [s.euler_rad[0].sin_cos(), s.euler_rad[1].sin_cos()]);
            for (a, b) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (u(40.0), u(40.0))] {
                let (want, got) = (c.lateral_reference(&s, &r, uz, a, b), lat.at(a, b));
                let pairs = [
                    (want.u3x, got.u3x),
                    (want.u3y, got.u3y),
                    (want.internals.dphi2, got.internals.dphi2),
                    (want.internals.dphi2y, got.internals.dphi2y),
                    (want.internals.phi2, got.internals.phi2),
                    (want.internals.phi2y, got.internals.phi2y),
                    (want.internals.dphi1, got.internals.dphi1),
                    (want.internals.dphi1y, got.internals.dphi1y),
                ];
                for (w, g) in pairs {
                    let rel = (w - g).abs() / (1.0 + w.abs());
                    worst = worst.max(rel);
                    assert!(rel < 1e-10, "{w} vs {g} at ({a}, {b}) in {s:?}");
                }
            }
        }
        println!("worst relative difference {worst:e}");
    }

    /// Four controllers of different gains and switching laws (sgn, sat, fuzzy) updated side by
    /// side (`update_lanes`, on AVX where the CPU has it and on portable lanes) are each
    /// controller updated alone, bit for bit: commands and internals, over random walks of
    /// measured states (the trig followers engage and rebase) with jumps, one lane padding for a
    /// while, and groups of three and five.
    #[test]
    fn lanes_of_controllers_are_each_controller_alone() {
        use rand::{Rng, SeedableRng};
        fn build(l: usize) -> Backstepping {
            let mut gains = BscGains::default();
            gains.k5 += 0.03 * l as f64;
            gains.alpha1 *= 1.0 + 0.1 * l as f64;
            let switching = match l % 3 {
                0 => SwitchingConfig::Sgn,
                1 => SwitchingConfig::Sat { boundary: default_boundary() },
                _ => SwitchingConfig::Fuzzy {
                    boundary: default_boundary(),
                    rate_scale_s: None,
                    rate_fraction: None,
                    system: None,
                    rate_filter_s: 0.0,
                },
            };
            let cfg = BacksteppingConfig { switching, gains, ..BacksteppingConfig::default() };
            let mut v = VehicleParams::default();
            v.mass_kg *= 1.0 + 0.05 * l as f64;
            cfg.build(v).expect("valid")
        }
        fn check<const L: usize>(portable: bool) {
            let traj = TrajectoryConfig::default().build(None, 100.0).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(L as u64);
            let (mut together, mut alone): ([Backstepping; L], [Backstepping; L]) =
                (std::array::from_fn(build), std::array::from_fn(build));
            let mut s: [VehicleState; L] = std::array::from_fn(|l| VehicleState {
                euler_rad: [0.1 * l as f64, -0.05, 0.2],
                ..VehicleState::at_rest([0.1, -0.2 * l as f64, 1.0])
            });
            for k in 0..3000 {
                let t = k as f64 * 1e-3;
                let r = traj.reference(t);
                for st in &mut s {
                    let jump = if k % 700 == 699 { 0.5 } else { 0.002 };
                    for v in st.euler_rad.iter_mut().chain(&mut st.euler_rate_radps).chain(&mut st.velocity_mps) {
                        *v += rng.random_range(-jump..jump);
                    }
                    for v in &mut st.position_m {
                        *v += rng.random_range(-1e-3..1e-3);
                    }
                }
                // Lane 1 is padding for a while (its controller not asked).
                let given: [bool; L] = std::array::from_fn(|l| !(l == 1 && (1000..1500).contains(&k)));
                let mut each = together.iter_mut();
                let lanes: [Option<&mut Backstepping>; L] =
                    std::array::from_fn(|l| each.next().and_then(|c| given[l].then_some(c)));
                let got = Backstepping::update_lanes_with(lanes, 1e-3, s.each_ref(), &r, portable);
                for l in 0..L {
                    let want = given[l].then(|| alone[l].update(t, 1e-3, &s[l], &r));
                    let bits = |c: Option<Command>| c.map(|c| c.as_array().map(f64::to_bits));
                    assert_eq!(bits(got[l]), bits(want), "lane {l} of {L} at step {k}");
                    assert_eq!(format!("{:?}", together[l].last), format!("{:?}", alone[l].last), "lane {l} at {k}");
                }
            }
        }
        for portable in [false, true] {
            check::<4>(portable);
            check::<3>(portable);
            check::<5>(portable);
        }
    }

    #[test]
    fn hover_command_at_the_reference() {
        let p = VehicleParams::default();
        let mut c = Backstepping::new("bsc", p, BscGains::default(), BscLimits::default(), Box::new(Sgn));
        let r = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 1.0], yaw_rad: 0.0 }
            .build(None, 1.0)
            .unwrap()
            .reference(0.0);
        let cmd = c.update(0.0, 1e-3, &VehicleState::at_rest([0.0, 0.0, 1.0]), &r);
        assert!((cmd.thrust_n - p.weight_n()).abs() < 1e-12);
        assert_eq!([cmd.tau_phi_n, cmd.tau_theta_n, cmd.tau_psi_nm], [0.0; 3]);
    }

    #[test]
    fn guards_keep_commands_finite_at_singular_attitudes() {
        let p = VehicleParams::default();
        let mut c = Backstepping::new("bsc", p, BscGains::default(), BscLimits::default(), Box::new(Sgn));
        let r = TrajectoryConfig::default().build(None, 10.0).unwrap().reference(3.0);
        for euler in
            [[std::f64::consts::FRAC_PI_2, 0.0, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0], [3.0, -1.6, 2.0]]
        {
            let s = VehicleState {
                euler_rad: euler,
                euler_rate_radps: [5.0, -4.0, 1.0],
                ..VehicleState::at_rest([0.0; 3])
            };
            let cmd = c.update(3.0, 1e-3, &s, &r);
            assert!(cmd.as_array().iter().all(|v| v.is_finite()), "{euler:?} -> {cmd:?}");
            assert!(cmd.thrust_n <= 4.0 * p.weight_n() + 1e-9 && cmd.thrust_n > 0.0);
        }
    }
}
