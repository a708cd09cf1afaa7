//! Waypoints joined by minimum-snap polynomials (D. Mellinger and V. Kumar, "Minimum snap
//! trajectory generation and control for quadrotors", ICRA 2011).
//!
//! Each segment is a polynomial of degree 7 per axis in the normalised time s = (t - t_i) / T_i.
//! Minimising the integral of the squared snap with the positions fixed at every waypoint and
//! velocity, acceleration and jerk zero at both ends has, by the Euler-Lagrange equation
//! (d^8 p / dt^8 = 0 on each segment), a solution that is continuous to the 6th derivative at
//! every interior waypoint. Those conditions are 8 per segment, as many as the coefficients, so
//! the optimum is one linear solve (the same matrix for x, y and z) rather than a QP.
//!
//! Time allocation: given arrival times, or segment lengths over `mean_speed_mps` (the end
//! segments 1.5x longer, since they start or stop at rest). Velocity and acceleration limits
//! stretch the offending segments and re-solve; a corridor inserts a waypoint at the middle of a
//! segment that strays from the straight line by more than its half-width (as Richter, Bry and
//! Roy 2013 insert waypoints instead of solving the corridor QP).

// Index loops read as the formulas they implement (banded solves, knot recurrences).
#![allow(clippy::needless_range_loop)]

use super::Reference;
use crate::error::{finite_each, positive, FieldError};
use nalgebra::{DMatrix, SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// The most waypoints a mission may give (the solve is dense: 8 unknowns per segment).
pub const MAX_WAYPOINTS: usize = 100;
/// The most segments after corridor insertion.
pub const MAX_SEGMENTS: usize = 160;
/// Coefficients per segment and axis (degree 7).
const NC: usize = 8;
/// Limit and corridor passes before giving up with a warning.
const MAX_PASSES: usize = 40;

/// `[trajectory] kind = "waypoints"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointsConfig {
    /// The points, m, world frame (z up); the vehicle is at rest at the first and the last.
    pub points_m: Vec<[f64; 3]>,
    /// Arrival time at each point, s: strictly increasing from 0. Absent: allocated from
    /// `mean_speed_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times_s: Option<Vec<f64>>,
    /// Mean speed of the time allocation, m/s.
    #[serde(default = "one")]
    pub mean_speed_mps: f64,
    /// Speed limit, m/s: segments where the solution exceeds it are stretched.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed_mps: Option<f64>,
    /// Acceleration limit, m/s^2, likewise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_accel_mps2: Option<f64>,
    /// Half-width of the corridor around each straight segment, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corridor_m: Option<f64>,
}

fn one() -> f64 {
    1.0
}

impl WaypointsConfig {
    /// Keys relative to `[trajectory]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        let n = self.points_m.len();
        if !(2..=MAX_WAYPOINTS).contains(&n) {
            return Err(FieldError::new(
                "points_m",
                format!("{n} points: give 2 to {MAX_WAYPOINTS} points [x, y, z] in m"),
            ));
        }
        for (i, p) in self.points_m.iter().enumerate() {
            finite_each(&format!("points_m[{i}]"), p)?;
        }
        positive("mean_speed_mps", self.mean_speed_mps)?;
        if let Some(v) = self.max_speed_mps {
            positive("max_speed_mps", v)?;
        }
        if let Some(a) = self.max_accel_mps2 {
            positive("max_accel_mps2", a)?;
        }
        if let Some(c) = self.corridor_m {
            positive("corridor_m", c)?;
        }
        match &self.times_s {
            Some(t) => {
                if t.len() != n {
                    return Err(FieldError::new(
                        "times_s",
                        format!("{} times for {n} points: give one arrival time per point", t.len()),
                    ));
                }
                finite_each("times_s", t)?;
                if t[0] != 0.0 {
                    return Err(FieldError::new("times_s[0]", format!("{}: the first point is at t = 0", t[0])));
                }
                if let Some(i) = (1..n).find(|&i| t[i] <= t[i - 1]) {
                    return Err(FieldError::new(
                        format!("times_s[{i}]"),
                        format!("{} does not follow {}: times must increase strictly", t[i], t[i - 1]),
                    ));
                }
            }
            None => {
                if let Some(i) = (1..n).find(|&i| distance(&self.points_m[i], &self.points_m[i - 1]) == 0.0) {
                    return Err(FieldError::new(
                        format!("points_m[{i}]"),
                        "repeats the point before it: remove it, or give times_s to hold there",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The segment durations of the time allocation, s.
    fn durations(&self) -> Vec<f64> {
        match &self.times_s {
            Some(t) => t.windows(2).map(|w| w[1] - w[0]).collect(),
            None => {
                let n = self.points_m.len() - 1;
                (0..n)
                    .map(|i| {
                        let ends = if i == 0 || i == n - 1 { 1.5 } else { 1.0 };
                        (distance(&self.points_m[i], &self.points_m[i + 1]) / self.mean_speed_mps).max(0.1) * ends
                    })
                    .collect()
            }
        }
    }

    /// Solves, enforcing the limits and the corridor. Returns the trajectory and warnings.
    pub fn build(&self) -> Result<(MinSnap, Vec<String>), FieldError> {
        self.validate()?;
        let mut points = self.points_m.clone();
        let mut durations = self.durations();
        let mut warnings = Vec::new();
        let mut stretched = false;
        for _ in 0..MAX_PASSES {
            let m = MinSnap::solve(&points, &durations).map_err(|e| FieldError::new("points_m", e))?;
            let mut changed = false;
            if self.max_speed_mps.is_some() || self.max_accel_mps2.is_some() {
                for i in 0..durations.len() {
                    let (v, a) = m.segment_peaks(i);
                    let mut factor: f64 = 1.0;
                    if let Some(vl) = self.max_speed_mps {
                        factor = factor.max(v / vl);
                    }
                    if let Some(al) = self.max_accel_mps2 {
                        factor = factor.max((a / al).sqrt());
                    }
                    if factor > 1.0 + 1e-6 {
                        durations[i] *= factor * 1.02;
                        changed = true;
                        stretched = true;
                    }
                }
            }
            if let Some(c) = self.corridor_m {
                // From the last segment down, so that the indices before stay valid.
                for i in (0..durations.len()).rev() {
                    if points.len() > MAX_SEGMENTS {
                        break;
                    }
                    if m.segment_deviation(i, &points[i], &points[i + 1]) > c {
                        let mid = std::array::from_fn(|k| 0.5 * (points[i][k] + points[i + 1][k]));
                        points.insert(i + 1, mid);
                        let half = durations[i] / 2.0;
                        durations[i] = half;
                        durations.insert(i + 1, half);
                        changed = true;
                    }
                }
            }
            if !changed {
                if stretched && self.times_s.is_some() {
                    warnings.push(format!(
                        "times_s stretched to respect the limits: the mission now takes {:.3} s instead of {:.3} s",
                        m.duration_s(),
                        self.times_s.as_ref().and_then(|t| t.last()).copied().unwrap_or(0.0)
                    ));
                }
                return Ok((m, warnings));
            }
        }
        let m = MinSnap::solve(&points, &durations).map_err(|e| FieldError::new("points_m", e))?;
        warnings.push(format!(
            "the speed, acceleration or corridor limits are still not met after {MAX_PASSES} passes ({} segments): loosen them or add waypoints",
            durations.len()
        ));
        Ok((m, warnings))
    }
}

fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// k! / (k - j)!: the j-th derivative's factor of s^k.
fn falling(k: usize, j: usize) -> f64 {
    ((k - j + 1)..=k).map(|v| v as f64).product()
}

/// A piecewise-polynomial trajectory: knot times and, per segment and axis, the 8 coefficients
/// in the normalised time s in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct MinSnap {
    knots_s: Vec<f64>,
    coeffs: Vec<[[f64; NC]; 3]>,
}

impl MinSnap {
    /// The minimum-snap trajectory through `points` (one more than `durations`, each > 0).
    pub fn solve(points: &[[f64; 3]], durations: &[f64]) -> Result<Self, String> {
        let n = durations.len();
        if points.len() != n + 1 || n == 0 {
            return Err(format!("{} points for {n} segments", points.len()));
        }
        let m = NC * n;
        let mut a = DMatrix::<f64>::zeros(m, m);
        let mut b = DMatrix::<f64>::zeros(m, 3);
        let mut row = 0;
        for i in 0..n {
            a[(row, NC * i)] = 1.0; // p_i(0) = P_i
            for k in 0..3 {
                b[(row, k)] = points[i][k];
            }
            row += 1;
            for c in 0..NC {
                a[(row, NC * i + c)] = 1.0; // p_i(1) = P_{i+1}
            }
            for k in 0..3 {
                b[(row, k)] = points[i + 1][k];
            }
            row += 1;
        }
        for j in 1..=3 {
            a[(row, j)] = 1.0; // at rest at the start: j! c_0j = 0
            row += 1;
            for c in j..NC {
                a[(row, NC * (n - 1) + c)] = falling(c, j); // and at the end
            }
            row += 1;
        }
        for i in 0..n.saturating_sub(1) {
            // d^j/dt^j equal across the knot, j = 1..6, scaled by T_i^j.
            let r = durations[i] / durations[i + 1];
            for j in 1..=6 {
                for c in j..NC {
                    a[(row, NC * i + c)] = falling(c, j);
                }
                a[(row, NC * (i + 1) + j)] = -r.powi(j as i32) * falling(j, j);
                row += 1;
            }
        }
        debug_assert_eq!(row, m);
        let x = a.lu().solve(&b).ok_or("the waypoint system is singular (a segment of zero duration?)")?;
        if x.iter().any(|v| !v.is_finite()) {
            return Err("the waypoint system could not be solved (durations too uneven?)".into());
        }
        let coeffs = (0..n).map(|i| std::array::from_fn(|k| std::array::from_fn(|c| x[(NC * i + c, k)]))).collect();
        Ok(Self { knots_s: knots(durations), coeffs })
    }

    /// The degree-7 Hermite segments through `points` with the given velocity, acceleration and
    /// jerk at every knot (`derivs[i][j-1]` the j-th derivative at point i): continuous to the
    /// 3rd derivative only. The minimum-snap solution is the one member of this family whose
    /// knot derivatives make it continuous to the 6th; the tests compare against its neighbours.
    pub fn hermite(points: &[[f64; 3]], durations: &[f64], derivs: &[[[f64; 3]; 3]]) -> Result<Self, String> {
        let n = durations.len();
        if points.len() != n + 1 || derivs.len() != n + 1 {
            return Err("one point and one derivative triple per knot".into());
        }
        let mut a = SMatrix::<f64, NC, NC>::zeros();
        for j in 0..4 {
            a[(j, j)] = falling(j, j);
            for c in j..NC {
                a[(4 + j, c)] = falling(c, j);
            }
        }
        let lu = a.lu();
        let mut coeffs = Vec::with_capacity(n);
        for i in 0..n {
            let t = durations[i];
            let mut seg = [[0.0; NC]; 3];
            for (k, axis) in seg.iter_mut().enumerate() {
                let mut rhs = SVector::<f64, NC>::zeros();
                rhs[0] = points[i][k];
                rhs[4] = points[i + 1][k];
                for j in 1..4 {
                    rhs[j] = derivs[i][j - 1][k] * t.powi(j as i32);
                    rhs[4 + j] = derivs[i + 1][j - 1][k] * t.powi(j as i32);
                }
                let x = lu.solve(&rhs).ok_or("singular Hermite system")?;
                axis.copy_from_slice(x.as_slice());
            }
            coeffs.push(seg);
        }
        Ok(Self { knots_s: knots(durations), coeffs })
    }

    /// Knot times, s (the first 0).
    pub fn knots_s(&self) -> &[f64] {
        &self.knots_s
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.knots_s.last().copied().unwrap_or(0.0)
    }

    /// Position and its four derivatives on segment `i` at normalised time `s`.
    fn eval_segment(&self, i: usize, s: f64) -> [[f64; 3]; 5] {
        let t = self.knots_s[i + 1] - self.knots_s[i];
        let mut out = [[0.0; 3]; 5];
        for (j, row) in out.iter_mut().enumerate() {
            let scale = t.powi(-(j as i32));
            for (k, v) in row.iter_mut().enumerate() {
                let c = &self.coeffs[i][k];
                // Horner on the j-th derivative's coefficients.
                let mut acc = 0.0;
                for p in (j..NC).rev() {
                    acc = acc * s + falling(p, j) * c[p];
                }
                *v = acc * scale;
            }
        }
        out
    }

    /// The reference at t: before 0 at the first point, after the end at rest at the last.
    pub fn reference(&self, t: f64) -> Reference {
        let n = self.coeffs.len();
        let pos = if t <= 0.0 {
            let mut p = self.eval_segment(0, 0.0);
            p[1..].iter_mut().for_each(|r| *r = [0.0; 3]);
            p
        } else if t >= self.duration_s() {
            let mut p = self.eval_segment(n - 1, 1.0);
            p[1..].iter_mut().for_each(|r| *r = [0.0; 3]);
            p
        } else {
            let i = self.knots_s.partition_point(|&k| k <= t).saturating_sub(1).min(n - 1);
            let s = (t - self.knots_s[i]) / (self.knots_s[i + 1] - self.knots_s[i]);
            self.eval_segment(i, s)
        };
        Reference { pos, yaw: [0.0; 5] }
    }

    /// Integral of |snap|^2 over the trajectory, m^2 / s^7: on segment i, T^-7 times the
    /// integral over s of the squared 4th s-derivative (degree 6: 4-point Gauss-Legendre is exact).
    pub fn snap_integral(&self) -> f64 {
        const X: [f64; 4] =
            [-0.861_136_311_594_052_6, -0.339_981_043_584_856_3, 0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
        const W: [f64; 4] =
            [0.347_854_845_137_453_9, 0.652_145_154_862_546_1, 0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
        let mut total = 0.0;
        for i in 0..self.coeffs.len() {
            let t = self.knots_s[i + 1] - self.knots_s[i];
            let mut seg = 0.0;
            for (x, w) in X.iter().zip(W) {
                let s = 0.5 * (x + 1.0);
                let snap = self.eval_segment(i, s)[4];
                seg += 0.5 * w * snap.iter().map(|v| (v * t.powi(4)).powi(2)).sum::<f64>();
            }
            total += seg * t.powi(-7);
        }
        total
    }

    /// Peak speed and acceleration on segment i (sampled at 33 points), m/s and m/s^2.
    fn segment_peaks(&self, i: usize) -> (f64, f64) {
        (0..=32).fold((0.0_f64, 0.0_f64), |(v, a), k| {
            let d = self.eval_segment(i, k as f64 / 32.0);
            let norm = |r: [f64; 3]| r.iter().map(|x| x * x).sum::<f64>().sqrt();
            (v.max(norm(d[1])), a.max(norm(d[2])))
        })
    }

    /// Largest distance of segment i from the straight line a -> b (sampled at 33 points), m.
    fn segment_deviation(&self, i: usize, a: &[f64; 3], b: &[f64; 3]) -> f64 {
        let ab: [f64; 3] = std::array::from_fn(|k| b[k] - a[k]);
        let len2: f64 = ab.iter().map(|x| x * x).sum();
        (0..=32)
            .map(|k| {
                let p = self.eval_segment(i, k as f64 / 32.0)[0];
                let ap: [f64; 3] = std::array::from_fn(|k| p[k] - a[k]);
                let u = if len2 > 0.0 {
                    (ap.iter().zip(&ab).map(|(x, y)| x * y).sum::<f64>() / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (0..3).map(|k| (ap[k] - u * ab[k]).powi(2)).sum::<f64>().sqrt()
            })
            .fold(0.0, f64::max)
    }
}

fn knots(durations: &[f64]) -> Vec<f64> {
    let mut k = Vec::with_capacity(durations.len() + 1);
    k.push(0.0);
    for d in durations {
        k.push(k.last().copied().unwrap_or(0.0) + d);
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mission() -> WaypointsConfig {
        WaypointsConfig {
            points_m: vec![[0.0, 0.0, 1.0], [2.0, 0.5, 1.5], [3.0, 2.5, 1.2], [1.0, 3.0, 2.0], [0.0, 1.0, 1.0]],
            times_s: None,
            mean_speed_mps: 1.0,
            max_speed_mps: None,
            max_accel_mps2: None,
            corridor_m: None,
        }
    }

    #[test]
    fn passes_its_waypoints_at_rest_at_both_ends() {
        let w = mission();
        let (m, warnings) = w.build().unwrap();
        assert!(warnings.is_empty());
        for (p, t) in w.points_m.iter().zip(m.knots_s()) {
            let r = m.reference(*t);
            for k in 0..3 {
                assert!((r.pos[0][k] - p[k]).abs() < 1e-9, "{t}: {:?} vs {p:?}", r.pos[0]);
            }
        }
        for t in [0.0, m.duration_s()] {
            let inside = m.reference(t.clamp(1e-12, m.duration_s() - 1e-12));
            for j in 1..=3 {
                assert!(inside.pos[j].iter().all(|v| v.abs() < 1e-6), "derivative {j} at {t}: {:?}", inside.pos[j]);
            }
        }
    }

    #[test]
    fn continuous_to_the_sixth_derivative_at_every_knot() {
        let (m, _) = mission().build().unwrap();
        for i in 1..m.knots_s().len() - 1 {
            let t = m.knots_s()[i] - m.knots_s()[i - 1];
            let u = m.knots_s()[i + 1] - m.knots_s()[i];
            let (c0, c1) = (&m.coeffs[i - 1], &m.coeffs[i]);
            for j in 0..=6 {
                for k in 0..3 {
                    let left: f64 = (j..NC).map(|p| falling(p, j) * c0[k][p]).sum::<f64>() / t.powi(j as i32);
                    let right = falling(j, j) * c1[k][j] / u.powi(j as i32);
                    let scale = left.abs().max(right.abs()).max(1.0);
                    assert!((left - right).abs() < 1e-8 * scale, "knot {i} derivative {j} axis {k}: {left} vs {right}");
                }
            }
        }
    }

    #[test]
    fn its_snap_integral_is_below_every_nearby_perturbed_solution() {
        let w = mission();
        let (m, _) = w.build().unwrap();
        let durations: Vec<f64> = m.knots_s().windows(2).map(|k| k[1] - k[0]).collect();
        let knot_derivs: Vec<[[f64; 3]; 3]> = m
            .knots_s()
            .iter()
            .map(|&t| {
                let r = m.reference(t.clamp(1e-12, m.duration_s() - 1e-12));
                [r.pos[1], r.pos[2], r.pos[3]]
            })
            .collect();
        // The Hermite family at the optimum's own knot derivatives reproduces it.
        let same = MinSnap::hermite(&w.points_m, &durations, &knot_derivs).unwrap();
        let j0 = m.snap_integral();
        assert!((same.snap_integral() / j0 - 1.0).abs() < 1e-6, "{} vs {j0}", same.snap_integral());
        // Any perturbation of an interior knot's velocity, acceleration or jerk costs more snap.
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for trial in 0..50 {
            let eps = if trial < 25 { 1e-3 } else { 0.1 };
            let mut d = knot_derivs.clone();
            for knot in d.iter_mut().take(w.points_m.len() - 1).skip(1) {
                for row in knot.iter_mut() {
                    for v in row.iter_mut() {
                        *v += eps * rand();
                    }
                }
            }
            let j = MinSnap::hermite(&w.points_m, &durations, &d).unwrap().snap_integral();
            assert!(j > j0, "trial {trial} (eps {eps}): {j} <= optimum {j0}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let (m, _) = mission().build().unwrap();
        let h = 1e-5;
        for &t in &[0.3, 1.7, 4.2, m.duration_s() - 0.4] {
            let (a, b, r) = (m.reference(t - h), m.reference(t + h), m.reference(t));
            for j in 0..4 {
                for k in 0..3 {
                    let fd = (b.pos[j][k] - a.pos[j][k]) / (2.0 * h);
                    assert!(
                        (fd - r.pos[j + 1][k]).abs() < 1e-4 * r.pos[j + 1][k].abs().max(1.0),
                        "t {t} d{j} {k}: {fd} vs {}",
                        r.pos[j + 1][k]
                    );
                }
            }
        }
    }

    #[test]
    fn speed_and_acceleration_limits_stretch_the_segments() {
        let mut w = mission();
        w.mean_speed_mps = 3.0;
        let (fast, _) = w.build().unwrap();
        let peak = |m: &MinSnap| {
            (0..m.coeffs.len())
                .map(|i| m.segment_peaks(i))
                .fold((0.0_f64, 0.0_f64), |a, b| (a.0.max(b.0), a.1.max(b.1)))
        };
        assert!(peak(&fast).0 > 1.5, "{:?}", peak(&fast));
        w.max_speed_mps = Some(1.5);
        w.max_accel_mps2 = Some(2.0);
        let (slow, warnings) = w.build().unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let (v, a) = peak(&slow);
        assert!(v <= 1.5 * 1.001 && a <= 2.0 * 1.001, "{v} {a}");
        assert!(slow.duration_s() > fast.duration_s());
    }

    #[test]
    fn a_corridor_keeps_the_path_near_the_straight_segments() {
        let mut w = mission();
        let (free, _) = w.build().unwrap();
        let dev = |m: &MinSnap, pts: &[[f64; 3]]| {
            // Distance of the sampled path from the polyline of the given points.
            (0..=400)
                .map(|k| {
                    let p = m.reference(m.duration_s() * k as f64 / 400.0).pos[0];
                    pts.windows(2)
                        .map(|s| {
                            let ab: [f64; 3] = std::array::from_fn(|i| s[1][i] - s[0][i]);
                            let ap: [f64; 3] = std::array::from_fn(|i| p[i] - s[0][i]);
                            let l2: f64 = ab.iter().map(|x| x * x).sum();
                            let u = (ap.iter().zip(&ab).map(|(x, y)| x * y).sum::<f64>() / l2).clamp(0.0, 1.0);
                            (0..3).map(|i| (ap[i] - u * ab[i]).powi(2)).sum::<f64>().sqrt()
                        })
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max)
        };
        let loose = dev(&free, &w.points_m);
        assert!(loose > 0.1, "{loose}");
        w.corridor_m = Some(0.05);
        let (tight, warnings) = w.build().unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let d = dev(&tight, &w.points_m);
        assert!(d < 0.05 * 1.2, "corridor 0.05 m, deviation {d}");
        assert!(d < loose / 2.0);
    }

    #[test]
    fn bad_missions_name_the_key() {
        let mut w = mission();
        w.points_m.truncate(1);
        assert_eq!(w.validate().unwrap_err().key, "points_m");
        let mut w = mission();
        w.points_m[2] = w.points_m[1];
        assert_eq!(w.validate().unwrap_err().key, "points_m[2]");
        let mut w = mission();
        w.times_s = Some(vec![0.0, 1.0, 1.0, 2.0, 3.0]);
        assert_eq!(w.validate().unwrap_err().key, "times_s[2]");
        let mut w = mission();
        w.points_m[3][1] = f64::NAN;
        assert_eq!(w.validate().unwrap_err().key, "points_m[3][1]");
    }
}
