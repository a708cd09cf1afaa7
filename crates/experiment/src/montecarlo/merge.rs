//! Joining the sweep.csv of several shards into one, in flight order: every shard must come from
//! the same spec (its sweep.json fingerprint), and together they must cover every flight once.

use super::run::SweepMeta;
use crate::RunError;
use std::path::PathBuf;

/// Checks the shards' sweep.json files: one fingerprint, no overlap, no gap. Returns the merged
/// meta (all flights).
pub fn check_shards(inputs: &[PathBuf]) -> Result<SweepMeta, RunError> {
    let mut metas = Vec::new();
    for p in inputs {
        let m = SweepMeta::read(&p.with_file_name("sweep.json"))?;
        metas.push((p.clone(), m));
    }
    let Some((p0, m0)) = metas.first().cloned() else {
        return Err(RunError::Input("no shards to merge".into()));
    };
    for (p, m) in &metas {
        if m.fingerprint != m0.fingerprint || m.flights != m0.flights || m.controllers != m0.controllers {
            return Err(RunError::Input(format!(
                "{}: another spec than {} (fingerprint {} vs {}): shards of one sweep only",
                p.display(),
                p0.display(),
                m.fingerprint,
                m0.fingerprint
            )));
        }
    }
    let mut ranges: Vec<(usize, usize, &PathBuf)> = metas.iter().map(|(p, m)| (m.start, m.end, p)).collect();
    ranges.sort();
    let mut at = 0;
    let mut gaps = Vec::new();
    for (s, e, p) in &ranges {
        if *s < at {
            return Err(RunError::Input(format!(
                "{}: flights [{s}, {e}) overlap another shard: shards overlap",
                p.display()
            )));
        }
        if *s > at {
            gaps.push(format!("[{at}, {s})"));
        }
        at = *e;
    }
    if at < m0.flights {
        gaps.push(format!("[{at}, {})", m0.flights));
    }
    if !gaps.is_empty() {
        return Err(RunError::Input(format!(
            "flights {} are in no shard: run the missing shards first",
            gaps.join(", ")
        )));
    }
    Ok(SweepMeta { start: 0, end: m0.flights, ..m0 })
}

/// The merged CSV text (the shards checked by `check_shards` first).
pub fn merge(inputs: &[PathBuf]) -> Result<String, RunError> {
    merged(inputs).map(|(text, _)| text)
}

/// The merged CSV text and the merged sweep.json.
pub fn merged(inputs: &[PathBuf]) -> Result<(String, SweepMeta), RunError> {
    let meta = check_shards(inputs)?;
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, usize, String)> = Vec::new();
    for (fi, p) in inputs.iter().enumerate() {
        let text = std::fs::read_to_string(p).map_err(|e| RunError::Input(format!("{}: {e}", p.display())))?;
        let mut lines = text.split_inclusive('\n');
        let h = lines.next().unwrap_or("").to_string();
        match &header {
            None => header = Some(h.clone()),
            Some(h0) if *h0 != h => {
                return Err(RunError::Input(format!(
                    "{}: a different header from {}",
                    p.display(),
                    inputs[0].display()
                )))
            }
            _ => {}
        }
        // Every row checked as `--resume` checks it, against this shard's own sweep.json: its
        // flights in order, each once, with the controllers in order and an outcome, and all of
        // them (a shard still running or cut off is not merged).
        let own = SweepMeta::read(&p.with_file_name("sweep.json"))?;
        let (len, next) = super::run::completed_prefix(&text, &h, &own)
            .map_err(|m| RunError::Input(format!("{}: {m}", p.display())))?;
        if len != text.len() || next != own.end {
            return Err(RunError::Input(format!(
                "{}: holds the complete flights [{}, {next}) of its shard [{}, {}){}: resume that shard first",
                p.display(),
                own.start,
                own.start,
                own.end,
                if len != text.len() { " and a cut-off or extra row after them" } else { "" }
            )));
        }
        for (li, l) in lines.enumerate() {
            let k: usize = l
                .split(',')
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| RunError::Input(format!("{}: row {} has no flight number", p.display(), li + 2)))?;
            rows.push((k, fi, l.to_string()));
        }
    }
    // Stable: rows of one flight keep their order within their file.
    rows.sort_by_key(|r| (r.0, r.1));
    for w in rows.windows(2) {
        if w[0].0 == w[1].0 && w[0].1 != w[1].1 {
            return Err(RunError::Input(format!("flight {} is in two inputs: shards overlap", w[0].0)));
        }
    }
    let mut out = header.unwrap_or_default();
    for r in rows {
        out.push_str(&r.2);
    }
    Ok((out, meta))
}
