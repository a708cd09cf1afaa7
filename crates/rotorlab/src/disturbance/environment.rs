//! One flight's disturbance runtime: random streams, turbulence filter states, the measurement
//! delay line and the events in force. It hands the plant physical loads (`plant::Loads`), the
//! controller a measured state (`measure`) and the actuators a limited command (`saturate`).
//! Events (payload, rotor loss) take effect at the first control sample at or after their time;
//! turbulence is held over each period.

use super::{wind, Disturbance, WindConfig};
use crate::plant::{Loads, Payload};
use crate::state::{Command, VehicleState};
use crate::trig::SinCosFollow;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::cell::Cell;
use std::collections::VecDeque;

/// One flight's disturbance runtime.
#[derive(Debug, Clone)]
pub struct Environment {
    cfg: Disturbance,
    rng: ChaCha8Rng,
    dryden: Vec<wind::Dryden>,
    delay: VecDeque<VehicleState>,
    delay_samples: usize,
    /// State of the current control period (set by `begin_sample`).
    payload_now: Payload,
    rotors_now: [f64; 4],
    /// The sine entries' accelerations at the last time asked: a function of t, and an RK4
    /// step's last stage is the next step's first (t0 + (t1 - t0) is t1 exactly), so one sine in
    /// three a step is a lookup.
    accel_memo: Cell<(f64, [f64; 4])>,
    /// Each sine entry's libm base (`trig::SinCosFollow`): its argument moves frequency x h/2
    /// between stages, so the sine comes from the series around a base libm was asked for at an
    /// earlier stage. What `Disturbance::channel_accel` gives, within rounding.
    sine_trig: Vec<Cell<SinCosFollow>>,
    /// Each sine entry's `SineDisturbance::channel_counts`.
    sine_counts: Vec<[u8; 4]>,
}

impl Environment {
    /// One flight's runtime for `cfg`, its random streams seeded from `cfg.seed`.
    pub fn new(cfg: &Disturbance, control_period_s: f64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let dryden = cfg
            .wind
            .iter()
            .filter_map(|w| match w {
                WindConfig::Dryden { mean_mps, w20_mps, altitude_m, start_s } => {
                    Some(wind::Dryden::new(*mean_mps, *w20_mps, *altitude_m, *start_s, control_period_s, &mut rng))
                }
                _ => None,
            })
            .collect();
        let delay_samples = cfg.sensing.map(|s| (s.delay_s / control_period_s).round() as usize).unwrap_or(0);
        let mut env = Self {
            cfg: cfg.clone(),
            rng,
            dryden,
            delay: VecDeque::with_capacity(delay_samples + 1),
            delay_samples,
            payload_now: Payload::default(),
            rotors_now: [1.0; 4],
            accel_memo: Cell::new((f64::NAN, [0.0; 4])),
            sine_trig: vec![Cell::new(SinCosFollow::default()); cfg.sine.len()],
            sine_counts: cfg.sine.iter().map(|s| s.channel_counts()).collect(),
        };
        env.begin_sample(0.0);
        env
    }

    /// The description this runtime was built from.
    pub fn config(&self) -> &Disturbance {
        &self.cfg
    }

    /// Called once per control sample before the plant advances from t: steps the turbulence and
    /// settles the events.
    pub fn begin_sample(&mut self, t: f64) {
        for d in &mut self.dryden {
            d.step(t, &mut self.rng);
        }
        let mut p = Payload::default();
        for c in self.cfg.payload.iter().filter(|c| t + 1e-12 >= c.time_s) {
            p.mass_scale += c.mass_fraction;
            p.inertia_scale += c.inertia_fraction.unwrap_or(c.mass_fraction);
            for i in 0..3 {
                p.com_offset_m[i] += c.com_offset_m[i];
            }
        }
        self.payload_now = p;
        let mut r = [1.0; 4];
        for l in self.cfg.rotor_loss.iter().filter(|l| t + 1e-12 >= l.time_s) {
            r[l.rotor - 1] *= l.effectiveness;
        }
        self.rotors_now = r;
    }

    /// The state to show the controller for the true state at this sample: `truth` itself
    /// where the scenario has no `sensing` (`measure` is then the identity), else `measure`'s
    /// report written into `scratch`. (A copy returned by value was read back wide at once over
    /// its narrow stores: a stalled store forward every sample.)
    #[inline]
    pub fn measured<'a>(&mut self, truth: &'a VehicleState, scratch: &'a mut VehicleState) -> &'a VehicleState {
        if self.cfg.sensing.is_none() {
            return truth;
        }
        *scratch = self.measure(truth);
        scratch
    }

    /// What the sensors report for the true state at this sample (noise, bias, delay). Only the
    /// controller sees it; the plant keeps the truth.
    pub fn measure(&mut self, truth: &VehicleState) -> VehicleState {
        let Some(s) = self.cfg.sensing else { return *truth };
        let mut m = *truth;
        let mut n = |sd: f64| if sd > 0.0 { sd * self.rng.sample::<f64, _>(StandardNormal) } else { 0.0 };
        for i in 0..3 {
            m.position_m[i] += s.position_bias_m[i] + n(s.position_noise_m);
            m.velocity_mps[i] += n(s.velocity_noise_mps);
            m.euler_rad[i] += s.attitude_bias_rad[i] + n(s.attitude_noise_rad);
            m.euler_rate_radps[i] += n(s.rate_noise_radps);
        }
        if self.delay_samples == 0 {
            return m;
        }
        self.delay.push_back(m);
        if self.delay.len() > self.delay_samples + 1 {
            self.delay.pop_front();
        }
        // Until the line fills, the oldest measurement (the first) stands in.
        *self.delay.front().unwrap_or(&m)
    }

    /// The command after the actuator limits.
    pub fn saturate(&self, c: Command) -> Command {
        match self.cfg.actuation {
            None => c,
            Some(a) => a.apply(c),
        }
    }
}

impl Loads for Environment {
    /// Deterministic entries plus the held turbulence.
    #[inline]
    fn wind_mps(&self, t: f64) -> [f64; 3] {
        let mut w = [0.0; 3];
        let parts = self.cfg.wind.iter().map(|c| c.deterministic(t)).chain(self.dryden.iter().map(|d| d.held));
        for p in parts {
            for (wi, pi) in w.iter_mut().zip(p) {
                *wi += pi;
            }
        }
        w
    }

    fn has_wind(&self) -> bool {
        !self.cfg.wind.is_empty()
    }

    #[inline]
    fn external_accel(&self, t: f64) -> [f64; 4] {
        let (at, a) = self.accel_memo.get();
        if t == at {
            return a;
        }
        let mut a = [0.0; 4];
        for ((s, trig), counts) in self.cfg.sine.iter().zip(&self.sine_trig).zip(&self.sine_counts) {
            if let Some(arg) = s.argument_at(t) {
                let mut follow = trig.get();
                add_counted(s.amplitude * follow.at(arg).0, counts, &mut a);
                trig.set(follow);
            }
        }
        self.accel_memo.set((t, a));
        a
    }

    fn has_external_accel(&self) -> bool {
        !self.cfg.sine.is_empty()
    }

    fn payload(&self) -> Payload {
        self.payload_now
    }

    fn rotor_effectiveness(&self) -> [f64; 4] {
        self.rotors_now
    }
}

/// `SineDisturbance::add_value` from the entry's channel counts: v added `counts[c]` times to
/// a[c], in the same order (so the same sums), without a store indexed by channel. Those
/// narrow stores, read back at once as whole vectors by the caller, stalled (failed store
/// forwards: a third of this function's time, 7 % of the paper run).
#[inline(always)]
fn add_counted(v: f64, counts: &[u8; 4], a: &mut [f64; 4]) {
    let most = counts.iter().copied().max().unwrap_or(0);
    for rep in 0..most {
        for c in 0..4 {
            a[c] = if counts[c] > rep { a[c] + v } else { a[c] };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::sine::{Channel, SineDisturbance};

    /// Channels listed in any order, repeated or not: the counted adds are `add_value`'s sums
    /// bit for bit (fails if a repeat is added once, or the repeats' order changes).
    #[test]
    fn counted_adds_are_add_values() {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let all = [Channel::Z, Channel::Phi, Channel::Theta, Channel::Psi];
        for _ in 0..20_000 {
            let n = rng.random_range(1..7);
            let channels: Vec<Channel> = (0..n).map(|_| all[rng.random_range(0..4)]).collect();
            let s = SineDisturbance { channels, ..SineDisturbance::paper() };
            let start: [f64; 4] = std::array::from_fn(|_| rng.random_range(-3.0..3.0));
            let v = rng.random_range(-2.0..2.0) * 10f64.powi(rng.random_range(-17..1));
            let (mut want, mut got) = (start, start);
            s.add_value(v, &mut want);
            add_counted(v, &s.channel_counts(), &mut got);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{:?} v = {v:e}", s.channels);
        }
    }

    /// The stages of RK4 steps ask the sines at t, t + h/2 (twice) and t + h; the answers are
    /// `channel_accel`'s within rounding, outside an entry's window exactly its zero, and a
    /// time far from the last (a rebase) libm's own.
    #[test]
    fn the_stages_sines_are_channel_accels_within_rounding() {
        let mut d = Disturbance::paper();
        d.sine.push(SineDisturbance {
            channels: vec![Channel::Theta],
            amplitude: 2.0,
            frequency_radps: 7.0,
            phase_rad: 0.3,
            start_s: 5.0,
            end_s: Some(60.0),
        });
        let h = 1e-3;
        let env = Environment::new(&d, h);
        let (mut worst, mut exact) = (0.0f64, 0);
        for k in 0..100_000 {
            let t0 = k as f64 * h;
            for t in [t0, t0 + 0.5 * h, t0 + 0.5 * h, t0 + h] {
                let (got, want) = (env.external_accel(t), d.channel_accel(t));
                for c in 0..4 {
                    worst = worst.max((got[c] - want[c]).abs());
                }
                exact += usize::from(got == want);
            }
        }
        // Amplitudes up to 3.5 (two entries on theta): a few ulps of it (measured 8.9e-16; 238,126
        // of the 400,000 answers were the same bits).
        assert!(worst < 2.0e-15, "largest difference {worst:e}");
        assert!(worst > 0.0 && exact < 390_000, "the series were used ({exact} of 400,000 answers exact)");
        assert_eq!(env.external_accel(70.0)[2], d.channel_accel(70.0)[2]);
        assert_eq!(env.external_accel(1.0), d.channel_accel(1.0), "a jump back asks libm");
    }
}
