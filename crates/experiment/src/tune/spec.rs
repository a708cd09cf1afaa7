//! The tuning specification (TOML): the contender, the parameters (key paths into the scenario,
//! bounds, log scale, tied paths), the cost (weights of metrics, the divergence penalty, how the
//! training flights combine), the training and test flights, the budget and the seed.

use crate::contenders::{self, Contender};
use crate::montecarlo::{path::set_path, SweepSpec};
use rotorlab::{FieldError, Scenario};
use serde::Deserialize;
use std::path::Path;

/// One tuned quantity: it sets every path in `paths` to the same value (symmetry: x and y gains).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name in reports and files.
    pub name: String,
    /// Dotted scenario key paths, each set to the value.
    pub paths: Vec<String>,
    /// Lower end of the search range.
    pub min: f64,
    /// Upper end of the search range.
    pub max: f64,
    /// Search on a log scale (gains spanning decades).
    pub log: bool,
    /// The starting value: given, or the contender's value at the first path.
    pub start: f64,
}

impl Parameter {
    /// The value at `u` in the unit interval.
    pub fn value(&self, u: f64) -> f64 {
        if self.log {
            (self.min.ln() + u * (self.max.ln() - self.min.ln())).exp()
        } else {
            self.min + u * (self.max - self.min)
        }
    }

    /// The unit-interval coordinate of value `v`.
    pub fn unit(&self, v: f64) -> f64 {
        let u = if self.log {
            (v.ln() - self.min.ln()) / (self.max.ln() - self.min.ln())
        } else {
            (v - self.min) / (self.max - self.min)
        };
        u.clamp(0.0, 1.0)
    }
}

/// Weights of the metrics in a flight's cost.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostWeights {
    /// IAE of x + y + z over the whole flight, per m s.
    pub iae_xyz: f64,
    /// ISE of x + y + z, per m^2 s.
    pub ise_xyz: f64,
    /// RMSE after t_s on the worst axis, per m.
    pub rmse_after: f64,
    /// Control energy summed over the four inputs.
    pub energy: f64,
    /// Total variation per second summed over the four inputs (chattering).
    pub tv: f64,
}

impl Default for CostWeights {
    fn default() -> Self {
        Self { iae_xyz: 1.0, ise_xyz: 0.0, rmse_after: 0.0, energy: 0.0, tv: 0.0 }
    }
}

/// How the training flights' costs make one number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Combine {
    /// Mean over the flights.
    Mean,
    /// The largest.
    Worst,
    /// Mean of the worst fraction `level` of the flights (conditional value at risk).
    Cvar(f64),
}

/// A validated tuning spec.
#[derive(Debug, Clone)]
pub struct TuneSpec {
    /// The contender tuned.
    pub contender: Contender,
    /// The tuned quantities, in spec order.
    pub parameters: Vec<Parameter>,
    /// Weights of the per-flight cost.
    pub cost: CostWeights,
    /// Cost of a diverged flight at the end of the flight; earlier divergence costs up to twice it.
    pub divergence_penalty: f64,
    /// How the training flights' costs make one.
    pub combine: Combine,
    /// Training flights.
    pub train: Vec<Scenario>,
    /// Test flights (judged, not tuned on).
    pub test: Vec<Scenario>,
    /// Total evaluations.
    pub budget: usize,
    /// Seed of CMA-ES.
    pub seed: u64,
    /// CMA-ES's initial step size in units of each range.
    pub sigma0: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    name: Option<String>,
    #[serde(default)]
    path: Option<String>,
    #[serde(default)]
    paths: Vec<String>,
    min: f64,
    max: f64,
    #[serde(default)]
    log: bool,
    start: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFlights {
    /// Scenario files relative to the spec ("default": the embedded paper helix).
    #[serde(default)]
    scenarios: Vec<String>,
    /// Sweep spec files (relative to the spec): their flights flown by the contender.
    #[serde(default)]
    sweeps: Vec<String>,
    /// A battery (docs/battery.md): a file relative to the spec, or a shipped one ("train",
    /// "test"); every flight of it flown by the contender.
    #[serde(default)]
    battery: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    contender: String,
    budget: usize,
    #[serde(default)]
    seed: u64,
    #[serde(default = "mean")]
    combine: String,
    cvar_level: Option<f64>,
    #[serde(default = "penalty")]
    divergence_penalty: f64,
    #[serde(default = "sigma0")]
    sigma0: f64,
    #[serde(default)]
    cost: CostWeights,
    #[serde(default)]
    parameter: Vec<RawParameter>,
    #[serde(default)]
    train: RawFlights,
    #[serde(default)]
    test: RawFlights,
}

fn mean() -> String {
    "mean".into()
}
fn penalty() -> f64 {
    1000.0
}
fn sigma0() -> f64 {
    0.3
}

/// Largest budget a spec may ask for (each evaluation flies every training flight).
pub const MAX_BUDGET: usize = 1_000_000;

/// The most flights `[train]` or `[test]` may name, all of its scenarios, batteries and sweeps
/// together: each is expanded into a scenario when the spec is read (about 10 kB each) and flown
/// for every evaluation (training) or twice (test). Checked before a sweep is expanded.
pub const MAX_FLIGHTS: usize = 10_000;

fn flights(raw: &RawFlights, key: &str, dir: &Path) -> Result<Vec<Scenario>, FieldError> {
    if raw.scenarios.len() > MAX_FLIGHTS {
        return Err(FieldError::new(
            format!("{key}.scenarios"),
            format!("{} scenarios: a tuning flies at most {MAX_FLIGHTS}", raw.scenarios.len()),
        ));
    }
    let mut out = Vec::new();
    for (i, f) in raw.scenarios.iter().enumerate() {
        let sc = if f == "default" {
            Scenario::paper_default()
        } else {
            let p = dir.join(f);
            let text = crate::fs::read_input(&p).map_err(|e| FieldError::new(format!("{key}.scenarios[{i}]"), e))?;
            let mut sc = Scenario::from_toml_str(&text)
                .map_err(|e| FieldError::new(format!("{key}.scenarios[{i}]"), format!("{}: {e}", p.display())))?;
            // Its recorded path relative to its own folder, as `rotorlab run` reads it.
            sc.resolve_paths(p.parent().unwrap_or(Path::new(".")));
            sc
        };
        out.push(sc);
    }
    if let Some(b) = &raw.battery {
        let battery = crate::battery::Battery::load_from(b, dir)
            .map_err(|e| FieldError::new(format!("{key}.battery"), e.to_string()))?;
        if out.len() + battery.flights().count() > MAX_FLIGHTS {
            return Err(FieldError::new(
                format!("{key}.battery"),
                format!(
                    "{} flights with the others of [{key}]: a tuning flies at most {MAX_FLIGHTS}",
                    out.len() + battery.flights().count()
                ),
            ));
        }
        out.extend(battery.flights().map(|(_, _, sc)| sc.clone()));
    }
    for (si, s) in raw.sweeps.iter().enumerate() {
        let key = format!("{key}.sweeps[{si}]");
        let key = key.as_str();
        let p = dir.join(s);
        let text = crate::fs::read_input(&p).map_err(|e| FieldError::new(key, e))?;
        let spec = SweepSpec::from_toml_str(&text, p.parent().unwrap_or(Path::new(".")))
            .map_err(|e| FieldError::new(key, format!("{}: {e}", p.display())))?;
        if out.len() + spec.flights > MAX_FLIGHTS {
            return Err(FieldError::new(
                key,
                format!(
                    "{}: {} flights, {} with the others of [{}]: a tuning flies at most {MAX_FLIGHTS} (a sweep of that size is a `rotorlab sweep`, not a training or test set)",
                    p.display(),
                    spec.flights,
                    out.len() + spec.flights,
                    key.split('.').next().unwrap_or(key)
                ),
            ));
        }
        for k in 0..spec.flights {
            let sc = spec
                .scenario(k, crate::montecarlo::BASE)
                .map_err(|e| FieldError::new(key, format!("flight {k}: {e}")))?;
            out.push(sc);
        }
    }
    Ok(out)
}

impl TuneSpec {
    /// Parses a spec; `dir` resolves relative files; the contender's name resolves against
    /// `contenders` (the built-ins and a --contenders file).
    pub fn from_toml_str(src: &str, dir: &Path, contenders: &[Contender]) -> Result<Self, FieldError> {
        let raw: RawSpec = toml::from_str(src).map_err(|e| {
            let line = e.span().map(|s| src[..s.start.min(src.len())].matches('\n').count() + 1);
            FieldError::new(line.map(|l| format!("line {l}")).unwrap_or_default(), e.message().to_string())
        })?;
        let contender = contenders::find(contenders, &raw.contender).cloned().ok_or_else(|| {
            let names: Vec<&str> = contenders.iter().map(|c| c.label.as_str()).collect();
            FieldError::new(
                "contender",
                format!("`{}`: expected one of {} (or a label of --contenders FILE)", raw.contender, names.join(", ")),
            )
        })?;
        if raw.budget == 0 || raw.budget > MAX_BUDGET {
            return Err(FieldError::new("budget", format!("{} must lie in 1..={MAX_BUDGET} evaluations", raw.budget)));
        }
        let combine = match (raw.combine.as_str(), raw.cvar_level) {
            ("mean", _) => Combine::Mean,
            ("worst", _) => Combine::Worst,
            ("cvar", Some(a)) if a > 0.0 && a <= 1.0 => Combine::Cvar(a),
            ("cvar", _) => {
                return Err(FieldError::new("cvar_level", "with combine = \"cvar\", give cvar_level in (0, 1]"))
            }
            (o, _) => return Err(FieldError::new("combine", format!("`{o}`: expected mean, worst or cvar"))),
        };
        rotorlab::error::positive("divergence_penalty", raw.divergence_penalty)?;
        if !(raw.sigma0 > 0.0 && raw.sigma0 <= 1.0) {
            return Err(FieldError::new(
                "sigma0",
                format!("{} must lie in (0, 1] (a fraction of each range)", raw.sigma0),
            ));
        }
        let w = raw.cost;
        for (k, v) in [
            ("iae_xyz", w.iae_xyz),
            ("ise_xyz", w.ise_xyz),
            ("rmse_after", w.rmse_after),
            ("energy", w.energy),
            ("tv", w.tv),
        ] {
            rotorlab::error::non_negative(&format!("cost.{k}"), v)?;
        }
        let mut train = flights(&raw.train, "train", dir)?;
        if train.is_empty() {
            train.push(Scenario::paper_default());
        }
        let test = flights(&raw.test, "test", dir)?;
        if raw.parameter.is_empty() {
            return Err(FieldError::new("parameter", "no [[parameter]]: name at least one key path to tune"));
        }
        let probe = contender_value(&train[0], &contender);
        let mut parameters = Vec::new();
        for (i, p) in raw.parameter.into_iter().enumerate() {
            let at = |k: &str| format!("parameter[{i}].{k}");
            let mut paths = p.paths;
            if let Some(one) = p.path {
                paths.insert(0, one);
            }
            if paths.is_empty() {
                return Err(FieldError::new(at("path"), "give path = \"controller.kp_pos[0]\" (or paths = [...])"));
            }
            if !(p.min.is_finite() && p.max.is_finite() && p.min < p.max) {
                return Err(FieldError::new(at("max"), format!("need finite min < max, got [{}, {}]", p.min, p.max)));
            }
            if p.log && p.min <= 0.0 {
                return Err(FieldError::new(at("min"), format!("{}: a log-scale range must be positive", p.min)));
            }
            // Every path must exist and take a number.
            let mut start = p.start;
            for (j, path) in paths.iter().enumerate() {
                let cur = get_path(&probe, path).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
                if cur.is_none() {
                    return Err(FieldError::new(
                        at(&format!("paths[{j}]")),
                        format!("`{path}` is not a numeric key of the scenario with contender `{}`", contender.label),
                    ));
                }
                if start.is_none() {
                    start = cur;
                }
            }
            let start = start.unwrap_or(p.min).clamp(p.min, p.max);
            let name = p.name.unwrap_or_else(|| paths[0].clone());
            parameters.push(Parameter { name, paths, min: p.min, max: p.max, log: p.log, start });
        }
        let spec = Self {
            contender,
            parameters,
            cost: w,
            divergence_penalty: raw.divergence_penalty,
            combine,
            train,
            test,
            budget: raw.budget,
            seed: raw.seed,
            sigma0: raw.sigma0,
        };
        // The starting point must make valid scenarios.
        spec.scenario_with(&spec.train[0], &spec.start_values())
            .map_err(|e| FieldError::new("parameter", format!("the starting point: {e}")))?;
        Ok(spec)
    }

    /// `base` flown by the contender with the parameters at `x` (unit cube).
    pub fn scenario(&self, base: &Scenario, x: &[f64]) -> Result<Scenario, String> {
        self.scenario_with(base, &self.values(x))
    }

    /// The parameter values at `x` (unit cube), in spec order.
    pub fn values(&self, x: &[f64]) -> Vec<f64> {
        self.parameters.iter().zip(x).map(|(p, u)| p.value(*u)).collect()
    }

    /// The start: each parameter's `start` exactly (not round-tripped through the unit cube).
    pub fn start_values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.start).collect()
    }

    /// `base` flown by the contender with the parameters at `values`.
    pub fn scenario_with(&self, base: &Scenario, values: &[f64]) -> Result<Scenario, String> {
        let mut v = contender_value(base, &self.contender);
        for (p, val) in self.parameters.iter().zip(values) {
            let val = *val;
            for path in &p.paths {
                set_path(&mut v, path, toml::Value::Float(val))?;
            }
        }
        let sc: Scenario = v.try_into().map_err(|e: toml::de::Error| e.message().to_string())?;
        sc.validate().map_err(|e| e.to_string())?;
        Ok(sc)
    }
}

/// The scenario with the contender's controller, as a TOML value.
fn contender_value(base: &Scenario, c: &Contender) -> toml::Value {
    let mut sc = base.clone();
    sc.controller = c.config(sc.control_period_s);
    toml::Value::try_from(&sc).unwrap_or(toml::Value::Table(Default::default()))
}

/// The value at a key path.
fn get_path<'a>(v: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    use rotorlab::scenario::{parse_key_path, KeySegment};
    let mut cur = v;
    for s in parse_key_path(path).ok()? {
        cur = match s {
            KeySegment::Key(k) => cur.as_table()?.get(&k)?,
            KeySegment::Index(i) => cur.as_array()?.get(i)?,
        };
    }
    Some(cur)
}
