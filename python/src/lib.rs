//! `rotorlab._rotorlab`: thin PyO3 bindings over rotorlab, rotorlab-experiment and
//! rotorlab-fuzzy. No physics here: every call converts its arguments, calls the Rust library and
//! converts the result to numpy arrays or Python dicts.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::{PyIOError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rotorlab::control::Controller;
use rotorlab::sim::{FlightLog, Outcome};
use rotorlab::state::{Command, VehicleState};
use rotorlab::trajectory::Reference;
use rotorlab::Scenario;
use rotorlab_experiment::RunError;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn run_error(e: RunError) -> PyErr {
    if e.is_input() {
        value_error(e)
    } else {
        PyIOError::new_err(e.to_string())
    }
}

fn json_to_py(py: Python<'_>, text: &str) -> PyResult<PyObject> {
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// The deepest nesting of lists and dicts a value set from Python may have: far past any
/// scenario's (a few levels), short of the stack a recursive conversion would overflow.
const MAX_DEPTH: usize = 64;

/// A Python value as a TOML value (bool, int, float, str, list, dict), nested at most
/// `MAX_DEPTH` deep (deeper is a ValueError, not a stack overflow).
fn to_toml(v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    to_toml_at(v, 0)
}

fn to_toml_at(v: &Bound<'_, PyAny>, depth: usize) -> PyResult<toml::Value> {
    if depth > MAX_DEPTH {
        return Err(value_error(format!(
            "a value nested more than {MAX_DEPTH} lists or dicts deep: no scenario key takes one"
        )));
    }
    let to_toml = |x: &Bound<'_, PyAny>| to_toml_at(x, depth + 1);
    if let Ok(b) = v.extract::<bool>() {
        if v.is_instance_of::<pyo3::types::PyBool>() {
            return Ok(toml::Value::Boolean(b));
        }
    }
    if v.is_instance_of::<pyo3::types::PyInt>() {
        return Ok(toml::Value::Integer(v.extract::<i64>()?));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(toml::Value::String(s));
    }
    if let Ok(l) = v.downcast::<PyList>() {
        return Ok(toml::Value::Array(l.iter().map(|x| to_toml(&x)).collect::<PyResult<_>>()?));
    }
    if let Ok(t) = v.downcast::<PyTuple>() {
        return Ok(toml::Value::Array(t.iter().map(|x| to_toml(&x)).collect::<PyResult<_>>()?));
    }
    if let Ok(d) = v.downcast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            t.insert(k.extract::<String>()?, to_toml(&x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    Err(value_error(format!("cannot set a scenario key to {}", v.repr()?)))
}

/// A scenario: the TOML format of `rotorlab run`, validated.
#[pyclass(name = "Scenario", module = "rotorlab")]
#[derive(Clone)]
struct PyScenario {
    inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Parses a scenario from a path or from TOML text; errors are ValueError naming the key.
    #[staticmethod]
    fn from_toml(path_or_text: &str) -> PyResult<Self> {
        let p = std::path::Path::new(path_or_text);
        let from_file = !path_or_text.contains('\n') && p.is_file();
        let text = if from_file {
            rotorlab_experiment::fs::read_input(p).map_err(PyIOError::new_err)?
        } else {
            path_or_text.to_string()
        };
        let mut inner = Scenario::from_toml_str(&text).map_err(value_error)?;
        // A CSV trajectory's relative path is relative to the scenario file, as on the command line.
        if from_file {
            inner.resolve_paths(p.parent().unwrap_or(std::path::Path::new(".")));
        }
        Ok(Self { inner })
    }

    /// The embedded default: the paper's helix under BSC on the design model.
    #[staticmethod]
    fn default() -> Self {
        Self { inner: Scenario::paper_default() }
    }

    /// Sets one key by the sweep's path syntax (`controller.gains.k_z`, `disturbance.wind[0].w20_mps`).
    /// An unknown key, a wrong type or a value out of range for that key is a ValueError naming
    /// it, and the scenario is left as it was; what depends on other keys (settle_time_s below
    /// duration_s) is checked by `validate()` and `fly()`, so keys can be set in any order.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut v = toml::Value::try_from(&self.inner).map_err(value_error)?;
        // A preset or a battery pack named here brings its values, as in a scenario file
        // (`set_all`: the preset's over the airframe's, the pack's over the battery's).
        rotorlab_experiment::montecarlo::path::set_all(&mut v, &[(key, &to_toml(value)?)])
            .map_err(|(k, m)| value_error(format!("`{k}`: {m}")))?;
        let sc: Scenario =
            v.try_into().map_err(|e: toml::de::Error| value_error(format!("`{key}`: {}", e.message())))?;
        if let Err(e) = sc.validate() {
            let mine = e.key == key || e.key.starts_with(&format!("{key}.")) || e.key.starts_with(&format!("{key}["));
            if mine {
                return Err(value_error(e));
            }
        }
        self.inner = sc;
        Ok(())
    }

    /// The value at one key path (the syntax of `set`: `controller.gains.k_z`,
    /// `disturbance.wind[0].w20_mps`) as a Python value (float, int, bool, str, list, dict): what
    /// `set` would write there. A key the scenario does not hold (a typo, or an optional table
    /// that is absent, such as `plant.rigid_body.battery` without a battery) is a KeyError naming
    /// the key and the keys present at that level.
    fn get(&self, py: Python<'_>, key: &str) -> PyResult<PyObject> {
        let v = toml::Value::try_from(&self.inner).map_err(value_error)?;
        let segs = rotorlab::scenario::parse_key_path(key).map_err(value_error)?;
        let mut cur = &v;
        let mut walked = String::new();
        for seg in &segs {
            let next = match seg {
                rotorlab::scenario::KeySegment::Key(k) => cur.get(k.as_str()),
                rotorlab::scenario::KeySegment::Index(i) => cur.as_array().and_then(|a| a.get(*i)),
            };
            let here = match seg {
                rotorlab::scenario::KeySegment::Key(k) if walked.is_empty() => k.clone(),
                rotorlab::scenario::KeySegment::Key(k) => format!("{walked}.{k}"),
                rotorlab::scenario::KeySegment::Index(i) => format!("{walked}[{i}]"),
            };
            cur = match next {
                Some(n) => n,
                None => {
                    let present = match cur {
                        toml::Value::Table(t) => {
                            format!("keys here: {}", t.keys().cloned().collect::<Vec<_>>().join(", "))
                        }
                        toml::Value::Array(a) => format!("the list has {} entries", a.len()),
                        other => format!("`{walked}` is a {}, not a table", other.type_str()),
                    };
                    return Err(pyo3::exceptions::PyKeyError::new_err(format!(
                        "`{here}` is not set in this scenario (no such key, or an optional table left out); {present}"
                    )));
                }
            };
            walked = here;
        }
        json_to_py(py, &serde_json::to_string(cur).map_err(value_error)?)
    }

    /// Whether the vehicle can follow the reference, before flying (what `rotorlab check`
    /// prints): a dict with `feasible`, `start_ok`, `join_s`, `shortfalls` (demand, first_t_s,
    /// worst_t_s, required, available, duration_s), `peaks`, the trajectory's `warnings` and `text`.
    fn check(&self, py: Python<'_>) -> PyResult<PyObject> {
        self.inner.validate().map_err(value_error)?;
        let tr = self.inner.build_trajectory().map_err(value_error)?;
        let f = rotorlab::feasibility::check(&self.inner, &tr);
        let shortfalls: Vec<serde_json::Value> = f
            .shortfalls
            .iter()
            .map(|s| {
                serde_json::json!({
                    "demand": s.demand.describe(),
                    "first_t_s": s.first_t_s,
                    "worst_t_s": s.worst_t_s,
                    "required": s.required,
                    "available": s.available,
                    "duration_s": s.duration_s,
                })
            })
            .collect();
        let v = serde_json::json!({
            "feasible": f.ok(),
            "start_ok": f.start.ok,
            "join_s": f.start.join_s,
            "position_gap_m": f.start.position_gap_m,
            "velocity_gap_mps": f.start.velocity_gap_mps,
            "shortfalls": shortfalls,
            "peaks": {
                "thrust_n": f.peaks.thrust_n,
                "tilt_rad": f.peaks.tilt_rad,
                "body_rate_radps": f.peaks.body_rate_radps,
                "rotor_speed_radps": f.peaks.rotor_speed_radps,
            },
            "warnings": tr.warnings,
            "text": f.to_string(),
        });
        json_to_py(py, &v.to_string())
    }

    /// Checks every key and the keys that depend on each other; a ValueError names the key.
    fn validate(&self) -> PyResult<()> {
        self.inner.validate().map_err(value_error)
    }

    /// The scenario as TOML (what `rotorlab run` reads).
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s
    }

    #[getter]
    fn control_period_s(&self) -> f64 {
        self.inner.control_period_s
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, controller={:?}, plant={:?}, duration_s={})",
            self.inner.name,
            self.inner.controller.label(),
            self.inner.plant.model,
            self.inner.duration_s
        )
    }
}

/// A flown scenario: the log as numpy arrays, the metrics as a dict, the outcome.
#[pyclass(name = "Flight", module = "rotorlab")]
struct PyFlight {
    log: FlightLog,
    metrics_json: String,
    outcome: Outcome,
}

fn rows<const K: usize>(log: &FlightLog, f: impl Fn(&rotorlab::sim::Sample) -> [f64; K]) -> Vec<f64> {
    log.samples.iter().flat_map(f).collect()
}

fn array2<'py, const K: usize>(
    py: Python<'py>,
    log: &FlightLog,
    f: impl Fn(&rotorlab::sim::Sample) -> [f64; K],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = log.samples.len();
    let flat = rows(log, f);
    PyArray1::from_vec(py, flat).reshape([n, K])
}

#[pymethods]
impl PyFlight {
    /// Sample times, s (n,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.log.samples.iter().map(|s| s.t).collect::<Vec<_>>().into_pyarray(py)
    }
    /// World position, m (n, 3).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.state.position_m)
    }
    /// World velocity, m/s (n, 3).
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.state.velocity_mps)
    }
    /// Euler angles (phi, theta, psi), rad, the paper's convention (n, 3).
    #[getter]
    fn attitude<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.state.euler_rad)
    }
    /// Euler-angle rates, rad/s (n, 3).
    #[getter]
    fn rates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.state.euler_rate_radps)
    }
    /// Reference position, m (n, 3).
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.reference.pos[0])
    }
    /// Reference velocity, m/s (n, 3).
    #[getter]
    fn reference_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.reference.pos[1])
    }
    /// Reference yaw, rad (n,).
    #[getter]
    fn reference_yaw<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.log.samples.iter().map(|s| s.reference.yaw[0]).collect::<Vec<_>>().into_pyarray(py)
    }
    /// The command held after each sample: (u_s N, tau_phi N, tau_theta N, tau_psi N m) (n, 4).
    #[getter]
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.log, |s| s.command.as_array())
    }
    /// Rotor speeds, rad/s (n, 4), on a plant with rotors; else None.
    #[getter]
    fn rotor_speed<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        if !self.log.has_rotors() {
            return Ok(None);
        }
        Ok(Some(array2(py, &self.log, |s| s.rotor_speeds_radps.unwrap_or([f64::NAN; 4]))?))
    }
    /// On a flight on its sensors (`[sensors]`, `[estimator]`): the state the controller saw and
    /// the sensors' last readings, as a dict of arrays: `position` (n, 3) m, `velocity` (n, 3)
    /// m/s, `attitude` (n, 3) rad, `rates` (n, 3) rad/s (the estimate, or the truth through
    /// `disturbance.sensing`), `gyro` (n, 3) rad/s, `accel` (n, 3) m/s^2 (the last IMU reading),
    /// `fix` (n, 3) m (the last position fix; NaN before the first), `baro` (n,) m, `mag` (n, 3)
    /// (the last barometer and magnetometer readings; NaN where not fitted). None otherwise.
    #[getter]
    fn sensed<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if !self.log.has_sensed() {
            return Ok(None);
        }
        let d = PyDict::new(py);
        let nan = rotorlab::sim::Sensed::default();
        let get = |s: &rotorlab::sim::Sample| s.sensed.unwrap_or(nan);
        d.set_item("position", array2(py, &self.log, |s| get(s).seen.position_m)?)?;
        d.set_item("velocity", array2(py, &self.log, |s| get(s).seen.velocity_mps)?)?;
        d.set_item("attitude", array2(py, &self.log, |s| get(s).seen.euler_rad)?)?;
        d.set_item("rates", array2(py, &self.log, |s| get(s).seen.euler_rate_radps)?)?;
        d.set_item("gyro", array2(py, &self.log, |s| get(s).gyro_radps)?)?;
        d.set_item("accel", array2(py, &self.log, |s| get(s).accel_mps2)?)?;
        d.set_item("fix", array2(py, &self.log, |s| get(s).fix_m)?)?;
        d.set_item("baro", self.log.samples.iter().map(|s| get(s).baro_m).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item("mag", array2(py, &self.log, |s| get(s).mag)?)?;
        Ok(Some(d))
    }
    /// On a plant with a battery (`plant.rigid_body.battery`): `voltage` V, `current` A, `soc`
    /// (0-1), `max_rotor_speed` rad/s (the top speed the pack gives under the present load),
    /// each (n,). None otherwise.
    #[getter]
    fn battery<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if !self.log.has_battery() {
            return Ok(None);
        }
        let d = PyDict::new(py);
        let col = |f: fn(&rotorlab::plant::BatteryReading) -> f64| -> Vec<f64> {
            self.log.samples.iter().map(|s| s.battery.as_ref().map_or(f64::NAN, f)).collect()
        };
        d.set_item("voltage", col(|b| b.voltage_v).into_pyarray(py))?;
        d.set_item("current", col(|b| b.current_a).into_pyarray(py))?;
        d.set_item("soc", col(|b| b.soc).into_pyarray(py))?;
        d.set_item("max_rotor_speed", col(|b| b.max_rotor_speed_radps).into_pyarray(py))?;
        Ok(Some(d))
    }
    /// The controller's named diagnostic channels (backstepping: s_z, s_phi, s_theta, s_psi).
    #[getter]
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (i, name) in self.log.diagnostic_names.iter().enumerate() {
            let v: Vec<f64> = self.log.samples.iter().map(|s| s.diagnostics[i]).collect();
            d.set_item(name, v.into_pyarray(py))?;
        }
        Ok(d)
    }
    /// Every metric (as metrics.json holds them), with how the flight ended: `complete` (False
    /// when it diverged: its integrals then cover a shorter time and are not comparable with a
    /// whole flight's), `outcome` ("flew" / "diverged"), `diverged_at_s` and `reason`.
    #[getter]
    fn metrics(&self, py: Python<'_>) -> PyResult<PyObject> {
        json_to_py(py, &self.metrics_json)
    }
    /// "flew", or "diverged at 0.73 s (...)".
    #[getter]
    fn outcome(&self) -> String {
        self.outcome.to_string()
    }
    #[getter]
    fn diverged(&self) -> bool {
        self.outcome.diverged()
    }
    #[getter]
    fn diverged_at_s(&self) -> Option<f64> {
        self.outcome.diverged_at_s()
    }
    #[getter]
    fn controller(&self) -> String {
        self.log.controller.clone()
    }
    #[getter]
    fn plant(&self) -> String {
        self.log.plant.clone()
    }
    fn __len__(&self) -> usize {
        self.log.samples.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "Flight({} on {}, {} samples, {})",
            self.log.controller,
            self.log.plant,
            self.log.samples.len(),
            self.outcome
        )
    }
}

fn flight(r: rotorlab::RunResult) -> PyResult<PyFlight> {
    // The metrics say how the flight ended: a diverged flight's integrals cover a shorter time and
    // must not be compared with a whole flight's ("complete": False, "outcome", "reason").
    let mut m = serde_json::to_value(&r.metrics).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(obj) = m.as_object_mut() {
        let o = r.flight.outcome;
        obj.insert("complete".into(), (!o.diverged()).into());
        obj.insert("outcome".into(), o.kind().into());
        obj.insert("diverged_at_s".into(), o.diverged_at_s().into());
        let reason = match o {
            rotorlab::sim::Outcome::Completed => serde_json::Value::Null,
            rotorlab::sim::Outcome::Diverged { why, .. } => why.to_string().into(),
        };
        obj.insert("reason".into(), reason);
    }
    let metrics_json = m.to_string();
    Ok(PyFlight { outcome: r.flight.outcome, log: r.flight.log, metrics_json })
}

/// A controller written in Python: `update(t, state, reference) -> (u_s, tau_phi, tau_theta, tau_psi)`.
struct PyController {
    obj: Py<PyAny>,
    label: String,
}

/// The first exception a Python controller or factory raised during a call into Rust: the flight
/// it happened in ends at once (a non-finite command), and the call raises it when it returns
/// (`raise_failure`), whatever campaign flew it.
static PY_FAILURE: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);

fn fail(e: PyErr) {
    let mut f = PY_FAILURE.lock().unwrap_or_else(|p| p.into_inner());
    if f.is_none() {
        *f = Some(e);
    }
    CANCEL.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Set while a batch must stop: Ctrl-C seen by the waiting interpreter, or a Python controller
/// raised. Python controllers then end their flights at once, and `fly_many` and `paper` fly no
/// further flight.
static CANCEL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn cancelled() -> bool {
    CANCEL.load(std::sync::atomic::Ordering::Relaxed)
}

/// The most log memory one `fly_many` batch may hold, bytes (the logs are returned together).
const MAX_BATCH_LOG_BYTES: f64 = 8e9;

/// How often the interpreter, waiting for a batch, looks for a signal (Ctrl-C): Python runs
/// signal handlers only on its main thread, which waits here.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(50);

/// Runs `f` with the GIL released (campaigns fly on the rayon pool; a Python controller takes the
/// GIL per update) on a thread of its own, while this thread polls for signals: Ctrl-C (or any
/// handler's exception) cancels the batch and is raised once it has stopped. Then raises the first
/// exception a Python controller raised meanwhile (SystemExit and KeyboardInterrupt included: they
/// reach the caller as the exceptions they are).
fn flying<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    PY_FAILURE.lock().unwrap_or_else(|p| p.into_inner()).take();
    CANCEL.store(false, std::sync::atomic::Ordering::Relaxed);
    let (tx, rx) = std::sync::mpsc::channel();
    let out = std::thread::scope(|scope| {
        scope.spawn(move || {
            // The receiver outlives this thread (the scope joins it): a failed send cannot happen.
            let _ = tx.send(f());
        });
        let mut interrupted = None;
        let mut rx = rx;
        loop {
            // The receiver moved in and out (it is Send, not Sync).
            let (got, back) = py.allow_threads(move || (rx.recv_timeout(SIGNAL_POLL), rx));
            rx = back;
            match got {
                Ok(v) => break interrupted.map_or(Ok(v), Err),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if interrupted.is_none() {
                        if let Err(e) = py.check_signals() {
                            CANCEL.store(true, std::sync::atomic::Ordering::Relaxed);
                            interrupted = Some(e);
                        }
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    break Err(interrupted.unwrap_or_else(|| {
                        PyRuntimeError::new_err("the flights' thread ended without a result (a panic: a defect)")
                    }))
                }
            }
        }
    });
    CANCEL.store(false, std::sync::atomic::Ordering::Relaxed);
    let out = out?;
    match PY_FAILURE.lock().unwrap_or_else(|p| p.into_inner()).take() {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

fn state_dict<'py>(py: Python<'py>, s: &VehicleState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("position", s.position_m.to_vec())?;
    d.set_item("velocity", s.velocity_mps.to_vec())?;
    d.set_item("euler", s.euler_rad.to_vec())?;
    d.set_item("euler_rate", s.euler_rate_radps.to_vec())?;
    Ok(d)
}

fn reference_dict<'py>(py: Python<'py>, r: &Reference) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, name) in ["position", "velocity", "acceleration", "jerk", "snap"].iter().enumerate() {
        d.set_item(*name, r.pos[k].to_vec())?;
    }
    d.set_item("yaw", r.yaw[..3].to_vec())?;
    Ok(d)
}

impl Controller for PyController {
    fn label(&self) -> &str {
        &self.label
    }
    fn update(&mut self, t: f64, _dt_s: f64, measured: &VehicleState, reference: &Reference) -> Command {
        if cancelled() {
            // The batch is stopping (Ctrl-C, or another flight's controller raised): end this one.
            return Command::from_array([f64::NAN; 4]);
        }
        let r = Python::with_gil(|py| -> PyResult<[f64; 4]> {
            let out =
                self.obj.call_method1(py, "update", (t, state_dict(py, measured)?, reference_dict(py, reference)?))?;
            let v: Vec<f64> = out.extract(py)?;
            if v.len() != 4 {
                return Err(value_error(format!(
                    "update() returned {} values: return (u_s, tau_phi, tau_theta, tau_psi)",
                    v.len()
                )));
            }
            Ok([v[0], v[1], v[2], v[3]])
        });
        let c = r.unwrap_or_else(|e| {
            // The flight ends at once (a non-finite command); the error is raised after it.
            fail(e);
            [f64::NAN; 4]
        });
        Command::from_array(c)
    }
}

fn label_of(py: Python<'_>, obj: &Py<PyAny>, default: &str) -> String {
    obj.getattr(py, "label").and_then(|l| l.extract::<String>(py)).unwrap_or_else(|_| default.to_string())
}

/// A controller kind defined in Python: `factory(params, nominal)` returns an object with
/// `update(t, state, reference)`.
struct PyKind {
    factory: Py<PyAny>,
}

impl rotorlab::control::ExternalKind for PyKind {
    fn build(
        &self,
        params: &toml::Table,
        nominal: rotorlab::vehicle::VehicleParams,
    ) -> Result<Box<dyn Controller>, rotorlab::FieldError> {
        Python::with_gil(|py| {
            let raised = |e: PyErr| {
                let message = format!("the Python factory raised {e}");
                // SystemExit and KeyboardInterrupt are no errors of the scenario: the call raises
                // them as they are (`flying`).
                if !e.is_instance_of::<pyo3::exceptions::PyException>(py) {
                    fail(e);
                }
                rotorlab::FieldError::new("", message)
            };
            let as_py = |v: String| json_to_py(py, &v);
            let p = as_py(serde_json::to_string(params).unwrap_or_else(|_| "{}".into())).map_err(raised)?;
            let n = as_py(serde_json::to_string(&nominal).unwrap_or_else(|_| "{}".into())).map_err(raised)?;
            let obj = self.factory.call1(py, (p, n)).map_err(raised)?;
            let label = label_of(py, &obj, "python");
            Ok(Box::new(PyController { obj, label }) as Box<dyn Controller>)
        })
    }
}

/// One Python object flown once by `fly(scenario, controller=obj)`: a kind whose only build hands
/// it over.
struct PyInstance {
    obj: std::sync::Mutex<Option<(Py<PyAny>, String)>>,
}

impl rotorlab::control::ExternalKind for PyInstance {
    fn build(
        &self,
        _: &toml::Table,
        _: rotorlab::vehicle::VehicleParams,
    ) -> Result<Box<dyn Controller>, rotorlab::FieldError> {
        match self.obj.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some((obj, label)) => Ok(Box::new(PyController { obj, label })),
            None => Err(rotorlab::FieldError::new(
                "",
                "a controller object flies once: register a factory (rotorlab.register_controller) to fly it in campaigns",
            )),
        }
    }
}

/// Registers a Python controller kind as `name`: `factory(params, nominal)` (a class or a
/// function; `params` the scenario's `[controller.params]` as a dict, `nominal` the controller's
/// vehicle parameters as a dict) returns an object whose `update(t, state, reference)` returns
/// (u_s, tau_phi, tau_theta, tau_psi). A scenario or a `[[contender]]` table then names it with
/// `kind = "external"`, `controller = name`, and it flies in every campaign (one by one).
#[pyfunction]
fn register_controller(name: &str, factory: Py<PyAny>) -> PyResult<()> {
    rotorlab::control::external::register(name, std::sync::Arc::new(PyKind { factory })).map_err(value_error)
}

/// Removes a registered controller kind; True where there was one.
#[pyfunction]
fn unregister_controller(name: &str) -> bool {
    rotorlab::control::external::unregister(name)
}

/// The registered controller kinds, by name.
#[pyfunction]
fn registered_controllers() -> Vec<String> {
    rotorlab::control::external::registered()
}

/// Flies a scenario; with `controller`, a Python object whose `update(t, state, reference)`
/// returns (u_s, tau_phi, tau_theta, tau_psi) flies instead of the scenario's controller (slower:
/// one Python call per control sample), as a registered kind does. `log_every = n` keeps every
/// n-th sample (and the last) in the returned log, as the scenario key `output.log_every` does;
/// the metrics use them all.
#[pyfunction]
#[pyo3(signature = (scenario, controller=None, log_every=None))]
fn fly(
    py: Python<'_>,
    scenario: &PyScenario,
    controller: Option<Py<PyAny>>,
    log_every: Option<usize>,
) -> PyResult<PyFlight> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static INSTANCES: AtomicU64 = AtomicU64::new(0);
    let mut sc = scenario.inner.clone();
    if let Some(n) = log_every {
        sc.output.log_every = n;
    }
    let Some(obj) = controller else {
        return flight(flying(py, || rotorlab::fly_scenario(&sc))?.map_err(value_error)?);
    };
    let label = label_of(py, &obj, "python");
    let name = format!("python-instance-{}", INSTANCES.fetch_add(1, Ordering::Relaxed));
    let kind = PyInstance { obj: std::sync::Mutex::new(Some((obj, label.clone()))) };
    rotorlab::control::external::register(&name, std::sync::Arc::new(kind)).map_err(value_error)?;
    sc.controller = rotorlab::control::ControllerConfig::External(rotorlab::control::ExternalConfig {
        controller: name.clone(),
        name: Some(label),
        nominal: sc.controller.nominal(),
        params: Default::default(),
    });
    let r = flying(py, || rotorlab::fly_scenario(&sc));
    rotorlab::control::external::unregister(&name);
    flight(r?.map_err(value_error)?)
}

fn pool(threads: Option<usize>) -> PyResult<rayon::ThreadPool> {
    let n = match threads {
        Some(n) => rotorlab_experiment::flights::check_threads(n).map_err(|m| value_error(format!("threads={m}")))?,
        None => 0,
    };
    rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Flies many scenarios in parallel with the GIL released, those that share a plant kind, a
/// path and a timing side by side in lanes (`rotorlab_experiment::flights`); the results are
/// identical to flying them one by one, for any `threads`.
#[pyfunction]
#[pyo3(signature = (scenarios, threads=None))]
fn fly_many(py: Python<'_>, scenarios: Vec<PyScenario>, threads: Option<usize>) -> PyResult<Vec<PyFlight>> {
    use rotorlab_experiment::flights::fly_each_result;
    let p = pool(threads)?;
    let scs: Vec<Scenario> = scenarios.into_iter().map(|s| s.inner).collect();
    // The batch's logs are all held at once: check their sum before flying (each log alone is
    // bounded by the scenario's validation; a thousand of them are not).
    let sample_bytes = std::mem::size_of::<rotorlab::sim::Sample>() as f64;
    let bytes: f64 = scs
        .iter()
        .map(|s| (s.duration_s / s.control_period_s / s.output.log_every.max(1) as f64 + 2.0) * sample_bytes)
        .sum();
    if bytes > MAX_BATCH_LOG_BYTES {
        return Err(pyo3::exceptions::PyMemoryError::new_err(format!(
            "fly_many of {} scenarios would hold {:.1} GB of logs (at most {:.0} GB): fly them in smaller batches, or keep every n-th sample with `output.log_every`",
            scs.len(),
            bytes / 1e9,
            MAX_BATCH_LOG_BYTES / 1e9
        )));
    }
    let stop = |r| {
        if cancelled() {
            return Err(rotorlab_experiment::RunError::Input("the batch was stopped".into()));
        }
        Ok(r)
    };
    let results = flying(py, || p.install(|| fly_each_result(&scs, rotorlab::Logging::Scenario, |_, r| stop(r))))?;
    let results = results.map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    results.into_iter().map(|r| flight(r.map_err(value_error)?)).collect()
}

/// The paper matrix (48 flights): a dict with `runs` (one dict per cell: id, plant, trajectory,
/// disturbed, control_period_s, controller, outcome, diverged_at_s, metrics) and `verdicts`.
#[pyfunction]
#[pyo3(signature = (duration_s=100.0, threads=None))]
fn paper(py: Python<'_>, duration_s: f64, threads: Option<usize>) -> PyResult<PyObject> {
    use rotorlab_experiment::paper;
    if !(duration_s.is_finite() && (1.0..=5000.0).contains(&duration_s)) {
        return Err(value_error(format!("duration_s {duration_s}: must lie in [1, 5000] s")));
    }
    let settings = paper::PaperSettings { duration_s, ..paper::PaperSettings::default() };
    let p = pool(threads)?;
    let stop = || match cancelled() {
        true => Err(rotorlab_experiment::RunError::Input("the paper matrix was stopped".into())),
        false => Ok(()),
    };
    let rs = flying(py, || p.install(|| paper::run_cases(&paper::matrix(), &settings, |_, _| stop())))?
        .map_err(run_error)?;
    let runs: Vec<serde_json::Value> = rs
        .iter()
        .map(|r| {
            serde_json::json!({
                "id": r.case.id(),
                "plant": paper::plant_tag(r.case.plant),
                "trajectory": r.case.trajectory.name(),
                "disturbed": r.case.disturbed,
                "control_period_s": r.case.control_period_s,
                "controller": r.case.controller.name(),
                "outcome": r.outcome.kind(),
                "diverged_at_s": r.outcome.diverged_at_s(),
                "metrics": r.metrics,
            })
        })
        .collect();
    let verdicts = paper::verdicts(&rs);
    let text = serde_json::json!({ "runs": runs, "verdicts": verdicts }).to_string();
    json_to_py(py, &text)
}

/// A Monte Carlo sweep (a spec file, as `rotorlab sweep`) into `out`: the per-controller summary as
/// a list of dicts; sweep.csv and sweep.json are in `out`.
#[pyfunction]
#[pyo3(signature = (spec, out, threads=None, resume=false, force=false))]
fn sweep(
    py: Python<'_>,
    spec: &str,
    out: &str,
    threads: Option<usize>,
    resume: bool,
    force: bool,
) -> PyResult<PyObject> {
    use rotorlab_experiment::montecarlo as mc;
    let path = std::path::Path::new(spec);
    let text = rotorlab_experiment::fs::read_input(path).map_err(PyIOError::new_err)?;
    let s = mc::SweepSpec::from_toml_str(&text, path.parent().unwrap_or(std::path::Path::new(".")))
        .map_err(|e| value_error(format!("{spec}: {e}")))?;
    let dir = std::path::PathBuf::from(out);
    let opts = mc::SweepOptions { resume, force, ..Default::default() };
    let p = pool(threads)?;
    flying(py, || p.install(|| mc::run_sweep(&s, &dir, &opts, &|_, _| {})))?.map_err(run_error)?;
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).map_err(|e| PyIOError::new_err(e.to_string()))?;
    let summary = mc::summarize(&csv).map_err(run_error)?;
    let rows: Vec<serde_json::Value> = summary
        .iter()
        .map(|c| {
            let mut m = serde_json::Map::new();
            for (k, st) in &c.metrics {
                m.insert(k.to_string(), serde_json::json!({"mean": st.mean, "median": st.median, "p95": st.p95}));
            }
            serde_json::json!({
                "controller": c.controller, "flew": c.flew, "diverged": c.diverged, "invalid": c.invalid,
                "failure_rate": c.failure_rate, "metrics": m,
            })
        })
        .collect();
    json_to_py(py, &serde_json::Value::Array(rows).to_string())
}

/// Tunes a contender by a tuning spec file (as `rotorlab tune`) into `out`: a dict with the
/// parameters (names, start, best), the training and test costs, and the history of costs. The
/// spec's `contender` is a built-in or one of `contenders` (a `[[contender]]` file's path or text,
/// as `--contenders`: a registered Python controller among them).
#[pyfunction]
#[pyo3(signature = (spec, out, threads=None, contenders=None))]
fn tune(py: Python<'_>, spec: &str, out: &str, threads: Option<usize>, contenders: Option<&str>) -> PyResult<PyObject> {
    use rotorlab_experiment::tune;
    let path = std::path::Path::new(spec);
    let text = rotorlab_experiment::fs::read_input(path).map_err(PyIOError::new_err)?;
    let list = with_contenders(rotorlab_experiment::contenders::defaults(), contenders)?;
    let s = tune::TuneSpec::from_toml_str(&text, path.parent().unwrap_or(std::path::Path::new(".")), &list)
        .map_err(|e| value_error(format!("{spec}: {e}")))?;
    let fp = tune::run::fingerprint(&text, &s);
    let dir = std::path::PathBuf::from(out);
    let p = pool(threads)?;
    let r = flying(py, || p.install(|| tune::tune(&s, &fp, &dir, false, &|_| {})))?.map_err(run_error)?;
    let text = serde_json::json!({
        "parameters": s.parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        "start": r.start_values,
        "best": r.best_values,
        "train_cost_start": r.train_cost_start,
        "train_cost_best": r.train_cost_best,
        "test_cost_start": r.test_cost_start,
        "test_cost_best": r.test_cost_best,
        "history": r.history.iter().map(|e| e.cost).collect::<Vec<_>>(),
        "best_scenario": r.best_scenario.to_toml_string(),
    })
    .to_string();
    json_to_py(py, &text)
}

/// `base` with the contenders of `src` (a `[[contender]]` file's path or its TOML text): a label
/// already there is replaced, others are added, as `--contenders FILE` does.
fn with_contenders(
    mut base: Vec<rotorlab_experiment::contenders::Contender>,
    src: Option<&str>,
) -> PyResult<Vec<rotorlab_experiment::contenders::Contender>> {
    use rotorlab_experiment::contenders as cs;
    let Some(src) = src else { return Ok(base) };
    let p = std::path::Path::new(src);
    let extra = if !src.contains('\n') && p.is_file() {
        cs::load(p).map_err(run_error)?
    } else {
        cs::parse(src).map_err(|e| value_error(format!("contenders: {e}")))?
    };
    for c in extra {
        match base.iter_mut().find(|d| d.label == c.label) {
            Some(d) => *d = c,
            None => base.push(c),
        }
    }
    Ok(base)
}

/// The robustness campaign (as `rotorlab robustness`): every factor at every severity on the
/// rigid-body helix, flown by the paper's three laws and the `contenders` (a `[[contender]]` file's
/// path or its TOML text; a label already there replaces it), registered Python controllers
/// among them. A dict with `runs` (one per flight: case, factor, severity, controller, outcome,
/// diverged_at_s, metrics, vitals) and `markdown` (robustness.md's text, with its verdict).
#[pyfunction]
#[pyo3(signature = (contenders=None, duration_s=100.0, threads=None))]
fn robustness(py: Python<'_>, contenders: Option<&str>, duration_s: f64, threads: Option<usize>) -> PyResult<PyObject> {
    use rotorlab_experiment::{contenders as cs, report, robustness as rb};
    if !(duration_s.is_finite() && duration_s > rb::EVENT_S && duration_s <= 5000.0) {
        return Err(value_error(format!("duration_s {duration_s}: must lie in ({}, 5000] s", rb::EVENT_S)));
    }
    let list = with_contenders(cs::paper_three(), contenders)?;
    let p = pool(threads)?;
    let (cases, res) = flying(py, || p.install(|| rb::run_all(duration_s, &list, |_| {})))?.map_err(run_error)?;
    let (md, _) = report::robustness_md_csv(&cases, &res, &list, duration_s);
    let runs: Vec<serde_json::Value> = res
        .iter()
        .map(|r| {
            serde_json::json!({
                "case": r.case,
                "factor": cases[r.case].factor,
                "severity": cases[r.case].severity,
                "controller": r.controller,
                "outcome": r.outcome.kind(),
                "diverged_at_s": r.outcome.diverged_at_s(),
                "metrics": r.metrics,
                "vitals": r.vitals,
            })
        })
        .collect();
    json_to_py(py, &serde_json::json!({ "runs": runs, "markdown": md }).to_string())
}

/// A fuzzy system (.fis, .fll, .fcl) with its engine.
#[pyclass(name = "FuzzySystem", module = "rotorlab.fuzzy")]
struct PyFuzzy {
    engine: rotorlab_fuzzy::Engine,
    /// The compiled fast path where the system fits it (two inputs on a grid; equal to the engine
    /// within rounding, rotorlab-fuzzy's tests show).
    compiled: Option<rotorlab_fuzzy::CompiledGrid2>,
    inputs: Vec<(String, f64, f64)>,
    outputs: Vec<String>,
}

#[pymethods]
impl PyFuzzy {
    /// Input names.
    #[getter]
    fn inputs(&self) -> Vec<String> {
        self.inputs.iter().map(|i| i.0.clone()).collect()
    }
    /// Output names.
    #[getter]
    fn outputs(&self) -> Vec<String> {
        self.outputs.clone()
    }
    /// Evaluates rows of inputs: `x` of shape (n, inputs) -> (n, outputs).
    fn evaluate<'py>(&mut self, py: Python<'py>, x: PyReadonlyArray2<'py, f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = x.as_array();
        let (n, k) = a.dim();
        if k != self.inputs.len() {
            return Err(value_error(format!("x has {k} columns; this system has {} inputs", self.inputs.len())));
        }
        let m = self.outputs.len();
        if let Some(c) = &self.compiled {
            let flat: Vec<f64> = a.iter().copied().collect();
            let out = py.allow_threads(|| (0..n).map(|i| c.eval(flat[2 * i], flat[2 * i + 1])).collect::<Vec<f64>>());
            return PyArray1::from_vec(py, out).reshape([n, 1]);
        }
        let rows: Vec<Vec<f64>> = a.outer_iter().map(|r| r.to_vec()).collect();
        let engine = &mut self.engine;
        let out = py.allow_threads(|| -> Result<Vec<f64>, rotorlab_fuzzy::FuzzyError> {
            let mut out = vec![0.0; n * m];
            for (i, r) in rows.iter().enumerate() {
                engine.evaluate(r, &mut out[i * m..(i + 1) * m])?;
            }
            Ok(out)
        });
        let out = out.map_err(value_error)?;
        PyArray1::from_vec(py, out).reshape([n, m])
    }
    /// The surface of output `output` of a two-input system over its input ranges: (X, Y, Z),
    /// each (points, points).
    #[pyo3(signature = (points=101, output=0))]
    fn surface<'py>(&mut self, py: Python<'py>, points: usize, output: usize) -> PyResult<Surface<'py>> {
        if self.inputs.len() != 2 || output >= self.outputs.len() || !(2..=2001).contains(&points) {
            return Err(value_error("surface needs a two-input system, an output index and 2 to 2001 points"));
        }
        let (lx, hx) = (self.inputs[0].1, self.inputs[0].2);
        let (ly, hy) = (self.inputs[1].1, self.inputs[1].2);
        let at = |lo: f64, hi: f64, i: usize| lo + (hi - lo) * i as f64 / (points - 1) as f64;
        let (mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new());
        let mut y = vec![0.0; self.outputs.len()];
        for j in 0..points {
            for i in 0..points {
                let (a, b) = (at(lx, hx, i), at(ly, hy, j));
                self.engine.evaluate(&[a, b], &mut y).map_err(value_error)?;
                xs.push(a);
                ys.push(b);
                zs.push(y[output]);
            }
        }
        let shape = [points, points];
        Ok((
            PyArray1::from_vec(py, xs).reshape(shape)?,
            PyArray1::from_vec(py, ys).reshape(shape)?,
            PyArray1::from_vec(py, zs).reshape(shape)?,
        ))
    }
}

/// (X, Y, Z) of a surface.
type Surface<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// Loads a fuzzy system from a .fis, .fll or .fcl file.
#[pyfunction]
fn fuzzy_load(path: &str) -> PyResult<PyFuzzy> {
    let sys = rotorlab_fuzzy::format::load(std::path::Path::new(path)).map_err(value_error)?;
    let inputs = sys.inputs.iter().map(|v| (v.name.clone(), v.min, v.max)).collect();
    let outputs = sys.outputs.iter().map(|v| v.name.clone()).collect();
    let compiled = rotorlab_fuzzy::CompiledGrid2::compile(&sys).ok();
    let engine = rotorlab_fuzzy::Engine::new(sys).map_err(value_error)?;
    Ok(PyFuzzy { engine, compiled, inputs, outputs })
}

/// The paper's 7x7 FBSC system as shipped.
#[pyfunction]
fn fuzzy_paper() -> PyResult<PyFuzzy> {
    let sys = rotorlab::control::fbsc::load_system(None).map_err(value_error)?;
    let inputs = sys.inputs.iter().map(|v| (v.name.clone(), v.min, v.max)).collect();
    let outputs = sys.outputs.iter().map(|v| v.name.clone()).collect();
    let compiled = rotorlab_fuzzy::CompiledGrid2::compile(&sys).ok();
    let engine = rotorlab_fuzzy::Engine::new(sys).map_err(value_error)?;
    Ok(PyFuzzy { engine, compiled, inputs, outputs })
}

/// Writes a flight's run folder as `rotorlab run` does (timeseries.csv, metrics.json, scenario.toml).
#[pyfunction]
fn write_run(py: Python<'_>, scenario: &PyScenario, out: &str) -> PyResult<()> {
    let sc = scenario.inner.clone();
    let r = flying(py, || rotorlab::fly_scenario(&sc))?.map_err(value_error)?;
    let out = std::path::Path::new(out);
    // One writer a folder, as the CLI's (docs/reliability.md).
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(out).map_err(run_error)?;
    rotorlab_experiment::write_run(out, &sc, &r).map_err(run_error)
}

/// The vehicle presets (`vehicle.preset`), by name.
#[pyfunction]
fn presets() -> Vec<&'static str> {
    rotorlab::vehicle::Preset::ALL.iter().map(|p| p.name()).collect()
}

#[pymodule]
fn _rotorlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyFlight>()?;
    m.add_class::<PyFuzzy>()?;
    m.add_function(wrap_pyfunction!(fly, m)?)?;
    m.add_function(wrap_pyfunction!(fly_many, m)?)?;
    m.add_function(wrap_pyfunction!(paper, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(fuzzy_load, m)?)?;
    m.add_function(wrap_pyfunction!(fuzzy_paper, m)?)?;
    m.add_function(wrap_pyfunction!(write_run, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(robustness, m)?)?;
    m.add_function(wrap_pyfunction!(register_controller, m)?)?;
    m.add_function(wrap_pyfunction!(unregister_controller, m)?)?;
    m.add_function(wrap_pyfunction!(registered_controllers, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
