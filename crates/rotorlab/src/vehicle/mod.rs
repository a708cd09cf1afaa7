//! Vehicle parameters: the paper's design values (section 5) and the rotor aerodynamics of
//! eqs (9)-(14), from which the rigid body's thrust and drag coefficients are derived.

pub mod preset;

pub use preset::Preset;

use crate::error::{positive, FieldError};
use serde::{Deserialize, Serialize};

/// Rigid-body parameters of the quadrotor, as the controller and the paper model see them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// The preset this vehicle started from (`vehicle.preset`), if any: its values fill every
    /// key of `[vehicle]` and `[plant.rigid_body]` the scenario leaves out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Moment arm l of the paper's inputs, m: torque -l tau_phi about x_b. For a plus frame the
    /// centre-to-rotor distance; for an X frame that distance over sqrt 2 by default.
    pub arm_m: f64,
    /// Gravitational acceleration, m/s^2.
    pub gravity_mps2: f64,
    /// Principal moments of inertia about the body x, y, z axes, kg m^2.
    pub ixx: f64,
    /// Principal moment of inertia about body y, kg m^2.
    pub iyy: f64,
    /// Principal moment of inertia about body z, kg m^2.
    pub izz: f64,
    /// Accept principal inertias that violate the triangle inequality. The paper's own values do
    /// (Iz = 0.037255 > Ix + Iy = 0.03312): no rigid body has them. Off unless set explicitly;
    /// `VehicleParams::default()` (the paper's vehicle) sets it, so that the paper can be flown as
    /// printed.
    #[serde(default)]
    pub allow_nonphysical_inertia: bool,
}

impl Default for VehicleParams {
    /// The paper's values (section 5): m 0.8 kg, l 0.35 m, g 9.8, Ix = Iy = 0.01656, Iz = 0.037255.
    fn default() -> Self {
        Self {
            preset: None,
            mass_kg: 0.8,
            arm_m: 0.35,
            gravity_mps2: 9.8,
            ixx: 0.01656,
            iyy: 0.01656,
            izz: 0.037255,
            allow_nonphysical_inertia: true,
        }
    }
}

impl VehicleParams {
    /// Checks finiteness, positivity and the triangle inequality of the principal inertias
    /// (no physical body has I_a > I_b + I_c).
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("mass_kg", self.mass_kg)?;
        positive("arm_m", self.arm_m)?;
        positive("gravity_mps2", self.gravity_mps2)?;
        positive("ixx", self.ixx)?;
        positive("iyy", self.iyy)?;
        positive("izz", self.izz)?;
        if self.allow_nonphysical_inertia {
            return Ok(());
        }
        let (a, b, c) = (self.ixx, self.iyy, self.izz);
        let tol = 1e-12 * (a + b + c);
        for (field, v, s) in [("ixx", a, b + c), ("iyy", b, a + c), ("izz", c, a + b)] {
            if v > s + tol {
                return Err(FieldError::new(
                    field,
                    format!("{v} violates the triangle inequality of inertias (no rigid body has a principal moment above the sum of the other two); fix the value, or set allow_nonphysical_inertia = true to fly it anyway"),
                ));
            }
        }
        Ok(())
    }

    /// Validated construction.
    pub fn new(mass_kg: f64, arm_m: f64, gravity_mps2: f64, ixx: f64, iyy: f64, izz: f64) -> Result<Self, FieldError> {
        let p = Self { preset: None, mass_kg, arm_m, gravity_mps2, ixx, iyy, izz, allow_nonphysical_inertia: false };
        p.validate()?;
        Ok(p)
    }

    /// Weight m g, N: the hover thrust.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * self.gravity_mps2
    }

    /// The paper's named coefficients B1..B6 (spec section 1), with the corrected signs.
    pub fn b_coeffs(&self) -> BCoeffs {
        BCoeffs {
            b1: (self.ixx - self.iyy) / self.izz,
            b2: 1.0 / self.izz,
            b3: (self.izz - self.ixx) / self.iyy,
            b4: self.arm_m / self.iyy,
            b5: (self.iyy - self.izz) / self.ixx,
            b6: self.arm_m / self.ixx,
        }
    }
}

/// B1 = (Ix-Iy)/Iz, B2 = 1/Iz, B3 = (Iz-Ix)/Iy, B4 = l/Iy, B5 = (Iy-Iz)/Ix, B6 = l/Ix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BCoeffs {
    /// B1 = (Ix - Iy) / Iz, dimensionless.
    pub b1: f64,
    /// B2 = 1 / Iz, 1/(kg m^2).
    pub b2: f64,
    /// B3 = (Iz - Ix) / Iy, dimensionless.
    pub b3: f64,
    /// B4 = l / Iy, 1/(kg m).
    pub b4: f64,
    /// B5 = (Iy - Iz) / Ix, dimensionless.
    pub b5: f64,
    /// B6 = l / Ix, 1/(kg m).
    pub b6: f64,
}

/// Rotor aerodynamics, eqs (9)-(14). The paper gives only the profile drag coefficient; radius,
/// solidity, air density, thrust coefficient and induced-power factor are our documented choices
/// for a 0.8 kg quadrotor with 10-inch propellers (see docs/conventions.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorAero {
    /// Rotor radius R, m (10-inch propeller).
    pub radius_m: f64,
    /// Blade solidity sigma = blade area / disc area.
    pub solidity: f64,
    /// Air density rho, kg/m^3 (ISA sea level).
    pub air_density_kgpm3: f64,
    /// Thrust coefficient C_T = T / (rho A (Omega R)^2), eq (9).
    pub thrust_coeff: f64,
    /// Induced power factor kappa of eq (14).
    pub induced_power_factor: f64,
    /// Profile drag coefficient C_d0 (the paper's 0.0175).
    pub profile_drag_coeff: f64,
}

impl Default for RotorAero {
    fn default() -> Self {
        Self {
            radius_m: 0.127,
            solidity: 0.1,
            air_density_kgpm3: 1.225,
            thrust_coeff: 0.011,
            induced_power_factor: 1.15,
            profile_drag_coeff: 0.0175,
        }
    }
}

impl RotorAero {
    /// Range checks: every value > 0; keys relative to the table.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("radius_m", self.radius_m)?;
        positive("solidity", self.solidity)?;
        positive("air_density_kgpm3", self.air_density_kgpm3)?;
        positive("thrust_coeff", self.thrust_coeff)?;
        positive("induced_power_factor", self.induced_power_factor)?;
        positive("profile_drag_coeff", self.profile_drag_coeff)?;
        Ok(())
    }

    /// Disc area A = pi R^2, m^2.
    pub fn disc_area_m2(&self) -> f64 {
        std::f64::consts::PI * self.radius_m * self.radius_m
    }

    /// Power coefficient by momentum theory, eq (14): C_P = kappa C_T sqrt(C_T/2) + sigma C_d0 / 8.
    /// Since P = Q Omega, the torque coefficient C_Q equals C_P (eqs 10-12).
    pub fn power_coeff(&self) -> f64 {
        let ct = self.thrust_coeff;
        self.induced_power_factor * ct * (ct / 2.0).sqrt() + self.solidity * self.profile_drag_coeff / 8.0
    }

    /// Thrust constant k_f in T = k_f w^2, N s^2: k_f = C_T rho A R^2 (eq 9).
    pub fn thrust_constant(&self) -> f64 {
        self.thrust_coeff * self.air_density_kgpm3 * self.disc_area_m2() * self.radius_m.powi(2)
    }

    /// Drag-torque constant k_m in Q = k_m w^2, N m s^2: k_m = C_Q rho A R^3 (eq 10).
    pub fn torque_constant(&self) -> f64 {
        self.power_coeff() * self.air_density_kgpm3 * self.disc_area_m2() * self.radius_m.powi(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_defaults_validate() {
        VehicleParams::default().validate().unwrap();
        // ... only because the paper's inertias are flagged: they are not those of a rigid body.
        let strict = VehicleParams { allow_nonphysical_inertia: false, ..VehicleParams::default() };
        assert_eq!(strict.validate().unwrap_err().key, "izz");
        RotorAero::default().validate().unwrap();
    }

    #[test]
    fn bad_values_name_the_field() {
        let e = VehicleParams::new(-1.0, 0.35, 9.8, 0.01, 0.01, 0.02).unwrap_err();
        assert_eq!(e.key, "mass_kg");
        let e = VehicleParams::new(1.0, 0.35, 9.8, 0.01, 0.01, f64::NAN).unwrap_err();
        assert_eq!(e.key, "izz");
        let e = VehicleParams::new(1.0, 0.35, 9.8, 0.01, 0.01, 0.03).unwrap_err();
        assert_eq!(e.key, "izz");
        assert!(e.message.contains("triangle"));
    }

    #[test]
    fn rotor_constants_are_plausible() {
        let a = RotorAero::default();
        let kf = a.thrust_constant();
        let km = a.torque_constant();
        // Hover of the 0.8 kg paper vehicle near 4000 rpm; torque-to-thrust ratio about 1.3 cm.
        let w_hover = (VehicleParams::default().weight_n() / 4.0 / kf).sqrt();
        assert!((380.0..470.0).contains(&w_hover), "{w_hover}");
        assert!((0.008..0.02).contains(&(km / kf)), "{}", km / kf);
    }
}
