//! rotorlab-fuzzy: a general, fast fuzzy inference engine.
//!
//! - `system`: the description (variables, terms, rules, operators); `term`, `operator`, `defuzz`.
//! - `engine::Engine`: Mamdani and Takagi-Sugeno inference, no allocation per inference, with a
//!   `trace` of fired strengths and aggregated sets.
//! - `compiled::CompiledGrid2`: the fast path for two-input triangle grids with constant outputs.
//! - `format`: MATLAB `.fis`, fuzzylite `.fll` and IEC 61131-7 `.fcl`, read and written.
//! - `paper`: the 7x7 system of Abro et al. (2022).
//!
//! Policies: inputs outside their range are clamped by default (`OutOfRange`); an output for which
//! no rule fires takes its range's midpoint by default, as in MATLAB (`NoRuleFired`).
#![warn(missing_docs)]

pub mod compiled;
pub mod defuzz;
pub mod engine;
pub mod format;
pub mod operator;
pub mod paper;
mod rule_text;
pub mod system;
pub mod term;

pub use compiled::CompiledGrid2;
pub use defuzz::{Defuzzifier, Grid, Resolution};
pub use engine::{Engine, Trace};
pub use format::Format;
pub use operator::{Hedge, SNorm, TNorm};
pub use system::{Antecedent, FuzzySystem, Kind, NoRuleFired, OutOfRange, Proposition, Rule, Variable};
pub use term::Term;

/// Errors of the engine and the formats.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FuzzyError {
    /// The system (or a call) is not valid.
    #[error("{0}")]
    Invalid(String),
    /// A file could not be read as its format: the line (1-based) and what was expected.
    #[error("line {line}: {message}")]
    Parse {
        /// Line number, 1-based.
        line: usize,
        /// What was expected there.
        message: String,
    },
    /// The format cannot express something the system has.
    #[error("{format} cannot express {what}")]
    Unsupported {
        /// The format's name ([`Format::name`]).
        format: &'static str,
        /// What it cannot express.
        what: String,
    },
}

impl FuzzyError {
    /// A [`FuzzyError::Invalid`] with this message.
    pub fn invalid(m: impl Into<String>) -> Self {
        FuzzyError::Invalid(m.into())
    }
    /// A [`FuzzyError::Parse`] at `line` (1-based) with this message.
    pub fn parse(line: usize, m: impl Into<String>) -> Self {
        FuzzyError::Parse { line, message: m.into() }
    }
}
