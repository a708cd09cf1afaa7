//! The robustness campaign: the paper's helix flown by BSC, BSC-sat and FBSC on the rigid body
//! under each unmodelled factor alone, at a few severities.

use crate::contenders::Contender;
use crate::RunError;
use rotorlab::control::SwitchingConfig;
use rotorlab::disturbance::*;
use rotorlab::estimator::{EkfConfig, EstimatorConfig, MahonyConfig};
use rotorlab::metrics::Metrics;
use rotorlab::scenario::{PlantKind, Scenario};
use rotorlab::sensors::{ImuConfig, ImuPreset, PositionPreset, PositionSensorConfig, SensorsConfig};
use rotorlab::sim::Outcome;

/// One factor at one severity.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustnessCase {
    /// The factor, in words (`"Dryden turbulence"`).
    pub factor: &'static str,
    /// Its severity, in words.
    pub severity: String,
    /// The disturbance this case flies.
    pub disturbance: Disturbance,
    /// FBSC's low-pass on s', s (0: the paper's FBSC as we read it).
    pub fbsc_rate_filter_s: f64,
    /// The vehicle's sensors and estimator, where the case flies on them (`[sensors]`,
    /// `[estimator]`); `None`: the controller reads the truth.
    pub avionics: Option<(SensorsConfig, EstimatorConfig)>,
    /// What the case changes beyond the disturbance (the plant's battery, ground effect or rotor
    /// drag, and the path they are flown on), if anything.
    pub edit: Option<PlantEdit>,
    /// The path flown ("helix": the paper's; the battery's axis of the case).
    pub path: &'static str,
}

/// Time the step-like factors (payload, rotor loss, gust) start, s.
pub const EVENT_S: f64 = 30.0;

/// The cases, in a fixed order.
pub fn cases() -> Vec<RobustnessCase> {
    let mut v = vec![RobustnessCase {
        factor: "none",
        severity: "-".into(),
        disturbance: Disturbance::none(),
        fbsc_rate_filter_s: 0.0,
        avionics: None,
        edit: None,
        path: "helix",
    }];
    let with = |f: &dyn Fn(&mut Disturbance)| {
        let mut d = Disturbance { seed: 1, ..Disturbance::none() };
        f(&mut d);
        d
    };
    for s in [2.0, 5.0, 8.0] {
        v.push(RobustnessCase {
            factor: "wind (constant, +x)",
            severity: format!("{s} m/s"),
            disturbance: with(&|d| {
                d.wind.push(WindConfig::Constant { velocity_mps: [s, 0.0, 0.0], start_s: 0.0, end_s: None })
            }),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    for s in [2.0, 5.0, 8.0] {
        v.push(RobustnessCase {
            factor: "Dryden turbulence",
            severity: format!("W20 = mean = {s} m/s"),
            disturbance: with(&|d| {
                d.wind.push(WindConfig::Dryden { mean_mps: [s, 0.0, 0.0], w20_mps: s, altitude_m: 10.0, start_s: 0.0 })
            }),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    v.push(RobustnessCase {
        factor: "gust (1 - cos, +y)",
        severity: format!("5 m/s over 2 s at {EVENT_S} s"),
        disturbance: with(&|d| {
            d.wind.push(WindConfig::Gust { peak_mps: [0.0, 5.0, 0.0], start_s: EVENT_S, length_s: 2.0 })
        }),
        fbsc_rate_filter_s: 0.0,
        avionics: None,
        edit: None,
        path: "helix",
    });
    for f in [0.2, 0.5] {
        v.push(RobustnessCase {
            factor: "payload pick-up",
            severity: format!("+{:.0}% mass and inertia at {EVENT_S} s", f * 100.0),
            disturbance: with(&|d| {
                d.payload.push(PayloadChange {
                    time_s: EVENT_S,
                    mass_fraction: f,
                    inertia_fraction: None,
                    com_offset_m: [0.0; 3],
                })
            }),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    v.push(RobustnessCase {
        factor: "payload pick-up",
        severity: format!("+20% with a 2 cm CoM offset at {EVENT_S} s"),
        disturbance: with(&|d| {
            d.payload.push(PayloadChange {
                time_s: EVENT_S,
                mass_fraction: 0.2,
                inertia_fraction: None,
                com_offset_m: [0.02, 0.0, 0.0],
            })
        }),
        fbsc_rate_filter_s: 0.0,
        avionics: None,
        edit: None,
        path: "helix",
    });
    for l in [0.1, 0.25, 0.4] {
        v.push(RobustnessCase {
            factor: "rotor 1 loss of effectiveness",
            severity: format!("{:.0}% at {EVENT_S} s", l * 100.0),
            disturbance: with(&|d| d.rotor_loss.push(RotorLoss { rotor: 1, effectiveness: 1.0 - l, time_s: EVENT_S })),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    for f in [-0.2, 0.2] {
        v.push(RobustnessCase {
            factor: "parametric mismatch",
            severity: format!("controller's mass and inertias {:+.0}%", f * 100.0),
            disturbance: with(&|d| {
                d.mismatch = Some(Mismatch { mass_fraction: f, inertia_fraction: f, arm_fraction: 0.0 })
            }),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    // FBSC with a 20 ms low-pass on s' under the first noise level: the fix for its noise sensitivity.
    v.push(RobustnessCase {
        factor: "sensing, FBSC with a 20 ms filter on s'",
        severity: "noise 0.01 m, 0.005 rad, 0.01 rad/s; delay 0 ms".into(),
        disturbance: Disturbance { seed: 1, sensing: Some(Sensing::white_noise(0.01, 0.005)), ..Disturbance::none() },
        fbsc_rate_filter_s: 0.02,
        avionics: None,
        edit: None,
        path: "helix",
    });
    for (p, a, delay) in [(0.01, 0.005, 0.0), (0.02, 0.01, 0.02)] {
        v.push(RobustnessCase {
            factor: "sensing",
            severity: format!("noise {p} m, {a} rad, {} rad/s; delay {} ms", 2.0 * a, delay * 1000.0),
            disturbance: with(&|d| d.sensing = Some(Sensing { delay_s: delay, ..Sensing::white_noise(p, a) })),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    let w = rotorlab::vehicle::VehicleParams::default().weight_n();
    for (label, a) in [
        ("thrust <= 2 m g", Actuation { max_thrust_n: 2.0 * w, ..Actuation::default() }),
        ("thrust <= 1.5 m g", Actuation { max_thrust_n: 1.5 * w, ..Actuation::default() }),
        (
            "abs(tau_phi), abs(tau_theta) <= 2 N",
            Actuation { max_tau_phi_n: 2.0, max_tau_theta_n: 2.0, ..Actuation::default() },
        ),
        (
            "abs(tau_psi) <= 0.1 N m (the rotors yaw authority at hover)",
            Actuation { max_tau_psi_nm: 0.1, ..Actuation::default() },
        ),
    ] {
        v.push(RobustnessCase {
            factor: "actuation limits",
            severity: label.to_string(),
            disturbance: with(&|d| d.actuation = Some(a)),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: None,
            path: "helix",
        });
    }
    // The vehicle on its own sensors: a BMI088 (the Crazyflie 2.1's IMU) at the control rate and
    // motion capture at 100 Hz with 5 ms latency, through each estimator; then the EKF under
    // Dryden turbulence and a rotor's loss together (docs/scenario.md#sensors).
    let mocap = SensorsConfig {
        imu: Some(ImuConfig { preset: Some(ImuPreset::Bmi088), ..ImuConfig::default() }),
        position: Some(PositionSensorConfig { preset: Some(PositionPreset::Mocap), ..Default::default() }),
        ..SensorsConfig::default()
    };
    for (est, label) in [
        (EstimatorConfig::Ekf(EkfConfig::default()), "EKF"),
        (EstimatorConfig::Mahony(MahonyConfig::default()), "Mahony"),
    ] {
        v.push(RobustnessCase {
            factor: "estimator in the loop",
            severity: format!("BMI088 + motion capture (100 Hz, 5 ms), {label}"),
            disturbance: with(&|_| {}),
            fbsc_rate_filter_s: 0.0,
            avionics: Some((mocap, est)),
            edit: None,
            path: "helix",
        });
    }
    v.push(RobustnessCase {
        factor: "estimator in the loop, combined",
        severity: format!("EKF on BMI088 + motion capture, Dryden W20 = mean = 5 m/s, rotor 1 -25% at {EVENT_S} s"),
        disturbance: with(&|d| {
            d.wind.push(WindConfig::Dryden { mean_mps: [5.0, 0.0, 0.0], w20_mps: 5.0, altitude_m: 10.0, start_s: 0.0 });
            d.rotor_loss.push(RotorLoss { rotor: 1, effectiveness: 0.75, time_s: EVENT_S });
        }),
        fbsc_rate_filter_s: 0.0,
        avionics: Some((mocap, EstimatorConfig::Ekf(EkfConfig::default()))),
        edit: None,
        path: "helix",
    });
    // The plant's own effects (issue 37): a battery at full and 20 % charge on the helix; a low
    // hover without and with ground effect; a fast figure eight without and with rotor drag. Each
    // pair differs in the effect alone.
    let plant_cases = [
        ("battery", "3S 2.2 A h at 100 % charge", PlantEdit::Battery { soc: 1.0 }, "helix"),
        ("battery", "3S 2.2 A h at 20 % charge", PlantEdit::Battery { soc: 0.2 }, "helix"),
        ("ground effect", "low hover at 0.12 m, without", PlantEdit::LowHover { ground_effect: false }, "hover_0.12m"),
        (
            "ground effect",
            "low hover at 0.12 m, Cheeseman-Bennett",
            PlantEdit::LowHover { ground_effect: true },
            "hover_0.12m",
        ),
        (
            "rotor drag",
            "fast figure eight (4.2 m/s), without",
            PlantEdit::FastEight { rotor_drag: false },
            "figure_eight_3m",
        ),
        (
            "rotor drag",
            "fast figure eight (4.2 m/s), RotorPy's Hummingbird k_d, k_z",
            PlantEdit::FastEight { rotor_drag: true },
            "figure_eight_3m",
        ),
    ];
    for (factor, severity, edit, path) in plant_cases {
        v.push(RobustnessCase {
            factor,
            severity: severity.into(),
            disturbance: Disturbance::none(),
            fbsc_rate_filter_s: 0.0,
            avionics: None,
            edit: Some(edit),
            path,
        });
    }
    v.push(RobustnessCase {
        factor: "the paper's sine",
        severity: "1.5 sin t on z, phi, theta, psi".into(),
        disturbance: Disturbance::paper(),
        fbsc_rate_filter_s: 0.0,
        avionics: None,
        edit: None,
        path: "helix",
    });
    v
}

/// A case's change of the plant and path (issue 37's effects), as data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlantEdit {
    /// A 0.8 kg quadrotor's power train (rotorlab's choice, the F450 class): a 3S 2.2 A h LiPo
    /// (10 mOhm a cell), 920 Kv motors of 0.1 Ohm, ESCs of 90 % on 11-bit DShot, no voltage
    /// compensation (PX4's MC_BAT_SCALE_EN default): top speed 1051 rad/s full, 966 at 20 %,
    /// against the rotors' 1000 and a hover at 422; at charge `soc`.
    Battery {
        /// Initial state of charge.
        soc: f64,
    },
    /// A hover at hub height 0.12 m = 0.94 rotor radii (Cheeseman-Bennett: 1.076 x thrust),
    /// started on it, with or without ground effect.
    LowHover {
        /// Ground effect on.
        ground_effect: bool,
    },
    /// A 3 m figure eight at 1 rad/s (up to 4.2 m/s) at 2 m, started on it, with or without
    /// RotorPy's Hummingbird rotor drag (k_d 1.19e-4, k_z 2.32e-4, no flapping).
    FastEight {
        /// Rotor drag on.
        rotor_drag: bool,
    },
}

impl PlantEdit {
    /// The change applied to a case's scenario.
    pub fn apply(self, sc: &mut Scenario) {
        use rotorlab::scenario::Initial;
        use rotorlab::trajectory::TrajectoryConfig;
        match self {
            PlantEdit::Battery { soc } => {
                sc.plant.rigid_body.battery = Some(rotorlab::plant::BatteryParams {
                    cells: 3,
                    capacity_ah: 2.2,
                    initial_soc: soc,
                    r0_ohm: 0.01,
                    kv_rpm_per_v: 920.0,
                    motor_resistance_ohm: 0.1,
                    esc_efficiency: 0.9,
                    esc_bits: 11,
                    ..Default::default()
                });
            }
            PlantEdit::LowHover { ground_effect } => {
                sc.trajectory = TrajectoryConfig::Hover { position_m: [0.0, 0.0, 0.12], yaw_rad: 0.0 };
                sc.initial = Initial::OnReference;
                if ground_effect {
                    sc.plant.rigid_body.ground_effect = Some(rotorlab::plant::GroundEffect::default());
                }
            }
            PlantEdit::FastEight { rotor_drag } => {
                sc.trajectory =
                    TrajectoryConfig::FigureEight { amplitude_m: 3.0, angular_rate_radps: 1.0, altitude_m: 2.0 };
                sc.initial = Initial::OnReference;
                if rotor_drag {
                    sc.plant.rigid_body.rotor_drag =
                        Some(rotorlab::plant::RotorDrag { k_d: 1.19e-4, k_z: 2.32e-4, k_flap: 0.0 });
                }
            }
        }
    }
}

/// One flight of the campaign.
#[derive(Debug, Clone)]
pub struct RobustnessResult {
    /// Index into the campaign's cases.
    pub case: usize,
    /// The contender's label.
    pub controller: String,
    /// How the flight ended.
    pub outcome: Outcome,
    /// The flight's metrics.
    pub metrics: Metrics,
    /// Tilt, rotor saturation and acceleration, limit cycle (`rotorlab::vitals`).
    pub vitals: rotorlab::vitals::Vitals,
}

/// The scenario of a case: the paper's helix on the rigid body at 1 ms.
pub fn scenario(case: &RobustnessCase, c: &Contender, duration_s: f64) -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.name = format!("robustness-{}-{}", case.factor, c.label);
    sc.plant.model = PlantKind::RigidBody;
    sc.duration_s = duration_s;
    sc.disturbance = case.disturbance.clone();
    if let Some((sensors, estimator)) = case.avionics {
        (sc.sensors, sc.estimator) = (Some(sensors), Some(estimator));
    }
    if let Some(edit) = case.edit {
        edit.apply(&mut sc);
    }
    sc.controller = c.config(sc.control_period_s);
    if let Some(SwitchingConfig::Fuzzy { rate_filter_s, .. }) =
        sc.controller.as_backstepping_mut().map(|b| &mut b.switching)
    {
        *rate_filter_s = case.fbsc_rate_filter_s;
    }
    sc
}

/// Flies every case with every contender on all cores; results in case order, contenders in
/// their order within a case.
pub fn run_all(
    duration_s: f64,
    contenders: &[Contender],
    each: impl Fn(&RobustnessResult) + Sync,
) -> Result<(Vec<RobustnessCase>, Vec<RobustnessResult>), RunError> {
    let cs = cases();
    // Every (contender, case); those on one path side by side in lanes whatever their contender
    // (`crate::flights`).
    let jobs: Vec<(usize, usize)> = (0..contenders.len()).flat_map(|c| (0..cs.len()).map(move |i| (c, i))).collect();
    // Logged at the full rate for the vitals, each log dropped as soon as it is read.
    let scs: Vec<Scenario> = jobs
        .iter()
        .map(|&(ci, i)| {
            let mut sc = scenario(&cs[i], &contenders[ci], duration_s);
            sc.output.log_every = 1;
            sc
        })
        .collect();
    let mut res = crate::flights::fly_each(&scs, rotorlab::Logging::Scenario, |k, r| {
        let (ci, i) = jobs[k];
        let sc = &scs[k];
        let cfg = rotorlab::vitals::VitalsConfig::new(sc.metrics.settle_time_s, sc.plant.rotor_speed_range_radps());
        let rr = RobustnessResult {
            case: i,
            controller: contenders[ci].label.clone(),
            outcome: r.flight.outcome,
            metrics: r.metrics,
            vitals: rotorlab::vitals::assess(&r.flight.log, &cfg),
        };
        each(&rr);
        Ok((i, ci, rr))
    })?;
    // Case order, contenders in their order within a case.
    res.sort_by_key(|&(i, ci, _)| (i, ci));
    Ok((cs, res.into_iter().map(|(_, _, r)| r).collect()))
}

/// The campaign as a battery (one condition per case, one flight each) and its rows, for
/// `battery::verdict`: failures with their interval, limit cycles, effort, the Pareto front and
/// the weightings across the cases.
pub fn as_battery(
    cases: &[RobustnessCase],
    results: &[RobustnessResult],
    contenders: &[Contender],
    duration_s: f64,
) -> (crate::battery::Battery, Vec<crate::battery::FlightRow>) {
    let conditions: Vec<crate::battery::Condition> = cases
        .iter()
        .map(|c| crate::battery::Condition {
            name: format!("{} {}", c.factor, c.severity),
            axes: [
                c.path.into(),
                if c.path == "helix" { "offset_x_1m" } else { "on_reference" }.into(),
                c.factor.to_string(),
                "paper".into(),
            ],
            flights: contenders.first().map(|k| vec![scenario(c, k, duration_s)]).unwrap_or_default(),
        })
        .collect();
    let text = format!("robustness|{duration_s}|{:?}", cases);
    let battery = crate::battery::Battery {
        name: "robustness".into(),
        version: 1,
        description: format!("each unmodelled factor alone on the paper's helix, rigid body, 1 ms, {duration_s} s"),
        conditions,
        fingerprint: crate::fs::fingerprint(&text),
    };
    let mut rows = Vec::new();
    for k in contenders {
        for (i, _) in cases.iter().enumerate() {
            if let Some(r) = results.iter().find(|r| r.case == i && r.controller == k.label) {
                rows.push(crate::battery::FlightRow {
                    contender: k.label.clone(),
                    condition: i,
                    flight: 0,
                    outcome: r.outcome,
                    metrics: r.metrics.clone(),
                    vitals: r.vitals,
                });
            }
        }
    }
    (battery, rows)
}
