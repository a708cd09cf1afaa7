//! Flight metrics, spec section 5, computed from the logged samples (the sampled command is what
//! the actuators received; re-evaluating inputs inside integrator stages would average the
//! switching away).

use crate::sim::{FlightLog, Recorder, Sample};
use crate::state::wrap_pi;
use serde::Serialize;

/// One value per tracked channel: the three position axes and yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PerAxis<T> {
    /// x position, m.
    pub x: T,
    /// y position, m.
    pub y: T,
    /// z position (up), m.
    pub z: T,
    /// Yaw psi, rad.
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
    /// Total thrust u_s, N.
    #[serde(rename = "u_s")]
    pub thrust: T,
    /// Roll input tau_phi, N.
    pub tau_phi: T,
    /// Pitch input tau_theta, N.
    pub tau_theta: T,
    /// Yaw torque tau_psi, N m.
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

/// Tracking-error integrals of one channel, over the whole flight and after t_s.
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
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Metrics {
    /// Flight duration, s.
    pub duration_s: f64,
    /// Start t_s of the steady-state window, s.
    pub settle_time_s: f64,
    /// Cutoff of the high-frequency power share, Hz.
    pub hf_cutoff_hz: f64,
    /// Tracking errors per channel.
    pub tracking: PerAxis<ChannelMetrics>,
    /// Energy and chattering per input.
    pub inputs: PerInput<InputMetrics>,
    /// int sum_i k_m w_i^3 dt, J (rigid body only: mechanical power of the rotors, P = Q w)
    pub rotor_energy_j: Option<f64>,
    /// Settling time: the earliest t after which the position error |p - p_d| stays within
    /// `settling_tolerance_m` to the end; None if it never does (or only at the last sample).
    pub settling_time_s: Option<f64>,
    /// Position-error band of `settling_time_s`, m.
    pub settling_tolerance_m: f64,
    /// How far what the controller saw was from the truth, where the flight had sensing
    /// (`Sample::sensed`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimation: Option<EstimationMetrics>,
}

/// The estimation error of a flight on its sensors: the state the controller saw against the
/// truth, over every sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct EstimationMetrics {
    /// RMS of |p_seen - p|, m.
    pub position_rms_m: f64,
    /// RMS of |v_seen - v|, m/s.
    pub velocity_rms_mps: f64,
    /// RMS of the angle between the seen and the true attitude, rad.
    pub attitude_rms_rad: f64,
    /// Largest such angle, rad.
    pub attitude_max_rad: f64,
}

/// Running sums of the estimation error.
#[derive(Debug, Clone, Copy, Default)]
struct EstimationSums {
    n: usize,
    p2: f64,
    v2: f64,
    a2: f64,
    a_max: f64,
}

impl EstimationSums {
    fn push(&mut self, truth: &crate::state::VehicleState, seen: &crate::state::VehicleState) {
        let d2 = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]) * (a[i] - b[i])).sum::<f64>();
        let angle = truth.attitude().angle_to(&seen.attitude());
        self.n += 1;
        self.p2 += d2(truth.position_m, seen.position_m);
        self.v2 += d2(truth.velocity_mps, seen.velocity_mps);
        self.a2 += angle * angle;
        self.a_max = self.a_max.max(angle);
    }

    fn finish(&self) -> Option<EstimationMetrics> {
        let n = self.n as f64;
        (self.n > 0).then(|| EstimationMetrics {
            position_rms_m: (self.p2 / n).sqrt(),
            velocity_rms_mps: (self.v2 / n).sqrt(),
            attitude_rms_rad: (self.a2 / n).sqrt(),
            attitude_max_rad: self.a_max,
        })
    }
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
    /// Start t_s of the steady-state window, s.
    pub settle_time_s: f64,
    /// Cutoff of the high-frequency power share, Hz.
    pub hf_cutoff_hz: f64,
    /// m g of the nominal vehicle, subtracted from u_s in its energy.
    pub weight_n: f64,
    /// k_m of the rotors, for the mechanical energy.
    pub rotor_torque_constant: Option<f64>,
    /// Position-error band of the settling time, m.
    pub settling_tolerance_m: f64,
}

/// One window's error integrals of the four channels, fed sample by sample (trapezoidal rule).
/// The channels are lanes of arrays: the same arithmetic per channel as one channel alone, in
/// a shape the compiler vectorises; the window bookkeeping depends on t only and is shared.
#[derive(Debug, Clone, Copy)]
struct ErrorWindow {
    /// Samples before this time are outside the window, s.
    from: f64,
    iae: [f64; 4],
    ise: [f64; 4],
    itae: [f64; 4],
    max_abs: [f64; 4],
    t0: Option<f64>,
    t_end: f64,
    /// The previous sample was inside the window.
    inside: bool,
}

impl ErrorWindow {
    fn new(from: f64) -> Self {
        Self {
            from,
            iae: [0.0; 4],
            ise: [0.0; 4],
            itae: [0.0; 4],
            max_abs: [0.0; 4],
            t0: None,
            t_end: 0.0,
            inside: false,
        }
    }

    /// Sample (t, |e|); `prev` is the previous sample (t, |e|), if any.
    #[cfg(test)]
    fn push(&mut self, prev: Option<(f64, &[f64; 4])>, t: f64, b: &[f64; 4]) {
        let inc = prev.map(|(tp, a)| Increments::new(tp, a, t, b));
        self.push_increments(inc.as_ref(), t, b);
    }

    /// Sample (t, |e|), with the trapezoids `inc` from the previous sample (if any) to it: the
    /// same for every window, so computed once for all of them.
    #[inline(always)]
    fn push_increments(&mut self, inc: Option<&Increments>, t: f64, b: &[f64; 4]) {
        if let (true, Some(inc)) = (self.inside, inc) {
            for c in 0..4 {
                self.iae[c] += inc.iae[c];
                self.ise[c] += inc.ise[c];
                self.itae[c] += inc.itae[c];
            }
        }
        self.inside = t + 1e-12 >= self.from;
        if self.inside {
            for (m, b) in self.max_abs.iter_mut().zip(b) {
                *m = m.max(*b);
            }
            if self.t0.is_none() {
                self.t0 = Some(t);
            }
            self.t_end = t;
        }
    }

    /// Channel `c`'s statistics.
    fn finish(&self, c: usize) -> ErrorStats {
        let len = self.t_end - self.t0.unwrap_or(self.t_end);
        let ise = self.ise[c];
        ErrorStats {
            iae: self.iae[c],
            ise,
            itae: self.itae[c],
            rmse: if len > 0.0 { (ise / len).sqrt() } else { 0.0 },
            max_abs: self.max_abs[c],
        }
    }
}

/// The rotors' mechanical power sum_i k_m w_i^3, W: the four products side by side, then summed
/// in rotor order (the same sum as `Iterator::sum`, whose -0.0 start adds nothing).
#[inline(always)]
fn rotor_power(km: f64, w: &[f64; 4]) -> f64 {
    let p: [f64; 4] = std::array::from_fn(|i| km * w[i].powi(3));
    p[0] + p[1] + p[2] + p[3]
}

/// The trapezoids of |e|, e^2 and t |e| between two samples (tp, a) and (t, b), per channel.
struct Increments {
    iae: [f64; 4],
    ise: [f64; 4],
    itae: [f64; 4],
}

impl Increments {
    #[inline(always)]
    fn new(tp: f64, a: &[f64; 4], t: f64, b: &[f64; 4]) -> Self {
        let h = t - tp;
        Increments {
            iae: std::array::from_fn(|c| 0.5 * h * (a[c] + b[c])),
            ise: std::array::from_fn(|c| 0.5 * h * (a[c] * a[c] + b[c] * b[c])),
            itae: std::array::from_fn(|c| 0.5 * h * (tp * a[c] + t * b[c])),
        }
    }
}

#[cfg(test)]
fn error_stats(t: &[f64], e: &[f64], from: f64) -> ErrorStats {
    let mut w = ErrorWindow::new(from);
    let lanes = |k: usize| [e[k].abs(); 4];
    for k in 0..t.len() {
        let prev = (k > 0).then(|| (t[k - 1], lanes(k - 1)));
        w.push(prev.as_ref().map(|(tp, a)| (*tp, a)), t[k], &lanes(k));
    }
    w.finish(0)
}

/// Share of power above `cutoff_hz` of a uniformly sampled signal (mean removed, zero-padded to
/// a power of two). 0 for a constant signal.
pub fn high_freq_power_share(u: &[f64], dt: f64, cutoff_hz: f64) -> f64 {
    SPECTRUM.with(|cell| {
        let (spectrum, buf) = &mut *cell.borrow_mut();
        spectrum.share_of(u.iter().copied(), buf, dt, cutoff_hz)
    })
}

/// A real-input FFT (`realfft`, over `rustfft`) with its plan and buffers kept, so that the
/// four inputs of a flight, and the flights of one thread, plan and allocate once per length.
#[derive(Default)]
struct Spectrum {
    planner: realfft::RealFftPlanner<f64>,
    out: Vec<realfft::num_complex::Complex<f64>>,
    scratch: Vec<realfft::num_complex::Complex<f64>>,
}

impl Spectrum {
    /// `high_freq_power_share` of the signal `u` (a column of the accumulator's rows, or a
    /// slice), with `buf` as the padded work buffer.
    fn share_of(
        &mut self,
        u: impl ExactSizeIterator<Item = f64> + Clone,
        buf: &mut Vec<f64>,
        dt: f64,
        cutoff_hz: f64,
    ) -> f64 {
        let n = u.len();
        if n < 4 {
            return 0.0;
        }
        let mean = u.clone().sum::<f64>() / n as f64;
        buf.clear();
        buf.extend(u.map(|v| v - mean));
        buf.resize(n.next_power_of_two(), 0.0);
        self.power_share(buf, dt, cutoff_hz)
    }

    /// The share of `x`'s power (x: mean removed and zero-padded, power-of-two length; used as
    /// scratch) above `cutoff_hz`, bins 1..=n/2 (the mean bin excluded).
    fn power_share(&mut self, x: &mut [f64], dt: f64, cutoff_hz: f64) -> f64 {
        let n = x.len();
        let plan = self.planner.plan_fft_forward(n);
        self.out.resize(n / 2 + 1, Default::default());
        self.scratch.resize(plan.get_scratch_len(), Default::default());
        if plan.process_with_scratch(x, &mut self.out, &mut self.scratch).is_err() {
            return f64::NAN;
        }
        let df = 1.0 / (n as f64 * dt);
        // The bins above the cutoff are a suffix: find its first bin (the same test per bin as
        // summing with a branch), then sum both parts in bin order.
        let above = |k: usize| k as f64 * df > cutoff_hz;
        let last = self.out.len() - 1;
        let guess =
            if cutoff_hz.is_finite() && df > 0.0 { ((cutoff_hz / df).max(0.0) as usize).clamp(1, last + 1) } else { 1 };
        let mut first = guess;
        while first > 1 && above(first - 1) {
            first -= 1;
        }
        while first <= last && !above(first) {
            first += 1;
        }
        let power = |c: &realfft::num_complex::Complex<f64>| c.re * c.re + c.im * c.im;
        let (mut total, mut high) = (0.0, 0.0);
        for c in &self.out[1..first] {
            total += power(c);
        }
        for c in &self.out[first..] {
            let p = power(c);
            total += p;
            high += p;
        }
        if total > 0.0 {
            high / total
        } else {
            0.0
        }
    }
}

thread_local! {
    /// Each thread's FFT plans and buffers (a sweep's flights share their lengths).
    static SPECTRUM: std::cell::RefCell<(Spectrum, Vec<f64>)> = std::cell::RefCell::new((Spectrum::default(), Vec::new()));
}

/// The metrics of a flight, folded in sample by sample while it flies (a `Recorder`): the error
/// integrals, energies and total variations as running sums, the settling time as the last
/// violation seen; only the four inputs are kept (for their spectra), 32 bytes per sample,
/// allocated before the first step. `compute` feeds a finished log through the same code, so
/// the two give the same bits.
pub struct MetricsAccumulator {
    cfg: MetricsConfig,
    /// Spacing of the samples, s (the control period).
    dt_s: f64,
    n: usize,
    t_first: f64,
    prev: Option<PrevSample>,
    whole: ErrorWindow,
    after: ErrorWindow,
    energy: [f64; 4],
    tv: [f64; 4],
    /// The inputs, kept for their spectra: one row (u_s, tau_phi, tau_theta, tau_psi) a sample.
    inputs: Vec<[f64; 4]>,
    rotors: Option<bool>,
    rotor_energy: f64,
    /// Index of the last sample outside the settling band, and the time of the one after it.
    last_violation: Option<usize>,
    t_after_violation: Option<f64>,
    estimation: EstimationSums,
}

#[derive(Debug, Clone, Copy)]
struct PrevSample {
    t: f64,
    /// |e| of the four channels.
    e_abs: [f64; 4],
    u: [f64; 4],
    p: f64,
}

impl MetricsAccumulator {
    /// For samples `dt_s` apart, with room for `capacity` of them. The input columns come from
    /// the thread's pool (an accumulator dropped returns them), so that the flights of a
    /// campaign allocate, and fault in fresh pages, once per thread rather than once per flight.
    pub fn new(cfg: &MetricsConfig, dt_s: f64, capacity: usize) -> Self {
        let mut inputs =
            crate::spare::take(&INPUT_ROWS, |c| c.capacity() >= capacity, |c| c.capacity()).unwrap_or_default();
        inputs.clear();
        inputs.reserve(capacity);
        Self {
            cfg: *cfg,
            dt_s,
            n: 0,
            t_first: 0.0,
            prev: None,
            whole: ErrorWindow::new(f64::NEG_INFINITY),
            after: ErrorWindow::new(cfg.settle_time_s),
            energy: [0.0; 4],
            tv: [0.0; 4],
            inputs,
            rotors: None,
            rotor_energy: 0.0,
            last_violation: None,
            t_after_violation: None,
            estimation: EstimationSums::default(),
        }
    }

    /// Folds in the next sample.
    #[inline]
    pub fn push(&mut self, x: &Sample) {
        // The four channels' sums are four-wide work: compiled for AVX they take half the
        // instructions of the x86-64 baseline's two-wide SSE2 (the same IEEE operations in the
        // same order, so the same numbers).
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX (checked just above), all `push_avx` asks of it.
            return unsafe { self.push_avx(x) };
        }
        self.push_with(x)
    }

    /// `push` compiled for AVX.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn push_avx(&mut self, x: &Sample) {
        self.push_with(x)
    }

    /// The body of `push`.
    #[inline(always)]
    fn push_with(&mut self, x: &Sample) {
        if let Some(sensed) = &x.sensed {
            self.estimation.push(&x.state, &sensed.seen);
        }
        let t = x.t;
        let e = [
            x.state.position_m[0] - x.reference.pos[0][0],
            x.state.position_m[1] - x.reference.pos[0][1],
            x.state.position_m[2] - x.reference.pos[0][2],
            wrap_pi(x.state.euler_rad[2] - x.reference.yaw[0]),
        ];
        let e_abs = e.map(f64::abs);
        let u = x.command.as_array();
        let rotors = *self.rotors.get_or_insert(x.rotor_speeds_radps.is_some());
        let p = match (self.cfg.rotor_torque_constant, rotors) {
            (Some(km), true) => x.rotor_speeds_radps.map(|w| rotor_power(km, &w)).unwrap_or(0.0),
            _ => 0.0,
        };
        let inc = self.prev.as_ref().map(|q| Increments::new(q.t, &q.e_abs, t, &e_abs));
        self.whole.push_increments(inc.as_ref(), t, &e_abs);
        self.after.push_increments(inc.as_ref(), t, &e_abs);
        // One 32-byte row a sample (four columns' pushes were four length checks and stores).
        self.inputs.push(u);
        match self.prev {
            None => self.t_first = t,
            Some(q) => {
                let h = t - q.t;
                // u_s's energy is of its deviation from the nominal weight.
                let offset = [self.cfg.weight_n, 0.0, 0.0, 0.0];
                for c in 0..4 {
                    let (a, b) = (q.u[c] - offset[c], u[c] - offset[c]);
                    self.energy[c] += 0.5 * h * (a * a + b * b);
                    self.tv[c] += (u[c] - q.u[c]).abs();
                }
                self.rotor_energy += 0.5 * h * (q.p + p);
                if self.last_violation == Some(self.n - 1) {
                    self.t_after_violation = Some(t);
                }
            }
        }
        let err = (0..3).map(|i| e[i].powi(2)).sum::<f64>().sqrt();
        if err > self.cfg.settling_tolerance_m {
            self.last_violation = Some(self.n);
            self.t_after_violation = None;
        }
        self.prev = Some(PrevSample { t, e_abs, u, p });
        self.n += 1;
    }

    /// The metrics of the samples folded in so far.
    pub fn finish(&self) -> Metrics {
        let shares: [f64; 4] = SPECTRUM.with(|cell| {
            let (spectrum, buf) = &mut *cell.borrow_mut();
            std::array::from_fn(|c| {
                spectrum.share_of(self.inputs.iter().map(|u| u[c]), buf, self.dt_s, self.cfg.hf_cutoff_hz)
            })
        });
        let t_last = self.prev.map(|q| q.t).unwrap_or(0.0);
        let duration = if self.n > 0 { t_last - self.t_first } else { 0.0 };
        let channel = |c: usize| ChannelMetrics { whole: self.whole.finish(c), after_settle: self.after.finish(c) };
        let input = |c: usize| InputMetrics {
            energy: self.energy[c],
            total_variation: self.tv[c],
            total_variation_per_s: if duration > 0.0 { self.tv[c] / duration } else { 0.0 },
            high_freq_power_share: shares[c],
        };
        let settling_time_s = match self.last_violation {
            None => (self.n > 0).then_some(self.t_first),
            Some(_) => self.t_after_violation,
        };
        Metrics {
            duration_s: duration,
            settle_time_s: self.cfg.settle_time_s,
            hf_cutoff_hz: self.cfg.hf_cutoff_hz,
            tracking: PerAxis { x: channel(0), y: channel(1), z: channel(2), psi: channel(3) },
            inputs: PerInput { thrust: input(0), tau_phi: input(1), tau_theta: input(2), tau_psi: input(3) },
            rotor_energy_j: match (self.cfg.rotor_torque_constant, self.rotors) {
                (Some(_), Some(true)) => Some(self.rotor_energy),
                _ => None,
            },
            settling_time_s,
            estimation: self.estimation.finish(),
            settling_tolerance_m: self.cfg.settling_tolerance_m,
        }
    }
}

impl Recorder for MetricsAccumulator {
    #[inline]
    fn record(&mut self, _k: usize, s: &Sample) {
        self.push(s);
    }
    /// The errors, the inputs and the rotor speeds: no diagnostics, no delivered wrench.
    fn reads(&self) -> crate::sim::SampleParts {
        crate::sim::SampleParts::CORE
    }
}

impl Drop for MetricsAccumulator {
    /// Returns the input rows to the thread's pool (unless they are longer than
    /// `POOLED_SAMPLES_MAX`, or the pool's slots all hold longer ones).
    fn drop(&mut self) {
        if self.inputs.capacity() <= POOLED_SAMPLES_MAX {
            crate::spare::give_back(&INPUT_ROWS, std::mem::take(&mut self.inputs), |c| c.capacity());
        }
    }
}

/// Longest input rows a thread keeps for its next flights: 2^19 samples (8.7 min at 1 kHz,
/// 16 MiB for the four; with `spare::SPARES_PER_THREAD` sets, 64 MiB per thread at most, the
/// bound the one set of up to 2^21 samples had).
const POOLED_SAMPLES_MAX: usize = 1 << 19;

thread_local! {
    /// The input rows of the thread's longest accumulators dropped, for its next ones (`crate::spare`).
    static INPUT_ROWS: std::cell::RefCell<Vec<Vec<[f64; 4]>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Computes every metric from a log (the same arithmetic as the streaming `MetricsAccumulator`).
pub fn compute(log: &FlightLog, cfg: &MetricsConfig) -> Metrics {
    let mut acc = MetricsAccumulator::new(cfg, log.control_period_s, log.samples.len());
    for s in &log.samples {
        acc.push(s);
    }
    acc.finish()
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

    /// `compute` (the streaming accumulator) against plain loops over a rigid-body flight's log,
    /// bit for bit: the windows' integrals (their trapezoids computed once for both windows),
    /// the spectra of the inputs (kept as rows, read as columns), the rotors' energy. Fails if a
    /// window adds a trapezoid it should not or a column is read from another input (the order
    /// of the rotors' sum is below what an integral of 3,000 samples resolves:
    /// `rotor_power_is_the_iterators_sum`).
    #[test]
    fn the_accumulator_is_the_plain_loops_bit_for_bit() {
        let mut sc = crate::Scenario::paper_default();
        sc.plant.model = crate::scenario::PlantKind::RigidBody;
        sc.duration_s = 3.0;
        sc.metrics.settle_time_s = 1.2;
        sc.disturbance = crate::disturbance::Disturbance::paper();
        let r = crate::fly_scenario(&sc).unwrap();
        let (log, cfg) = (&r.flight.log, crate::run::metrics_config(&sc));
        let m = compute(log, &cfg);
        let s = &log.samples;
        let e_abs = |x: &Sample| {
            [
                (x.state.position_m[0] - x.reference.pos[0][0]).abs(),
                (x.state.position_m[1] - x.reference.pos[0][1]).abs(),
                (x.state.position_m[2] - x.reference.pos[0][2]).abs(),
                wrap_pi(x.state.euler_rad[2] - x.reference.yaw[0]).abs(),
            ]
        };
        let channels = [m.tracking.x, m.tracking.y, m.tracking.z, m.tracking.psi];
        for (c, got) in channels.iter().enumerate() {
            for (from, got) in [(f64::NEG_INFINITY, got.whole), (cfg.settle_time_s, got.after_settle)] {
                let (mut iae, mut ise, mut itae) = (0.0, 0.0, 0.0);
                for k in 1..s.len() {
                    let (tp, t) = (s[k - 1].t, s[k].t);
                    if tp + 1e-12 >= from {
                        let (a, b) = (e_abs(&s[k - 1])[c], e_abs(&s[k])[c]);
                        iae += 0.5 * (t - tp) * (a + b);
                        ise += 0.5 * (t - tp) * (a * a + b * b);
                        itae += 0.5 * (t - tp) * (tp * a + t * b);
                    }
                }
                assert_eq!(
                    [got.iae, got.ise, got.itae].map(f64::to_bits),
                    [iae, ise, itae].map(f64::to_bits),
                    "channel {c} from {from}"
                );
            }
        }
        let inputs = [m.inputs.thrust, m.inputs.tau_phi, m.inputs.tau_theta, m.inputs.tau_psi];
        for (c, got) in inputs.iter().enumerate() {
            let column: Vec<f64> = s.iter().map(|x| x.command.as_array()[c]).collect();
            let want = high_freq_power_share(&column, log.control_period_s, cfg.hf_cutoff_hz);
            assert_eq!(got.high_freq_power_share.to_bits(), want.to_bits(), "input {c}");
        }
        let km = cfg.rotor_torque_constant.unwrap();
        let power = |x: &Sample| x.rotor_speeds_radps.unwrap().iter().map(|w| km * w.powi(3)).sum::<f64>();
        let mut energy = 0.0;
        for k in 1..s.len() {
            energy += 0.5 * (s[k].t - s[k - 1].t) * (power(&s[k - 1]) + power(&s[k]));
        }
        assert_eq!(m.rotor_energy_j.map(f64::to_bits), Some(energy.to_bits()));
        assert!(m.inputs.tau_theta.high_freq_power_share > 0.0 && energy > 0.0, "a flight with work in it");
    }

    /// The rotors' power is the iterator's sum over the rotors, bit for bit (signed zeros, NaN,
    /// infinities, speeds of every size; fails if the products are summed in another order).
    #[test]
    fn rotor_power_is_the_iterators_sum() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let special = [0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-300, 1e300];
        for k in 0..100_000 {
            let w: [f64; 4] = std::array::from_fn(|_| match rng.random_range(0..10) {
                0 => special[rng.random_range(0..special.len())],
                _ => rng.random_range(0.0..900.0) * 10f64.powi(rng.random_range(-3..3)),
            });
            let km = if k % 7 == 0 { -1.3e-7 } else { 1.7e-7 };
            let want: f64 = w.iter().map(|w| km * w.powi(3)).sum();
            assert_eq!(rotor_power(km, &w).to_bits(), want.to_bits(), "{w:?}");
        }
    }

    #[test]
    fn power_share_matches_a_naive_dft() {
        let (n, dt, cut) = (300usize, 1e-3, 120.0);
        let x: Vec<f64> = (0..n).map(|k| ((k * 7 % 11) as f64).sin() + 0.3 * (k as f64 * 0.9).cos()).collect();
        let mean = x.iter().sum::<f64>() / n as f64;
        let m = n.next_power_of_two();
        let (mut total, mut high) = (0.0, 0.0);
        for f in 1..=m / 2 {
            let (mut a, mut b) = (0.0, 0.0);
            for (k, v) in x.iter().enumerate() {
                let ang = -2.0 * std::f64::consts::PI * (f * k) as f64 / m as f64;
                a += (v - mean) * ang.cos();
                b += (v - mean) * ang.sin();
            }
            total += a * a + b * b;
            if f as f64 / (m as f64 * dt) > cut {
                high += a * a + b * b;
            }
        }
        let share = high_freq_power_share(&x, dt, cut);
        assert!((share - high / total).abs() < 1e-12, "{share} vs {}", high / total);
    }

    #[test]
    fn power_share_splits_tones() {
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
