//! Comparison figures of the paper matrix (the paper's figures 4-15 and more): BSC, BSC-sat and
//! FBSC overlaid, nominal beside disturbed, and bar charts of IAE and chattering.

use super::flight;
use super::plot::{Figure, Panel};
use rotorlab::sim::FlightLog;
use rotorlab_experiment::paper::{
    self, plant_tag, plant_title, CaseResult, PaperCase, PaperController, DISTURBED, PERIODS_S, PLANTS, TRAJECTORIES,
};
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

/// (stem, figure) for every comparison of the matrix, from decimated logs keyed by case id;
/// `points` per plotted series.
pub fn all(
    results: &[CaseResult],
    logs: &HashMap<String, FlightLog>,
    inputs: &HashMap<String, flight::InputEnvelope>,
    points: usize,
) -> Vec<(String, Figure)> {
    let mut figs = Vec::new();
    for plant in PLANTS {
        for trajectory in TRAJECTORIES {
            for period in PERIODS_S {
                let runs_for = |disturbed: bool| -> Vec<(&'static str, &FlightLog)> {
                    PaperController::ALL
                        .iter()
                        .filter_map(|c| {
                            let id =
                                PaperCase { plant, trajectory, disturbed, control_period_s: period, controller: *c }
                                    .id();
                            logs.get(&id).map(|l| (c.name(), l))
                        })
                        .collect()
                };
                let traj = trajectory.name();
                let (nom, dist) = (runs_for(false), runs_for(true));
                if nom.is_empty() || dist.is_empty() {
                    continue;
                }
                // The reference from the trajectory over the whole flight (not from a run).
                let case = PaperCase {
                    plant,
                    trajectory,
                    disturbed: false,
                    control_period_s: period,
                    controller: PaperController::Bsc,
                };
                let Some(sc) = results.iter().find(|r| r.case == case).map(|r| &r.scenario) else { continue };
                let Ok(tr) = sc.build_trajectory() else { continue };
                let dt = nom.first().map_or(0.01, |(_, l)| l.control_period_s * paper::log_every(period) as f64);
                let reference = flight::reference_log(&tr, sc.duration_s, dt.max(sc.duration_s / 20_000.0));
                let reference = &reference;
                let tag = format!("{}-{traj}-{}ms", plant_tag(plant), (period * 1000.0).round());
                let what = format!("{} {traj}, {} ms", plant_title(plant), (period * 1000.0).round());
                let mut path = flight::path_figure(
                    &format!("{what}: path, nominal (top) and disturbed (bottom)"),
                    &nom,
                    reference,
                    &[],
                    points,
                );
                path.panels.extend(flight::path_figure("", &dist, reference, &[], points).panels);
                path.height = 60 + 2 * 300;
                figs.push((format!("cmp-{tag}-path"), path));
                figs.push((
                    format!("cmp-{tag}-positions"),
                    interleave(
                        flight::positions("", &nom, reference, points),
                        flight::positions("", &dist, reference, points),
                        format!("{what}: position and velocity"),
                    ),
                ));
                figs.push((
                    format!("cmp-{tag}-errors"),
                    interleave(
                        flight::errors("", &nom, reference, points),
                        flight::errors("", &dist, reference, points),
                        format!("{what}: tracking errors"),
                    ),
                ));
                figs.push((
                    format!("cmp-{tag}-differences"),
                    interleave(
                        flight::differences("", &nom, points),
                        flight::differences("", &dist, points),
                        format!("{what}: tracking error of each controller minus BSC's"),
                    ),
                ));
                figs.push((
                    format!("cmp-{tag}-attitude"),
                    interleave(
                        flight::attitude("", &nom, reference, points),
                        flight::attitude("", &dist, reference, points),
                        format!("{what}: attitude"),
                    ),
                ));
                figs.push((format!("cmp-{tag}-inputs"), {
                    // From the full-rate envelopes where they were kept (no aliasing of
                    // chattering), else from the thinned logs.
                    let env_for = |disturbed: bool| -> Vec<(&'static str, &flight::InputEnvelope)> {
                        PaperController::ALL
                            .iter()
                            .filter_map(|c| {
                                let id = PaperCase {
                                    plant,
                                    trajectory,
                                    disturbed,
                                    control_period_s: period,
                                    controller: *c,
                                }
                                .id();
                                inputs.get(&id).map(|e| (c.name(), e))
                            })
                            .collect()
                    };
                    let (en, ed) = (env_for(false), env_for(true));
                    let (a, b) = if en.len() == nom.len() && ed.len() == dist.len() {
                        (flight::inputs_enveloped("", &en, reference), flight::inputs_enveloped("", &ed, reference))
                    } else {
                        (flight::inputs("", &nom, reference, points), flight::inputs("", &dist, reference, points))
                    };
                    interleave(a, b, format!("{what}: control inputs"))
                }));
            }
        }
    }
    figs.push((
        "bars-iae".into(),
        bars(results, "IAE of x + y + z over the whole flight (diverged runs omitted)", "IAE (m s)", |r| {
            r.metrics.iae_xyz()
        }),
    ));
    figs.push((
        "bars-chattering".into(),
        bars(
            results,
            "chattering: log10 of the total variation per second summed over the four inputs",
            "log10 TV/s",
            |r| r.metrics.tv_per_s_total().max(1e-12).log10(),
        ),
    ));
    figs
}

fn bars(results: &[CaseResult], title: &str, ylabel: &str, value: impl Fn(&CaseResult) -> f64) -> Figure {
    let mut panels = Vec::new();
    for plant in PLANTS {
        let mut groups = Vec::new();
        let mut cells = Vec::new();
        for trajectory in TRAJECTORIES {
            for period in PERIODS_S {
                for disturbed in DISTURBED {
                    groups.push(format!(
                        "{} {}ms{}",
                        trajectory.name(),
                        (period * 1000.0).round(),
                        if disturbed { " dist" } else { "" }
                    ));
                    cells.push(PaperCase {
                        plant,
                        trajectory,
                        disturbed,
                        control_period_s: period,
                        controller: PaperController::Bsc,
                    });
                }
            }
        }
        let names: Vec<String> = PaperController::ALL.iter().map(|c| c.name().to_string()).collect();
        panels.push(Panel::bars(plant_title(plant), "cell", ylabel, groups, &names, |k, g| {
            paper::find(results, &cells[g].with(PaperController::ALL[k])).filter(|r| !r.outcome.diverged()).map(&value)
        }));
    }
    let mut f = Figure::new(title, 1, panels);
    f.width = 1100;
    f
}

/// Figures of the comparison beyond the paper: bars of IAE and chattering per cell and contender
/// (log10, diverged flights omitted), and the tracking errors of every contender per cell.
pub fn beyond(
    rows: &[rotorlab_experiment::beyond::BeyondRow],
    contenders: &[rotorlab_experiment::contenders::Contender],
    logs: &HashMap<String, FlightLog>,
    duration_s: f64,
    points: usize,
) -> Vec<(String, Figure)> {
    use rotorlab_experiment::beyond::cells;
    // No contender flew (`paper --skip beyond`): nothing to compare, no empty axes.
    if rows.is_empty() {
        return Vec::new();
    }
    let groups: Vec<String> = cells().iter().map(|c| c.name()).collect();
    let labels: Vec<String> = contenders.iter().map(|c| c.label.clone()).collect();
    let all_cells = cells();
    let bar_panel = |title: &str, ylabel: &str, value: &dyn Fn(&rotorlab_experiment::beyond::BeyondRow) -> f64| {
        Panel::bars(title, "cell", ylabel, groups.clone(), &labels, |k, g| {
            let cell = all_cells[g];
            rows.iter().find(|r| r.cell == cell && r.contender == labels[k] && !r.outcome.diverged()).map(value)
        })
    };
    let mut f = Figure::new(
        "beyond the paper, rigid body, 1 ms: IAE and chattering per contender (log10; diverged flights omitted)",
        1,
        vec![
            bar_panel("IAE of x + y + z over the whole flight", "log10 IAE (m s)", &|r| {
                r.metrics.iae_xyz().max(1e-12).log10()
            }),
            bar_panel("chattering: total variation per second over the four inputs", "log10 TV/s", &|r| {
                r.metrics.tv_per_s_total().max(1e-12).log10()
            }),
        ],
    );
    f.width = 1100;
    let mut figs = vec![("beyond-bars".to_string(), f)];
    for cell in cells() {
        let runs: Vec<(&str, &FlightLog)> = contenders
            .iter()
            .filter_map(|c| {
                rows.iter()
                    .find(|r| r.cell == cell && r.contender == c.label)
                    .and_then(|r| logs.get(&r.id()))
                    .map(|l| (c.label.as_str(), l))
            })
            .collect();
        if runs.is_empty() {
            continue;
        }
        let title = format!("beyond the paper, rigid body {}, 1 ms: tracking errors of every contender", cell.name());
        let Some(first) = contenders.first() else { continue };
        let settings = rotorlab_experiment::paper::PaperSettings { duration_s, ..Default::default() };
        let sc = rotorlab_experiment::beyond::scenario(cell, first, &settings);
        let Ok(tr) = sc.build_trajectory() else { continue };
        let reference = flight::reference_log(&tr, duration_s, (duration_s / 10_000.0).max(0.001));
        figs.push((
            format!("beyond-{}-errors", cell.name().replace(' ', "-")),
            flight::errors(&title, &runs, &reference, points),
        ));
        if runs.len() > flight::MANY_RUNS {
            figs.push((
                format!("beyond-{}-errors-each", cell.name().replace(' ', "-")),
                flight::errors_each(
                    &format!(
                        "beyond the paper, rigid body {}, 1 ms: each contender's |p - p_d| against {}'s",
                        cell.name(),
                        runs[0].0
                    ),
                    &runs,
                    &reference,
                    points,
                ),
            ));
        }
    }
    figs
}
