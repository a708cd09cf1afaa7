//! The rigid body's parameters: what the controller's nominal model leaves out, and the effects
//! that are off by default (battery, ground effect, rotor drag), with their validation.

use crate::error::{FieldError, Within};
use crate::plant::battery::{BatteryParams, PowerTrain};
use crate::plant::rotor::{Frame, Mixer, RotorParams};
use crate::plant::DEFAULT_DRAG_COEFFS_NSPM;
use crate::vehicle::VehicleParams;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// The true vehicle: what the controller's nominal model leaves out lives here.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RigidBodyParams {
    /// Products of inertia Ixy, Ixz, Iyz, kg m^2 (the tensor is [[Ixx,-Ixy,-Ixz],...]); zero by default.
    pub products_of_inertia: [f64; 3],
    /// Linear drag coefficients along body x, y, z, N s/m: F = -R D R^T v_air.
    pub drag_coeffs_nspm: [f64; 3],
    /// Rotor layout: "plus" (the paper's) or "x".
    pub frame: Frame,
    /// For an X frame, the rotors' offsets (|x_b|, |y_b|) from the centre of mass, m; by default
    /// both equal `vehicle.arm_m` (the moment arm).
    pub rotor_offsets_m: Option<[f64; 2]>,
    /// Motors and propellers, the same for all four rotors.
    pub rotor: RotorParams,
    /// The power train: battery, motors, ESCs (`plant::battery`); absent: the rotors lag toward
    /// the commanded speed whatever the energy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub battery: Option<BatteryParams>,
    /// Ground effect on each rotor's thrust (Cheeseman and Bennett 1955); absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ground_effect: Option<GroundEffect>,
    /// Rotor drag (H force) and blade flapping moments as RotorPy's `Multirotor` with
    /// `aero = True`; absent: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotor_drag: Option<RotorDrag>,
}

/// `[plant.rigid_body.ground_effect]`: thrust in ground effect, per rotor at its own height z
/// above the ground plane z = 0 (world z up), I. C. Cheeseman and W. E. Bennett, "The effect of
/// the ground on a helicopter rotor in forward flight", ARC R&M 3021, 1955:
///
///   T_IGE / T_OGE = 1 / (1 - (R / (4 z))^2),  z clamped to at least `min_height_radii` R
///
/// (the formula's pole is at z = R / 4; at the default clamp z/R = 0.5 the ratio is 4/3, its
/// largest). R is `rotor.aero.radius_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundEffect {
    /// The lowest rotor height the formula is evaluated at, in rotor radii (> 0.25, the pole).
    pub min_height_radii: f64,
}

impl Default for GroundEffect {
    fn default() -> Self {
        Self { min_height_radii: 0.5 }
    }
}

impl GroundEffect {
    /// T_IGE / T_OGE at height `z_m` for rotor radius `radius_m`, with the clamp.
    pub fn thrust_ratio(&self, z_m: f64, radius_m: f64) -> f64 {
        let z = z_m.max(self.min_height_radii * radius_m);
        let k = radius_m / (4.0 * z);
        1.0 / (1.0 - k * k)
    }
}

/// `[plant.rigid_body.rotor_drag]`: RotorPy's rotor aerodynamics (`rotorpy/vehicles/
/// multirotor.py`, `compute_body_wrench` with `aero = True`; S. Folk et al., "RotorPy", 2023).
/// Rotor i at r_i (body, from the centre of mass), spinning at w_i, sees the air at
/// v_i = v_air,body + w x r_i and feels the H force and flapping moment
///
///   H_i = -w_i diag(k_d, k_d, k_z) v_i   at the hub (moment r_i x H_i)
///   M_flap,i = -k_flap w_i (v_i x e3)
///
/// RotorPy's parasitic drag (quadratic) and translational lift k_h are not taken: the rigid
/// body's `drag_coeffs_nspm` is its linear parasitic drag.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RotorDrag {
    /// k_d: in-plane rotor drag, N / (m/s) / (rad/s).
    pub k_d: f64,
    /// k_z: induced-inflow (axial) drag, N / (m/s) / (rad/s).
    pub k_z: f64,
    /// k_flap: flapping moment, N m / (m/s) / (rad/s).
    pub k_flap: f64,
}

impl RotorDrag {
    /// Keys relative to `[plant.rigid_body.rotor_drag]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        crate::error::non_negative("k_d", self.k_d)?;
        crate::error::non_negative("k_z", self.k_z)?;
        crate::error::non_negative("k_flap", self.k_flap)
    }
}

impl Default for RigidBodyParams {
    fn default() -> Self {
        Self {
            products_of_inertia: [0.0; 3],
            drag_coeffs_nspm: DEFAULT_DRAG_COEFFS_NSPM,
            frame: Frame::Plus,
            rotor_offsets_m: None,
            rotor: RotorParams::default(),
            battery: None,
            ground_effect: None,
            rotor_drag: None,
        }
    }
}

impl RigidBodyParams {
    /// Checks the rotors, the drag and the inertia tensor; keys relative to `[plant.rigid_body]`.
    pub fn validate(&self, v: &VehicleParams) -> Result<(), FieldError> {
        self.rotor.validate().within("rotor")?;
        for (i, d) in self.drag_coeffs_nspm.iter().enumerate() {
            if !(d.is_finite() && *d >= 0.0) {
                return Err(FieldError::new(
                    format!("drag_coeffs_nspm[{i}]"),
                    format!("{d} must be a finite number >= 0"),
                ));
            }
        }
        if let Some(o) = self.rotor_offsets_m {
            for (i, a) in o.iter().enumerate() {
                if !(a.is_finite() && *a > 0.0) {
                    return Err(FieldError::new(
                        format!("rotor_offsets_m[{i}]"),
                        format!("{a} must be a positive distance, m"),
                    ));
                }
            }
            if self.frame == Frame::Plus {
                return Err(FieldError::new(
                    "rotor_offsets_m",
                    "is for an X frame: set frame = \"x\", or leave it out (a plus frame's rotors sit at vehicle.arm_m)",
                ));
            }
        }
        if let Some(b) = &self.battery {
            b.validate().within("battery")?;
        }
        if let Some(g) = &self.ground_effect {
            let h = g.min_height_radii;
            if !(h.is_finite() && h > 0.25) {
                return Err(FieldError::new(
                    "ground_effect.min_height_radii",
                    format!("{h} must exceed 0.25 (the formula's pole at z = R/4); 0.5 caps the thrust ratio at 4/3"),
                ));
            }
        }
        if let Some(d) = &self.rotor_drag {
            d.validate().within("rotor_drag")?;
        }
        if let Some(i) = self.products_of_inertia.iter().position(|p| !p.is_finite()) {
            return Err(FieldError::new(format!("products_of_inertia[{i}]"), "must be a finite number"));
        }
        let eig = inertia_tensor(v, &self.products_of_inertia).symmetric_eigenvalues();
        if eig.iter().any(|e| *e <= 0.0) {
            return Err(FieldError::new(
                "products_of_inertia",
                format!(
                    "the inertia tensor must be positive definite (its smallest eigenvalue is {:e} kg m^2): make the products smaller than the principal moments",
                    eig.min()
                ),
            ));
        }
        Ok(())
    }
}

impl RigidBodyParams {
    /// The X frame's rotor offsets (a_x, a_y), m, for moment arm `arm_m`.
    pub fn offsets_m(&self, arm_m: f64) -> [f64; 2] {
        self.rotor_offsets_m.unwrap_or([arm_m, arm_m])
    }

    /// Whether any of the effects that are off by default is on (battery, ground effect, rotor
    /// drag): such a body is advanced alone, not in lanes.
    pub fn has_effects(&self) -> bool {
        self.battery.is_some() || self.ground_effect.is_some() || self.rotor_drag.is_some()
    }

    /// The rotors' positions (x, y) in the body frame, m, 1 to 4.
    pub fn rotor_positions_m(&self, arm_m: f64) -> [[f64; 2]; 4] {
        match self.frame {
            Frame::Plus => [[arm_m, 0.0], [0.0, arm_m], [-arm_m, 0.0], [0.0, -arm_m]],
            Frame::X => {
                let [ax, ay] = self.offsets_m(arm_m);
                [[ax, ay], [-ax, ay], [-ax, -ay], [ax, -ay]]
            }
        }
    }

    /// The largest rotor speed available at the start, rad/s: `rotor.max_speed_radps`, or with a
    /// battery the smaller of it and the speed full duty reaches at the battery's initial state
    /// of charge under the hover load of `vehicle` (four rotors at hover speed).
    pub fn available_max_speed_radps(&self, vehicle: &VehicleParams) -> f64 {
        let wmax = self.rotor.max_speed_radps;
        let Some(b) = self.battery else { return wmax };
        let mixer = self.mixer(vehicle.arm_m);
        let hover = mixer.speed_for_force(vehicle.weight_n() / 4.0).clamp(self.rotor.min_speed_radps, wmax);
        let p = PowerTrain::new(b, mixer.km);
        let (v, _) = p.terminal(&[hover; 4]);
        p.speed_at_voltage(v).min(wmax)
    }

    /// The mixer of this airframe with moment arm `arm_m`.
    pub fn mixer(&self, arm_m: f64) -> Mixer {
        Mixer::for_airframe(&self.rotor, self.frame, self.offsets_m(arm_m), arm_m)
    }
}

pub(super) fn inertia_tensor(v: &VehicleParams, p: &[f64; 3]) -> Matrix3<f64> {
    let [ixy, ixz, iyz] = *p;
    Matrix3::new(v.ixx, -ixy, -ixz, -ixy, v.iyy, -iyz, -ixz, -iyz, v.izz)
}
