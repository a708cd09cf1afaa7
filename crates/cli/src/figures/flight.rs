//! Figures of one flight: 3-D path, positions and velocities, attitude, errors, inputs, rotors.

use super::plot::{envelope, Figure, Panel, Series, PALETTE, REFERENCE};
use plotters::style::RGBColor;
use rotorlab::sim::{FlightLog, Sample};

/// Points per plotted series (min/max envelope beyond that) of the figure files.
pub const MAX_POINTS: usize = 2400;
/// Points per series of the figures inlined in report.html (smaller, to keep it a few MB).
pub const REPORT_POINTS: usize = 240;

/// Several quantities of a log as plotted series (`envelope` beyond `points`), in one pass.
fn ts(log: &FlightLog, get: &[&dyn Fn(&Sample) -> f64], points: usize) -> Vec<Vec<(f64, f64)>> {
    envelopes(&log.samples, get, points.max(16))
}

/// `envelope` of the series (t, get(s)) of each getter over `samples`, all in one pass over
/// them: the same points as `envelope` of each series alone. A 100 s log at 1 ms is 36 MB, and
/// a figure wants a dozen of its quantities: one pass instead of one per quantity (each of which
/// also built the whole series first).
pub fn envelopes(samples: &[Sample], get: &[&dyn Fn(&Sample) -> f64], max: usize) -> Vec<Vec<(f64, f64)>> {
    let n = samples.len();
    if n <= max || max < 4 {
        return get.iter().map(|g| samples.iter().map(|s| (s.t, g(s))).collect()).collect();
    }
    let per = n.div_ceil(max / 2);
    let mut out: Vec<Vec<(f64, f64)>> = get.iter().map(|_| Vec::with_capacity(max + 2)).collect();
    let mut lo = vec![(0.0, 0.0); get.len()];
    let mut hi = lo.clone();
    for chunk in samples.chunks(per) {
        for (c, g) in get.iter().enumerate() {
            lo[c] = (chunk[0].t, g(&chunk[0]));
            hi[c] = lo[c];
        }
        for s in chunk {
            for (c, g) in get.iter().enumerate() {
                let p = (s.t, g(s));
                if p.1 < lo[c].1 {
                    lo[c] = p;
                }
                if p.1 > hi[c].1 {
                    hi[c] = p;
                }
            }
        }
        for (c, o) in out.iter_mut().enumerate() {
            if lo[c].0 <= hi[c].0 {
                o.extend([lo[c], hi[c]]);
            } else {
                o.extend([hi[c], lo[c]]);
            }
        }
    }
    out
}

/// The reference alone over a whole flight, sampled every `dt_s` from the trajectory itself:
/// what the figures draw as the reference (a run that diverged early would cut it short).
pub fn reference_log(trajectory: &dyn rotorlab::trajectory::Trajectory, duration_s: f64, dt_s: f64) -> FlightLog {
    let n = (duration_s / dt_s).round() as usize;
    let mut log = FlightLog::with_capacity("reference", "reference", &[], dt_s, n + 1);
    for k in 0..=n {
        let t = k as f64 * dt_s;
        log.push(rotorlab::sim::Sample {
            t,
            state: Default::default(),
            reference: (&trajectory.reference(t)).into(),
            command: Default::default(),
            delivered: None,
            rotor_speeds_radps: None,
            diagnostics: [0.0; rotorlab::control::MAX_DIAGNOSTICS],
            sensed: None,
            battery: None,
        });
    }
    log
}

/// "diverged at 0.73 s" for a run whose log ends before the reference's.
fn ending(log: &FlightLog, reference: &FlightLog) -> Option<String> {
    let (end, last) = (reference.samples.last()?.t, log.samples.last()?.t);
    (last + 0.5 * reference.control_period_s.max(log.control_period_s) < end).then(|| format!("diverged {last:.2} s"))
}

/// The static 3-D view: azimuth and elevation of the viewer, rad.
const VIEW_AZIMUTH: f64 = -0.8;
const VIEW_ELEVATION: f64 = 0.45;

/// Axonometric projection of (x, y, z) about `c`, seen from the fixed azimuth and elevation.
pub fn project(p: [f64; 3], c: [f64; 3]) -> (f64, f64) {
    let (sa, ca) = VIEW_AZIMUTH.sin_cos();
    let (se, ce) = VIEW_ELEVATION.sin_cos();
    let (x, y, z) = (p[0] - c[0], p[1] - c[1], p[2] - c[2]);
    let (x1, y1) = (ca * x - sa * y, sa * x + ca * y);
    (x1, ce * z - se * y1)
}

fn path(log: &FlightLog, f: impl Fn(&rotorlab::sim::Sample) -> (f64, f64), points: usize) -> Vec<(f64, f64)> {
    let step = log.samples.len().div_ceil(points.max(16)).max(1);
    log.samples.iter().step_by(step).map(f).collect()
}

/// The bounding box (centre, half side per axis) of the reference, the runs' positions and the
/// waypoints.
fn bounds(runs: &[(&str, &FlightLog)], reference: &FlightLog, waypoints: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut add = |p: [f64; 3]| {
        for k in 0..3 {
            if p[k].is_finite() && p[k].abs() < 1e3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    };
    reference.samples.iter().for_each(|s| add(s.reference.pos[0]));
    runs.iter().for_each(|(_, l)| l.samples.iter().for_each(|s| add(s.state.position_m)));
    waypoints.iter().for_each(|w| add(*w));
    if !lo[0].is_finite() {
        return ([0.0; 3], [1.0; 3]);
    }
    let c = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
    let largest = (0..3).map(|k| 0.5 * (hi[k] - lo[k])).fold(1e-3, f64::max);
    // An axis of no extent (a flat path) gets a tenth of the largest, so it is not a point.
    let h = std::array::from_fn(|k| (0.5 * (hi[k] - lo[k])).max(0.1 * largest) * 1.05);
    (c, h)
}

/// The 3-D path (an axonometric view of its bounding box, each axis scaled to fill it: a 1 m
/// helix climbing 20 m stays a helix; the box's extents are printed) with the top view at equal
/// scale (where shapes inform) and the side view on per-axis scales (its ticks carry them). The
/// waypoints of a waypoint mission are drawn in every view.
pub fn path_figure(
    title: &str,
    runs: &[(&str, &FlightLog)],
    reference: &FlightLog,
    waypoints: &[[f64; 3]],
    points: usize,
) -> Figure {
    let (c, h) = bounds(runs, reference, waypoints);
    // Each axis to [-1, 1] of a unit cube, then projected.
    let unit = |p: [f64; 3]| project([(p[0] - c[0]) / h[0], (p[1] - c[1]) / h[1], (p[2] - c[2]) / h[2]], [0.0; 3]);
    let mut view = Vec::new();
    // The cube's 12 edges, and its x, y, z edges from the near bottom corner in colour.
    let corner = |i: usize| {
        [if i & 1 > 0 { 1.0 } else { -1.0 }, if i & 2 > 0 { 1.0 } else { -1.0 }, if i & 4 > 0 { 1.0 } else { -1.0 }]
    };
    for (a, b) in [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)] {
        let color = match (a, b) {
            (0, 1) => RGBColor(200, 60, 60),
            (0, 2) => RGBColor(60, 150, 60),
            (0, 4) => RGBColor(60, 60, 200),
            _ => RGBColor(200, 200, 200),
        };
        view.push(Series::new("", color, vec![project(corner(a), [0.0; 3]), project(corner(b), [0.0; 3])]));
    }
    let mut top = Vec::new();
    let mut side = Vec::new();
    {
        let log = &reference;
        view.push(Series::new("reference", REFERENCE, path(log, |s| unit(s.reference.pos[0]), points)).dashed());
        top.push(
            Series::new("reference", REFERENCE, path(log, |s| (s.reference.pos[0][0], s.reference.pos[0][1]), points))
                .dashed(),
        );
        side.push(
            Series::new("reference", REFERENCE, path(log, |s| (s.reference.pos[0][0], s.reference.pos[0][2]), points))
                .dashed(),
        );
    }
    for (k, (name, log)) in runs.iter().enumerate() {
        let col = PALETTE[k % PALETTE.len()];
        let end = ending(log, reference);
        view.push(
            Series::new(*name, col, path(log, |s| unit(s.state.position_m), points)).ending(end.clone()).start_end(),
        );
        top.push(
            Series::new(*name, col, path(log, |s| (s.state.position_m[0], s.state.position_m[1]), points))
                .ending(end.clone())
                .start_end(),
        );
        side.push(
            Series::new(*name, col, path(log, |s| (s.state.position_m[0], s.state.position_m[2]), points))
                .ending(end)
                .start_end(),
        );
    }
    if !waypoints.is_empty() {
        let w = |f: &dyn Fn(&[f64; 3]) -> (f64, f64)| {
            Series::new("waypoints", REFERENCE, waypoints.iter().map(f).collect()).scatter()
        };
        view.push(w(&|p| unit(*p)));
        top.push(w(&|p| (p[0], p[1])));
        side.push(w(&|p| (p[0], p[2])));
    }
    let box_label = format!(
        "box x {:.1}..{:.1}, y {:.1}..{:.1}, z {:.1}..{:.1} m",
        c[0] - h[0],
        c[0] + h[0],
        c[1] - h[1],
        c[1] + h[1],
        c[2] - h[2],
        c[2] + h[2]
    );
    let same = h.iter().all(|v| (v / h[0] - 1.0).abs() < 0.05);
    let view_title =
        if same { "3-D path (x red, y green, z blue)" } else { "3-D path, axes scaled apart (x red, y green, z blue)" };
    Figure::new(
        title,
        3,
        vec![
            Panel::lines(view_title, box_label, "", view).equal(),
            Panel::lines("top view (equal scale)", "x (m)", "y (m)", top).equal(),
            Panel::lines("side view", "x (m)", "z (m)", side),
        ],
    )
}

/// The waypoints of a waypoint mission (none for other trajectories).
pub fn waypoints(sc: &rotorlab::Scenario) -> Vec<[f64; 3]> {
    match &sc.trajectory {
        rotorlab::trajectory::TrajectoryConfig::Waypoints(w) => w.points_m.clone(),
        _ => Vec::new(),
    }
}

/// The x window of a zoomed panel where a run diverges within the first tenth of the flight:
/// up to 1.5 times the latest such divergence (at least half a second).
fn early_window(runs: &[(&str, &FlightLog)], reference: &FlightLog) -> Option<(f64, f64)> {
    let end = reference.samples.last()?.t;
    let early = runs
        .iter()
        .filter(|(_, l)| ending(l, reference).is_some())
        .filter_map(|(_, l)| l.samples.last().map(|s| s.t))
        .filter(|t| *t < 0.1 * end)
        .fold(f64::NAN, f64::max);
    early.is_finite().then(|| (0.0, (1.5 * early).max(0.5).min(end)))
}

/// Generic overlay of one quantity per panel: `quantities` = (panel title, unit label, getter,
/// reference getter).
type Getter = fn(&rotorlab::sim::Sample) -> f64;

pub fn overlay(
    title: &str,
    cols: usize,
    runs: &[(&str, &FlightLog)],
    reference: &FlightLog,
    quantities: &[(&str, &str, Getter, Option<Getter>)],
    points: usize,
) -> Figure {
    // Each log is read once for all its quantities.
    let refs: Vec<&dyn Fn(&Sample) -> f64> = quantities.iter().filter_map(|q| q.3.as_ref()).map(|g| g as _).collect();
    let mut reference_series = ts(reference, &refs, points).into_iter();
    let gets: Vec<&dyn Fn(&Sample) -> f64> = quantities.iter().map(|q| &q.2 as _).collect();
    let mut run_series: Vec<_> = runs.iter().map(|(_, log)| ts(log, &gets, points).into_iter()).collect();
    let panels = quantities
        .iter()
        .map(|(name, unit, _, reference_of)| {
            let mut series = Vec::new();
            if reference_of.is_some() {
                let r = reference_series.next().unwrap_or_default();
                series.push(Series::new("reference", REFERENCE, r).dashed());
            }
            for (k, ((label, log), points)) in runs.iter().zip(&mut run_series).enumerate() {
                series.push(
                    Series::new(*label, PALETTE[k % PALETTE.len()], points.next().unwrap_or_default())
                        .ending(ending(log, reference)),
                );
            }
            let mut p = Panel::lines(*name, "t (s)", *unit, series);
            p.zoom = early_window(runs, reference);
            p
        })
        .collect();
    Figure::new(title, cols, panels)
}

pub fn positions(title: &str, runs: &[(&str, &FlightLog)], reference: &FlightLog, points: usize) -> Figure {
    overlay(
        title,
        3,
        runs,
        reference,
        &[
            ("x", "x (m)", |s| s.state.position_m[0], Some(|s| s.reference.pos[0][0])),
            ("y", "y (m)", |s| s.state.position_m[1], Some(|s| s.reference.pos[0][1])),
            ("z", "z (m)", |s| s.state.position_m[2], Some(|s| s.reference.pos[0][2])),
            ("x velocity", "x' (m/s)", |s| s.state.velocity_mps[0], Some(|s| s.reference.pos[1][0])),
            ("y velocity", "y' (m/s)", |s| s.state.velocity_mps[1], Some(|s| s.reference.pos[1][1])),
            ("z velocity", "z' (m/s)", |s| s.state.velocity_mps[2], Some(|s| s.reference.pos[1][2])),
        ],
        points,
    )
}

pub fn attitude(title: &str, runs: &[(&str, &FlightLog)], reference: &FlightLog, points: usize) -> Figure {
    overlay(
        title,
        3,
        runs,
        reference,
        &[
            ("roll phi", "phi (deg)", |s| s.state.euler_rad[0].to_degrees(), None),
            ("pitch theta", "theta (deg)", |s| s.state.euler_rad[1].to_degrees(), None),
            (
                "yaw psi",
                "psi (deg)",
                |s| s.state.euler_rad[2].to_degrees(),
                Some(|s| rotorlab::state::wrap_pi(s.reference.yaw[0]).to_degrees()),
            ),
        ],
        points,
    )
}

/// Overlaid runs beyond which the errors are drawn as |e| on a log axis (and compared one by one
/// against the first run in `errors_each`).
pub const MANY_RUNS: usize = 3;

pub fn errors(title: &str, runs: &[(&str, &FlightLog)], reference: &FlightLog, points: usize) -> Figure {
    if runs.len() > MANY_RUNS {
        let mut f = overlay(
            title,
            2,
            runs,
            reference,
            &[
                ("x error", "|x - x_d| (m)", |s| s.state.position_m[0] - s.reference.pos[0][0], None),
                ("y error", "|y - y_d| (m)", |s| s.state.position_m[1] - s.reference.pos[0][1], None),
                ("z error", "|z - z_d| (m)", |s| s.state.position_m[2] - s.reference.pos[0][2], None),
                (
                    "yaw error",
                    "|psi - psi_d| (deg)",
                    |s| rotorlab::state::wrap_pi(s.state.euler_rad[2] - s.reference.yaw[0]).to_degrees(),
                    None,
                ),
            ],
            points,
        );
        for p in &mut f.panels {
            p.log_y = true;
            p.title = format!("{}, log |e|", p.title);
        }
        return f;
    }
    overlay(
        title,
        2,
        runs,
        reference,
        &[
            ("x error", "x - x_d (m)", |s| s.state.position_m[0] - s.reference.pos[0][0], None),
            ("y error", "y - y_d (m)", |s| s.state.position_m[1] - s.reference.pos[0][1], None),
            ("z error", "z - z_d (m)", |s| s.state.position_m[2] - s.reference.pos[0][2], None),
            (
                "yaw error",
                "psi - psi_d (deg)",
                |s| rotorlab::state::wrap_pi(s.state.euler_rad[2] - s.reference.yaw[0]).to_degrees(),
                None,
            ),
        ],
        points,
    )
}

pub fn inputs(title: &str, runs: &[(&str, &FlightLog)], reference: &FlightLog, points: usize) -> Figure {
    overlay(
        title,
        2,
        runs,
        reference,
        &[
            ("thrust u_s", "u_s (N)", |s| s.command.thrust_n, None),
            ("roll input tau_phi", "tau_phi (N)", |s| s.command.tau_phi_n, None),
            ("pitch input tau_theta", "tau_theta (N)", |s| s.command.tau_theta_n, None),
            ("yaw input tau_psi", "tau_psi (N m)", |s| s.command.tau_psi_nm, None),
        ],
        points,
    )
}

/// The difference of each run's tracking error to the first run's, per axis: (e_k - e_0)(t) =
/// (p_k - p_0)(t) on the samples both flights have (logs thinned alike). What an overlay of
/// nearly equal runs cannot show: FBSC against BSC-sat when they differ by millimetres.
pub fn differences(title: &str, runs: &[(&str, &FlightLog)], points: usize) -> Figure {
    let axes = [("x", 0usize), ("y", 1), ("z", 2)];
    let Some((base_name, base)) = runs.first() else { return Figure::new(title, 3, Vec::new()) };
    let panels = axes
        .iter()
        .map(|(name, i)| {
            let series = runs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, (label, log))| {
                    let pts: Vec<(f64, f64)> = log
                        .samples
                        .iter()
                        .zip(&base.samples)
                        .take_while(|(a, b)| (a.t - b.t).abs() < 1e-9)
                        .map(|(a, b)| (a.t, a.state.position_m[*i] - b.state.position_m[*i]))
                        .collect();
                    Series::new(
                        format!("{label} - {base_name}"),
                        PALETTE[k % PALETTE.len()],
                        envelope(&pts, points.max(16)),
                    )
                })
                .collect();
            Panel::lines(
                format!("{name} error minus {base_name}'s"),
                "t (s)",
                format!("e_{name} - e_{name},{base_name} (m)"),
                series,
            )
        })
        .collect();
    Figure::new(title, 3, panels)
}

/// Small multiples of many runs: one panel per run after the first, its position error |p - p_d|
/// on a log axis against the first run's (the common baseline, dashed).
pub fn errors_each(title: &str, runs: &[(&str, &FlightLog)], reference: &FlightLog, points: usize) -> Figure {
    let norm: &dyn Fn(&Sample) -> f64 =
        &|s| (0..3).map(|i| (s.state.position_m[i] - s.reference.pos[0][i]).powi(2)).sum::<f64>().sqrt();
    let Some((base_name, base)) = runs.first() else { return Figure::new(title, 3, Vec::new()) };
    let base_pts = ts(base, &[norm], points).pop().unwrap_or_default();
    let window = early_window(runs, reference);
    let panels = runs
        .iter()
        .enumerate()
        .skip(1)
        .map(|(k, (label, log))| {
            let pts = ts(log, &[norm], points).pop().unwrap_or_default();
            let series = vec![
                Series::new(*base_name, REFERENCE, base_pts.clone()).dashed().ending(ending(base, reference)),
                Series::new(*label, PALETTE[k % PALETTE.len()], pts).ending(ending(log, reference)),
            ];
            let mut p = Panel::lines(format!("{label} against {base_name}"), "t (s)", "|p - p_d| (m)", series).log();
            p.zoom = window;
            p
        })
        .collect();
    Figure::new(title, 3, panels)
}

/// The four inputs of a flight as a min/max envelope over `bins` equal bins of the whole flight,
/// taken from the full-rate log while the flight is in memory: a log thinned to every n-th sample
/// aliases a chattering input (BSC's sgn flips every sample: every 10th sample has one sign).
#[derive(Debug, Clone, PartialEq)]
pub struct InputEnvelope {
    /// Per channel (u_s, tau_phi, tau_theta, tau_psi): (t, value) points, two per bin.
    pub channels: [Vec<(f64, f64)>; 4],
    /// Where the flight ended (a diverged flight ends early), s.
    pub end_s: f64,
}

impl InputEnvelope {
    pub fn from_log(log: &FlightLog, bins: usize) -> Self {
        let get: [&dyn Fn(&Sample) -> f64; 4] =
            [&|s| s.command.thrust_n, &|s| s.command.tau_phi_n, &|s| s.command.tau_theta_n, &|s| s.command.tau_psi_nm];
        let mut env = envelopes(&log.samples, &get, 2 * bins).into_iter();
        let channels = std::array::from_fn(|_| env.next().unwrap_or_default());
        Self { channels, end_s: log.samples.last().map_or(0.0, |s| s.t) }
    }
}

/// The inputs figure from envelopes (`InputEnvelope`); `reference` only for where flights end.
pub fn inputs_enveloped(title: &str, runs: &[(&str, &InputEnvelope)], reference: &FlightLog) -> Figure {
    let names = [
        ("thrust u_s", "u_s (N)"),
        ("roll input tau_phi", "tau_phi (N)"),
        ("pitch input tau_theta", "tau_theta (N)"),
        ("yaw input tau_psi", "tau_psi (N m)"),
    ];
    let end = reference.samples.last().map_or(0.0, |s| s.t);
    let panels = names
        .iter()
        .enumerate()
        .map(|(i, (name, unit))| {
            let series = runs
                .iter()
                .enumerate()
                .map(|(k, (label, e))| {
                    let note = (e.end_s + 0.5 * reference.control_period_s < end)
                        .then(|| format!("diverged {:.2} s", e.end_s));
                    Series::new(*label, PALETTE[k % PALETTE.len()], e.channels[i].clone()).ending(note)
                })
                .collect();
            let mut p = Panel::lines(format!("{name} (min/max envelope)"), "t (s)", *unit, series);
            let early = runs
                .iter()
                .map(|(_, e)| e.end_s)
                .filter(|t| *t + 0.5 * reference.control_period_s < end && *t < 0.1 * end)
                .fold(f64::NAN, f64::max);
            p.zoom = early.is_finite().then(|| (0.0, (1.5 * early).max(0.5).min(end)));
            p
        })
        .collect();
    Figure::new(title, 2, panels)
}

pub fn rotors(title: &str, log: &FlightLog, points: usize) -> Option<Figure> {
    if !log.has_rotors() {
        return None;
    }
    let w: [&dyn Fn(&Sample) -> f64; 4] = [
        &|s| s.rotor_speeds_radps.map_or(f64::NAN, |w| w[0]),
        &|s| s.rotor_speeds_radps.map_or(f64::NAN, |w| w[1]),
        &|s| s.rotor_speeds_radps.map_or(f64::NAN, |w| w[2]),
        &|s| s.rotor_speeds_radps.map_or(f64::NAN, |w| w[3]),
    ];
    let series = ts(log, &w, points)
        .into_iter()
        .enumerate()
        .map(|(i, p)| Series::new(format!("rotor {}", i + 1), PALETTE[i], p))
        .collect();
    // Four traces over a whole flight: a wide panel.
    let mut f = Figure::new(title, 1, vec![Panel::lines("rotor speeds", "t (s)", "w (rad/s)", series)]);
    f.width = 1000;
    f.height = 480;
    Some(f)
}

/// The battery of a flight whose plant has one: terminal voltage, current, state of charge, and
/// the top rotor speed the pack still gives against the fastest rotor's speed.
pub fn battery(title: &str, log: &FlightLog, points: usize) -> Option<Figure> {
    if !log.has_battery() {
        return None;
    }
    let get = |f: fn(&rotorlab::plant::BatteryReading) -> f64| move |s: &Sample| s.battery.as_ref().map_or(f64::NAN, f);
    let (v, i, soc, top) =
        (get(|b| b.voltage_v), get(|b| b.current_a), get(|b| 100.0 * b.soc), get(|b| b.max_rotor_speed_radps));
    let fastest = |s: &Sample| s.rotor_speeds_radps.map_or(f64::NAN, |w| w.iter().copied().fold(f64::MIN, f64::max));
    let one = |name: &str, unit: &str, f: &dyn Fn(&Sample) -> f64, k: usize| {
        let series = ts(log, &[f], points).into_iter().map(|p| Series::new(name, PALETTE[k], p)).collect();
        Panel::lines(name, "t (s)", unit, series)
    };
    let speeds = ts(log, &[&top, &fastest], points);
    let speed_series = speeds
        .into_iter()
        .zip(["top speed the pack gives", "fastest rotor"])
        .enumerate()
        .map(|(k, (p, name))| Series::new(name, PALETTE[3 + k], p))
        .collect();
    Some(Figure::new(
        title,
        2,
        vec![
            one("terminal voltage", "V (V)", &v, 0),
            one("current", "I (A)", &i, 1),
            one("state of charge", "charge (%)", &soc, 2),
            Panel::lines("rotor speed headroom", "t (s)", "w (rad/s)", speed_series),
        ],
    ))
}

/// What the controller saw against the truth, on a flight on its sensors: position and
/// velocity error of the seen state (norms) and the angle between seen and true attitude.
pub fn estimation(title: &str, log: &FlightLog, points: usize) -> Option<Figure> {
    if !log.has_sensed() {
        return None;
    }
    let norm = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let p = move |s: &Sample| s.sensed.map_or(f64::NAN, |x| 1000.0 * norm(x.seen.position_m, s.state.position_m));
    let v = move |s: &Sample| s.sensed.map_or(f64::NAN, |x| 1000.0 * norm(x.seen.velocity_mps, s.state.velocity_mps));
    let a = |s: &Sample| s.sensed.map_or(f64::NAN, |x| s.state.attitude().angle_to(&x.seen.attitude()).to_degrees());
    let one = |name: &str, unit: &str, f: &dyn Fn(&Sample) -> f64, k: usize| {
        let series = ts(log, &[f], points).into_iter().map(|q| Series::new(name, PALETTE[k], q)).collect();
        Panel::lines(name, "t (s)", unit, series)
    };
    Some(Figure::new(
        title,
        3,
        vec![
            one("position error of what the controller saw", "|p_seen - p| (mm)", &p, 0),
            one("velocity error", "|v_seen - v| (mm/s)", &v, 1),
            one("attitude error", "angle (deg)", &a, 2),
        ],
    ))
}

/// The stems of one flight's figures (rotors only on the rigid body, battery only with one,
/// estimation only on a flight on its sensors).
pub const STEMS: [&str; 8] = ["path", "positions", "attitude", "errors", "inputs", "rotors", "battery", "estimation"];

/// Every figure of one flight: (file stem, figure); `reference` from the trajectory.
pub fn all(name: &str, log: &FlightLog, reference: &FlightLog, waypoints: &[[f64; 3]]) -> Vec<(String, Figure)> {
    let runs = [(name, log)];
    let p = MAX_POINTS;
    let mut v = vec![
        ("path".to_string(), path_figure(&format!("{name}: path"), &runs, reference, waypoints, p)),
        ("positions".to_string(), positions(&format!("{name}: position and velocity"), &runs, reference, p)),
        ("attitude".to_string(), attitude(&format!("{name}: attitude"), &runs, reference, p)),
        ("errors".to_string(), errors(&format!("{name}: tracking errors"), &runs, reference, p)),
        ("inputs".to_string(), inputs(&format!("{name}: control inputs (as commanded, sampled)"), &runs, reference, p)),
    ];
    if let Some(r) = rotors(&format!("{name}: rotor speeds"), log, p) {
        v.push(("rotors".to_string(), r));
    }
    if let Some(b) = battery(&format!("{name}: battery"), log, p) {
        v.push(("battery".to_string(), b));
    }
    if let Some(e) = estimation(&format!("{name}: estimation error"), log, p) {
        v.push(("estimation".to_string(), e));
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::plot::Body;

    /// One pass for many quantities gives each quantity's `envelope`, point for point: below and
    /// above the point budget, with NaNs, ties and an uneven last chunk.
    #[test]
    fn envelopes_of_many_quantities_are_each_ones_envelope() {
        let mut log = FlightLog::with_capacity("paper", "bsc", &[], 0.001, 10_001);
        for k in 0..=10_000usize {
            let mut s = reference_log(&Still, 0.0, 1.0).samples[0];
            s.t = k as f64 * 0.001;
            s.command.thrust_n = ((k * 7919) % 1000) as f64 - 500.0;
            s.command.tau_phi_n = if k % 97 == 0 { f64::NAN } else { (k as f64 * 0.37).sin() };
            s.command.tau_theta_n = (k / 500) as f64; // ties within a chunk
            log.push(s);
        }
        let get: [&dyn Fn(&Sample) -> f64; 3] =
            [&|s| s.command.thrust_n, &|s| s.command.tau_phi_n, &|s| s.command.tau_theta_n];
        for max in [2, 16, 333, 2400, 10_001, 20_000] {
            let many = envelopes(&log.samples, &get, max);
            for (c, g) in get.iter().enumerate() {
                let one = envelope(&log.samples.iter().map(|s| (s.t, g(s))).collect::<Vec<_>>(), max);
                assert_eq!(many[c].len(), one.len(), "max {max}, quantity {c}");
                for (a, b) in many[c].iter().zip(&one) {
                    assert!(a.0 == b.0 && a.1.to_bits() == b.1.to_bits(), "max {max}, quantity {c}: {a:?} vs {b:?}");
                }
            }
        }
    }

    /// An input that flips sign every sample (sgn chattering): the log thinned to every 10th
    /// sample sees one sign only; the envelope taken from the full log keeps both.
    #[test]
    fn the_input_envelope_does_not_alias_sample_to_sample_chattering() {
        let mut log = FlightLog::with_capacity("paper", "bsc", &[], 0.001, 10_001);
        for k in 0..=10_000 {
            let mut s = reference_log(&Still, 0.0, 1.0).samples[0];
            s.t = k as f64 * 0.001;
            s.command.thrust_n = if k % 2 == 0 { 9.0 } else { 6.0 };
            log.push(s);
        }
        let thin = log.decimated(10);
        assert!(thin.samples.iter().all(|s| s.command.thrust_n == 9.0), "the thinned log aliases to one sign");
        let env = InputEnvelope::from_log(&log, 200);
        let vals: Vec<f64> = env.channels[0].iter().map(|p| p.1).collect();
        assert!(vals.contains(&9.0) && vals.contains(&6.0));
        assert!(env.channels[0].len() <= 402);
    }

    /// A reference at rest at the origin.
    struct Still;
    impl rotorlab::trajectory::Trajectory for Still {
        fn reference(&self, _t: f64) -> rotorlab::trajectory::Reference {
            rotorlab::trajectory::Reference::default()
        }
    }

    /// BSC on the rigid body at 10 ms diverges in about a second: the comparison still draws the
    /// reference over the whole flight, and marks where the run ended.
    #[test]
    fn the_reference_is_drawn_in_full_and_a_diverged_run_is_marked() {
        let mut sc = rotorlab::Scenario::paper_default();
        sc.plant.model = rotorlab::scenario::PlantKind::RigidBody;
        sc.control_period_s = 0.01;
        sc.duration_s = 20.0;
        let r = rotorlab::fly_scenario(&sc).unwrap();
        let end = r.flight.outcome.diverged_at_s().expect("BSC at 10 ms on the rigid body diverges");
        let tr = sc.build_trajectory().unwrap();
        let reference = reference_log(&tr, sc.duration_s, 0.01);
        let fig = positions("", &[("bsc", &r.flight.log)], &reference, 400);
        let Body::Lines(series) = &fig.panels[0].body else { panic!("lines") };
        let (rf, run) = (&series[0], &series[1]);
        assert_eq!(rf.label, "reference");
        assert!((rf.points.last().unwrap().0 - 20.0).abs() < 1e-9, "reference ends at {:?}", rf.points.last());
        assert!(run.points.last().unwrap().0 <= end + 1e-9);
        assert_eq!(run.end_note.as_deref(), Some(format!("diverged {:.2} s", end).as_str()));
        // A flight that flew to the end carries no mark.
        let mut ok = sc.clone();
        ok.plant.model = rotorlab::scenario::PlantKind::Paper;
        let r = rotorlab::fly_scenario(&ok).unwrap();
        let fig = positions("", &[("bsc", &r.flight.log)], &reference, 400);
        let Body::Lines(series) = &fig.panels[0].body else { panic!("lines") };
        assert_eq!(series[1].end_note, None);
    }
}
