//! `rotorlab paper`: the paper's experiment matrix, its tables and the verdicts on its claims.

use anyhow::{Context, Result};
use clap::Args;
use rotorlab_experiment::beyond::{self, BeyondRow};
use rotorlab_experiment::contenders::{self, Contender};
use rotorlab_experiment::fs::write_text;
use rotorlab_experiment::paper::{self, CaseResult, PaperSettings};
use rotorlab_experiment::{report, write_run, write_run_copying};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Args)]
pub struct PaperArgs {
    /// Output folder: one subfolder per run, summary.csv, summary.md.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Flight duration of every run, s (the paper's default 100 s).
    #[arg(long, default_value_t = 100.0)]
    pub duration: f64,
    /// What each run folder keeps of its log: `none` (metrics.json and scenario.toml only; `plot`
    /// and `compare` of such a run say so), `thinned` (timeseries.csv at 10 Hz, the default:
    /// about 0.5 MB a run), `full` (every control sample: about 44 MB a run at 1 ms). The metrics,
    /// the figures and report.html are the same for all three (they use every sample in memory).
    #[arg(long, value_enum, default_value_t = Logs::Thinned)]
    pub logs: Logs,
    /// The same as `--logs full`.
    #[arg(long, conflicts_with = "logs")]
    pub full_rate: bool,
    /// Overwrite an output folder that holds another job's output; a rerun of the same paper job
    /// (the same flags) overwrites its own (README, "Output folders").
    #[arg(long)]
    pub force: bool,
    /// Do not draw figures or report.html.
    #[arg(long)]
    pub no_figures: bool,
    /// More contenders for the section beyond the paper ([[contender]] tables: `label` and a
    /// controller's keys); a label of a built-in (bsc, bsc_sat, fbsc, pid, se3, smc, stsmc)
    /// replaces it.
    #[arg(long, value_name = "FILE")]
    pub contenders: Option<PathBuf>,
    /// Leave sections out of the job: `beyond` (every contender on the rigid body), `tuned` (the
    /// tuned contenders on their test flights); `--skip beyond,tuned` flies the paper's matrix
    /// alone (48 flights, 42 % of the whole job's work), to the same files.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "SECTION")]
    pub skip: Vec<Section>,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--logs`.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum Logs {
    None,
    Thinned,
    Full,
}

impl From<Logs> for paper::Logs {
    fn from(l: Logs) -> Self {
        match l {
            Logs::None => Self::None,
            Logs::Thinned => Self::Thinned,
            Logs::Full => Self::Full,
        }
    }
}

/// The bytes of the files under `dir` (what `du` counts, without block rounding).
fn folder_bytes(dir: &std::path::Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            match e.metadata() {
                Ok(m) if m.is_dir() => stack.push(e.path()),
                Ok(m) => total += m.len(),
                Err(_) => {}
            }
        }
    }
    total
}

/// A size in bytes, as `du -h` would print it (three significant digits).
fn human_bytes(b: u64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB"];
    let mut x = b as f64;
    let mut i = 0;
    while x >= 1000.0 && i + 1 < units.len() {
        x /= 1000.0;
        i += 1;
    }
    if i == 0 {
        format!("{b} B")
    } else {
        format!("{} {}", crate::progress::sig(x, 3), units[i])
    }
}

/// A section of the paper job beyond the paper's own matrix.
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum Section {
    /// Every contender on the rigid body: summary_beyond.csv, beyond/, section (e) of summary.md.
    Beyond,
    /// The tuned contenders on their unseen test flights: summary_tuned.csv, section (f).
    Tuned,
}

impl Section {
    /// Its name on the command line (clap's, from the variant).
    fn name(self) -> String {
        use clap::ValueEnum;
        self.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default()
    }

    /// What the section writes into the output folder.
    fn files(self) -> &'static str {
        match self {
            Section::Beyond => "summary_beyond.csv or beyond/",
            Section::Tuned => "summary_tuned.csv",
        }
    }

    /// The sections of `--skip`, each once, in the job's order.
    fn skipped(skip: &[Section]) -> Vec<Section> {
        [Section::Beyond, Section::Tuned].into_iter().filter(|s| skip.contains(s)).collect()
    }
}

pub fn run(a: PaperArgs) -> Result<ExitCode> {
    if !(a.duration.is_finite() && a.duration >= 1.0) {
        return Err(crate::BadInput(format!("--duration {}: must be at least 1 s", a.duration)).into());
    }
    crate::check_duration(a.duration, 0.001)?;
    let (fly_beyond, fly_tuned) = (!a.skip.contains(&Section::Beyond), !a.skip.contains(&Section::Tuned));
    if !fly_beyond && a.contenders.is_some() {
        return Err(crate::BadInput(
            "--contenders adds contenders to the section beyond the paper, which --skip beyond leaves out: drop one of the two".into(),
        )
        .into());
    }
    let log_level = if a.full_rate { Logs::Full } else { a.logs };
    let settings = PaperSettings {
        duration_s: a.duration,
        logs: log_level.into(),
        thin_logs: a.no_figures,
        ..PaperSettings::default()
    };
    // A skipped section beyond the paper flies no contender (and so no cell).
    let contenders =
        if fly_beyond { contenders::with_file(contenders::defaults(), a.contenders.as_deref())? } else { Vec::new() };
    let cases = paper::matrix();
    let t0 = Instant::now();
    let n = cases.len();
    let beyond_n = beyond::cells().len() * contenders.len();
    let tuned_n = if fly_tuned { rotorlab_experiment::tuned::flight_count()? } else { 0 };
    let progress = crate::progress::Progress::new("paper", (n + beyond_n + tuned_n) as u64, a.quiet);
    let out = a.out.clone();
    // One writer a folder (docs/reliability.md), held until the report is written.
    let _lock = rotorlab_experiment::fs::FolderLock::acquire(&out)?;
    let identity = format!(
        "{}\n{log_level:?}\n{:?}\n{}\n{}",
        a.duration,
        Section::skipped(&a.skip),
        a.no_figures,
        crate::output::file_identity(a.contenders.as_deref())
    );
    crate::output::claim(&out, &crate::output::Job::new("paper", "flags", &identity), a.force, false)?;
    let write_one = |dir: &std::path::Path, sc: &rotorlab::Scenario, r: &rotorlab::RunResult| match log_level {
        Logs::None => rotorlab_experiment::write_run_without_log(dir, sc, r),
        _ => write_run(dir, sc, r),
    };
    // Logs thinned to 10 ms for the comparison figures (the metrics use every sample).
    let logs = std::sync::Mutex::new(std::collections::HashMap::new());
    // The report's interactive data, binned from every sample while the flight is in memory.
    let binned = std::sync::Mutex::new(std::collections::HashMap::new());
    let envelopes = std::sync::Mutex::new(std::collections::HashMap::new());
    let keep = !a.no_figures;
    // The matrix and, beyond the paper, every contender on the rigid body (under beyond/), on
    // all cores at once; a flight both ask for is flown once.
    let beyond_logs = std::sync::Mutex::new(std::collections::HashMap::new());
    // Tuned on equal budget (the committed tuned contenders and their defaults on the test
    // flights) beside them in the same pool: no core waits for the matrix's last flight.
    let (matrix_and_beyond, tuned_rows) = rayon::join(
        || {
            beyond::run_with_matrix(
                &cases,
                &contenders,
                &settings,
                |cr, r| {
                    write_one(&out.join(cr.case.id()), &cr.scenario, r)?;
                    if keep {
                        let thin = r.flight.log.decimated(paper::log_every(cr.case.control_period_s));
                        let data = crate::figures::explore::RunData::from_log(&r.flight.log, cr.scenario.duration_s);
                        let env = crate::figures::flight::InputEnvelope::from_log(
                            &r.flight.log,
                            crate::figures::flight::MAX_POINTS / 2,
                        );
                        // A poisoned lock means another flight panicked: rayon re-raises that panic anyway.
                        if let Ok(mut l) = logs.lock() {
                            l.insert(cr.case.id(), thin);
                        }
                        if let Ok(mut e) = envelopes.lock() {
                            e.insert(cr.case.id(), env);
                        }
                        if let Ok(mut b) = binned.lock() {
                            b.insert(cr.case.id(), data);
                        }
                    }
                    progress.inc(&format!("{} {}", cr.case.id(), cr.outcome));
                    Ok(())
                },
                |row, sc, r, twin| {
                    // A flight of the matrix too: its timeseries.csv is written already.
                    let dir = out.join("beyond").join(row.id());
                    match twin {
                        Some(cr) if log_level != Logs::None => {
                            write_run_copying(&dir, sc, r, &out.join(cr.case.id()), &cr.scenario)?
                        }
                        _ => write_one(&dir, sc, r)?,
                    }
                    if keep {
                        if let Ok(mut l) = beyond_logs.lock() {
                            l.insert(row.id(), r.flight.log.decimated(paper::log_every(beyond::PERIOD_S)));
                        }
                        // A flight the matrix flew too (same id, same samples) is binned there already.
                        let binned_already = binned.lock().map(|b| b.contains_key(&row.id())).unwrap_or(false);
                        if !binned_already {
                            let data = crate::figures::explore::RunData::from_log(&r.flight.log, sc.duration_s);
                            if let Ok(mut b) = binned.lock() {
                                b.insert(row.id(), data);
                            }
                        }
                    }
                    progress.inc(&format!("{} {}", row.id(), row.outcome));
                    Ok(())
                },
            )
        },
        || {
            if fly_tuned {
                rotorlab_experiment::tuned::run_each(|label| progress.inc(&format!("tuned {label}"))).map(Some)
            } else {
                Ok(None)
            }
        },
    );
    let (results, rows) = matrix_and_beyond?;
    let tuned_rows = tuned_rows?;
    progress.finish();
    let standings = beyond::standings(&rows, &contenders);
    let wall = t0.elapsed().as_secs_f64();
    let verdicts = paper::verdicts(&results);
    let sat = paper::fbsc_vs_sat(&results);
    let (beyond_md, beyond_csv) =
        if fly_beyond { report::beyond_md_csv(&rows, &standings) } else { Default::default() };
    // The same cells judged as a battery: intervals, limit cycles, the Pareto front, weightings.
    let beyond_md = if fly_beyond {
        let (b, flights) = beyond::as_battery(&rows, &contenders, &settings);
        let labels: Vec<String> = contenders.iter().map(|c| c.label.clone()).collect();
        if flights.len() == labels.len() * b.conditions.len() {
            let v = rotorlab_experiment::battery::verdict(&b, &labels, &flights);
            let heading = "### (e) across the cells: limit cycles, effort, the Pareto front and four weightings (vitals from the 100 Hz log; the paper's conditions only: the test battery of section (f) and `rotorlab battery` judge off them)";
            format!("{beyond_md}\n{}", report::battery_md_csv(heading, &b, &v, &flights).0)
        } else {
            beyond_md
        }
    } else {
        beyond_md
    };
    let (tuned_md, tuned_csv) = tuned_rows.as_ref().map(report::tuned_md_csv).unwrap_or_default();
    let md = format!(
        "{}{beyond_md}{tuned_md}{}",
        report::paper_summary_md(&results, &settings, &verdicts, &sat),
        skipped_md(&a.skip)
    );
    if fly_tuned {
        write_text(&a.out.join("summary_tuned.csv"), &tuned_csv).context("writing summary_tuned.csv")?;
    }
    if fly_beyond {
        write_text(&a.out.join("summary_beyond.csv"), &beyond_csv).context("writing summary_beyond.csv")?;
    }
    write_text(&a.out.join("summary.csv"), &report::paper_summary_csv(&results)).context("writing summary.csv")?;
    write_text(&a.out.join("summary.md"), &md).context("writing summary.md")?;
    let t1 = Instant::now();
    let figures = if a.no_figures {
        0
    } else {
        let logs = logs.into_inner().unwrap_or_default();
        let beyond_logs = beyond_logs.into_inner().unwrap_or_default();
        let binned = binned.into_inner().unwrap_or_default();
        let envelopes = envelopes.into_inner().unwrap_or_default();
        write_figures(
            &a.out,
            &results,
            (&logs, &envelopes),
            &binned,
            &md,
            (&rows, &contenders, &beyond_logs),
            tuned_rows.as_ref(),
        )?
    };
    let fig_wall = t1.elapsed().as_secs_f64();
    if !a.quiet {
        // The headline tables and the verdicts, not the full table.
        let headline = report::paper_headline_md(&results, &settings);
        let claims = report::paper_claims_md(&verdicts, &sat, &results);
        // The sections in summary.md's order, each under its own heading: (b) and (c) are
        // tables too long for a terminal, (e) and (f) their verdict sentences.
        println!("{headline}");
        println!(
            "## (b) Every run, (c) control energy and chattering

In {}/summary.md.",
            a.out.display()
        );
        println!("{claims}");
        if fly_beyond {
            println!(
                "## (e) Beyond the paper: every contender on the rigid body

{}
",
                report::fbsc_rank_md(&standings)
            );
        }
        if fly_tuned {
            // Section (f)'s verdict sentence (its tables are in summary.md).
            let verdict = tuned_md.lines().find(|l| l.starts_with("- **After fair tuning")).unwrap_or("");
            println!(
                "## (f) Tuned on equal budget, judged on the test battery

{verdict}
"
            );
        }
        let mut flown = vec![format!("{n} runs of the matrix")];
        let mut files = vec!["summary.csv"];
        if fly_beyond {
            flown.push(format!("{} beyond it", rows.len()));
            files.push("summary_beyond.csv");
        }
        if fly_tuned {
            flown.push(format!("{tuned_n} test-battery flights of the tuned contenders and their defaults"));
            files.push("summary_tuned.csv");
        }
        let skipped = if a.skip.is_empty() {
            String::new()
        } else {
            format!(" ({} skipped)", Section::skipped(&a.skip).iter().map(|s| s.name()).collect::<Vec<_>>().join(", "))
        };
        println!(
            "{} in {wall:.1} s{skipped}; wrote {}/summary.md, {}, one folder per run{}",
            flown.join(", "),
            a.out.display(),
            files.join(", "),
            if fly_beyond { " (beyond/ for the contenders)" } else { "" }
        );
        if figures > 0 {
            println!("drew {figures} figure files and report.html into {} in {fig_wall:.1} s", a.out.display());
        }
        let logs_said = match log_level {
            Logs::None => "no logs in the run folders",
            Logs::Thinned => "run logs at 10 Hz",
            Logs::Full => "run logs at every sample",
        };
        println!(
            "{} holds {} ({logs_said}; --logs none|thinned|full)",
            a.out.display(),
            human_bytes(folder_bytes(&a.out))
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// What summary.md says of the sections `--skip` left out: that files of theirs in the folder are
/// an earlier run's (they are left as they were, not deleted).
fn skipped_md(skip: &[Section]) -> String {
    let skipped = Section::skipped(skip);
    if skipped.is_empty() {
        return String::new();
    }
    let list = |f: fn(Section) -> String| skipped.iter().map(|s| f(*s)).collect::<Vec<_>>();
    format!(
        "\n## Sections left out\n\nThis run skipped {} (`--skip {}`): any {} in this folder is an earlier run's, not this one's.\n",
        list(|s| format!("`{}`", s.name())).join(" and "),
        list(|s| s.name()).join(","),
        list(|s| s.files().to_string()).join(" or ")
    )
}

/// Comparison figures, the fuzzy system's figures and report.html. Returns the number of files.
fn write_figures(
    out: &std::path::Path,
    results: &[CaseResult],
    (logs, envelopes): (
        &std::collections::HashMap<String, rotorlab::sim::FlightLog>,
        &std::collections::HashMap<String, crate::figures::flight::InputEnvelope>,
    ),
    binned: &std::collections::HashMap<String, crate::figures::explore::RunData>,
    md: &str,
    beyond: (&[BeyondRow], &[Contender], &std::collections::HashMap<String, rotorlab::sim::FlightLog>),
    tuned: Option<&rotorlab_experiment::tuned::TunedSection>,
) -> Result<usize> {
    use crate::figures::{compare, flight, fuzzy, plot, report};
    use rayon::prelude::*;
    let mut figs = compare::all(results, logs, envelopes, flight::MAX_POINTS);
    let duration_s = results.first().map_or(100.0, |r| r.scenario.duration_s);
    figs.extend(compare::beyond(beyond.0, beyond.1, beyond.2, duration_s, flight::MAX_POINTS));
    let sys = rotorlab::control::fbsc::load_system(None).map_err(|e| anyhow::anyhow!(e.to_string()))?;
    let fuzzy_figs = vec![
        ("fuzzy-surface".to_string(), fuzzy::surface(&sys, 120)?),
        ("fuzzy-memberships".to_string(), fuzzy::memberships(&sys)),
    ];
    // Section (f): the tunings' convergence and the test battery's Pareto view.
    let tuned_figs = match tuned {
        Some(t) => vec![
            (
                "tuned-convergence".to_string(),
                crate::figures::campaign::tuned_convergence(&rotorlab_experiment::tuned::convergence_curves()?),
            ),
            ("tuned-pareto".to_string(), crate::figures::campaign::pareto(&t.verdict)),
        ],
        None => Vec::new(),
    };
    figs.extend(tuned_figs.iter().cloned());
    let dir = out.join("figures");
    // The stems of this run's figure files, as the report lists them (not whatever else an
    // earlier run left in figures/).
    let mut stems: Vec<String> = figs.iter().chain(&fuzzy_figs).map(|(s, _)| s.clone()).collect();
    stems.sort();
    stems.dedup();
    // The figure files on all cores, and beside them the report (its inlined SVGs and the
    // interactive views' data): it was a fifth of this stage, alone on one core.
    let (written, html) = rayon::join(
        || {
            figs.par_iter()
                .chain(fuzzy_figs.par_iter())
                .map(|(stem, f)| plot::save(f, &dir, stem).map(|v| v.len()))
                .collect::<Result<Vec<usize>>>()
        },
        || -> Result<String> {
            // The report inlines the summary figures as SVG; the flights themselves are its
            // interactive views, their data embedded once (figures/explore.rs).
            let figs = compare::all(results, logs, envelopes, flight::REPORT_POINTS);
            let bars: Vec<_> = figs.into_iter().filter(|(s, _)| !s.starts_with("cmp-")).collect();
            let beyond_bars: Vec<_> = compare::beyond(beyond.0, beyond.1, beyond.2, duration_s, flight::REPORT_POINTS)
                .into_iter()
                .filter(|(s, _)| s == "beyond-bars")
                .collect();
            // A section without figures (beyond, when `--skip beyond` flew no contender) is left out.
            let sections = vec![
                ("Figures: IAE and chattering per controller".to_string(), bars),
                ("Figures: beyond the paper, every contender on the rigid body".to_string(), beyond_bars),
                ("Figures: tuned on equal budget, judged on the test battery".to_string(), tuned_figs.clone()),
                (
                    "Figures: the paper's fuzzy system".to_string(),
                    vec![("fuzzy-surface".to_string(), fuzzy::surface(&sys, 60)?), fuzzy_figs[1].clone()],
                ),
            ];
            let json = explore_json(results, binned, (beyond.0, beyond.1))?;
            report::html(
                "rotorlab: Abro et al. (2022) reproduced",
                md,
                ("Scenario (the embedded default each run starts from)", rotorlab::scenario::PAPER_HELIX_TOML),
                &sections,
                Some(&json),
                &stems,
            )
        },
    );
    let written = written?;
    // Written after the figure files it lists, as before.
    let html = html?;
    write_text(&out.join("report.html"), &html).context("writing report.html")?;
    Ok(written.iter().sum::<usize>() + 1)
}

/// A comparison group: id, title, duration, t_s, its trajectory, its (run id, label) members.
type GroupKey = (String, String, f64, f64, rotorlab::trajectory::BuiltTrajectory, Vec<(String, String)>);

/// The data of the report's interactive views: each matrix comparison (BSC, BSC-sat, FBSC on one
/// plant, trajectory, period, nominal or disturbed) and each cell beyond the paper (every
/// contender), the reference from the trajectory itself.
fn explore_json(
    results: &[CaseResult],
    logs: &std::collections::HashMap<String, crate::figures::explore::RunData>,
    beyond: (&[BeyondRow], &[Contender]),
) -> Result<String> {
    use crate::figures::explore::{data_json, ExploreGroup, ExploreRun};
    use rotorlab_experiment::paper::{plant_title, PaperController};
    // One built trajectory per group, kept alive for the groups that borrow it.
    let mut keys: Vec<GroupKey> = Vec::new();
    for cr in results.iter().filter(|c| c.case.controller == PaperController::Bsc) {
        let c = cr.case;
        let members: Vec<(String, String)> = PaperController::ALL
            .iter()
            .map(|k| (c.with(*k).id(), k.name().to_string()))
            .filter(|(id, _)| logs.contains_key(id))
            .collect();
        let title = format!(
            "{} {}, {} ms, {}: BSC, BSC-sat, FBSC",
            plant_title(c.plant),
            c.trajectory.name(),
            (c.control_period_s * 1000.0).round(),
            if c.disturbed { "disturbed" } else { "nominal" }
        );
        let tr = cr.scenario.build_trajectory().map_err(|e| anyhow::anyhow!("{e}"))?;
        keys.push((
            c.id().trim_end_matches(c.controller.name()).trim_end_matches('-').to_string(),
            title,
            cr.scenario.duration_s,
            cr.scenario.metrics.settle_time_s,
            tr,
            members,
        ));
    }
    let (rows, contenders) = beyond;
    for cell in rotorlab_experiment::beyond::cells() {
        let members: Vec<(String, String)> = contenders
            .iter()
            .filter_map(|c| rows.iter().find(|r| r.cell == cell && r.contender == c.label))
            .map(|r| (r.id(), r.contender.clone()))
            .filter(|(id, _)| logs.contains_key(id))
            .collect();
        let Some(first) = contenders.first() else { continue };
        let sc = rotorlab_experiment::beyond::scenario(
            cell,
            first,
            &rotorlab_experiment::paper::PaperSettings {
                duration_s: results.first().map_or(100.0, |r| r.scenario.duration_s),
                ..Default::default()
            },
        );
        let tr = sc.build_trajectory().map_err(|e| anyhow::anyhow!("{e}"))?;
        let title = format!("beyond the paper: rigid body {}, 1 ms, every contender", cell.name());
        keys.push((
            format!("beyond-{}", cell.name().replace(' ', "-")),
            title,
            sc.duration_s,
            sc.metrics.settle_time_s,
            tr,
            members,
        ));
    }
    let outcome_of = |id: &str| -> Option<f64> {
        results
            .iter()
            .find(|r| r.case.id() == id)
            .map(|r| r.outcome.diverged_at_s())
            .or_else(|| rows.iter().find(|r| r.id() == id).map(|r| r.outcome.diverged_at_s()))
            .flatten()
    };
    let groups: Vec<ExploreGroup> = keys
        .iter()
        .map(|(id, title, duration_s, settle_s, tr, members)| ExploreGroup {
            id: id.clone(),
            title: title.clone(),
            duration_s: *duration_s,
            settle_s: *settle_s,
            trajectory: tr,
            runs: members
                .iter()
                .filter_map(|(mid, label)| {
                    logs.get(mid).map(|data| ExploreRun { label: label.as_str(), data, diverged_at_s: outcome_of(mid) })
                })
                .collect(),
        })
        .collect();
    Ok(data_json(&groups))
}
