//! A run folder: timeseries.csv (streamed into a temporary file, then renamed), metrics.json and
//! scenario.toml (the scenario as flown), each written atomically; and reading one back.

use crate::fs::{write_atomic, write_text};
use crate::timeseries::{self, CsvStream, LogFormat};
use crate::RunError;
use rotorlab::control::optimizer::{OptimizerReport, TimeQuantiles};
use rotorlab::metrics::Metrics;
use rotorlab::sim::{FlightLog, Outcome, Sample, SolverStats};
use rotorlab::{RunResult, Scenario};
use serde::Serialize;
use std::path::Path;

/// What metrics.json holds.
#[derive(Debug, Serialize)]
pub struct RunSummary<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// The plant's label.
    pub plant: &'a str,
    /// The controller's label.
    pub controller: &'a str,
    /// Control period T, s.
    pub control_period_s: f64,
    /// How the flight ended.
    #[serde(flatten)]
    pub outcome: Outcome,
    /// Control samples flown.
    pub samples: usize,
    /// timeseries.csv holds every n-th sample (metrics always use all of them).
    pub timeseries_every: usize,
    /// What the integrator did.
    pub solver: SolverStats,
    /// The flight's metrics.
    pub metrics: &'a Metrics,
    /// What the controller's online optimiser did (NMPC): solves, unconverged solves,
    /// iterations. Its wall-clock solve times are in timing.json (the machine's, not this file's
    /// bit-for-bit rerun).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimizer: Option<&'a OptimizerReport>,
}

/// What timing.json holds: the wall-clock solve times of a controller that optimises online,
/// measured on the machine that flew (they differ from run to run; nothing else does).
#[derive(Debug, Serialize)]
pub struct RunTiming<'a> {
    /// The controller's label.
    pub controller: &'a str,
    /// Solves timed.
    pub solves: u64,
    /// Wall-clock time per solve: median, 99th percentile, largest, s.
    pub solve_time: TimeQuantiles,
}

/// Writes timeseries.csv, metrics.json and scenario.toml into `dir`.
pub fn write_run(dir: &Path, sc: &Scenario, r: &RunResult) -> Result<(), RunError> {
    write_run_as(dir, sc, r, LogFormat::Csv)
}

/// `write_run` with the log in `format` (timeseries.csv or timeseries.arrow).
pub fn write_run_as(dir: &Path, sc: &Scenario, r: &RunResult, format: LogFormat) -> Result<(), RunError> {
    let every = sc.output.every.max(1);
    let path = dir.join(format.file_name());
    match format {
        LogFormat::Csv => write_atomic(&path, |f| {
            let w = std::io::BufWriter::with_capacity(1 << 20, f);
            timeseries::write_csv(&r.flight.log, w, every)
        })?,
        #[cfg(feature = "arrow")]
        LogFormat::Arrow => write_atomic(&path, |f| {
            let w = std::io::BufWriter::with_capacity(1 << 20, f);
            timeseries::write_arrow(&r.flight.log, w, every)
        })?,
        #[cfg(not(feature = "arrow"))]
        LogFormat::Arrow => {
            return Err(RunError::Input(
                "this build of rotorlab cannot write Arrow: rebuild with `cargo build --release -p rotorlab-cli --features arrow`, or use --format csv".into(),
            ))
        }
    }
    write_beside_log(dir, sc, r, format)
}

/// `write_run` without the log (`--logs none`): metrics.json (`timeseries_every` 0) and
/// scenario.toml; a log an earlier run left in the folder is removed.
pub fn write_run_without_log(dir: &Path, sc: &Scenario, r: &RunResult) -> Result<(), RunError> {
    write_beside_log(dir, sc, r, None)
}

/// `write_run` of a flight whose log another run folder, `twin`, holds already: `twin` was
/// written by `write_run` from this same result `r`, as scenario `twin_sc`. Where both keep the
/// same samples (the same `output.every`), its timeseries.csv is copied by the kernel (a reflink
/// where the file system has them), not formatted again: the same bytes. Otherwise, or if that
/// file cannot be read, the log is written as `write_run` writes it.
pub fn write_run_copying(
    dir: &Path,
    sc: &Scenario,
    r: &RunResult,
    twin: &Path,
    twin_sc: &Scenario,
) -> Result<(), RunError> {
    let name = LogFormat::Csv.file_name();
    let copied = sc.output.every.max(1) == twin_sc.output.every.max(1)
        && match std::fs::File::open(twin.join(name)) {
            Ok(mut from) => {
                write_atomic(&dir.join(name), |to| std::io::copy(&mut from, to).map(|_| ()))?;
                true
            }
            Err(_) => false,
        };
    if !copied {
        return write_run(dir, sc, r);
    }
    write_beside_log(dir, sc, r, LogFormat::Csv)
}

/// A run's timeseries.csv written while the vehicle flies (`stream_csv`): its rows go into a
/// temporary file in the run folder as they are formatted, and take the file's name once the
/// flight is over (`write_run_streamed`); dropped before, the temporary is removed.
pub struct StreamedCsv {
    stream: CsvStream<std::fs::File>,
    file: crate::fs::Temporary,
}

impl StreamedCsv {
    /// The next sample the log kept (`rotorlab::run::fly_on_tapped`'s tap).
    pub fn push(&mut self, log: &FlightLog, s: &Sample) {
        self.stream.push(log, s)
    }
}

/// Opens timeseries.csv of a run about to fly into `dir`, every `every`-th sample: an output
/// folder that cannot hold it is reported now, before the flight.
pub fn stream_csv(dir: &Path, every: usize) -> Result<StreamedCsv, RunError> {
    let (file, f) = crate::fs::Temporary::create(&dir.join(LogFormat::Csv.file_name()))?;
    Ok(StreamedCsv { stream: CsvStream::new(every, f), file })
}

/// `write_run` with timeseries.csv from `csv`, a stream fed while the vehicle flew
/// (`rotorlab::run::fly_on_tapped`): the same files, to the byte, with most of the log written
/// by then. A stream of another stride than `output.every` is started over from the log.
pub fn write_run_streamed(dir: &Path, sc: &Scenario, r: &RunResult, csv: StreamedCsv) -> Result<(), RunError> {
    let path = dir.join(LogFormat::Csv.file_name());
    let f = csv.stream.finish(&r.flight.log, sc.output.every).map_err(|e| RunError::io(&path, e))?;
    csv.file.commit(f, false)?;
    write_beside_log(dir, sc, r, LogFormat::Csv)
}

/// What a run folder holds beside its log (`format`): metrics.json and scenario.toml, and no
/// log of the other format.
fn write_beside_log(
    dir: &Path,
    sc: &Scenario,
    r: &RunResult,
    format: impl Into<Option<LogFormat>>,
) -> Result<(), RunError> {
    let format = format.into();
    let every = if format.is_some() { sc.output.every.max(1) } else { 0 };
    // A log of the other format from an earlier run in this folder would no longer match.
    for other in [LogFormat::Csv, LogFormat::Arrow] {
        let stale = dir.join(other.file_name());
        if Some(other) != format && stale.exists() {
            std::fs::remove_file(&stale).map_err(|e| RunError::io(&stale, e))?;
        }
    }
    let summary = RunSummary {
        scenario: &sc.name,
        plant: &r.flight.log.plant,
        controller: &r.flight.log.controller,
        control_period_s: sc.control_period_s,
        outcome: r.flight.outcome,
        samples: r.flight.samples,
        timeseries_every: every,
        solver: r.flight.solver,
        metrics: &r.metrics,
        optimizer: r.optimizer.as_ref(),
    };
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| RunError::io(&dir.join("metrics.json"), std::io::Error::other(e)))?;
    write_text(&dir.join("metrics.json"), &json)?;
    let timing_path = dir.join("timing.json");
    match &r.optimizer {
        Some(o) => {
            let t = RunTiming { controller: &r.flight.log.controller, solves: o.solves, solve_time: o.solve_time };
            let json =
                serde_json::to_string_pretty(&t).map_err(|e| RunError::io(&timing_path, std::io::Error::other(e)))?;
            write_text(&timing_path, &json)?;
        }
        // One from an earlier run in this folder would no longer match.
        None if timing_path.exists() => {
            std::fs::remove_file(&timing_path).map_err(|e| RunError::io(&timing_path, e))?
        }
        None => {}
    }
    write_text(&dir.join("scenario.toml"), &sc.to_toml_string())
}

/// A written run read back: the scenario as flown and its (possibly thinned) log.
pub fn read_run(dir: &Path) -> Result<(Scenario, FlightLog), RunError> {
    let sc_path = dir.join("scenario.toml");
    let src = std::fs::read_to_string(&sc_path).map_err(|e| {
        RunError::Input(format!("{}: {e} (is this a folder written by `rotorlab run`?)", sc_path.display()))
    })?;
    let sc = Scenario::from_toml_str(&src).map_err(|e| RunError::Input(format!("{}: {e}", sc_path.display())))?;
    let ts = dir.join("timeseries.csv");
    let arrow = dir.join("timeseries.arrow");
    if !ts.exists() && arrow.is_file() {
        return read_arrow_log(&arrow, sc);
    }
    let meta = std::fs::metadata(&ts).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound && dir.join("metrics.json").is_file() {
            RunError::Input(format!(
                "{}: this run folder keeps no log (written with `--logs none`: metrics.json and scenario.toml only), so nothing of it can be drawn: fly it again with `rotorlab run {}` or rerun the campaign with `--logs thinned`",
                ts.display(),
                dir.join("scenario.toml").display()
            ))
        } else {
            RunError::Input(format!("{}: {e}", ts.display()))
        }
    })?;
    if !meta.is_file() || meta.len() > MAX_TIMESERIES_BYTES {
        return Err(RunError::Input(format!(
            "{}: not a regular file of at most {MAX_TIMESERIES_BYTES} bytes (a `rotorlab run` log of the most samples a flight may have is smaller)",
            ts.display()
        )));
    }
    let f = std::fs::File::open(&ts).map_err(|e| RunError::Input(format!("{}: {e}", ts.display())))?;
    // The header line bounded before the CSV reader buffers it (a file of one endless field).
    let mut rd = std::io::BufReader::new(std::io::Read::take(f, MAX_TIMESERIES_BYTES));
    let mut header = Vec::new();
    std::io::BufRead::read_until(&mut std::io::Read::take(&mut rd, MAX_HEADER_BYTES), b'\n', &mut header)
        .map_err(|e| RunError::io(&ts, e))?;
    if !header.ends_with(b"\n") {
        return Err(RunError::Format {
            path: ts.display().to_string(),
            line: 1,
            what: format!("no header line within {MAX_HEADER_BYTES} bytes: not a rotorlab timeseries.csv"),
        });
    }
    let r = std::io::Read::chain(header.as_slice(), rd);
    let log = timeseries::read_csv(r, &ts.display().to_string(), sc.control_period_s)?;
    Ok((sc, log))
}

/// A run folder's timeseries.arrow read back (`--format arrow`): where this build reads Arrow.
fn read_arrow_log(path: &Path, sc: Scenario) -> Result<(Scenario, FlightLog), RunError> {
    let meta = std::fs::metadata(path).map_err(|e| RunError::io(path, e))?;
    if meta.len() > MAX_TIMESERIES_BYTES {
        return Err(RunError::Input(format!(
            "{}: larger than {MAX_TIMESERIES_BYTES} bytes (a `rotorlab run` log of the most samples a flight may have is smaller)",
            path.display()
        )));
    }
    #[cfg(feature = "arrow")]
    {
        let f = std::fs::File::open(path).map_err(|e| RunError::io(path, e))?;
        let log = timeseries::read_arrow(std::io::BufReader::new(f), &path.display().to_string(), sc.control_period_s)?;
        Ok((sc, log))
    }
    #[cfg(not(feature = "arrow"))]
    {
        let _ = sc;
        Err(RunError::Input(format!(
            "{}: this run's log is Arrow (`--format arrow`) and this build of rotorlab reads no Arrow: rebuild with `cargo build --release -p rotorlab-cli --features arrow`, or fly it again with --format csv",
            path.display()
        )))
    }
}

/// The largest timeseries.csv `read_run` reads, bytes: a log of `rotorlab::scenario::MAX_SAMPLES`
/// samples of 40 columns is about 3 GB.
pub const MAX_TIMESERIES_BYTES: u64 = 4 << 30;

/// The longest header line `read_run` reads, bytes (one is about 300).
pub const MAX_HEADER_BYTES: u64 = 64 << 10;

/// Largest metrics.json `read_outcome` reads, bytes (one is a few kB).
pub const MAX_METRICS_JSON_BYTES: u64 = 16 << 20;

/// How a written run ended, from its metrics.json: `None` when the folder has none (then only its
/// log's length tells).
pub fn read_outcome(dir: &Path) -> Result<Option<Outcome>, RunError> {
    #[derive(serde::Deserialize)]
    struct Only {
        #[serde(flatten)]
        outcome: Outcome,
    }
    let p = dir.join("metrics.json");
    let meta = match std::fs::metadata(&p) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(RunError::io(&p, e)),
    };
    if !meta.is_file() || meta.len() > MAX_METRICS_JSON_BYTES {
        return Err(RunError::Input(format!(
            "{}: not a regular file of at most {MAX_METRICS_JSON_BYTES} bytes (is this a folder written by `rotorlab run`?)",
            p.display()
        )));
    }
    let text = std::fs::read_to_string(&p).map_err(|e| RunError::io(&p, e))?;
    let o: Only = serde_json::from_str(&text)
        .map_err(|e| RunError::Input(format!("{}: no outcome a `rotorlab run` wrote ({e})", p.display())))?;
    Ok(Some(o.outcome))
}
