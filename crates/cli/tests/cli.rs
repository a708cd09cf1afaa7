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
    assert!(err.contains("cannot read scenario"));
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
    assert!(so.contains("diverged at t ="), "{so}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json["outcome"], "diverged");
    assert!(json["t_s"].as_f64().unwrap() > 0.0);
    assert!(json["reason"].is_string());
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(csv.lines().count() > 10);
    // No temporary files left behind.
    for e in std::fs::read_dir(&out).unwrap() {
        let n = e.unwrap().file_name().into_string().unwrap();
        assert!(!n.starts_with('.'), "left {n}");
    }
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
    assert!(so.contains("| x |") && so.contains("| tau_psi |"), "{so}");
    for f in ["timeseries.csv", "metrics.json", "scenario.toml"] {
        assert!(out.join(f).is_file(), "{f}");
    }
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
