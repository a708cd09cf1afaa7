//! The binary end to end: exit codes, messages that name the field, files written.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rotorlab"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn default_scenario() -> String {
    let out = bin().arg("scenario").output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

fn run_expect(args: &[&str], code: i32) -> (String, String) {
    let out = bin().args(args).output().unwrap();
    let (so, se) =
        (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned());
    assert_eq!(out.status.code(), Some(code), "args {args:?}\nstdout {so}\nstderr {se}");
    (so, se)
}

#[test]
fn bad_scenarios_exit_2_and_name_the_field() {
    let d = tmp("bad");
    let base = default_scenario();
    let cases = [
        ("neg_mass.toml", base.replace("mass_kg = 0.8", "mass_kg = -0.8"), "vehicle.mass_kg"),
        ("zero_period.toml", base.replace("control_period_s = 0.001", "control_period_s = 0.0"), "control_period_s"),
        ("unknown.toml", base.replace("[trajectory]", "[trajectory]\nradius = 2.0"), "unknown field `radius`"),
        ("nan_gain.toml", base.replace("k5 = 0.154", "k5 = nan"), "controller.gains.k5"),
        ("wrong_type.toml", base.replace("alpha6 = 14.6", "alpha6 = \"fast\""), "line"),
    ];
    for (name, body, needle) in cases {
        let p = write(&d, name, &body);
        let out = d.join(format!("out-{name}"));
        let (_, err) = run_expect(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()], 2);
        assert!(err.contains(needle), "{name}: `{err}` should name `{needle}`");
        assert!(err.contains("line "), "{name}: `{err}` should give the line");
        assert!(!out.exists(), "{name}: no output for bad input");
    }
    let (_, err) = run_expect(&["run", "/nonexistent/scenario.toml"], 2);
    assert!(err.contains("scenario: cannot read"), "{err}");
    run_expect(&["run", "--bogus-flag"], 2);
}

#[test]
fn a_diverging_scenario_exits_1_and_still_writes() {
    let d = tmp("diverge");
    let body = default_scenario()
        .replace("model = \"paper\"", "model = \"rigid_body\"")
        .replace("control_period_s = 0.001", "control_period_s = 0.01");
    let p = write(&d, "div.toml", &body);
    let out = d.join("out");
    let (so, _) = run_expect(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()], 1);
    assert!(so.contains("diverged at ") && so.contains(" s ("), "{so}");
    // Diverged before t_s: no steady-state numbers, a dash and the reason.
    assert!(so.contains("| - | - | - |") && so.contains("before t_s"), "{so}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json["outcome"], "diverged");
    assert!(json["t_s"].as_f64().unwrap() > 0.0);
    assert!(json["reason"].is_string());
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(csv.lines().count() > 10);
    // No temporary files left behind (the folder's job marker is no temporary: README, "Output folders").
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().into_string().unwrap();
        assert!(!n.starts_with('.') || n == ".rotorlab-job.json", "left {n}");
    }
}

/// A folder written by one scenario is not silently overwritten by another (two files copied
/// from one template keep its name); `--force` overwrites; `--no-figures` removes stale figures.
#[test]
fn an_output_folder_of_another_scenario_is_not_overwritten() {
    let d = tmp("guard");
    let short = default_scenario()
        .replace("duration_s = 100.0", "duration_s = 2.0")
        .replace("settle_time_s = 10.0", "settle_time_s = 1.0");
    let other = short.replace("duration_s = 2.0", "duration_s = 2.5");
    let (a, b) = (write(&d, "a.toml", &short), write(&d, "b.toml", &other));
    let out = d.join("out");
    let o = out.to_str().unwrap();
    run_expect(&["run", a.to_str().unwrap(), "--out", o, "-q"], 0);
    assert!(out.join("figures").is_dir());
    // The same scenario again is a rerun: fine.
    run_expect(&["run", a.to_str().unwrap(), "--out", o, "-q"], 0);
    let (_, err) = run_expect(&["run", b.to_str().unwrap(), "--out", o, "-q"], 2);
    assert!(err.contains("different scenario") && err.contains("--force"), "{err}");
    run_expect(&["run", b.to_str().unwrap(), "--out", o, "-q", "--force", "--no-figures"], 0);
    assert!(!out.join("figures").exists(), "stale figures left beside the new run");
    assert!(std::fs::read_to_string(out.join("scenario.toml")).unwrap().contains("duration_s = 2.5"));
}

#[test]
fn a_short_flight_writes_everything_and_exits_0() {
    let d = tmp("ok");
    let body = default_scenario()
        .replace("duration_s = 100.0", "duration_s = 3.0")
        .replace("settle_time_s = 10.0", "settle_time_s = 1.0");
    let p = write(&d, "ok.toml", &body);
    let out = d.join("out");
    let (so, _) = run_expect(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()], 0);
    assert!(so.contains("| x (m) |") && so.contains("| tau_psi (N m) |") && so.contains("RMSE (u)"), "{so}");
    for f in ["timeseries.csv", "metrics.json", "scenario.toml", "report.html"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"explore-data\"") && html.contains("<td>x (m)</td>"));
    // The scenario as flown parses again.
    let again = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    let p2 = write(&d, "again.toml", &again);
    run_expect(&["run", p2.to_str().unwrap(), "--out", d.join("out2").to_str().unwrap(), "-q"], 0);
    assert_eq!(
        std::fs::read(out.join("timeseries.csv")).unwrap(),
        std::fs::read(d.join("out2/timeseries.csv")).unwrap()
    );
}

#[test]
fn help_explains_every_subcommand() {
    let (so, _) = run_expect(&["--help"], 0);
    for s in ["run", "scenario"] {
        assert!(so.contains(s), "{so}");
    }
    let (so, _) = run_expect(&["run", "--help"], 0);
    assert!(so.contains("--out") && so.contains("SCENARIO"));
}

fn read_dir_files(root: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                v.push((p.strip_prefix(root).unwrap().display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

#[test]
fn paper_matrix_is_deterministic_and_its_summary_matches_the_time_series() {
    let d = tmp("paper");
    let (a, b) = (d.join("a"), d.join("b"));
    run_expect(&["paper", "--duration", "3", "--full-rate", "-q", "--out", a.to_str().unwrap()], 0);
    run_expect(&["paper", "--duration", "3", "--full-rate", "-q", "--out", b.to_str().unwrap()], 0);
    let (fa, fb) = (read_dir_files(&a), read_dir_files(&b));
    assert_eq!(fa.len(), fb.len());
    assert!(fa.len() >= 48 * 3 + 2, "{} files", fa.len());
    let mut timings = 0;
    for ((na, ca), (nb, cb)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        // An optimiser's wall-clock solve times are the machine's: the one file that differs.
        if na.ends_with("timing.json") {
            timings += 1;
            continue;
        }
        assert!(ca == cb, "{na} differs between two runs");
    }
    assert_eq!(timings, 4, "NMPC's four cells of section (e) keep their solve times apart");
    // Every number of summary.csv equals the one recomputed from that run's timeseries.csv.
    let summary = std::fs::read_to_string(a.join("summary.csv")).unwrap();
    let mut lines = summary.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut checked = 0;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let id = cells[0];
        let run_dir = a.join(id);
        let sc = rotorlab::scenario::Scenario::from_toml_str(
            &std::fs::read_to_string(run_dir.join("scenario.toml")).unwrap(),
        )
        .unwrap();
        let csv = std::fs::File::open(run_dir.join("timeseries.csv")).unwrap();
        let log = rotorlab_experiment::timeseries::read_csv(csv, id, sc.control_period_s).unwrap();
        let m = rotorlab::metrics::compute(&log, &rotorlab::run::metrics_config(&sc));
        let get = |name: &str| cells[col(name)].parse::<f64>().unwrap();
        for (c, t) in m.tracking.iter() {
            assert_eq!(get(&format!("iae_{c}")), t.whole.iae, "{id} iae_{c}");
            assert_eq!(get(&format!("rmse_{c}_after_ts")), t.after_settle.rmse, "{id}");
        }
        for (i, x) in m.inputs.iter() {
            assert_eq!(get(&format!("energy_{i}")), x.energy, "{id} energy_{i}");
            assert_eq!(get(&format!("tv_{i}")), x.total_variation, "{id} tv_{i}");
        }
        checked += 1;
    }
    assert_eq!(checked, 48);
    let md = std::fs::read_to_string(a.join("summary.md")).unwrap();
    for needle in [
        "## (a) Tables 4 and 5",
        "## (b) Every run",
        "## (c) Control energy",
        "## (d) The paper's claims",
        "FBSC lowers chattering",
    ] {
        assert!(md.contains(needle), "summary.md lacks {needle}");
    }

    // The matrix alone (`--skip beyond,tuned`) flies the same 48 flights to the same bytes, and
    // writes nothing of the sections it left out.
    let c = d.join("c");
    let (so, _) = run_expect(
        &[
            "paper",
            "--duration",
            "3",
            "--full-rate",
            "--skip",
            "beyond,tuned",
            "--no-figures",
            "--out",
            c.to_str().unwrap(),
        ],
        0,
    );
    assert!(so.contains("48 runs of the matrix in") && so.contains("(beyond, tuned skipped)"), "{so}");
    let fc = read_dir_files(&c);
    let matrix_of = |files: &[(String, Vec<u8>)]| -> Vec<(String, Vec<u8>)> {
        files.iter().filter(|(n, _)| n.starts_with("paper-") || n.starts_with("rigid-")).cloned().collect()
    };
    assert_eq!(matrix_of(&fc).len(), 48 * 3);
    assert!(matrix_of(&fc) == matrix_of(&fa), "the matrix's run folders differ from the whole job's");
    let names: Vec<&str> = fc.iter().map(|(n, _)| n.as_str()).collect();
    // The run folders, summary.csv and summary.md, and the folder's job marker (README, "Output folders").
    assert_eq!(names.len(), 48 * 3 + 3, "{names:?}");
    assert!(names.contains(&".rotorlab-job.json"), "{names:?}");
    assert!(fc.iter().any(|(n, b)| n == "summary.csv" && fa.iter().any(|(m, a)| m == n && a == b)));
    let md_c = std::fs::read_to_string(c.join("summary.md")).unwrap();
    assert!(md_c.contains("## (d) The paper's claims") && md_c.contains("## Sections left out"), "{md_c}");
    assert!(!md_c.contains("## (e)") && !md_c.contains("## (f)"));
    assert!(md.contains("## (e) Beyond the paper") && md.contains("## (f) Tuned") && !md.contains("Sections left out"));

    // One section skipped: the other's files are written, the skipped one's are not.
    let e = d.join("e");
    let (so, _) =
        run_expect(&["paper", "--duration", "3", "--skip", "tuned", "--no-figures", "--out", e.to_str().unwrap()], 0);
    // Its stdout follows summary.md's sections in order, the ranking under (e), not in (d)'s list.
    let at = |h: &str| so.find(h).unwrap_or_else(|| panic!("stdout lacks {h}: {so}"));
    assert!(at("## (a)") < at("## (b)") && at("## (b)") < at("## (d)") && at("## (d)") < at("## (e)"), "{so}");
    assert!(at("### Divergences") < at("## (e)") && at("## (e)") < at("- **Where does FBSC rank**"), "{so}");
    assert!(e.join("summary_beyond.csv").is_file() && e.join("beyond").is_dir());
    assert!(!e.join("summary_tuned.csv").exists());
    // --contenders feeds the section --skip beyond leaves out: refused before anything flies.
    let f = d.join("f");
    let (_, se) =
        run_expect(&["paper", "--skip", "beyond", "--contenders", "x.toml", "-q", "--out", f.to_str().unwrap()], 2);
    assert!(se.contains("--contenders") && se.contains("--skip beyond"), "{se}");
    assert!(!f.exists(), "nothing is written for a refused command");
}

#[test]
fn fuzzy_subcommands_evaluate_convert_and_refuse_bad_input() {
    let d = tmp("fuzzy");
    let asset = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzzy/assets/abro2022_fbsc.fis");
    let (so, _) = run_expect(&["fuzzy", "eval", asset, "ls=0.1", "dls=-0.05"], 0);
    let v: f64 = so.trim().strip_prefix("u = ").unwrap().parse().unwrap();
    assert!((v - 0.05).abs() < 1e-12, "{so}");
    let out = d.join("p.fcl");
    run_expect(&["fuzzy", "convert", asset, out.to_str().unwrap()], 0);
    let (so2, _) = run_expect(&["fuzzy", "eval", out.to_str().unwrap(), "ls=0.1", "dls=-0.05"], 0);
    assert_eq!(so, so2);
    let mut child = bin()
        .args(["fuzzy", "eval", asset, "--csv"])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(child.stdin.as_mut().unwrap(), b"dls,ls\n-0.05,0.1\n0.6,0.6\n").unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert_eq!(rows[0], "u");
    assert!((rows[1].parse::<f64>().unwrap() - 0.05).abs() < 1e-12);
    assert!((rows[2].parse::<f64>().unwrap() - 0.6).abs() < 1e-12);
    let (_, err) = run_expect(&["fuzzy", "eval", asset, "ls=0.1"], 2);
    assert!(err.contains("missing input `dls"), "{err}");
    let bad = write(&d, "bad.fis", "[System]\nName='x'\nType='fuzzy'\n");
    let (_, err) = run_expect(&["fuzzy", "eval", bad.to_str().unwrap(), "a=1"], 2);
    assert!(err.contains("bad.fis") && err.contains("line 3"), "{err}");
}

#[test]
fn sweep_and_merge_from_the_command_line() {
    let d = tmp("sweepcli");
    let spec = write(
        &d,
        "s.toml",
        "flights = 12\nseed = 5\ncontrollers = [\"bsc\", \"bsc_sat\"]\n[set]\nduration_s = 1.0\ncontrol_period_s = 0.01\n\"metrics.settle_time_s\" = 0.5\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"uniform\"\nmin = 0.7\nmax = 0.9\n",
    );
    let whole = d.join("whole");
    run_expect(&["sweep", spec.to_str().unwrap(), "--out", whole.to_str().unwrap(), "-q", "--threads", "1"], 0);
    for f in ["sweep.csv", "summary.md", "summary.csv", "spec.toml"] {
        assert!(whole.join(f).is_file(), "{f}");
    }
    let mut shards = Vec::new();
    for k in 1..=2 {
        let o = d.join(format!("s{k}"));
        run_expect(
            &["sweep", spec.to_str().unwrap(), "--shard", &format!("{k}/2"), "--out", o.to_str().unwrap(), "-q"],
            0,
        );
        shards.push(o.join("sweep.csv").to_str().unwrap().to_string());
    }
    let merged = d.join("merged");
    let mut args = vec!["merge".to_string()];
    args.extend(shards);
    args.extend(["--out".to_string(), merged.to_str().unwrap().to_string()]);
    run_expect(&args.iter().map(String::as_str).collect::<Vec<_>>(), 0);
    assert_eq!(std::fs::read(whole.join("sweep.csv")).unwrap(), std::fs::read(merged.join("sweep.csv")).unwrap());
    assert_eq!(std::fs::read(whole.join("summary.csv")).unwrap(), std::fs::read(merged.join("summary.csv")).unwrap());
    let (_, err) =
        run_expect(&["sweep", spec.to_str().unwrap(), "--shard", "3/2", "--out", d.join("x").to_str().unwrap()], 2);
    assert!(err.contains("--shard 3/2"), "{err}");
    let bad = write(
        &d,
        "bad.toml",
        "flights = 3\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"normal\"\nmean = 0.8\nstd = -1.0\n",
    );
    let (_, err) = run_expect(&["sweep", bad.to_str().unwrap(), "--out", d.join("y").to_str().unwrap()], 2);
    assert!(err.contains("vary[0].std"), "{err}");
}

#[test]
fn robustness_writes_its_table() {
    let d = tmp("rob");
    let (so, _) = run_expect(&["robustness", "--duration", "31", "--out", d.to_str().unwrap(), "-q"], 0);
    assert!(so.is_empty());
    let md = std::fs::read_to_string(d.join("robustness.md")).unwrap();
    for f in [
        "wind (constant, +x)",
        "Dryden turbulence",
        "gust",
        "payload pick-up",
        "rotor 1 loss",
        "parametric mismatch",
        "sensing",
        "actuation limits",
    ] {
        assert!(md.contains(f), "robustness.md lacks {f}");
    }
    let csv = std::fs::read_to_string(d.join("robustness.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * rotorlab_experiment::robustness::cases().len());
}

/// Progress when stderr is not a terminal (a cluster log): lines with the count, rate and ETA,
/// from every campaign, and a resumed sweep says where it restarts.
#[test]
fn campaigns_report_progress_in_a_log() {
    let d = tmp("progress");
    let o = d.join("r");
    let (_, err) = run_expect(&["robustness", "--duration", "31", "--out", o.to_str().unwrap()], 0);
    let n = 3 * rotorlab_experiment::robustness::cases().len();
    assert!(err.contains(&format!("robustness: {n}/{n} flights (100.0 %)")) && err.contains("ETA"), "{err}");
    assert!(o.join("figures/robustness.svg").is_file() && o.join("figures/robustness.png").is_file());
    let spec = write(&d, "s.toml", "flights = 6\nseed = 1\ncontrollers = [\"bsc\"]\n[set]\nduration_s = 2.0\n\"metrics.settle_time_s\" = 1.0\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"uniform\"\nmin = 0.7\nmax = 0.9\n");
    let out = d.join("sw");
    let (_, err) = run_expect(&["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap()], 0);
    assert!(err.contains("sweep: 6/6 flights"), "{err}");
    assert!(out.join("figures/sweep.svg").is_file());
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("failure rate [95 % CI]") && summary.contains("0.000 [0.000, 0.390]"), "{summary}");
    let (_, err) = run_expect(&["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--resume"], 0);
    assert!(err.contains("resuming: 6 of 6 flights already in sweep.csv"), "{err}");
}

/// `rotorlab compare` overlays any written runs: figures, a table, a report with the data.
#[test]
fn compare_overlays_written_runs() {
    let d = tmp("compare");
    let short = default_scenario()
        .replace("duration_s = 100.0", "duration_s = 3.0")
        .replace("settle_time_s = 10.0", "settle_time_s = 1.0");
    let fbsc = short
        .replace("name = \"paper-helix-bsc\"", "name = \"paper-helix-fbsc-x\"")
        .replace("kind = \"sgn\"", "kind = \"fuzzy\"\nboundary = [0.2, 0.2, 0.2, 0.2]");
    let (a, b) = (write(&d, "a.toml", &short), write(&d, "b.toml", &fbsc));
    let (ra, rb) = (d.join("bsc"), d.join("fbsc"));
    run_expect(&["run", a.to_str().unwrap(), "--out", ra.to_str().unwrap(), "-q", "--no-figures"], 0);
    run_expect(&["run", b.to_str().unwrap(), "--out", rb.to_str().unwrap(), "-q", "--no-figures"], 0);
    let out = d.join("cmp");
    let (so, _) =
        run_expect(&["compare", ra.to_str().unwrap(), rb.to_str().unwrap(), "--out", out.to_str().unwrap()], 0);
    assert!(so.contains("| bsc | bsc | paper | flew |") && so.contains("| fbsc | fbsc | paper | flew |"), "{so}");
    for f in ["compare.md", "report.html", "figures/compare-errors.svg", "figures/compare-path.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("id=\"explore-data\""));
    let (_, err) = run_expect(&["compare", ra.to_str().unwrap(), d.join("nope").to_str().unwrap()], 2);
    assert!(err.contains("scenario.toml"), "{err}");
}

/// `compare` labels a diverged run with its outcome and reason and never sets its whole-flight
/// metrics (integrated over a shorter time) beside a full flight's; a table over the span every
/// run flew compares them like for like (issue 35, defect 3).
#[test]
fn compare_never_ranks_a_diverged_run_by_its_shorter_integrals() {
    let d = tmp("compare-diverged");
    let base = default_scenario()
        .replace("duration_s = 100.0", "duration_s = 5.0")
        .replace("settle_time_s = 10.0", "settle_time_s = 2.0");
    let ok = write(&d, "ok.toml", &base);
    // BSC (sgn) at 10 ms on the rigid body tips over near 1.2 s.
    let bad = write(
        &d,
        "bad.toml",
        &base
            .replace("control_period_s = 0.001", "control_period_s = 0.01")
            .replace("model = \"paper\" ", "model = \"rigid_body\" "),
    );
    let (ok_dir, bad_dir, out) = (d.join("ok"), d.join("bad"), d.join("cmp"));
    run_expect(&["run", "-q", "--no-figures", "--out", ok_dir.to_str().unwrap(), ok.to_str().unwrap()], 0);
    run_expect(&["run", "-q", "--no-figures", "--out", bad_dir.to_str().unwrap(), bad.to_str().unwrap()], 1);
    let (so, _) = run_expect(
        &["compare", "--out", out.to_str().unwrap(), ok_dir.to_str().unwrap(), bad_dir.to_str().unwrap()],
        0,
    );
    let row = |label: &str| so.lines().find(|l| l.starts_with(&format!("| {label} |"))).unwrap().to_string();
    let bad_row = row("bad");
    assert!(bad_row.contains("diverged at") && bad_row.contains("tilt"), "{bad_row}");
    let cells: Vec<&str> = bad_row.split('|').map(str::trim).collect();
    assert_eq!(cells[6..10], ["-", "-", "-", "-"], "a diverged run's whole-flight metrics are left out: {bad_row}");
    assert!(row("ok").contains("| flew |"), "{}", row("ok"));
    assert!(so.contains("which every run flew"), "the common-span table: {so}");
}

/// An NMPC run's folder: its solves and iterations in metrics.json (the same on a rerun), its
/// wall-clock solve times apart in timing.json; a run of a law in the same folder removes it.
#[test]
fn an_nmpc_run_keeps_its_solves_in_metrics_and_its_solve_times_in_timing() {
    let d = tmp("nmpc-timing");
    let body = default_scenario()
        .replace("model = \"paper\"", "model = \"rigid_body\"")
        .replace("duration_s = 100.0", "duration_s = 5.0")
        .replace("settle_time_s = 10.0", "settle_time_s = 2.0");
    // The backstepping tables that follow would not belong to NMPC: cut the controller section.
    let start = body.find("[controller]").unwrap();
    let end = body[start..].find("\n[trajectory]").map(|i| start + i).unwrap();
    let body = format!("{}[controller]\nkind = \"nmpc\"\n{}", &body[..start], &body[end..]);
    let p = write(&d, "nmpc.toml", &body);
    let out = d.join("out");
    let args = ["run", p.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-figures", "--force"];
    let (so, _) = run_expect(&args, 0);
    assert!(so.contains("251 solves") && so.contains("timing.json"), "{so}");
    let json = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(f)).unwrap()).unwrap()
    };
    let m = json("metrics.json");
    assert_eq!(m["optimizer"]["solves"], 251, "{m}");
    assert!(m["optimizer"]["iterations_max"].as_u64().unwrap() >= 1);
    assert!(m["optimizer"].get("solve_time").is_none(), "wall clock kept out of metrics.json");
    let t = json("timing.json");
    assert_eq!(t["solves"], 251);
    let q = &t["solve_time"];
    let (med, p99, max) = (q["median_s"].as_f64().unwrap(), q["p99_s"].as_f64().unwrap(), q["max_s"].as_f64().unwrap());
    assert!(0.0 < med && med <= p99 && p99 <= max, "{t}");
    let first = std::fs::read(out.join("metrics.json")).unwrap();
    run_expect(&args, 0);
    assert_eq!(std::fs::read(out.join("metrics.json")).unwrap(), first, "metrics.json reruns to the byte");
    // The same folder flown by a law without an optimiser: no stale timing.json.
    let p2 = write(
        &d,
        "bsc.toml",
        &default_scenario()
            .replace("duration_s = 100.0", "duration_s = 5.0")
            .replace("settle_time_s = 10.0", "settle_time_s = 2.0"),
    );
    run_expect(&["run", p2.to_str().unwrap(), "--out", out.to_str().unwrap(), "--no-figures", "--force"], 0);
    assert!(!out.join("timing.json").exists());
}
