//! `rotorlab compare RUN_DIR... --out DIR`: any runs written by `rotorlab run` (or a campaign's
//! run folders) overlaid: comparison figures, a metrics table, and a report.html with the
//! interactive views. The reference is drawn from the first run's trajectory over its whole
//! duration.

use crate::BadInput;
use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::fs::write_text;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct CompareArgs {
    /// Run folders (each with scenario.toml and timeseries.csv).
    #[arg(required = true, num_args = 2..)]
    pub runs: Vec<PathBuf>,
    /// Output folder: figures/, compare.md, report.html.
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
}

pub fn run(a: CompareArgs) -> Result<ExitCode> {
    use crate::figures::{explore, flight, plot, report};
    let mut runs = Vec::new();
    for dir in &a.runs {
        let (sc, log) = rotorlab_experiment::read_run(dir).map_err(|e| BadInput(e.to_string()))?;
        // A label per run: the folder's name (two runs of one scenario name stay apart).
        let label = dir.file_name().and_then(|n| n.to_str()).unwrap_or(&sc.name).to_string();
        runs.push((label, sc, log));
    }
    let first_sc = &runs[0].1;
    let tr = first_sc.build_trajectory().map_err(|e| BadInput(format!("{}: {e}", a.runs[0].display())))?;
    let duration_s = runs.iter().map(|r| r.1.duration_s).fold(0.0, f64::max);
    let mut notes = Vec::new();
    for (label, sc, _) in &runs[1..] {
        if sc.trajectory != first_sc.trajectory || sc.yaw != first_sc.yaw {
            notes.push(format!(
                "`{label}` flies another trajectory than `{}`: its errors are against its own reference, the reference drawn is the first run's",
                runs[0].0
            ));
        }
    }
    let dt = (duration_s / 10_000.0).max(first_sc.control_period_s);
    let reference = flight::reference_log(&tr, duration_s, dt);
    let pairs: Vec<(&str, &rotorlab::sim::FlightLog)> = runs.iter().map(|(l, _, g)| (l.as_str(), g)).collect();
    let p = flight::MAX_POINTS;
    let figs = vec![
        ("compare-path".to_string(), flight::path_figure("path", &pairs, &reference, p)),
        ("compare-positions".to_string(), flight::positions("position and velocity", &pairs, &reference, p)),
        ("compare-attitude".to_string(), flight::attitude("attitude", &pairs, &reference, p)),
        ("compare-errors".to_string(), flight::errors("tracking errors", &pairs, &reference, p)),
        ("compare-inputs".to_string(), flight::inputs("control inputs", &pairs, &reference, p)),
    ];
    let dir = a.out.join("figures");
    let mut files = 0;
    for (stem, f) in &figs {
        files += plot::save(f, &dir, stem)?.len();
    }
    // The table: metrics recomputed from each time series as written (a run written with
    // output.every > 1 has fewer samples than it flew: its metrics.json is the exact one).
    let mut md = String::from("# Compared runs\n\n");
    md.push_str("| run | controller | plant | outcome | samples | IAE x+y+z (m s) | worst RMSE after t_s (m) | input energy | TV/s |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut data = Vec::new();
    for (label, sc, log) in &runs {
        let m = rotorlab::metrics::compute(log, &rotorlab::run::metrics_config(sc));
        let end = log.samples.last().map_or(0.0, |s| s.t);
        let outcome = if end + 0.5 * sc.control_period_s < sc.duration_s {
            format!("ended at {end:.3} s of {} s", sc.duration_s)
        } else {
            "flew".to_string()
        };
        let settled = m.duration_s > m.settle_time_s;
        md.push_str(&format!(
            "| {label} | {} | {} | {outcome} | {} | {:.4} | {} | {:.4e} | {:.4e} |\n",
            sc.controller.label(),
            match sc.plant.model {
                rotorlab::scenario::PlantKind::Paper => "paper",
                rotorlab::scenario::PlantKind::RigidBody => "rigid_body",
            },
            log.samples.len(),
            m.iae_xyz(),
            if settled { format!("{:.4e}", m.worst_rmse_after_settle_m()) } else { "-".into() },
            m.energy_total(),
            m.tv_per_s_total()
        ));
        let diverged = (outcome != "flew").then_some(end);
        data.push((label.clone(), explore::RunData::from_log(log, duration_s), diverged));
    }
    for n in &notes {
        md.push_str(&format!("\n- {n}\n"));
    }
    let group = explore::ExploreGroup {
        id: "compare".into(),
        title: format!("{} runs", runs.len()),
        duration_s,
        settle_s: first_sc.metrics.settle_time_s,
        trajectory: &tr,
        runs: data.iter().map(|(l, d, div)| explore::ExploreRun { label: l, data: d, diverged_at_s: *div }).collect(),
    };
    let json = explore::data_json(&[group]);
    let stems: Vec<String> = figs.iter().map(|(s, _)| s.clone()).collect();
    let html = report::html("rotorlab compare", &md, &first_sc.to_toml_string(), &[], Some(&json), &stems)?;
    write_text(&a.out.join("compare.md"), &md).context("writing compare.md")?;
    write_text(&a.out.join("report.html"), &html).context("writing report.html")?;
    print!("{md}");
    println!("wrote {files} figure files, compare.md and report.html into {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}
