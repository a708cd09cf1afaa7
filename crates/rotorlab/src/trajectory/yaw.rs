//! Yaw references: a constant heading, a constant yaw rate, or the heading along the horizontal
//! velocity. Scenario table `[yaw]`; absent, the path's own yaw (0, or a hover's `yaw_rad`, or a
//! CSV file's yaw column).

use super::{BuiltTrajectory, Reference};
use crate::error::{finite, positive, FieldError};
use serde::{Deserialize, Serialize};

/// `[yaw] kind = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum YawConfig {
    /// psi_d = yaw_rad.
    Constant { yaw_rad: f64 },
    /// psi_d = start_rad + rate_radps t.
    Rate {
        #[serde(default)]
        start_rad: f64,
        rate_radps: f64,
    },
    /// psi_d = atan2(y', x') + offset_rad: the nose along the horizontal velocity. Where the
    /// horizontal speed is below `min_speed_mps` (at rest at a start or a stop) the heading is
    /// held at the value where the vehicle leaves or enters that stretch.
    AlongVelocity {
        #[serde(default = "min_speed")]
        min_speed_mps: f64,
        #[serde(default)]
        offset_rad: f64,
    },
}

fn min_speed() -> f64 {
    0.1
}

/// Sampling interval of the scan for slow stretches, s.
const SCAN_S: f64 = 0.005;

impl YawConfig {
    /// Keys relative to `[yaw]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        match *self {
            YawConfig::Constant { yaw_rad } => finite("yaw_rad", yaw_rad),
            YawConfig::Rate { start_rad, rate_radps } => {
                finite("start_rad", start_rad)?;
                finite("rate_radps", rate_radps)
            }
            YawConfig::AlongVelocity { min_speed_mps, offset_rad } => {
                positive("min_speed_mps", min_speed_mps)?;
                finite("offset_rad", offset_rad)
            }
        }
    }

    /// The heading reference on the built path, for a flight of `duration_s`.
    pub fn build(&self, path: &BuiltTrajectory, duration_s: f64) -> Heading {
        match *self {
            YawConfig::Constant { yaw_rad } => Heading::Rate { start_rad: yaw_rad, rate_radps: 0.0 },
            YawConfig::Rate { start_rad, rate_radps } => Heading::Rate { start_rad, rate_radps },
            YawConfig::AlongVelocity { min_speed_mps, offset_rad } => {
                // Slow stretches [a, b] and the heading held on each.
                let n = (duration_s / SCAN_S).ceil().max(1.0) as usize;
                let speed = |t: f64| {
                    let v = path.path_reference(t).pos[1];
                    v[0].hypot(v[1])
                };
                let heading = |t: f64| {
                    let v = path.path_reference(t).pos[1];
                    v[1].atan2(v[0]) + offset_rad
                };
                let mut holds = Vec::new();
                let mut k = 0;
                while k <= n {
                    if speed(k as f64 * SCAN_S) >= min_speed_mps {
                        k += 1;
                        continue;
                    }
                    let a = k;
                    while k <= n && speed(k as f64 * SCAN_S) < min_speed_mps {
                        k += 1;
                    }
                    let (ta, tb) = (a as f64 * SCAN_S, k as f64 * SCAN_S);
                    // Hold the heading the vehicle leaves with (a start) or arrives with.
                    let held = if a == 0 {
                        if k > n {
                            offset_rad
                        } else {
                            heading(tb)
                        }
                    } else {
                        heading(ta - SCAN_S)
                    };
                    let end = if k > n { f64::INFINITY } else { tb };
                    let start = if a == 0 { f64::NEG_INFINITY } else { ta };
                    holds.push((start, end, held));
                }
                Heading::AlongVelocity { offset_rad, holds }
            }
        }
    }
}

/// A built yaw reference.
#[derive(Debug, Clone, PartialEq)]
pub enum Heading {
    Rate { start_rad: f64, rate_radps: f64 },
    AlongVelocity { offset_rad: f64, holds: Vec<(f64, f64, f64)> },
}

impl Heading {
    /// psi_d and its derivatives at t on the path reference `r`. Along the velocity the 4th
    /// derivative would need the path's 5th: it is 0 (no controller uses more than the 2nd).
    pub fn yaw(&self, t: f64, r: &Reference) -> [f64; 5] {
        match self {
            Heading::Rate { start_rad, rate_radps } => [start_rad + rate_radps * t, *rate_radps, 0.0, 0.0, 0.0],
            Heading::AlongVelocity { offset_rad, holds } => {
                let i = holds.partition_point(|h| h.1 <= t);
                if let Some(&(a, _, held)) = holds.get(i) {
                    if t >= a {
                        return [held, 0.0, 0.0, 0.0, 0.0];
                    }
                }
                along_velocity(r, *offset_rad)
            }
        }
    }
}

/// psi = atan2(y', x') with its first three derivatives, by truncated Taylor series: with
/// v(t + e) = sum v_k e^k, psi' = (v_x v_y' - v_y v_x') / (v_x^2 + v_y^2) as a series to order 2.
fn along_velocity(r: &Reference, offset_rad: f64) -> [f64; 5] {
    // Taylor coefficients f^(k) / k! of v_x, v_y to order 3 (from velocity, acceleration, jerk, snap).
    let series = |k: usize| [r.pos[1][k], r.pos[2][k], r.pos[3][k] / 2.0, r.pos[4][k] / 6.0];
    let (vx, vy) = (series(0), series(1));
    let deriv = |s: [f64; 4]| [s[1], 2.0 * s[2], 3.0 * s[3]];
    let (dx, dy) = (deriv(vx), deriv(vy));
    let mul = |a: &[f64], b: &[f64]| -> [f64; 3] { std::array::from_fn(|n| (0..=n).map(|i| a[i] * b[n - i]).sum()) };
    let (a, b) = (mul(&vx, &dy), mul(&vy, &dx));
    let num: [f64; 3] = std::array::from_fn(|n| a[n] - b[n]);
    let (c, d) = (mul(&vx, &vx), mul(&vy, &vy));
    let den: [f64; 3] = std::array::from_fn(|n| c[n] + d[n]);
    // q = num / den as series.
    let mut q = [0.0; 3];
    for n in 0..3 {
        q[n] = (num[n] - (0..n).map(|i| q[i] * den[n - i]).sum::<f64>()) / den[0];
    }
    // psi' = q0, psi'' = q1, psi''' = 2 q2.
    [r.pos[1][1].atan2(r.pos[1][0]) + offset_rad, q[0], q[1], 2.0 * q[2], 0.0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Trajectory, TrajectoryConfig};

    #[test]
    fn along_the_velocity_of_a_circle_the_heading_turns_at_its_rate() {
        let c = TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 0.5, altitude_m: 1.0 };
        let tr = c.build(Some(&YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.0 }), 20.0).unwrap();
        for &t in &[0.5, 3.0, 9.0] {
            let r = tr.reference(t);
            let want = crate::state::wrap_pi(0.5 * t + std::f64::consts::FRAC_PI_2);
            assert!((crate::state::wrap_pi(r.yaw[0] - want)).abs() < 1e-12, "{t}: {} vs {want}", r.yaw[0]);
            assert!((r.yaw[1] - 0.5).abs() < 1e-12 && r.yaw[2].abs() < 1e-12 && r.yaw[3].abs() < 1e-12);
        }
    }

    #[test]
    fn along_velocity_derivatives_match_finite_differences_on_a_figure_eight() {
        let c = TrajectoryConfig::FigureEight { amplitude_m: 1.5, angular_rate_radps: 0.4, altitude_m: 1.0 };
        let tr = c.build(Some(&YawConfig::AlongVelocity { min_speed_mps: 0.05, offset_rad: 0.2 }), 30.0).unwrap();
        let h = 1e-5;
        for &t in &[0.7, 2.9, 6.1, 11.0] {
            let (a, b, r) = (tr.reference(t - h), tr.reference(t + h), tr.reference(t));
            for k in 0..3 {
                let fd = crate::state::wrap_pi(b.yaw[k] - a.yaw[k]) / (2.0 * h);
                assert!(
                    (fd - r.yaw[k + 1]).abs() < 1e-4 * r.yaw[k + 1].abs().max(1.0),
                    "t {t} k {k}: {fd} vs {}",
                    r.yaw[k + 1]
                );
            }
        }
    }

    #[test]
    fn at_rest_the_heading_is_held_where_the_motion_starts_and_stops() {
        let w = crate::trajectory::min_snap::WaypointsConfig {
            points_m: vec![[0.0, 0.0, 1.0], [0.0, 2.0, 1.0]],
            times_s: None,
            mean_speed_mps: 1.0,
            max_speed_mps: None,
            max_accel_mps2: None,
            corridor_m: None,
        };
        let tr = TrajectoryConfig::Waypoints(w)
            .build(Some(&YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.0 }), 6.0)
            .unwrap();
        // Flying along +y: heading pi/2 from the first instant to well after the stop at 3 s.
        for &t in &[0.0, 0.01, 1.5, 2.99, 5.0] {
            let r = tr.reference(t);
            assert!((r.yaw[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{t}: {}", r.yaw[0]);
        }
    }

    #[test]
    fn a_rate_and_a_constant() {
        let h = TrajectoryConfig::default();
        let tr = h.build(Some(&YawConfig::Rate { start_rad: 0.3, rate_radps: 0.1 }), 10.0).unwrap();
        assert_eq!(tr.reference(2.0).yaw, [0.5, 0.1, 0.0, 0.0, 0.0]);
        let tr = h.build(Some(&YawConfig::Constant { yaw_rad: -1.0 }), 10.0).unwrap();
        assert_eq!(tr.reference(2.0).yaw, [-1.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(
            YawConfig::AlongVelocity { min_speed_mps: 0.0, offset_rad: 0.0 }.validate().unwrap_err().key,
            "min_speed_mps"
        );
    }
}
