//! The paper's additive channel disturbance delta(t) (spec section 1: altitude and the three
//! attitude channels), generalised to any channel, amplitude, frequency, phase and time window.

use serde::{Deserialize, Serialize};

/// A channel of the additive disturbance, as an acceleration: z'' (m/s^2) or an angular
/// acceleration phi'', theta'', psi'' (rad/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    /// Altitude, z'' (m/s^2).
    Z,
    /// Roll, phi'' (rad/s^2).
    Phi,
    /// Pitch, theta'' (rad/s^2).
    Theta,
    /// Yaw, psi'' (rad/s^2).
    Psi,
}

impl Channel {
    fn index(self) -> usize {
        match self {
            Channel::Z => 0,
            Channel::Phi => 1,
            Channel::Theta => 2,
            Channel::Psi => 3,
        }
    }
}

/// delta(t) = amplitude sin(frequency t + phase) on each listed channel, for start <= t < end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineDisturbance {
    /// Channels it acts on; absent: all four.
    #[serde(default = "all_channels")]
    pub channels: Vec<Channel>,
    /// Amplitude in the channel's acceleration unit (the paper's 1.5).
    pub amplitude: f64,
    /// Angular frequency, rad/s (the paper's 1.0).
    #[serde(default = "one")]
    pub frequency_radps: f64,
    /// Phase, rad.
    #[serde(default)]
    pub phase_rad: f64,
    /// Start of the window, s.
    #[serde(default)]
    pub start_s: f64,
    /// End of the window, s; absent means the whole flight.
    #[serde(default)]
    pub end_s: Option<f64>,
}

fn all_channels() -> Vec<Channel> {
    vec![Channel::Z, Channel::Phi, Channel::Theta, Channel::Psi]
}
fn one() -> f64 {
    1.0
}

impl SineDisturbance {
    /// The paper's disturbance: 1.5 sin(t) on z, phi, theta and psi for the whole flight.
    pub fn paper() -> Self {
        Self {
            channels: all_channels(),
            amplitude: 1.5,
            frequency_radps: 1.0,
            phase_rad: 0.0,
            start_s: 0.0,
            end_s: None,
        }
    }

    /// Range checks: every number finite, `end_s >= start_s`.
    pub fn validate(&self) -> Result<(), crate::error::FieldError> {
        for (field, v) in [
            ("amplitude", self.amplitude),
            ("frequency_radps", self.frequency_radps),
            ("phase_rad", self.phase_rad),
            ("start_s", self.start_s),
        ] {
            if !v.is_finite() {
                return Err(crate::error::FieldError::new(field, format!("{v} must be a finite number")));
            }
        }
        if let Some(e) = self.end_s {
            if !(e.is_finite() && e >= self.start_s) {
                return Err(crate::error::FieldError::new(
                    "end_s",
                    format!("{e} must be finite and not before start_s"),
                ));
            }
        }
        if self.channels.is_empty() {
            return Err(crate::error::FieldError::new("channels", "list at least one of z, phi, theta, psi"));
        }
        Ok(())
    }
}

impl SineDisturbance {
    /// This entry's additive accelerations on (z, phi, theta, psi) at time t.
    #[inline]
    pub fn add_to(&self, t: f64, d: &mut [f64; 4]) {
        if let Some(arg) = self.argument_at(t) {
            self.add_value(self.amplitude * arg.sin(), d);
        }
    }

    /// The sine's argument, frequency t + phase, rad, at time t inside the window; `None` outside.
    #[inline]
    pub fn argument_at(&self, t: f64) -> Option<f64> {
        if t < self.start_s || self.end_s.is_some_and(|e| t >= e) {
            return None;
        }
        Some(self.frequency_radps * t + self.phase_rad)
    }

    /// Adds the value v = amplitude sin(argument) to each listed channel of d.
    #[inline]
    pub fn add_value(&self, v: f64, d: &mut [f64; 4]) {
        for c in &self.channels {
            d[c.index()] += v;
        }
    }

    /// How many times each channel (z, phi, theta, psi) is listed: `add_value` adds v that many
    /// times to it, one after the other.
    pub fn channel_counts(&self) -> [u8; 4] {
        let mut n = [0u8; 4];
        for c in &self.channels {
            n[c.index()] = n[c.index()].saturating_add(1);
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::Disturbance;

    #[test]
    fn paper_sine_on_all_four_channels() {
        let d = Disturbance::paper();
        let a = d.channel_accel(1.0);
        for v in a {
            assert!((v - 1.5 * 1.0f64.sin()).abs() < 1e-15);
        }
    }

    #[test]
    fn window_and_channels() {
        let d = Disturbance {
            sine: vec![SineDisturbance {
                channels: vec![Channel::Theta],
                amplitude: 2.0,
                frequency_radps: 0.0,
                phase_rad: std::f64::consts::FRAC_PI_2,
                start_s: 5.0,
                end_s: Some(6.0),
            }],
            ..Disturbance::default()
        };
        assert_eq!(d.channel_accel(4.9), [0.0; 4]);
        assert_eq!(d.channel_accel(5.5), [0.0, 0.0, 2.0, 0.0]);
        assert_eq!(d.channel_accel(6.0), [0.0; 4]);
    }
}
