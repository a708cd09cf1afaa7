//! Sliding-mode control per channel, in cascade on the paper's design model (spec section 1):
//! position surfaces s = e' + lambda e give the commanded accelerations (x, y, z), which set the
//! thrust and the desired roll and pitch; attitude surfaces s = e' + lambda e on (phi, theta, psi)
//! give the angular accelerations, which the design model's inverse turns into torques.
//!
//! Two laws for the robust term: a first-order law with a boundary layer, -k sat(s / Phi)
//! (Slotine and Li, Applied Nonlinear Control, 1991, ch. 7), and the super-twisting algorithm,
//! -k1 |s|^(1/2) sgn(s) + v, v' = -k2 sgn(s) (Levant 1993; gains after Moreno and Osorio 2012,
//! k1 = 1.5 sqrt(L), k2 = 1.1 L for a disturbance derivative bounded by L): second order, so the
//! command is continuous without a boundary layer, the chattering-free answer FBSC competes with.

use super::geometry::paper_tilt_from_force_sc;
use super::switching::{sat, sgn};
use super::Controller;
use crate::error::{positive, FieldError, Within};
use crate::state::{wrap_pi, Command, VehicleState};
use crate::trajectory::Reference;
use crate::trig::SinCosFollow;
use crate::vehicle::{BCoeffs, VehicleParams};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The robust term of every surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlidingLaw {
    /// -k sat(s / Phi).
    BoundaryLayer,
    /// -k1 |s|^(1/2) sgn(s) + v, v' = -k2 sgn(s).
    SuperTwisting,
}

/// `[controller] kind = "sliding_mode"`. Channels: position (x, y, z), attitude (phi, theta, psi).
///
/// Defaults, chosen for the paper's 0.8 kg vehicle on the rigid body: outer surfaces at lambda 1.5,
/// 1.5, 3 1/s with k / Phi = 5, 5, 10 1/s inside the layer (each axis then has poles at -lambda and
/// -k / Phi: 1.5 and 5 rad/s for x, y), well below the attitude loop (lambda 10 1/s, k / Phi 20
/// 1/s: poles at 10 and 20 rad/s), itself below the 50 rad/s of the motor lag. Super-twisting with
/// L = 2 m/s^3 outside and 5 rad/s^3 inside (k1 = 1.5 sqrt L, k2 = 1.1 L): both above the 1.5 of
/// the paper's disturbance derivative (d/dt 1.5 sin t). Sampled at 1 kHz the law chatters in
/// proportion to its gains: measured on the rigid-body helix, L = 5, 10, 20, 50 inside give
/// 9.0, 10.8, 13.7, 19.2 of roll-torque total variation per second (and 2.8, 2.4, 2.1, 5.7 mm RMS
/// after t_s), so the smallest bound that covers the disturbance is the default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SlidingModeConfig {
    /// Name in tables (default "smc" or "stsmc" after the law).
    pub name: Option<String>,
    /// The robust term of every surface: boundary layer (smc) or super-twisting (stsmc).
    pub law: SlidingLaw,
    /// Surface slopes lambda, 1/s: (x, y, z) and (phi, theta, psi).
    pub lambda_pos: [f64; 3],
    /// Attitude surface slopes lambda (phi, theta, psi), 1/s.
    pub lambda_att: [f64; 3],
    /// Boundary-layer law: switching gains k (m/s^2, rad/s^2) and layer widths Phi (m/s, rad/s).
    pub k_pos: [f64; 3],
    /// Position layer widths Phi (x, y, z), m/s.
    pub boundary_pos: [f64; 3],
    /// Attitude switching gains k (phi, theta, psi), rad/s^2.
    pub k_att: [f64; 3],
    /// Attitude layer widths Phi (phi, theta, psi), rad/s.
    pub boundary_att: [f64; 3],
    /// Super-twisting: bounds L of the disturbance's derivative, m/s^3 and rad/s^3.
    pub st_bound_pos: [f64; 3],
    /// Super-twisting bounds L of the attitude channels (phi, theta, psi), rad/s^3.
    pub st_bound_att: [f64; 3],
    /// Time constant of the filter that differentiates the desired roll and pitch, s.
    pub attitude_rate_filter_s: f64,
    /// Largest desired tilt, rad; thrust range in multiples of the nominal weight.
    pub max_tilt_rad: f64,
    /// Smallest commanded thrust, multiples of m g.
    pub min_thrust_weights: f64,
    /// Largest commanded thrust, multiples of m g.
    pub max_thrust_weights: f64,
    /// The controller's own model of the vehicle; absent means the plant's `[vehicle]` values.
    pub nominal: Option<VehicleParams>,
}

impl Default for SlidingModeConfig {
    fn default() -> Self {
        Self {
            name: None,
            law: SlidingLaw::BoundaryLayer,
            lambda_pos: [1.5, 1.5, 3.0],
            lambda_att: [10.0, 10.0, 10.0],
            k_pos: [1.0, 1.0, 2.0],
            boundary_pos: [0.2, 0.2, 0.2],
            k_att: [20.0, 20.0, 20.0],
            boundary_att: [1.0, 1.0, 1.0],
            st_bound_pos: [2.0, 2.0, 2.0],
            st_bound_att: [5.0, 5.0, 5.0],
            attitude_rate_filter_s: 0.01,
            max_tilt_rad: 45f64.to_radians(),
            min_thrust_weights: 0.05,
            max_thrust_weights: 4.0,
            nominal: None,
        }
    }
}

impl SlidingModeConfig {
    /// The super-twisting variant with its defaults.
    pub fn super_twisting() -> Self {
        Self { law: SlidingLaw::SuperTwisting, ..Self::default() }
    }

    /// The name in tables: `name`, else "smc" or "stsmc" after the law.
    pub fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| {
            match self.law {
                SlidingLaw::BoundaryLayer => "smc",
                SlidingLaw::SuperTwisting => "stsmc",
            }
            .into()
        })
    }

    /// Keys relative to `[controller]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        use super::geometry::thrust_and_tilt;
        use crate::error::positive_each;
        if let Some(n) = &self.nominal {
            n.validate().within("nominal")?;
        }
        positive_each("lambda_pos", &self.lambda_pos)?;
        positive_each("lambda_att", &self.lambda_att)?;
        positive_each("k_pos", &self.k_pos)?;
        positive_each("boundary_pos", &self.boundary_pos)?;
        positive_each("k_att", &self.k_att)?;
        positive_each("boundary_att", &self.boundary_att)?;
        positive_each("st_bound_pos", &self.st_bound_pos)?;
        positive_each("st_bound_att", &self.st_bound_att)?;
        positive("attitude_rate_filter_s", self.attitude_rate_filter_s)?;
        thrust_and_tilt(self.min_thrust_weights, self.max_thrust_weights, self.max_tilt_rad)
    }

    /// The controller, on the nominal vehicle parameters it is given.
    pub fn build(&self, nominal: VehicleParams) -> SlidingMode {
        SlidingMode {
            cfg: self.clone(),
            label: self.label(),
            b: nominal.b_coeffs(),
            nominal,
            v: [0.0; 6],
            s: [0.0; 6],
            tilt_d: None,
            tilt_rate_d: [0.0; 2],
            tan_max_tilt: self.max_tilt_rad.tan(),
            trig: [SinCosFollow::default(); 3],
        }
    }
}

/// The cascade with its super-twisting integrals and the desired-tilt differentiator.
pub struct SlidingMode {
    cfg: SlidingModeConfig,
    label: String,
    nominal: VehicleParams,
    b: BCoeffs,
    /// Super-twisting integral terms per channel (x, y, z, phi, theta, psi).
    v: [f64; 6],
    /// Surfaces of the last update.
    s: [f64; 6],
    /// Desired (phi, theta) of the last update and their filtered rates.
    tilt_d: Option<[f64; 2]>,
    tilt_rate_d: [f64; 2],
    /// tan(max_tilt_rad).
    tan_max_tilt: f64,
    /// sin and cos of the measured phi, theta and psi, near the last update's (`trig::SinCosFollow`).
    trig: [SinCosFollow; 3],
}

const DIAGNOSTICS: [&str; 6] = ["s_x", "s_y", "s_z", "s_phi", "s_theta", "s_psi"];

/// The robust term for surface `s` with gains `k`, `phi`, `l`; `v` is the channel's
/// super-twisting integral.
#[allow(clippy::too_many_arguments)]
fn robust(law: SlidingLaw, v: &mut f64, s: f64, k: f64, phi: f64, l: f64, dt: f64) -> f64 {
    match law {
        SlidingLaw::BoundaryLayer => -k * sat(s, phi),
        SlidingLaw::SuperTwisting => {
            let (k1, k2) = (1.5 * l.sqrt(), 1.1 * l);
            let sign = sgn(s);
            let u = -k1 * s.abs().sqrt() * sign + *v;
            *v -= k2 * sign * dt;
            u
        }
    }
}

impl Controller for SlidingMode {
    fn label(&self) -> &str {
        &self.label
    }

    fn diagnostic_names(&self) -> &'static [&'static str] {
        &DIAGNOSTICS
    }

    fn diagnostics(&self, out: &mut [f64]) {
        out[..6].copy_from_slice(&self.s);
    }

    fn update(&mut self, _t: f64, dt: f64, st: &VehicleState, r: &Reference) -> Command {
        let c = &self.cfg;
        let p = self.nominal;
        // ---- position surfaces -> commanded accelerations ----
        let acc: [f64; 3] = std::array::from_fn(|i| {
            let e = st.position_m[i] - r.pos[0][i];
            let de = st.velocity_mps[i] - r.pos[1][i];
            let s = de + c.lambda_pos[i] * e;
            self.s[i] = s;
            let rob = robust(c.law, &mut self.v[i], s, c.k_pos[i], c.boundary_pos[i], c.st_bound_pos[i], dt);
            r.pos[2][i] - c.lambda_pos[i] * de + rob
        });
        // ---- thrust and desired tilt: (u_s / m) R e3 = acc + g e3, limited in tilt ----
        let psi = st.euler_rad[2];
        let f = super::geometry::limit_tilt_tan(
            Vector3::new(acc[0], acc[1], acc[2] + p.gravity_mps2) * p.mass_kg,
            self.tan_max_tilt,
        );
        let (phi_d, theta_d) = paper_tilt_from_force_sc(f, self.trig[2].at(psi));
        let (phi, theta) = (st.euler_rad[0], st.euler_rad[1]);
        // eq. (30) form: the vertical component needs u_s cos(phi) cos(theta) = m (g + a_z).
        let w = p.weight_n();
        let cc = (self.trig[0].at(phi).1 * self.trig[1].at(theta).1).max(0.17);
        let thrust = (f.z / cc).clamp(c.min_thrust_weights * w, c.max_thrust_weights * w);
        // ---- desired tilt rates: filtered backward difference ----
        let rate_d = match self.tilt_d {
            Some(prev) if dt > 0.0 => {
                let a = dt / (c.attitude_rate_filter_s + dt);
                let raw = [(phi_d - prev[0]) / dt, (theta_d - prev[1]) / dt];
                [
                    self.tilt_rate_d[0] + a * (raw[0] - self.tilt_rate_d[0]),
                    self.tilt_rate_d[1] + a * (raw[1] - self.tilt_rate_d[1]),
                ]
            }
            _ => [0.0; 2],
        };
        self.tilt_d = Some([phi_d, theta_d]);
        self.tilt_rate_d = rate_d;
        // ---- attitude surfaces -> angular accelerations -> torques (design model inverse) ----
        let [dphi, dtheta, dpsi] = st.euler_rate_radps;
        let e = [phi - phi_d, theta - theta_d, wrap_pi(psi - r.yaw[0])];
        let de = [dphi - rate_d[0], dtheta - rate_d[1], dpsi - r.yaw[1]];
        let ff = [0.0, 0.0, r.yaw[2]];
        let mut dd = [0.0; 3];
        for i in 0..3 {
            let s = de[i] + c.lambda_att[i] * e[i];
            self.s[3 + i] = s;
            let rob = robust(c.law, &mut self.v[3 + i], s, c.k_att[i], c.boundary_att[i], c.st_bound_att[i], dt);
            dd[i] = ff[i] - c.lambda_att[i] * de[i] + rob;
        }
        let b = self.b;
        Command {
            thrust_n: thrust,
            tau_phi_n: (dd[0] - b.b5 * dtheta * dpsi) / b.b6, // eq. (61) inverted
            tau_theta_n: (dd[1] - b.b3 * dphi * dpsi) / b.b4, // eq. (38) inverted
            tau_psi_nm: (dd[2] - b.b1 * dphi * dtheta) / b.b2, // eq. (31) inverted
        }
    }
}

impl super::ControllerSpec for SlidingModeConfig {
    fn label(&self) -> String {
        SlidingModeConfig::label(self)
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        SlidingModeConfig::validate(self)
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn super::Controller>, FieldError> {
        Ok(Box::new(SlidingModeConfig::build(self, nominal)))
    }
}
