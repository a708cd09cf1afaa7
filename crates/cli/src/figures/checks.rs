//! Figure tests from the drawing's own geometry (`plot::Layout`): representative figures (a run
//! with an event, seven contenders of which some diverge early, bars, the sweep, the fuzzy
//! memberships, a waypoint mission) are drawn, and what they drew is checked: legends outside
//! every plotting area, no text on another or on a plotted point, all text on the canvas, time
//! axes that end within a tick of the flight, no colour and marker repeated within a figure.

use super::flight;
use super::plot::{render, Figure, Layout, Panel, Rect};
use rotorlab::sim::FlightLog;

/// Every defect of `layout`, as sentences naming the figure and what overlaps.
pub fn defects(name: &str, l: &Layout) -> Vec<String> {
    let mut out = Vec::new();
    let canvas = Rect::new(0, 0, l.size.0 as i32, l.size.1 as i32);
    for (t, r) in &l.texts {
        if !r.within(&canvas) {
            out.push(format!("{name}: text {t:?} at {r:?} leaves the {}x{} canvas", l.size.0, l.size.1));
        }
    }
    for (i, (a, ra)) in l.texts.iter().enumerate() {
        for (b, rb) in &l.texts[i + 1..] {
            if ra.intersects(rb) {
                out.push(format!("{name}: text {a:?} at {ra:?} overlaps {b:?} at {rb:?}"));
            }
        }
    }
    for g in &l.legends {
        for p in &l.panels {
            if g.intersects(&p.plot) {
                out.push(format!(
                    "{name}: a legend at {g:?} lies in the plotting area of {:?} ({:?})",
                    p.title, p.plot
                ));
            }
            if let Some(q) = p.points.iter().find(|q| g.contains(**q)) {
                out.push(format!("{name}: a legend at {g:?} covers a point {q:?} of {:?}", p.title));
            }
            if let Some(b) = p.bars.iter().find(|b| b.intersects(g)) {
                out.push(format!("{name}: a legend at {g:?} covers a bar {b:?} of {:?}", p.title));
            }
        }
        for (t, r) in &l.texts {
            if r.intersects(g) && !r.within(g) {
                out.push(format!("{name}: a legend at {g:?} cuts the text {t:?} at {r:?}"));
            }
        }
    }
    for p in &l.panels {
        for (t, r) in &l.texts {
            if let Some(q) = p.points.iter().find(|q| {
                let inner = Rect::new(r.x0 + 1, r.y0 + 1, r.x1 - 1, r.y1 - 1);
                inner.contains(**q)
            }) {
                out.push(format!("{name}: the text {t:?} at {r:?} lies on a point {q:?} of {:?}", p.title));
            }
        }
        if p.time && !p.zoomed {
            let (axis, data) = (p.x_axis, p.x_data);
            if axis.1 - data.1 > p.x_step + 1e-9 || data.0 - axis.0 > p.x_step + 1e-9 {
                out.push(format!(
                    "{name}: the time axis of {:?} spans {axis:?} for data over {data:?} (ticks every {})",
                    p.title, p.x_step
                ));
            }
        }
    }
    for (i, a) in l.keys.iter().enumerate() {
        for b in &l.keys[i + 1..] {
            if a.0 != b.0 && a.1 == b.1 && a.2 == b.2 {
                out.push(format!("{name}: {:?} and {:?} share colour {:?} and marker {:?}", a.0, b.0, a.1, a.2));
            }
        }
    }
    out
}

fn check(figs: &[(String, Figure)]) -> Vec<String> {
    figs.iter()
        .flat_map(|(name, f)| {
            let (_, _, l) = render(f).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(!l.panels.is_empty() && !l.texts.is_empty(), "{name}: nothing recorded");
            defects(name, &l)
        })
        .collect()
}

fn fly(sc: &rotorlab::Scenario) -> FlightLog {
    rotorlab::fly_scenario(sc).unwrap().flight.log
}

fn rigid(duration_s: f64, period_s: f64) -> rotorlab::Scenario {
    let mut sc = rotorlab::Scenario::paper_default();
    sc.plant.model = rotorlab::scenario::PlantKind::RigidBody;
    sc.duration_s = duration_s;
    sc.control_period_s = period_s;
    sc.metrics.settle_time_s = 1.0;
    sc
}

fn reference(sc: &rotorlab::Scenario) -> FlightLog {
    let tr = sc.build_trajectory().unwrap();
    flight::reference_log(&tr, sc.duration_s, (sc.duration_s / 10_000.0).max(sc.control_period_s))
}

/// The figures of one run (the rigid body, with an event on every time axis), of a waypoint
/// mission, of seven contenders of which BSC and BSC-sat diverge within the first second, bars
/// with diverged cells, the sweep and the fuzzy memberships.
fn representative() -> Vec<(String, Figure)> {
    let mut figs = Vec::new();
    let sc = rigid(6.0, 0.001);
    let log = fly(&sc);
    let r = reference(&sc);
    for (stem, mut f) in flight::all("rigid-helix", &log, &r, &[]) {
        for p in f.panels.iter_mut().filter(|p| p.xlabel == "t (s)") {
            p.events = vec![(3.0, "rotor 1 at 75 %".into()), (3.2, "gust".into())];
        }
        figs.push((format!("run-{stem}"), f));
    }
    let wp = rotorlab::Scenario::from_toml_str(include_str!("../../../../examples/vehicles/agilicious_waypoints.toml"))
        .unwrap();
    let wlog = fly(&wp);
    let wr = reference(&wp);
    let points = flight::waypoints(&wp);
    assert_eq!(points.len(), 5);
    let path = flight::path_figure("waypoints", &[("se3", &wlog)], &wr, &points, flight::MAX_POINTS);
    figs.push(("waypoints-path".into(), path));
    // Seven contenders at 10 ms: BSC and BSC-sat diverge in about a second.
    let sc = rigid(12.0, 0.01);
    let all = rotorlab_experiment::contenders::defaults();
    let labels = ["bsc", "bsc_sat", "fbsc", "pid", "se3", "smc", "stsmc"];
    let logs: Vec<(String, FlightLog)> = labels
        .iter()
        .map(|l| {
            let c = all.iter().find(|c| c.label == *l).unwrap();
            let mut s = sc.clone();
            c.apply(&mut s);
            (l.to_string(), fly(&s))
        })
        .collect();
    assert!(logs[0].1.samples.last().unwrap().t < 2.0, "BSC at 10 ms on the rigid body diverges early");
    let runs: Vec<(&str, &FlightLog)> = logs.iter().map(|(l, g)| (l.as_str(), g)).collect();
    let r = reference(&sc);
    figs.push(("seven-path".into(), flight::path_figure("path", &runs, &r, &[], flight::MAX_POINTS)));
    figs.push(("seven-errors".into(), flight::errors("errors", &runs, &r, flight::MAX_POINTS)));
    figs.push(("seven-errors-each".into(), flight::errors_each("each", &runs, &r, flight::MAX_POINTS)));
    figs.push(("seven-positions".into(), flight::positions("positions", &runs, &r, flight::MAX_POINTS)));
    figs.push(("seven-inputs".into(), flight::inputs("inputs", &runs, &r, flight::MAX_POINTS)));
    // The paper's comparisons: nominal beside disturbed, long captions, zoomed first seconds.
    let three = &runs[..3];
    let envs: Vec<flight::InputEnvelope> = three.iter().map(|(_, l)| flight::InputEnvelope::from_log(l, 400)).collect();
    let en: Vec<(&str, &flight::InputEnvelope)> = three.iter().map(|r| r.0).zip(&envs).collect();
    let (a, b) = (flight::inputs_enveloped("", &en, &r), flight::inputs_enveloped("", &en, &r));
    let mut panels = Vec::new();
    for (mut x, mut y) in a.panels.into_iter().zip(b.panels) {
        x.title = format!("{}, nominal", x.title);
        y.title = format!("{}, disturbed", y.title);
        panels.extend([x, y]);
    }
    figs.push(("paper-inputs".into(), Figure::new("rigid body circle, 10 ms: control inputs", 2, panels)));
    figs.push(("seven-differences".into(), flight::differences("differences", &runs[..3], flight::MAX_POINTS)));
    // Bars: the paper's cells, a diverged flight, one bar far taller than the rest.
    let groups: Vec<String> = ["helix", "circle"]
        .iter()
        .flat_map(|t| {
            ["1ms", "10ms"].iter().flat_map(move |p| ["", " dist"].iter().map(move |d| format!("{t} {p}{d}")))
        })
        .collect();
    let names: Vec<String> = ["bsc", "bsc_sat", "fbsc"].iter().map(|s| s.to_string()).collect();
    let bars = |title: &str| {
        Panel::bars(title, "cell", "IAE (m s)", groups.clone(), &names, |k, g| {
            (g % 3 != 2 || k == 2).then_some(4.0 + k as f64 + if g == 7 && k == 2 { 40.0 } else { g as f64 * 0.1 })
        })
    };
    let mut f = Figure::new("bars", 1, vec![bars("design model"), bars("rigid body")]);
    f.width = 1100;
    figs.push(("bars".into(), f));
    // The sweep: FBSC flies 200 of 200, BSC fails one.
    let summary = |name: &str, flew: usize, diverged: usize, shift: f64| {
        let n = (flew + diverged) as f64;
        let rate = diverged as f64 / n;
        let s = rotorlab_experiment::stats::Summary { mean: shift, median: shift, p95: shift };
        rotorlab_experiment::montecarlo::ControllerSummary {
            controller: name.into(),
            flew,
            diverged,
            invalid: 0,
            failure_rate: rate,
            metrics: vec![("iae_xyz", s), ("energy_total", s)],
            values: vec![
                (0..flew).map(|i| shift + i as f64 * 0.01).collect(),
                (0..flew).map(|i| 1e3 * shift + i as f64).collect(),
            ],
            failure_ci95: (rate * 0.2, rate + 0.02),
        }
    };
    figs.push(("sweep".into(), super::campaign::sweep(&[summary("bsc", 199, 1, 5.0), summary("fbsc", 200, 0, 14.0)])));
    // Eighteen contenders (the tuned battery's standings): colours come round, pairs do not.
    let many: Vec<super::plot::Series> = (0..18)
        .map(|k| {
            let c = super::plot::PALETTE[k % super::plot::PALETTE.len()];
            super::plot::Series::new(format!("contender {k}"), c, vec![(k as f64, 0.0), (k as f64, 1.0)])
        })
        .collect();
    let mut f = Figure::new("eighteen", 1, vec![Panel::lines("standings", "effort", "log10 RMSE (m)", many)]);
    f.width = 1400;
    figs.push(("eighteen".into(), f));
    figs.push(("fuzzy-memberships".into(), super::fuzzy::memberships(&rotorlab_fuzzy::paper::paper_system())));
    figs
}

#[test]
fn figures_keep_legends_labels_and_axes_off_the_data() {
    let d = check(&representative());
    assert!(d.is_empty(), "{} defects:\n{}", d.len(), d.join("\n"));
}

/// The checks catch what they are for: a legend drawn inside the plotting area over the data
/// (as before issue 38), two notes on one spot, text off the canvas, a time axis run past the
/// flight.
#[test]
fn the_checks_catch_the_old_defects() {
    let plot = Rect::new(100, 100, 400, 300);
    let base = Layout {
        size: (500, 400),
        panels: vec![super::plot::PanelLayout {
            title: "x error".into(),
            plot,
            points: vec![(350, 120), (200, 200)],
            x_axis: (0.0, 130.0),
            x_data: (0.0, 100.0),
            x_step: 20.0,
            time: true,
            ..Default::default()
        }],
        legends: vec![Rect::new(300, 105, 395, 160)],
        texts: vec![
            ("diverged 0.80 s".into(), Rect::new(102, 180, 190, 192)),
            ("diverged 1.02 s".into(), Rect::new(104, 185, 192, 197)),
            ("a title too long".into(), Rect::new(-20, 2, 520, 20)),
        ],
        keys: vec![("bsc".into(), (214, 39, 40), Some(0)), ("nmpc".into(), (214, 39, 40), Some(0))],
    };
    let d = defects("old", &base).join("\n");
    for what in ["lies in the plotting area", "covers a point", "overlaps", "leaves the", "time axis", "share colour"] {
        assert!(d.contains(what), "missed {what:?}:\n{d}");
    }
}
