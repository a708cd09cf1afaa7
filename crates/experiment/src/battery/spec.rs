//! The battery file (TOML): a named, versioned list of conditions, each a small sweep (a base
//! vehicle, `set` keys, `vary` distributions, flights, seed) labelled by the four axes a user
//! changes: trajectory family, start, disturbance family and vehicle. Parsing, validation and
//! expansion into scenarios only. docs/battery.md documents the format and the shipped batteries.

use crate::contenders::Contender;
use crate::montecarlo::{SweepSpec, BASE};
use rotorlab::trajectory::TrajectoryConfig;
use rotorlab::{FieldError, Scenario};
use serde::Deserialize;
use std::path::Path;

/// The most flights a battery may expand to (each contender flies all of them).
pub const MAX_FLIGHTS: usize = 10_000;
/// The largest file a battery may name (a recorded path), bytes.
pub const MAX_FILE_BYTES: u64 = crate::fs::MAX_INPUT_BYTES;

/// The four axes a condition is labelled on, in this order in every table.
pub const AXES: [&str; 4] = ["trajectory", "start", "disturbance", "vehicle"];

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCondition {
    name: String,
    trajectory: String,
    start: String,
    disturbance: String,
    vehicle: String,
    /// A vehicle preset (docs/vehicles.md) the condition's base scenario starts from.
    #[serde(default)]
    preset: Option<String>,
    flights: Option<usize>,
    seed: Option<u64>,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    vary: Vec<toml::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBattery {
    name: String,
    version: u32,
    #[serde(default)]
    description: String,
    #[serde(default = "one")]
    flights: usize,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    condition: Vec<RawCondition>,
}

fn one() -> usize {
    1
}

/// One condition: its labels and its flights (the scenarios with the base scenario's controller;
/// a contender's replaces it when flown).
#[derive(Debug, Clone)]
pub struct Condition {
    /// The condition's name, unique in its battery.
    pub name: String,
    /// Labels on `AXES`, in that order.
    pub axes: [String; 4],
    /// The expanded scenarios, in flight order.
    pub flights: Vec<Scenario>,
}

/// A validated battery.
#[derive(Debug, Clone)]
pub struct Battery {
    /// The battery's name.
    pub name: String,
    /// Its version: a battery that flies differently gets a new one.
    pub version: u32,
    /// Free text.
    pub description: String,
    /// The conditions, in file order.
    pub conditions: Vec<Condition>,
    /// FNV-1a of the name, the version and every flight's scenario (a recorded path's contents
    /// included, inlined): two batteries of one name and version that fly differently differ here.
    pub fingerprint: String,
}

/// The batteries rotorlab ships (examples/battery/), embedded, with the files they name.
pub const SHIPPED: [(&str, &str); 2] = [
    ("train", include_str!("../../../../examples/battery/train.toml")),
    ("test", include_str!("../../../../examples/battery/test.toml")),
];
const SHIPPED_FILES: [(&str, &str); 1] =
    [("../missions/recorded_loop.csv", include_str!("../../../../examples/missions/recorded_loop.csv"))];

impl Battery {
    /// A shipped battery by name ("train", "test").
    pub fn shipped(name: &str) -> Result<Self, FieldError> {
        let src = SHIPPED.iter().find(|(n, _)| *n == name).map(|(_, s)| *s).ok_or_else(|| {
            let names: Vec<&str> = SHIPPED.iter().map(|(n, _)| *n).collect();
            FieldError::new("battery", format!("`{name}`: expected one of {} or a battery file", names.join(", ")))
        })?;
        Self::from_toml_str(src, &|f| {
            SHIPPED_FILES
                .iter()
                .find(|(n, _)| *n == f)
                .map(|(_, t)| t.to_string())
                .ok_or_else(|| format!("`{f}` is not shipped with the battery"))
        })
    }

    /// A battery file; the files it names are relative to its folder.
    pub fn from_file(path: &Path) -> Result<Self, FieldError> {
        let src = crate::fs::read_input(path).map_err(|e| FieldError::new("battery", e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::from_toml_str(&src, &|f| crate::fs::read_input(&dir.join(f)))
            .map_err(|e| FieldError::new(e.key, format!("{}: {}", path.display(), e.message)))
    }

    /// A shipped name or a file path.
    pub fn load(name_or_path: &str) -> Result<Self, FieldError> {
        Self::load_from(name_or_path, Path::new("."))
    }

    /// A shipped name, or a file path relative to `dir` (a tuning spec's folder).
    pub fn load_from(name_or_path: &str, dir: &Path) -> Result<Self, FieldError> {
        if SHIPPED.iter().any(|(n, _)| *n == name_or_path) {
            Self::shipped(name_or_path)
        } else {
            Self::from_file(&dir.join(name_or_path))
        }
    }

    /// Parses and expands a battery; `read` returns the text of a file it names.
    pub fn from_toml_str(src: &str, read: &dyn Fn(&str) -> Result<String, String>) -> Result<Self, FieldError> {
        let raw: RawBattery = toml::from_str(src).map_err(|e| {
            let line = e.span().map(|s| src[..s.start.min(src.len())].matches('\n').count() + 1);
            FieldError::new(line.map(|l| format!("line {l}")).unwrap_or_else(|| "battery".into()), e.message())
        })?;
        crate::contenders::check_label(&raw.name).map_err(|m| FieldError::new("name", m))?;
        if raw.condition.is_empty() {
            return Err(FieldError::new("condition", "a battery needs at least one [[condition]]"));
        }
        let mut conditions: Vec<Condition> = Vec::new();
        let mut total = 0usize;
        for (i, c) in raw.condition.iter().enumerate() {
            let key = |k: &str| format!("condition[{i}].{k}");
            if conditions.iter().any(|o| o.name == c.name) || c.name.trim().is_empty() {
                return Err(FieldError::new(key("name"), format!("`{}`: every condition needs its own name", c.name)));
            }
            // Names and labels reach table cells, CSV cells and file names: the contender label rule.
            crate::contenders::check_label(&c.name).map_err(|m| FieldError::new(key("name"), m))?;
            let axes = [c.trajectory.clone(), c.start.clone(), c.disturbance.clone(), c.vehicle.clone()];
            for (a, v) in AXES.iter().zip(&axes) {
                crate::contenders::check_label(v)
                    .map_err(|m| FieldError::new(key(a), format!("label the condition on this axis: {m}")))?;
            }
            let flights = c.flights.unwrap_or(raw.flights);
            total = total.saturating_add(flights);
            if total > MAX_FLIGHTS {
                return Err(FieldError::new(
                    key("flights"),
                    format!("the battery passes {MAX_FLIGHTS} flights here: fewer flights or conditions"),
                ));
            }
            let base = match &c.preset {
                None => Scenario::from_toml_str("name = \"battery\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[plant]\nmodel = \"rigid_body\"\n"),
                Some(p) => Scenario::from_toml_str(&format!(
                    "name = \"battery\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[vehicle]\npreset = {}\n[plant]\nmodel = \"rigid_body\"\n",
                    toml::Value::String(p.clone())
                )),
            }
            .map_err(|e| FieldError::new(key("preset"), e.to_string()))?;
            // The battery's keys, then the condition's (which win where both name a key).
            let mut set = raw.set.clone();
            set.extend(c.set.clone());
            let mut sweep = toml::Table::new();
            sweep.insert("flights".into(), toml::Value::Integer(flights as i64));
            // Each condition its own streams unless it names its seed.
            let seed = c.seed.unwrap_or(raw.seed.wrapping_add(1000 * i as u64)) & i64::MAX as u64;
            sweep.insert("seed".into(), toml::Value::Integer(seed as i64));
            sweep.insert("set".into(), toml::Value::Table(set));
            sweep.insert("vary".into(), toml::Value::Array(c.vary.clone()));
            let text = toml::to_string(&sweep).map_err(|e| FieldError::new(key("set"), e.to_string()))?;
            let spec = SweepSpec::with_base(&text, base, Vec::<Contender>::new()).map_err(|e| {
                let k = if e.key.starts_with("set.") || e.key.starts_with("vary") { e.key.clone() } else { e.key };
                FieldError::new(key(&k), e.message)
            })?;
            let mut scs = Vec::with_capacity(flights);
            for k in 0..flights {
                let mut sc =
                    spec.scenario(k, BASE).map_err(|m| FieldError::new(key("set"), format!("flight {k}: {m}")))?;
                sc.name = format!("{}-{}-{k}", raw.name, c.name);
                if let TrajectoryConfig::Csv(csv) = &mut sc.trajectory {
                    if csv.data.is_none() {
                        let text = read(&csv.file).map_err(|m| FieldError::new(key("set.trajectory.file"), m))?;
                        csv.data = Some(text);
                        csv.file.clear();
                    }
                }
                sc.validate().map_err(|e| FieldError::new(key(&format!("set.{}", e.key)), e.message))?;
                scs.push(sc);
            }
            conditions.push(Condition { name: c.name.clone(), axes, flights: scs });
        }
        let mut text = format!("{}|{}", raw.name, raw.version);
        for c in &conditions {
            text.push_str(&format!("|{}|{:?}", c.name, c.axes));
            for sc in &c.flights {
                text.push_str(&toml::to_string(sc).unwrap_or_default());
            }
        }
        Ok(Self {
            name: raw.name,
            version: raw.version,
            description: raw.description,
            conditions,
            fingerprint: crate::fs::fingerprint(&text),
        })
    }

    /// "test v1 (a1b2c3d4)": what every result says it was flown on.
    pub fn id(&self) -> String {
        format!("{} v{} ({})", self.name, self.version, self.fingerprint)
    }

    /// Every flight, in (condition, flight) order.
    pub fn flights(&self) -> impl Iterator<Item = (usize, usize, &Scenario)> {
        self.conditions
            .iter()
            .enumerate()
            .flat_map(|(c, cond)| cond.flights.iter().enumerate().map(move |(k, s)| (c, k, s)))
    }

    /// Number of flights over all conditions (per contender).
    pub fn flight_count(&self) -> usize {
        self.conditions.iter().map(|c| c.flights.len()).sum()
    }

    /// The labels this battery has on axis `a` (`AXES` index) that `other` has nowhere on it.
    pub fn labels_not_in(&self, other: &Battery, a: usize) -> Vec<String> {
        let mut v: Vec<String> = self
            .conditions
            .iter()
            .map(|c| c.axes[a].clone())
            .filter(|l| !other.conditions.iter().any(|o| &o.axes[a] == l))
            .collect();
        v.sort();
        v.dedup();
        v
    }
}
