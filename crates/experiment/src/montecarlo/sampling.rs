//! Sampling: the values of flight k (a function of the seed and k alone, so that any thread count
//! and any shard give the same flight) and the scenario they make.

use super::path::set_path;
use super::spec::{Dist, SweepSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal, Normal};
use rotorlab::Scenario;

impl SweepSpec {
    /// The sampled values of flight k (independent of everything but seed and k).
    pub fn sample(&self, k: usize) -> Vec<f64> {
        let mut rng =
            ChaCha8Rng::seed_from_u64(self.seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17));
        self.vary
            .iter()
            .map(|v| match v.dist {
                Dist::Uniform { min, max } => {
                    if max > min {
                        rng.random_range(min..max)
                    } else {
                        min
                    }
                }
                Dist::Normal { mean, std } => Normal::new(mean, std).map(|d| d.sample(&mut rng)).unwrap_or(mean),
                Dist::LogNormal { mu, sigma } => {
                    LogNormal::new(mu, sigma).map(|d| d.sample(&mut rng)).unwrap_or(mu.exp())
                }
            })
            .collect()
    }

    /// Flight k's scenario for one controller, or why its sampled values are invalid.
    pub fn scenario(&self, k: usize, controller: &str) -> Result<Scenario, String> {
        let mut v = self.base.clone();
        for (var, x) in self.vary.iter().zip(self.sample(k)) {
            set_path(&mut v, &var.field, toml::Value::Float(x))?;
        }
        if !self.seed_is_user_set {
            set_path(
                &mut v,
                "disturbance.seed",
                // The top bit cleared to fit TOML's i64 (a shift would give flights 2j and 2j + 1
                // of an even seed the same disturbance streams).
                toml::Value::Integer((self.seed.wrapping_add(k as u64) & i64::MAX as u64) as i64),
            )?;
        }
        let mut sc: Scenario = v.try_into().map_err(|e: toml::de::Error| e.message().to_string())?;
        sc.name = format!("flight-{k}-{controller}");
        // "base" (no contender of that label): the base scenario's own controller.
        if let Some(c) = crate::contenders::find(&self.contenders, controller) {
            c.apply(&mut sc);
        }
        sc.validate().map_err(|e| e.to_string())?;
        Ok(sc)
    }
}
