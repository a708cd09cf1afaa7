//! timeseries.csv: a flight log as CSV, one row per (kept) sample, floats in shortest round-trip
//! form so that reading back is exact. Columns: `STATE_COLUMNS`, then the controller's diagnostic
//! channels by name (backstepping: s_z, s_phi, s_theta, s_psi), then `ACCEL_COLUMNS`, then on a
//! plant with rotors `ROTOR_COLUMNS`.

use crate::RunError;
use rotorlab::control::MAX_DIAGNOSTICS;
use rotorlab::sim::{FlightLog, Sample};
use rotorlab::state::{Command, VehicleState};
use rotorlab::trajectory::Reference;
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

/// Every n-th sample (and always the last one) as CSV. Numbers in ryu's shortest round-trip form
/// (`1.0`, `1e-7`: every value reads back to the same bits), written straight into one reused
/// line buffer: formatting the floats is most of what `rotorlab run` spends its time on, and
/// ryu takes a fraction of `Display`'s time. Nothing in the file ever needs quoting.
pub fn write_csv<W: Write>(log: &FlightLog, mut w: W, every: usize) -> std::io::Result<()> {
    let every = every.max(1);
    let rotors = log.has_rotors();
    let header = header(log);
    let mut line: Vec<u8> = Vec::with_capacity(1024);
    line.extend_from_slice(header.join(",").as_bytes());
    line.push(b'\n');
    w.write_all(&line)?;
    let nd = log.diagnostic_names.len();
    let last = log.samples.len().saturating_sub(1);
    let mut num = ryu::Buffer::new();
    for (k, s) in log.samples.iter().enumerate() {
        if k % every != 0 && k != last {
            continue;
        }
        line.clear();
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
            .chain(s.diagnostics[..nd].iter().copied())
            .chain([r.pos[2][0], r.pos[2][1]]);
        let rotor_vals = rotors
            .then(|| {
                s.rotor_speeds_radps
                    .unwrap_or([f64::NAN; 4])
                    .into_iter()
                    .chain(s.delivered.map(|d| d.as_array()).unwrap_or([f64::NAN; 4]))
            })
            .into_iter()
            .flatten();
        for (i, v) in vals.chain(rotor_vals).enumerate() {
            if i > 0 {
                line.push(b',');
            }
            // ryu writes NaN and inf as Display does: "NaN", "inf", "-inf".
            line.extend_from_slice(num.format(v).as_bytes());
        }
        line.push(b'\n');
        w.write_all(&line)?;
    }
    w.flush()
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
        let mut reference = Reference::default();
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
