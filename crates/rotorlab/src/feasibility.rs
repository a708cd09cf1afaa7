//! Can this vehicle follow this reference? Answered before flight from the reference's
//! differential flatness (Mellinger and Kumar 2011): along it the thrust is f = m (a + g e3),
//! the attitude is the one that points the thrust along f with the heading psi_d, the body
//! rates follow from the jerk and the angular accelerations from the snap (the rates'
//! derivative along the reference, `flat_rate_derivative`), the torque is J w' + w x J w, and
//! the mixer turns thrust and torques into rotor forces. Each is compared with what the vehicle has: rotor speeds (rigid
//! body), an actuator saturation (`disturbance.actuation`), the tilt bound of `[limits]`.
//!
//! The start is checked apart: a vehicle that does not start on its reference must first join
//! it, and that transient is the controller's, not the reference's. The check joins the two
//! along a quintic blend of the gap (position, velocity and acceleration matched at t = 0, zero
//! gap from T_j on) and finds the shortest T_j whose join needs at most `JOIN_TILT_RAD` of tilt
//! and at least `JOIN_MIN_THRUST` of the weight in thrust (braking a climb unloads the thrust
//! exactly when braking the lateral approach needs it). A start that needs more than
//! `JOIN_MAX_S` is flagged. The bounds are calibrated, not derived: on the paper model under BSC
//! over a grid of circles (altitude 0 to 1 m, radius 0.5 to 1.5 m, from rest at the origin) the
//! rule flags 12 of the 13 starts BSC diverges from and none it flies
//! (crates/rotorlab/tests/feasibility.rs holds the grid).

// Index loops read as the formulas they implement (banded solves, knot recurrences).
#![allow(clippy::needless_range_loop)]

use crate::control::geometry::{attitude_from_thrust, command_from_wrench, flatness_rates};
use crate::plant::Mixer;
use crate::scenario::Scenario;
use crate::state::VehicleState;
use crate::trajectory::{Reference, Trajectory};
use nalgebra::{Matrix3, Vector3};

/// Tilt a comfortable join may use, rad (45 degrees).
pub const JOIN_TILT_RAD: f64 = std::f64::consts::FRAC_PI_4;
/// The least thrust a comfortable join may use, as a fraction of the weight.
pub const JOIN_MIN_THRUST: f64 = 0.75;
/// A start whose join needs longer than this is flagged, s.
pub const JOIN_MAX_S: f64 = 1.0;
/// Sampling interval of the reference, s (or the control period, if finer).
const SAMPLE_S: f64 = 0.01;

/// What a reference asks for that the vehicle may not have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Demand {
    /// Collective thrust above the actuators' maximum.
    Thrust,
    /// The reference accelerates downward faster than gravity: it needs negative thrust.
    NegativeThrust,
    /// Tilt beyond `limits.max_tilt_rad`.
    Tilt,
    /// A rotor above its maximum speed (thrust, roll and pitch together).
    RotorSpeedHigh,
    /// A rotor below its minimum speed.
    RotorSpeedLow,
    /// Within the rotor limits without the yaw torque, not with it.
    YawAuthority,
    /// A torque beyond the actuators' saturation (`disturbance.actuation`).
    Torque,
}

impl Demand {
    /// What the demand measures, with the unit of `required` and `available`.
    pub fn describe(self) -> &'static str {
        match self {
            Demand::Thrust => "collective thrust, N",
            Demand::NegativeThrust => "downward acceleration beyond gravity (negative thrust), m/s^2",
            Demand::Tilt => "tilt, deg",
            Demand::RotorSpeedHigh => "rotor speed above the maximum, rad/s",
            Demand::RotorSpeedLow => "rotor speed below the minimum, rad/s",
            Demand::YawAuthority => "yaw torque beyond what the rotors leave, N m",
            Demand::Torque => "torque beyond the actuators' saturation, N or N m",
        }
    }
}

/// One kind of shortfall along the reference: first and worst instant, required vs available.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortfall {
    /// What is short.
    pub demand: Demand,
    /// First time beyond the limit, s.
    pub first_t_s: f64,
    /// Time of the largest excess, s.
    pub worst_t_s: f64,
    /// What the reference needs there, in the unit of [`Demand::describe`].
    pub required: f64,
    /// What the vehicle has, same unit.
    pub available: f64,
    /// Time spent beyond the limit, s.
    pub duration_s: f64,
}

/// The peaks the reference asks for.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Peaks {
    /// Largest collective thrust, N.
    pub thrust_n: f64,
    /// Largest tilt, rad.
    pub tilt_rad: f64,
    /// Largest body-rate magnitude |w|, rad/s.
    pub body_rate_radps: f64,
    /// Highest rotor speed needed, rad/s (rigid body).
    pub rotor_speed_radps: Option<f64>,
    /// Largest |psi_d|, rad (a heading the paper's backstepping does not assume).
    pub yaw_rad: f64,
}

/// The gap between the initial state and the reference at t = 0, and its join.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Distance from the initial position to the reference's, m.
    pub position_gap_m: f64,
    /// Magnitude of the velocity difference, m/s.
    pub velocity_gap_mps: f64,
    /// Shortest join within the tilt and thrust bounds (searched in 0.05 s steps), s; `None`:
    /// none up to 10 s.
    pub join_s: Option<f64>,
    /// True when the start needs no join or a join of at most `JOIN_MAX_S`.
    pub ok: bool,
}

/// The whole answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Feasibility {
    /// One entry per kind of demand the reference exceeds.
    pub shortfalls: Vec<Shortfall>,
    /// What the reference asks for at most.
    pub peaks: Peaks,
    /// The start and its join.
    pub start: Start,
    /// What the check could compare against (text for the report).
    pub limits_known: Vec<String>,
}

impl Feasibility {
    /// The reference can be followed and the start joins it in time.
    pub fn ok(&self) -> bool {
        self.shortfalls.is_empty() && self.start.ok
    }
}

/// The flatness demand of a reference sample on a vehicle of mass m, inertia J, gravity g.
struct Demand0 {
    thrust_n: f64,
    f_z: f64,
    tilt_rad: f64,
    rates: Vector3<f64>,
}

fn flat(r: &Reference, m: f64, g: f64) -> Demand0 {
    let f = m * (Vector3::from(r.pos[2]) + Vector3::new(0.0, 0.0, g));
    let thrust = f.norm();
    let rd = attitude_from_thrust(f, r.yaw[0]);
    let rates = flatness_rates(&rd, Vector3::from(r.pos[3]), r.yaw[1], m, thrust.max(1e-9));
    let tilt = (f.z / thrust.max(1e-12)).clamp(-1.0, 1.0).acos();
    Demand0 { thrust_n: thrust, f_z: f.z, tilt_rad: tilt, rates }
}

/// The time derivative of `flat`'s body rates, rad/s^2, from the reference's snap and yaw
/// acceleration: `flatness_rates` differentiated along the reference, with the desired attitude
/// built as `attitude_from_thrust` builds it. With F = m (a + g e3), f = |F|, z = F / f, jerk j and
/// snap s (Mellinger and Kumar 2011, differentiated once more):
///   z' = (m / f) (j - (z.j) z) = h,   f' = m z.j,
///   h' = -(f'/f) h + (m / f) (s - (h.j + z.s) z - (z.j) h),
///   c = z x b1c (b1c = (cos psi, sin psi, 0)), y = c / |c|, y' = (c' - (y.c') y) / |c|,
///   x = y x z, x' = y' x z + y x h,
///   (p, q, r) = (-h.y, h.x, psi' z_z): p' = -(h'.y + h.y'), q' = h'.x + h.x', r' = psi'' z_z + psi' h_z.
/// `None` where the construction is degenerate (thrust along the heading, |c| <= 1e-9, where
/// `attitude_from_thrust` picks another axis; or no thrust).
fn flat_rate_derivative(r: &Reference, m: f64, g: f64) -> Option<Vector3<f64>> {
    let f_vec = m * (Vector3::from(r.pos[2]) + Vector3::new(0.0, 0.0, g));
    let f = f_vec.norm();
    if f <= 1e-9 {
        return None;
    }
    let (j, snap) = (Vector3::from(r.pos[3]), Vector3::from(r.pos[4]));
    let (psi, dpsi, ddpsi) = (r.yaw[0], r.yaw[1], r.yaw[2]);
    let z = f_vec / f;
    let zj = z.dot(&j);
    let h = (j - z * zj) * (m / f);
    let df = m * zj;
    let dh = -h * (df / f) + (snap - z * (h.dot(&j) + z.dot(&snap)) - h * zj) * (m / f);
    let (sp, cp) = psi.sin_cos();
    let (b1c, db1c) = (Vector3::new(cp, sp, 0.0), Vector3::new(-sp, cp, 0.0) * dpsi);
    let c = z.cross(&b1c);
    let nc = c.norm();
    if nc <= 1e-9 {
        return None;
    }
    let dc = h.cross(&b1c) + z.cross(&db1c);
    let y = c / nc;
    let dy = (dc - y * y.dot(&dc)) / nc;
    let x = y.cross(&z);
    let dx = dy.cross(&z) + y.cross(&h);
    Some(Vector3::new(-(dh.dot(&y) + h.dot(&dy)), dh.dot(&x) + h.dot(&dx), ddpsi * z.z + dpsi * h.z))
}

/// The collective thrust the vehicle has, N: the rotors' together (rigid body) and the
/// actuators' saturation where set, the tighter of the two; `None` when neither bounds it.
fn thrust_limit_n(sc: &Scenario) -> Option<f64> {
    let rotors = sc.plant.mixer_available(&sc.vehicle).map(|m| 4.0 * m.max_force_n);
    let actuators = sc.disturbance.actuation.and_then(|a| a.limits()[0]);
    [rotors, actuators].into_iter().flatten().reduce(f64::min)
}

/// Checks `sc` flying `trajectory` (its built trajectory).
pub fn check(sc: &Scenario, trajectory: &dyn Trajectory) -> Feasibility {
    let v = sc.vehicle;
    let (m, g) = (v.mass_kg, v.gravity_mps2);
    let j = Matrix3::from_diagonal(&Vector3::new(v.ixx, v.iyy, v.izz));
    // With a battery the rotors' top speed is what full duty reaches at the initial charge under
    // the hover load (`RigidBodyParams::available_max_speed_radps`), if below their own.
    let mixer: Option<Mixer> = sc.plant.mixer_available(&v);
    let max_speed_radps = sc.plant.rotors().map_or(0.0, |r| r.available_max_speed_radps(&v));
    let act = sc.disturbance.actuation;
    // The actuators' saturation where a field sets one, as the flight reads it (`Actuation::
    // limits`: 0 is none; a check that compared with 0 flagged every instant it did not limit).
    let torque_limits: Option<[Option<f64>; 3]> =
        act.map(|a| a.limits()).map(|[_, phi, theta, psi]| [phi, theta, psi]).filter(|l| l.iter().any(Option::is_some));
    let thrust_max = thrust_limit_n(sc);
    let mut limits_known = vec![format!("tilt {:.1} deg (limits.max_tilt_rad)", sc.limits.max_tilt_rad.to_degrees())];
    if let Some(mx) = &mixer {
        let rp = &sc.plant.rigid_body.rotor;
        limits_known.push(format!(
            "rotor speeds {:.1} to {:.1} rad/s (thrust {:.3} to {:.3} N each)",
            rp.min_speed_radps, max_speed_radps, mx.min_force_n, mx.max_force_n
        ));
        if let Some(b) = &sc.plant.rigid_body.battery {
            limits_known.push(format!(
                "battery at soc {:.2}: {:.1} rad/s at full duty under hover load (rotors' own limit {:.1} rad/s)",
                b.initial_soc, max_speed_radps, rp.max_speed_radps
            ));
        }
    } else {
        limits_known.push("no rotors (the paper's design model): thrust and torques are unbounded".into());
    }
    if let Some(a) = act {
        let set: Vec<String> = [("thrust", "N"), ("roll torque", "N"), ("pitch torque", "N"), ("yaw torque", "N m")]
            .iter()
            .zip(a.limits())
            .filter_map(|((what, unit), max)| max.map(|max| format!("{what} {max} {unit}")))
            .collect();
        limits_known.push(if set.is_empty() {
            "actuator saturation: none (every field of disturbance.actuation is 0, no limit)".into()
        } else {
            format!("actuator saturation: {} (disturbance.actuation)", set.join(", "))
        });
    }
    let dt = SAMPLE_S.min(sc.control_period_s);
    let n = (sc.duration_s / dt).round() as usize;
    let h = 1e-4;
    let mut acc: Vec<Shortfall> = Vec::new();
    let mut note =
        |demand: Demand, t: f64, required: f64, available: f64| match acc.iter_mut().find(|s| s.demand == demand) {
            Some(s) => {
                s.duration_s += dt;
                let worse = match demand {
                    Demand::RotorSpeedLow | Demand::NegativeThrust => required < s.required,
                    _ => required > s.required,
                };
                if worse {
                    s.required = required;
                    s.worst_t_s = t;
                }
            }
            None => acc.push(Shortfall { demand, first_t_s: t, worst_t_s: t, required, available, duration_s: dt }),
        };
    let mut peaks = Peaks::default();
    for k in 0..=n {
        let t = k as f64 * dt;
        let r = trajectory.reference(t);
        let d = flat(&r, m, g);
        peaks.thrust_n = peaks.thrust_n.max(d.thrust_n);
        peaks.yaw_rad = peaks.yaw_rad.max(r.yaw[0].abs());
        peaks.tilt_rad = peaks.tilt_rad.max(d.tilt_rad);
        peaks.body_rate_radps = peaks.body_rate_radps.max(d.rates.norm());
        if d.f_z <= 0.0 {
            note(Demand::NegativeThrust, t, r.pos[2][2], -g);
            continue;
        }
        if d.tilt_rad > sc.limits.max_tilt_rad {
            note(Demand::Tilt, t, d.tilt_rad.to_degrees(), sc.limits.max_tilt_rad.to_degrees());
        }
        // The tighter of the actuators' and the rotors' collective thrust, noted once an instant.
        if let Some(max) = thrust_max.filter(|&max| d.thrust_n > max) {
            note(Demand::Thrust, t, d.thrust_n, max);
        }
        // The torques matter only against a limit: an actuator saturation or the rotors. Without
        // either (the design model's default) they are not computed.
        if torque_limits.is_none() && mixer.is_none() {
            continue;
        }
        // The angular acceleration from the snap; where that construction is degenerate, by a
        // central difference of the flatness rates, inside the flight only (after it a reference
        // may hold still: a jump nobody flies).
        let dw = flat_rate_derivative(&r, m, g).unwrap_or_else(|| {
            let (t_lo, t_hi) = ((t - h).max(0.0), (t + h).min(sc.duration_s));
            let (lo, hi) = (flat(&trajectory.reference(t_lo), m, g), flat(&trajectory.reference(t_hi), m, g));
            (hi.rates - lo.rates) / (t_hi - t_lo)
        });
        let torque = j * dw + d.rates.cross(&(j * d.rates));
        let cmd = command_from_wrench(d.thrust_n, torque, v.arm_m);
        if let Some([phi, theta, psi]) = torque_limits {
            let over = [(cmd.tau_phi_n.abs(), phi), (cmd.tau_theta_n.abs(), theta), (cmd.tau_psi_nm.abs(), psi)]
                .into_iter()
                .find_map(|(req, max)| max.filter(|&max| req > max).map(|max| (req, max)));
            if let Some((req, max)) = over {
                note(Demand::Torque, t, req, max);
            }
        }
        if let Some(mx) = &mixer {
            let f = mx.command_to_forces(&cmd);
            let speed = |x: f64| mx.speed_for_force(x);
            let (fmax, fmin) = (f.iter().copied().fold(f64::MIN, f64::max), f.iter().copied().fold(f64::MAX, f64::min));
            peaks.rotor_speed_radps = Some(peaks.rotor_speed_radps.unwrap_or(0.0).max(speed(fmax)));
            let rp = &sc.plant.rigid_body.rotor;
            if d.thrust_n > 4.0 * mx.max_force_n {
                // Beyond the rotors together: noted above as thrust, not per rotor.
            } else if fmax > mx.max_force_n || fmin < mx.min_force_n {
                let no_yaw = mx.command_to_forces(&crate::state::Command { tau_psi_nm: 0.0, ..cmd });
                let fits = no_yaw.iter().all(|x| (mx.min_force_n..=mx.max_force_n).contains(x));
                if fits {
                    // The yaw torque the rotors could give here with thrust and tilt kept.
                    let alloc = mx.forces_to_command(&mx.allocate(&cmd));
                    note(Demand::YawAuthority, t, cmd.tau_psi_nm.abs(), alloc.tau_psi_nm.abs());
                } else if fmax > mx.max_force_n {
                    note(Demand::RotorSpeedHigh, t, speed(fmax), max_speed_radps);
                } else {
                    let low = if fmin <= 0.0 { 0.0 } else { speed(fmin) };
                    note(Demand::RotorSpeedLow, t, low, rp.min_speed_radps);
                }
            }
        }
    }
    acc.sort_by_key(|s| s.demand);
    let start = start_check(sc, trajectory);
    Feasibility { shortfalls: acc, peaks, start, limits_known }
}

/// Quintic Hermite basis on [0, 1]: value 1 / slope 1 / curvature 1 at 0, all zero at 1.
fn hermite(tau: f64) -> [[f64; 3]; 3] {
    let (t2, t3, t4, t5) = (tau * tau, tau.powi(3), tau.powi(4), tau.powi(5));
    // [basis][derivative 0..2] for the position, velocity and acceleration gaps.
    [
        [
            1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5,
            -30.0 * t2 + 60.0 * t3 - 30.0 * t4,
            -60.0 * tau + 180.0 * t2 - 120.0 * t3,
        ],
        [
            tau - 6.0 * t3 + 8.0 * t4 - 3.0 * t5,
            1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
            -36.0 * tau + 96.0 * t2 - 60.0 * t3,
        ],
        [
            0.5 * t2 - 1.5 * t3 + 1.5 * t4 - 0.5 * t5,
            tau - 4.5 * t2 + 6.0 * t3 - 2.5 * t4,
            1.0 - 9.0 * tau + 18.0 * t2 - 10.0 * t3,
        ],
    ]
}

/// Does a join of `tj` seconds from `x0` onto the reference stay within the bounds?
fn join_fits(tj: f64, x0: &VehicleState, trajectory: &dyn Trajectory, m: f64, g: f64, max_thrust: f64) -> bool {
    let r0 = trajectory.reference(0.0);
    let e0: [f64; 3] = std::array::from_fn(|i| x0.position_m[i] - r0.pos[0][i]);
    let e1: [f64; 3] = std::array::from_fn(|i| x0.velocity_mps[i] - r0.pos[1][i]);
    let e2: [f64; 3] = std::array::from_fn(|i| -r0.pos[2][i]); // a vehicle at rest does not accelerate
    let steps = 200;
    (0..=steps).all(|k| {
        let t = tj * k as f64 / steps as f64;
        let b = hermite(t / tj);
        let r = trajectory.reference(t);
        let acc: Vector3<f64> = Vector3::from_fn(|i, _| {
            r.pos[2][i] + (e0[i] * b[0][2] + e1[i] * tj * b[1][2] + e2[i] * tj * tj * b[2][2]) / (tj * tj)
        });
        let f = m * (acc + Vector3::new(0.0, 0.0, g));
        let tilt = (f.z / f.norm().max(1e-12)).clamp(-1.0, 1.0).acos();
        f.z >= JOIN_MIN_THRUST * m * g && tilt <= JOIN_TILT_RAD && f.norm() <= max_thrust
    })
}

fn start_check(sc: &Scenario, trajectory: &dyn Trajectory) -> Start {
    let x0 = sc.initial_state(trajectory);
    let r0 = trajectory.reference(0.0);
    let norm = |a: [f64; 3], b: [f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    let position_gap_m = norm(x0.position_m, r0.pos[0]);
    let velocity_gap_mps = norm(x0.velocity_mps, r0.pos[1]);
    if position_gap_m <= sc.metrics.settling_tolerance_m && velocity_gap_mps <= 0.1 {
        return Start { position_gap_m, velocity_gap_mps, join_s: Some(0.0), ok: true };
    }
    let (m, g) = (sc.vehicle.mass_kg, sc.vehicle.gravity_mps2);
    let max_thrust = thrust_limit_n(sc).unwrap_or(f64::INFINITY);
    let join_s = (1..=200).map(|k| k as f64 * 0.05).find(|&tj| join_fits(tj, &x0, trajectory, m, g, max_thrust));
    Start { position_gap_m, velocity_gap_mps, join_s, ok: join_s.is_some_and(|t| t <= JOIN_MAX_S) }
}

impl std::fmt::Display for Feasibility {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = &self.peaks;
        write!(
            f,
            "reference needs at most: thrust {:.3} N, tilt {:.1} deg, body rate {:.2} rad/s",
            p.thrust_n,
            p.tilt_rad.to_degrees(),
            p.body_rate_radps
        )?;
        if let Some(w) = p.rotor_speed_radps {
            write!(f, ", rotor speed {w:.1} rad/s")?;
        }
        writeln!(f)?;
        writeln!(f, "compared with: {}", self.limits_known.join("; "))?;
        if self.shortfalls.is_empty() {
            writeln!(f, "reference: feasible")?;
        } else {
            writeln!(f, "reference: NOT feasible")?;
            for s in &self.shortfalls {
                writeln!(
                    f,
                    "  {}: from t = {:.2} s, {:.2} s in all; worst at t = {:.2} s: required {:.4}, available {:.4}",
                    s.demand.describe(),
                    s.first_t_s,
                    s.duration_s,
                    s.worst_t_s,
                    s.required,
                    s.available
                )?;
            }
        }
        let st = &self.start;
        match (st.ok, st.join_s) {
            (true, Some(0.0)) => write!(f, "start: on the reference"),
            (true, Some(t)) => write!(
                f,
                "start: {:.3} m and {:.3} m/s off the reference; it can join in {t:.2} s within {:.0} deg of tilt",
                st.position_gap_m,
                st.velocity_gap_mps,
                JOIN_TILT_RAD.to_degrees()
            ),
            (_, join) => write!(
                f,
                "start: FLAGGED: {:.3} m and {:.3} m/s off the reference; joining it within {:.0} deg of tilt and {:.0} % of the weight in thrust takes {}, more than {JOIN_MAX_S} s: the first seconds are the controller's transient, not tracking (start on the reference with initial = \"on_reference\", or start the reference where the vehicle is)",
                st.position_gap_m,
                st.velocity_gap_mps,
                JOIN_TILT_RAD.to_degrees(),
                JOIN_MIN_THRUST * 100.0,
                join.map_or("more than 10 s".to_string(), |t| format!("{t:.2} s"))
            ),
        }
    }
}

/// What a scenario's sensors cannot give its loop (`rotorlab check` and `run` print these):
/// a sensor read more slowly than the control rate (the controller then holds a stale reading
/// between its samples), position fixes too slow to bound the accelerometer's drift between them
/// (below 10 Hz), sensors fitted that no estimator reads.
pub fn sensing_warnings(sc: &Scenario) -> Vec<String> {
    let Some(sensors) = &sc.sensors else { return Vec::new() };
    let control_hz = 1.0 / sc.control_period_s;
    let mut out = Vec::new();
    for (key, rate) in sensors.rates_hz() {
        let fast_needed = key == "sensors.imu.rate_hz" || key == "sensors.rotor_speed.rate_hz";
        if fast_needed && rate < control_hz * (1.0 - 1e-9) {
            out.push(format!(
                "{key} = {rate} Hz is below the control rate ({control_hz} Hz): the controller reads each reading for {} samples",
                crate::sensors::every_samples(rate, sc.control_period_s)
            ));
        }
        if key == "sensors.position.rate_hz" && rate < 10.0 {
            out.push(format!(
                "{key} = {rate} Hz: between fixes the estimate rests on the accelerometer alone (a position loop such as PX4's runs at 50 Hz)"
            ));
        }
    }
    let estimates = sc.estimator.is_some_and(|e| e.estimates());
    if !estimates
        && (sensors.imu.is_some() || sensors.position.is_some() || sensors.baro.is_some() || sensors.mag.is_some())
    {
        out.push(
            "[sensors] without an estimator: the controller reads the true state and the sensors are only logged; set estimator.kind = \"ekf\" or \"mahony\" to fly on them".into(),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantKind;

    fn scenario(src_extra: &str) -> Scenario {
        let base = crate::scenario::PAPER_HELIX_TOML;
        let mut sc = Scenario::from_toml_str(base).unwrap();
        if !src_extra.is_empty() {
            sc = Scenario::from_toml_str(&format!("{base}\n{src_extra}")).unwrap();
        }
        sc
    }

    #[test]
    fn the_quintic_join_basis_matches_its_end_conditions() {
        let (a, b) = (hermite(0.0), hermite(1.0));
        for i in 0..3 {
            for d in 0..3 {
                assert!((a[i][d] - if i == d { 1.0 } else { 0.0 }).abs() < 1e-12, "{i} {d}");
                assert!(b[i][d].abs() < 1e-12, "{i} {d}");
            }
        }
    }

    #[test]
    fn the_papers_helix_passes_and_the_circle_from_the_ground_is_flagged() {
        let helix = scenario("");
        let tr = helix.build_trajectory().unwrap();
        let f = check(&helix, &tr);
        assert!(f.ok(), "{f}");
        let mut circle = helix.clone();
        circle.trajectory =
            crate::trajectory::TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 0.5, altitude_m: 1.0 };
        let tr = circle.build_trajectory().unwrap();
        let f = check(&circle, &tr);
        assert!(f.shortfalls.is_empty(), "{f}");
        assert!(!f.start.ok, "{f}");
        // Started on the reference, the circle passes.
        circle.initial = crate::scenario::Initial::OnReference;
        assert!(check(&circle, &tr).ok());
    }

    /// A field of `disturbance.actuation` left at 0 is no limit, as the flight reads it: a
    /// saturation of roll and pitch alone leaves the paper's helix feasible (its start included:
    /// the join had been searched under a thrust limit of 0), and each limit that is set and
    /// exceeded is flagged against its own value.
    #[test]
    fn actuator_limits_left_at_zero_are_no_limits() {
        use crate::disturbance::Actuation;
        let helix = scenario("");
        let tr = helix.build_trajectory().unwrap();
        let free = check(&helix, &tr);
        let mut sc = helix.clone();
        sc.disturbance.actuation = Some(Actuation { max_tau_phi_n: 2.0, max_tau_theta_n: 2.0, ..Actuation::default() });
        let f = check(&sc, &tr);
        assert!(f.ok(), "{f}");
        assert_eq!((f.peaks, f.start), (free.peaks, free.start));
        assert!(f.to_string().contains("actuator saturation: roll torque 2 N, pitch torque 2 N"), "{f}");
        sc.disturbance.actuation = Some(Actuation::default());
        assert!(check(&sc, &tr).ok());

        // A fast circle on the reference: 1 m at 3 rad/s (9 m/s^2 inward), a thrust limit below
        // what it needs and a roll torque limit below what turning into it needs.
        sc.initial = crate::scenario::Initial::OnReference;
        sc.trajectory =
            crate::trajectory::TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 3.0, altitude_m: 1.0 };
        let tr = sc.build_trajectory().unwrap();
        let weight = sc.vehicle.weight_n();
        sc.disturbance.actuation =
            Some(Actuation { max_thrust_n: 1.2 * weight, max_tau_phi_n: 1e-6, ..Actuation::default() });
        let f = check(&sc, &tr);
        let thrust = f.shortfalls.iter().find(|s| s.demand == Demand::Thrust).unwrap_or_else(|| panic!("{f}"));
        assert_eq!(thrust.available, 1.2 * weight);
        assert!((thrust.duration_s - sc.duration_s).abs() < 0.01, "{f}");
        let torque = f.shortfalls.iter().find(|s| s.demand == Demand::Torque).unwrap_or_else(|| panic!("{f}"));
        assert_eq!(torque.available, 1e-6);
        assert!(torque.required > 1e-6);
    }

    /// The rates' derivative from the snap is the central difference of the rates (h = 1e-4 s,
    /// error ~h^2) on every kind of reference: analytic paths, a heading along the velocity, a
    /// turning heading, a minimum-snap mission, and a tilt near 90 degrees.
    #[test]
    fn the_rates_derivative_from_the_snap_is_the_rates_difference() {
        use crate::trajectory::{TrajectoryConfig, YawConfig};
        let (m, g, h) = (0.65, 9.81, 1e-4);
        let mut cases: Vec<(String, crate::trajectory::BuiltTrajectory)> = Vec::new();
        for (cfg, yaw) in [
            (TrajectoryConfig::default(), None),
            (TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 3.0, altitude_m: 1.0 }, None),
            (
                TrajectoryConfig::FigureEight { amplitude_m: 1.5, angular_rate_radps: 1.2, altitude_m: 1.0 },
                Some(YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.3 }),
            ),
            (
                TrajectoryConfig::Lissajous {
                    amplitude_m: [1.0, 0.5, 0.2],
                    angular_rate_radps: [0.6, 1.1, 0.3],
                    phase_rad: [0.0, 0.4, 1.0],
                    center_m: [0.0, 0.0, 1.0],
                },
                Some(YawConfig::Rate { start_rad: 0.2, rate_radps: 0.8 }),
            ),
            // 9 m/s^2 sideways at 3.2 rad/s: 45 degrees of tilt and a fast turn.
            (TrajectoryConfig::Circle { radius_m: 0.88, angular_rate_radps: 3.2, altitude_m: 1.0 }, None),
        ] {
            cases.push((cfg.name().to_string(), cfg.build(yaw.as_ref(), 10.0).unwrap()));
        }
        let mission = TrajectoryConfig::Waypoints(crate::trajectory::min_snap::WaypointsConfig {
            points_m: vec![[0.0, 0.0, 1.0], [2.0, 1.0, 1.5], [3.0, -1.0, 1.0], [0.0, -2.0, 2.0]],
            times_s: Some(vec![0.0, 2.0, 4.0, 6.0]),
            mean_speed_mps: 1.0,
            max_speed_mps: None,
            max_accel_mps2: None,
            corridor_m: None,
        });
        cases.push(("waypoints".into(), mission.build(None, 6.0).unwrap()));
        for (name, tr) in &cases {
            for k in 1..60 {
                let t = k as f64 * 0.0973;
                let r = tr.reference(t);
                let exact = flat_rate_derivative(&r, m, g).unwrap_or_else(|| panic!("{name} t={t}: degenerate"));
                let (lo, hi) = (flat(&tr.reference(t - h), m, g), flat(&tr.reference(t + h), m, g));
                let diff = (hi.rates - lo.rates) / (2.0 * h);
                let scale = exact.norm().max(1.0);
                assert!((exact - diff).norm() < 1e-5 * scale, "{name} t={t}: {exact:?} vs {diff:?}");
            }
        }
    }

    #[test]
    fn a_fast_circle_exceeds_the_rotors_and_says_when_and_by_how_much() {
        let mut sc = scenario("");
        sc.plant.model = PlantKind::RigidBody;
        sc.initial = crate::scenario::Initial::OnReference;
        // 1 m at 5 rad/s: 25 m/s^2 of centripetal acceleration, 2.8 g of thrust.
        sc.trajectory =
            crate::trajectory::TrajectoryConfig::Circle { radius_m: 1.0, angular_rate_radps: 5.0, altitude_m: 1.0 };
        sc.plant.rigid_body.rotor.max_speed_radps = 600.0;
        let tr = sc.build_trajectory().unwrap();
        let f = check(&sc, &tr);
        let s = f.shortfalls.iter().find(|s| s.demand == Demand::Thrust).unwrap_or_else(|| panic!("{f}"));
        assert_eq!(s.first_t_s, 0.0);
        let weight = sc.vehicle.weight_n();
        let want = sc.vehicle.mass_kg * (25.0f64.powi(2) + 9.8f64.powi(2)).sqrt();
        assert!((s.required - want).abs() < 1e-6 * want, "{} vs {want}", s.required);
        assert!(s.available < 3.0 * weight);
        assert!(!f.ok());
    }

    /// The Crazyflie on a 1 m circle at 2 rad/s needs 1.08 of its weight: within its rotors'
    /// 2268.9 rad/s on a full battery, beyond what an empty one gives under hover load (about
    /// 1560 rad/s at 3.0 V less the sag); the check says so, with that speed as the limit.
    #[test]
    fn an_empty_battery_lowers_the_rotor_limit() {
        let src = "name = \"cf\"\nduration_s = 10.0\ncontrol_period_s = 0.001\ninitial = \"on_reference\"\n\
                   [metrics]\nsettle_time_s = 1.0\n[vehicle]\npreset = \"crazyflie\"\n[plant]\nmodel = \"rigid_body\"\n\
                   [trajectory]\nkind = \"circle\"\nradius_m = 1.0\nangular_rate_radps = 2.0\naltitude_m = 1.0\n";
        let plain = Scenario::from_toml_str(src).unwrap();
        let tr = plain.build_trajectory().unwrap();
        assert!(check(&plain, &tr).ok(), "{}", check(&plain, &tr));
        for (soc, ok) in [(1.0, true), (0.0, false)] {
            let sc = Scenario::from_toml_str(&format!(
                "{src}[plant.rigid_body.battery]\npack = \"crazyflie_250mah_1s\"\ninitial_soc = {soc:?}\n"
            ))
            .unwrap();
            let f = check(&sc, &tr);
            assert_eq!(f.ok(), ok, "soc {soc}: {f}");
            let top = sc.plant.rigid_body.available_max_speed_radps(&sc.vehicle);
            assert!(f.limits_known.iter().any(|l| l.contains(&format!("{top:.1} rad/s at full duty"))), "{f}");
            if !ok {
                let s = f.shortfalls.iter().find(|s| s.demand == Demand::RotorSpeedHigh || s.demand == Demand::Thrust);
                let s = s.unwrap_or_else(|| panic!("{f}"));
                assert!(s.available < 4.0 * 2.8799331e-8 * 1600.0 * 1600.0 || s.available < 1600.0, "{f}");
                assert!(top > 1500.0 && top < 1600.0, "{top}");
            }
        }
    }

    #[test]
    fn heading_along_a_fast_figure_eight_runs_out_of_yaw_authority() {
        let mut sc = scenario("");
        sc.plant.model = PlantKind::RigidBody;
        sc.initial = crate::scenario::Initial::OnReference;
        sc.trajectory = crate::trajectory::TrajectoryConfig::FigureEight {
            amplitude_m: 1.0,
            angular_rate_radps: 1.5,
            altitude_m: 1.0,
        };
        sc.yaw = Some(crate::trajectory::YawConfig::AlongVelocity { min_speed_mps: 0.1, offset_rad: 0.0 });
        let tr = sc.build_trajectory().unwrap();
        let f = check(&sc, &tr);
        let s = f.shortfalls.iter().find(|s| s.demand == Demand::YawAuthority).unwrap_or_else(|| panic!("{f}"));
        assert!(s.required > s.available, "{f}");
        // Without the heading, the same path is within the rotors.
        sc.yaw = None;
        let tr = sc.build_trajectory().unwrap();
        assert!(check(&sc, &tr).shortfalls.is_empty());
    }
}
