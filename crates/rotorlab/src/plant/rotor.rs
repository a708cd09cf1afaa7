//! Rotors and the mixer. Plus configuration (docs/conventions.md): rotor 1 on +x_b (front), 2 on
//! +y_b (left), 3 on -x_b, 4 on -y_b; rotors 1 and 3 spin counter-clockwise seen from above
//! (angular velocity +z_b), 2 and 4 clockwise.

use super::Command;
use crate::error::{FieldError, Within};
use crate::lanes::Real;
use crate::vehicle::RotorAero;
use serde::{Deserialize, Serialize};

/// Spin sign s_i: +1 for angular velocity along +z_b. A rotor's drag torque on the body is
/// -s_i k_m w_i^2 about z_b.
pub const SPIN: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// Motor and propeller parameters of the rigid body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RotorParams {
    /// Aerodynamic coefficients from which k_f and k_m follow (eqs 9-14).
    pub aero: RotorAero,
    /// First-order motor lag time constant, s.
    pub motor_time_constant_s: f64,
    /// Rotor speed limits, rad/s.
    pub min_speed_radps: f64,
    /// Largest rotor speed, rad/s.
    pub max_speed_radps: f64,
    /// Rotor + motor-bell inertia about its axis, kg m^2 (gyroscopic and reaction torques).
    pub rotor_inertia_kgm2: f64,
    /// k_f in T = k_f w^2, N s^2, where a source gives it directly (a system identification):
    /// it then replaces the value derived from `aero`.
    pub thrust_constant_ns2: Option<f64>,
    /// k_m in Q = k_m w^2, N m s^2, likewise.
    pub torque_constant_nms2: Option<f64>,
}

impl Default for RotorParams {
    fn default() -> Self {
        Self {
            aero: RotorAero::default(),
            motor_time_constant_s: 0.02,
            min_speed_radps: 0.0,
            max_speed_radps: 1000.0,
            rotor_inertia_kgm2: 3.0e-5,
            thrust_constant_ns2: None,
            torque_constant_nms2: None,
        }
    }
}

impl RotorParams {
    /// Keys relative to `[plant.rigid_body.rotor]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.aero.validate().within("aero")?;
        let check = |key: &str, value: f64, ok: bool, reason: &str| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(FieldError::new(key, format!("{value} {reason}")))
            }
        };
        check(
            "motor_time_constant_s",
            self.motor_time_constant_s,
            self.motor_time_constant_s > 0.0,
            "must be positive",
        )?;
        check("min_speed_radps", self.min_speed_radps, self.min_speed_radps >= 0.0, "must be >= 0")?;
        check(
            "max_speed_radps",
            self.max_speed_radps,
            self.max_speed_radps > self.min_speed_radps,
            "must exceed min_speed_radps",
        )?;
        check("rotor_inertia_kgm2", self.rotor_inertia_kgm2, self.rotor_inertia_kgm2 >= 0.0, "must be >= 0")?;
        if let Some(k) = self.thrust_constant_ns2 {
            check("thrust_constant_ns2", k, k > 0.0, "must be positive (N s^2; leave it out to derive k_f from aero)")?;
        }
        if let Some(k) = self.torque_constant_nms2 {
            check(
                "torque_constant_nms2",
                k,
                k > 0.0,
                "must be positive (N m s^2; leave it out to derive k_m from aero)",
            )?;
        }
        Ok(())
    }

    /// k_f, N s^2: the given value, else eq (9) from `aero`.
    pub fn thrust_constant(&self) -> f64 {
        self.thrust_constant_ns2.unwrap_or_else(|| self.aero.thrust_constant())
    }

    /// k_m, N m s^2: the given value, else eq (10) from `aero`.
    pub fn torque_constant(&self) -> f64 {
        self.torque_constant_nms2.unwrap_or_else(|| self.aero.torque_constant())
    }
}

/// Where the four rotors sit. The paper's inputs are the same for both: the airframe's moment arm
/// l (`vehicle.arm_m`) scales tau_phi and tau_theta into torques, -l tau_phi about x_b and
/// -l tau_theta about y_b, and the mixer finds the rotor forces that give them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// Rotor 1 on +x_b, 2 on +y_b, 3 on -x_b, 4 on -y_b, each at distance l (the paper's layout).
    #[default]
    Plus,
    /// Rotor 1 at (+a_x, +a_y) (front left), 2 at (-a_x, +a_y), 3 at (-a_x, -a_y), 4 at (+a_x, -a_y);
    /// 1 and 3 counter-clockwise. (a_x, a_y) = `rotor_offsets_m`, by default (l, l): then l is
    /// the centre-to-rotor distance over sqrt 2.
    X,
}

/// Maps the paper's inputs to rotor forces and back, for a plus configuration with arm l:
///
///   u_s = F1 + F2 + F3 + F4,  tau_phi = F4 - F2,  tau_theta = F1 - F3,
///   tau_psi = c (-F1 + F2 - F3 + F4),  c = k_m / k_f.
///
/// With these signs, l tau_phi and l tau_theta are the torques of eqs (7)-(8) in the paper's angle
/// convention (conventions.md derives them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    /// Thrust constant k_f, N s^2: F_i = k_f w_i^2.
    pub kf: f64,
    /// Drag-torque constant k_m, N m s^2: Q_i = k_m w_i^2.
    pub km: f64,
    /// Smallest rotor force, N (k_f w_min^2).
    pub min_force_n: f64,
    /// Largest rotor force, N (k_f w_max^2).
    pub max_force_n: f64,
    /// The layout; for `Frame::X`, `pair_scale` = (l / a_x, l / a_y).
    pub frame: Frame,
    /// (l / a_x, l / a_y) for `Frame::X`, (1, 1) for `Frame::Plus`.
    pub pair_scale: [f64; 2],
}

impl Mixer {
    /// A plus-frame mixer for these rotors.
    pub fn new(p: &RotorParams) -> Self {
        let kf = p.thrust_constant();
        let km = p.torque_constant();
        Self {
            kf,
            km,
            min_force_n: kf * p.min_speed_radps.powi(2),
            max_force_n: kf * p.max_speed_radps.powi(2),
            frame: Frame::Plus,
            pair_scale: [1.0, 1.0],
        }
    }

    /// The mixer of an airframe: its rotors, layout, the rotors' offsets (a_x, a_y) for an X
    /// frame, and the moment arm l of the paper's inputs.
    pub fn for_airframe(p: &RotorParams, frame: Frame, offsets_m: [f64; 2], arm_m: f64) -> Self {
        let pair_scale = match frame {
            Frame::Plus => [1.0, 1.0],
            Frame::X => [arm_m / offsets_m[0], arm_m / offsets_m[1]],
        };
        Self { frame, pair_scale, ..Self::new(p) }
    }

    /// Torques about x_b and y_b of rotor forces `f`, N m, on an airframe of moment arm `arm_m`
    /// and X-frame offsets `offsets_m`: sum of r_i x (0, 0, F_i).
    #[inline]
    pub fn roll_pitch_torques(&self, f: &[f64; 4], arm_m: f64, offsets_m: [f64; 2]) -> (f64, f64) {
        roll_pitch_torques(self.frame, f, arm_m, offsets_m)
    }

    /// c = k_m / k_f, m.
    pub fn torque_ratio_m(&self) -> f64 {
        self.km / self.kf
    }

    /// Exact inverse of `forces_to_command`, without limits.
    pub fn command_to_forces(&self, c: &Command) -> [f64; 4] {
        command_to_forces(&self.lanes(), c.as_array())
    }

    /// The mixer's numbers as a lane of `MixerLanes` (`f64`: this mixer).
    #[inline(always)]
    pub(crate) fn lanes(&self) -> MixerLanes<f64> {
        MixerLanes {
            kf: self.kf,
            torque_ratio_m: self.torque_ratio_m(),
            min_force_n: self.min_force_n,
            max_force_n: self.max_force_n,
            frame: self.frame,
            pair_scale: self.pair_scale,
        }
    }

    /// The paper's inputs (u_s, tau_phi, tau_theta, tau_psi) that rotor forces `f`, N, give;
    /// no limits.
    pub fn forces_to_command(&self, f: &[f64; 4]) -> Command {
        let (tau_phi_n, tau_theta_n) = match self.frame {
            Frame::Plus => (f[3] - f[1], f[0] - f[2]),
            Frame::X => {
                ((f[2] + f[3] - f[0] - f[1]) / self.pair_scale[1], (f[0] + f[3] - f[1] - f[2]) / self.pair_scale[0])
            }
        };
        Command {
            thrust_n: f.iter().sum(),
            tau_phi_n,
            tau_theta_n,
            tau_psi_nm: self.torque_ratio_m() * (-f[0] + f[1] - f[2] + f[3]),
        }
    }

    /// Rotor forces within [min, max] for a command. Priority when the command is infeasible:
    /// yaw yields first (it is clipped to the range the other three leave), then each force is
    /// clipped, so thrust and tilt are kept as far as the rotors allow.
    pub fn allocate(&self, c: &Command) -> [f64; 4] {
        allocate(&self.lanes(), c.as_array())
    }

    /// Rotor speed that gives force f, rad/s.
    pub fn speed_for_force(&self, f: f64) -> f64 {
        speed_for_force(&self.lanes(), f)
    }
}

/// A mixer's numbers on one vehicle (`f64`) or on several in lanes (one frame for all): what
/// `allocate` and `speed_for_force` read.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MixerLanes<T> {
    pub kf: T,
    /// c = k_m / k_f, m.
    pub torque_ratio_m: T,
    pub min_force_n: T,
    pub max_force_n: T,
    pub frame: Frame,
    pub pair_scale: [T; 2],
}

impl<V: Real> MixerLanes<V> {
    /// L mixers side by side (one frame: lane 0's).
    #[inline(always)]
    pub(crate) fn gather<const L: usize>(m: &[MixerLanes<f64>; L]) -> Self
    where
        V: crate::lanes::Lane<L>,
    {
        MixerLanes {
            kf: V::from_fn(|l| m[l].kf),
            torque_ratio_m: V::from_fn(|l| m[l].torque_ratio_m),
            min_force_n: V::from_fn(|l| m[l].min_force_n),
            max_force_n: V::from_fn(|l| m[l].max_force_n),
            frame: m[0].frame,
            pair_scale: [V::from_fn(|l| m[l].pair_scale[0]), V::from_fn(|l| m[l].pair_scale[1])],
        }
    }
}

/// `Mixer::command_to_forces` on one vehicle or lanes; `c` = (u_s, tau_phi, tau_theta, tau_psi).
#[inline(always)]
pub(crate) fn command_to_forces<T: Real>(m: &MixerLanes<T>, c: [T; 4]) -> [T; 4] {
    let [thrust, tau_phi, tau_theta, tau_psi] = c;
    let (two, four) = (T::splat(2.0), T::splat(4.0));
    let y = tau_psi / (four * m.torque_ratio_m);
    let u = thrust / four;
    match m.frame {
        Frame::Plus => [u + tau_theta / two - y, u - tau_phi / two + y, u - tau_theta / two - y, u + tau_phi / two + y],
        Frame::X => {
            // P = F3 + F4 - F1 - F2 = tau_phi l / a_y, Q = F1 + F4 - F2 - F3 = tau_theta l / a_x.
            let p = tau_phi * m.pair_scale[1] / four;
            let q = tau_theta * m.pair_scale[0] / four;
            [u - p + q - y, u - p - q + y, u + p - q - y, u + p + q + y]
        }
    }
}

/// `Mixer::allocate` on one vehicle or lanes (every lane a vehicle's own numbers, bit for bit).
#[inline(always)]
pub(crate) fn allocate<T: Real>(m: &MixerLanes<T>, c: [T; 4]) -> [T; 4] {
    let no_yaw = command_to_forces(m, [c[0], c[1], c[2], T::splat(0.0)]);
    // Yaw adds -y to rotors 1, 3 and +y to rotors 2, 4, with y = tau_psi / (4c).
    let mut lo = T::splat(f64::NEG_INFINITY);
    let mut hi = T::splat(f64::INFINITY);
    for (i, f) in no_yaw.iter().enumerate() {
        let s = T::splat(-SPIN[i]); // +1 for rotors 2 and 4
        let (a, b) = ((m.min_force_n - *f) * s, (m.max_force_n - *f) * s);
        lo = lo.max_of(a.min_of(b));
        hi = hi.min_of(a.max_of(b));
    }
    let y_wanted = c[3] / (T::splat(4.0) * m.torque_ratio_m);
    let y = lo.where_le(hi, y_wanted.clamp_to(lo, hi), T::splat(0.0));
    let mut f = no_yaw;
    for (i, fi) in f.iter_mut().enumerate() {
        *fi = (*fi - T::splat(SPIN[i]) * y).clamp_to(m.min_force_n, m.max_force_n);
    }
    f
}

/// `Mixer::speed_for_force` on one vehicle or lanes: sqrt(max(f, 0) / k_f), rad/s.
#[inline(always)]
pub(crate) fn speed_for_force<T: Real>(m: &MixerLanes<T>, f: T) -> T {
    (f.max_of(T::splat(0.0)) / m.kf).sqrt()
}

/// `Mixer::roll_pitch_torques` of a `frame`, on one vehicle (`f64`) or on several in lanes (the
/// rigid body's derivative runs on both).
#[inline(always)]
pub(crate) fn roll_pitch_torques<T: Real>(frame: Frame, f: &[T; 4], arm_m: T, offsets_m: [T; 2]) -> (T, T) {
    match frame {
        Frame::Plus => (arm_m * (f[1] - f[3]), arm_m * (f[2] - f[0])),
        Frame::X => {
            let [ax, ay] = offsets_m;
            (ay * (f[0] + f[1] - f[2] - f[3]), -ax * (f[0] - f[1] - f[2] + f[3]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn mixer_round_trips(u in 0.0..40.0f64, a in -5.0..5.0f64, b in -5.0..5.0f64, c in -0.3..0.3f64) {
            let m = Mixer::new(&RotorParams::default());
            let cmd = Command { thrust_n: u, tau_phi_n: a, tau_theta_n: b, tau_psi_nm: c };
            let back = m.forces_to_command(&m.command_to_forces(&cmd));
            prop_assert!((back.thrust_n - u).abs() < 1e-12);
            prop_assert!((back.tau_phi_n - a).abs() < 1e-12);
            prop_assert!((back.tau_theta_n - b).abs() < 1e-12);
            prop_assert!((back.tau_psi_nm - c).abs() < 1e-12);
        }

        /// The allocation and the speeds of four mixers (plus or X, different rotors) side by
        /// side in lanes (AVX where the CPU has it, and portable) are each mixer's own, bit for
        /// bit, feasible commands and saturated ones alike.
        #[test]
        fn mixers_in_lanes_are_each_mixer_alone(
            c in prop::array::uniform4(prop::array::uniform4(prop_oneof![-50.0..50.0f64, -0.5..0.5f64, Just(0.0), Just(-0.0)])),
            x in any::<bool>(),
        ) {
            use crate::lanes::{Lane, Lanes};
            let mixers: [Mixer; 4] = std::array::from_fn(|l| {
                let p = RotorParams { max_speed_radps: 900.0 + 100.0 * l as f64, ..RotorParams::default() };
                let frame = if x { Frame::X } else { Frame::Plus };
                Mixer::for_airframe(&p, frame, [0.075 + 0.01 * l as f64, 0.1], 0.09)
            });
            let want: [[u64; 4]; 4] = std::array::from_fn(|l| {
                let cmd = Command { thrust_n: c[l][0], tau_phi_n: c[l][1], tau_theta_n: c[l][2], tau_psi_nm: c[l][3] };
                mixers[l].allocate(&cmd).map(|f| mixers[l].speed_for_force(f).to_bits())
            });
            fn lanes<V: Lane<4>>(mixers: &[Mixer; 4], c: &[[f64; 4]; 4]) -> [[u64; 4]; 4] {
                let v = MixerLanes::<V>::gather(&mixers.map(|m| m.lanes()));
                let cmd = [0, 1, 2, 3].map(|i| V::from_fn(|l| c[l][i]));
                let w = allocate(&v, cmd).map(|f| speed_for_force(&v, f).to_lanes());
                std::array::from_fn(|l| std::array::from_fn(|i| w[i][l].to_bits()))
            }
            prop_assert_eq!(lanes::<Lanes<4>>(&mixers, &c), want);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                prop_assert_eq!(lanes::<crate::lanes::F64x4>(&mixers, &c), want);
            }
        }

        #[test]
        fn x_mixer_round_trips_and_gives_the_commanded_torques(u in 0.0..2.0f64, a in -0.2..0.2f64, b in -0.2..0.2f64, c in -0.01..0.01f64) {
            let (l, off) = (0.09, [0.075, 0.10]);
            let m = Mixer::for_airframe(&RotorParams::default(), Frame::X, off, l);
            let cmd = Command { thrust_n: u, tau_phi_n: a, tau_theta_n: b, tau_psi_nm: c };
            let f = m.command_to_forces(&cmd);
            let back = m.forces_to_command(&f);
            prop_assert!((back.thrust_n - u).abs() < 1e-12 && (back.tau_psi_nm - c).abs() < 1e-12);
            prop_assert!((back.tau_phi_n - a).abs() < 1e-12 && (back.tau_theta_n - b).abs() < 1e-12);
            // The torques of the rotor positions r_i x F_i are those of the paper's inputs.
            let pos = [[off[0], off[1]], [-off[0], off[1]], [-off[0], -off[1]], [off[0], -off[1]]];
            let tx: f64 = (0..4).map(|i| pos[i][1] * f[i]).sum();
            let ty: f64 = (0..4).map(|i| -pos[i][0] * f[i]).sum();
            let (rx, ry) = m.roll_pitch_torques(&f, l, off);
            prop_assert!((tx - rx).abs() < 1e-12 && (ty - ry).abs() < 1e-12);
            prop_assert!((tx + l * a).abs() < 1e-12 && (ty + l * b).abs() < 1e-12);
        }

        #[test]
        fn allocation_respects_limits(u in -10.0..80.0f64, a in -30.0..30.0f64, b in -30.0..30.0f64, c in -3.0..3.0f64) {
            let m = Mixer::new(&RotorParams::default());
            let f = m.allocate(&Command { thrust_n: u, tau_phi_n: a, tau_theta_n: b, tau_psi_nm: c });
            for fi in f {
                prop_assert!(fi >= m.min_force_n && fi <= m.max_force_n);
            }
        }
    }

    #[test]
    fn feasible_commands_allocate_exactly_and_yaw_yields_first() {
        let m = Mixer::new(&RotorParams::default());
        let cmd = Command { thrust_n: 8.0, tau_phi_n: 0.5, tau_theta_n: -0.3, tau_psi_nm: 0.02 };
        let f = m.allocate(&cmd);
        let back = m.forces_to_command(&f);
        assert!((back.tau_psi_nm - 0.02).abs() < 1e-12 && (back.tau_phi_n - 0.5).abs() < 1e-12);
        // A yaw demand far beyond what hover thrust allows keeps thrust and tilt, clips yaw.
        let big = Command { thrust_n: 8.0, tau_phi_n: 0.5, tau_theta_n: -0.3, tau_psi_nm: 2.0 };
        let back = m.forces_to_command(&m.allocate(&big));
        assert!((back.thrust_n - 8.0).abs() < 1e-9);
        assert!((back.tau_phi_n - 0.5).abs() < 1e-9 && (back.tau_theta_n + 0.3).abs() < 1e-9);
        assert!(back.tau_psi_nm > 0.0 && back.tau_psi_nm < 2.0);
    }
}
