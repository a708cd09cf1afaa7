//! Reference trajectories. Each gives the position and its first four time derivatives
//! (backstepping's phi2' needs the fourth), and psi_d with its derivatives: analytic curves
//! here, minimum-snap waypoints in `min_snap`, a CSV import through a smoothing spline in
//! `spline`, and the yaw references in `yaw`. `TrajectoryConfig::build` turns the scenario's
//! description into a `BuiltTrajectory` (solving, reading a file) once, before flight.

pub mod min_snap;
pub mod spline;
pub mod yaw;

pub use min_snap::MinSnap;
pub use spline::SplinePath;
pub use yaw::{Heading, YawConfig};

use crate::error::{FieldError, Within};
use crate::trig::SinCosFollow;
use serde::{Deserialize, Serialize};

/// A reference at one instant: `pos[k]` is the k-th time derivative of (x, y, z)_d, SI units;
/// `yaw[k]` the k-th derivative of psi_d.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Reference {
    /// Position (x, y, z)_d and its derivatives: m, m/s, m/s^2, m/s^3, m/s^4.
    pub pos: [[f64; 3]; 5],
    /// psi_d and its derivatives: rad, rad/s, ...
    pub yaw: [f64; 5],
}

/// Something a vehicle can be asked to follow.
pub trait Trajectory {
    /// The reference at time t, s.
    fn reference(&self, t: f64) -> Reference;

    /// `reference(t)` for a flight, which asks at t = 0, T, 2T, ...: `_follow` is the flight's
    /// own memory of what a path can reuse between such calls (the libm base of a circle's
    /// phase, `trig::SinCosFollow`). Within rounding of `reference(t)`; a path with nothing to
    /// reuse answers `reference(t)` itself.
    fn reference_following(&self, t: f64, _follow: &mut PathFollow) -> Reference {
        self.reference(t)
    }
}

/// What a flight's path keeps between its control samples (`Trajectory::reference_following`):
/// one per flight (or one per group of flights in lanes that share a reference), so that a
/// reference never depends on who else asked the path.
#[derive(Debug, Clone, Copy, Default)]
pub struct PathFollow {
    phase: SinCosFollow,
}

/// The trajectories rotorlab knows. Scenario key `[trajectory]` with `kind = "..."`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryConfig {
    /// Hold a point with a fixed heading.
    Hover {
        /// The point held, m.
        position_m: [f64; 3],
        /// Heading psi_d, rad.
        #[serde(default)]
        yaw_rad: f64,
    },
    /// x = R cos(w t), y = R sin(w t), z = z0 + v_z t (the paper's helix; defaults R 1, w 0.5, v_z 0.2).
    Helix {
        /// Radius R, m.
        #[serde(default = "one")]
        radius_m: f64,
        /// Angular rate w, rad/s.
        #[serde(default = "half")]
        angular_rate_radps: f64,
        /// Climb rate v_z, m/s.
        #[serde(default = "climb")]
        climb_rate_mps: f64,
        /// Altitude z0 at t = 0, m.
        #[serde(default)]
        start_altitude_m: f64,
    },
    /// The helix with v_z = 0 at a fixed altitude.
    Circle {
        /// Radius, m.
        #[serde(default = "one")]
        radius_m: f64,
        /// Angular rate, rad/s.
        #[serde(default = "half")]
        angular_rate_radps: f64,
        /// Altitude, m.
        #[serde(default = "one")]
        altitude_m: f64,
    },
    /// Lemniscate of Gerono: x = a sin(w t), y = (a/2) sin(2 w t), fixed altitude.
    FigureEight {
        /// Amplitude a along x, m.
        #[serde(default = "one")]
        amplitude_m: f64,
        /// Angular rate w, rad/s.
        #[serde(default = "half")]
        angular_rate_radps: f64,
        /// Altitude, m.
        #[serde(default = "one")]
        altitude_m: f64,
    },
    /// x_i = c_i + a_i sin(w_i t + p_i) on each axis: a Lissajous curve (z too, if a_z != 0).
    Lissajous {
        /// Amplitudes a_i, m.
        amplitude_m: [f64; 3],
        /// Angular rates w_i, rad/s.
        angular_rate_radps: [f64; 3],
        /// Phases p_i, rad.
        #[serde(default)]
        phase_rad: [f64; 3],
        /// Centre c_i, m (default (0, 0, 1)).
        #[serde(default = "lissajous_centre")]
        center_m: [f64; 3],
    },
    /// Waypoints joined by minimum-snap polynomials (Mellinger and Kumar, ICRA 2011): at rest at
    /// the first and last point, continuous to the 6th derivative at every interior one.
    Waypoints(min_snap::WaypointsConfig),
    /// A recorded path from a CSV file (t, x, y, z and optionally yaw), smoothed by a quintic
    /// P-spline so that four derivatives exist.
    Csv(spline::CsvConfig),
}

fn lissajous_centre() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

fn one() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}
fn climb() -> f64 {
    0.2
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        TrajectoryConfig::Helix { radius_m: 1.0, angular_rate_radps: 0.5, climb_rate_mps: 0.2, start_altitude_m: 0.0 }
    }
}

/// k-th derivative of a sin(w t + p): a w^k sin(w t + p + k pi/2).
#[inline]
fn sin_derivs(a: f64, w: f64, t: f64, p: f64) -> [f64; 5] {
    let (s, c) = (w * t + p).sin_cos();
    let (w2, w3, w4) = (w * w, w * w * w, w * w * w * w);
    [a * s, a * w * c, -a * w2 * s, -a * w3 * c, a * w4 * s]
}

/// The derivatives of (r cos(w t), r sin(w t)) from one sine and cosine, those of w t given.
#[inline]
fn circle_derivs(r: f64, w: f64, (s, c): (f64, f64)) -> ([f64; 5], [f64; 5]) {
    let (rw, rw2) = (r * w, r * w * w);
    let (rw3, rw4) = (rw2 * w, rw2 * w * w);
    ([r * c, -rw * s, -rw2 * c, rw3 * s, rw4 * c], [r * s, rw * c, -rw2 * s, -rw3 * c, rw4 * s])
}

impl TrajectoryConfig {
    /// The `kind` keyword of this trajectory.
    pub fn name(&self) -> &'static str {
        match self {
            TrajectoryConfig::Hover { .. } => "hover",
            TrajectoryConfig::Helix { .. } => "helix",
            TrajectoryConfig::Circle { .. } => "circle",
            TrajectoryConfig::FigureEight { .. } => "figure_eight",
            TrajectoryConfig::Lissajous { .. } => "lissajous",
            TrajectoryConfig::Waypoints(_) => "waypoints",
            TrajectoryConfig::Csv(_) => "csv",
        }
    }

    /// Checks the description (a CSV file is read only by `build`). Keys relative to `[trajectory]`.
    pub fn validate(&self) -> Result<(), crate::error::FieldError> {
        let fields: Vec<(&'static str, f64)> = match *self {
            TrajectoryConfig::Lissajous { amplitude_m, angular_rate_radps, phase_rad, center_m } => {
                for (k, v) in [
                    ("amplitude_m", amplitude_m),
                    ("angular_rate_radps", angular_rate_radps),
                    ("phase_rad", phase_rad),
                    ("center_m", center_m),
                ] {
                    crate::error::finite_each(k, &v)?;
                }
                return Ok(());
            }
            TrajectoryConfig::Waypoints(ref w) => return w.validate(),
            TrajectoryConfig::Csv(ref c) => return c.validate(),
            TrajectoryConfig::Hover { position_m, yaw_rad } => {
                vec![("position_m", position_m[0] + position_m[1] + position_m[2]), ("yaw_rad", yaw_rad)]
            }
            TrajectoryConfig::Helix { radius_m, angular_rate_radps, climb_rate_mps, start_altitude_m } => vec![
                ("radius_m", radius_m),
                ("angular_rate_radps", angular_rate_radps),
                ("climb_rate_mps", climb_rate_mps),
                ("start_altitude_m", start_altitude_m),
            ],
            TrajectoryConfig::Circle { radius_m, angular_rate_radps, altitude_m } => {
                vec![("radius_m", radius_m), ("angular_rate_radps", angular_rate_radps), ("altitude_m", altitude_m)]
            }
            TrajectoryConfig::FigureEight { amplitude_m, angular_rate_radps, altitude_m } => {
                vec![
                    ("amplitude_m", amplitude_m),
                    ("angular_rate_radps", angular_rate_radps),
                    ("altitude_m", altitude_m),
                ]
            }
        };
        for (f, v) in fields {
            if !v.is_finite() {
                return Err(crate::error::FieldError::new(f, format!("{v} must be a finite number")));
            }
        }
        match *self {
            TrajectoryConfig::Helix { radius_m: r, .. } | TrajectoryConfig::Circle { radius_m: r, .. } if r < 0.0 => {
                Err(crate::error::FieldError::new("radius_m", format!("{r} must be >= 0")))
            }
            _ => Ok(()),
        }
    }
}

impl TrajectoryConfig {
    /// The trajectory to fly for `duration_s`, with the yaw reference `yaw` (absent: the path's
    /// own, 0 or a hover's `yaw_rad`). Solves the waypoints' polynomials or reads and fits a CSV
    /// file here, once. Keys of errors relative to the scenario (`trajectory.` or `yaw.`).
    pub fn build(&self, yaw: Option<&YawConfig>, duration_s: f64) -> Result<BuiltTrajectory, FieldError> {
        self.validate().within("trajectory")?;
        let (path, warnings) = match self {
            TrajectoryConfig::Waypoints(w) => {
                let (m, warnings) = w.build().within("trajectory")?;
                (Path::MinSnap(m), warnings)
            }
            TrajectoryConfig::Csv(c) => {
                let (s, warnings) = c.build(duration_s).within("trajectory")?;
                (Path::Spline(s), warnings)
            }
            analytic => (Path::Analytic(analytic.clone()), Vec::new()),
        };
        let mut built = BuiltTrajectory { path, heading: None, warnings };
        if let Some(y) = yaw {
            y.validate().within("yaw")?;
            built.heading = Some(y.build(&built, duration_s));
        }
        Ok(built)
    }

    /// The reference of an analytic curve (every kind but waypoints and csv, which `build` solves).
    /// The curve at t; the circle's and the helix's phase w t from `phase` (libm's without one).
    fn analytic(&self, t: f64, phase: Option<&mut SinCosFollow>) -> Reference {
        let phase_trig = |w: f64| match phase {
            Some(f) => f.at(w * t),
            None => (w * t).sin_cos(),
        };
        let mut r = Reference::default();
        let mut set = |axis: usize, d: [f64; 5]| {
            for (row, v) in r.pos.iter_mut().zip(d) {
                row[axis] = v;
            }
        };
        match *self {
            TrajectoryConfig::Hover { position_m, yaw_rad } => {
                for (i, p) in position_m.iter().enumerate() {
                    set(i, [*p, 0.0, 0.0, 0.0, 0.0]);
                }
                r.yaw[0] = yaw_rad;
            }
            TrajectoryConfig::Helix { radius_m, angular_rate_radps: w, climb_rate_mps, start_altitude_m } => {
                let (x, y) = circle_derivs(radius_m, w, phase_trig(w));
                set(0, x);
                set(1, y);
                set(2, [start_altitude_m + climb_rate_mps * t, climb_rate_mps, 0.0, 0.0, 0.0]);
            }
            TrajectoryConfig::Circle { radius_m, angular_rate_radps: w, altitude_m } => {
                let (x, y) = circle_derivs(radius_m, w, phase_trig(w));
                set(0, x);
                set(1, y);
                set(2, [altitude_m, 0.0, 0.0, 0.0, 0.0]);
            }
            TrajectoryConfig::FigureEight { amplitude_m, angular_rate_radps: w, altitude_m } => {
                set(0, sin_derivs(amplitude_m, w, t, 0.0));
                set(1, sin_derivs(amplitude_m / 2.0, 2.0 * w, t, 0.0));
                set(2, [altitude_m, 0.0, 0.0, 0.0, 0.0]);
            }
            TrajectoryConfig::Lissajous { amplitude_m, angular_rate_radps, phase_rad, center_m } => {
                for i in 0..3 {
                    let mut d = sin_derivs(amplitude_m[i], angular_rate_radps[i], t, phase_rad[i]);
                    d[0] += center_m[i];
                    set(i, d);
                }
            }
            TrajectoryConfig::Waypoints(_) | TrajectoryConfig::Csv(_) => {}
        }
        r
    }
}

/// The path part of a built trajectory.
#[derive(Debug, Clone)]
enum Path {
    Analytic(TrajectoryConfig),
    MinSnap(MinSnap),
    Spline(SplinePath),
}

/// A trajectory ready to fly: its path (solved or fitted), its yaw reference, and what the build
/// found worth saying (a CSV that cannot give four smooth derivatives, a limit not met).
#[derive(Debug, Clone)]
pub struct BuiltTrajectory {
    path: Path,
    heading: Option<Heading>,
    /// Warnings for the user (printed by `rotorlab check` and `run`).
    pub warnings: Vec<String>,
}

impl BuiltTrajectory {
    /// The path's own reference, before the yaw reference replaces its yaw.
    fn path_reference(&self, t: f64, phase: Option<&mut SinCosFollow>) -> Reference {
        match &self.path {
            Path::Analytic(c) => c.analytic(t, phase),
            Path::MinSnap(m) => m.reference(t),
            Path::Spline(s) => s.reference(t),
        }
    }

    /// The minimum-snap solution, for a waypoint mission.
    pub fn min_snap(&self) -> Option<&MinSnap> {
        match &self.path {
            Path::MinSnap(m) => Some(m),
            _ => None,
        }
    }
}

impl Trajectory for BuiltTrajectory {
    fn reference(&self, t: f64) -> Reference {
        self.with_heading(t, self.path_reference(t, None))
    }

    fn reference_following(&self, t: f64, follow: &mut PathFollow) -> Reference {
        self.with_heading(t, self.path_reference(t, Some(&mut follow.phase)))
    }
}

impl BuiltTrajectory {
    /// The path's reference with the yaw reference in place of its own yaw.
    #[inline]
    fn with_heading(&self, t: f64, mut r: Reference) -> Reference {
        if let Some(h) = &self.heading {
            r.yaw = h.yaw(t, &r);
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flight's references (`reference_following`, asked each period) are `reference`'s within
    /// rounding on the circle and the helix, and the same bits on every other path.
    #[test]
    fn a_flights_references_are_the_references_within_rounding() {
        let trajs = [
            TrajectoryConfig::default(),
            TrajectoryConfig::Circle { radius_m: 2.0, angular_rate_radps: 0.7, altitude_m: 1.5 },
            TrajectoryConfig::FigureEight { amplitude_m: 1.5, angular_rate_radps: 0.4, altitude_m: 1.0 },
            TrajectoryConfig::Hover { position_m: [1.0, 2.0, 3.0], yaw_rad: 0.5 },
        ];
        for cfg in trajs {
            let tr = cfg.build(None, 100.0).unwrap();
            let circular = matches!(cfg, TrajectoryConfig::Helix { .. } | TrajectoryConfig::Circle { .. });
            let mut follow = PathFollow::default();
            let (mut worst, mut differ) = (0.0f64, 0);
            for k in 0..=100_000 {
                let t = k as f64 * 1e-3;
                let (got, want) = (tr.reference_following(t, &mut follow), tr.reference(t));
                if !circular {
                    assert_eq!(got, want, "{} at {t} s", cfg.name());
                    continue;
                }
                differ += usize::from(got != want);
                for d in 0..5 {
                    for i in 0..3 {
                        worst = worst.max((got.pos[d][i] - want.pos[d][i]).abs() / (1.0 + want.pos[d][i].abs()));
                    }
                }
                assert_eq!(got.yaw, want.yaw);
            }
            assert!(worst < 1e-15, "{}: largest difference {worst:e}", cfg.name());
            assert!(!circular || differ > 1000, "{}: the series were used {differ} times", cfg.name());
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-4;
        let trajs = [
            TrajectoryConfig::default(),
            TrajectoryConfig::Circle { radius_m: 2.0, angular_rate_radps: 0.7, altitude_m: 1.5 },
            TrajectoryConfig::FigureEight { amplitude_m: 1.5, angular_rate_radps: 0.4, altitude_m: 1.0 },
            TrajectoryConfig::Hover { position_m: [1.0, 2.0, 3.0], yaw_rad: 0.5 },
            TrajectoryConfig::Lissajous {
                amplitude_m: [1.0, 0.5, 0.2],
                angular_rate_radps: [0.6, 1.1, 0.3],
                phase_rad: [0.0, 0.4, 1.0],
                center_m: [0.0, 0.0, 1.0],
            },
        ];
        for cfg in trajs {
            let tr = cfg.build(None, 10.0).unwrap();
            for &t in &[0.0, 1.3, 7.7] {
                let (a, b) = (tr.reference(t - h), tr.reference(t + h));
                let r = tr.reference(t);
                for k in 0..4 {
                    for i in 0..3 {
                        let fd = (b.pos[k][i] - a.pos[k][i]) / (2.0 * h);
                        assert!(
                            (fd - r.pos[k + 1][i]).abs() < 1e-6,
                            "{} k={k} i={i}: {fd} vs {}",
                            cfg.name(),
                            r.pos[k + 1][i]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn helix_starts_on_the_x_axis() {
        let r = TrajectoryConfig::default().build(None, 1.0).unwrap().reference(0.0);
        assert_eq!(r.pos[0], [1.0, 0.0, 0.0]);
        assert!((r.pos[1][1] - 0.5).abs() < 1e-15 && (r.pos[1][2] - 0.2).abs() < 1e-15);
    }
}
