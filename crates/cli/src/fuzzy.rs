//! `rotorlab fuzzy`: evaluate and convert fuzzy systems (.fis, .fll, .fcl).

use crate::BadInput;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use rotorlab_fuzzy::{format, Engine, Format, FuzzySystem};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Subcommand)]
pub enum FuzzyCommand {
    /// Evaluate a system: `rotorlab fuzzy eval FILE e=0.1 de=-0.2` prints `name = value` per
    /// output; with --csv, reads input rows from stdin (an optional header names the columns) and
    /// writes output rows.
    Eval(EvalArgs),
    /// Convert between formats by extension: `rotorlab fuzzy convert in.fis out.fll`.
    Convert {
        /// Source file (.fis, .fll or .fcl).
        input: PathBuf,
        /// Destination file (.fis, .fll or .fcl); written atomically.
        output: PathBuf,
    },
    /// Plot a system's control surface (inputs 1 and 2, a heat map with contours) and membership
    /// functions as PNG and SVG.
    Plot {
        /// The system (.fis, .fll or .fcl).
        file: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out/fuzzy")]
        out: PathBuf,
        /// Overwrite an output folder that holds another job's output (README, "Output folders").
        #[arg(long)]
        force: bool,
    },
    /// Describe a system: variables, terms, rules and settings.
    Show {
        /// The system (.fis, .fll or .fcl).
        file: PathBuf,
    },
}

#[derive(Args)]
pub struct EvalArgs {
    /// The system (.fis, .fll or .fcl).
    pub file: PathBuf,
    /// Inputs as name=value, one per input variable.
    pub inputs: Vec<String>,
    /// Read rows of inputs from stdin as CSV; write rows of outputs to stdout.
    #[arg(long)]
    pub csv: bool,
}

pub fn load(path: &Path) -> Result<FuzzySystem> {
    format::load(path).map_err(|e| BadInput(e.to_string()).into())
}

pub fn run(cmd: FuzzyCommand) -> Result<ExitCode> {
    match cmd {
        FuzzyCommand::Eval(a) => eval(a),
        FuzzyCommand::Convert { input, output } => {
            let sys = load(&input)?;
            let f = Format::from_path(&output)
                .ok_or_else(|| BadInput(format!("{}: unknown extension: use .fis, .fll or .fcl", output.display())))?;
            let text = format::write(&sys, f)
                .map_err(|e| BadInput(format!("{} -> {}: {e}", input.display(), output.display())))?;
            rotorlab_experiment::fs::write_text(&output, &text)?;
            Ok(ExitCode::SUCCESS)
        }
        FuzzyCommand::Plot { file, out, force } => {
            let sys = load(&file)?;
            let _lock = rotorlab_experiment::fs::FolderLock::acquire(&out)?;
            let job = crate::output::Job::new("fuzzy plot", "system", &crate::output::file_identity(Some(&file)));
            crate::output::claim(&out, &job, force, false)?;
            let mut n = 0;
            if sys.inputs.len() >= 2 {
                n += crate::figures::plot::save(&crate::figures::fuzzy::surface(&sys, 120)?, &out, "surface")?.len();
            }
            n += crate::figures::plot::save(&crate::figures::fuzzy::memberships(&sys), &out, "memberships")?.len();
            println!("wrote {n} files into {}", out.display());
            Ok(ExitCode::SUCCESS)
        }
        FuzzyCommand::Show { file } => {
            let sys = load(&file)?;
            print!("{}", describe(&sys));
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn describe(sys: &FuzzySystem) -> String {
    let mut s = format!(
        "{} ({:?}): AND {:?}, OR {:?}, implication {:?}, aggregation {:?}, defuzzifier {:?}, out of range {:?}, no rule {:?}\n",
        sys.name, sys.kind, sys.and, sys.or, sys.implication, sys.aggregation, sys.defuzzifier, sys.out_of_range, sys.no_rule
    );
    for (what, vars) in [("input", &sys.inputs), ("output", &sys.outputs)] {
        for v in vars.iter() {
            s.push_str(&format!("{what} {} [{}, {}]:", v.name, v.min, v.max));
            for t in &v.terms {
                s.push_str(&format!(" {}={}", t.name, t.term.kind()));
            }
            s.push('\n');
        }
    }
    for (k, r) in sys.rules.iter().enumerate() {
        s.push_str(&format!("rule {}: {}\n", k + 1, sys.rule_text(r)));
    }
    s
}

fn eval(a: EvalArgs) -> Result<ExitCode> {
    let sys = load(&a.file)?;
    let names: Vec<String> = sys.inputs.iter().map(|v| v.name.clone()).collect();
    let outs: Vec<String> = sys.outputs.iter().map(|v| v.name.clone()).collect();
    let mut engine = Engine::new(sys).map_err(|e| BadInput(format!("{}: {e}", a.file.display())))?;
    let mut y = vec![0.0; outs.len()];
    if !a.csv {
        let mut x = vec![f64::NAN; names.len()];
        let mut given = vec![false; names.len()];
        for kv in &a.inputs {
            let (k, v) = kv.split_once('=').ok_or_else(|| BadInput(format!("`{kv}`: write inputs as name=value")))?;
            let i = names.iter().position(|n| n == k).ok_or_else(|| {
                BadInput(format!("`{k}` is not an input of this system (inputs: {})", names.join(", ")))
            })?;
            x[i] = v
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| BadInput(format!("`{kv}`: `{v}` is not a finite number")))?;
            given[i] = true;
        }
        if let Some(i) = given.iter().position(|g| !g) {
            return Err(BadInput(format!("missing input `{}=...` (inputs: {})", names[i], names.join(", "))).into());
        }
        engine.evaluate(&x, &mut y)?;
        for (n, v) in outs.iter().zip(&y) {
            println!("{n} = {v}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    if !a.inputs.is_empty() {
        return Err(BadInput("with --csv, inputs come from stdin, not the command line".into()).into());
    }
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    writeln!(out, "{}", outs.join(","))?;
    let mut order: Option<Vec<usize>> = None;
    let mut x = vec![0.0; names.len()];
    for (ln, line) in stdin.lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if ln == 0 && cells.iter().any(|c| c.parse::<f64>().is_err()) {
            // A header: map its columns to the inputs.
            let o = names
                .iter()
                .map(|n| {
                    cells.iter().position(|c| c == n).ok_or_else(|| BadInput(format!("stdin header lacks input `{n}`")))
                })
                .collect::<Result<Vec<_>, _>>()?;
            order = Some(o);
            continue;
        }
        for (i, xi) in x.iter_mut().enumerate() {
            let col = order.as_ref().map(|o| o[i]).unwrap_or(i);
            let c = cells
                .get(col)
                .ok_or_else(|| BadInput(format!("stdin line {}: expected {} values", ln + 1, names.len())))?;
            *xi = c
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| BadInput(format!("stdin line {}: `{c}` is not a finite number", ln + 1)))?;
        }
        engine.evaluate(&x, &mut y)?;
        writeln!(out, "{}", y.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","))?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}
