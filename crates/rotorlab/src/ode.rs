//! Fixed-step RK4 and adaptive Dormand-Prince 5(4) on fixed-size arrays, allocation-free.
//!
//! The command is held constant over one call (`advance` from t0 to t1): the sampled control loop
//! calls it once per control period. Dormand-Prince carries its step size across calls, as ode45
//! does across the output points of one integration.

use crate::error::FieldError;
use crate::lanes::Real;
use serde::{Deserialize, Serialize};

/// Which integrator, with its settings. Scenario key `[solver]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum SolverConfig {
    /// Classical fixed-step Runge-Kutta 4; the interval is cut into ceil(dt / step_s) equal steps.
    Rk4 {
        /// Largest step, s.
        step_s: f64,
    },
    /// Dormand-Prince 5(4) with ode45's error control (mixed error per component
    /// `atol + rtol max(|y|, |y_new|)`, RMS norm as in Hairer-Norsett-Wanner).
    Dopri5 {
        /// Relative tolerance (default 1e-6).
        #[serde(default = "default_rtol")]
        rtol: f64,
        /// Absolute tolerance (default 1e-9).
        #[serde(default = "default_atol")]
        atol: f64,
        /// Largest step, s (0 means unbounded).
        #[serde(default)]
        max_step_s: f64,
    },
}

fn default_rtol() -> f64 {
    1e-6
}
fn default_atol() -> f64 {
    1e-9
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig::Rk4 { step_s: 1e-3 }
    }
}

impl SolverConfig {
    /// Checks the settings; the error names the field (relative to `[solver]`).
    pub fn validate(&self) -> Result<(), FieldError> {
        match *self {
            SolverConfig::Rk4 { step_s } => {
                if !(step_s.is_finite() && step_s > 0.0) {
                    return Err(FieldError::new("step_s", format!("{step_s} must be a positive number of seconds")));
                }
            }
            SolverConfig::Dopri5 { rtol, atol, max_step_s } => {
                // Below these the step would shrink to the rounding of t and the work grow without bound.
                if !(rtol.is_finite() && (1e-13..1.0).contains(&rtol)) {
                    return Err(FieldError::new("rtol", format!("{rtol} must lie in [1e-13, 1)")));
                }
                if !(atol.is_finite() && atol >= 1e-15) {
                    return Err(FieldError::new("atol", format!("{atol} must be at least 1e-15")));
                }
                if !(max_step_s.is_finite() && max_step_s >= 0.0) {
                    return Err(FieldError::new("max_step_s", format!("{max_step_s} must be >= 0")));
                }
            }
        }
        Ok(())
    }
}

impl SolverConfig {
    /// Whether flights on these two solvers can be integrated side by side in lanes: both RK4
    /// with one step (Dormand-Prince's step sizes are each flight's own).
    pub fn lanes_with(&self, other: &SolverConfig) -> bool {
        match (self, other) {
            (SolverConfig::Rk4 { step_s: a }, SolverConfig::Rk4 { step_s: b }) => a.to_bits() == b.to_bits(),
            _ => false,
        }
    }
}

/// Counters for what the integrator did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected adaptive steps.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub evaluations: u64,
}

/// An integrator with its carried state (the Dormand-Prince step size).
#[derive(Debug, Clone)]
pub struct Solver {
    /// Method and settings.
    pub config: SolverConfig,
    /// Step size proposed by the last accepted Dormand-Prince step, s.
    h_next: Option<f64>,
    /// What it has done so far.
    pub stats: SolverStats,
}

/// The reason an integration could not finish.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolverFailure {
    /// The adaptive step fell below the floating-point resolution of t.
    StepTooSmall {
        /// Time at which it failed, s.
        t: f64,
    },
    /// A non-finite state or derivative.
    NonFinite {
        /// Time at which it failed, s.
        t: f64,
    },
    /// More than `MAX_ATTEMPTS_PER_INTERVAL` adaptive steps in one control period.
    TooManySteps {
        /// Time at which it failed, s.
        t: f64,
    },
}

/// The most adaptive step attempts in one call of `advance` (one control period).
pub const MAX_ATTEMPTS_PER_INTERVAL: u64 = 1_000_000;

/// How many RK4 steps of at most `step_s` cut [t0, t1]: ceil((t1 - t0) / step_s - 1e-9), at least
/// one. The usual case, one step a control period, skips the `ceil`, a libm call on the x86-64
/// baseline (the same number: any quotient up to 1 gives one step).
#[inline]
fn rk4_steps(t0: f64, t1: f64, step_s: f64) -> u64 {
    let q = (t1 - t0) / step_s - 1e-9;
    if q <= 1.0 {
        1
    } else {
        q.ceil().max(1.0) as u64
    }
}

// Always inlined: called out of line (it was, for N = 12 and 17) it cost about a tenth of a step.
// Generic over `Real`: the same sums on one vehicle (f64) or several in lanes.
#[inline(always)]
fn axpy<T: Real, const N: usize>(out: &mut [T; N], x: &[T; N], terms: &[(f64, &[T; N])]) {
    for i in 0..N {
        let mut acc = x[i];
        for (c, k) in terms {
            acc += T::splat(*c) * k[i];
        }
        out[i] = acc;
    }
}

impl Solver {
    /// An integrator with no step history and zero counters.
    pub fn new(config: SolverConfig) -> Self {
        Self { config, h_next: None, stats: SolverStats::default() }
    }

    /// Integrates x' = f(t, x) from t0 to t1 in place. `post` is applied after every accepted step
    /// (the rigid body renormalises its quaternion there).
    pub fn advance<const N: usize>(
        &mut self,
        f: &mut impl Rhs<f64, N>,
        post: &mut impl FnMut(&mut [f64; N]),
        t0: f64,
        t1: f64,
        x: &mut [f64; N],
    ) -> Result<(), SolverFailure> {
        match self.config {
            SolverConfig::Rk4 { step_s } => {
                let n = rk4_steps(t0, t1, step_s);
                let h = (t1 - t0) / n as f64;
                for i in 0..n {
                    let t = t0 + i as f64 * h;
                    rk4_step(f, t, h, x);
                    post(x);
                    self.stats.steps += 1;
                    self.stats.evaluations += 4;
                    if x.iter().any(|v| !v.is_finite()) {
                        return Err(SolverFailure::NonFinite { t: t + h });
                    }
                }
                Ok(())
            }
            SolverConfig::Dopri5 { rtol, atol, max_step_s } => {
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the CPU has AVX, checked on the line above.
                    return unsafe { self.dopri5_avx(f, post, t0, t1, x, rtol, atol, max_step_s) };
                }
                self.dopri5(f, post, t0, t1, x, rtol, atol, max_step_s)
            }
        }
    }

    /// `dopri5` compiled for AVX: its stages' sums and error estimate four components to an
    /// instruction (the same IEEE operations, so the same numbers; `f` and `post` run as they are
    /// compiled). RK4, whose sums are a smaller part of a step, measured 3-7 % slower compiled
    /// so (docs/performance.md, eleventh pass) and is not.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn dopri5_avx<const N: usize>(
        &mut self,
        f: &mut impl Rhs<f64, N>,
        post: &mut impl FnMut(&mut [f64; N]),
        t0: f64,
        t1: f64,
        x: &mut [f64; N],
        rtol: f64,
        atol: f64,
        max_step_s: f64,
    ) -> Result<(), SolverFailure> {
        self.dopri5(f, post, t0, t1, x, rtol, atol, max_step_s)
    }

    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn dopri5<const N: usize>(
        &mut self,
        f: &mut impl Rhs<f64, N>,
        post: &mut impl FnMut(&mut [f64; N]),
        t0: f64,
        t1: f64,
        x: &mut [f64; N],
        rtol: f64,
        atol: f64,
        max_step_s: f64,
    ) -> Result<(), SolverFailure> {
        // Dormand & Prince (1980) coefficients, as in Hairer-Norsett-Wanner's DOPRI5.
        const C2: f64 = 1.0 / 5.0;
        const C3: f64 = 3.0 / 10.0;
        const C4: f64 = 4.0 / 5.0;
        const C5: f64 = 8.0 / 9.0;
        const A21: f64 = 1.0 / 5.0;
        const A31: f64 = 3.0 / 40.0;
        const A32: f64 = 9.0 / 40.0;
        const A41: f64 = 44.0 / 45.0;
        const A42: f64 = -56.0 / 15.0;
        const A43: f64 = 32.0 / 9.0;
        const A51: f64 = 19372.0 / 6561.0;
        const A52: f64 = -25360.0 / 2187.0;
        const A53: f64 = 64448.0 / 6561.0;
        const A54: f64 = -212.0 / 729.0;
        const A61: f64 = 9017.0 / 3168.0;
        const A62: f64 = -355.0 / 33.0;
        const A63: f64 = 46732.0 / 5247.0;
        const A64: f64 = 49.0 / 176.0;
        const A65: f64 = -5103.0 / 18656.0;
        const A71: f64 = 35.0 / 384.0;
        const A73: f64 = 500.0 / 1113.0;
        const A74: f64 = 125.0 / 192.0;
        const A75: f64 = -2187.0 / 6784.0;
        const A76: f64 = 11.0 / 84.0;
        // Error coefficients: 5th-order minus 4th-order weights.
        const E1: f64 = 71.0 / 57600.0;
        const E3: f64 = -71.0 / 16695.0;
        const E4: f64 = 71.0 / 1920.0;
        const E5: f64 = -17253.0 / 339200.0;
        const E6: f64 = 22.0 / 525.0;
        const E7: f64 = -1.0 / 40.0;

        let span = t1 - t0;
        if span <= 0.0 {
            return Ok(());
        }
        let hmax = if max_step_s > 0.0 { max_step_s } else { f64::INFINITY };
        let mut h = self.h_next.unwrap_or((span / 10.0).min(1e-3)).min(hmax);
        let mut t = t0;
        let mut k1 = [0.0; N];
        let mut k2 = [0.0; N];
        let mut k3 = [0.0; N];
        let mut k4 = [0.0; N];
        let mut k5 = [0.0; N];
        let mut k6 = [0.0; N];
        let mut k7 = [0.0; N];
        let mut y = [0.0; N];
        let mut ynew = [0.0; N];
        f.eval(t, x, &mut k1);
        self.stats.evaluations += 1;
        let mut attempts = 0u64;
        loop {
            attempts += 1;
            if attempts > MAX_ATTEMPTS_PER_INTERVAL {
                return Err(SolverFailure::TooManySteps { t });
            }
            let remaining = t1 - t;
            if remaining <= 1e-14 * t1.abs().max(1.0) {
                break;
            }
            // Take the last step exactly onto t1, keep the proposed h for the next call.
            let last = h >= remaining;
            let hs = if last { remaining } else { h };
            if hs <= 1e-14 * t.abs().max(1.0) {
                return Err(SolverFailure::StepTooSmall { t });
            }
            axpy(&mut y, x, &[(hs * A21, &k1)]);
            f.eval(t + C2 * hs, &y, &mut k2);
            axpy(&mut y, x, &[(hs * A31, &k1), (hs * A32, &k2)]);
            f.eval(t + C3 * hs, &y, &mut k3);
            axpy(&mut y, x, &[(hs * A41, &k1), (hs * A42, &k2), (hs * A43, &k3)]);
            f.eval(t + C4 * hs, &y, &mut k4);
            axpy(&mut y, x, &[(hs * A51, &k1), (hs * A52, &k2), (hs * A53, &k3), (hs * A54, &k4)]);
            f.eval(t + C5 * hs, &y, &mut k5);
            axpy(&mut y, x, &[(hs * A61, &k1), (hs * A62, &k2), (hs * A63, &k3), (hs * A64, &k4), (hs * A65, &k5)]);
            f.eval(t + hs, &y, &mut k6);
            axpy(&mut ynew, x, &[(hs * A71, &k1), (hs * A73, &k3), (hs * A74, &k4), (hs * A75, &k5), (hs * A76, &k6)]);
            f.eval(t + hs, &ynew, &mut k7);
            self.stats.evaluations += 6;
            // The scaled errors component by component (a loop the compiler vectorises), then
            // their squares summed in order (the same numbers as one loop doing both).
            let mut scaled = [0.0; N];
            for i in 0..N {
                let e = hs * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
                let sc = atol + rtol * x[i].abs().max(ynew[i].abs());
                scaled[i] = e / sc;
            }
            let mut err2 = 0.0;
            for q in scaled {
                err2 += q * q;
            }
            let err = (err2 / N as f64).sqrt();
            if !err.is_finite() {
                // Shrink hard on a non-finite trial; give up only when h underflows.
                h = hs * 0.1;
                self.stats.rejected += 1;
                if h < 1e-14 * t.abs().max(1.0) {
                    return Err(SolverFailure::NonFinite { t });
                }
                continue;
            }
            // Step-size controller: safety 0.9, factor bounded to [0.2, 5] (ode45 uses similar bounds).
            let fac = || if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
            if err <= 1.0 {
                t = if last { t1 } else { t + hs };
                *x = ynew;
                post(x);
                self.stats.steps += 1;
                // FSAL: k7 is f(t_new, x_new) only if post() left x alone; where it changed x
                // (a renormalised quaternion, a clamped rotor speed) the reused stage would be
                // stale, so the first stage of the next step is evaluated afresh. Not after the
                // interval's last step: the next call starts from a new command and evaluates its
                // own first stage (on the rigid body this was an eighth evaluation every period,
                // thrown away).
                if !last {
                    if x.iter().zip(&ynew).all(|(a, b)| a.to_bits() == b.to_bits()) {
                        k1 = k7;
                    } else {
                        f.eval(t, x, &mut k1);
                        self.stats.evaluations += 1;
                    }
                }
                // A truncated last step says little about the natural step: keep the larger. Where
                // even the largest factor could not make it larger (a step cut short to the end of
                // a control period well inside the natural step: every period of a smooth flight),
                // the `powf` is skipped; the result is the same.
                let kept = h.min(hmax);
                h = if last && hs * 5.0 <= kept {
                    kept
                } else {
                    let proposed = (hs * fac()).min(hmax);
                    if last {
                        proposed.max(kept)
                    } else {
                        proposed
                    }
                };
                if last {
                    break;
                }
            } else {
                self.stats.rejected += 1;
                h = hs * fac().min(1.0);
            }
        }
        self.h_next = Some(h);
        Ok(())
    }
}

/// The right-hand side of x' = f(t, x): any closure, or a type whose `eval` is
/// `#[inline(always)]` where the closure would not be inlined (a closure's body is compiled for
/// the function it is written in: the rigid body's lanes need theirs inlined into the function
/// compiled for AVX).
pub trait Rhs<T, const N: usize> {
    /// Writes f(t, x) into `dx`.
    fn eval(&mut self, t: f64, x: &[T; N], dx: &mut [T; N]);

    /// Whether `value` builds its array itself (RK4 then takes it; else it hands `eval` an
    /// array of zeros).
    const BUILDS_VALUE: bool = false;

    /// f(t, x) as a new array: `eval` written over zeros. A type that builds every element
    /// itself overrides it (and sets `BUILDS_VALUE`), and no zeros are stored first (the RK4
    /// stages' arrays were zeroed by three `memset` calls a step of a rigid-body group: the
    /// optimiser cannot see through a derivative that long that every element is written).
    #[inline(always)]
    fn value(&mut self, t: f64, x: &[T; N]) -> [T; N]
    where
        T: Real,
    {
        let mut dx = [T::splat(0.0); N];
        self.eval(t, x, &mut dx);
        dx
    }
}

impl<T, const N: usize, F: FnMut(f64, &[T; N], &mut [T; N])> Rhs<T, N> for F {
    #[inline(always)]
    fn eval(&mut self, t: f64, x: &[T; N], dx: &mut [T; N]) {
        self(t, x, dx)
    }
}

/// One classical RK4 step of size h, on one state (`T = f64`) or on several flights' states in
/// lanes (`T = Lanes<L>`, each lane the scalar step's numbers bit for bit).
#[inline(always)]
pub fn rk4_step<T: Real, const N: usize, F: Rhs<T, N>>(f: &mut F, t: f64, h: f64, x: &mut [T; N]) {
    // A stage's k, in place: built by `value` where the right-hand side builds it, else
    // `eval` into zeros (a value returned by an out-of-line closure was copied once more).
    macro_rules! stage {
        ($k:ident, $t:expr, $x:expr) => {
            if F::BUILDS_VALUE {
                $k = f.value($t, $x);
            } else {
                $k = [T::splat(0.0); N];
                f.eval($t, $x, &mut $k);
            }
        };
    }
    let (mut k1, mut k2, mut k3, mut k4);
    let mut y = [T::splat(0.0); N];
    stage!(k1, t, x);
    axpy(&mut y, x, &[(0.5 * h, &k1)]);
    stage!(k2, t + 0.5 * h, &y);
    axpy(&mut y, x, &[(0.5 * h, &k2)]);
    stage!(k3, t + 0.5 * h, &y);
    axpy(&mut y, x, &[(h, &k3)]);
    stage!(k4, t + h, &y);
    let (h6, two) = (T::splat(h / 6.0), T::splat(2.0));
    for i in 0..N {
        x[i] += h6 * (k1[i] + two * k2[i] + two * k3[i] + k4[i]);
    }
}

/// `Solver::advance`'s RK4 on L states side by side in lanes (`crate::lanes`): [t0, t1] cut as
/// it cuts it into steps of at most `step_s`, `post` after each step, and each lane with
/// `active[l]` counted in `stats[l]` as its own `advance` counts it, its first non-finite state
/// its failure (later steps of that lane are computed and not counted: its flight ends there).
/// The lanes whose `active` is false are neither counted nor fail.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn rk4_lanes<V: crate::lanes::Lane<L>, const L: usize, const N: usize>(
    f: &mut impl Rhs<V, N>,
    mut post: impl FnMut(&mut [V; N]),
    x: &mut [V; N],
    t0: f64,
    t1: f64,
    step_s: f64,
    active: [bool; L],
    stats: [&mut SolverStats; L],
) -> [Result<(), SolverFailure>; L] {
    // As `Solver::advance` cuts the interval.
    let n = rk4_steps(t0, t1, step_s);
    let h = (t1 - t0) / n as f64;
    let mut out = [Ok(()); L];
    let mut running = active;
    for i in 0..n {
        let t = t0 + i as f64 * h;
        rk4_step(f, t, h, x);
        post(x);
        // x * 0 is 0 for a finite x, NaN otherwise: one sum per lane says whether all are finite.
        let mut zero_if_finite = V::splat(0.0);
        for v in x.iter() {
            zero_if_finite += *v * V::splat(0.0);
        }
        let finite = zero_if_finite.to_lanes();
        for l in 0..L {
            if !running[l] {
                continue;
            }
            stats[l].steps += 1;
            stats[l].evaluations += 4;
            if finite[l] != 0.0 || finite[l].is_nan() {
                out[l] = Err(SolverFailure::NonFinite { t: t + h });
                running[l] = false;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_steps_is_its_formula() {
        let formula = |t0: f64, t1: f64, h: f64| ((t1 - t0) / h - 1e-9).ceil().max(1.0) as u64;
        for (t0, t1, h) in [
            (0.0, 1e-3, 1e-3),
            (0.7, 0.701, 1e-3),
            (99.999, 100.0, 1e-3),
            (0.0, 0.01, 1e-3),
            (0.0, 0.01, 2.5e-4),
            (0.0, 1e-3, 1e-2),
            (1.0, 1.0, 1e-3),
            (0.0, 1e-3 * (1.0 + 1e-12), 1e-3),
            (0.0, 1e-3 * (1.0 + 1e-6), 1e-3),
            (0.0, f64::NAN, 1e-3),
        ] {
            assert_eq!(rk4_steps(t0, t1, h), formula(t0, t1, h), "{t0} {t1} {h}");
        }
        for k in 0..100_000 {
            let t0 = k as f64 * 1e-3;
            assert_eq!(rk4_steps(t0, t0 + 1e-3, 1e-3), 1);
            assert_eq!(rk4_steps(t0, (k + 1) as f64 * 1e-2, 1e-3), formula(t0, (k + 1) as f64 * 1e-2, 1e-3));
        }
    }

    // Oracle: y' = -y + sin(t), y(0) = 1 has y = 1.5 e^-t + (sin t - cos t)/2.
    fn exact(t: f64) -> f64 {
        1.5 * (-t).exp() + 0.5 * (t.sin() - t.cos())
    }
    fn rhs(t: f64, x: &[f64; 1], dx: &mut [f64; 1]) {
        dx[0] = -x[0] + t.sin();
    }

    fn rk4_error(h: f64) -> f64 {
        let mut s = Solver::new(SolverConfig::Rk4 { step_s: h });
        let mut x = [1.0];
        s.advance(&mut rhs, &mut |_| {}, 0.0, 5.0, &mut x).unwrap();
        (x[0] - exact(5.0)).abs()
    }

    #[test]
    fn rk4_is_fourth_order() {
        let e1 = rk4_error(0.1);
        let e2 = rk4_error(0.05);
        let ratio = e1 / e2;
        assert!((14.0..18.0).contains(&ratio), "error ratio {ratio}, expected ~16");
    }

    #[test]
    fn dopri5_meets_tolerance_across_many_sample_intervals() {
        for &rtol in &[1e-4, 1e-6, 1e-8] {
            let mut s = Solver::new(SolverConfig::Dopri5 { rtol, atol: rtol * 1e-3, max_step_s: 0.0 });
            let mut x = [1.0];
            let mut worst: f64 = 0.0;
            // Sampled like the control loop: 0.1 s intervals, step size carried across.
            for k in 0..100 {
                let (t0, t1) = (k as f64 * 0.1, (k + 1) as f64 * 0.1);
                s.advance(&mut rhs, &mut |_| {}, t0, t1, &mut x).unwrap();
                worst = worst.max((x[0] - exact(t1)).abs());
            }
            assert!(worst < 20.0 * rtol, "rtol {rtol}: global error {worst}");
            assert!(s.stats.steps >= 100);
        }
    }

    #[test]
    fn dopri5_ends_exactly_on_the_interval_end() {
        // Linear growth x' = 1: any endpoint mistake shows as an error in x.
        let mut s = Solver::new(SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 });
        let mut x = [0.0];
        let mut t = 0.0;
        for _ in 0..1000 {
            s.advance(&mut |_t, _x: &[f64; 1], dx: &mut [f64; 1]| dx[0] = 1.0, &mut |_| {}, t, t + 0.0137, &mut x)
                .unwrap();
            t += 0.0137;
        }
        assert!((x[0] - t).abs() < 1e-12, "{} vs {}", x[0], t);
    }

    #[test]
    fn validation_names_fields() {
        assert_eq!(SolverConfig::Rk4 { step_s: 0.0 }.validate().unwrap_err().key, "step_s");
        assert_eq!(
            SolverConfig::Dopri5 { rtol: -1.0, atol: 1e-9, max_step_s: 0.0 }.validate().unwrap_err().key,
            "rtol"
        );
    }

    #[test]
    fn dopri5_spends_seven_evaluations_on_an_interval_of_one_step_even_when_post_changes_the_state() {
        // A post() that moves the state (as the rigid body's renormalisation does) once made the
        // solver evaluate a first stage for a next step that the interval did not have.
        let mut s = Solver::new(SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.0 });
        let mut x = [1.0, 0.5];
        let mut f = |_t: f64, x: &[f64; 2], dx: &mut [f64; 2]| *dx = [-x[1], x[0]];
        let mut post = |x: &mut [f64; 2]| {
            let n = (x[0] * x[0] + x[1] * x[1]).sqrt();
            *x = x.map(|v| v / n);
        };
        for k in 0..50 {
            let (t0, t1) = (k as f64 * 1e-3, (k + 1) as f64 * 1e-3);
            let before = s.stats;
            s.advance(&mut f, &mut post, t0, t1, &mut x).unwrap();
            let (steps, evaluations) = (s.stats.steps - before.steps, s.stats.evaluations - before.evaluations);
            // The first stage, six a step, and a fresh first stage between steps (post moved x).
            assert_eq!(evaluations, 1 + 6 * steps + (steps - 1), "interval {k}: {steps} steps");
            if k >= 10 {
                assert_eq!(steps, 1, "interval {k}: the step has grown past the interval");
            }
        }
    }

    /// The solver compiled for AVX gives the baseline build's numbers bit for bit (no fused
    /// multiply-add, no reordering: the same IEEE operations four at a time).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn dopri5_for_avx_is_the_baseline_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let mut f = |t: f64, x: &[f64; 13], dx: &mut [f64; 13]| {
            for i in 0..13 {
                dx[i] =
                    -0.3 * x[i] + (t * (i as f64 + 1.0)).sin() * x[(i + 5) % 13] + 0.1 * x[(i + 1) % 13].abs().sqrt();
            }
        };
        let cfg = SolverConfig::Dopri5 { rtol: 1e-7, atol: 1e-10, max_step_s: 0.0 };
        let (mut a, mut b) = (Solver::new(cfg), Solver::new(cfg));
        let (mut xa, mut xb) = ([0.7; 13], [0.7; 13]);
        for k in 0..300 {
            let (t0, t1) = (k as f64 * 0.01, (k + 1) as f64 * 0.01);
            a.dopri5(&mut f, &mut |_| {}, t0, t1, &mut xa, 1e-7, 1e-10, 0.0).unwrap();
            // SAFETY: AVX checked at the top.
            unsafe { b.dopri5_avx(&mut f, &mut |_| {}, t0, t1, &mut xb, 1e-7, 1e-10, 0.0) }.unwrap();
            assert_eq!(xa.map(f64::to_bits), xb.map(f64::to_bits), "interval {k}");
        }
        assert_eq!((a.stats.steps, a.stats.rejected), (b.stats.steps, b.stats.rejected));
        assert!(a.stats.steps > 300, "the intervals took several steps: {}", a.stats.steps);
    }

    #[test]
    fn dopri5_re_evaluates_the_first_stage_after_post_changes_the_state() {
        // x' = -x with post() clamping x to [0.5, 1]: once clamped at 0.5 the true derivative
        // there is -0.5. A stale FSAL stage would carry the unclamped state's derivative.
        let mut seen = Vec::new();
        let mut s = Solver::new(SolverConfig::Dopri5 { rtol: 1e-6, atol: 1e-9, max_step_s: 0.01 });
        let mut x = [1.0];
        let mut f = |_t: f64, x: &[f64; 1], dx: &mut [f64; 1]| {
            seen.push(x[0]);
            dx[0] = -x[0];
        };
        s.advance(&mut f, &mut |x: &mut [f64; 1]| x[0] = x[0].clamp(0.5, 1.0), 0.0, 2.0, &mut x).unwrap();
        assert_eq!(x[0], 0.5);
        // Every first stage after the clamp engaged was evaluated at exactly the clamped state.
        let evaluated_at_clamp = seen.iter().filter(|v| **v == 0.5).count();
        assert!(evaluated_at_clamp >= 10, "first stages at the clamped state: {evaluated_at_clamp}");
        // (With the stage reused, no evaluation would ever see exactly 0.5: the reused stage is
        // f of the unclamped ynew < 0.5, and every later stage state is x + h (...) != 0.5.)
    }
}
