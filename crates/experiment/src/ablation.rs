//! The ablation campaign (`rotorlab ablate`): a battery's flights flown by the contenders with one
//! plant feature removed or changed at a time, and, per finding of the unchanged battery, which
//! features flip it. A finding is what a verdict says: contender A tracks better than B on the
//! common flights, A fails k flights, A holds a limit cycle, A is the best flier of a condition.

use crate::battery::{self, Battery, FlightRow, Verdict};
use crate::contenders::Contender;
use crate::RunError;
use rotorlab::plant::{Frame, PlantKind};
use rotorlab::Scenario;

/// One feature changed at a time.
#[derive(Debug, Clone, Copy)]
pub struct Feature {
    /// Short name, used in the variant battery's name and the report.
    pub name: &'static str,
    /// What the change is, for the report.
    pub what: &'static str,
    /// The change, applied to each flight's scenario.
    pub apply: fn(&mut Scenario),
}

/// The features, in report order.
pub fn features() -> Vec<Feature> {
    vec![
        Feature {
            name: "rotor_inertia_0",
            what: "rotor inertia 0 (no gyroscopic or spin-up torques)",
            apply: |s| s.plant.rigid_body.rotor.rotor_inertia_kgm2 = 0.0,
        },
        Feature {
            name: "motor_lag_1/10",
            what: "motor time constant a tenth of the vehicle's",
            apply: |s| s.plant.rigid_body.rotor.motor_time_constant_s *= 0.1,
        },
        Feature {
            name: "speed_limit_10x",
            what: "rotor speed limit ten times the vehicle's (saturation all but gone)",
            apply: |s| s.plant.rigid_body.rotor.max_speed_radps *= 10.0,
        },
        Feature { name: "drag_0", what: "no linear drag", apply: |s| s.plant.rigid_body.drag_coeffs_nspm = [0.0; 3] },
        Feature {
            name: "frame_swapped",
            what: "plus frame as X and X as plus (same arm)",
            apply: |s| {
                let f = &mut s.plant.rigid_body;
                f.frame = match f.frame {
                    Frame::Plus => Frame::X,
                    Frame::X => Frame::Plus,
                };
                f.rotor_offsets_m = None;
            },
        },
        Feature {
            name: "delay_5ms",
            what: "5 ms more sensing delay",
            apply: |s| {
                let mut sensing = s.disturbance.sensing.unwrap_or_default();
                sensing.delay_s += 0.005;
                s.disturbance.sensing = Some(sensing);
            },
        },
        Feature {
            name: "design_model",
            what: "the paper's design model instead of the rigid body (no rotors)",
            apply: |s| s.plant.model = PlantKind::Paper,
        },
    ]
}

/// `battery` with `feature` applied to every flight (name `<battery>+<feature>`, its own
/// fingerprint).
pub fn variant(b: &Battery, feature: &Feature) -> Result<Battery, RunError> {
    let mut v = b.clone();
    v.name = format!("{}+{}", b.name, feature.name);
    let mut text = format!("{}|{}", b.fingerprint, feature.name);
    for c in &mut v.conditions {
        for sc in &mut c.flights {
            (feature.apply)(sc);
            sc.validate().map_err(|e| RunError::Input(format!("{} with {}: {e}", c.name, feature.name)))?;
            text.push_str(&toml::to_string(sc).unwrap_or_default());
        }
    }
    v.fingerprint = crate::fs::fingerprint(&text);
    Ok(v)
}

/// A finding of the unchanged battery, and what each feature does to it.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// The finding in words.
    pub text: String,
    /// Per feature (in `features()` order): whether the finding still holds, and the variant's
    /// value in the finding's words.
    pub under: Vec<(bool, String)>,
}

impl Finding {
    /// The features that flip it.
    pub fn flipped_by<'a>(&self, features: &'a [Feature]) -> Vec<&'a str> {
        features.iter().zip(&self.under).filter(|(_, u)| !u.0).map(|(f, _)| f.name).collect()
    }
}

/// The campaign's result: the baseline and each variant's verdict, and the findings.
#[derive(Debug, Clone)]
pub struct Ablation {
    /// The unchanged battery.
    pub battery: Battery,
    /// The features, in `features()` order.
    pub features: Vec<Feature>,
    /// The unchanged battery first, then one per feature.
    pub verdicts: Vec<Verdict>,
    /// What the unchanged battery's verdict says, and which features flip it.
    pub findings: Vec<Finding>,
}

/// How many flights `run` flies.
pub fn flight_count(b: &Battery, contenders: &[Contender]) -> usize {
    (1 + features().len()) * battery::run::flight_count(b, contenders)
}

/// A tracking order counts when the larger RMSE is at least this factor of the smaller (closer
/// orders are noise for a finding).
pub const MARGIN: f64 = 1.2;

/// Flies the battery and every variant with every contender.
pub fn run(b: &Battery, contenders: &[Contender], each: impl Fn(&str) + Sync) -> Result<Ablation, RunError> {
    let features = features();
    let labels: Vec<String> = contenders.iter().map(|c| c.label.clone()).collect();
    let mut batteries = vec![b.clone()];
    for f in &features {
        batteries.push(variant(b, f)?);
    }
    let mut verdicts = Vec::new();
    let mut all_rows: Vec<Vec<FlightRow>> = Vec::new();
    for v in &batteries {
        let rows = battery::fly(v, contenders, &each)?;
        verdicts.push(battery::verdict(v, &labels, &rows));
        all_rows.push(rows);
    }
    let findings = findings(b, &labels, &verdicts);
    Ok(Ablation { battery: b.clone(), features, verdicts, findings })
}

/// The baseline's findings, each checked under every variant.
pub fn findings(b: &Battery, labels: &[String], verdicts: &[Verdict]) -> Vec<Finding> {
    let base = &verdicts[0];
    let variants = &verdicts[1..];
    let mut out = Vec::new();
    let st = |v: &Verdict, l: &str| v.standings.iter().find(|s| s.contender == l).cloned();
    // Tracking orders on the common flights.
    for a in labels {
        for bl in labels {
            let (Some(x), Some(y)) = (st(base, a), st(base, bl)) else { continue };
            if !(x.rmse_m.is_finite() && y.rmse_m.is_finite() && x.rmse_m * MARGIN <= y.rmse_m) {
                continue;
            }
            let under = variants
                .iter()
                .map(|v| match (st(v, a), st(v, bl)) {
                    (Some(x), Some(y)) if x.rmse_m.is_finite() && y.rmse_m.is_finite() => {
                        (x.rmse_m < y.rmse_m, format!("{:.3} vs {:.3} m", x.rmse_m, y.rmse_m))
                    }
                    _ => (false, "no common flight".into()),
                })
                .collect();
            out.push(Finding {
                text: format!(
                    "{a} tracks better than {bl} ({:.3} vs {:.3} m RMSE on the common flights)",
                    x.rmse_m, y.rmse_m
                ),
                under,
            });
        }
    }
    // Failures and limit cycles, per contender: whether the count is above zero, under each variant.
    type Count = fn(&crate::battery::Standing) -> (usize, usize);
    let counts: [(Count, &str, &str, &str); 2] = [
        (|s| (s.failures, s.flights), "fails", "flies every flight", "fail"),
        (|s| (s.limit_cycles, s.flown), "holds a limit cycle", "holds no limit cycle", "flown"),
    ];
    for a in labels {
        let Some(x) = st(base, a) else { continue };
        for (count, yes, no, of) in counts {
            let (k, n) = count(&x);
            out.push(Finding {
                text: if k > 0 { format!("{a} {yes} ({k} of {n} flights)") } else { format!("{a} {no}") },
                under: variants
                    .iter()
                    .map(|v| {
                        let (k2, n2) = st(v, a).map_or((0, 0), |y| count(&y));
                        ((k2 > 0) == (k > 0), format!("{k2} of {n2} {of}"))
                    })
                    .collect(),
            });
        }
    }
    // The best flier of each condition (lowest mean RMSE among those that flew all its flights).
    let best = |v: &Verdict, c: usize| -> Option<(String, f64)> {
        v.cells
            .iter()
            .filter(|x| x.condition == c && x.flown == x.flights && x.rmse_m.is_finite())
            .min_by(|p, q| p.rmse_m.total_cmp(&q.rmse_m))
            .map(|x| (x.contender.clone(), x.rmse_m))
    };
    for (c, cond) in b.conditions.iter().enumerate() {
        let Some((who, e)) = best(base, c) else { continue };
        out.push(Finding {
            text: format!("{who} is the best flier of {} ({:.1} mm)", cond.name, 1000.0 * e),
            under: variants
                .iter()
                .map(|v| match best(v, c) {
                    Some((w, e)) => (w == who, format!("{w} ({:.1} mm)", 1000.0 * e)),
                    None => (false, "nobody flies it whole".into()),
                })
                .collect(),
        });
    }
    out
}
