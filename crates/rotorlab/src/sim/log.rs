//! The flight log: one row per control sample, kept in memory, and the `Recorder` trait through
//! which the loop hands out samples (to a log, a thinned log, the streaming metrics). Writing the
//! log to disk (CSV, Arrow) is the experiment crate's business.

use crate::control::MAX_DIAGNOSTICS;
use crate::spare;
use crate::state::{Command, VehicleState};
use crate::trajectory::Reference;
use serde::Serialize;

/// The reference as a sample keeps it: position, velocity and acceleration (`pos[0..3]`, as in
/// `Reference::pos`) and the heading (`yaw[0]`). What the metrics, the files and the figures use;
/// the controller saw the whole `Reference` (up to the snap). Half its size: the log is written
/// once per control period and its memory is a fifth of a logged flight's cost.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LoggedReference {
    /// Reference position (m), velocity (m/s) and acceleration (m/s^2), world frame.
    pub pos: [[f64; 3]; 3],
    /// Reference heading psi_d, rad.
    pub yaw: [f64; 1],
}

impl From<&Reference> for LoggedReference {
    #[inline]
    fn from(r: &Reference) -> Self {
        LoggedReference { pos: [r.pos[0], r.pos[1], r.pos[2]], yaw: [r.yaw[0]] }
    }
}

/// One control sample.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Sample {
    /// Time of the sample, s.
    pub t: f64,
    /// The plant's true state at t (the controller saw the sensors' view of it).
    pub state: VehicleState,
    /// The reference at t.
    pub reference: LoggedReference,
    /// The command computed at t and held until the next sample (what the actuators received).
    pub command: Command,
    /// The wrench the rotors deliver at the sample, at their actual speeds (rigid body only).
    pub delivered: Option<Command>,
    /// Rotor speeds at the sample, rad/s (rigid body only).
    pub rotor_speeds_radps: Option<[f64; 4]>,
    /// The controller's internal signals, named by `FlightLog::diagnostic_names` (the first
    /// `diagnostic_names.len()` entries are used).
    pub diagnostics: [f64; MAX_DIAGNOSTICS],
    /// What the sensors read and the controller saw, where the scenario has `[sensors]` or
    /// `[estimator]`.
    pub sensed: Option<Sensed>,
    /// The battery's terminal voltage, current, charge and top rotor speed at the sample, where
    /// the plant has one (`plant.rigid_body.battery`).
    pub battery: Option<crate::plant::BatteryReading>,
}

/// A sample's sensing: the state the controller saw (the estimate, or the truth through
/// `disturbance.sensing`) and the sensors' last readings, held between their samples (NaN before
/// a sensor's first reading or where it is not fitted).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sensed {
    /// The state the controller saw.
    pub seen: VehicleState,
    /// The last gyroscope reading, rad/s.
    pub gyro_radps: [f64; 3],
    /// The last accelerometer reading, m/s^2.
    pub accel_mps2: [f64; 3],
    /// The last position fix, m.
    pub fix_m: [f64; 3],
    /// The last barometric altitude, m.
    pub baro_m: f64,
    /// The last magnetometer reading (body frame, a unit field plus noise).
    pub mag: [f64; 3],
}

impl Default for Sensed {
    fn default() -> Self {
        Sensed {
            seen: VehicleState::default(),
            gyro_radps: [f64::NAN; 3],
            accel_mps2: [f64::NAN; 3],
            fix_m: [f64::NAN; 3],
            baro_m: f64::NAN,
            mag: [f64::NAN; 3],
        }
    }
}

/// All samples of one flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLog {
    /// Name of the plant flown (`Plant::name`).
    pub plant: String,
    /// Label of the controller (`Controller::label`).
    pub controller: String,
    /// Names of the controller's diagnostic channels (`Sample::diagnostics`).
    pub diagnostic_names: Vec<String>,
    /// Time between kept samples, s: the control period times the thinning factor.
    pub control_period_s: f64,
    /// The samples, in time order.
    pub samples: Vec<Sample>,
}

impl FlightLog {
    /// An empty log with room for `n` samples.
    pub fn with_capacity(
        plant: &str,
        controller: &str,
        diagnostic_names: &[&str],
        control_period_s: f64,
        n: usize,
    ) -> Self {
        Self {
            plant: plant.into(),
            controller: controller.into(),
            diagnostic_names: diagnostic_names.iter().map(|s| s.to_string()).collect(),
            control_period_s,
            samples: sample_memory(n),
        }
    }

    /// Appends a sample.
    pub fn push(&mut self, s: Sample) {
        self.samples.push(s);
    }

    /// Appends a copy of `s`, copied once, straight into the buffer (`push(*s)` copied it to
    /// the stack first: two `memcpy` calls of a sample each step of a logged flight).
    #[inline]
    pub fn push_copy(&mut self, s: &Sample) {
        self.samples.extend_from_slice(std::slice::from_ref(s));
    }

    /// Whether sample `k` is among those `decimated(every)` keeps: every n-th and the last one
    /// (the one rule the thinned log, the CSV and the Arrow writers follow).
    #[inline]
    pub fn keeps(&self, k: usize, every: usize) -> bool {
        on_stride(k, every) || k + 1 == self.samples.len()
    }

    /// Every n-th sample and the last one (for figures and files of long flights).
    pub fn decimated(&self, every: usize) -> FlightLog {
        let every = every.max(1);
        let mut log = self.clone_header();
        log.samples = self.samples.iter().enumerate().filter(|(k, _)| self.keeps(*k, every)).map(|(_, s)| *s).collect();
        log.control_period_s = self.control_period_s * every as f64;
        log
    }

    /// Everything but the samples.
    pub fn clone_header(&self) -> FlightLog {
        FlightLog {
            plant: self.plant.clone(),
            controller: self.controller.clone(),
            diagnostic_names: self.diagnostic_names.clone(),
            control_period_s: self.control_period_s,
            samples: Vec::new(),
        }
    }

    /// Whether the samples carry a battery's readings (`Sample::battery`); false for an empty log.
    pub fn has_battery(&self) -> bool {
        self.samples.first().is_some_and(|s| s.battery.is_some())
    }

    /// Whether the samples carry sensing (`Sample::sensed`); false for an empty log.
    pub fn has_sensed(&self) -> bool {
        self.samples.first().is_some_and(|s| s.sensed.is_some())
    }

    /// Whether the samples carry rotor speeds (a rigid-body flight); false for an empty log.
    pub fn has_rotors(&self) -> bool {
        self.samples.first().is_some_and(|s| s.rotor_speeds_radps.is_some())
    }
}

impl Drop for FlightLog {
    /// A long log's memory goes back to its thread for the next flight's log (`sample_memory`).
    fn drop(&mut self) {
        if (POOLED_MIN_SAMPLES..=POOLED_MAX_SAMPLES).contains(&self.samples.capacity()) {
            self.samples.clear();
            spare::give_back(&SAMPLE_MEMORY, std::mem::take(&mut self.samples), Vec::capacity);
        }
    }
}

/// A log shorter than this (1 MiB of samples) allocates afresh: the heap's reuse and the few
/// page faults cost little. (At 4 MiB the paper's logs thinned to 10 ms, 10,001 samples of
/// 4.08 MB, fell just below it and were faulted in afresh for every flight.)
const POOLED_MIN_SAMPLES: usize = (1 << 20) / std::mem::size_of::<Sample>();
/// A thread keeps logs of at most this much memory for its next flights (64 MiB: a 2.7-minute
/// flight at 1 kHz; with `spare::SPARES_PER_THREAD` of them, 256 MiB per thread at most).
const POOLED_MAX_SAMPLES: usize = (64 << 20) / std::mem::size_of::<Sample>();

thread_local! {
    /// The memory of the longest logs the thread has dropped, for its next logs (`crate::spare`).
    static SAMPLE_MEMORY: std::cell::RefCell<Vec<Vec<Sample>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Room for `n` samples. A thread's earlier log (of at least `n` samples, dropped since) lends
/// its memory, already mapped: the page faults of a fresh 36 MB log were a quarter of a logged
/// flight on the design model, paid again by every flight of a loop, a Monte Carlo batch or a
/// benchmark. Otherwise fresh memory, mapped ahead (`prefaulted`).
fn sample_memory(n: usize) -> Vec<Sample> {
    (n >= POOLED_MIN_SAMPLES)
        .then(|| spare::take(&SAMPLE_MEMORY, |v| v.capacity() >= n, Vec::capacity))
        .flatten()
        .unwrap_or_else(|| prefaulted(n))
}

/// The parts of a sample that cost a call to compute beyond what the loop needs anyway: the
/// controller's diagnostics and the wrench the rotors deliver. A recorder names those it reads
/// (`Recorder::reads`); the loop fills them only where a recorder of the flight reads them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleParts {
    /// `Sample::diagnostics`.
    pub diagnostics: bool,
    /// `Sample::delivered`.
    pub delivered: bool,
}

impl SampleParts {
    /// Every part.
    pub const ALL: SampleParts = SampleParts { diagnostics: true, delivered: true };
    /// Neither: the time, state, reference, command and rotor speeds only.
    pub const CORE: SampleParts = SampleParts { diagnostics: false, delivered: false };

    /// The parts either reads.
    pub fn or(self, o: SampleParts) -> SampleParts {
        SampleParts { diagnostics: self.diagnostics || o.diagnostics, delivered: self.delivered || o.delivered }
    }
}

/// Where the control loop puts each sample. Implementations must not allocate per sample (the
/// loop is allocation-free once started: `tests/no_alloc.rs`).
pub trait Recorder {
    /// Sample `k` of the flight (k = 0, 1, ...).
    fn record(&mut self, k: usize, s: &Sample);
    /// The flight has ended; `last` (sample `k`) was the last one passed to `record`.
    fn finish(&mut self, _k: usize, _last: &Sample) {}
    /// The parts of the samples this recorder reads (asked once, before the first sample):
    /// those it does not name hold unspecified values (zeros and `None` as the loop leaves
    /// them). By default every part.
    fn reads(&self) -> SampleParts {
        SampleParts::ALL
    }
}

/// Keeps every sample.
impl Recorder for FlightLog {
    #[inline]
    fn record(&mut self, _k: usize, s: &Sample) {
        self.push_copy(s);
    }
}

/// Keeps every `every`-th sample and the last one while the vehicle flies: the samples
/// `FlightLog::keeps` names, without holding the full-rate log first (tested equal to `decimated`).
pub struct Thinned<'a> {
    /// The log the kept samples are appended to.
    pub log: &'a mut FlightLog,
    /// Keep every n-th sample (0 counts as 1).
    pub every: usize,
}

/// Sample `k` falls on the stride of every `every`-th sample.
// `is_multiple_of` would need Rust 1.87; the workspace promises 1.80.
#[allow(clippy::manual_is_multiple_of)]
#[inline]
fn on_stride(k: usize, every: usize) -> bool {
    k % every.max(1) == 0
}

impl Recorder for Thinned<'_> {
    #[inline]
    fn record(&mut self, k: usize, s: &Sample) {
        if on_stride(k, self.every) {
            self.log.push_copy(s);
        }
    }
    fn finish(&mut self, k: usize, last: &Sample) {
        if !on_stride(k, self.every) {
            self.log.push_copy(last);
        }
    }
}

/// Nothing kept (a flight flown for its outcome only).
impl Recorder for () {
    #[inline]
    fn record(&mut self, _k: usize, _s: &Sample) {}
    fn reads(&self) -> SampleParts {
        SampleParts::CORE
    }
}

/// Both, in order.
impl<A: Recorder, B: Recorder> Recorder for (A, B) {
    #[inline]
    fn record(&mut self, k: usize, s: &Sample) {
        self.0.record(k, s);
        self.1.record(k, s);
    }
    fn finish(&mut self, k: usize, last: &Sample) {
        self.0.finish(k, last);
        self.1.finish(k, last);
    }
    fn reads(&self) -> SampleParts {
        self.0.reads().or(self.1.reads())
    }
}

impl<R: Recorder + ?Sized> Recorder for &mut R {
    #[inline]
    fn record(&mut self, k: usize, s: &Sample) {
        (**self).record(k, s);
    }
    fn finish(&mut self, k: usize, last: &Sample) {
        (**self).finish(k, last);
    }
    fn reads(&self) -> SampleParts {
        (**self).reads()
    }
}

/// A vector with room for `n` items whose memory the kernel maps ahead of the flight that fills
/// it. A long log is tens of MB of fresh pages; faulting them in one by one as the samples land
/// costs the flight about half its time (a trap per 4 KiB page, in a VM an exit too). On Linux a
/// helper thread asks for them all at once (`madvise(MADV_POPULATE_WRITE)`, which maps the
/// pages without touching their contents, so the flight writing into them meanwhile is not a
/// data race); the pages it has not reached yet fault in as before. Elsewhere, or for a small
/// log, a plain `Vec::with_capacity`.
pub(crate) fn prefaulted<T>(n: usize) -> Vec<T> {
    prefaulted_with_helper(n).0
}

/// `prefaulted`, and the helper thread if one was started.
fn prefaulted_with_helper<T>(n: usize) -> (Vec<T>, Option<std::thread::JoinHandle<()>>) {
    let v = Vec::with_capacity(n);
    #[cfg(target_os = "linux")]
    let helper = populate_async(v.as_ptr() as usize, v.capacity() * std::mem::size_of::<T>());
    #[cfg(not(target_os = "linux"))]
    let helper = None;
    (v, helper)
}

/// Logs smaller than this fault in cheaply enough (and may reuse the heap's pages).
#[cfg(target_os = "linux")]
const PREFAULT_MIN_BYTES: usize = 4 << 20;
/// At most this much of a log is mapped ahead (a 25-minute flight at 1 ms): a flight that
/// diverges early should not have committed gigabytes it never wrote; the rest faults in as it
/// fills.
#[cfg(target_os = "linux")]
const PREFAULT_MAX_BYTES: usize = 512 << 20;

#[cfg(target_os = "linux")]
fn populate_async(start: usize, bytes: usize) -> Option<std::thread::JoinHandle<()>> {
    const PAGE: usize = 4096;
    if bytes < PREFAULT_MIN_BYTES {
        return None;
    }
    let (a, e) = ((start + PAGE - 1) & !(PAGE - 1), (start + bytes.min(PREFAULT_MAX_BYTES)) & !(PAGE - 1));
    if e <= a {
        return None;
    }
    // A thread that cannot start leaves the pages to fault in as the log fills.
    std::thread::Builder::new()
        .name("rotorlab-prefault".into())
        .spawn(move || {
            // SAFETY: MADV_POPULATE_WRITE only maps pages of the range (zero-filled where none was
            // mapped, untouched where one was); it reads and writes no memory of the program. If
            // the log was freed meanwhile the call fails harmlessly (ENOMEM) or maps pages of
            // whatever now lives there, contents unchanged. The result is advice: ignored.
            unsafe {
                libc::madvise(a as *mut libc::c_void, e - a, libc::MADV_POPULATE_WRITE);
            }
        })
        .ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_filled_while_its_pages_are_mapped_keeps_every_value() {
        // 16 MiB: above the threshold, so a helper maps the pages while this thread writes.
        let n = (16 << 20) / std::mem::size_of::<[f64; 4]>();
        let (mut v, helper) = prefaulted_with_helper::<[f64; 4]>(n);
        assert!(v.capacity() >= n);
        #[cfg(target_os = "linux")]
        assert!(helper.is_some(), "a large log is mapped ahead");
        for k in 0..n {
            v.push([k as f64, -(k as f64), 0.5, 1.0]);
        }
        if let Some(h) = helper {
            h.join().unwrap();
        }
        assert!(v.iter().enumerate().all(|(k, s)| *s == [k as f64, -(k as f64), 0.5, 1.0]));
        let (small, none) = prefaulted_with_helper::<u8>(1000);
        assert!(small.capacity() >= 1000 && none.is_none());
    }

    fn log_of(n: usize) -> FlightLog {
        FlightLog::with_capacity("paper", "bsc", &[], 1e-3, n)
    }

    fn sample(k: usize) -> Sample {
        Sample {
            t: k as f64,
            state: VehicleState::at_rest([k as f64, 0.0, 1.0]),
            reference: LoggedReference::default(),
            command: Command::default(),
            delivered: None,
            rotor_speeds_radps: Some([k as f64; 4]),
            diagnostics: [0.5; MAX_DIAGNOSTICS],
            sensed: None,
            battery: None,
        }
    }

    #[test]
    fn a_long_logs_memory_serves_the_threads_next_log_and_starts_empty() {
        std::thread::spawn(|| {
            let n = POOLED_MIN_SAMPLES + 10;
            let mut first = log_of(n);
            for k in 0..n {
                first.push(sample(k));
            }
            let at = first.samples.as_ptr();
            drop(first);
            let mut second = log_of(n - 5);
            assert_eq!(second.samples.as_ptr(), at, "the dropped log's memory is reused");
            assert!(second.samples.is_empty() && second.samples.capacity() >= n);
            for k in 0..n {
                second.push(sample(2 * k));
            }
            assert!(second.samples.iter().enumerate().all(|(k, s)| *s == sample(2 * k)));
            // A log needing more than the pool holds gets fresh memory; a short one never takes it.
            drop(second);
            let longer = log_of(2 * n);
            assert_ne!(longer.samples.as_ptr(), at);
            let short = log_of(100);
            assert_ne!(short.samples.as_ptr(), at);
            let again = log_of(n);
            assert_eq!(again.samples.as_ptr(), at, "still pooled");
        })
        .join()
        .unwrap();
    }
}
