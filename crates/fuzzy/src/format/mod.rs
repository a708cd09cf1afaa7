//! File formats: MATLAB `.fis`, fuzzylite `.fll`, IEC 61131-7 `.fcl`. Parsers never panic; they
//! return the line and what was expected. Writers refuse what a format cannot express.
//!
//! Settings a format has no words for (the sampling grid, the out-of-range and no-rule policies)
//! travel in a comment the other tools ignore: `rotorlab: grid=inclusive points=101
//! out_of_range=clamp no_rule=midpoint`.

pub mod fcl;
pub mod fis;
pub mod fll;

use crate::defuzz::{Grid, Resolution};
use crate::system::{FuzzySystem, NoRuleFired, OutOfRange};
use crate::FuzzyError;
use std::path::Path;

/// The three formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// MATLAB Fuzzy Logic Toolbox `.fis`.
    Fis,
    /// fuzzylite `.fll`.
    Fll,
    /// IEC 61131-7 Fuzzy Control Language `.fcl`.
    Fcl,
}

impl Format {
    /// By file extension (`fis`, `fll`, `fcl`, any case).
    pub fn from_path(p: &Path) -> Option<Self> {
        match p.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "fis" => Some(Format::Fis),
            "fll" => Some(Format::Fll),
            "fcl" => Some(Format::Fcl),
            _ => None,
        }
    }

    /// Human-readable name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Format::Fis => "MATLAB .fis",
            Format::Fll => "fuzzylite .fll",
            Format::Fcl => "IEC 61131-7 FCL",
        }
    }
}

/// Parses text in a format.
pub fn parse(text: &str, f: Format) -> Result<FuzzySystem, FuzzyError> {
    let sys = match f {
        Format::Fis => fis::parse(text)?,
        Format::Fll => fll::parse(text)?,
        Format::Fcl => fcl::parse(text)?,
    };
    sys.validate()?;
    Ok(sys)
}

/// Writes a system in a format. What a writer emits, its reader reads back: the text is parsed
/// again and must write the same text (a fixed point), or the system is refused as not
/// expressible in that format (a name with a space, a singleton input term, ...), never written
/// in a form the reader would reject.
pub fn write(sys: &FuzzySystem, f: Format) -> Result<String, FuzzyError> {
    sys.validate()?;
    let text = write_unchecked(sys, f)?;
    let unsupported =
        |why: String| FuzzyError::Unsupported { format: f.name(), what: format!("this system faithfully ({why})") };
    let back = parse(&text, f).map_err(|e| unsupported(format!("its reader would refuse the text: {e}")))?;
    let again = write_unchecked(&back, f).map_err(|e| unsupported(e.to_string()))?;
    if again != text {
        return Err(unsupported("the text does not read back to the same system".into()));
    }
    Ok(text)
}

fn write_unchecked(sys: &FuzzySystem, f: Format) -> Result<String, FuzzyError> {
    match f {
        Format::Fis => fis::write(sys),
        Format::Fll => fll::write(sys),
        Format::Fcl => fcl::write(sys),
    }
}

/// An error reading a file: the path and what went wrong.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {error}")]
pub struct FileError {
    /// The file's path as given.
    pub path: String,
    /// What went wrong.
    pub error: FuzzyError,
}

/// Loads a system from a file, the format chosen by extension.
pub fn load(path: &Path) -> Result<FuzzySystem, FileError> {
    let fe = |error| FileError { path: path.display().to_string(), error };
    let f =
        Format::from_path(path).ok_or_else(|| fe(FuzzyError::invalid("unknown extension: use .fis, .fll or .fcl")))?;
    let text = std::fs::read_to_string(path).map_err(|e| fe(FuzzyError::invalid(format!("cannot read: {e}"))))?;
    parse(&text, f).map_err(fe)
}

/// The settings the directive comment carries.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Directive {
    pub resolution: Option<Resolution>,
    pub out_of_range: Option<OutOfRange>,
    pub no_rule: Option<NoRuleFired>,
}

impl Directive {
    /// Reads `rotorlab: k=v ...` from a comment's text, if it is one.
    pub fn parse(comment: &str, line: usize) -> Result<Option<Self>, FuzzyError> {
        let Some(rest) = comment.trim().strip_prefix("rotorlab:") else { return Ok(None) };
        let mut d = Directive::default();
        let mut grid = None;
        let mut points = None;
        for kv in rest.split_whitespace() {
            let (k, v) = kv.split_once('=').ok_or_else(|| {
                FuzzyError::parse(line, format!("rotorlab directive: expected key=value, found `{kv}`"))
            })?;
            match k {
                "grid" => {
                    grid = Some(match v {
                        "inclusive" => Grid::Inclusive,
                        "midpoint" => Grid::Midpoint,
                        _ => {
                            return Err(FuzzyError::parse(line, format!("grid `{v}`: expected inclusive or midpoint")))
                        }
                    })
                }
                "points" => {
                    let max = crate::system::MAX_RESOLUTION_POINTS;
                    points = Some(v.parse::<usize>().ok().filter(|n| (2..=max).contains(n)).ok_or_else(|| {
                        FuzzyError::parse(line, format!("points `{v}`: expected an integer from 2 to {max}"))
                    })?)
                }
                "out_of_range" => {
                    d.out_of_range = Some(match v {
                        "clamp" => OutOfRange::Clamp,
                        "as_is" => OutOfRange::AsIs,
                        "default" => OutOfRange::Default,
                        _ => {
                            return Err(FuzzyError::parse(
                                line,
                                format!("out_of_range `{v}`: expected clamp, as_is or default"),
                            ))
                        }
                    })
                }
                "no_rule" => {
                    d.no_rule = Some(if v == "midpoint" {
                        NoRuleFired::Midpoint
                    } else {
                        NoRuleFired::Value(parse_num(v).ok_or_else(|| {
                            FuzzyError::parse(line, format!("no_rule `{v}`: expected midpoint or a number"))
                        })?)
                    })
                }
                _ => return Err(FuzzyError::parse(line, format!("rotorlab directive: unknown key `{k}`"))),
            }
        }
        if grid.is_some() || points.is_some() {
            let def = Resolution::default();
            d.resolution = Some(Resolution { points: points.unwrap_or(def.points), grid: grid.unwrap_or(def.grid) });
        }
        Ok(Some(d))
    }

    /// The directive text for what differs from a format's native settings.
    pub fn text(
        sys: &FuzzySystem,
        native_res: Option<Resolution>,
        native_oor: OutOfRange,
        native_nr: Option<NoRuleFired>,
    ) -> Option<String> {
        let mut parts = Vec::new();
        if sys.kind == crate::Kind::Mamdani && native_res != Some(sys.resolution) {
            let g = match sys.resolution.grid {
                Grid::Inclusive => "inclusive",
                Grid::Midpoint => "midpoint",
            };
            parts.push(format!("grid={g} points={}", sys.resolution.points));
        }
        if sys.out_of_range != native_oor {
            parts.push(
                match sys.out_of_range {
                    OutOfRange::Clamp => "out_of_range=clamp",
                    OutOfRange::AsIs => "out_of_range=as_is",
                    OutOfRange::Default => "out_of_range=default",
                }
                .to_string(),
            );
        }
        if native_nr != Some(sys.no_rule) {
            parts.push(match sys.no_rule {
                NoRuleFired::Midpoint => "no_rule=midpoint".to_string(),
                NoRuleFired::Value(v) => format!("no_rule={}", fmt_num(v)),
            });
        }
        (!parts.is_empty()).then(|| format!("rotorlab: {}", parts.join(" ")))
    }

    pub fn apply(&self, sys: &mut FuzzySystem) {
        if let Some(r) = self.resolution {
            sys.resolution = r;
        }
        if let Some(o) = self.out_of_range {
            sys.out_of_range = o;
        }
        if let Some(n) = self.no_rule {
            sys.no_rule = n;
        }
    }
}

/// A number as the formats write it: shortest round-trip form, `nan`, `inf`, `-inf`.
pub(crate) fn fmt_num(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{v}")
    }
}

pub(crate) fn parse_num(s: &str) -> Option<f64> {
    match s.to_ascii_lowercase().as_str() {
        "nan" => Some(f64::NAN),
        "inf" | "+inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => s.parse::<f64>().ok(),
    }
}
