//! Flying a sweep: chunks of flights on all cores, each chunk appended to sweep.csv in flight
//! order (the file is streamed, not atomic: a kill leaves whole chunks and perhaps a cut-off last
//! row, which `resume` drops before continuing), shards, and the resume scan.

use super::{FlightResult, FlightRow, FlownNumbers, SweepSpec};
use crate::report::{csv_line, sweep_header, sweep_record};
use crate::RunError;
use rayon::prelude::*;
use rotorlab::{fly_all_off, fly_scenario_logging, Logging, Scenario};
use std::io::Write;
use std::path::Path;

/// Flies flight k with one controller.
pub fn fly_row(spec: &SweepSpec, k: usize, controller: &str) -> FlightRow {
    let result = match spec
        .scenario(k, controller)
        .and_then(|sc| fly_scenario_logging(&sc, Logging::Off).map_err(|e| e.to_string()))
    {
        Err(why) => FlightResult::Invalid(why),
        Ok(r) => FlightResult::Flown(FlownNumbers::new(r.flight.outcome, &r.metrics)),
    };
    FlightRow { flight: k, controller: controller.to_string(), sampled: spec.sample(k), result }
}

/// Flies flights `ks` with one controller: row i is `fly_row(spec, ks.start + i, controller)`'s,
/// bit for bit. The flights go to `rotorlab::fly_all_off` together: rigid bodies that share a
/// trajectory (a sweep's usually do) fly side by side in lanes.
pub fn fly_rows(spec: &SweepSpec, ks: std::ops::Range<usize>, controller: &str) -> Vec<FlightRow> {
    let built: Vec<Result<Scenario, String>> = ks.clone().map(|k| spec.scenario(k, controller)).collect();
    let scs: Vec<Scenario> = built.iter().filter_map(|b| b.as_ref().ok().cloned()).collect();
    let mut flown = fly_all_off(&scs).into_iter();
    ks.zip(built)
        .map(|(k, b)| {
            let flew = b.and_then(|_| match flown.next() {
                Some(r) => r.map_err(|e| e.to_string()),
                None => Err("not flown".to_string()),
            });
            let result = match flew {
                Err(why) => FlightResult::Invalid(why),
                Ok(r) => FlightResult::Flown(FlownNumbers::new(r.flight.outcome, &r.metrics)),
            };
            FlightRow { flight: k, controller: controller.to_string(), sampled: spec.sample(k), result }
        })
        .collect()
}

/// Options of one sweep run.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// (K, N): the K-th (1-based) of N contiguous slices of the flights.
    pub shard: Option<(usize, usize)>,
    /// Continue an interrupted sweep in the same folder.
    pub resume: bool,
    /// Replace a previous sweep in the folder (without it, a folder holding one is refused).
    pub force: bool,
    /// Stop after this many flights of this run (tests: an interruption).
    pub stop_after: Option<usize>,
    /// Flights per chunk written at once (default 32).
    pub chunk: Option<usize>,
}

/// What `sweep.json` (written atomically beside sweep.csv) says of its rows.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweepMeta {
    /// Fingerprint of the spec the rows were flown under.
    pub fingerprint: String,
    /// Version of the program that wrote them.
    pub version: String,
    /// Flights in the whole sweep.
    pub flights: usize,
    /// The shard's flights, [start, end).
    pub start: usize,
    /// End of the shard's flights (exclusive).
    pub end: usize,
    /// The controllers' labels, in row order.
    pub controllers: Vec<String>,
}

impl SweepMeta {
    /// Reads and parses a sweep.json.
    pub fn read(path: &Path) -> Result<SweepMeta, RunError> {
        let text = crate::fs::read_input(path)
            .map_err(|e| RunError::Input(format!("{e} (a sweep folder holds sweep.csv and sweep.json)")))?;
        serde_json::from_str(&text)
            .map_err(|e| RunError::Input(format!("{}: not a rotorlab sweep.json ({e})", path.display())))
    }
}

/// The flights of a shard.
pub fn shard_range(flights: usize, shard: Option<(usize, usize)>) -> std::ops::Range<usize> {
    match shard {
        None => 0..flights,
        // In u128: k * flights overflows usize for large sweeps.
        Some((k, n)) => {
            let at = |j: usize| ((j as u128 * flights as u128) / n.max(1) as u128) as usize;
            at(k - 1)..at(k)
        }
    }
}

/// The complete flights at the start of an existing sweep.csv, each row checked: the byte
/// length of that prefix and the next flight. A cut-off last row (a kill mid-write) is not part of
/// the prefix; any other malformed row is an error naming its line.
pub(crate) fn completed_prefix(text: &str, header: &str, meta: &SweepMeta) -> Result<(usize, usize), String> {
    let mut lines = text.split_inclusive('\n');
    let h = lines.next().unwrap_or("");
    if h.trim_end() != header.trim_end() {
        return Err("sweep.csv has another header than this spec writes".into());
    }
    let fields = csv_field_count(header);
    let per_flight = meta.controllers.len();
    let mut len = h.len();
    let mut pending = 0usize;
    let mut pending_len = 0usize;
    let mut next = meta.start;
    for (i, l) in lines.enumerate() {
        let line = i + 2;
        if !l.ends_with('\n') {
            break; // a row cut off mid-write: dropped
        }
        let mut rd = csv::ReaderBuilder::new().has_headers(false).from_reader(l.as_bytes());
        let rec =
            rd.records().next().and_then(|r| r.ok()).ok_or_else(|| format!("sweep.csv line {line}: not a CSV row"))?;
        if rec.len() != fields {
            return Err(format!("sweep.csv line {line}: {} fields where the header has {fields}", rec.len()));
        }
        let k: usize =
            rec.get(0).and_then(|s| s.parse().ok()).ok_or(format!("sweep.csv line {line}: no flight number"))?;
        if k != next || k >= meta.end {
            return Err(format!(
                "sweep.csv line {line}: flight {k} where flight {next} of [{}, {}) was due",
                meta.start, meta.end
            ));
        }
        let want = &meta.controllers[pending];
        if rec.get(1) != Some(want.as_str()) {
            return Err(format!(
                "sweep.csv line {line}: controller `{}` where `{want}` was due",
                rec.get(1).unwrap_or("")
            ));
        }
        if !matches!(rec.get(fields - super::METRIC_COLUMNS.len()), Some("flew" | "diverged" | "invalid")) {
            return Err(format!("sweep.csv line {line}: no outcome"));
        }
        pending += 1;
        pending_len += l.len();
        if pending == per_flight {
            len += pending_len;
            pending = 0;
            pending_len = 0;
            next += 1;
        }
    }
    Ok((len, next))
}

fn csv_field_count(line: &str) -> usize {
    let mut rd = csv::ReaderBuilder::new().has_headers(false).from_reader(line.as_bytes());
    rd.records().next().and_then(|r| r.ok()).map(|r| r.len()).unwrap_or(0)
}

/// Runs (or resumes) a sweep into `dir/sweep.csv`; `progress(done, total)` after each flight.
/// Returns the number of flights flown by this call.
pub fn run_sweep(
    spec: &SweepSpec,
    dir: &Path,
    opts: &SweepOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<usize, RunError> {
    std::fs::create_dir_all(dir).map_err(|e| RunError::io(dir, e))?;
    let path = dir.join("sweep.csv");
    let meta_path = dir.join("sweep.json");
    let io = |e| RunError::io(&path, e);
    let header = csv_line(&sweep_header(spec));
    let range = shard_range(spec.flights, opts.shard);
    let meta = SweepMeta {
        fingerprint: spec.fingerprint(),
        version: env!("CARGO_PKG_VERSION").into(),
        flights: spec.flights,
        start: range.start,
        end: range.end,
        controllers: spec.controllers.clone(),
    };
    let mut start = range.start;
    let same_sweep = |old: &SweepMeta| {
        if *old != meta {
            return Err(RunError::Input(format!(
                "{}: these rows were written by another spec, shard or program version (fingerprint {} of flights [{}, {}), this one {} of [{}, {})): resume with that spec, or start anew with --force",
                path.display(), old.fingerprint, old.start, old.end, meta.fingerprint, meta.start, meta.end
            )));
        }
        Ok(())
    };
    if opts.resume && !path.exists() && meta_path.exists() {
        // Killed between sweep.json and sweep.csv's header: no rows yet; the same sweep starts them.
        same_sweep(&SweepMeta::read(&meta_path)?)?;
        crate::fs::write_text_durable(&path, &header)?;
    } else if opts.resume && path.exists() {
        same_sweep(&SweepMeta::read(&meta_path)?)?;
        let text = std::fs::read_to_string(&path).map_err(io)?;
        let (keep, next) =
            completed_prefix(&text, &header, &meta).map_err(|m| RunError::Input(format!("{}: {m}", path.display())))?;
        // Only a cut-off tail is removed; finished rows are never rewritten.
        if keep < text.len() {
            let f = std::fs::OpenOptions::new().write(true).open(&path).map_err(io)?;
            f.set_len(keep as u64).map_err(io)?;
            f.sync_all().map_err(io)?;
        }
        start = next;
    } else {
        if (path.exists() || meta_path.exists()) && !opts.force {
            return Err(RunError::Input(format!(
                "{} holds a sweep already: continue it with --resume, or replace it with --force",
                dir.display()
            )));
        }
        crate::fs::write_text_durable(&meta_path, &serde_json::to_string_pretty(&meta).unwrap_or_default())?;
        crate::fs::write_text_durable(&path, &header)?;
    }
    let end = opts.stop_after.map(|n| (start + n).min(range.end)).unwrap_or(range.end);
    let total = range.end - range.start;
    let done = std::sync::atomic::AtomicUsize::new(start - range.start);
    // Where the sweep (re)starts, before the first flight: a resumed sweep reports its kept rows.
    progress(start - range.start, total);
    let chunk = opts.chunk.unwrap_or(32).max(1);
    let mut file = std::fs::OpenOptions::new().append(true).open(&path).map_err(io)?;
    let mut k0 = start;
    while k0 < end {
        let k1 = (k0 + chunk).min(end);
        // Groups of `LANES` consecutive flights per controller (`fly_rows`: side by side in lanes
        // where they can be), the groups on all cores; each flight's rows in controller order.
        let lanes = rotorlab::sim::LANES;
        let rows: Vec<String> = (k0..k1)
            .step_by(lanes)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|g| {
                let ks = g..(g + lanes).min(k1);
                let per: Vec<Vec<FlightRow>> = spec.controllers.iter().map(|c| fly_rows(spec, ks.clone(), c)).collect();
                let text: String =
                    (0..ks.len()).flat_map(|i| per.iter().map(move |rows| csv_line(&sweep_record(&rows[i])))).collect();
                let d = done.fetch_add(ks.len(), std::sync::atomic::Ordering::Relaxed) + ks.len();
                progress(d, total);
                text
            })
            .collect();
        // In flight order, whatever order the threads finished in.
        for r in rows {
            file.write_all(r.as_bytes()).map_err(io)?;
        }
        file.flush().map_err(io)?;
        k0 = k1;
    }
    Ok(end - start)
}
