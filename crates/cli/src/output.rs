//! The one overwrite policy of every command that writes an output folder (README, "Output
//! folders"): a folder that is absent or empty, or that holds the previous output of the same job
//! (the same command on the same inputs: a rerun), is written; anything else is refused unless
//! `--force`. A job that resumes (sweep, tune) never discards its own flown work on a rerun:
//! `--resume` continues it (under that job's own checks), `--force` starts anew.
//! Each command marks its folder with `MARKER` (the command and a fingerprint of its inputs).

use crate::BadInput;
use anyhow::{Context, Result};
use std::path::Path;

/// The file that names the job whose output a folder holds.
pub const MARKER: &str = ".rotorlab-job.json";

/// Where each command's `--help` points for the rule.
pub const POLICY: &str = "README, \"Output folders\"";

/// One job: the command, what its inputs are called ("scenario", "spec", "runs", "arguments") and
/// their fingerprint.
pub struct Job {
    command: &'static str,
    inputs: &'static str,
    fingerprint: String,
    resumable: bool,
}

impl Job {
    /// `rotorlab COMMAND` on inputs named `inputs`, whose full text (file contents and the flags
    /// that change the results) is `identity`.
    pub fn new(command: &'static str, inputs: &'static str, identity: &str) -> Self {
        Self { command, inputs, fingerprint: rotorlab_experiment::fs::fingerprint(identity), resumable: false }
    }

    /// A job with `--resume` (sweep, tune): the refusal says so.
    pub fn resumable(mut self) -> Self {
        self.resumable = true;
        self
    }

    fn marker_text(&self) -> String {
        serde_json::json!({ "command": self.command, "inputs": self.inputs, "fingerprint": self.fingerprint })
            .to_string()
    }
}

/// Applies the policy to `out` (created by its `FolderLock` already, or absent) and, where it may
/// be written, marks it as `job`'s. `resume`: the job continues what the folder holds, checked by
/// its own resume (sweep.json, checkpoint.json), so only another command's folder is refused.
pub fn claim(out: &Path, job: &Job, force: bool, resume: bool) -> Result<()> {
    let marker = out.join(MARKER);
    let old: Option<serde_json::Value> =
        std::fs::read_to_string(&marker).ok().and_then(|t| serde_json::from_str(&t).ok());
    let old_command = old.as_ref().and_then(|v| v["command"].as_str().map(str::to_string));
    let same_command = old_command.as_deref() == Some(job.command);
    let same_job = same_command && old.as_ref().and_then(|v| v["fingerprint"].as_str()) == Some(&job.fingerprint);
    let others: Vec<String> = match std::fs::read_dir(out) {
        Ok(entries) => entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n != MARKER && n != rotorlab_experiment::fs::LOCK_FILE)
            .collect(),
        Err(_) => Vec::new(),
    };
    if job.resumable && same_job && !resume && !force && !others.is_empty() {
        // A rerun would discard the flights this job has flown already.
        return Err(BadInput(format!(
            "`{}` holds this `rotorlab {}` already: continue it with --resume, or start anew with --force ({POLICY})",
            out.display(),
            job.command
        ))
        .into());
    }
    let allowed = force || others.is_empty() || same_job || (resume && (same_command || old_command.is_none()));
    if !allowed {
        let holds = match (&old_command, same_command) {
            (Some(_), true) => format!("the output of `rotorlab {}` on different {}", job.command, job.inputs),
            (Some(c), false) => format!("the output of `rotorlab {c}`, not of `rotorlab {}`", job.command),
            (None, _) => {
                let mut names = others.clone();
                names.sort();
                format!("files no rotorlab job marked as its own (`{}` ...)", names[0])
            }
        };
        return Err(BadInput(format!(
            "`{}` holds {holds}: choose another folder with --out DIR, or pass --force to overwrite it ({POLICY})",
            out.display()
        ))
        .into());
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating `{}`", out.display()))?;
    rotorlab_experiment::fs::write_text(&marker, &job.marker_text())
        .with_context(|| format!("marking `{}` as this job's", out.display()))?;
    Ok(())
}

/// The fingerprint text of an optional input file: its contents (or its path, where unreadable:
/// reading it reports that later).
pub fn file_identity(path: Option<&Path>) -> String {
    match path {
        None => String::new(),
        Some(p) => std::fs::read_to_string(p).unwrap_or_else(|_| p.display().to_string()),
    }
}
