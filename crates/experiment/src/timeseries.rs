//! timeseries.csv: a flight log as CSV, one row per (kept) sample, floats in shortest round-trip
//! form so that reading back is exact. Columns: `STATE_COLUMNS`, then the controller's diagnostic
//! channels by name (backstepping: s_z, s_phi, s_theta, s_psi), then `ACCEL_COLUMNS`, then on a
//! plant with rotors `ROTOR_COLUMNS`.

use crate::RunError;
use rotorlab::control::MAX_DIAGNOSTICS;
use rotorlab::sim::{FlightLog, LoggedReference, Sample};
use rotorlab::state::{Command, VehicleState};
use std::io::{Read, Write};

/// Time, state, reference and command (SI units; angles in rad).
pub const STATE_COLUMNS: [&str; 24] = [
    "t",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "phi",
    "theta",
    "psi",
    "dphi",
    "dtheta",
    "dpsi",
    "x_d",
    "y_d",
    "z_d",
    "vx_d",
    "vy_d",
    "vz_d",
    "psi_d",
    "u_s",
    "tau_phi",
    "tau_theta",
    "tau_psi",
];
/// The reference's horizontal acceleration (after the diagnostics).
pub const ACCEL_COLUMNS: [&str; 2] = ["ax_d", "ay_d"];
/// Rotor speeds and the delivered wrench (plants with rotors).
pub const ROTOR_COLUMNS: [&str; 8] =
    ["w1", "w2", "w3", "w4", "u_s_delivered", "tau_phi_delivered", "tau_theta_delivered", "tau_psi_delivered"];

/// The header of a log's CSV.
pub fn header(log: &FlightLog) -> Vec<String> {
    let mut h: Vec<String> = STATE_COLUMNS.iter().map(|s| s.to_string()).collect();
    h.extend(log.diagnostic_names.iter().cloned());
    h.extend(ACCEL_COLUMNS.iter().map(|s| s.to_string()));
    if log.has_rotors() {
        h.extend(ROTOR_COLUMNS.iter().map(|s| s.to_string()));
    }
    h
}

/// Every n-th sample (and always the last one) as CSV. Numbers in the shortest round-trip form
/// of `zmij` (Schubfach-based; every value reads back to the same bits), formatted straight into
/// a byte buffer: formatting the floats is most of what `rotorlab run` spends on its files; zmij
/// took 0.8 of ryu's time here and ryu a fraction of `Display`'s (docs/performance.md). A long
/// log is formatted in two halves on two threads and written in order (the bytes are the same).
/// Nothing in the file ever needs quoting.
pub fn write_csv<W: Write>(log: &FlightLog, mut w: W, every: usize) -> std::io::Result<()> {
    let every = every.max(1);
    let mut head = header(log).join(",").into_bytes();
    head.push(b'\n');
    w.write_all(&head)?;
    let n = log.samples.len();
    let threads =
        if n / every >= PARALLEL_ROWS { std::thread::available_parallelism().map_or(1, |p| p.get().min(2)) } else { 1 };
    if threads == 1 {
        format_rows(log, 0..n, every, &mut w)?;
    } else {
        // The first half streams into `w` here while the second is formatted into memory on
        // another thread; split at a kept sample so that each half starts on a row.
        let mid = (n / 2) / every * every;
        let second = std::thread::scope(|s| {
            let h = s.spawn(|| {
                let mut buf = Vec::with_capacity((n - mid).div_ceil(every) * 24 * ROW_MAX);
                format_rows(log, mid..n, every, &mut buf).map(|_| buf)
            });
            let first = format_rows(log, 0..mid, every, &mut w);
            let second = h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
            first.and(second)
        })?;
        w.write_all(&second)?;
    }
    w.flush()
}

/// Logs with at least this many written rows are formatted on two threads.
const PARALLEL_ROWS: usize = 20_000;

/// Writes the CSV rows of the samples `range` (every n-th of the whole log, and its last one),
/// through one reused line buffer.
fn format_rows<W: Write>(
    log: &FlightLog,
    range: std::ops::Range<usize>,
    every: usize,
    w: &mut W,
) -> std::io::Result<()> {
    let mut rows = RowFormatter::new(log.diagnostic_names.len(), log.has_rotors());
    for k in range.filter(|&k| log.keeps(k, every)) {
        w.write_all(rows.line(&log.samples[k]))?;
    }
    Ok(())
}

/// One CSV line at a time, with its buffers kept: the one formatting of a row every writer of
/// the CSV goes through (`write_csv`, `CsvStream`), so that their bytes are the same.
struct RowFormatter {
    nd: usize,
    rotors: bool,
    out: Vec<u8>,
    num: zmij::Buffer,
    vals: [f64; ROW_MAX],
}

impl RowFormatter {
    fn new(nd: usize, rotors: bool) -> Self {
        Self { nd, rotors, out: Vec::with_capacity(1024), num: zmij::Buffer::new(), vals: [0.0; ROW_MAX] }
    }

    /// The row of `s`, with its newline.
    fn line(&mut self, s: &Sample) -> &[u8] {
        self.out.clear();
        let n = row(s, self.nd, self.rotors, &mut self.vals);
        for (i, v) in self.vals[..n].iter().enumerate() {
            if i > 0 {
                self.out.push(b',');
            }
            // zmij writes NaN and inf as Display does: "NaN", "inf", "-inf".
            let text = if v.is_finite() { self.num.format_finite(*v) } else { self.num.format(*v) };
            self.out.extend_from_slice(text.as_bytes());
        }
        self.out.push(b'\n');
        &self.out
    }
}

/// The CSV of a log formatted while the vehicle still flies: fed each sample the log keeps as
/// it keeps it (`rotorlab::run::fly_on_tapped`), it formats the rows on a thread of its own, a
/// chunk of samples at a time, and on a second one too once the flight is over (`finish_into`),
/// so that a single flight's file costs little after the flight. `finish_into` writes the bytes
/// `write_csv` writes for the finished log, the same to the byte (tested); a stream that saw other
/// samples than the log holds falls back to `write_csv`.
pub struct CsvStream {
    every: usize,
    /// Samples pushed so far.
    seen: usize,
    /// Those not yet sent to the formatting threads.
    chunk: Vec<Sample>,
    /// Chunks sent so far (the next chunk's index).
    sent: usize,
    /// Set by the first sample: the rows' shape (diagnostics, rotor columns).
    shape: Option<(usize, bool)>,
    tx: Option<std::sync::mpsc::Sender<(usize, Vec<Sample>)>>,
    rx: Option<Chunks>,
    worker: Option<std::thread::JoinHandle<Formatted>>,
}

/// A formatting thread's chunks: (chunk index, its rows' bytes).
type Formatted = Vec<(usize, Vec<u8>)>;

/// The chunks waiting to be formatted, shared by the formatting threads.
type Chunks = std::sync::Arc<std::sync::Mutex<std::sync::mpsc::Receiver<(usize, Vec<Sample>)>>>;

/// Samples per chunk (92 KB): every chunk but the last holds this many.
const STREAM_CHUNK: usize = 256;

/// Formats chunks (index, samples) until the stream closes: rows on the stride `every` of the
/// whole log (sample k = index * STREAM_CHUNK + position), one byte buffer per chunk.
// `is_multiple_of` would need Rust 1.87; the workspace promises 1.80.
#[allow(clippy::manual_is_multiple_of)]
fn format_chunks(chunks: Chunks, shape: (usize, bool), every: usize) -> Formatted {
    let mut rows = RowFormatter::new(shape.0, shape.1);
    let mut done = Vec::new();
    let mut row_bytes = 64 * ROW_MAX;
    loop {
        // The lock is held only while waiting for the next chunk.
        let next = match chunks.lock() {
            Ok(rx) => rx.recv(),
            Err(_) => break,
        };
        let Ok((index, samples)) = next else { break };
        let mut bytes = Vec::with_capacity(samples.len() * row_bytes);
        for (i, s) in samples.iter().enumerate() {
            if (index * STREAM_CHUNK + i) % every == 0 {
                bytes.extend_from_slice(rows.line(s));
            }
        }
        row_bytes = bytes.len() / samples.len().max(1) + 64;
        done.push((index, bytes));
    }
    done
}

impl CsvStream {
    /// A stream for the CSV of every `every`-th sample (and the last one), as `write_csv`.
    pub fn new(every: usize) -> Self {
        Self { every: every.max(1), seen: 0, chunk: Vec::new(), sent: 0, shape: None, tx: None, rx: None, worker: None }
    }

    /// The stride of the rows it keeps.
    pub fn every(&self) -> usize {
        self.every
    }

    /// The next sample the log kept; `log` is the log so far (for its header).
    pub fn push(&mut self, log: &FlightLog, s: &Sample) {
        if self.shape.is_none() {
            let shape = (log.diagnostic_names.len(), s.rotor_speeds_radps.is_some());
            self.shape = Some(shape);
            let (tx, rx) = std::sync::mpsc::channel();
            let rx: Chunks = std::sync::Arc::new(std::sync::Mutex::new(rx));
            let (every, chunks) = (self.every, rx.clone());
            self.worker = Some(std::thread::spawn(move || format_chunks(chunks, shape, every)));
            self.tx = Some(tx);
            self.rx = Some(rx);
            self.chunk.reserve_exact(STREAM_CHUNK);
        }
        self.chunk.push(*s);
        self.seen += 1;
        if self.chunk.len() == STREAM_CHUNK {
            self.send();
        }
    }

    fn send(&mut self) {
        let chunk = std::mem::replace(&mut self.chunk, Vec::with_capacity(STREAM_CHUNK));
        if let Some(tx) = &self.tx {
            // A worker that has gone (it panicked) is reported by `finish_into`.
            let _ = tx.send((self.sent, chunk));
        }
        self.sent += 1;
    }

    /// Writes the whole file for `log` (header and rows) into `w`: `write_csv(log, w, every)`'s
    /// bytes. The rows not formatted yet are formatted on two threads.
    #[allow(clippy::manual_is_multiple_of)] // as `format_chunks`
    pub fn finish_into<W: Write>(mut self, log: &FlightLog, mut w: W) -> std::io::Result<()> {
        if !self.chunk.is_empty() {
            self.send();
        }
        self.tx = None; // the workers stop once the queue is empty
        let helper = match (&self.rx, self.shape) {
            (Some(rx), Some(shape)) => {
                let (chunks, every) = (rx.clone(), self.every);
                Some(std::thread::spawn(move || format_chunks(chunks, shape, every)))
            }
            _ => None,
        };
        let join = |h: std::thread::JoinHandle<Formatted>| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
        let mut parts: Formatted = Vec::new();
        for h in [self.worker.take(), helper].into_iter().flatten() {
            parts.extend(join(h));
        }
        parts.sort_unstable_by_key(|p| p.0);
        let n = log.samples.len();
        let same_shape = match self.shape {
            None => true,
            Some(s) => s == (log.diagnostic_names.len(), log.has_rotors()),
        };
        let complete = parts.len() == self.sent && parts.iter().enumerate().all(|(i, p)| p.0 == i);
        if !(self.seen == n && n > 0 && same_shape && complete) {
            // Not the samples of this log (or none): the file from the log itself.
            return write_csv(log, w, self.every);
        }
        let mut head = header(log).join(",").into_bytes();
        head.push(b'\n');
        w.write_all(&head)?;
        for (_, bytes) in parts {
            w.write_all(&bytes)?;
        }
        if (n - 1) % self.every != 0 {
            let mut last = RowFormatter::new(log.diagnostic_names.len(), log.has_rotors());
            w.write_all(last.line(&log.samples[n - 1]))?;
        }
        w.flush()
    }
}

/// The most columns of a row: the state columns, the diagnostics, the accelerations, the rotors.
pub const ROW_MAX: usize = STATE_COLUMNS.len() + MAX_DIAGNOSTICS + ACCEL_COLUMNS.len() + ROTOR_COLUMNS.len();

/// One sample's values in the column order of `header` (`nd` diagnostics; the rotor columns
/// where `rotors`), into `out`; returns how many.
pub fn row(s: &Sample, nd: usize, rotors: bool, out: &mut [f64; ROW_MAX]) -> usize {
    let (st, r) = (&s.state, &s.reference);
    out[0] = s.t;
    out[1..4].copy_from_slice(&st.position_m);
    out[4..7].copy_from_slice(&st.velocity_mps);
    out[7..10].copy_from_slice(&st.euler_rad);
    out[10..13].copy_from_slice(&st.euler_rate_radps);
    out[13..16].copy_from_slice(&r.pos[0]);
    out[16..19].copy_from_slice(&r.pos[1]);
    out[19] = r.yaw[0];
    out[20..24].copy_from_slice(&s.command.as_array());
    let mut n = STATE_COLUMNS.len();
    out[n..n + nd].copy_from_slice(&s.diagnostics[..nd]);
    n += nd;
    out[n] = r.pos[2][0];
    out[n + 1] = r.pos[2][1];
    n += 2;
    if rotors {
        out[n..n + 4].copy_from_slice(&s.rotor_speeds_radps.unwrap_or([f64::NAN; 4]));
        out[n + 4..n + 8].copy_from_slice(&s.delivered.map(|d| d.as_array()).unwrap_or([f64::NAN; 4]));
        n += 8;
    }
    n
}

/// The file format of a run's log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogFormat {
    /// timeseries.csv (`write_csv`).
    #[default]
    Csv,
    /// timeseries.arrow: an Arrow IPC file (Feather v2), one float64 column per CSV column, the
    /// same names and values (`write_arrow`; needs the `arrow` cargo feature).
    Arrow,
}

impl LogFormat {
    /// The file name in a run folder.
    pub fn file_name(self) -> &'static str {
        match self {
            LogFormat::Csv => "timeseries.csv",
            LogFormat::Arrow => "timeseries.arrow",
        }
    }

    /// Whether this build can write the format.
    pub fn available(self) -> bool {
        match self {
            LogFormat::Csv => true,
            LogFormat::Arrow => cfg!(feature = "arrow"),
        }
    }
}

/// Every n-th sample (and the last one) as an Arrow IPC file: the columns of `header`, float64,
/// no nulls, in record batches of `ARROW_BATCH_ROWS` rows (small column buffers the allocator
/// reuses from batch to batch, instead of one 30 MB transpose in fresh memory). pandas reads it
/// with `read_feather`, polars with `read_ipc`.
#[cfg(feature = "arrow")]
pub fn write_arrow<W: Write>(log: &FlightLog, w: W, every: usize) -> std::io::Result<()> {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch};
    use arrow_schema::{DataType, Field, Schema};
    use std::sync::Arc;
    let every = every.max(1);
    let rotors = log.has_rotors();
    let nd = log.diagnostic_names.len();
    let names = header(log);
    let schema = Arc::new(Schema::new(
        names.iter().map(|n| Field::new(n.as_str(), DataType::Float64, false)).collect::<Vec<_>>(),
    ));
    let mut fw = arrow_ipc::writer::FileWriter::try_new(w, &schema).map_err(std::io::Error::other)?;
    let mut vals = [0.0; ROW_MAX];
    let mut kept = log.samples.iter().enumerate().filter(|(k, _)| log.keeps(*k, every)).map(|(_, s)| s);
    loop {
        let mut cols: Vec<Vec<f64>> = names.iter().map(|_| Vec::with_capacity(ARROW_BATCH_ROWS)).collect();
        for s in kept.by_ref().take(ARROW_BATCH_ROWS) {
            let n = row(s, nd, rotors, &mut vals);
            for (c, v) in cols.iter_mut().zip(&vals[..n]) {
                c.push(*v);
            }
        }
        if cols.iter().all(|c| c.is_empty()) {
            break;
        }
        let arrays: Vec<ArrayRef> = cols.into_iter().map(|c| Arc::new(Float64Array::from(c)) as ArrayRef).collect();
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(std::io::Error::other)?;
        fw.write(&batch).map_err(std::io::Error::other)?;
    }
    fw.finish().map_err(std::io::Error::other)?;
    let mut w = fw.into_inner().map_err(std::io::Error::other)?;
    w.flush()
}

/// Rows per record batch of timeseries.arrow.
#[cfg(feature = "arrow")]
pub const ARROW_BATCH_ROWS: usize = 8192;

/// Reads a log written by `write_csv` (the references' higher derivatives are not stored: only
/// what the metrics and figures need comes back). `path` names the file in errors.
pub fn read_csv<R: Read>(r: R, path: &str, control_period_s: f64) -> Result<FlightLog, RunError> {
    let err = |line: usize, what: String| RunError::Format { path: path.into(), line, what };
    let mut rd = csv::Reader::from_reader(r);
    let header = rd.headers().map_err(|e| err(1, e.to_string()))?.clone();
    if header.iter().take(STATE_COLUMNS.len()).ne(STATE_COLUMNS.iter().copied()) {
        return Err(err(1, "not a rotorlab timeseries.csv header".into()));
    }
    let accel = header
        .iter()
        .position(|h| h == ACCEL_COLUMNS[0])
        .filter(|&i| header.get(i + 1) == Some(ACCEL_COLUMNS[1]))
        .ok_or_else(|| err(1, "no ax_d, ay_d columns: not a rotorlab timeseries.csv".into()))?;
    let diagnostic_names: Vec<String> =
        header.iter().skip(STATE_COLUMNS.len()).take(accel - STATE_COLUMNS.len()).map(str::to_string).collect();
    if diagnostic_names.len() > MAX_DIAGNOSTICS {
        return Err(err(1, format!("{} diagnostic columns: at most {MAX_DIAGNOSTICS}", diagnostic_names.len())));
    }
    let rest = header.len() - accel - ACCEL_COLUMNS.len();
    let rotors = match rest {
        0 => false,
        8 if header.iter().skip(accel + 2).eq(ROTOR_COLUMNS.iter().copied()) => true,
        _ => return Err(err(1, "unexpected columns after ax_d, ay_d".into())),
    };
    let mut log = FlightLog {
        plant: String::new(),
        controller: String::new(),
        diagnostic_names,
        control_period_s,
        samples: Vec::with_capacity(1024),
    };
    let nd = log.diagnostic_names.len();
    for (i, rec) in rd.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| err(line, e.to_string()))?;
        let v: Vec<f64> = rec
            .iter()
            .map(|x| x.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| err(line, format!("not a number: {e}")))?;
        if v.len() != header.len() {
            return Err(err(line, "wrong number of fields".into()));
        }
        let a3 = |o: usize| [v[o], v[o + 1], v[o + 2]];
        let mut reference = LoggedReference::default();
        reference.pos[0] = a3(13);
        reference.pos[1] = a3(16);
        reference.pos[2] = [v[accel], v[accel + 1], 0.0];
        reference.yaw[0] = v[19];
        let mut diagnostics = [0.0; MAX_DIAGNOSTICS];
        diagnostics[..nd].copy_from_slice(&v[24..24 + nd]);
        let ro = accel + 2;
        log.push(Sample {
            t: v[0],
            state: VehicleState { position_m: a3(1), velocity_mps: a3(4), euler_rad: a3(7), euler_rate_radps: a3(10) },
            reference,
            command: Command::from_array([v[20], v[21], v[22], v[23]]),
            diagnostics,
            rotor_speeds_radps: rotors.then(|| [v[ro], v[ro + 1], v[ro + 2], v[ro + 3]]),
            delivered: rotors.then(|| Command::from_array([v[ro + 4], v[ro + 5], v[ro + 6], v[ro + 7]])),
        });
    }
    Ok(log)
}
