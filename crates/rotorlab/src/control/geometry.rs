//! What the baseline controllers share: the body wrench as the paper's four inputs, the attitude
//! that points the thrust along a desired force, and the flatness feed-forward of the body rates.
//! Plus-configuration sign conventions: docs/conventions.md.

use crate::error::FieldError;
use crate::state::Command;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Total thrust (N) and body torque (FLU, N m) as the paper's inputs: with the plus mixer the
/// body torque is (-l tau_phi, -l tau_theta, tau_psi).
pub fn command_from_wrench(thrust_n: f64, torque_nm: Vector3<f64>, arm_m: f64) -> Command {
    Command { thrust_n, tau_phi_n: -torque_nm.x / arm_m, tau_theta_n: -torque_nm.y / arm_m, tau_psi_nm: torque_nm.z }
}

/// The inverse of `command_from_wrench`: the body torque of a command.
pub fn torque_of_command(c: &Command, arm_m: f64) -> Vector3<f64> {
    Vector3::new(-arm_m * c.tau_phi_n, -arm_m * c.tau_theta_n, c.tau_psi_nm)
}

/// Limits the angle between `force` and world z to `max_tilt_rad` by shrinking its horizontal
/// part (the vertical part, which holds the altitude, is kept). A downward force is turned up.
pub fn limit_tilt(force: Vector3<f64>, max_tilt_rad: f64) -> Vector3<f64> {
    limit_tilt_tan(force, max_tilt_rad.tan())
}

/// `limit_tilt` with tan(max tilt) given (a controller computes it once, at its construction).
#[inline]
pub fn limit_tilt_tan(force: Vector3<f64>, tan_max_tilt: f64) -> Vector3<f64> {
    let fz = force.z.max(1e-6);
    let h = Vector3::new(force.x, force.y, 0.0);
    let hmax = fz * tan_max_tilt;
    let hn = h.norm();
    let h = if hn > hmax { h * (hmax / hn) } else { h };
    Vector3::new(h.x, h.y, fz)
}

/// The attitude whose body z is along `b3` and whose body x points as close to heading `yaw_rad`
/// as b3 allows (Lee, Leok, McClamroch 2010, eq. 12): b2 = b3 x b1c / |b3 x b1c|, b1 = b2 x b3.
pub fn attitude_from_thrust(b3: Vector3<f64>, yaw_rad: f64) -> Rotation3<f64> {
    attitude_from_thrust_sc(b3, yaw_rad.sin_cos())
}

/// `attitude_from_thrust` with (sin, cos) of the heading given (a controller keeps them across
/// control periods, `trig::SinCosFollow`).
#[inline]
pub fn attitude_from_thrust_sc(b3: Vector3<f64>, (sin_yaw, cos_yaw): (f64, f64)) -> Rotation3<f64> {
    let b3 = b3.normalize();
    let b1c = Vector3::new(cos_yaw, sin_yaw, 0.0);
    let c = b3.cross(&b1c);
    // b3 horizontal and along b1c: any b2 perpendicular to b3 will do.
    let b2 = if c.norm() > 1e-9 { c.normalize() } else { b3.cross(&Vector3::x()).normalize() };
    let b1 = b2.cross(&b3);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1, b2, b3]))
}

/// Body rates of the desired attitude from the reference's jerk and yaw rate (Mellinger and
/// Kumar, ICRA 2011, eq. 7): h = (m / f) (j - (z_b . j) z_b), p = -h . y_b, q = h . x_b,
/// r = psi' z_w . z_b. `thrust_n` is the desired thrust magnitude f.
pub fn flatness_rates(
    rd: &Rotation3<f64>,
    jerk: Vector3<f64>,
    yaw_rate_radps: f64,
    mass_kg: f64,
    thrust_n: f64,
) -> Vector3<f64> {
    let (xb, yb, zb) =
        (rd.matrix().column(0).into_owned(), rd.matrix().column(1).into_owned(), rd.matrix().column(2).into_owned());
    let h = (jerk - zb * zb.dot(&jerk)) * (mass_kg / thrust_n.max(1e-9));
    Vector3::new(-h.dot(&yb), h.dot(&xb), yaw_rate_radps * zb.z)
}

/// vee of a skew-symmetric matrix.
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// The paper's (phi, theta) that point the thrust along `force` at heading `psi`: with
/// Rz(-psi) force / |force| = (-sin theta, cos theta sin phi, cos theta cos phi).
pub fn paper_tilt_from_force(force: Vector3<f64>, psi: f64) -> (f64, f64) {
    paper_tilt_from_force_sc(force, psi.sin_cos())
}

/// `paper_tilt_from_force` with (sin psi, cos psi) given.
#[inline]
pub fn paper_tilt_from_force_sc(force: Vector3<f64>, (s, c): (f64, f64)) -> (f64, f64) {
    let b = Vector3::new(c * force.x + s * force.y, -s * force.x + c * force.y, force.z);
    let d = b / b.norm().max(1e-12);
    let theta = (-d.x).clamp(-1.0, 1.0).asin();
    let phi = d.y.atan2(d.z);
    (phi, theta)
}

/// Checks the thrust range (multiples of m g) and the tilt limit the baselines share; keys
/// relative to `[controller]`.
pub fn thrust_and_tilt(min_w: f64, max_w: f64, tilt: f64) -> Result<(), FieldError> {
    crate::error::positive("min_thrust_weights", min_w)?;
    if !(max_w.is_finite() && max_w > min_w) {
        return Err(FieldError::new("max_thrust_weights", format!("{max_w} must exceed min_thrust_weights ({min_w})")));
    }
    if !(tilt.is_finite() && tilt > 0.0 && tilt < std::f64::consts::FRAC_PI_2) {
        return Err(FieldError::new("max_tilt_rad", format!("{tilt} must lie in (0, pi/2)")));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state::attitude_from_paper_euler;

    #[test]
    fn paper_tilt_reproduces_the_thrust_direction() {
        for (phi, theta, psi) in [(0.2, -0.1, 0.0), (-0.3, 0.25, 1.0), (0.05, 0.4, -2.5)] {
            let q = attitude_from_paper_euler([phi, theta, psi]);
            let f = q.transform_vector(&Vector3::z()) * 7.0;
            let (p2, t2) = paper_tilt_from_force(f, psi);
            assert!((p2 - phi).abs() < 1e-12 && (t2 - theta).abs() < 1e-12, "{phi} {theta} -> {p2} {t2}");
        }
    }

    #[test]
    fn wrench_round_trips_and_attitude_points_the_thrust() {
        let c = command_from_wrench(8.0, Vector3::new(0.1, -0.2, 0.03), 0.35);
        assert!((torque_of_command(&c, 0.35) - Vector3::new(0.1, -0.2, 0.03)).norm() < 1e-15);
        let b3 = Vector3::new(0.1, -0.2, 1.0);
        let r = attitude_from_thrust(b3, 0.7);
        assert!((r * Vector3::z() - b3.normalize()).norm() < 1e-12);
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
        let lim = limit_tilt(Vector3::new(10.0, 0.0, 1.0), 0.5);
        assert!((lim.x.atan2(lim.z) - 0.5).abs() < 1e-12);
    }
}
