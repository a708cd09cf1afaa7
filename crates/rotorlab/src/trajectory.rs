//! Reference trajectories. Each gives the position and its first four time derivatives
//! analytically (backstepping's phi2' needs the fourth), and psi_d with its derivatives.

use serde::{Deserialize, Serialize};

/// A reference at one instant: `pos[k]` is the k-th time derivative of (x, y, z)_d, SI units;
/// `yaw[k]` the k-th derivative of psi_d.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Reference {
    pub pos: [[f64; 3]; 5],
    pub yaw: [f64; 5],
}

/// Something a vehicle can be asked to follow.
pub trait Trajectory {
    fn reference(&self, t: f64) -> Reference;
}

/// The trajectories rotorlab knows. Scenario key `[trajectory]` with `kind = "..."`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryConfig {
    /// Hold a point with a fixed heading.
    Hover {
        position_m: [f64; 3],
        #[serde(default)]
        yaw_rad: f64,
    },
    /// x = R cos(w t), y = R sin(w t), z = z0 + v_z t (the paper's helix; defaults R 1, w 0.5, v_z 0.2).
    Helix {
        #[serde(default = "one")]
        radius_m: f64,
        #[serde(default = "half")]
        angular_rate_radps: f64,
        #[serde(default = "climb")]
        climb_rate_mps: f64,
        #[serde(default)]
        start_altitude_m: f64,
    },
    /// The helix with v_z = 0 at a fixed altitude.
    Circle {
        #[serde(default = "one")]
        radius_m: f64,
        #[serde(default = "half")]
        angular_rate_radps: f64,
        #[serde(default = "one")]
        altitude_m: f64,
    },
    /// Lemniscate of Gerono: x = a sin(w t), y = (a/2) sin(2 w t), fixed altitude.
    FigureEight {
        #[serde(default = "one")]
        amplitude_m: f64,
        #[serde(default = "half")]
        angular_rate_radps: f64,
        #[serde(default = "one")]
        altitude_m: f64,
    },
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

impl TrajectoryConfig {
    pub fn name(&self) -> &'static str {
        match self {
            TrajectoryConfig::Hover { .. } => "hover",
            TrajectoryConfig::Helix { .. } => "helix",
            TrajectoryConfig::Circle { .. } => "circle",
            TrajectoryConfig::FigureEight { .. } => "figure_eight",
        }
    }

    pub fn validate(&self) -> Result<(), crate::error::FieldError> {
        let fields: Vec<(&'static str, f64)> = match *self {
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

impl Trajectory for TrajectoryConfig {
    fn reference(&self, t: f64) -> Reference {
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
                set(0, sin_derivs(radius_m, w, t, std::f64::consts::FRAC_PI_2)); // R cos(w t)
                set(1, sin_derivs(radius_m, w, t, 0.0));
                set(2, [start_altitude_m + climb_rate_mps * t, climb_rate_mps, 0.0, 0.0, 0.0]);
            }
            TrajectoryConfig::Circle { radius_m, angular_rate_radps: w, altitude_m } => {
                set(0, sin_derivs(radius_m, w, t, std::f64::consts::FRAC_PI_2));
                set(1, sin_derivs(radius_m, w, t, 0.0));
                set(2, [altitude_m, 0.0, 0.0, 0.0, 0.0]);
            }
            TrajectoryConfig::FigureEight { amplitude_m, angular_rate_radps: w, altitude_m } => {
                set(0, sin_derivs(amplitude_m, w, t, 0.0));
                set(1, sin_derivs(amplitude_m / 2.0, 2.0 * w, t, 0.0));
                set(2, [altitude_m, 0.0, 0.0, 0.0, 0.0]);
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-4;
        let trajs = [
            TrajectoryConfig::default(),
            TrajectoryConfig::Circle { radius_m: 2.0, angular_rate_radps: 0.7, altitude_m: 1.5 },
            TrajectoryConfig::FigureEight { amplitude_m: 1.5, angular_rate_radps: 0.4, altitude_m: 1.0 },
            TrajectoryConfig::Hover { position_m: [1.0, 2.0, 3.0], yaw_rad: 0.5 },
        ];
        for tr in trajs {
            for &t in &[0.0, 1.3, 7.7] {
                let (a, b) = (tr.reference(t - h), tr.reference(t + h));
                let r = tr.reference(t);
                for k in 0..4 {
                    for i in 0..3 {
                        let fd = (b.pos[k][i] - a.pos[k][i]) / (2.0 * h);
                        assert!(
                            (fd - r.pos[k + 1][i]).abs() < 1e-6,
                            "{} k={k} i={i}: {fd} vs {}",
                            tr.name(),
                            r.pos[k + 1][i]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn helix_starts_on_the_x_axis() {
        let r = TrajectoryConfig::default().reference(0.0);
        assert_eq!(r.pos[0], [1.0, 0.0, 0.0]);
        assert!((r.pos[1][1] - 0.5).abs() < 1e-15 && (r.pos[1][2] - 0.2).abs() < 1e-15);
    }
}
