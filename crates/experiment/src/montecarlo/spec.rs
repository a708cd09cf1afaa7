//! The sweep specification (TOML): flights, seed, controllers, the base scenario with `set`
//! applied, and the distributions of `vary`. Parsing and validation only.

use super::path::{set_all, set_path};
use crate::contenders::Contender;
use rotorlab::{FieldError, Scenario};
use serde::Deserialize;
use std::path::Path;

fn spec_err(field: impl Into<String>, message: impl Into<String>) -> FieldError {
    FieldError::new(field, message)
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVary {
    field: String,
    dist: String,
    min: Option<f64>,
    max: Option<f64>,
    mean: Option<f64>,
    std: Option<f64>,
    mu: Option<f64>,
    sigma: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    flights: usize,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    base: Option<String>,
    #[serde(default)]
    controllers: Vec<String>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    vary: Vec<RawVary>,
}

/// `base_sc` with `set` applied: each key path (`disturbance.wind[0].w20_mps`) set to its value
/// by `set_all` (a preset or pack named brings its values), read back and validated. Errors are keyed by the `set` key at fault (relative:
/// the caller prefixes `set` or names its flag): a key the scenario does not have, a value of the
/// wrong type, a value validation refuses. Returns the TOML value and the scenario.
pub fn apply_set(base_sc: &Scenario, set: &toml::Table) -> Result<(toml::Value, Scenario), FieldError> {
    let mut base = toml::Value::try_from(base_sc).map_err(|e| spec_err("", e.to_string()))?;
    let sets: Vec<(&str, &toml::Value)> = set.iter().map(|(k, v)| (k.as_str(), v)).collect();
    set_all(&mut base, &sets).map_err(|(k, m)| spec_err(k, m))?;
    let sc: Scenario = base.clone().try_into().map_err(|e: toml::de::Error| {
        // Name the `set` key at fault: the first whose value alone breaks the base.
        let culprit = set.keys().find(|k| {
            let mut probe = toml::Value::try_from(base_sc).unwrap_or(toml::Value::Table(Default::default()));
            set_all(&mut probe, &[(k.as_str(), &set[*k])]).is_err() || toml::Value::try_into::<Scenario>(probe).is_err()
        });
        match culprit {
            Some(k) => spec_err(k.clone(), e.message().to_string()),
            None => spec_err("", e.message().to_string()),
        }
    })?;
    sc.validate()?;
    Ok((base, sc))
}

/// A distribution over one field.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    /// Uniform on [min, max].
    Uniform {
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// Normal.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation, >= 0.
        std: f64,
    },
    /// Log-normal: ln of the value is normal.
    LogNormal {
        /// Mean of the logarithm.
        mu: f64,
        /// Standard deviation of the logarithm, >= 0.
        sigma: f64,
    },
}

/// One `[[vary]]` entry: a scenario field drawn from a distribution per flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// Dotted key path in the scenario (`disturbance.wind[0].w20_mps`).
    pub field: String,
    /// The distribution its value is drawn from.
    pub dist: Dist,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// Number of flights.
    pub flights: usize,
    /// Seed of the sampling; flight k's draws depend only on it and k.
    pub seed: u64,
    /// The controllers' labels, each flying every flight.
    pub controllers: Vec<String>,
    /// The varied fields, in spec order.
    pub vary: Vec<Vary>,
    /// The base scenario as a TOML value, with `set` applied.
    pub(crate) base: toml::Value,
    pub(crate) seed_is_user_set: bool,
    /// The contenders the controller names resolve against.
    pub(crate) contenders: Vec<Contender>,
}

impl SweepSpec {
    /// The label of the base scenario's own controller (what `controllers = ["base"]` flies), for
    /// tables and figures; `None` where another controller of the sweep has that label.
    pub fn base_label(&self) -> Option<String> {
        let sc: Scenario = self.base.clone().try_into().ok()?;
        let label = sc.controller.label();
        (!self.controllers.contains(&label)).then_some(label)
    }

    /// A fingerprint of everything that decides the flights' rows: the base scenario after `set`,
    /// the distributions, flights, seed, controllers and the contenders they name, and the program
    /// version (FNV-1a over their debug form). Resume and merge refuse rows of another fingerprint.
    pub fn fingerprint(&self) -> String {
        let named: Vec<String> = self
            .controllers
            .iter()
            .map(|c| match crate::contenders::find(&self.contenders, c) {
                Some(k) => format!("{c}={:?}", k.config(0.001)),
                None => c.clone(),
            })
            .collect();
        let text = format!(
            "{}|{:?}|{}|{}|{:?}|{}|rotorlab {}",
            toml::to_string(&self.base).unwrap_or_default(),
            self.vary,
            self.flights,
            self.seed,
            named,
            self.seed_is_user_set,
            env!("CARGO_PKG_VERSION")
        );
        crate::fs::fingerprint(&text)
    }
}

/// The most flights of one sweep (shard it, or run several sweeps, beyond that).
pub const MAX_FLIGHTS: usize = 100_000_000;

/// "base" flies the base scenario's own controller; any other name is a contender's label.
pub const BASE: &str = "base";

impl SweepSpec {
    /// Parses a spec; `dir` resolves a relative `base` path; controller names resolve against the
    /// built-in contenders.
    pub fn from_toml_str(src: &str, dir: &Path) -> Result<Self, FieldError> {
        Self::with_contenders(src, dir, crate::contenders::defaults())
    }

    /// As `from_toml_str`, with the names resolving against `contenders`.
    pub fn with_contenders(src: &str, dir: &Path, contenders: Vec<Contender>) -> Result<Self, FieldError> {
        let raw: RawSpec = toml::from_str(src).map_err(|e| {
            let line = e.span().map(|s| src[..s.start.min(src.len())].matches('\n').count() + 1);
            spec_err(line.map(|l| format!("line {l}")).unwrap_or_else(|| "spec".into()), e.message().to_string())
        })?;
        let base_sc = match &raw.base {
            None => Scenario::paper_default(),
            Some(b) => {
                let p = dir.join(b);
                let text = crate::fs::read_input(&p).map_err(|e| spec_err("base", e))?;
                let mut sc =
                    Scenario::from_toml_str(&text).map_err(|e| spec_err("base", format!("{}: {e}", p.display())))?;
                // Its recorded path relative to its own folder, as `rotorlab run` reads it.
                sc.resolve_paths(p.parent().unwrap_or(Path::new(".")));
                sc
            }
        };
        Self::build(raw, base_sc, contenders)
    }

    /// As `with_contenders` on a base scenario the caller built (a battery's condition); the spec
    /// must not name a `base` file.
    pub fn with_base(src: &str, base_sc: Scenario, contenders: Vec<Contender>) -> Result<Self, FieldError> {
        let raw: RawSpec = toml::from_str(src).map_err(|e| spec_err("spec", e.message().to_string()))?;
        if raw.base.is_some() {
            return Err(spec_err("base", "the base scenario is given: leave `base` out"));
        }
        Self::build(raw, base_sc, contenders)
    }

    fn build(raw: RawSpec, base_sc: Scenario, contenders: Vec<Contender>) -> Result<Self, FieldError> {
        if raw.flights == 0 || raw.flights > MAX_FLIGHTS {
            return Err(spec_err("flights", format!("{} must lie in 1..={MAX_FLIGHTS}", raw.flights)));
        }
        let (base, _) = apply_set(&base_sc, &raw.set).map_err(|e| e.within("set"))?;
        let mut vary = Vec::new();
        for (i, v) in raw.vary.iter().enumerate() {
            let f = |k: &str| format!("vary[{i}].{k}");
            let need = |x: Option<f64>, k: &str| {
                x.filter(|v| v.is_finite()).ok_or_else(|| spec_err(f(k), format!("`{}` needs a finite `{k}`", v.dist)))
            };
            let dist = match v.dist.as_str() {
                "uniform" => {
                    let (lo, hi) = (need(v.min, "min")?, need(v.max, "max")?);
                    if lo > hi {
                        return Err(spec_err(f("max"), format!("{hi} is below min {lo}")));
                    }
                    if !(hi - lo).is_finite() {
                        return Err(spec_err(
                            f("max"),
                            format!("the range [{lo}, {hi}] is wider than a float can hold: narrow it"),
                        ));
                    }
                    Dist::Uniform { min: lo, max: hi }
                }
                "normal" => {
                    let (m, s) = (need(v.mean, "mean")?, need(v.std, "std")?);
                    if s < 0.0 {
                        return Err(spec_err(f("std"), format!("{s}: a standard deviation must be >= 0")));
                    }
                    Dist::Normal { mean: m, std: s }
                }
                "lognormal" => {
                    let (m, s) = (need(v.mu, "mu")?, need(v.sigma, "sigma")?);
                    if s < 0.0 {
                        return Err(spec_err(f("sigma"), format!("{s}: must be >= 0")));
                    }
                    Dist::LogNormal { mu: m, sigma: s }
                }
                other => return Err(spec_err(f("dist"), format!("`{other}`: expected uniform, normal or lognormal"))),
            };
            // The field must exist and be numeric in the base scenario (or be created by `set`).
            let mut probe = base.clone();
            set_path(&mut probe, &v.field, toml::Value::Float(1.0)).map_err(|m| spec_err(f("field"), m))?;
            let back: Result<Scenario, _> = probe.try_into();
            if let Err(e) = back {
                return Err(spec_err(f("field"), format!("`{}`: {}", v.field, e.message())));
            }
            vary.push(Vary { field: v.field.clone(), dist });
        }
        let controllers = if raw.controllers.is_empty() { vec!["base".to_string()] } else { raw.controllers.clone() };
        for (i, c) in controllers.iter().enumerate() {
            if c != BASE && crate::contenders::find(&contenders, c).is_none() {
                let names: Vec<&str> =
                    std::iter::once(BASE).chain(contenders.iter().map(|c| c.label.as_str())).collect();
                return Err(spec_err(
                    format!("controllers[{i}]"),
                    format!("`{c}`: expected one of {} (or a label of --contenders FILE)", names.join(", ")),
                ));
            }
        }
        let seed_is_user_set =
            raw.set.keys().any(|k| k == "disturbance.seed") || vary.iter().any(|v| v.field == "disturbance.seed");
        Ok(Self { flights: raw.flights, seed: raw.seed, controllers, vary, base, seed_is_user_set, contenders })
    }
}
