//! Joining the sweep.csv of several shards into one, in flight order, refusing overlaps.

use crate::RunError;
use std::path::PathBuf;

/// The merged CSV text.
pub fn merge(inputs: &[PathBuf]) -> Result<String, RunError> {
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, usize, String)> = Vec::new();
    for (fi, p) in inputs.iter().enumerate() {
        let text = std::fs::read_to_string(p).map_err(|e| RunError::Input(format!("{}: {e}", p.display())))?;
        let mut lines = text.split_inclusive('\n');
        let h = lines.next().unwrap_or("").to_string();
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => {
                return Err(RunError::Input(format!(
                    "{}: a different header from {}",
                    p.display(),
                    inputs[0].display()
                )))
            }
            _ => {}
        }
        for (li, l) in lines.enumerate() {
            if !l.ends_with('\n') {
                return Err(RunError::Input(format!(
                    "{}: the last row is cut off (resume that shard first)",
                    p.display()
                )));
            }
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
    Ok(out)
}
