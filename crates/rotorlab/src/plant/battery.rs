//! The rigid body's power train, off unless `[plant.rigid_body.battery]` is present: an
//! equivalent-circuit battery feeding four DC motors through ESCs.
//!
//! Battery (Thevenin model with one RC pair; M. Chen and G. A. Rincon-Mora, "Accurate electrical
//! battery model capable of predicting runtime and I-V performance", IEEE Trans. Energy
//! Conversion 21(2), 2006, fig. 2 without the runtime capacitor's self-discharge):
//!
//!   V = OCV(soc) - V1 - I R0,   V1' = I / C1 - V1 / (R1 C1),   soc' = -I / (3600 Q)
//!
//! with the pack's OCV = cells x the per-cell curve, interpolated linearly between the table's
//! points (the curve's shape: O. Tremblay and L.-A. Dessaint, "Experimental validation of a
//! battery dynamic model for EV applications", World Electric Vehicle Journal 3, 2009: a steep
//! exponential zone near full, a flat nominal zone, a knee near empty; a table of points holds
//! any such curve), R0 and R1 per cell times the cells in series, C1 per cell over them (the
//! same time constant R1 C1). The current is held over one control interval and the two states
//! are advanced exactly for it (soc linearly, V1 by its exponential): the battery's time
//! constants (R1 C1 of seconds to a minute, the charge of minutes) are three or more orders
//! above a control period, so the hold costs nothing measurable, and a constant load follows the
//! circuit's closed form to rounding (test `constant_current_follows_the_closed_form`). That is
//! why the two states are not in the rigid body's ODE state (which would change its length and
//! the lanes' layout for every flight): they are integrated per step, consistently, at the
//! interval's start current.
//!
//! State of charge is clamped to [0, 1]: an empty pack stays at soc 0 and keeps its table value
//! OCV(0) (the model says nothing past empty; the reading reports soc = 0). Nothing divides by
//! the state of charge, so no NaN arises there.
//!
//! Motors (the standard DC-motor model): back-EMF constant Ke = 1 / Kv (V s/rad) equal to the
//! torque constant Kt (N m/A); at speed w the propeller's torque k_m w^2 draws I_m = k_m w^2 / Kt
//! and needs V_m = Ke w + R_m I_m. The ESC applies duty d of the terminal voltage V, so the speed
//! a duty reaches solves Ke w + (R_m k_m / Kt) w^2 = d V, and the largest speed is that at d = 1:
//! it falls with the pack's charge and with its load. The battery current is the motors' power
//! over the ESC efficiency, I V = sum V_m,i I_m,i / eta (the PWM form of "the sum of the motors'
//! currents": each motor draws d_i I_m,i from the pack), a constant-power load on the circuit:
//! R0 I^2 - (OCV - V1) I + P / eta = 0, whose smaller root is taken; where the load asks more
//! power than the pack can give (negative discriminant) the pack delivers its maximum,
//! I = (OCV - V1) / (2 R0), at half the voltage. The motor's electrical time constant L / R_m
//! (about 0.1 ms for hobby and coreless motors) is below a 1 ms control period and two orders
//! below the mechanical lag (20 to 72 ms here), so it is left out: the current follows the speed.
//!
//! ESC: the commanded rotor speed becomes a duty d = V_m(w_cmd) / V_ref, V_ref the full pack's
//! open-circuit voltage (an uncompensated ESC: the same command spins slower as the pack drains),
//! or the present terminal voltage with `voltage_compensation` (as PX4's thrust battery
//! compensation and the Crazyflie firmware's `battery_compensation` do); d in [0, 1], quantised to
//! 2^bits - 1 steps (PX4's DShot: 11 bits, 2000 throttle steps; the Crazyflie's motor timers:
//! 8 bits, crazyflie-firmware `motors.h` MOTORS_PWM_BITS) and held between ESC updates (PX4's PWM
//! ESCs: 400 Hz). The rotor's speed then lags toward the speed d V reaches, as without a battery.

use crate::error::{non_negative, positive, FieldError};
use serde::{Deserialize, Serialize};

/// Most points an OCV table may have.
pub const MAX_OCV_POINTS: usize = 32;

/// The open-circuit voltage of one cell against state of charge: points (soc, volts), soc
/// increasing from 0 to 1, interpolated linearly; written `[[soc, volts], ...]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<[f64; 2]>", into = "Vec<[f64; 2]>")]
pub struct OcvTable {
    len: usize,
    points: [[f64; 2]; MAX_OCV_POINTS],
}

impl TryFrom<Vec<[f64; 2]>> for OcvTable {
    type Error = String;
    fn try_from(v: Vec<[f64; 2]>) -> Result<Self, String> {
        if v.len() > MAX_OCV_POINTS {
            return Err(format!("{} points: at most {MAX_OCV_POINTS}", v.len()));
        }
        let mut points = [[0.0; 2]; MAX_OCV_POINTS];
        points[..v.len()].copy_from_slice(&v);
        Ok(Self { len: v.len(), points })
    }
}

impl From<OcvTable> for Vec<[f64; 2]> {
    fn from(t: OcvTable) -> Self {
        t.points().to_vec()
    }
}

impl OcvTable {
    /// The table of `points` (at most `MAX_OCV_POINTS`; more are dropped).
    pub fn new(points: &[[f64; 2]]) -> Self {
        let n = points.len().min(MAX_OCV_POINTS);
        let mut p = [[0.0; 2]; MAX_OCV_POINTS];
        p[..n].copy_from_slice(&points[..n]);
        Self { len: n, points: p }
    }

    /// The points (soc, volts).
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points[..self.len]
    }

    /// Volts per cell at `soc`, clamped to [0, 1], linearly between the points.
    pub fn volts(&self, soc: f64) -> f64 {
        let p = self.points();
        let s = soc.clamp(0.0, 1.0);
        let Some(first) = p.first() else { return 0.0 };
        if s <= first[0] {
            return first[1];
        }
        for w in p.windows(2) {
            let ([s0, v0], [s1, v1]) = (w[0], w[1]);
            if s <= s1 {
                return v0 + (v1 - v0) * (s - s0) / (s1 - s0);
            }
        }
        p[p.len() - 1][1]
    }

    /// Keys relative to the table's own (`ocv_v`): two or more points, soc from 0 to 1 strictly
    /// increasing, volts positive and non-decreasing.
    pub fn validate(&self) -> Result<(), FieldError> {
        let p = self.points();
        if p.len() < 2 {
            return Err(FieldError::new("", "needs at least two points [soc, volts], from soc 0 to soc 1"));
        }
        for (i, [s, v]) in p.iter().copied().enumerate() {
            if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
                return Err(FieldError::new(format!("[{i}]"), format!("soc {s} must be within [0, 1]")));
            }
            positive(&format!("[{i}]"), v)?;
            if i > 0 && s <= p[i - 1][0] {
                return Err(FieldError::new(format!("[{i}]"), format!("soc {s} must exceed the previous point's")));
            }
            if i > 0 && v < p[i - 1][1] {
                return Err(FieldError::new(
                    format!("[{i}]"),
                    format!("{v} V is below the previous point's: an open-circuit voltage rises with the charge"),
                ));
            }
        }
        if p[0][0] != 0.0 || p[p.len() - 1][0] != 1.0 {
            return Err(FieldError::new("", "must start at soc 0 and end at soc 1"));
        }
        Ok(())
    }
}

/// The Crazyflie firmware's discharge table of its 1S LiPo (`bat671723HS25C`,
/// crazyflie-firmware `src/hal/src/pm_stm32f4.c`: 3.00 V at 0 % to 4.10 V at 90 % in 10 %
/// steps), with 4.20 V at 100 % (a LiPo cell's full charge) added here.
pub const CRAZYFLIE_OCV_V: [[f64; 2]; 11] = [
    [0.0, 3.00],
    [0.1, 3.78],
    [0.2, 3.83],
    [0.3, 3.87],
    [0.4, 3.89],
    [0.5, 3.92],
    [0.6, 3.96],
    [0.7, 4.00],
    [0.8, 4.04],
    [0.9, 4.10],
    [1.0, 4.20],
];

/// Named battery packs with published data (`battery.pack`): each fills the keys of
/// `[plant.rigid_body.battery]` a scenario leaves out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BatteryPack {
    /// The Crazyflie 2.x's 250 mAh 1S LiPo with its 7 x 16 mm coreless motors.
    #[serde(rename = "crazyflie_250mah_1s")]
    Crazyflie250mah1s,
    /// The Agilicious quadrotor's Tattu R-Line 4S 1800 mAh LiPo with its 2306 motors.
    #[serde(rename = "agilicious_1800mah_4s")]
    Agilicious1800mah4s,
}

impl BatteryPack {
    /// The name as written in `battery.pack`.
    pub fn name(self) -> &'static str {
        match self {
            BatteryPack::Crazyflie250mah1s => "crazyflie_250mah_1s",
            BatteryPack::Agilicious1800mah4s => "agilicious_1800mah_4s",
        }
    }

    /// The pack as a fragment of `[plant.rigid_body.battery]`.
    pub fn toml(self) -> &'static str {
        match self {
            BatteryPack::Crazyflie250mah1s => include_str!("../../presets/battery_crazyflie_250mah_1s.toml"),
            BatteryPack::Agilicious1800mah4s => include_str!("../../presets/battery_agilicious_1800mah_4s.toml"),
        }
    }
}

/// `[plant.rigid_body.battery]`: the pack, its motors and ESCs. Present means on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    /// A named pack whose values fill the keys left out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pack: Option<BatteryPack>,
    /// Cells in series.
    pub cells: u32,
    /// Capacity, A h (required unless a pack gives it).
    pub capacity_ah: f64,
    /// State of charge at the start, in [0, 1].
    pub initial_soc: f64,
    /// Open-circuit voltage per cell against state of charge.
    pub ocv_v: OcvTable,
    /// Series resistance per cell, ohm.
    pub r0_ohm: f64,
    /// The RC pair's resistance per cell, ohm (0: no RC pair).
    pub r1_ohm: f64,
    /// The RC pair's capacitance per cell, F.
    pub c1_f: f64,
    /// Motor speed constant Kv, rpm per volt (required unless a pack gives it).
    pub kv_rpm_per_v: f64,
    /// Motor winding resistance, ohm.
    pub motor_resistance_ohm: f64,
    /// ESC efficiency, (0, 1].
    pub esc_efficiency: f64,
    /// ESC command resolution, bits (0: none).
    pub esc_bits: u32,
    /// Time between ESC updates, s (0: every control sample).
    pub esc_update_period_s: f64,
    /// The duty referred to the present terminal voltage instead of the full pack's.
    pub voltage_compensation: bool,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            pack: None,
            cells: 1,
            capacity_ah: 0.0,
            initial_soc: 1.0,
            ocv_v: OcvTable::new(&CRAZYFLIE_OCV_V),
            r0_ohm: 0.0,
            r1_ohm: 0.0,
            c1_f: 0.0,
            kv_rpm_per_v: 0.0,
            motor_resistance_ohm: 0.0,
            esc_efficiency: 1.0,
            esc_bits: 0,
            esc_update_period_s: 0.0,
            voltage_compensation: false,
        }
    }
}

impl BatteryParams {
    /// Keys relative to `[plant.rigid_body.battery]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        if !(1..=24).contains(&self.cells) {
            return Err(FieldError::new("cells", format!("{} must be 1 to 24 cells in series", self.cells)));
        }
        if !(self.capacity_ah.is_finite() && self.capacity_ah > 0.0) {
            return Err(FieldError::new(
                "capacity_ah",
                format!(
                    "{} must be a positive capacity in A h: set it, or name a pack (pack = \"crazyflie_250mah_1s\")",
                    self.capacity_ah
                ),
            ));
        }
        if !(self.initial_soc.is_finite() && (0.0..=1.0).contains(&self.initial_soc)) {
            return Err(FieldError::new("initial_soc", format!("{} must be within [0, 1]", self.initial_soc)));
        }
        self.ocv_v.validate().map_err(|e| e.within("ocv_v"))?;
        non_negative("r0_ohm", self.r0_ohm)?;
        non_negative("r1_ohm", self.r1_ohm)?;
        non_negative("c1_f", self.c1_f)?;
        if self.r1_ohm > 0.0 && self.c1_f <= 0.0 {
            return Err(FieldError::new(
                "c1_f",
                "must be positive when r1_ohm is (the RC pair's time constant R1 C1), or set r1_ohm = 0 for no RC pair",
            ));
        }
        if !(self.kv_rpm_per_v.is_finite() && self.kv_rpm_per_v > 0.0) {
            return Err(FieldError::new(
                "kv_rpm_per_v",
                format!(
                    "{} must be the motors' positive speed constant in rpm/V: set it, or name a pack",
                    self.kv_rpm_per_v
                ),
            ));
        }
        non_negative("motor_resistance_ohm", self.motor_resistance_ohm)?;
        if !(self.esc_efficiency.is_finite() && self.esc_efficiency > 0.0 && self.esc_efficiency <= 1.0) {
            return Err(FieldError::new("esc_efficiency", format!("{} must be within (0, 1]", self.esc_efficiency)));
        }
        if self.esc_bits > 24 {
            return Err(FieldError::new(
                "esc_bits",
                format!("{} bits: at most 24 (0 for no quantisation)", self.esc_bits),
            ));
        }
        non_negative("esc_update_period_s", self.esc_update_period_s)?;
        Ok(())
    }

    /// Ke = Kt = 1 / Kv, V s/rad = N m/A.
    pub fn back_emf_constant(&self) -> f64 {
        60.0 / (std::f64::consts::TAU * self.kv_rpm_per_v)
    }

    /// The pack's open-circuit voltage at `soc`, V.
    pub fn pack_ocv_v(&self, soc: f64) -> f64 {
        f64::from(self.cells) * self.ocv_v.volts(soc)
    }

    fn r0_pack(&self) -> f64 {
        f64::from(self.cells) * self.r0_ohm
    }

    fn r1_pack(&self) -> f64 {
        f64::from(self.cells) * self.r1_ohm
    }

    /// R1 C1, s (per cell and of the pack alike); 0 without an RC pair.
    fn rc_time_constant_s(&self) -> f64 {
        self.r1_ohm * self.c1_f
    }
}

/// What the battery reports now.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BatteryReading {
    /// Terminal voltage, V.
    pub voltage_v: f64,
    /// Current drawn from the pack, A.
    pub current_a: f64,
    /// State of charge, [0, 1].
    pub soc: f64,
    /// The largest rotor speed the motors reach now at full duty under the present load, rad/s
    /// (before the rotors' own `max_speed_radps`).
    pub max_rotor_speed_radps: f64,
}

/// The battery's two states and the ESCs' held duties, with the motors' constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerTrain {
    params: BatteryParams,
    /// k_m of the propellers, N m s^2.
    km: f64,
    /// State of charge.
    soc: f64,
    /// The RC pair's voltage, V.
    v1: f64,
    /// The ESCs' held duties.
    duty: [f64; 4],
    /// When the ESCs next take a command, s.
    next_esc_s: f64,
}

impl PowerTrain {
    /// A full-as-configured pack (`initial_soc`) driving propellers of torque constant `km`.
    pub fn new(params: BatteryParams, km: f64) -> Self {
        Self { params, km, soc: params.initial_soc, v1: 0.0, duty: [0.0; 4], next_esc_s: f64::NEG_INFINITY }
    }

    /// The parameters.
    pub fn params(&self) -> &BatteryParams {
        &self.params
    }

    /// State of charge now.
    pub fn soc(&self) -> f64 {
        self.soc
    }

    /// The RC pair's voltage now, V.
    pub fn v1(&self) -> f64 {
        self.v1
    }

    /// A motor's current and voltage at speed `w`: I_m = k_m w^2 / Kt, V_m = Ke w + R_m I_m.
    pub fn motor_current_voltage(&self, w: f64) -> (f64, f64) {
        let ke = self.params.back_emf_constant();
        let w = w.max(0.0);
        let i = self.km * w * w / ke;
        (i, ke * w + self.params.motor_resistance_ohm * i)
    }

    /// The speed at which a motor fed `volts` turns steadily: Ke w + (R_m k_m / Kt) w^2 = V.
    pub fn speed_at_voltage(&self, volts: f64) -> f64 {
        if volts <= 0.0 {
            return 0.0;
        }
        let ke = self.params.back_emf_constant();
        let a = self.params.motor_resistance_ohm * self.km / ke;
        if a == 0.0 {
            volts / ke
        } else {
            // The positive root, in the form without cancellation: 2 V / (Ke + sqrt(Ke^2 + 4 a V)).
            2.0 * volts / (ke + (ke * ke + 4.0 * a * volts).sqrt())
        }
    }

    /// The terminal voltage and current with the rotors at `speeds`: the constant-power load
    /// sum V_m I_m / eta on the circuit (module docs).
    pub fn terminal(&self, speeds: &[f64; 4]) -> (f64, f64) {
        let p: f64 = speeds
            .iter()
            .map(|w| {
                let (i, v) = self.motor_current_voltage(*w);
                i * v
            })
            .sum::<f64>()
            / self.params.esc_efficiency;
        self.terminal_at_power(p)
    }

    /// The terminal voltage and current delivering power `p`, W.
    pub fn terminal_at_power(&self, p: f64) -> (f64, f64) {
        let e = self.params.pack_ocv_v(self.soc) - self.v1;
        if e <= 0.0 {
            return (0.0, 0.0);
        }
        let r0 = self.params.r0_pack();
        let i = if r0 == 0.0 {
            p / e
        } else {
            let disc = e * e - 4.0 * r0 * p;
            if disc <= 0.0 {
                e / (2.0 * r0)
            } else {
                // The smaller root 2 P / (E + sqrt(disc)), without cancellation.
                2.0 * p / (e + disc.sqrt())
            }
        };
        (e - i * r0, i)
    }

    /// The terminal voltage at current `i`: OCV(soc) - V1 - I R0.
    pub fn terminal_at_current(&self, i: f64) -> f64 {
        self.params.pack_ocv_v(self.soc) - self.v1 - i * self.params.r0_pack()
    }

    /// Advances the two states over `dt` with current `i` held: exactly (module docs).
    pub fn integrate(&mut self, dt: f64, i: f64) {
        if dt <= 0.0 {
            return;
        }
        self.soc = (self.soc - i * dt / (3600.0 * self.params.capacity_ah)).clamp(0.0, 1.0);
        let tau = self.params.rc_time_constant_s();
        self.v1 = if tau > 0.0 {
            let decay = (-dt / tau).exp();
            self.v1 * decay + i * self.params.r1_pack() * (1.0 - decay)
        } else {
            0.0
        };
    }

    /// The reading with the rotors at `speeds`.
    pub fn reading(&self, speeds: &[f64; 4]) -> BatteryReading {
        let (v, i) = self.terminal(speeds);
        BatteryReading { voltage_v: v, current_a: i, soc: self.soc, max_rotor_speed_radps: self.speed_at_voltage(v) }
    }

    /// The speeds the rotors lag toward over [t0, t1] for the (clamped) speed commands
    /// `w_cmd`, the rotors now at `speeds`; the battery advanced over the interval.
    pub fn step(&mut self, t0: f64, t1: f64, w_cmd: [f64; 4], speeds: &[f64; 4]) -> [f64; 4] {
        let (v, i) = self.terminal(speeds);
        let period = self.params.esc_update_period_s;
        if t0 >= self.next_esc_s {
            let v_ref = if self.params.voltage_compensation { v } else { self.params.pack_ocv_v(1.0) };
            let steps = if self.params.esc_bits == 0 { 0.0 } else { ((1u64 << self.params.esc_bits) - 1) as f64 };
            let needed = w_cmd.map(|w| self.motor_current_voltage(w).1);
            for (d, vm) in self.duty.iter_mut().zip(needed) {
                let raw = if v_ref > 0.0 { (vm / v_ref).clamp(0.0, 1.0) } else { 0.0 };
                *d = if steps > 0.0 { (raw * steps).round() / steps } else { raw };
            }
            // The next ESC tick after t0 (taken at the first control sample at or after it).
            self.next_esc_s = if period > 0.0 { ((t0 / period).floor() + 1.0) * period } else { t0 };
            if self.next_esc_s <= t0 && period > 0.0 {
                self.next_esc_s += period;
            }
        }
        let targets = self.duty.map(|d| self.speed_at_voltage(d * v));
        self.integrate(t1 - t0, i);
        targets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pack() -> BatteryParams {
        BatteryParams {
            cells: 4,
            capacity_ah: 1.5,
            r0_ohm: 0.01,
            r1_ohm: 0.005,
            c1_f: 2000.0,
            kv_rpm_per_v: 2500.0,
            ..BatteryParams::default()
        }
    }

    /// Under a constant current the terminal voltage is the circuit's closed form
    /// V(t) = OCV(soc0 - I t / 3600 Q) - I R0 - I R1 (1 - exp(-t / (R1 C1))), soc falling
    /// linearly; held to 1e-9 V over 600 s in 1 ms steps (the update is exact for a held current:
    /// what remains is rounding, measured at about 1e-12 V).
    #[test]
    fn constant_current_follows_the_closed_form() {
        let p = pack();
        p.validate().unwrap();
        let mut b = PowerTrain::new(p, 1e-8);
        let i = 2.0;
        let dt = 1e-3;
        let (r0, r1, tau) = (4.0 * p.r0_ohm, 4.0 * p.r1_ohm, p.r1_ohm * p.c1_f);
        let mut worst: f64 = 0.0;
        for k in 1..=600_000 {
            b.integrate(dt, i);
            if k % 1000 == 0 {
                let t = k as f64 * dt;
                let soc = 1.0 - i * t / (3600.0 * p.capacity_ah);
                let want = p.pack_ocv_v(soc) - i * r0 - i * r1 * (1.0 - (-t / tau).exp());
                worst = worst.max((b.terminal_at_current(i) - want).abs());
                assert!((b.soc() - soc).abs() < 1e-9, "soc {} vs {soc} at {t} s", b.soc());
            }
        }
        assert!(worst < 1e-9, "worst deviation {worst} V");
        // It did drain: 2 A for 600 s of 1.5 A h is 0.222 of its charge.
        assert!((b.soc() - (1.0 - 2.0 * 600.0 / 5400.0)).abs() < 1e-9);
        eprintln!("closed form: worst {worst:e} V over 600 s");
    }

    /// Emptied past zero the pack stays at soc 0 and finite voltages, even asked for more power
    /// than it can give.
    #[test]
    fn an_empty_pack_stays_finite() {
        let mut b = PowerTrain::new(BatteryParams { initial_soc: 0.01, ..pack() }, 1e-7);
        for _ in 0..10_000 {
            b.integrate(0.1, 100.0);
        }
        assert_eq!(b.soc(), 0.0);
        for p in [0.0, 10.0, 1e3, 1e9] {
            let (v, i) = b.terminal_at_power(p);
            assert!(v.is_finite() && i.is_finite() && v >= 0.0, "{p} W: {v} V, {i} A");
        }
        let r = b.reading(&[3000.0; 4]);
        assert!(r.voltage_v.is_finite() && r.max_rotor_speed_radps.is_finite() && r.soc == 0.0, "{r:?}");
        let t = b.step(0.0, 0.001, [3000.0; 4], &[3000.0; 4]);
        assert!(t.iter().all(|w| w.is_finite()), "{t:?}");
    }

    /// The constant-power solve: V I = P, V = E - I R0.
    #[test]
    fn the_load_draws_its_power() {
        let b = PowerTrain::new(pack(), 2e-8);
        let (v, i) = b.terminal_at_power(150.0);
        assert!((v * i - 150.0).abs() < 1e-9, "{v} V x {i} A");
        assert!((v - (b.params().pack_ocv_v(1.0) - i * 0.04)).abs() < 1e-12);
    }

    #[test]
    fn the_speed_of_a_voltage_inverts_the_motor_voltage() {
        let b = PowerTrain::new(BatteryParams { motor_resistance_ohm: 0.08, ..pack() }, 2e-8);
        for w in [0.0, 100.0, 1500.0, 3000.0] {
            let (_, v) = b.motor_current_voltage(w);
            assert!((b.speed_at_voltage(v) - w).abs() < 1e-9 * (1.0 + w), "{w}");
        }
    }

    #[test]
    fn quantised_duty_holds_between_esc_updates() {
        let p = BatteryParams { esc_bits: 8, esc_update_period_s: 0.0025, ..pack() };
        let mut b = PowerTrain::new(p, 2e-8);
        let w = [1000.0; 4];
        let first = b.step(0.0, 0.001, w, &w);
        // At 1 ms and 2 ms the ESC holds its duty: the same targets for another command.
        let held = b.step(0.001, 0.002, [2000.0; 4], &w);
        let held2 = b.step(0.002, 0.003, [2000.0; 4], &w);
        let taken = b.step(0.003, 0.004, [2000.0; 4], &w);
        assert!((held[0] - first[0]).abs() < 1.0 && (held2[0] - first[0]).abs() < 1.0, "{first:?} {held:?}");
        assert!(taken[0] > first[0] * 1.5, "{taken:?}");
        // 8 bits: the duty is a multiple of 1/255.
        let d = b.duty[0] * 255.0;
        assert!((d - d.round()).abs() < 1e-9, "{d}");
    }

    #[test]
    fn bad_values_name_their_keys() {
        let e = BatteryParams { capacity_ah: 0.0, ..pack() }.validate().unwrap_err();
        assert_eq!(e.key, "capacity_ah");
        let e = BatteryParams { ocv_v: OcvTable::new(&[[0.0, 3.0], [0.5, 2.0], [1.0, 4.2]]), ..pack() }
            .validate()
            .unwrap_err();
        assert_eq!(e.key, "ocv_v[1]");
        let e = BatteryParams { ocv_v: OcvTable::new(&[[0.0, 3.0], [0.9, 4.2]]), ..pack() }.validate().unwrap_err();
        assert_eq!(e.key, "ocv_v");
        let e = BatteryParams { r1_ohm: 0.01, c1_f: 0.0, ..pack() }.validate().unwrap_err();
        assert_eq!(e.key, "c1_f");
        let e = BatteryParams { esc_efficiency: 1.5, ..pack() }.validate().unwrap_err();
        assert_eq!(e.key, "esc_efficiency");
    }
}
