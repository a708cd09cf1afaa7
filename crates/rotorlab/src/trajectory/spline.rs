//! A recorded path from a CSV file, made flyable: a quintic P-spline (P. H. C. Eilers and B. D.
//! Marx, "Flexible smoothing with B-splines and penalties", Statistical Science 1996) per axis,
//! least squares on the samples plus a small penalty on the 4th differences of the coefficients.
//! Degree 5 gives four continuous derivatives (snap continuous, piecewise linear), what
//! backstepping needs of a reference.
//!
//! The data decide the derivatives only where they are dense and smooth enough; the build says
//! where they are not: gaps wider than two knot spacings, and a snap that changes by more than
//! half when the knot spacing doubles (then the smoothing, not the data, sets it).

// Index loops read as the formulas they implement (banded solves, knot recurrences).
#![allow(clippy::needless_range_loop)]

use super::Reference;
use crate::error::{positive, FieldError};
use serde::{Deserialize, Serialize};

/// Spline degree.
const P: usize = 5;
/// Derivatives evaluated.
const NDER: usize = 4;
/// The most rows a CSV trajectory may have.
pub const MAX_ROWS: usize = 2_000_000;
/// The most knot intervals of a fit (its banded system: about 150 bytes each, per axis).
pub const MAX_KNOT_INTERVALS: usize = 1_000_000;

/// `[trajectory] kind = "csv"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CsvConfig {
    /// The file: a header naming the columns `t`, `x`, `y`, `z` and optionally `yaw` (with or
    /// without unit suffixes: `t_s`, `x_m`, `yaw_rad`), then one row per sample; t in s,
    /// strictly increasing; positions in m, world frame, z up. A relative path is relative to
    /// the scenario file's folder.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub file: String,
    /// The same text inline, instead of a file (a battery's embedded recorded path; a run
    /// folder's scenario.toml then flies without the file).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub data: Option<String>,
    /// Knot spacing of the spline, s. Absent: 5 median sample intervals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knot_spacing_s: Option<f64>,
    /// Weight of the 4th-difference penalty relative to the data term (0: plain least squares).
    #[serde(default = "default_smoothing")]
    pub smoothing: f64,
}

fn default_smoothing() -> f64 {
    1e-4
}

impl CsvConfig {
    /// Keys relative to `[trajectory]`.
    pub fn validate(&self) -> Result<(), FieldError> {
        match (self.file.trim().is_empty(), &self.data) {
            (true, None) => {
                return Err(FieldError::new("file", "give the path of a CSV file with columns t, x, y, z[, yaw]"))
            }
            (false, Some(_)) => {
                return Err(FieldError::new("data", "give the CSV text inline (`data`) or a `file`, not both"))
            }
            _ => {}
        }
        if let Some(h) = self.knot_spacing_s {
            positive("knot_spacing_s", h)?;
        }
        if !(self.smoothing.is_finite() && self.smoothing >= 0.0) {
            return Err(FieldError::new("smoothing", format!("{} must be a finite number >= 0", self.smoothing)));
        }
        Ok(())
    }

    /// Reads the file and fits the spline; warnings say where the data cannot give four smooth
    /// derivatives or do not cover the flight of `duration_s`.
    pub fn build(&self, duration_s: f64) -> Result<(SplinePath, Vec<String>), FieldError> {
        let data = match &self.data {
            Some(text) => parse(text).map_err(|e| FieldError::new("data", e.to_string()))?,
            None => {
                let text = read_csv_file(&self.file)?;
                parse(&text).map_err(|e| FieldError::new("file", format!("`{}`: {e}", self.file)))?
            }
        };
        SplinePath::fit(&data, self.knot_spacing_s, self.smoothing, duration_s)
    }
}

/// The largest trajectory CSV read, bytes: about 10 million rows of seven columns, beyond the
/// knots a spline may have (`MAX_KNOT_INTERVALS`) at any sensible sampling.
pub const MAX_CSV_BYTES: u64 = 512 << 20;

/// A trajectory file read whole: refused, naming `file`, when it is not a regular file or is
/// larger than `MAX_CSV_BYTES` (checked before reading; the read stops there too).
fn read_csv_file(path: &str) -> Result<String, FieldError> {
    let bad = |m: String| FieldError::new("file", m);
    let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot read `{path}`: {e}")))?;
    if !meta.is_file() {
        return Err(bad(format!("`{path}` is not a regular file")));
    }
    let too_big = || bad(format!("`{path}` is larger than the {MAX_CSV_BYTES}-byte limit of a trajectory file"));
    if meta.len() > MAX_CSV_BYTES {
        return Err(too_big());
    }
    let f = std::fs::File::open(path).map_err(|e| bad(format!("cannot read `{path}`: {e}")))?;
    let mut text = String::new();
    std::io::Read::read_to_string(&mut std::io::Read::take(f, MAX_CSV_BYTES + 1), &mut text)
        .map_err(|e| bad(format!("cannot read `{path}`: {e}")))?;
    if text.len() as u64 > MAX_CSV_BYTES {
        return Err(too_big());
    }
    Ok(text)
}

/// Columns of a trajectory file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Samples {
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// Positions x, y, z at those times, m.
    pub pos_m: [Vec<f64>; 3],
    /// Yaw at those times, rad, if the file has the column.
    pub yaw_rad: Option<Vec<f64>>,
}

/// Parses the CSV text (header, then numbers; `#` starts a comment line).
pub fn parse(text: &str) -> Result<Samples, String> {
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (_, header) = lines.next().ok_or("the file is empty: give a header `t,x,y,z[,yaw]` and rows")?;
    let names: Vec<String> = header.split(',').map(|s| s.trim().to_ascii_lowercase()).collect();
    let find = |want: &[&str]| names.iter().position(|n| want.contains(&n.as_str()));
    let col_t = find(&["t", "t_s", "time", "time_s"])
        .ok_or_else(|| format!("no time column in the header `{header}`: name it t or t_s"))?;
    let mut cols = [0usize; 3];
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        cols[k] = find(&[axis, &format!("{axis}_m")])
            .ok_or_else(|| format!("no `{axis}` column in the header `{header}`: name it {axis} or {axis}_m"))?;
    }
    let col_yaw = find(&["yaw", "yaw_rad", "psi", "psi_rad"]);
    let mut s = Samples { yaw_rad: col_yaw.map(|_| Vec::new()), ..Default::default() };
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |c: usize| -> Result<f64, String> {
            let f = fields
                .get(c)
                .ok_or_else(|| format!("line {}: {} fields, the header has {}", i + 1, fields.len(), names.len()))?;
            let v: f64 = f.parse().map_err(|_| format!("line {}: `{f}` is not a number", i + 1))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("line {}: `{f}` is not a finite number", i + 1))
            }
        };
        let t = get(col_t)?;
        if let Some(&last) = s.t_s.last() {
            if t <= last {
                return Err(format!("line {}: t = {t} does not follow {last}: times must increase strictly", i + 1));
            }
        }
        s.t_s.push(t);
        for k in 0..3 {
            s.pos_m[k].push(get(cols[k])?);
        }
        if let (Some(c), Some(y)) = (col_yaw, s.yaw_rad.as_mut()) {
            y.push(get(c)?);
        }
        if s.t_s.len() > MAX_ROWS {
            return Err(format!("more than {MAX_ROWS} rows: decimate the recording"));
        }
    }
    if s.t_s.len() < 2 * (P + 1) {
        return Err(format!("{} rows: a quintic spline needs at least {}", s.t_s.len(), 2 * (P + 1)));
    }
    Ok(s)
}

/// Values and first `NDER` derivatives (w.r.t. u) of the 6 uniform quintic B-splines that are
/// nonzero on a knot interval, at u in [0, 1]: Piegl and Tiller's DersBasisFuns (The NURBS Book,
/// A2.3) on the integer knots 0..=11, interval [5, 6).
fn basis(u: f64) -> [[f64; P + 1]; NDER + 1] {
    let x = P as f64 + u;
    let knot = |i: usize| i as f64;
    let span = P;
    let mut ndu = [[0.0; P + 1]; P + 1];
    let (mut left, mut right) = ([0.0; P + 1], [0.0; P + 1]);
    ndu[0][0] = 1.0;
    for j in 1..=P {
        left[j] = x - knot(span + 1 - j);
        right[j] = knot(span + j) - x;
        let mut saved = 0.0;
        for r in 0..j {
            ndu[j][r] = right[r + 1] + left[j - r];
            let temp = ndu[r][j - 1] / ndu[j][r];
            ndu[r][j] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        ndu[j][j] = saved;
    }
    let mut ders = [[0.0; P + 1]; NDER + 1];
    for j in 0..=P {
        ders[0][j] = ndu[j][P];
    }
    for r in 0..=P {
        let (mut s1, mut s2) = (0usize, 1usize);
        let mut a = [[0.0; P + 1]; 2];
        a[0][0] = 1.0;
        for k in 1..=NDER {
            let mut d = 0.0;
            let rk = r as isize - k as isize;
            let pk = P - k;
            if r >= k {
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                d = a[s2][0] * ndu[rk as usize][pk];
            }
            let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
            let j2 = if r as isize - 1 <= pk as isize { k - 1 } else { P - r };
            for j in j1..=j2 {
                let idx = (rk + j as isize) as usize;
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                d += a[s2][j] * ndu[idx][pk];
            }
            if r <= pk {
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                d += a[s2][k] * ndu[r][pk];
            }
            ders[k][r] = d;
            std::mem::swap(&mut s1, &mut s2);
        }
    }
    let mut f = P as f64;
    for k in 1..=NDER {
        for v in ders[k].iter_mut() {
            *v *= f;
        }
        f *= (P - k) as f64;
    }
    ders
}

/// One fitted spline: coefficient j multiplies the B-spline on knots t0 + (j - 5 .. j + 1) h.
#[derive(Debug, Clone, PartialEq)]
struct Fit {
    coeffs: Vec<f64>,
}

/// The least-squares P-spline through (t, y) on `nseg` intervals of width h from t0.
fn fit_axis(t: &[f64], y: &[f64], t0: f64, h: f64, nseg: usize, lambda: f64) -> Result<Fit, String> {
    let m = nseg + P;
    const B: usize = P; // half-bandwidth of B^T B (and of the 4th-difference penalty, 4 <= 5)
    let mut band = vec![[0.0; B + 1]; m]; // band[i][d] = A[i][i + d]
    let mut rhs = vec![0.0; m];
    for (&ti, &yi) in t.iter().zip(y) {
        let (span, u) = locate(ti, t0, h, nseg);
        let b = basis(u)[0];
        for r in 0..=P {
            rhs[span + r] += b[r] * yi;
            for q in r..=P {
                band[span + r][q - r] += b[r] * b[q];
            }
        }
    }
    // The penalty lambda' |D4 c|^2, lambda' scaled to the data term's mean diagonal.
    let mean_diag = band.iter().map(|b| b[0]).sum::<f64>() / m as f64;
    let lam = lambda * mean_diag.max(f64::MIN_POSITIVE);
    const D4: [f64; 5] = [1.0, -4.0, 6.0, -4.0, 1.0];
    for row in 0..m.saturating_sub(4) {
        for a in 0..5 {
            for b in a..5 {
                band[row + a][b - a] += lam * D4[a] * D4[b];
            }
        }
    }
    // A tiny ridge keeps coefficients no sample touches (a gap with smoothing 0) determined.
    for b in band.iter_mut() {
        b[0] += 1e-12 * mean_diag.max(1.0);
    }
    // Banded Cholesky: l[i][d] = L[i][i - d].
    let mut l = vec![[0.0; B + 1]; m];
    for i in 0..m {
        for d in (0..=B.min(i)).rev() {
            let j = i - d;
            let mut s = band[j][d];
            for k in (i.saturating_sub(B)).max(j.saturating_sub(B))..j {
                s -= l[i][i - k] * l[j][j - k];
            }
            if d == 0 {
                if s <= 0.0 {
                    return Err("the spline system is not positive definite: add samples or smoothing".into());
                }
                l[i][0] = s.sqrt();
            } else {
                l[i][d] = s / l[j][0];
            }
        }
    }
    let mut z = rhs;
    for i in 0..m {
        let mut s = z[i];
        for k in i.saturating_sub(B)..i {
            s -= l[i][i - k] * z[k];
        }
        z[i] = s / l[i][0];
    }
    for i in (0..m).rev() {
        let mut s = z[i];
        for k in i + 1..(i + B + 1).min(m) {
            s -= l[k][k - i] * z[k];
        }
        z[i] = s / l[i][0];
    }
    Ok(Fit { coeffs: z })
}

/// The knot interval of t and the local coordinate in it.
fn locate(t: f64, t0: f64, h: f64, nseg: usize) -> (usize, f64) {
    let x = (t - t0) / h;
    let span = (x.floor().max(0.0) as usize).min(nseg - 1);
    (span, (x - span as f64).clamp(0.0, 1.0))
}

/// A fitted path: position (and yaw, where the file has it) with four derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct SplinePath {
    t0: f64,
    t_end: f64,
    h: f64,
    nseg: usize,
    axes: [Fit; 3],
    yaw: Option<Fit>,
}

impl SplinePath {
    /// Fits the samples (knot spacing `h_s`, default 5 median sample intervals).
    pub fn fit(
        s: &Samples,
        h_s: Option<f64>,
        smoothing: f64,
        duration_s: f64,
    ) -> Result<(Self, Vec<String>), FieldError> {
        let n = s.t_s.len();
        let (t0, t_end) = (s.t_s[0], s.t_s[n - 1]);
        let mut dts: Vec<f64> = s.t_s.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(f64::total_cmp);
        let median_dt = dts[dts.len() / 2];
        let h = h_s.unwrap_or(5.0 * median_dt);
        let span = t_end - t0;
        if h > span / 2.0 {
            return Err(FieldError::new(
                "knot_spacing_s",
                format!("{h} s is more than half the recording ({span} s): shorten it"),
            ));
        }
        // The fit's banded system has a row per knot interval: bound them before allocating (a
        // time gap in the file, or a tiny knot_spacing_s, asked for 1e11 and more).
        let intervals = (span / h).ceil();
        if intervals > MAX_KNOT_INTERVALS as f64 {
            let (key, fix) = match h_s {
                Some(_) => ("knot_spacing_s", format!("raise knot_spacing_s to at least {:.3e} s", span / MAX_KNOT_INTERVALS as f64)),
                None => ("file", format!("the samples span {span} s at a median interval of {median_dt} s: remove the gap, or set knot_spacing_s to at least {:.3e} s", span / MAX_KNOT_INTERVALS as f64)),
            };
            return Err(FieldError::new(
                key,
                format!("{intervals:.3e} knot intervals of {h} s: at most {MAX_KNOT_INTERVALS}; {fix}"),
            ));
        }
        let nseg = (intervals as usize).max(1);
        let h = span / nseg as f64;
        let yaw = s.yaw_rad.as_ref().map(|y| unwrap(y));
        let build = |h: f64, nseg: usize| -> Result<Self, FieldError> {
            let fit = |y: &[f64]| fit_axis(&s.t_s, y, t0, h, nseg, smoothing).map_err(|e| FieldError::new("file", e));
            Ok(Self {
                t0,
                t_end,
                h,
                nseg,
                axes: [fit(&s.pos_m[0])?, fit(&s.pos_m[1])?, fit(&s.pos_m[2])?],
                yaw: yaw.as_deref().map(fit).transpose()?,
            })
        };
        let path = build(h, nseg)?;
        let mut warnings = Vec::new();
        // Gaps the data leave to the penalty.
        let gaps: Vec<(f64, f64)> =
            s.t_s.windows(2).filter(|w| w[1] - w[0] > 2.0 * h).map(|w| (w[0], w[1] - w[0])).collect();
        if let Some(&(at, len)) = gaps.first() {
            warnings.push(format!(
                "{} gap(s) in the samples wider than two knot spacings ({:.3} s), the first {len:.3} s long at t = {at:.3} s: there the smoothing, not the data, shapes the derivatives",
                gaps.len(),
                2.0 * h
            ));
        }
        // Does the data decide the snap? Compare with a spline of twice the knot spacing.
        if nseg >= 4 {
            let coarse = build(2.0 * h, nseg.div_ceil(2))?;
            let (mut diff, mut norm) = (0.0, 0.0);
            let k0 = (n / 20).max(1);
            for &t in &s.t_s[k0..n - k0] {
                let (a, b) = (path.reference(t).pos[4], coarse.reference(t).pos[4]);
                for k in 0..3 {
                    diff += (a[k] - b[k]).powi(2);
                    norm += a[k].powi(2);
                }
            }
            let rel = (diff / norm.max(f64::MIN_POSITIVE)).sqrt();
            if rel > 0.5 {
                warnings.push(format!(
                    "the snap (4th derivative) of the fit changes by {:.0} % when the knot spacing doubles: the data cannot give four smooth derivatives at {:.3} s spacing (noise or too few samples); raise knot_spacing_s or smoothing",
                    rel * 100.0,
                    h
                ));
            }
        }
        if duration_s > t_end + 1e-9 {
            warnings.push(format!(
                "the recording ends at t = {t_end} s and the flight lasts {duration_s} s: after it the reference holds the last point"
            ));
        }
        Ok((path, warnings))
    }

    fn eval(&self, fit: &Fit, span: usize, b: &[[f64; P + 1]; NDER + 1]) -> [f64; 5] {
        let mut out = [0.0; 5];
        let mut scale = 1.0;
        for (k, o) in out.iter_mut().enumerate() {
            *o = (0..=P).map(|r| fit.coeffs[span + r] * b[k][r]).sum::<f64>() * scale;
            scale /= self.h;
        }
        out
    }

    /// The reference at t; before the first sample and after the last, at rest there.
    pub fn reference(&self, t: f64) -> Reference {
        let still = t < self.t0 || t > self.t_end;
        let tc = t.clamp(self.t0, self.t_end);
        let (span, u) = locate(tc, self.t0, self.h, self.nseg);
        let b = basis(u);
        let mut r = Reference::default();
        for (k, fit) in self.axes.iter().enumerate() {
            let d = self.eval(fit, span, &b);
            for (j, row) in r.pos.iter_mut().enumerate() {
                row[k] = if still && j > 0 { 0.0 } else { d[j] };
            }
        }
        if let Some(y) = &self.yaw {
            let d = self.eval(y, span, &b);
            for (j, v) in r.yaw.iter_mut().enumerate() {
                *v = if still && j > 0 { 0.0 } else { d[j] };
            }
        }
        r
    }
}

/// Removes the 2 pi jumps of a recorded heading.
fn unwrap(y: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(y.len());
    let mut offset = 0.0;
    for (i, &v) in y.iter().enumerate() {
        if i > 0 {
            let d = v + offset - out[i - 1];
            if d > std::f64::consts::PI {
                offset -= std::f64::consts::TAU;
            } else if d < -std::f64::consts::PI {
                offset += std::f64::consts::TAU;
            }
        }
        out.push(v + offset);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::TrajectoryConfig;

    #[test]
    fn the_basis_is_a_partition_of_unity_with_matching_derivatives() {
        for &u in &[0.0, 0.3, 0.77, 1.0] {
            let b = basis(u);
            assert!((b[0].iter().sum::<f64>() - 1.0).abs() < 1e-14);
            for d in b.iter().skip(1) {
                assert!(d.iter().sum::<f64>().abs() < 1e-12);
            }
            let h = 1e-6;
            let (lo, hi) = (basis((u - h).max(0.0)), basis((u + h).min(1.0)));
            let w = (u + h).min(1.0) - (u - h).max(0.0);
            for k in 0..NDER {
                for r in 0..=P {
                    let fd = (hi[k][r] - lo[k][r]) / w;
                    assert!((fd - b[k + 1][r]).abs() < 1e-5 * b[k + 1][r].abs().max(1.0), "u {u} k {k} r {r}");
                }
            }
        }
    }

    fn helix_samples(rate_hz: f64, seconds: f64, noise_m: f64) -> (Samples, TrajectoryConfig) {
        let cfg = TrajectoryConfig::Helix {
            radius_m: 1.0,
            angular_rate_radps: 0.5,
            climb_rate_mps: 0.2,
            start_altitude_m: 0.0,
        };
        let tr = cfg.build(None, seconds).unwrap();
        use crate::trajectory::Trajectory;
        let mut s = Samples::default();
        let mut seed = 7u64;
        let n = (seconds * rate_hz).round() as usize;
        for i in 0..=n {
            let t = i as f64 / rate_hz;
            let r = tr.reference(t);
            s.t_s.push(t);
            for k in 0..3 {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let u = ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                s.pos_m[k].push(r.pos[0][k] + noise_m * u);
            }
        }
        (s, cfg)
    }

    /// A 100 Hz helix (R 1 m, w 0.5 rad/s) over 20 s, compared on [1 s, 19 s]. Measured worst
    /// errors: 1.5e-12 m, 1.1e-12 m/s, 1.4e-10 m/s^2, 1.6e-8 m/s^3, 3.2e-6 m/s^4; the tolerances
    /// are those rounded up by about 3x.
    #[test]
    fn recovers_a_known_helix_and_its_derivatives() {
        let (s, cfg) = helix_samples(100.0, 20.0, 0.0);
        let (fit, warnings) = SplinePath::fit(&s, None, default_smoothing(), 20.0).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let exact = cfg.build(None, 20.0).unwrap();
        use crate::trajectory::Trajectory;
        let tol = [5e-12, 5e-12, 5e-10, 5e-8, 1e-5];
        let mut worst = [0.0_f64; 5];
        for i in 0..=1800 {
            let t = 1.0 + i as f64 * 0.01 + 0.003;
            let (a, b) = (fit.reference(t), exact.reference(t));
            for j in 0..5 {
                for k in 0..3 {
                    worst[j] = worst[j].max((a.pos[j][k] - b.pos[j][k]).abs());
                }
            }
        }
        for j in 0..5 {
            assert!(worst[j] < tol[j], "derivative {j}: error {:e} (tolerance {:e})", worst[j], tol[j]);
        }
    }

    #[test]
    fn noisy_data_is_flagged_as_unable_to_give_a_smooth_snap() {
        let (s, _) = helix_samples(100.0, 20.0, 1e-3);
        let (_, warnings) = SplinePath::fit(&s, None, default_smoothing(), 20.0).unwrap();
        assert!(warnings.iter().any(|w| w.contains("four smooth derivatives")), "{warnings:?}");
        // A wider knot spacing averages the noise out.
        let (_, warnings) = SplinePath::fit(&s, Some(1.0), default_smoothing(), 20.0).unwrap();
        assert!(!warnings.iter().any(|w| w.contains("four smooth derivatives")), "{warnings:?}");
    }

    #[test]
    fn gaps_and_a_short_recording_are_said() {
        let (mut s, _) = helix_samples(100.0, 20.0, 0.0);
        // Remove 1 s of samples at t = 5 s.
        let keep: Vec<usize> = (0..s.t_s.len()).filter(|&i| !(500..600).contains(&i)).collect();
        s.t_s = keep.iter().map(|&i| s.t_s[i]).collect();
        for k in 0..3 {
            s.pos_m[k] = keep.iter().map(|&i| s.pos_m[k][i]).collect();
        }
        let (_, warnings) = SplinePath::fit(&s, None, default_smoothing(), 30.0).unwrap();
        assert!(warnings.iter().any(|w| w.contains("gap")), "{warnings:?}");
        assert!(warnings.iter().any(|w| w.contains("ends at t = 20")), "{warnings:?}");
    }

    #[test]
    fn the_parser_names_the_line_and_the_column() {
        assert!(parse("t,x,y\n0,0,0\n").unwrap_err().contains("`z`"));
        let rows: String = (0..20).map(|i| format!("{i},0,0,0\n")).collect();
        assert!(parse(&format!("t,x,y,z\n{rows}")).is_ok());
        let bad = format!("t,x,y,z\n{rows}20,0,zero,0\n");
        assert!(parse(&bad).unwrap_err().contains("line 22"), "{}", parse(&bad).unwrap_err());
        let back = format!("t,x,y,z\n{rows}3,0,0,0\n");
        assert!(parse(&back).unwrap_err().contains("increase"));
        let yaw: String = (0..20).map(|i| format!("{i},0,0,0,{}\n", 3.1 + 0.1 * i as f64)).collect();
        let s = parse(&format!("t_s,x_m,y_m,z_m,yaw_rad\n{yaw}")).unwrap();
        assert_eq!(s.yaw_rad.as_ref().map(Vec::len), Some(20));
        assert!(unwrap(&[3.1, -3.1])[1] > 3.1);
    }
}
