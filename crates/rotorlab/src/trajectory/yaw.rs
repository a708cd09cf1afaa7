//! Yaw references: a constant heading, a constant yaw rate, or the heading along the horizontal
//! velocity. Scenario table `[yaw]`; absent, the path's own yaw (0, or a hover's `yaw_rad`, or a
//! CSV file's yaw column).

// Index loops read as the formulas they implement (banded solves, knot recurrences).
#![allow(clippy::needless_range_loop)]

use super::{BuiltTrajectory, Reference};
use crate::error::{finite, positive, FieldError};
use serde::{Deserialize, Serialize};

/// `[yaw] kind = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum YawConfig {
    /// psi_d = yaw_rad.
    Constant {
        /// Heading psi_d, rad.
        yaw_rad: f64,
    },
    /// psi_d = start_rad + rate_radps t.
    Rate {
        /// psi_d at t = 0, rad.
        #[serde(default)]
        start_rad: f64,
        /// Yaw rate, rad/s.
        rate_radps: f64,
    },
    /// psi_d = atan2(y', x') + offset_rad: the nose along the horizontal velocity. Below twice
    /// `min_speed_mps` of horizontal speed the heading blends (a C2 smootherstep in the squared
    /// speed) toward the one held where that slow stretch is entered (or, at a start, left),
    /// and below `min_speed_mps` it is held: at rest the velocity has no direction.
    AlongVelocity {
        /// Speed below which the heading is held, m/s (default 0.1).
        #[serde(default = "min_speed")]
        min_speed_mps: f64,
        /// Added to the velocity's direction, rad.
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
                // Slow zones (speed below 2 v_min) [a, b] and the heading held in each.
                let slow = 2.0 * min_speed_mps;
                let n = (duration_s / SCAN_S).ceil().max(1.0) as usize;
                let speed = |t: f64| {
                    let v = path.path_reference(t, None).pos[1];
                    v[0].hypot(v[1])
                };
                let heading = |t: f64| {
                    let v = path.path_reference(t, None).pos[1];
                    v[1].atan2(v[0]) + offset_rad
                };
                let mut zones = Vec::new();
                let mut k = 0;
                while k <= n {
                    if speed(k as f64 * SCAN_S) >= slow {
                        k += 1;
                        continue;
                    }
                    let a = k;
                    while k <= n && speed(k as f64 * SCAN_S) < slow {
                        k += 1;
                    }
                    let (ta, tb) = (a as f64 * SCAN_S, k as f64 * SCAN_S);
                    let held = match (a == 0, k > n) {
                        (true, true) => offset_rad,
                        (true, false) => heading(tb),
                        (false, _) => heading(ta - SCAN_S),
                    };
                    let start = if a == 0 { f64::NEG_INFINITY } else { ta - SCAN_S };
                    let end = if k > n { f64::INFINITY } else { tb };
                    zones.push((start, end, held));
                }
                Heading::AlongVelocity { offset_rad, min_speed_mps, zones }
            }
        }
    }
}

/// A built yaw reference.
#[derive(Debug, Clone, PartialEq)]
pub enum Heading {
    /// psi_d = start_rad + rate_radps t (also a constant heading, at rate 0).
    Rate {
        /// psi_d at t = 0, rad.
        start_rad: f64,
        /// Yaw rate, rad/s.
        rate_radps: f64,
    },
    /// Zones are (start, end, held heading) where the horizontal speed is below 2 v_min.
    AlongVelocity {
        /// Added to the velocity's direction, rad.
        offset_rad: f64,
        /// Speed below which the heading is held, m/s.
        min_speed_mps: f64,
        /// Slow zones as (start s, end s, held heading rad).
        zones: Vec<(f64, f64, f64)>,
    },
}

/// Truncated Taylor series to order 3 (coefficients f^(k) / k!).
type Series = [f64; 4];

fn mul(a: &Series, b: &Series) -> Series {
    std::array::from_fn(|n| (0..=n).map(|i| a[i] * b[n - i]).sum())
}

impl Heading {
    /// psi_d and its derivatives at t on the path reference `r`. Along the velocity the 4th
    /// derivative would need the path's 5th: it is 0 (no controller uses more than the 2nd).
    pub fn yaw(&self, t: f64, r: &Reference) -> [f64; 5] {
        match self {
            Heading::Rate { start_rad, rate_radps } => [start_rad + rate_radps * t, *rate_radps, 0.0, 0.0, 0.0],
            Heading::AlongVelocity { offset_rad, min_speed_mps, zones } => {
                let to_yaw = |c: Series| [c[0], c[1], 2.0 * c[2], 6.0 * c[3], 0.0];
                let i = zones.partition_point(|z| z.1 <= t);
                let zone = zones.get(i).filter(|z| t >= z.0);
                let Some(&(_, _, held)) = zone else { return to_yaw(along_velocity(r, *offset_rad)) };
                // The squared horizontal speed as a series, and the blend weight on it.
                let vx: Series = [r.pos[1][0], r.pos[2][0], r.pos[3][0] / 2.0, r.pos[4][0] / 6.0];
                let vy: Series = [r.pos[1][1], r.pos[2][1], r.pos[3][1] / 2.0, r.pos[4][1] / 6.0];
                let sq = {
                    let (a, b) = (mul(&vx, &vx), mul(&vy, &vy));
                    std::array::from_fn::<f64, 4, _>(|n| a[n] + b[n])
                };
                let (lo, hi) = (min_speed_mps.powi(2), 4.0 * min_speed_mps.powi(2));
                let mut x: Series = std::array::from_fn(|n| sq[n] / (hi - lo));
                x[0] = (sq[0] - lo) / (hi - lo);
                if x[0] <= 0.0 {
                    return [held, 0.0, 0.0, 0.0, 0.0];
                }
                let c = along_velocity(r, *offset_rad);
                if x[0] >= 1.0 {
                    return to_yaw(c);
                }
                // Smootherstep w = 10 x^3 - 15 x^4 + 6 x^5 (w', w'' vanish at 0 and 1).
                let x2 = mul(&x, &x);
                let x3 = mul(&x2, &x);
                let x4 = mul(&x3, &x);
                let x5 = mul(&x4, &x);
                let w: Series = std::array::from_fn(|n| 10.0 * x3[n] - 15.0 * x4[n] + 6.0 * x5[n]);
                let mut d = c;
                d[0] = crate::state::wrap_pi(c[0] - held);
                let wd = mul(&w, &d);
                let mut out = wd;
                out[0] += held;
                to_yaw(out)
            }
        }
    }
}

/// The heading atan2(y', x') + offset as a series to order 3, by truncated Taylor series: with
/// v(t + e) = sum v_k e^k, psi' = (v_x v_y' - v_y v_x') / (v_x^2 + v_y^2) to order 2, integrated.
fn along_velocity(r: &Reference, offset_rad: f64) -> Series {
    let series = |k: usize| [r.pos[1][k], r.pos[2][k], r.pos[3][k] / 2.0, r.pos[4][k] / 6.0];
    let (vx, vy) = (series(0), series(1));
    let deriv = |s: Series| [s[1], 2.0 * s[2], 3.0 * s[3], 0.0];
    let (dx, dy) = (deriv(vx), deriv(vy));
    let (a, b) = (mul(&vx, &dy), mul(&vy, &dx));
    let (c, d) = (mul(&vx, &vx), mul(&vy, &vy));
    // q = (a - b) / (c + d) as a series to order 2.
    let mut q = [0.0; 3];
    for n in 0..3 {
        q[n] = (a[n] - b[n] - (0..n).map(|i| q[i] * (c[n - i] + d[n - i])).sum::<f64>()) / (c[0] + d[0]);
    }
    [r.pos[1][1].atan2(r.pos[1][0]) + offset_rad, q[0], q[1] / 2.0, q[2] / 3.0]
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
    fn leaving_and_entering_rest_the_heading_is_continuous_to_its_second_derivative() {
        let w = crate::trajectory::min_snap::WaypointsConfig {
            points_m: vec![[0.0, 0.0, 1.0], [2.0, 1.0, 1.0], [0.0, 2.0, 1.0]],
            times_s: Some(vec![0.0, 3.0, 6.0]),
            mean_speed_mps: 1.0,
            max_speed_mps: None,
            max_accel_mps2: None,
            corridor_m: None,
        };
        let tr = TrajectoryConfig::Waypoints(w)
            .build(Some(&YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.0 }), 7.0)
            .unwrap();
        // Steps of 0.1 ms over the whole flight: no jump in psi, psi' or psi''.
        let dt = 1e-4;
        let mut prev = tr.reference(0.0).yaw;
        let mut worst = [0.0_f64; 3];
        for k in 1..=70_000 {
            let y = tr.reference(k as f64 * dt).yaw;
            for j in 0..3 {
                worst[j] = worst[j].max(crate::state::wrap_pi(y[j] - prev[j]).abs());
            }
            prev = y;
        }
        assert!(worst[0] < 1e-3 && worst[1] < 2e-3 && worst[2] < 2e-2, "largest step per 0.1 ms: {worst:?}");
        // And the derivatives are those of psi, in the blend zones too.
        let h = 1e-6;
        for k in 1..140 {
            let t = k as f64 * 0.05;
            let (a, b, r) = (tr.reference(t - h), tr.reference(t + h), tr.reference(t));
            for j in 0..2 {
                let fd = crate::state::wrap_pi(b.yaw[j] - a.yaw[j]) / (2.0 * h);
                assert!(
                    (fd - r.yaw[j + 1]).abs() < 1e-4 * r.yaw[j + 1].abs().max(1.0),
                    "t {t} d{j}: {fd} vs {}",
                    r.yaw[j + 1]
                );
            }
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
