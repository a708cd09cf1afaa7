//! The scenario TOML format: vehicle, plant, controller and gains, trajectory, disturbance, solver,
//! control period, duration and output. Unknown keys, wrong types and out-of-range values are
//! errors that name the key and its line.

use crate::control::ControllerConfig;
use crate::disturbance::Disturbance;
use crate::error::{positive, FieldError, Within};
use crate::ode::SolverConfig;
pub use crate::plant::{PlantConfig, PlantKind};
use crate::sim::DivergenceLimits;
use crate::state::VehicleState;
use crate::trajectory::{BuiltTrajectory, Trajectory, TrajectoryConfig, YawConfig};
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

/// The most control samples of one flight (its log is kept in memory, 440 bytes a sample).
pub const MAX_SAMPLES: usize = 5_000_000;
/// The most fixed integrator steps of one flight.
pub const MAX_INTEGRATOR_STEPS: u64 = 200_000_000;

/// The paper's helix under BSC: the default scenario, embedded.
pub const PAPER_HELIX_TOML: &str = include_str!("../../../examples/paper_helix_bsc.toml");

/// A scenario error: the key (dotted path), its line where known, and what to do.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub struct ScenarioError {
    /// Dotted path of the key.
    pub key: String,
    /// 1-based line in the TOML source, where known.
    pub line: Option<usize>,
    /// What is wrong and what would be right.
    pub message: String,
}

impl ScenarioError {
    /// A validation error located in `src` (its line, where the key is written there).
    pub fn located(e: FieldError, src: &str) -> Self {
        Self { line: locate(src, &e.key), key: e.key, message: e.message }
    }
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: `{}`: {}", self.key, self.message),
            None => write!(f, "`{}`: {}", self.key, self.message),
        }
    }
}

/// Initial state, paper convention.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// World position (x, y, z), m; z up.
    pub position_m: [f64; 3],
    /// World velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Euler angles (phi, theta, psi), rad, paper convention.
    pub euler_rad: [f64; 3],
    /// Euler-angle rates (phi', theta', psi'), rad/s.
    pub euler_rate_radps: [f64; 3],
}

/// The scenario's `initial`: a state (a table), or `"on_reference"`: position, velocity and
/// attitude taken from the trajectory at t = 0, the attitude and body rates from its flatness
/// (thrust along a + g e3, heading psi_d, rates from the jerk), so that a circle or figure-eight
/// is flown without the climb from rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Initial {
    /// This state.
    State(InitialState),
    /// On the reference at t = 0, attitude and rates from its flatness.
    OnReference,
}

impl Default for Initial {
    fn default() -> Self {
        Initial::State(InitialState::default())
    }
}

impl Initial {
    /// At rest at `position_m`, level.
    pub fn at_rest(position_m: [f64; 3]) -> Self {
        Initial::State(InitialState { position_m, ..InitialState::default() })
    }
}

impl Serialize for Initial {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Initial::State(st) => st.serialize(s),
            Initial::OnReference => s.serialize_str("on_reference"),
        }
    }
}

impl<'de> Deserialize<'de> for Initial {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Initial;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table of the initial state, or \"on_reference\"")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Initial, E> {
                match v {
                    "on_reference" => Ok(Initial::OnReference),
                    other => Err(E::custom(format!(
                        "`{other}`: write initial = \"on_reference\" or an [initial] table with position_m, velocity_mps, euler_rad, euler_rate_radps"
                    ))),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Initial, A::Error> {
                InitialState::deserialize(serde::de::value::MapAccessDeserializer::new(map)).map(Initial::State)
            }
        }
        d.deserialize_any(V)
    }
}

impl From<InitialState> for VehicleState {
    fn from(i: InitialState) -> Self {
        VehicleState {
            position_m: i.position_m,
            velocity_mps: i.velocity_mps,
            euler_rad: i.euler_rad,
            euler_rate_radps: i.euler_rate_radps,
        }
    }
}

/// Scenario table `[metrics]`: windows and bands of the flight metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSettings {
    /// Start of the steady-state window t_s, s.
    #[serde(default = "ten")]
    pub settle_time_s: f64,
    /// Cutoff of the chattering power share, Hz.
    #[serde(default = "five")]
    pub hf_cutoff_hz: f64,
    /// Band of the settling time (position error), m.
    #[serde(default = "five_cm")]
    pub settling_tolerance_m: f64,
}

fn five_cm() -> f64 {
    0.05
}

fn ten() -> f64 {
    10.0
}
fn five() -> f64 {
    5.0
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self { dir: None, every: 1, log_every: 1 }
    }
}

impl Default for MetricsSettings {
    fn default() -> Self {
        Self { settle_time_s: 10.0, hf_cutoff_hz: 5.0, settling_tolerance_m: 0.05 }
    }
}

/// Scenario table `[output]`: where and how densely a flight is written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Folder for timeseries.csv and metrics.json (the CLI's --out overrides it).
    #[serde(default)]
    pub dir: Option<String>,
    /// Write every n-th sample to timeseries.csv (1: all; metrics always use all samples).
    #[serde(default = "one_usize")]
    pub every: usize,
    /// Keep every n-th control sample (and the last) in the flight log in memory: what the
    /// figures, the report, timeseries files and the Python `Flight` see (1: all). The metrics
    /// always use every sample; a log of 100 s at 1 ms is 44 MB, at `log_every = 10` 4.4 MB.
    #[serde(default = "one_usize")]
    pub log_every: usize,
}

fn one_usize() -> usize {
    1
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Scenario name; also the name of its output folder.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Flight duration, s.
    pub duration_s: f64,
    /// Sample time of the zero-order-hold control loop, s.
    pub control_period_s: f64,
    /// Time from a sample to its command reaching the actuators (the flight computer's
    /// computation and transport delay), s, rounded to whole control periods; 0 (default): the
    /// command acts at its own sample.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub computation_delay_s: f64,
    /// The plant's true parameters.
    #[serde(default)]
    pub vehicle: VehicleParams,
    /// Which plant integrates the flight (`[plant]`).
    #[serde(default)]
    pub plant: PlantConfig,
    /// The controller and its gains (`[controller]`).
    #[serde(default)]
    pub controller: ControllerConfig,
    /// The reference path (`[trajectory]`).
    #[serde(default)]
    pub trajectory: TrajectoryConfig,
    /// The yaw reference; absent, the trajectory's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw: Option<YawConfig>,
    /// The initial state (`[initial]`, or `"on_reference"`).
    #[serde(default)]
    pub initial: Initial,
    /// Disturbances and unmodelled factors (`[disturbance]`).
    #[serde(default)]
    pub disturbance: Disturbance,
    /// What the vehicle measures (`[sensors]`); absent, nothing is sampled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<crate::sensors::SensorsConfig>,
    /// What the controller sees (`[estimator]`); absent, the true state (`kind = "truth"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<crate::estimator::EstimatorConfig>,
    /// The integrator (`[solver]`).
    #[serde(default)]
    pub solver: SolverConfig,
    /// When a flight counts as diverged (`[limits]`).
    #[serde(default)]
    pub limits: DivergenceLimits,
    /// Metric settings (`[metrics]`).
    #[serde(default)]
    pub metrics: MetricsSettings,
    /// Output settings (`[output]`).
    #[serde(default)]
    pub output: OutputConfig,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// Where an error of `message`, located only at the array-of-tables entry `key` (`a.b[0]`), is:
/// the entry that fails alone, and in it the first key that makes it fail when the entry keeps
/// only its keys up to that one (and its `kind`): a field is deserialised in order, before any
/// missing field is noticed. The full key and its line; `None` where `key` is no such entry or
/// nothing narrower reproduces the message.
fn refine_in_array(src: &str, key: &str, message: &str) -> Option<(String, Option<usize>)> {
    let path = key.strip_suffix(']')?.rsplit_once('[')?.0;
    let doc: toml_edit::DocumentMut = src.parse().ok()?;
    let segs: Vec<&str> = path.split('.').collect();
    let array = |d: &toml_edit::DocumentMut| -> Option<toml_edit::ArrayOfTables> {
        let mut item = d.as_item();
        for s in &segs {
            item = item.get(s)?;
        }
        item.as_array_of_tables().cloned()
    };
    let with = |entries: Vec<toml_edit::Table>| -> bool {
        let mut d = doc.clone();
        let mut item = d.as_item_mut();
        for s in &segs {
            match item.get_mut(s) {
                Some(i) => item = i,
                None => return false,
            }
        }
        let mut a = toml_edit::ArrayOfTables::new();
        for t in entries {
            a.push(t);
        }
        *item = toml_edit::Item::ArrayOfTables(a);
        matches!(toml::from_str::<Scenario>(&d.to_string()), Err(e) if e.message() == message)
    };
    let entries = array(&doc)?;
    let i = (0..entries.len()).find(|&i| entries.get(i).is_some_and(|t| with(vec![t.clone()])))?;
    let entry = entries.get(i)?;
    let keys: Vec<String> = entry.iter().map(|(k, _)| k.to_string()).collect();
    let entry_key = format!("{path}[{i}]");
    for j in 0..keys.len() {
        let mut t = entry.clone();
        for k in &keys[j + 1..] {
            if k != "kind" {
                t.remove(k);
            }
        }
        if with(vec![t]) {
            let full = format!("{entry_key}.{}", keys[j]);
            return Some((full.clone(), locate(src, &full)));
        }
    }
    Some((entry_key.clone(), locate(src, &entry_key)))
}

/// The table header in force at 1-based `line`, with the index of an array-of-tables entry
/// (`disturbance.wind[1]` for the second `[[disturbance.wind]]`).
fn table_at(src: &str, line: usize) -> String {
    let mut current = String::new();
    let mut counts: std::collections::HashMap<String, usize> = Default::default();
    for raw in src.lines().take(line) {
        let l = raw.trim();
        if let Some(h) = l.strip_prefix("[[").and_then(|l| l.split("]]").next()) {
            let h = h.trim().to_string();
            let n = counts.entry(h.clone()).or_insert(0);
            current = format!("{h}[{n}]");
            *n += 1;
        } else if let Some(h) = l.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = h.trim().to_string();
        }
    }
    current
}

/// One step of a key path: `a.b[2].c`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeySegment {
    /// A table key.
    Key(String),
    /// A list index, 0-based.
    Index(usize),
}

/// Parses a dotted key path with list indices (`disturbance.wind[0].w20_mps`); quoted keys are
/// not supported (no scenario key needs them).
pub fn parse_key_path(p: &str) -> Result<Vec<KeySegment>, String> {
    let mut segs = Vec::new();
    for part in p.split('.') {
        let (key, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return Err(format!("`{p}` is not a key path like `vehicle.mass_kg` or `disturbance.wind[0].w20_mps`"));
        }
        segs.push(KeySegment::Key(key.to_string()));
        let mut r = rest;
        while let Some(s) = r.strip_prefix('[') {
            let (n, after) = s.split_once(']').ok_or_else(|| format!("`{p}`: unclosed `[`"))?;
            segs.push(KeySegment::Index(n.parse().map_err(|_| format!("`{p}`: `{n}` is not an index"))?));
            r = after;
        }
        if !r.is_empty() {
            return Err(format!("`{p}`: unexpected `{r}`"));
        }
    }
    Ok(segs)
}

/// The 1-based line where `key` (a full dotted path with indices) is written in `src`; where the
/// key itself is absent (a default), the line of the deepest table on its path that is written.
pub fn locate(src: &str, key: &str) -> Option<usize> {
    use toml_edit::{Item, Table, Value};
    enum Node<'a> {
        Table(&'a Table),
        Item(&'a Item),
        Value(&'a Value),
    }
    let doc = toml_edit::ImDocument::parse(src).ok()?;
    let segs = parse_key_path(key).ok()?;
    let mut node = Node::Table(doc.as_table());
    let mut best: Option<usize> = None;
    for seg in &segs {
        // An item that is a table is walked as a table.
        if let Node::Item(Item::Table(t)) = node {
            node = Node::Table(t);
        }
        let next = match (&node, seg) {
            (Node::Table(t), KeySegment::Key(k)) => t.get_key_value(k).map(|(kk, v)| (kk.span(), Node::Item(v))),
            (Node::Item(Item::Value(Value::InlineTable(t))), KeySegment::Key(k))
            | (Node::Value(Value::InlineTable(t)), KeySegment::Key(k)) => {
                t.get_key_value(k).map(|(kk, v)| (kk.span(), Node::Item(v)))
            }
            (Node::Item(Item::ArrayOfTables(a)), KeySegment::Index(i)) => a.get(*i).map(|t| (t.span(), Node::Table(t))),
            (Node::Item(Item::Value(Value::Array(a))), KeySegment::Index(i))
            | (Node::Value(Value::Array(a)), KeySegment::Index(i)) => a.get(*i).map(|v| (v.span(), Node::Value(v))),
            _ => None,
        };
        let Some((span, n)) = next else { break };
        // A key written as a table header (`[controller.gains]`) has no key span in toml_edit:
        // fall back to the table's own span.
        let span = span.or(match &n {
            Node::Item(Item::Table(t)) => t.span(),
            _ => None,
        });
        if let Some(sp) = span {
            best = Some(sp.start);
        }
        node = n;
    }
    best.map(|offset| src[..offset.min(src.len())].matches('\n').count() + 1)
}

impl Scenario {
    /// Parses and validates.
    pub fn from_toml_str(src: &str) -> Result<Self, ScenarioError> {
        let sc: Scenario = toml::from_str(src).map_err(|e| {
            let start = e.span().map(|s| s.start.min(src.len())).unwrap_or(0);
            let mut line = src[..start].matches('\n').count() + 1;
            // The span covers the offending value (wrong type) or its table (unknown field): find
            // the key's own line.
            let unknown = e.message().split("unknown field `").nth(1).and_then(|r| r.split('`').next());
            if let Some(k) = unknown {
                let found = src.lines().skip(line - 1).position(|l| l.split('=').next().is_some_and(|x| x.trim() == k));
                if let Some(off) = found {
                    line += off;
                }
            }
            // A missing field has no span: name the field, not line 1.
            let missing = e.message().split("missing field `").nth(1).and_then(|r| r.split('`').next());
            if let Some(m) = missing {
                // The root table's span is empty at byte 0 (whatever the first line holds): a
                // top-level field, not one of the table written first.
                let root = e.span().is_none_or(|s| s.start == 0 && (s.end == 0 || s.end >= src.trim_end().len()));
                let table = if root { String::new() } else { table_at(src, line) };
                let key = if table.is_empty() { m.to_string() } else { format!("{table}.{m}") };
                let line = (!table.is_empty()).then_some(line);
                return ScenarioError { key, line, message: format!("{}: add it", e.message()) };
            }
            // An unknown table (`[extra.table]`): the unknown key is a segment of the header itself.
            if let Some(k) = unknown {
                let here = src.lines().nth(line - 1).unwrap_or("").trim();
                if let Some(h) = here.trim_start_matches('[').split(']').next().filter(|_| here.starts_with('[')) {
                    let segs: Vec<&str> = h.trim().split('.').map(str::trim).collect();
                    if let Some(i) = segs.iter().position(|s| *s == k) {
                        let key = segs[..=i].join(".");
                        return ScenarioError { key, line: Some(line), message: e.message().to_string() };
                    }
                }
            }
            let key_here = src.lines().nth(line - 1).and_then(|l| l.split_once('=')).map(|(k, _)| k.trim().to_string());
            let table = table_at(src, line);
            let key = match key_here.or(unknown.map(str::to_string)) {
                Some(k) if table.is_empty() => k,
                Some(k) => format!("{table}.{k}"),
                None => table,
            };
            // An array-of-tables entry read through a buffer (an internally tagged enum such as
            // `[[disturbance.wind]]`) loses its spans: the error points at the array's first
            // entry. Find the entry and the key inside it that fail.
            if let Some(found) = refine_in_array(src, &key, e.message()) {
                return ScenarioError { key: found.0, line: found.1, message: e.message().to_string() };
            }
            ScenarioError { key, line: Some(line), message: e.message().to_string() }
        })?;
        let pack = sc.plant.rigid_body.battery.and_then(|b| b.pack);
        let sc = match (sc.vehicle.preset, pack) {
            (None, None) => sc,
            (p, pack) => Self::with_preset(p, pack, src)?,
        };
        sc.validate().map_err(|e| ScenarioError::located(e, src))?;
        Ok(sc)
    }

    /// The scenario `src` (already known to parse) over the preset's values and the battery
    /// pack's (`plant.rigid_body.battery.pack`), each under the scenario's own keys.
    fn with_preset(
        p: Option<crate::vehicle::Preset>,
        pack: Option<crate::plant::battery::BatteryPack>,
        src: &str,
    ) -> Result<Self, ScenarioError> {
        let key = if p.is_some() { "vehicle.preset" } else { "plant.rigid_body.battery.pack" };
        let fail = |message: String| ScenarioError { key: key.into(), line: locate(src, key), message };
        let own: toml::Table = toml::from_str(src).map_err(|e| fail(e.message().to_string()))?;
        let mut merged = match p {
            Some(p) => p.merge_under(own).map_err(fail)?,
            None => own,
        };
        if let Some(pack) = pack {
            crate::vehicle::preset::merge_pack_under(pack.name(), pack.toml(), &mut merged).map_err(fail)?;
        }
        let what = match (p, pack) {
            (Some(p), _) => format!("the preset `{}`", p.name()),
            (None, Some(b)) => format!("the battery pack `{}`", b.name()),
            (None, None) => "the scenario".to_string(),
        };
        Scenario::deserialize(toml::Value::Table(merged))
            .map_err(|e| fail(format!("{what} with this scenario's values: {}", e.message())))
    }

    /// The embedded default: the paper's helix under BSC on the paper model.
    pub fn paper_default() -> Self {
        // The embedded file is tested to parse; a failure here is a build defect, not user input.
        Self::from_toml_str(PAPER_HELIX_TOML).expect("embedded paper scenario is valid")
    }

    /// The scenario as TOML (empty if it cannot be serialised).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// `computation_delay_s`, `[sensors]` and `[estimator]`: each table's ranges, the sensors an estimator needs, and
    /// no `disturbance.sensing` beside an estimator (which of the two would the controller see?).
    fn validate_avionics(&self) -> Result<(), FieldError> {
        crate::error::non_negative("computation_delay_s", self.computation_delay_s)?;
        if self.computation_delay_s > 1.0 || self.computation_delay_s > self.duration_s {
            return Err(FieldError::new(
                "computation_delay_s",
                format!("{} s is past 1 s or the flight: no flight computer lags that long", self.computation_delay_s),
            ));
        }
        let sensors = self.sensors.unwrap_or_default();
        if let Some(s) = &self.sensors {
            s.validate().within("sensors")?;
        }
        if let Some(e) = &self.estimator {
            e.validate(&sensors)?;
            if e.estimates() && self.disturbance.sensing.is_some() {
                return Err(FieldError::new(
                    "disturbance.sensing",
                    format!(
                        "perturbs the true state a controller sees, but estimator.kind = \"{}\" shows it the estimate: remove [disturbance.sensing] (model the sensors under [sensors]) or set estimator.kind = \"truth\"",
                        e.name()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Range checks; the error names the full dotted key.
    pub fn validate(&self) -> Result<(), FieldError> {
        // The name becomes a folder (out/<name>): it must stay one folder inside out/.
        let n = self.name.as_str();
        if n.is_empty() || n.len() > 128 || n == "." || n == ".." || n.contains(['/', '\\', '\0']) || n.starts_with('.')
        {
            return Err(FieldError::new(
                "name",
                format!("`{n}`: a name of 1 to 128 characters without `/`, `\\` or a leading `.` (it names the output folder)"),
            ));
        }
        positive("duration_s", self.duration_s)?;
        positive("control_period_s", self.control_period_s)?;
        if self.control_period_s > self.duration_s {
            return Err(FieldError::new("control_period_s", "must not exceed duration_s"));
        }
        let samples = self.duration_s / self.control_period_s;
        if samples > MAX_SAMPLES as f64 {
            let sample_bytes = std::mem::size_of::<crate::sim::Sample>();
            return Err(FieldError::new(
                "duration_s",
                format!(
                    "{:.3e} control samples ({} s at {} s) would take {:.1} GB of log: at most {MAX_SAMPLES} samples ({:.1} GB); lengthen control_period_s or shorten the flight",
                    samples,
                    self.duration_s,
                    self.control_period_s,
                    samples * sample_bytes as f64 / 1e9,
                    MAX_SAMPLES as f64 * sample_bytes as f64 / 1e9
                ),
            ));
        }
        // The integrator's work: RK4 steps at least one per control period.
        if let SolverConfig::Rk4 { step_s } = self.solver {
            if step_s > 0.0 && step_s.is_finite() {
                let per_period = (self.control_period_s / step_s).ceil().max(1.0);
                let steps = per_period * samples.ceil();
                if steps > MAX_INTEGRATOR_STEPS as f64 {
                    return Err(FieldError::new(
                        "solver.step_s",
                        format!(
                            "{step_s} s over {} s of flight is {steps:.3e} RK4 steps: at most {MAX_INTEGRATOR_STEPS:.0e} (about a minute of work); lengthen the step",
                            self.duration_s
                        ),
                    ));
                }
            }
        }
        // Dormand-Prince's steps are its own, but never longer than max_step_s (0: no bound).
        if let SolverConfig::Dopri5 { max_step_s, .. } = self.solver {
            if max_step_s > 0.0 && max_step_s.is_finite() {
                let per_period = (self.control_period_s / max_step_s).ceil().max(1.0);
                let steps = per_period * samples.ceil();
                if steps > MAX_INTEGRATOR_STEPS as f64 {
                    return Err(FieldError::new(
                        "solver.max_step_s",
                        format!(
                            "{max_step_s} s over {} s of flight is at least {steps:.3e} Dormand-Prince steps: at most {MAX_INTEGRATOR_STEPS:.0e} (about a minute of work); raise it, or 0 for no bound",
                            self.duration_s
                        ),
                    ));
                }
            }
        }
        if let Some(sn) = self.disturbance.sensing {
            if sn.delay_s.is_finite() && sn.delay_s > self.duration_s {
                return Err(FieldError::new(
                    "disturbance.sensing.delay_s",
                    format!(
                        "{} s exceeds the flight ({} s): a delay line longer than the flight holds nothing",
                        sn.delay_s, self.duration_s
                    ),
                ));
            }
        }
        self.vehicle.validate().within("vehicle")?;
        self.plant.validate(&self.vehicle).within("plant")?;
        self.controller.validate().within("controller")?;
        let ctx = crate::control::BuildContext { rotors: self.plant.rotors(), control_period_s: self.control_period_s };
        self.controller.validate_for(ctx).within("controller")?;
        self.trajectory.validate().within("trajectory")?;
        if let Some(y) = &self.yaw {
            y.validate().within("yaw")?;
        }
        self.solver.validate().within("solver")?;
        self.disturbance.validate().within("disturbance")?;
        self.validate_avionics()?;
        if let Initial::State(init) = &self.initial {
            let st = [
                ("position_m", init.position_m),
                ("velocity_mps", init.velocity_mps),
                ("euler_rad", init.euler_rad),
                ("euler_rate_radps", init.euler_rate_radps),
            ];
            for (k, v) in st {
                if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                    return Err(FieldError::new(format!("initial.{k}[{i}]"), "initial state values must be finite"));
                }
            }
        }
        positive("max_tilt_rad", self.limits.max_tilt_rad).within("limits")?;
        positive("max_position_error_m", self.limits.max_position_error_m).within("limits")?;
        let ts = self.metrics.settle_time_s;
        if !(ts.is_finite() && ts >= 0.0 && ts < self.duration_s) {
            return Err(FieldError::new("metrics.settle_time_s", format!("{ts} must lie in [0, duration_s)")));
        }
        positive("hf_cutoff_hz", self.metrics.hf_cutoff_hz).within("metrics")?;
        positive("settling_tolerance_m", self.metrics.settling_tolerance_m).within("metrics")?;
        if self.output.log_every == 0 {
            return Err(FieldError::new(
                "output.log_every",
                "must be at least 1 (keep every n-th control sample in the log; 1 keeps all)",
            ));
        }
        if self.output.every == 0 {
            return Err(FieldError::new("output.every", "must be at least 1 (write every n-th sample)"));
        }
        Ok(())
    }

    /// The trajectory to fly, built once (waypoints solved, a CSV file read and fitted), with
    /// the yaw reference applied. Keys of errors are full (`trajectory.file`, `yaw.rate_radps`).
    pub fn build_trajectory(&self) -> Result<BuiltTrajectory, FieldError> {
        self.trajectory.build(self.yaw.as_ref(), self.duration_s)
    }

    /// The state the flight starts from, on the built trajectory (for `"on_reference"`).
    pub fn initial_state(&self, trajectory: &dyn Trajectory) -> VehicleState {
        match self.initial {
            Initial::State(s) => s.into(),
            Initial::OnReference => {
                use crate::control::geometry::{attitude_from_thrust, flatness_rates};
                use nalgebra::Vector3;
                let r = trajectory.reference(0.0);
                let g = self.vehicle.gravity_mps2;
                let f = Vector3::from(r.pos[2]) + Vector3::new(0.0, 0.0, g);
                let rd = attitude_from_thrust(f, r.yaw[0]);
                // Unit mass: the rates depend on the thrust per unit mass only.
                let w = flatness_rates(&rd, Vector3::from(r.pos[3]), r.yaw[1], 1.0, f.norm());
                let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rd);
                let (euler, rates) = crate::state::paper_euler(&q, &w);
                VehicleState { position_m: r.pos[0], velocity_mps: r.pos[1], euler_rad: euler, euler_rate_radps: rates }
            }
        }
    }

    /// Makes the relative file paths of a scenario read from `dir` (a CSV trajectory) relative
    /// to that folder, as a user writing the file means them, and absolute (the scenario.toml
    /// a run folder records then flies again from any working directory). An absolute path is
    /// left as it is.
    pub fn resolve_paths(&mut self, dir: &std::path::Path) {
        if let TrajectoryConfig::Csv(c) = &mut self.trajectory {
            let p = std::path::Path::new(&c.file);
            if p.is_relative() && !c.file.is_empty() {
                let joined = dir.join(p);
                // `absolute` only fails without a working directory: the joined path then.
                let full = std::path::absolute(&joined).unwrap_or(joined);
                c.file = full.to_string_lossy().into_owned();
            }
        }
    }

    /// The controller's model of the vehicle: its own `nominal` where given, else the plant's,
    /// with the mismatch entry of the disturbance applied.
    pub fn controller_nominal(&self) -> VehicleParams {
        self.disturbance.nominal_for_controller(self.controller.nominal().unwrap_or(self.vehicle))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A missing top-level key is named as itself, not under the table the file starts with.
    #[test]
    fn a_missing_top_level_key_is_not_put_under_the_first_table() {
        let e = Scenario::from_toml_str("[plant]\nmodel = \"rigid_body\"\n").unwrap_err();
        assert!(!e.key.contains('.'), "{e:?}");
        assert!(e.message.contains(&format!("missing field `{}`", e.key)), "{e:?}");
        // A missing key of a table is still named under it.
        let e = Scenario::from_toml_str(
            "name = \"x\"\nduration_s = 5.0\ncontrol_period_s = 0.001\n[trajectory]\nkind = \"hover\"\n",
        )
        .unwrap_err();
        assert_eq!(e.key, "trajectory.position_m", "{e:?}");
    }

    #[test]
    fn embedded_default_is_the_paper_helix() {
        let s = Scenario::paper_default();
        assert_eq!(s.vehicle, VehicleParams::default());
        assert_eq!(s.trajectory, TrajectoryConfig::default());
        assert_eq!(s.controller, ControllerConfig::default());
        assert_eq!(s.duration_s, 100.0);
    }

    #[test]
    fn examples_parse() {
        for f in [
            "paper_helix_bsc.toml",
            "paper_circle_bsc.toml",
            "paper_helix_fbsc.toml",
            "rigid_helix_wind_rotor_loss.toml",
            "rigid_figure_eight_se3.toml",
        ] {
            let path = format!("{}/../../examples/{f}", env!("CARGO_MANIFEST_DIR"));
            let src = std::fs::read_to_string(&path).unwrap();
            Scenario::from_toml_str(&src).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
    }

    #[test]
    fn errors_name_key_and_line() {
        let base = PAPER_HELIX_TOML;
        let bad_mass = base.replace("mass_kg = 0.8", "mass_kg = -0.8");
        let e = Scenario::from_toml_str(&bad_mass).unwrap_err();
        assert_eq!(e.key, "vehicle.mass_kg");
        let want = base.lines().position(|l| l.starts_with("mass_kg")).unwrap() + 1;
        assert_eq!(e.line, Some(want));

        let unknown = base.replace("mass_kg = 0.8", "mass_kg = 0.8\nmas = 1.0");
        let e = Scenario::from_toml_str(&unknown).unwrap_err();
        assert!(e.message.contains("unknown field `mas`"), "{e}");
        assert_eq!(e.line, Some(want + 1));

        let wrong_type = base.replace("duration_s = 100.0", "duration_s = \"long\"");
        let e = Scenario::from_toml_str(&wrong_type).unwrap_err();
        assert!(e.line.is_some(), "{e}");

        let zero = base.replace("control_period_s = 0.001", "control_period_s = 0.0");
        let e = Scenario::from_toml_str(&zero).unwrap_err();
        assert_eq!(e.key, "control_period_s");

        let nan = base.replace("k_z = 1.0", "k_z = nan");
        let e = Scenario::from_toml_str(&nan).unwrap_err();
        assert_eq!(e.key, "controller.gains.k_z");
        assert!(e.line.is_some());
    }

    /// A wrong type inside an array-of-tables entry read through a tagged enum (a gust's scalar
    /// `peak_mps`): the error names that entry's key and its own line, not the first entry's.
    #[test]
    fn type_errors_in_array_entries_name_the_entry_key_and_its_line() {
        let base = PAPER_HELIX_TOML.replace(
            "# [[disturbance.sine]]",
            "[[disturbance.wind]]\nkind = \"constant\"\nvelocity_mps = [1.0, 0.0, 0.0]\n\n[[disturbance.wind]]\nkind = \"gust\"\nstart_s = 1.0\nlength_s = 2.0\npeak_mps = 4.0\n# [[disturbance.sine]]",
        );
        let e = Scenario::from_toml_str(&base).unwrap_err();
        assert_eq!(e.key, "disturbance.wind[1].peak_mps", "{e}");
        let want = base.lines().position(|l| l.starts_with("peak_mps = 4.0")).unwrap() + 1;
        assert_eq!(e.line, Some(want), "{e}");
        assert!(e.message.contains("array"), "{e}");
        // The same in the first entry, and a list of another table (`[[disturbance.payload]]`).
        let first = base.replace("velocity_mps = [1.0, 0.0, 0.0]", "velocity_mps = \"fast\"");
        let first = first.replace("peak_mps = 4.0", "peak_mps = [4.0, 0.0, 0.0]");
        let e = Scenario::from_toml_str(&first).unwrap_err();
        assert_eq!(e.key, "disturbance.wind[0].velocity_mps", "{e}");
        assert_eq!(e.line, Some(first.lines().position(|l| l.starts_with("velocity_mps = \"fast\"")).unwrap() + 1));
    }

    #[test]
    fn nested_errors_name_the_full_key_and_its_line() {
        let base = PAPER_HELIX_TOML.replace(
            "# [[disturbance.sine]]",
            "[[disturbance.wind]]\nkind = \"constant\"\nvelocity_mps = [1.0, 0.0, 0.0]\n\n[[disturbance.wind]]\nkind = \"gust\"\npeak_mps = [0.0, 1.0, 0.0]\nstart_s = 1.0\nlength_s = -2.0\n# [[disturbance.sine]]",
        );
        let e = Scenario::from_toml_str(&base).unwrap_err();
        assert_eq!(e.key, "disturbance.wind[1].length_s");
        let want = base.lines().position(|l| l.starts_with("length_s = -2.0")).unwrap() + 1;
        assert_eq!(e.line, Some(want), "{e}");

        let rotor = PAPER_HELIX_TOML
            .replace("[controller]", "[plant.rigid_body.rotor]\nmax_speed_radps = -1.0\n\n[controller]");
        let e = Scenario::from_toml_str(&rotor).unwrap_err();
        assert_eq!(e.key, "plant.rigid_body.rotor.max_speed_radps");
        let want = rotor.lines().position(|l| l.starts_with("max_speed_radps")).unwrap() + 1;
        assert_eq!(e.line, Some(want));

        let boundary = PAPER_HELIX_TOML.replace("kind = \"sgn\"", "kind = \"sat\"\nboundary = [0.1, 0.1, -0.1, 0.1]");
        let e = Scenario::from_toml_str(&boundary).unwrap_err();
        assert_eq!(e.key, "controller.switching.boundary[2]");
        assert!(e.line.is_some());
    }
}
