//! Monte Carlo sweeps: distributions over any numeric scenario field, N flights on all cores,
//! seeded so that flight k is the same whatever the thread count, streamed to CSV in flight order
//! (an interrupted sweep keeps what finished; `resume` continues it), sharded for clusters and
//! merged back.

use super::paper::{switching, PaperController, PaperSettings};
use super::run;
use crate::metrics::INPUTS;
use crate::scenario::Scenario;
use crate::sim::Outcome;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, LogNormal, Normal};
use rayon::prelude::*;
use serde::Deserialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A sweep specification error, naming the field.
#[derive(Debug, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SpecError {
    pub field: String,
    pub message: String,
}

fn spec_err(field: impl Into<String>, message: impl Into<String>) -> SpecError {
    SpecError { field: field.into(), message: message.into() }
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

/// A distribution over one field.
#[derive(Debug, Clone, PartialEq)]
pub enum Dist {
    Uniform { min: f64, max: f64 },
    Normal { mean: f64, std: f64 },
    LogNormal { mu: f64, sigma: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    pub field: String,
    pub dist: Dist,
}

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    pub flights: usize,
    pub seed: u64,
    pub controllers: Vec<String>,
    pub vary: Vec<Vary>,
    /// The base scenario as a TOML value, with `set` applied.
    base: toml::Value,
    seed_is_user_set: bool,
}

/// One step of a field path: `a.b[2].c`.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn parse_path(p: &str) -> Result<Vec<Seg>, String> {
    let mut segs = Vec::new();
    for part in p.split('.') {
        let (key, rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return Err(format!("`{p}` is not a field path like `vehicle.mass_kg` or `disturbance.wind[0].w20_mps`"));
        }
        segs.push(Seg::Key(key.to_string()));
        let mut r = rest;
        while let Some(s) = r.strip_prefix('[') {
            let (n, after) = s.split_once(']').ok_or_else(|| format!("`{p}`: unclosed `[`"))?;
            segs.push(Seg::Index(n.parse().map_err(|_| format!("`{p}`: `{n}` is not an index"))?));
            r = after;
        }
        if !r.is_empty() {
            return Err(format!("`{p}`: unexpected `{r}`"));
        }
    }
    Ok(segs)
}

/// Sets `path` in a TOML value, creating tables on the way (an unknown key is caught when the
/// scenario is read back, with its name).
fn set_path(v: &mut toml::Value, path: &str, x: toml::Value) -> Result<(), String> {
    let segs = parse_path(path)?;
    let mut cur = v;
    for (i, s) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        match s {
            Seg::Key(k) => {
                let t = cur
                    .as_table_mut()
                    .ok_or_else(|| format!("`{path}`: `{k}` is inside something that is not a table"))?;
                if last {
                    t.insert(k.clone(), x);
                    return Ok(());
                }
                let next_is_index = matches!(segs[i + 1], Seg::Index(_));
                cur = t.entry(k.clone()).or_insert_with(|| {
                    if next_is_index {
                        toml::Value::Array(vec![])
                    } else {
                        toml::Value::Table(Default::default())
                    }
                });
            }
            Seg::Index(n) => {
                let a = cur
                    .as_array_mut()
                    .ok_or_else(|| format!("`{path}`: index [{n}] of something that is not a list"))?;
                let len = a.len();
                let slot = a.get_mut(*n).ok_or_else(|| {
                    format!("`{path}`: index [{n}] but the list has {len} entries (set the list first)")
                })?;
                if last {
                    *slot = x;
                    return Ok(());
                }
                cur = slot;
            }
        }
    }
    Ok(())
}

const CONTROLLERS: [&str; 4] = ["base", "bsc", "bsc_sat", "fbsc"];

impl SweepSpec {
    /// Parses a spec; `dir` resolves a relative `base` path.
    pub fn from_toml_str(src: &str, dir: &Path) -> Result<Self, SpecError> {
        let raw: RawSpec = toml::from_str(src).map_err(|e| {
            let line = e.span().map(|s| src[..s.start.min(src.len())].matches('\n').count() + 1);
            spec_err(line.map(|l| format!("line {l}")).unwrap_or_else(|| "spec".into()), e.message().to_string())
        })?;
        if raw.flights == 0 {
            return Err(spec_err("flights", "must be at least 1"));
        }
        let base_sc = match &raw.base {
            None => Scenario::paper_default(),
            Some(b) => {
                let p = dir.join(b);
                let text = std::fs::read_to_string(&p)
                    .map_err(|e| spec_err("base", format!("cannot read `{}`: {e}", p.display())))?;
                Scenario::from_toml_str(&text).map_err(|e| spec_err("base", format!("{}: {e}", p.display())))?
            }
        };
        let mut base = toml::Value::try_from(&base_sc).map_err(|e| spec_err("base", e.to_string()))?;
        for (k, v) in &raw.set {
            set_path(&mut base, k, v.clone()).map_err(|m| spec_err(format!("set.{k}"), m))?;
        }
        let sc: Scenario =
            base.clone().try_into().map_err(|e: toml::de::Error| spec_err("set", e.message().to_string()))?;
        sc.validate().map_err(|(t, k, m)| spec_err(format!("set: {t}.{k}"), m))?;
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
            if !CONTROLLERS.contains(&c.as_str()) {
                return Err(spec_err(
                    format!("controllers[{i}]"),
                    format!("`{c}`: expected one of {}", CONTROLLERS.join(", ")),
                ));
            }
        }
        let seed_is_user_set =
            raw.set.keys().any(|k| k == "disturbance.seed") || vary.iter().any(|v| v.field == "disturbance.seed");
        Ok(Self { flights: raw.flights, seed: raw.seed, controllers, vary, base, seed_is_user_set })
    }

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
                toml::Value::Integer(((self.seed.wrapping_add(k as u64)) >> 1) as i64),
            )?;
        }
        let mut sc: Scenario = v.try_into().map_err(|e: toml::de::Error| e.message().to_string())?;
        sc.name = format!("flight-{k}-{controller}");
        let c = match controller {
            "bsc" => Some(PaperController::Bsc),
            "bsc_sat" => Some(PaperController::BscSat),
            "fbsc" => Some(PaperController::Fbsc),
            _ => None,
        };
        if let Some(c) = c {
            sc.controller.switching = switching(c, &PaperSettings::default(), sc.control_period_s);
            sc.controller.name = Some(c.name().into());
        }
        sc.validate().map_err(|(t, key, m)| {
            format!("{}{key} {m}", if t.is_empty() { String::new() } else { format!("{t}.") })
        })?;
        Ok(sc)
    }

    pub fn header(&self) -> Vec<String> {
        let mut h: Vec<String> = vec!["flight".into(), "controller".into()];
        h.extend(self.vary.iter().map(|v| v.field.clone()));
        h.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
        h
    }
}

/// Columns after the sampled values.
pub const METRIC_COLUMNS: [&str; 12] = [
    "outcome",
    "diverged_at_s",
    "iae_x",
    "iae_y",
    "iae_z",
    "iae_xyz",
    "worst_rmse_after_ts_m",
    "worst_max_after_ts_m",
    "settling_time_s",
    "energy_total",
    "tv_per_s_total",
    "rotor_energy_j",
];

/// The metrics summarised per controller (indices into METRIC_COLUMNS).
const SUMMARISED: [usize; 8] = [5, 2, 3, 4, 6, 7, 9, 10];

fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// Flies flight k with one controller: its CSV row.
fn flight_row(spec: &SweepSpec, k: usize, controller: &str) -> Vec<String> {
    let mut row = vec![k.to_string(), controller.to_string()];
    row.extend(spec.sample(k).iter().map(|x| fmt(*x)));
    let tail = match spec.scenario(k, controller).and_then(|sc| run(&sc)) {
        Err(why) => {
            let mut t = vec!["invalid".to_string(), String::new()];
            t.extend((2..METRIC_COLUMNS.len()).map(|_| String::new()));
            t[1] = why.replace([',', '\n', '"'], ";");
            t
        }
        Ok(r) => {
            let m = &r.metrics;
            let (oc, at) = match r.flight.outcome {
                Outcome::Completed => ("flew", String::new()),
                Outcome::Diverged { t_s, .. } => ("diverged", fmt(t_s)),
            };
            let iae = |c: &str| m.tracking[c].whole.iae;
            let worst = |f: &dyn Fn(&str) -> f64| ["x", "y", "z"].iter().map(|c| f(c)).fold(0.0, f64::max);
            vec![
                oc.to_string(),
                at,
                fmt(iae("x")),
                fmt(iae("y")),
                fmt(iae("z")),
                fmt(iae("x") + iae("y") + iae("z")),
                fmt(worst(&|c| m.tracking[c].after_settle.rmse)),
                fmt(worst(&|c| m.tracking[c].after_settle.max_abs)),
                m.settling_time_s.map(fmt).unwrap_or_default(),
                fmt(INPUTS.iter().map(|i| m.inputs[*i].energy).sum()),
                fmt(INPUTS.iter().map(|i| m.inputs[*i].total_variation_per_s).sum()),
                m.rotor_energy_j.map(fmt).unwrap_or_default(),
            ]
        }
    };
    row.extend(tail);
    row
}

/// Options of one sweep run.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// (K, N): the K-th (1-based) of N contiguous slices of the flights.
    pub shard: Option<(usize, usize)>,
    /// Continue an interrupted sweep in the same folder.
    pub resume: bool,
    /// Stop after this many flights of this run (tests: an interruption).
    pub stop_after: Option<usize>,
    /// Flights per chunk written at once (default 32).
    pub chunk: Option<usize>,
}

/// The flights of a shard.
pub fn shard_range(flights: usize, shard: Option<(usize, usize)>) -> std::ops::Range<usize> {
    match shard {
        None => 0..flights,
        Some((k, n)) => (k - 1) * flights / n..k * flights / n,
    }
}

fn csv_line(cells: &[String]) -> String {
    let mut w = csv::WriterBuilder::new().has_headers(false).from_writer(Vec::new());
    let _ = w.write_record(cells);
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// Complete flights at the start of an existing sweep CSV: (rows text to keep, next flight).
fn completed_prefix(text: &str, header: &str, per_flight: usize, first: usize) -> Result<(String, usize), String> {
    let mut lines = text.split_inclusive('\n');
    let h = lines.next().unwrap_or("");
    if h.trim_end() != header.trim_end() {
        return Err("the existing sweep.csv has another header: a different spec? remove it or drop --resume".into());
    }
    let mut keep = String::from(h);
    let mut next = first;
    let mut pending: Vec<&str> = Vec::new();
    for l in lines {
        if !l.ends_with('\n') {
            break; // a row cut off mid-write
        }
        let k: usize =
            l.split(',').next().and_then(|s| s.parse().ok()).ok_or("a row of sweep.csv has no flight number")?;
        if k != next {
            return Err(format!("sweep.csv jumps from flight {next} to {k}"));
        }
        pending.push(l);
        if pending.len() == per_flight {
            keep.extend(pending.drain(..));
            next += 1;
        }
    }
    Ok((keep, next))
}

/// Runs (or resumes) a sweep into `dir/sweep.csv`; `progress(done, total)` after each flight.
/// Returns the number of flights flown by this call.
pub fn run_sweep(
    spec: &SweepSpec,
    dir: &Path,
    opts: &SweepOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<usize, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join("sweep.csv");
    let header = csv_line(&spec.header());
    let range = shard_range(spec.flights, opts.shard);
    let mut start = range.start;
    if opts.resume && path.exists() {
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let (keep, next) = completed_prefix(&text, &header, spec.controllers.len(), range.start)?;
        std::fs::write(&path, keep).map_err(|e| format!("{}: {e}", path.display()))?;
        start = next;
    } else {
        std::fs::write(&path, &header).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let end = opts.stop_after.map(|n| (start + n).min(range.end)).unwrap_or(range.end);
    let total = range.end - range.start;
    let done = std::sync::atomic::AtomicUsize::new(start - range.start);
    let chunk = opts.chunk.unwrap_or(32).max(1);
    let mut file =
        std::fs::OpenOptions::new().append(true).open(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut k0 = start;
    while k0 < end {
        let k1 = (k0 + chunk).min(end);
        let rows: Vec<String> = (k0..k1)
            .into_par_iter()
            .map(|k| {
                let text: String = spec.controllers.iter().map(|c| csv_line(&flight_row(spec, k, c))).collect();
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(d, total);
                text
            })
            .collect();
        // In flight order, whatever order the threads finished in.
        for r in rows {
            file.write_all(r.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))?;
        }
        file.flush().map_err(|e| format!("{}: {e}", path.display()))?;
        k0 = k1;
    }
    Ok(end - start)
}

/// Statistics of one metric for one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Stat {
    pub mean: f64,
    pub median: f64,
    pub p95: f64,
}

fn stat(mut v: Vec<f64>) -> Stat {
    if v.is_empty() {
        return Stat { mean: f64::NAN, median: f64::NAN, p95: f64::NAN };
    }
    v.sort_by(f64::total_cmp);
    let q = |p: f64| {
        // Linear interpolation between closest ranks.
        let x = p * (v.len() - 1) as f64;
        let (i, f) = (x.floor() as usize, x - x.floor());
        if i + 1 < v.len() {
            v[i] * (1.0 - f) + v[i + 1] * f
        } else {
            v[i]
        }
    };
    Stat { mean: v.iter().sum::<f64>() / v.len() as f64, median: q(0.5), p95: q(0.95) }
}

/// Summary per controller of a sweep CSV: (Markdown, CSV).
pub fn summarize(csv_text: &str) -> Result<(String, String), String> {
    let mut rd = csv::ReaderBuilder::new().from_reader(csv_text.as_bytes());
    let header: Vec<String> = rd.headers().map_err(|e| e.to_string())?.iter().map(str::to_string).collect();
    let col = |n: &str| header.iter().position(|h| h == n).ok_or(format!("sweep.csv lacks column `{n}`"));
    let (c_ctl, c_out) = (col("controller")?, col("outcome")?);
    let mcols: Vec<usize> = SUMMARISED.iter().map(|i| col(METRIC_COLUMNS[*i])).collect::<Result<_, _>>()?;
    let mut order: Vec<String> = Vec::new();
    // Per controller: flew, diverged, invalid, and each summarised metric's values.
    type Tally = (usize, usize, usize, Vec<Vec<f64>>);
    let mut data: std::collections::HashMap<String, Tally> = Default::default();
    for rec in rd.records() {
        let rec = rec.map_err(|e| e.to_string())?;
        let c = rec.get(c_ctl).unwrap_or("").to_string();
        if !data.contains_key(&c) {
            order.push(c.clone());
        }
        let e = data.entry(c).or_insert_with(|| (0, 0, 0, vec![Vec::new(); mcols.len()]));
        match rec.get(c_out).unwrap_or("") {
            "flew" => {
                e.0 += 1;
                for (j, &mc) in mcols.iter().enumerate() {
                    if let Some(v) = rec.get(mc).and_then(|s| s.parse::<f64>().ok()) {
                        e.3[j].push(v);
                    }
                }
            }
            "diverged" => e.1 += 1,
            _ => e.2 += 1,
        }
    }
    let mut md = String::from("| controller | flew | diverged | invalid | failure rate |");
    let mut csv_out = String::from("controller,flew,diverged,invalid,failure_rate");
    for &i in &SUMMARISED {
        md.push_str(&format!(" {} mean / median / p95 |", METRIC_COLUMNS[i]));
        for s in ["mean", "median", "p95"] {
            csv_out.push_str(&format!(",{}_{s}", METRIC_COLUMNS[i]));
        }
    }
    md.push('\n');
    md.push_str(&format!("|{}\n", "---|".repeat(5 + SUMMARISED.len())));
    csv_out.push('\n');
    for c in &order {
        let (f, d, inv, vals) = &data[c];
        let rate = if f + d > 0 { *d as f64 / (f + d) as f64 } else { f64::NAN };
        md.push_str(&format!("| {c} | {f} | {d} | {inv} | {:.3} |", rate));
        csv_out.push_str(&format!("{c},{f},{d},{inv},{}", fmt(rate)));
        for v in vals {
            let s = stat(v.clone());
            md.push_str(&format!(" {:.4} / {:.4} / {:.4} |", s.mean, s.median, s.p95));
            csv_out.push_str(&format!(",{},{},{}", fmt(s.mean), fmt(s.median), fmt(s.p95)));
        }
        md.push('\n');
        csv_out.push('\n');
    }
    Ok((md, csv_out))
}

/// Joins shard CSVs (same header) into one, in flight order, refusing overlaps.
pub fn merge(inputs: &[PathBuf]) -> Result<String, String> {
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, usize, String)> = Vec::new();
    for (fi, p) in inputs.iter().enumerate() {
        let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let mut lines = text.split_inclusive('\n');
        let h = lines.next().unwrap_or("").to_string();
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => {
                return Err(format!("{}: a different header from {}", p.display(), inputs[0].display()))
            }
            _ => {}
        }
        for (li, l) in lines.enumerate() {
            if !l.ends_with('\n') {
                return Err(format!("{}: the last row is cut off (resume that shard first)", p.display()));
            }
            let k: usize = l.split(',').next().and_then(|s| s.parse().ok()).ok_or(format!(
                "{}: row {} has no flight number",
                p.display(),
                li + 2
            ))?;
            rows.push((k, fi * 1_000_000_000 + li, l.to_string()));
        }
    }
    rows.sort_by_key(|r| (r.0, r.1));
    for w in rows.windows(2) {
        if w[0].0 == w[1].0 && w[0].1 / 1_000_000_000 != w[1].1 / 1_000_000_000 {
            return Err(format!("flight {} is in two inputs: shards overlap", w[0].0));
        }
    }
    let mut out = header.unwrap_or_default();
    for r in rows {
        out.push_str(&r.2);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse_and_set() {
        assert_eq!(
            parse_path("a.b[2].c").unwrap(),
            vec![Seg::Key("a".into()), Seg::Key("b".into()), Seg::Index(2), Seg::Key("c".into())]
        );
        assert!(parse_path("a..b").is_err());
        let mut v: toml::Value = toml::from_str("[x]\ny = [1.0, 2.0]\n").unwrap();
        set_path(&mut v, "x.y[1]", toml::Value::Float(5.0)).unwrap();
        assert_eq!(v["x"]["y"][1].as_float(), Some(5.0));
        assert!(set_path(&mut v, "x.y[7]", toml::Value::Float(5.0)).is_err());
    }

    #[test]
    fn quantiles() {
        let s = stat((1..=101).map(|x| x as f64).collect());
        assert_eq!((s.mean, s.median, s.p95), (51.0, 51.0, 96.0));
    }
}
