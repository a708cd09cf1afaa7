//! The data behind report.html's interactive views: for each comparison (a group of flights on
//! one trajectory), a shared time grid, the reference from the trajectory itself (so a run that
//! diverged early does not shorten it), and each run's channels, embedded once as base64 float32.
//!
//! Each flight is cut into `BINS` equal bins over the whole duration with two points per bin:
//! positions and attitude are sampled there (they are smooth), tracking errors and inputs keep the
//! bin's minimum and maximum in time order (the min/max envelope: a chattering input stays
//! visible). A bin after a divergence is NaN (a gap in the charts).

use rotorlab::sim::{FlightLog, Sample};
use rotorlab::trajectory::Trajectory;
use serde_json::{json, Value};

/// Bins per flight (two points each).
pub const BINS: usize = 250;

/// One run of a group: its channels already binned (`RunData::from_log`, from the full-rate log
/// while the flight is in memory: a log thinned by taking every n-th sample aliases chattering).
pub struct ExploreRun<'a> {
    pub label: &'a str,
    pub data: &'a RunData,
    pub diverged_at_s: Option<f64>,
}

/// A run's binned channels, base64 float32, by name.
#[derive(Debug, Clone, PartialEq)]
pub struct RunData {
    pub channels: Vec<(&'static str, String)>,
}

impl RunData {
    /// Bins `log` (every sample) over a flight of `duration_s`.
    pub fn from_log(log: &FlightLog, duration_s: f64) -> Self {
        let times = grid(duration_s);
        let mut channels = Vec::new();
        let last_t = log.samples.last().map_or(0.0, |s| s.t);
        for (name, get) in SAMPLED {
            let v: Vec<f64> = times
                .iter()
                .map(|&t| {
                    if t > last_t + 1e-9 || log.samples.is_empty() {
                        return f64::NAN;
                    }
                    let i = log.samples.partition_point(|s| s.t < t).min(log.samples.len() - 1);
                    get(&log.samples[i])
                })
                .collect();
            channels.push((name, b64_f32(&v)));
        }
        // The enveloped channels of a bin together: one pass over the log for all of them.
        let mut env: Vec<Vec<f64>> = ENVELOPED.iter().map(|_| Vec::with_capacity(2 * BINS)).collect();
        for k in 0..BINS {
            let b = bin(log, k, duration_s);
            if b.is_empty() {
                for v in &mut env {
                    v.extend([f64::NAN, f64::NAN]);
                }
                continue;
            }
            let mut lo = [(0, f64::INFINITY); ENVELOPED.len()];
            let mut hi = [(0, f64::NEG_INFINITY); ENVELOPED.len()];
            for (i, s) in b.iter().enumerate() {
                for (c, (_, get)) in ENVELOPED.iter().enumerate() {
                    let x = get(s);
                    if x < lo[c].1 {
                        lo[c] = (i, x);
                    }
                    if x > hi[c].1 {
                        hi[c] = (i, x);
                    }
                }
            }
            for (c, v) in env.iter_mut().enumerate() {
                if lo[c].0 <= hi[c].0 {
                    v.extend([lo[c].1, hi[c].1]);
                } else {
                    v.extend([hi[c].1, lo[c].1]);
                }
            }
        }
        for ((name, _), v) in ENVELOPED.iter().zip(&env) {
            channels.push((*name, b64_f32(v)));
        }
        Self { channels }
    }
}

/// Flights compared on one trajectory.
pub struct ExploreGroup<'a> {
    pub id: String,
    pub title: String,
    pub duration_s: f64,
    pub settle_s: f64,
    pub trajectory: &'a dyn Trajectory,
    pub runs: Vec<ExploreRun<'a>>,
}

fn b64_f32(v: &[f64]) -> String {
    let mut bytes = Vec::with_capacity(v.len() * 4);
    for x in v {
        bytes.extend_from_slice(&(*x as f32).to_le_bytes());
    }
    super::report::base64(&bytes)
}

type Get = fn(&Sample) -> f64;

const SAMPLED: [(&str, Get); 6] = [
    ("x", |s| s.state.position_m[0]),
    ("y", |s| s.state.position_m[1]),
    ("z", |s| s.state.position_m[2]),
    ("phi", |s| s.state.euler_rad[0]),
    ("theta", |s| s.state.euler_rad[1]),
    ("psi", |s| s.state.euler_rad[2]),
];

const ENVELOPED: [(&str, Get); 8] = [
    ("ex", |s| s.state.position_m[0] - s.reference.pos[0][0]),
    ("ey", |s| s.state.position_m[1] - s.reference.pos[0][1]),
    ("ez", |s| s.state.position_m[2] - s.reference.pos[0][2]),
    // The yaw error wrapped to [-180, 180) deg, as the figures draw it.
    ("epsi", |s| rotorlab::state::wrap_pi(s.state.euler_rad[2] - s.reference.yaw[0]).to_degrees()),
    ("u", |s| s.command.thrust_n),
    ("tphi", |s| s.command.tau_phi_n),
    ("ttheta", |s| s.command.tau_theta_n),
    ("tpsi", |s| s.command.tau_psi_nm),
];

/// The grid times: two per bin, at a quarter and three quarters of it.
fn grid(duration_s: f64) -> Vec<f64> {
    let w = duration_s / BINS as f64;
    (0..BINS).flat_map(|k| [(k as f64 + 0.25) * w, (k as f64 + 0.75) * w]).collect()
}

/// The samples of `log` in bin k of the flight.
fn bin(log: &FlightLog, k: usize, duration_s: f64) -> &[Sample] {
    let w = duration_s / BINS as f64;
    let (a, b) = (k as f64 * w, (k + 1) as f64 * w);
    let s = &log.samples;
    let i0 = s.partition_point(|x| x.t < a);
    let i1 = if k + 1 == BINS { s.len() } else { s.partition_point(|x| x.t < b) };
    &s[i0.min(s.len())..i1.max(i0).min(s.len())]
}

fn run_json(run: &ExploreRun) -> Value {
    let mut ch = serde_json::Map::new();
    for (name, v) in &run.data.channels {
        ch.insert((*name).into(), json!(v));
    }
    json!({ "label": run.label, "div": run.diverged_at_s, "ch": Value::Object(ch) })
}

/// The JSON embedded in report.html.
pub fn data_json(groups: &[ExploreGroup]) -> String {
    let gs: Vec<Value> = groups
        .iter()
        .map(|g| {
            let times = grid(g.duration_s);
            let refs: Vec<_> = times.iter().map(|&t| g.trajectory.reference(t)).collect();
            let axis = |i: usize| b64_f32(&refs.iter().map(|r| r.pos[0][i]).collect::<Vec<_>>());
            json!({
                "id": g.id,
                "title": g.title,
                "T": g.duration_s,
                "ts": g.settle_s,
                "t": b64_f32(&times),
                "ref": {
                    "x": axis(0),
                    "y": axis(1),
                    "z": axis(2),
                    "psi": b64_f32(&refs.iter().map(|r| rotorlab::state::wrap_pi(r.yaw[0])).collect::<Vec<_>>()),
                },
                "runs": g.runs.iter().map(run_json).collect::<Vec<_>>(),
            })
        })
        .collect();
    // `</` cannot appear in JSON numbers or base64, and labels are escaped below.
    json!({ "groups": gs }).to_string().replace("</", "<\\/")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_keeps_a_spike_and_a_divergence_leaves_a_gap() {
        let mut sc = rotorlab::Scenario::paper_default();
        sc.duration_s = 10.0;
        sc.metrics.settle_time_s = 5.0;
        let r = rotorlab::fly_scenario(&sc).unwrap();
        let mut log = r.flight.log.clone();
        // A spike in one sample of the thrust, and the flight cut at 6 s.
        let k = log.samples.len() / 3;
        log.samples[k].command.thrust_n = 1e3;
        log.samples.retain(|s| s.t <= 6.0);
        let tr = sc.build_trajectory().unwrap();
        let data = RunData::from_log(&log, 10.0);
        let g = ExploreGroup {
            id: "g".into(),
            title: "t".into(),
            duration_s: 10.0,
            settle_s: 5.0,
            trajectory: &tr,
            runs: vec![ExploreRun { label: "bsc", data: &data, diverged_at_s: Some(6.0) }],
        };
        let v: Value = serde_json::from_str(&data_json(&[g])).unwrap();
        let decode = |s: &str| -> Vec<f32> {
            let b = crate::figures::report::base64_decode(s);
            b.chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
        };
        let u = decode(v["groups"][0]["runs"][0]["ch"]["u"].as_str().unwrap());
        assert_eq!(u.len(), 2 * BINS);
        assert!(u.contains(&1e3), "the spike survives the envelope");
        // BSC's sgn chatters sample to sample: each bin spans both extremes (a log thinned to
        // every 10th sample would show one).
        let (lo, hi) = (u[2 * 100], u[2 * 100 + 1]);
        assert!((lo - hi).abs() > 1.0, "bin 100: {lo} .. {hi}");
        let x = decode(v["groups"][0]["runs"][0]["ch"]["x"].as_str().unwrap());
        assert!(x[..2 * BINS * 6 / 10 - 2].iter().all(|v| v.is_finite()));
        assert!(x[2 * BINS * 6 / 10 + 2..].iter().all(|v| v.is_nan()), "after the divergence: gaps");
        // The reference spans the whole flight, from the trajectory.
        let rx = decode(v["groups"][0]["ref"]["x"].as_str().unwrap());
        assert!(rx.iter().all(|v| v.is_finite()) && rx.len() == 2 * BINS);
    }
}
