//! Multi-rate cascades: the rates at which a firmware runs a controller's outer loops (PX4: rate
//! loop at the gyro rate, attitude 250 Hz (`MC_ATT` on the vehicle_attitude rate), position 50 Hz
//! (`MPC` on the estimator's local position); the Crazyflie: attitude 500 Hz, position 100 Hz).
//! The innermost loop runs at the control rate. Each outer loop runs every round(1 / (rate T))
//! samples and holds its output between its runs; a loop that differentiates or integrates does
//! so over its own period. Every loop at the control rate is the single-rate law, bit for bit.

use crate::error::{positive, FieldError};
use serde::{Deserialize, Serialize};

/// `[controller.loop_rates_hz]`: the cascade's outer-loop rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopRates {
    /// Position and velocity loops, Hz.
    pub position: f64,
    /// Attitude loop, Hz.
    pub attitude: f64,
}

impl LoopRates {
    /// PX4's multicopter defaults.
    pub const PX4: LoopRates = LoopRates { position: 50.0, attitude: 250.0 };
    /// The Crazyflie firmware's.
    pub const CRAZYFLIE: LoopRates = LoopRates { position: 100.0, attitude: 500.0 };

    /// The samples between runs of the position and the attitude loop at control period `dt_s`.
    pub fn every(&self, dt_s: f64) -> (usize, usize) {
        let n = |hz: f64| ((1.0 / (hz * dt_s)).round() as usize).max(1);
        (n(self.position), n(self.attitude))
    }

    /// Keys relative to `[controller]`: both rates positive, the outer no faster than the inner.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("loop_rates_hz.position", self.position)?;
        positive("loop_rates_hz.attitude", self.attitude)?;
        if self.position > self.attitude {
            return Err(FieldError::new(
                "loop_rates_hz.position",
                format!(
                    "{} Hz is faster than the attitude loop ({} Hz): an outer loop runs no faster than its inner one",
                    self.position, self.attitude
                ),
            ));
        }
        Ok(())
    }
}

/// Which loops run at this sample: a controller's count of its samples against its rates.
#[derive(Debug, Clone, Copy, Default)]
pub struct LoopClock {
    k: usize,
}

/// The loops due at one sample, and the periods they run over.
#[derive(Debug, Clone, Copy)]
pub struct Due {
    /// The position loop runs.
    pub position: bool,
    /// The attitude loop runs.
    pub attitude: bool,
    /// The position loop's period, s.
    pub position_period_s: f64,
}

impl LoopClock {
    /// The loops due at this sample (`rates` absent: every loop, every sample); counts the sample.
    pub fn tick(&mut self, rates: Option<&LoopRates>, dt_s: f64) -> Due {
        let (pos_every, att_every) = rates.map_or((1, 1), |l| l.every(dt_s));
        let k = self.k;
        self.k += 1;
        Due {
            position: k.is_multiple_of(pos_every),
            attitude: k.is_multiple_of(att_every),
            position_period_s: dt_s * pos_every as f64,
        }
    }
}
