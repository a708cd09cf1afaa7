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
    /// Overwrite an output folder that holds another job's output (README, "Output folders").
    #[arg(long)]
    pub force: bool,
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
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&a.out)?;
    let inputs: Vec<String> = a.runs.iter().map(|r| r.display().to_string()).collect();
    crate::output::claim(&a.out, &crate::output::Job::new("compare", "runs", &inputs.join("\n")), a.force, false)?;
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
    let mut figs = vec![
        ("compare-path".to_string(), flight::path_figure("path", &pairs, &reference, &flight::waypoints(first_sc), p)),
        ("compare-positions".to_string(), flight::positions("position and velocity", &pairs, &reference, p)),
        ("compare-attitude".to_string(), flight::attitude("attitude", &pairs, &reference, p)),
        ("compare-errors".to_string(), flight::errors("tracking errors", &pairs, &reference, p)),
        ("compare-inputs".to_string(), flight::inputs("control inputs", &pairs, &reference, p)),
    ];
    if pairs.len() > flight::MANY_RUNS {
        let title = format!("each run's |p - p_d| against {}'s", pairs[0].0);
        figs.push(("compare-errors-each".to_string(), flight::errors_each(&title, &pairs, &reference, p)));
    }
    let dir = a.out.join("figures");
    let mut files = 0;
    for (stem, f) in &figs {
        files += plot::save(f, &dir, stem)?.len();
    }
    // The table: metrics recomputed from each time series as written (a run written with
    // output.every > 1 has fewer samples than it flew: its metrics.json is the exact one). A run
    // that ended early is labelled with its outcome and never compared by a metric integrated
    // over its shorter flight: its columns are blank, and a second table compares every run over
    // the span all of them flew.
    let mut md = String::from("# Compared runs\n\n");
    md.push_str("| run | controller | plant | outcome | samples | IAE x+y+z (m s) | worst RMSE after t_s (m) | input energy | TV/s | steady oscillation after t_s |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let mut data = Vec::new();
    let mut ends = Vec::new();
    for ((label, sc, log), dir) in runs.iter().zip(&a.runs) {
        let end = log.samples.last().map_or(0.0, |s| s.t);
        let recorded = rotorlab_experiment::run_folder::read_outcome(dir).map_err(|e| BadInput(e.to_string()))?;
        let short = end + 0.5 * sc.control_period_s * (sc.output.every.max(1) as f64) < sc.duration_s;
        let (outcome, complete) = match recorded {
            Some(o) => (o.to_string(), !o.diverged()),
            None if short => {
                (format!("ended at {end:.3} s of {} s (no metrics.json: not compared)", sc.duration_s), false)
            }
            None => ("flew".to_string(), true),
        };
        let m = rotorlab::metrics::compute(log, &rotorlab::run::metrics_config(sc));
        let settled = m.duration_s > m.settle_time_s;
        let num = |v: f64, f: &dyn Fn(f64) -> String| if complete { f(v) } else { "-".to_string() };
        let lc = rotorlab::limit_cycle::detect(
            log,
            &rotorlab::limit_cycle::LimitCycleConfig::after(sc.metrics.settle_time_s),
        );
        let osc = if !complete || !settled {
            "-".to_string()
        } else {
            let rotor = lc.rotor_speed.map_or(String::new(), |r| {
                format!("; rotors {:.1} % at {:.2} Hz", 100.0 * r.amplitude, r.frequency_hz)
            });
            format!(
                "{}roll/pitch {:.2} deg at {:.2} Hz; yaw error {:.2} deg at {:.2} Hz{rotor}",
                if lc.oscillates { "**limit cycle**: " } else { "" },
                lc.attitude.amplitude.to_degrees(),
                lc.attitude.frequency_hz,
                lc.yaw.amplitude.to_degrees(),
                lc.yaw.frequency_hz
            )
        };
        md.push_str(&format!(
            "| {label} | {} | {} | {outcome} | {} | {} | {} | {} | {} | {osc} |\n",
            sc.controller.label(),
            sc.plant.model.name(),
            log.samples.len(),
            num(m.iae_xyz(), &|v| format!("{v:.4}")),
            if settled { num(m.worst_rmse_after_settle_m(), &|v| format!("{v:.4e}")) } else { "-".into() },
            num(m.energy_total(), &|v| format!("{v:.4e}")),
            num(m.tv_per_s_total(), &|v| format!("{v:.4e}")),
        ));
        ends.push((end, complete));
        data.push((label.clone(), explore::RunData::from_log(log, duration_s), (!complete).then_some(end)));
    }
    if ends.iter().any(|(_, c)| !c) {
        let common = ends.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
        md.push_str(&format!(
            "\nA run ended early: its whole-flight metrics are left out above. Over the first {common:.3} s, which every run flew:\n\n| run | IAE x+y+z over [0, {common:.3}] s (m s) | input energy | TV/s |\n|---|---|---|---|\n"
        ));
        for (label, sc, log) in &runs {
            let mut cut = log.clone();
            cut.samples.retain(|s| s.t <= common);
            let m = rotorlab::metrics::compute(&cut, &rotorlab::run::metrics_config(sc));
            md.push_str(&format!(
                "| {label} | {:.4} | {:.4e} | {:.4e} |\n",
                m.iae_xyz(),
                m.energy_total(),
                m.tv_per_s_total()
            ));
        }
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
    let html = report::html(
        "rotorlab compare",
        &md,
        (&format!("Scenario of the first run, {}, as flown", runs[0].0), &first_sc.to_toml_string()),
        &[],
        Some(&json),
        &stems,
    )?;
    write_text(&a.out.join("compare.md"), &md).context("writing compare.md")?;
    write_text(&a.out.join("report.html"), &html).context("writing report.html")?;
    print!("{md}");
    println!("wrote {files} figure files, compare.md and report.html into {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}
