//! Errors of campaigns: bad input (exit 2 at the CLI) or a file that could not be read or
//! written (exit 3).

use rotorlab::{FieldError, ScenarioError};

/// Why a campaign or a run folder failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A value the user wrote (a scenario, a spec, a flag): fix the input.
    #[error("{0}")]
    Input(String),
    /// A file could not be read or written.
    #[error("`{path}`: {cause}")]
    Io {
        /// The file.
        path: String,
        /// What the file system said.
        cause: std::io::Error,
    },
    /// A file this crate wrote (or should have) is not in the expected form.
    #[error("`{path}` line {line}: {what}")]
    Format {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong there.
        what: String,
    },
}

impl RunError {
    /// A [`RunError::Io`] on `path`.
    pub fn io(path: &std::path::Path, cause: std::io::Error) -> Self {
        RunError::Io { path: path.display().to_string(), cause }
    }

    /// True where the user's input is at fault (exit code 2), not the file system.
    pub fn is_input(&self) -> bool {
        matches!(self, RunError::Input(_) | RunError::Format { .. })
    }
}

impl From<FieldError> for RunError {
    fn from(e: FieldError) -> Self {
        RunError::Input(e.to_string())
    }
}

impl From<ScenarioError> for RunError {
    fn from(e: ScenarioError) -> Self {
        RunError::Input(e.to_string())
    }
}
