//! Flight metrics, spec section 5, computed from the logged samples (the sampled command is what
//! the actuators received; re-evaluating inputs inside integrator stages would average the
//! switching away).

use crate::sim::{FlightLog, Sample};
use crate::state::wrap_pi;
use serde::Serialize;

/// One value per tracked channel: the three position axes and yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PerAxis<T> {
    pub x: T,
    pub y: T,
    pub z: T,
    pub psi: T,
}

impl<T> PerAxis<T> {
    /// Column names, in field order.
    pub const NAMES: [&'static str; 4] = ["x", "y", "z", "psi"];

    /// (name, value) in field order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &T)> {
        Self::NAMES.into_iter().zip([&self.x, &self.y, &self.z, &self.psi])
    }

    /// The three position axes.
    pub fn position(&self) -> [&T; 3] {
        [&self.x, &self.y, &self.z]
    }
}

/// One value per input of the paper: total thrust u_s and the three torques.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PerInput<T> {
    #[serde(rename = "u_s")]
    pub thrust: T,
    pub tau_phi: T,
    pub tau_theta: T,
    pub tau_psi: T,
}

impl<T> PerInput<T> {
    /// Column names (the paper's symbols), in field order.
    pub const NAMES: [&'static str; 4] = ["u_s", "tau_phi", "tau_theta", "tau_psi"];

    /// (name, value) in field order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &T)> {
        Self::NAMES.into_iter().zip([&self.thrust, &self.tau_phi, &self.tau_theta, &self.tau_psi])
    }

    /// The three torques.
    pub fn torques(&self) -> [&T; 3] {
        [&self.tau_phi, &self.tau_theta, &self.tau_psi]
    }

    /// Sum of `f` over the four inputs, in field order.
    pub fn sum(&self, f: impl Fn(&T) -> f64) -> f64 {
        self.iter().map(|(_, v)| f(v)).sum()
    }
}

/// Error integrals of one channel over one window. Trapezoidal rule on the samples.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ErrorStats {
    /// int |e| dt (m s, or rad s for psi)
    pub iae: f64,
    /// int e^2 dt
    pub ise: f64,
    /// int t |e| dt, with t the flight time (not time since the window start)
    pub itae: f64,
    /// sqrt(ISE / window length)
    pub rmse: f64,
    /// max |e|
    pub max_abs: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct ChannelMetrics {
    /// Over the whole flight [0, T].
    pub whole: ErrorStats,
    /// After the transient, [t_s, T].
    pub after_settle: ErrorStats,
}

/// Energy and chattering of one input.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct InputMetrics {
    /// int (u_s - m g)^2 dt for thrust (N^2 s), int tau^2 dt for torques.
    pub energy: f64,
    /// sum |u[k+1] - u[k]|
    pub total_variation: f64,
    /// total variation per second of flight
    pub total_variation_per_s: f64,
    /// share of the input's (mean-removed) power above the cutoff frequency, in [0, 1]
    pub high_freq_power_share: f64,
}

/// All metrics of one flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    pub duration_s: f64,
    pub settle_time_s: f64,
    pub hf_cutoff_hz: f64,
    pub tracking: PerAxis<ChannelMetrics>,
    pub inputs: PerInput<InputMetrics>,
    /// int sum_i k_m w_i^3 dt, J (rigid body only: mechanical power of the rotors, P = Q w)
    pub rotor_energy_j: Option<f64>,
    /// Settling time: the earliest t after which the position error |p - p_d| stays within
    /// `settling_tolerance_m` to the end; None if it never does (or only at the last sample).
    pub settling_time_s: Option<f64>,
    pub settling_tolerance_m: f64,
}

/// The aggregates every table uses, written once.
impl Metrics {
    /// IAE of x + y + z over the whole flight, m s.
    pub fn iae_xyz(&self) -> f64 {
        self.tracking.position().iter().map(|c| c.whole.iae).sum()
    }

    /// IAE of x + y + z after t_s, m s.
    pub fn iae_xyz_after_settle(&self) -> f64 {
        self.tracking.position().iter().map(|c| c.after_settle.iae).sum()
    }

    /// Largest RMSE over x, y, z after t_s, m.
    pub fn worst_rmse_after_settle_m(&self) -> f64 {
        self.tracking.position().iter().map(|c| c.after_settle.rmse).fold(0.0, f64::max)
    }

    /// Largest |error| over x, y, z after t_s, m.
    pub fn worst_max_after_settle_m(&self) -> f64 {
        self.tracking.position().iter().map(|c| c.after_settle.max_abs).fold(0.0, f64::max)
    }

    /// Control energy summed over the four inputs (N^2 s and N^2 s / (N m)^2 s mixed, as the
    /// paper sums them).
    pub fn energy_total(&self) -> f64 {
        self.inputs.sum(|i| i.energy)
    }

    /// Energy of the three torques.
    pub fn torque_energy(&self) -> f64 {
        self.inputs.torques().iter().map(|i| i.energy).sum()
    }

    /// Total variation per second summed over the four inputs: chattering.
    pub fn tv_per_s_total(&self) -> f64 {
        self.inputs.sum(|i| i.total_variation_per_s)
    }

    /// Mean over the four inputs of the power share above the cutoff.
    pub fn hf_share_mean(&self) -> f64 {
        self.inputs.sum(|i| i.high_freq_power_share) / 4.0
    }
}

/// Settings of the metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsConfig {
    pub settle_time_s: f64,
    pub hf_cutoff_hz: f64,
    /// m g of the nominal vehicle, subtracted from u_s in its energy.
    pub weight_n: f64,
    /// k_m of the rotors, for the mechanical energy.
    pub rotor_torque_constant: Option<f64>,
    /// Position-error band of the settling time, m.
    pub settling_tolerance_m: f64,
}

fn error_stats(t: &[f64], e: &[f64], from: f64) -> ErrorStats {
    let mut s = ErrorStats::default();
    let mut t0 = None;
    let mut t_end = 0.0;
    for k in 0..t.len() {
        if t[k] + 1e-12 < from {
            continue;
        }
        s.max_abs = s.max_abs.max(e[k].abs());
        if t0.is_none() {
            t0 = Some(t[k]);
        }
        t_end = t[k];
        if k + 1 < t.len() {
            let h = t[k + 1] - t[k];
            let (a, b) = (e[k].abs(), e[k + 1].abs());
            s.iae += 0.5 * h * (a + b);
            s.ise += 0.5 * h * (a * a + b * b);
            s.itae += 0.5 * h * (t[k] * a + t[k + 1] * b);
        }
    }
    let len = t_end - t0.unwrap_or(t_end);
    s.rmse = if len > 0.0 { (s.ise / len).sqrt() } else { 0.0 };
    s
}

/// Twiddle factors exp(-2 pi i k / n), k < n/2, of a radix-2 FFT of length n.
///
/// Computed once per length instead of in every butterfly. Bit for bit the factors the
/// butterflies used to compute: for a power-of-two length, stage `len`'s angle (-2 pi / len) k
/// equals (-2 pi / n)(k n / len) exactly (scaling by a power of two is exact), so the table of the
/// largest stage serves every stage with the same values.
struct Twiddles {
    n: usize,
    w: Vec<(f64, f64)>,
}

impl Twiddles {
    fn new() -> Self {
        Self { n: 0, w: Vec::new() }
    }

    fn for_len(&mut self, n: usize) -> &[(f64, f64)] {
        if self.n != n {
            let ang = -2.0 * std::f64::consts::PI / n as f64;
            self.w = (0..n / 2).map(|k| (ang * k as f64).sin_cos()).collect();
            self.n = n;
        }
        &self.w
    }
}

/// In-place iterative radix-2 FFT (length a power of two) with the twiddles of its length.
fn fft_with(re: &mut [f64], im: &mut [f64], tw: &[(f64, f64)]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let stride = n / len;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = tw[k * stride];
                let (a, b) = (start + k, start + k + len / 2);
                let (xr, xi) = (re[b] * c - im[b] * s, re[b] * s + im[b] * c);
                re[b] = re[a] - xr;
                im[b] = im[a] - xi;
                re[a] += xr;
                im[a] += xi;
            }
        }
        len <<= 1;
    }
}

#[cfg(test)]
fn fft(re: &mut [f64], im: &mut [f64]) {
    let mut t = Twiddles::new();
    let tw = t.for_len(re.len()).to_vec();
    fft_with(re, im, &tw);
}

/// Share of power above `cutoff_hz` of a uniformly sampled signal (mean removed, zero-padded to
/// a power of two). 0 for a constant signal.
pub fn high_freq_power_share(u: &[f64], dt: f64, cutoff_hz: f64) -> f64 {
    power_share(u, dt, cutoff_hz, &mut Twiddles::new(), &mut Vec::new(), &mut Vec::new())
}

/// `high_freq_power_share` with the twiddles and the work buffers reused across inputs.
fn power_share(u: &[f64], dt: f64, cutoff_hz: f64, tw: &mut Twiddles, re: &mut Vec<f64>, im: &mut Vec<f64>) -> f64 {
    if u.len() < 4 {
        return 0.0;
    }
    let mean = u.iter().sum::<f64>() / u.len() as f64;
    let n = u.len().next_power_of_two();
    re.clear();
    re.resize(n, 0.0);
    im.clear();
    im.resize(n, 0.0);
    for (r, v) in re.iter_mut().zip(u) {
        *r = v - mean;
    }
    fft_with(re, im, tw.for_len(n));
    let df = 1.0 / (n as f64 * dt);
    let (mut total, mut high) = (0.0, 0.0);
    for k in 1..=n / 2 {
        let p = re[k] * re[k] + im[k] * im[k];
        total += p;
        if k as f64 * df > cutoff_hz {
            high += p;
        }
    }
    if total > 0.0 {
        high / total
    } else {
        0.0
    }
}

/// Computes every metric from the log.
pub fn compute(log: &FlightLog, cfg: &MetricsConfig) -> Metrics {
    let s = &log.samples;
    let t: Vec<f64> = s.iter().map(|x| x.t).collect();
    let channel = |c: usize| {
        let e: Vec<f64> = s
            .iter()
            .map(|x| {
                if c < 3 {
                    x.state.position_m[c] - x.reference.pos[0][c]
                } else {
                    wrap_pi(x.state.euler_rad[2] - x.reference.yaw[0])
                }
            })
            .collect();
        ChannelMetrics {
            whole: error_stats(&t, &e, f64::NEG_INFINITY),
            after_settle: error_stats(&t, &e, cfg.settle_time_s),
        }
    };
    let tracking = PerAxis { x: channel(0), y: channel(1), z: channel(2), psi: channel(3) };
    let duration = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
    let (mut tw, mut re, mut im) = (Twiddles::new(), Vec::new(), Vec::new());
    let mut u: Vec<f64> = Vec::with_capacity(s.len());
    let mut input = |i: usize| {
        u.clear();
        u.extend(s.iter().map(|x| x.command.as_array()[i]));
        let offset = if i == 0 { cfg.weight_n } else { 0.0 };
        let mut energy = 0.0;
        let mut tv = 0.0;
        for k in 0..u.len().saturating_sub(1) {
            let (a, b) = (u[k] - offset, u[k + 1] - offset);
            energy += 0.5 * (t[k + 1] - t[k]) * (a * a + b * b);
            tv += (u[k + 1] - u[k]).abs();
        }
        InputMetrics {
            energy,
            total_variation: tv,
            total_variation_per_s: if duration > 0.0 { tv / duration } else { 0.0 },
            high_freq_power_share: power_share(&u, log.control_period_s, cfg.hf_cutoff_hz, &mut tw, &mut re, &mut im),
        }
    };
    let inputs = PerInput { thrust: input(0), tau_phi: input(1), tau_theta: input(2), tau_psi: input(3) };
    let rotor_energy_j = match (cfg.rotor_torque_constant, log.has_rotors()) {
        (Some(km), true) => {
            let p: Vec<f64> = s
                .iter()
                .map(|x| x.rotor_speeds_radps.map(|w| w.iter().map(|w| km * w.powi(3)).sum()).unwrap_or(0.0))
                .collect();
            Some((0..p.len().saturating_sub(1)).map(|k| 0.5 * (t[k + 1] - t[k]) * (p[k] + p[k + 1])).sum())
        }
        _ => None,
    };
    Metrics {
        duration_s: duration,
        settle_time_s: cfg.settle_time_s,
        hf_cutoff_hz: cfg.hf_cutoff_hz,
        tracking,
        inputs,
        rotor_energy_j,
        settling_time_s: settling_time(log, cfg.settling_tolerance_m),
        settling_tolerance_m: cfg.settling_tolerance_m,
    }
}

/// The earliest sample time after which the position error stays within `tol_m`.
pub fn settling_time(log: &FlightLog, tol_m: f64) -> Option<f64> {
    let s = &log.samples;
    let err = |x: &Sample| (0..3).map(|i| (x.state.position_m[i] - x.reference.pos[0][i]).powi(2)).sum::<f64>().sqrt();
    match s.iter().rposition(|x| err(x) > tol_m) {
        None => s.first().map(|x| x.t),
        Some(k) if k + 1 < s.len() => Some(s[k + 1].t),
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_integrals_of_a_ramp() {
        // e(t) = t on [0, 2]: IAE 2, ISE 8/3, ITAE 8/3, max 2.
        let t: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-3).collect();
        let s = error_stats(&t, &t, f64::NEG_INFINITY);
        assert!((s.iae - 2.0).abs() < 1e-9);
        assert!((s.ise - 8.0 / 3.0).abs() < 1e-5);
        assert!((s.itae - 8.0 / 3.0).abs() < 1e-5);
        assert!((s.max_abs - 2.0).abs() < 1e-12);
        assert!((s.rmse - (4.0f64 / 3.0).sqrt()).abs() < 1e-5);
        let late = error_stats(&t, &t, 1.0);
        assert!((late.iae - 1.5).abs() < 1e-9);
    }

    #[test]
    fn fft_matches_naive_dft_and_power_share_splits_tones() {
        let n = 64;
        let x: Vec<f64> = (0..n).map(|k| ((k * 7 % 11) as f64).sin()).collect();
        let (mut re, mut im) = (x.clone(), vec![0.0; n]);
        fft(&mut re, &mut im);
        for f in 0..n {
            let (mut a, mut b) = (0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let ang = -2.0 * std::f64::consts::PI * (f * k) as f64 / n as f64;
                a += v * ang.cos();
                b += v * ang.sin();
            }
            assert!((a - re[f]).abs() < 1e-9 && (b - im[f]).abs() < 1e-9);
        }
        // Equal-amplitude tones at 1 Hz and 50 Hz: half the power above 5 Hz.
        let dt = 1e-3;
        let u: Vec<f64> = (0..8192)
            .map(|k| {
                let t = k as f64 * dt;
                (2.0 * std::f64::consts::PI * 1.0 * t).sin() + (2.0 * std::f64::consts::PI * 50.0 * t).sin()
            })
            .collect();
        let share = high_freq_power_share(&u, dt, 5.0);
        assert!((share - 0.5).abs() < 0.02, "{share}");
        assert_eq!(high_freq_power_share(&[3.0; 100], dt, 5.0), 0.0);
    }
}
