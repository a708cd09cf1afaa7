//! The flight log: one row per control sample, written as CSV and read back.

use crate::plant::{Command, VehicleState};
use crate::trajectory::Reference;
use serde::Serialize;
use std::io::{Read, Write};
use std::path::Path;

/// One control sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    pub t: f64,
    pub state: VehicleState,
    pub reference: Reference,
    /// The command computed at t and held until the next sample (what the actuators received).
    pub command: Command,
    /// The wrench the rotors deliver at the sample, at their actual speeds (rigid body only).
    pub delivered: Option<Command>,
    pub rotor_speeds_radps: Option<[f64; 4]>,
    /// Sliding variables (z, phi, theta, psi).
    pub surfaces: [f64; 4],
}

/// All samples of one flight.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLog {
    pub plant: String,
    pub controller: String,
    pub control_period_s: f64,
    pub samples: Vec<Sample>,
}

/// CSV columns (SI units; angles in rad).
pub const BASE_COLUMNS: [&str; 30] = [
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
    "s_z",
    "s_phi",
    "s_theta",
    "s_psi",
    "ax_d",
    "ay_d",
];
pub const ROTOR_COLUMNS: [&str; 8] =
    ["w1", "w2", "w3", "w4", "u_s_delivered", "tau_phi_delivered", "tau_theta_delivered", "tau_psi_delivered"];

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("cannot write `{path}`: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("`{path}` line {line}: {what}")]
    Parse { path: String, line: usize, what: String },
}

impl FlightLog {
    pub fn with_capacity(plant: &str, controller: &str, control_period_s: f64, n: usize) -> Self {
        Self { plant: plant.into(), controller: controller.into(), control_period_s, samples: Vec::with_capacity(n) }
    }

    pub fn push(&mut self, s: Sample) {
        self.samples.push(s);
    }

    /// Every n-th sample and the last one (for figures of long flights).
    pub fn decimated(&self, every: usize) -> FlightLog {
        let every = every.max(1);
        let last = self.samples.len().saturating_sub(1);
        let samples =
            self.samples.iter().enumerate().filter(|(k, _)| k % every == 0 || *k == last).map(|(_, s)| *s).collect();
        FlightLog {
            plant: self.plant.clone(),
            controller: self.controller.clone(),
            control_period_s: self.control_period_s * every as f64,
            samples,
        }
    }

    pub fn has_rotors(&self) -> bool {
        self.samples.first().is_some_and(|s| s.rotor_speeds_radps.is_some())
    }

    /// Time series as CSV. Floats in shortest round-trip form, so reading back is exact.
    pub fn write_csv<W: Write>(&self, w: W) -> Result<(), csv::Error> {
        self.write_csv_every(w, 1)
    }

    /// Every n-th sample (and always the last one) as CSV.
    pub fn write_csv_every<W: Write>(&self, w: W, every: usize) -> Result<(), csv::Error> {
        let every = every.max(1);
        let mut out = csv::Writer::from_writer(w);
        let rotors = self.has_rotors();
        let mut header: Vec<&str> = BASE_COLUMNS.to_vec();
        if rotors {
            header.extend(ROTOR_COLUMNS);
        }
        out.write_record(&header)?;
        let mut row: Vec<String> = Vec::with_capacity(header.len());
        let last = self.samples.len().saturating_sub(1);
        for (k, s) in self.samples.iter().enumerate() {
            if k % every != 0 && k != last {
                continue;
            }
            row.clear();
            let st = &s.state;
            let r = &s.reference;
            let vals = [s.t]
                .into_iter()
                .chain(st.position_m)
                .chain(st.velocity_mps)
                .chain(st.euler_rad)
                .chain(st.euler_rate_radps)
                .chain(r.pos[0])
                .chain(r.pos[1])
                .chain([r.yaw[0]])
                .chain(s.command.as_array())
                .chain(s.surfaces)
                .chain([r.pos[2][0], r.pos[2][1]]);
            row.extend(vals.map(|v| v.to_string()));
            if rotors {
                row.extend(s.rotor_speeds_radps.unwrap_or([f64::NAN; 4]).iter().map(|v| v.to_string()));
                row.extend(s.delivered.map(|d| d.as_array()).unwrap_or([f64::NAN; 4]).iter().map(|v| v.to_string()));
            }
            out.write_record(&row)?;
        }
        out.flush()?;
        Ok(())
    }

    /// Reads a log written by `write_csv` (the references' higher derivatives are not stored:
    /// only what the metrics and figures need comes back).
    pub fn read_csv<R: Read>(r: R, path: &str, control_period_s: f64) -> Result<Self, LogError> {
        let mut rd = csv::Reader::from_reader(r);
        let header =
            rd.headers().map_err(|e| LogError::Parse { path: path.into(), line: 1, what: e.to_string() })?.clone();
        if header.iter().take(BASE_COLUMNS.len()).ne(BASE_COLUMNS.iter().copied()) {
            return Err(LogError::Parse {
                path: path.into(),
                line: 1,
                what: "not a rotorlab timeseries.csv header".into(),
            });
        }
        let rotors = header.len() == BASE_COLUMNS.len() + ROTOR_COLUMNS.len();
        let mut log = FlightLog::with_capacity("", "", control_period_s, 1024);
        for (i, rec) in rd.records().enumerate() {
            let line = i + 2;
            let rec = rec.map_err(|e| LogError::Parse { path: path.into(), line, what: e.to_string() })?;
            let v: Vec<f64> = rec
                .iter()
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| LogError::Parse { path: path.into(), line, what: format!("not a number: {e}") })?;
            if v.len() != header.len() {
                return Err(LogError::Parse { path: path.into(), line, what: "wrong number of fields".into() });
            }
            let a3 = |o: usize| [v[o], v[o + 1], v[o + 2]];
            let mut reference = Reference::default();
            reference.pos[0] = a3(13);
            reference.pos[1] = a3(16);
            reference.pos[2] = [v[28], v[29], 0.0];
            reference.yaw[0] = v[19];
            log.push(Sample {
                t: v[0],
                state: VehicleState {
                    position_m: a3(1),
                    velocity_mps: a3(4),
                    euler_rad: a3(7),
                    euler_rate_radps: a3(10),
                },
                reference,
                command: Command::from_array([v[20], v[21], v[22], v[23]]),
                surfaces: [v[24], v[25], v[26], v[27]],
                rotor_speeds_radps: rotors.then(|| [v[30], v[31], v[32], v[33]]),
                delivered: rotors.then(|| Command::from_array([v[34], v[35], v[36], v[37]])),
            });
        }
        Ok(log)
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so that an
/// interrupted run never leaves a half-written file.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), LogError> {
    let io = |source| LogError::Io { path: path.display().to_string(), source };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io(e));
    }
    Ok(())
}
