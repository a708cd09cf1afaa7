//! Comparison figures of the paper matrix (the paper's figures 4-15 and more): BSC, BSC-sat and
//! FBSC overlaid, nominal beside disturbed, and bar charts of IAE and chattering.

use super::flight;
use super::plot::{Body, Figure, Panel, PALETTE};
use rotorlab::experiment::paper::{self, CaseResult, PaperCase, PaperController};
use rotorlab::scenario::PlantKind;
use rotorlab::sim::FlightLog;
use std::collections::HashMap;

fn interleave(left: Figure, right: Figure, title: String) -> Figure {
    let mut panels = Vec::new();
    for (mut a, mut b) in left.panels.into_iter().zip(right.panels) {
        a.title = format!("{}, nominal", a.title);
        b.title = format!("{}, disturbed", b.title);
        panels.push(a);
        panels.push(b);
    }
    Figure::new(title, 2, panels)
}

fn plant_name(p: PlantKind) -> &'static str {
    match p {
        PlantKind::Paper => "design model",
        PlantKind::RigidBody => "rigid body",
    }
}

/// (stem, figure) for every comparison of the matrix, from decimated logs keyed by case id.
pub fn all(results: &[CaseResult], logs: &HashMap<String, FlightLog>) -> Vec<(String, Figure)> {
    let mut figs = Vec::new();
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        for traj in ["helix", "circle"] {
            for period in [0.001f64, 0.01] {
                let runs_for = |disturbed: bool| -> Vec<(&'static str, &FlightLog)> {
                    PaperController::ALL
                        .iter()
                        .filter_map(|c| {
                            let id = PaperCase {
                                plant,
                                trajectory: traj,
                                disturbed,
                                control_period_s: period,
                                controller: *c,
                            }
                            .id();
                            logs.get(&id).map(|l| (c.name(), l))
                        })
                        .collect()
                };
                let (nom, dist) = (runs_for(false), runs_for(true));
                if nom.is_empty() || dist.is_empty() {
                    continue;
                }
                let tag = format!(
                    "{}-{traj}-{}ms",
                    if plant == PlantKind::Paper { "paper" } else { "rigid" },
                    (period * 1000.0).round()
                );
                let what = format!("{} {traj}, {} ms", plant_name(plant), (period * 1000.0).round());
                let mut path =
                    flight::path_figure(&format!("{what}: path, nominal (top) and disturbed (bottom)"), &nom);
                path.panels.extend(flight::path_figure("", &dist).panels);
                path.height = 60 + 2 * 300;
                figs.push((format!("cmp-{tag}-path"), path));
                figs.push((
                    format!("cmp-{tag}-positions"),
                    interleave(
                        flight::positions("", &nom),
                        flight::positions("", &dist),
                        format!("{what}: position and velocity"),
                    ),
                ));
                figs.push((
                    format!("cmp-{tag}-errors"),
                    interleave(flight::errors("", &nom), flight::errors("", &dist), format!("{what}: tracking errors")),
                ));
                figs.push((
                    format!("cmp-{tag}-attitude"),
                    interleave(flight::attitude("", &nom), flight::attitude("", &dist), format!("{what}: attitude")),
                ));
                figs.push((
                    format!("cmp-{tag}-inputs"),
                    interleave(flight::inputs("", &nom), flight::inputs("", &dist), format!("{what}: control inputs")),
                ));
            }
        }
    }
    figs.push((
        "bars-iae".into(),
        bars(results, "IAE of x + y + z over the whole flight (diverged runs omitted)", "IAE (m s)", |r| {
            paper::iae_xyz(&r.metrics, false)
        }),
    ));
    figs.push((
        "bars-chattering".into(),
        bars(
            results,
            "chattering: log10 of the total variation per second summed over the four inputs",
            "log10 TV/s",
            |r| {
                rotorlab::metrics::INPUTS
                    .iter()
                    .map(|i| r.metrics.inputs[*i].total_variation_per_s)
                    .sum::<f64>()
                    .max(1e-12)
                    .log10()
            },
        ),
    ));
    figs
}

fn bars(results: &[CaseResult], title: &str, ylabel: &str, value: impl Fn(&CaseResult) -> f64) -> Figure {
    let mut panels = Vec::new();
    for plant in [PlantKind::Paper, PlantKind::RigidBody] {
        let mut groups = Vec::new();
        let mut cells = Vec::new();
        for traj in ["helix", "circle"] {
            for period in [0.001f64, 0.01] {
                for disturbed in [false, true] {
                    groups.push(format!(
                        "{traj} {}ms{}",
                        (period * 1000.0).round(),
                        if disturbed { " dist" } else { "" }
                    ));
                    cells.push((traj, period, disturbed));
                }
            }
        }
        let bars = PaperController::ALL
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let vals = cells
                    .iter()
                    .map(|(traj, period, disturbed)| {
                        results
                            .iter()
                            .find(|r| {
                                r.case.plant == plant
                                    && r.case.trajectory == *traj
                                    && r.case.control_period_s == *period
                                    && r.case.disturbed == *disturbed
                                    && r.case.controller == *c
                            })
                            .filter(|r| !r.outcome.diverged())
                            .map(&value)
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                (c.name().to_string(), PALETTE[k], vals)
            })
            .collect();
        panels.push(Panel {
            title: plant_name(plant).to_string(),
            xlabel: "cell".into(),
            ylabel: ylabel.into(),
            body: Body::Bars { groups, bars },
        });
    }
    let mut f = Figure::new(title, 1, panels);
    f.width = 1100;
    f
}
