//! timeseries.csv: a flight log as CSV, one row per (kept) sample, floats in shortest round-trip
//! form so that reading back is exact. Columns: `STATE_COLUMNS`, then the controller's diagnostic
//! channels by name (backstepping: s_z, s_phi, s_theta, s_psi), then `ACCEL_COLUMNS`, then on a
//! plant with rotors `ROTOR_COLUMNS`, then with a battery `BATTERY_COLUMNS`, then on a flight on
//! its sensors (`[sensors]`,
//! `[estimator]`) `SENSED_COLUMNS`.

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

/// The battery's terminal voltage (V), current (A), state of charge and top rotor speed (rad/s)
/// (plants with `plant.rigid_body.battery`).
pub const BATTERY_COLUMNS: [&str; 4] = ["battery_v", "battery_a", "battery_soc", "battery_max_speed"];

/// What the controller saw and the sensors' last readings (flights on their sensors,
/// `Sample::sensed`).
pub const SENSED_COLUMNS: [&str; 25] = [
    "seen_x",
    "seen_y",
    "seen_z",
    "seen_vx",
    "seen_vy",
    "seen_vz",
    "seen_phi",
    "seen_theta",
    "seen_psi",
    "seen_dphi",
    "seen_dtheta",
    "seen_dpsi",
    "gyro_x",
    "gyro_y",
    "gyro_z",
    "accel_x",
    "accel_y",
    "accel_z",
    "fix_x",
    "fix_y",
    "fix_z",
    "baro_z",
    "mag_x",
    "mag_y",
    "mag_z",
];

/// The header of a log's CSV.
pub fn header(log: &FlightLog) -> Vec<String> {
    let mut h: Vec<String> = STATE_COLUMNS.iter().map(|s| s.to_string()).collect();
    h.extend(log.diagnostic_names.iter().cloned());
    h.extend(ACCEL_COLUMNS.iter().map(|s| s.to_string()));
    if log.has_rotors() {
        h.extend(ROTOR_COLUMNS.iter().map(|s| s.to_string()));
    }
    if log.has_battery() {
        h.extend(BATTERY_COLUMNS.iter().map(|s| s.to_string()));
    }
    if log.has_sensed() {
        h.extend(SENSED_COLUMNS.iter().map(|s| s.to_string()));
    }
    h
}

/// The header's line, with its newline.
fn header_line(log: &FlightLog) -> Vec<u8> {
    let mut head = header(log).join(",").into_bytes();
    head.push(b'\n');
    head
}

/// Every n-th sample (and always the last one) as CSV. Numbers in the shortest round-trip form
/// of `zmij` (Schubfach-based; every value reads back to the same bits), formatted straight into
/// a byte buffer: formatting the floats is most of what `rotorlab run` spends on its files; zmij
/// took 0.8 of ryu's time here and ryu a fraction of `Display`'s (docs/performance.md). A long
/// log is formatted in two halves on two threads and written in order (the bytes are the same).
/// Nothing in the file ever needs quoting.
pub fn write_csv<W: Write>(log: &FlightLog, mut w: W, every: usize) -> std::io::Result<()> {
    let every = every.max(1);
    w.write_all(&header_line(log))?;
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
        // Room for the longest row: a number is at most 24 bytes ("-1.2345678901234567e-308").
        let out = vec![0; ROW_MAX * (FIELD_MAX + 1) + 1];
        Self { nd, rotors, out, num: zmij::Buffer::new(), vals: [0.0; ROW_MAX] }
    }

    /// The row of `s`, with its newline.
    fn line(&mut self, s: &Sample) -> &[u8] {
        let n = row(s, self.nd, self.rotors, &mut self.vals);
        let mut at = 0;
        for (i, v) in self.vals[..n].iter().enumerate() {
            if i > 0 {
                self.out[at] = b',';
                at += 1;
            }
            // zmij writes NaN and inf as Display does: "NaN", "inf", "-inf".
            let text = if v.is_finite() { self.num.format_finite(*v) } else { self.num.format(*v) };
            at += put_short(&mut self.out, at, text.as_bytes());
        }
        self.out[at] = b'\n';
        &self.out[..at + 1]
    }
}

/// The longest number a row holds, bytes.
const FIELD_MAX: usize = 32;

/// Copies `s` (at most `FIELD_MAX` bytes) into `out` at `at` with fixed-size moves, two that
/// overlap where it is not a power of two long; returns its length. (`extend_from_slice` called
/// `memcpy` for every field: a tenth of writing a CSV went into those calls.)
#[inline(always)]
fn put_short(out: &mut [u8], at: usize, s: &[u8]) -> usize {
    let n = s.len();
    let dst = &mut out[at..at + n];
    if n > FIELD_MAX {
        dst.copy_from_slice(s);
    } else if n >= 16 {
        dst[..16].copy_from_slice(&s[..16]);
        dst[n - 16..].copy_from_slice(&s[n - 16..]);
    } else if n >= 8 {
        dst[..8].copy_from_slice(&s[..8]);
        dst[n - 8..].copy_from_slice(&s[n - 8..]);
    } else if n >= 4 {
        dst[..4].copy_from_slice(&s[..4]);
        dst[n - 4..].copy_from_slice(&s[n - 4..]);
    } else {
        for (d, c) in dst.iter_mut().zip(s) {
            *d = *c;
        }
    }
    n
}

/// The CSV of a log formatted while the vehicle still flies: fed each sample the log keeps as
/// it keeps it (`rotorlab::run::fly_on_tapped`), it formats the rows on a thread of its own, a
/// chunk of samples at a time, and on a second one too once the flight is over (`finish`), and
/// writes each chunk into its sink as soon as the chunks before it are written: a single
/// flight's file costs little after the flight, and its text never waits whole in memory (the
/// default run's is 49 MB). `finish` leaves in the sink the bytes `write_csv` writes for the
/// finished log, the same to the byte (tested); a stream that saw other samples than the log
/// holds, or kept another stride, starts the sink over with `write_csv`.
pub struct CsvStream<W: CsvSink = Vec<u8>> {
    every: usize,
    /// Samples pushed so far.
    seen: usize,
    /// Those not yet sent to the formatting threads.
    chunk: Vec<Sample>,
    /// Chunks sent so far (the next chunk's index).
    sent: usize,
    /// The sink until the first sample; then it is in `shared`.
    sink: Option<W>,
    /// Set by the first sample: the rows' shape (diagnostics, rotor columns) and the header.
    shape: Option<((usize, bool), Vec<u8>)>,
    tx: Option<std::sync::mpsc::Sender<(usize, Vec<Sample>)>>,
    shared: Option<std::sync::Arc<Shared<W>>>,
    worker: Option<std::thread::JoinHandle<()>>,
}

/// Where a `CsvStream` writes: memory or a file, which it can empty to start over.
pub trait CsvSink: Write + Send + 'static {
    /// Empties the sink: the next byte written is its first.
    fn start_over(&mut self) -> std::io::Result<()>;
}

impl CsvSink for Vec<u8> {
    fn start_over(&mut self) -> std::io::Result<()> {
        self.clear();
        Ok(())
    }
}

impl CsvSink for std::fs::File {
    fn start_over(&mut self) -> std::io::Result<()> {
        self.set_len(0)?;
        std::io::Seek::seek(self, std::io::SeekFrom::Start(0)).map(|_| ())
    }
}

/// What the formatting threads share: the chunks waiting to be formatted, the sink, and the
/// formatted chunks' sample buffers for the stream's next chunks.
struct Shared<W> {
    chunks: std::sync::Mutex<std::sync::mpsc::Receiver<(usize, Vec<Sample>)>>,
    out: std::sync::Mutex<Ordered<W>>,
    /// Reused rather than freed, so that a stream whose formatting keeps up with the flight
    /// touches a few chunks' memory instead of one fresh 92 KB buffer per chunk (the chunks'
    /// copies were half of `rotorlab run`'s page faults; chunks waiting for a thread that lags
    /// are fresh memory still).
    spare_samples: std::sync::Mutex<Vec<Vec<Sample>>>,
}

/// The sink and the formatted chunks that wait for the ones before them.
struct Ordered<W> {
    sink: W,
    /// The index of the next chunk to write.
    next: usize,
    waiting: std::collections::BTreeMap<usize, Vec<u8>>,
    /// Written chunks' buffers, for the next chunks (their memory is touched once).
    spare: Vec<Vec<u8>>,
    /// The first write that failed; nothing is written after it.
    error: Option<std::io::Error>,
}

impl<W: Write> Ordered<W> {
    /// Takes chunk `index`'s bytes; writes it and every waiting chunk that follows it in order.
    fn accept(&mut self, index: usize, bytes: Vec<u8>) {
        self.waiting.insert(index, bytes);
        while let Some(mut bytes) = self.waiting.remove(&self.next) {
            if self.error.is_none() {
                self.error = self.sink.write_all(&bytes).err();
            }
            self.next += 1;
            bytes.clear();
            self.spare.push(bytes);
        }
    }
}

/// Samples per chunk (92 KB): every chunk but the last holds this many.
const STREAM_CHUNK: usize = 256;

/// Locks a mutex whose holder may have panicked: the panic itself reaches `finish` through the
/// thread's join, so the data is still the one to report from.
fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Formats chunks (index, samples) until the stream closes: rows on the stride `every` of the
/// whole log (sample k = index * STREAM_CHUNK + position), one byte buffer per chunk, handed to
/// the sink in order.
// `is_multiple_of` would need Rust 1.87; the workspace promises 1.80.
#[allow(clippy::manual_is_multiple_of)]
fn format_chunks<W: Write>(shared: &Shared<W>, shape: (usize, bool), every: usize) {
    let mut rows = RowFormatter::new(shape.0, shape.1);
    let mut row_bytes = 64 * ROW_MAX;
    loop {
        // The lock is held only while waiting for the next chunk.
        let Ok((index, samples)) = lock(&shared.chunks).recv() else { break };
        let mut bytes = lock(&shared.out).spare.pop().unwrap_or_default();
        bytes.reserve(samples.len() * row_bytes);
        for (i, s) in samples.iter().enumerate() {
            if (index * STREAM_CHUNK + i) % every == 0 {
                bytes.extend_from_slice(rows.line(s));
            }
        }
        row_bytes = bytes.len() / samples.len().max(1) + 64;
        lock(&shared.out).accept(index, bytes);
        let mut samples = samples;
        samples.clear();
        lock(&shared.spare_samples).push(samples);
    }
}

impl<W: CsvSink> CsvStream<W> {
    /// A stream for the CSV of every `every`-th sample (and the last one), as `write_csv`,
    /// into `sink`.
    pub fn new(every: usize, sink: W) -> Self {
        Self {
            every: every.max(1),
            seen: 0,
            chunk: Vec::new(),
            sent: 0,
            sink: Some(sink),
            shape: None,
            tx: None,
            shared: None,
            worker: None,
        }
    }

    /// The next sample the log kept; `log` is the log so far (for its header).
    pub fn push(&mut self, log: &FlightLog, s: &Sample) {
        if let Some(mut sink) = self.sink.take() {
            let shape = (log.diagnostic_names.len(), s.rotor_speeds_radps.is_some());
            let head = header_line(log);
            let error = sink.write_all(&head).err();
            self.shape = Some((shape, head));
            let (tx, rx) = std::sync::mpsc::channel();
            let out = Ordered { sink, next: 0, waiting: Default::default(), spare: Vec::new(), error };
            let shared = std::sync::Arc::new(Shared {
                chunks: std::sync::Mutex::new(rx),
                out: std::sync::Mutex::new(out),
                spare_samples: std::sync::Mutex::new(Vec::new()),
            });
            let (every, theirs) = (self.every, shared.clone());
            self.worker = Some(std::thread::spawn(move || format_chunks(&theirs, shape, every)));
            self.tx = Some(tx);
            self.shared = Some(shared);
            self.chunk.reserve_exact(STREAM_CHUNK);
        }
        // Copied once, straight into the chunk (`push(*s)` copied it to the stack first).
        self.chunk.extend_from_slice(std::slice::from_ref(s));
        self.seen += 1;
        if self.chunk.len() == STREAM_CHUNK {
            self.send();
        }
    }

    fn send(&mut self) {
        let spare = self.shared.as_ref().and_then(|sh| lock(&sh.spare_samples).pop());
        let chunk = std::mem::replace(&mut self.chunk, spare.unwrap_or_else(|| Vec::with_capacity(STREAM_CHUNK)));
        if let Some(tx) = &self.tx {
            // A worker that has gone (it panicked) is reported by `finish`.
            let _ = tx.send((self.sent, chunk));
        }
        self.sent += 1;
    }

    /// Completes the file for `log` kept on the stride `every` (header and rows) and gives the
    /// sink back: it then holds `write_csv(log, _, every)`'s bytes. The rows not formatted yet are
    /// formatted on two threads.
    #[allow(clippy::manual_is_multiple_of)] // as `format_chunks`
    pub fn finish(mut self, log: &FlightLog, every: usize) -> std::io::Result<W> {
        if !self.chunk.is_empty() {
            self.send();
        }
        self.tx = None; // the workers stop once the queue is empty
        let helper = match (&self.shared, &self.shape) {
            (Some(shared), Some((shape, _))) => {
                let (theirs, shape, every) = (shared.clone(), *shape, self.every);
                Some(std::thread::spawn(move || format_chunks(&theirs, shape, every)))
            }
            _ => None,
        };
        for h in [self.worker.take(), helper].into_iter().flatten() {
            h.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
        }
        let (mut sink, written) = match (self.sink.take(), self.shared.take()) {
            (Some(sink), _) => (sink, None),
            (None, Some(shared)) => {
                let shared = std::sync::Arc::into_inner(shared)
                    .ok_or_else(|| std::io::Error::other("a CSV formatting thread still holds the file"))?;
                let out = shared.out.into_inner().unwrap_or_else(|poisoned| poisoned.into_inner());
                if let Some(e) = out.error {
                    return Err(e);
                }
                let complete = out.next == self.sent && out.waiting.is_empty();
                (out.sink, Some(complete))
            }
            (None, None) => unreachable!("the sink is in the stream until the first sample, then shared"),
        };
        let n = log.samples.len();
        // The header names the diagnostics and, with the rotor columns, the shape of every row.
        let same_shape = match &self.shape {
            None => true,
            Some((_, head)) => *head == header_line(log),
        };
        if !(written == Some(true) && self.seen == n && n > 0 && same_shape && every.max(1) == self.every) {
            // Not the samples of this log (or none), or another stride: the file from the log itself.
            sink.start_over()?;
            // Buffered: `write_csv` hands its sink a row at a time.
            write_csv(log, std::io::BufWriter::with_capacity(1 << 20, &mut sink), every)?;
            return Ok(sink);
        }
        if (n - 1) % self.every != 0 {
            let mut last = RowFormatter::new(log.diagnostic_names.len(), log.has_rotors());
            sink.write_all(last.line(&log.samples[n - 1]))?;
        }
        sink.flush()?;
        Ok(sink)
    }
}

/// The most columns of a row: the state columns, the diagnostics, the accelerations, the rotors,
/// the sensing.
pub const ROW_MAX: usize = STATE_COLUMNS.len()
    + MAX_DIAGNOSTICS
    + ACCEL_COLUMNS.len()
    + ROTOR_COLUMNS.len()
    + BATTERY_COLUMNS.len()
    + SENSED_COLUMNS.len();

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
    if let Some(b) = &s.battery {
        out[n..n + 4].copy_from_slice(&[b.voltage_v, b.current_a, b.soc, b.max_rotor_speed_radps]);
        n += 4;
    }
    if let Some(x) = &s.sensed {
        let v = &x.seen;
        for part in [v.position_m, v.velocity_mps, v.euler_rad, v.euler_rate_radps, x.gyro_radps, x.accel_mps2, x.fix_m]
        {
            out[n..n + 3].copy_from_slice(&part);
            n += 3;
        }
        out[n] = x.baro_m;
        out[n + 1..n + 4].copy_from_slice(&x.mag);
        n += 4;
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

/// Reads a log written by `write_arrow`: its columns (float64, named as the CSV's header) become
/// the CSV's text, values in Rust's shortest round-trip form, read by `read_csv`: the same log as
/// the run's timeseries.csv would give, bit for bit. `path` names the file in errors.
#[cfg(feature = "arrow")]
pub fn read_arrow<R: Read + std::io::Seek>(r: R, path: &str, control_period_s: f64) -> Result<FlightLog, RunError> {
    use arrow_array::{cast::AsArray, types::Float64Type, Array};
    use std::fmt::Write as _;
    let err = |what: String| RunError::Format { path: path.into(), line: 1, what };
    let reader =
        arrow_ipc::reader::FileReader::try_new(r, None).map_err(|e| err(format!("not an Arrow IPC file: {e}")))?;
    let names: Vec<String> = reader.schema().fields().iter().map(|f| f.name().clone()).collect();
    let mut text = names.join(",");
    text.push('\n');
    for batch in reader {
        let b = batch.map_err(|e| err(format!("a record batch: {e}")))?;
        let cols: Vec<&arrow_array::PrimitiveArray<Float64Type>> = (0..b.num_columns())
            .map(|c| {
                b.column(c)
                    .as_primitive_opt::<Float64Type>()
                    .ok_or_else(|| err(format!("column `{}` is not float64", names[c])))
            })
            .collect::<Result<_, _>>()?;
        for i in 0..b.num_rows() {
            for (c, col) in cols.iter().enumerate() {
                if c > 0 {
                    text.push(',');
                }
                if col.is_null(i) {
                    return Err(err(format!("column `{}` has a null at row {i}", names[c])));
                }
                // Writing into a String cannot fail.
                let _ = write!(text, "{:?}", col.value(i));
            }
            text.push('\n');
        }
    }
    read_csv(text.as_bytes(), path, control_period_s)
}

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
    // After ax_d, ay_d: the rotor, battery and sensing groups, each whole or absent, in order.
    let after: Vec<&str> = header.iter().skip(accel + 2).collect();
    let mut at = 0;
    let mut group = |cols: &[&str]| {
        let here = after.len() >= at + cols.len() && after[at..at + cols.len()] == *cols;
        if here {
            at += cols.len();
        }
        here
    };
    let (rotors, battery, sensed) = (group(&ROTOR_COLUMNS), group(&BATTERY_COLUMNS), group(&SENSED_COLUMNS));
    if at != after.len() {
        return Err(err(1, "unexpected columns after ax_d, ay_d".into()));
    }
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
        // No flight has more samples: a longer file is not a log rotorlab wrote.
        if i > rotorlab::scenario::MAX_SAMPLES {
            return Err(err(
                line,
                format!("more than {} samples: not a rotorlab flight log", rotorlab::scenario::MAX_SAMPLES + 1),
            ));
        }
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
        let bo = ro + if rotors { 8 } else { 0 };
        let battery = battery.then(|| rotorlab::plant::BatteryReading {
            voltage_v: v[bo],
            current_a: v[bo + 1],
            soc: v[bo + 2],
            max_rotor_speed_radps: v[bo + 3],
        });
        let so = bo + if battery.is_some() { 4 } else { 0 };
        let sensed = sensed.then(|| rotorlab::sim::Sensed {
            seen: VehicleState {
                position_m: a3(so),
                velocity_mps: a3(so + 3),
                euler_rad: a3(so + 6),
                euler_rate_radps: a3(so + 9),
            },
            gyro_radps: a3(so + 12),
            accel_mps2: a3(so + 15),
            fix_m: a3(so + 18),
            baro_m: v[so + 21],
            mag: a3(so + 22),
        });
        log.push(Sample {
            t: v[0],
            state: VehicleState { position_m: a3(1), velocity_mps: a3(4), euler_rad: a3(7), euler_rate_radps: a3(10) },
            reference,
            command: Command::from_array([v[20], v[21], v[22], v[23]]),
            diagnostics,
            rotor_speeds_radps: rotors.then(|| [v[ro], v[ro + 1], v[ro + 2], v[ro + 3]]),
            delivered: rotors.then(|| Command::from_array([v[ro + 4], v[ro + 5], v[ro + 6], v[ro + 7]])),
            sensed,
            battery,
        });
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every length a field can have, at every offset parity: the bytes of the field, nothing
    /// before or after it touched.
    #[test]
    fn short_copies_copy_exactly_the_field() {
        let src: Vec<u8> = (0..40u8).map(|b| b'a' + b % 26).collect();
        for n in 0..=40 {
            for at in [0, 1, 3, 8] {
                let mut out = vec![b'#'; 100];
                assert_eq!(put_short(&mut out, at, &src[..n]), n);
                assert_eq!(&out[at..at + n], &src[..n], "n {n} at {at}");
                assert!(out[..at].iter().chain(&out[at + n..]).all(|c| *c == b'#'), "n {n} at {at}");
            }
        }
    }

    /// Chunks formatted out of order (two threads after the flight) reach the sink in order, and
    /// each written chunk's buffer is kept for reuse.
    #[test]
    fn chunks_reach_the_sink_in_their_order() {
        let mut o = Ordered { sink: Vec::new(), next: 0, waiting: Default::default(), spare: Vec::new(), error: None };
        o.accept(2, b"c".to_vec());
        o.accept(1, b"b".to_vec());
        assert!(o.sink.is_empty(), "nothing before chunk 0");
        o.accept(0, b"a".to_vec());
        assert_eq!(o.sink, b"abc");
        o.accept(4, b"e".to_vec());
        o.accept(3, b"d".to_vec());
        assert_eq!((o.sink.as_slice(), o.next, o.waiting.len(), o.spare.len()), (&b"abcde"[..], 5, 0, 5));
        assert!(o.spare.iter().all(|b| b.is_empty()));
    }
}
