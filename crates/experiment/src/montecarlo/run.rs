//! Flying a sweep: chunks of flights on all cores, each chunk appended to sweep.csv in flight
//! order (the file is streamed, not atomic: a kill leaves whole chunks and perhaps a cut-off last
//! row, which `resume` drops before continuing), shards, and the resume scan.

use super::{FlightResult, FlightRow, FlownNumbers, SweepSpec};
use crate::report::{csv_line, sweep_header, sweep_record};
use crate::RunError;
use rayon::prelude::*;
use rotorlab::fly_scenario;
use std::io::Write;
use std::path::Path;

/// Flies flight k with one controller.
pub fn fly_row(spec: &SweepSpec, k: usize, controller: &str) -> FlightRow {
    let result = match spec.scenario(k, controller).and_then(|sc| fly_scenario(&sc).map_err(|e| e.to_string())) {
        Err(why) => FlightResult::Invalid(why),
        Ok(r) => FlightResult::Flown(FlownNumbers::new(r.flight.outcome, &r.metrics)),
    };
    FlightRow { flight: k, controller: controller.to_string(), sampled: spec.sample(k), result }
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
        // In u128: k * flights overflows usize for large sweeps.
        Some((k, n)) => {
            let at = |j: usize| ((j as u128 * flights as u128) / n.max(1) as u128) as usize;
            at(k - 1)..at(k)
        }
    }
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
) -> Result<usize, RunError> {
    std::fs::create_dir_all(dir).map_err(|e| RunError::io(dir, e))?;
    let path = dir.join("sweep.csv");
    let io = |e| RunError::io(&path, e);
    let header = csv_line(&sweep_header(spec));
    let range = shard_range(spec.flights, opts.shard);
    let mut start = range.start;
    if opts.resume && path.exists() {
        let text = std::fs::read_to_string(&path).map_err(io)?;
        let (keep, next) = completed_prefix(&text, &header, spec.controllers.len(), range.start)
            .map_err(|m| RunError::Input(format!("{}: {m}", path.display())))?;
        std::fs::write(&path, keep).map_err(io)?;
        start = next;
    } else {
        std::fs::write(&path, &header).map_err(io)?;
    }
    let end = opts.stop_after.map(|n| (start + n).min(range.end)).unwrap_or(range.end);
    let total = range.end - range.start;
    let done = std::sync::atomic::AtomicUsize::new(start - range.start);
    let chunk = opts.chunk.unwrap_or(32).max(1);
    let mut file = std::fs::OpenOptions::new().append(true).open(&path).map_err(io)?;
    let mut k0 = start;
    while k0 < end {
        let k1 = (k0 + chunk).min(end);
        let rows: Vec<String> = (k0..k1)
            .into_par_iter()
            .map(|k| {
                let text: String =
                    spec.controllers.iter().map(|c| csv_line(&sweep_record(&fly_row(spec, k, c)))).collect();
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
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
