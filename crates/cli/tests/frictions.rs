//! A new user's frictions (issue 38): `run`/`check` with a contender and `--set`, one overwrite
//! policy for every folder-writing command, `paper --logs`, the generated `--example` list.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-frictions-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// Runs the binary: (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_rotorlab")).args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

fn expect(args: &[&str], code: i32) -> (String, String) {
    let (c, so, se) = run(args);
    assert_eq!(c, code, "{args:?}: exit {c}\nstdout: {so}\nstderr: {se}");
    assert!(!se.contains("panicked"), "{se}");
    (so, se)
}

/// The default scenario cut to `secs` seconds.
fn short_scenario(dir: &Path, name: &str, secs: f64) -> PathBuf {
    let (text, _) = expect(&["scenario"], 0);
    let text = text
        .replace("duration_s = 100.0", &format!("duration_s = {secs}"))
        .replace("settle_time_s = 10.0", &format!("settle_time_s = {}", secs / 2.0))
        .replace("name = \"paper-helix-bsc\"", &format!("name = \"{name}\""));
    write(dir, &format!("{name}.toml"), &text)
}

const CONTENDERS: &str = "[[contender]]\nlabel = \"pid-soft\"\nkind = \"pid\"\npos_p = [0.5, 0.5, 0.8]\n";

#[test]
fn run_flies_a_contender_with_sets_and_its_folder_reproduces_it() {
    let d = tmp("contender");
    let sc = short_scenario(&d, "short", 2.0);
    let cf = write(&d, "c.toml", CONTENDERS);
    let (s, c) = (sc.to_str().unwrap(), cf.to_str().unwrap());
    let out = d.join("a");
    let o = out.to_str().unwrap();
    let args = ["run", s, "--contenders", c, "--contender", "pid-soft", "--set", "vehicle.mass_kg=0.9"];
    let (so, _) = expect(&[&args[..], &["--no-figures", "--out", o]].concat(), 0);
    assert!(so.contains("pid-soft"), "{so}");
    let written = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    assert!(written.contains("name = \"short-pid-soft\"") && written.contains("kind = \"pid\""), "{written}");
    assert!(written.contains("mass_kg = 0.9"), "{written}");
    // The run folder's scenario.toml flies the same flight to the same bytes.
    let again = d.join("b");
    let rec = out.join("scenario.toml");
    expect(&["run", rec.to_str().unwrap(), "--no-figures", "-q", "--out", again.to_str().unwrap()], 0);
    for f in ["timeseries.csv", "metrics.json", "scenario.toml"] {
        assert!(std::fs::read(out.join(f)).unwrap() == std::fs::read(again.join(f)).unwrap(), "{f} differs");
    }
    // `check` takes the same flags.
    let (so, _) = expect(&["check", s, "--contenders", c, "--contender", "pid-soft", "--set", "duration_s=3.0"], 0);
    assert!(so.contains("pid-soft") && so.contains("3 s"), "{so}");
    // An unknown label lists the labels present; an unknown key is named; a bad form is explained.
    let (_, err) = expect(&["run", s, "--contenders", c, "--contender", "pid-sfot", "--out", o], 2);
    assert!(err.contains("--contender pid-sfot") && err.contains("pid-soft") && err.contains("se3"), "{err}");
    let (_, err) = expect(&["check", s, "--set", "vehicle.mass_kgg=1.0"], 2);
    assert!(err.contains("--set vehicle.mass_kgg") && err.contains("unknown field `mass_kgg`"), "{err}");
    let (_, err) = expect(&["check", s, "--set", "vehicle.mass_kg=-1.0"], 2);
    assert!(err.contains("vehicle.mass_kg") && err.contains("positive"), "{err}");
    let (_, err) = expect(&["check", s, "--set", "vehicle.mass_kg"], 2);
    assert!(err.contains("--set") && err.contains("KEY=VALUE"), "{err}");
    // --contenders alone names no contender.
    let (_, err) = expect(&["check", s, "--contenders", c], 2);
    assert!(err.contains("--contender"), "{err}");
}

/// Every command that writes a folder refuses one holding something else, naming --force and the
/// README's section; --force overwrites; a rerun of the same job overwrites its own.
#[test]
fn every_folder_writing_command_follows_one_overwrite_policy() {
    let d = tmp("policy");
    let sc = short_scenario(&d, "short", 1.0);
    let s = sc.to_str().unwrap();
    let foreign = |name: &str| -> String {
        let f = d.join(name);
        std::fs::create_dir_all(&f).unwrap();
        std::fs::write(f.join("notes.txt"), "mine").unwrap();
        f.to_str().unwrap().to_string()
    };
    let refused = |args: &[&str]| {
        let (_, err) = expect(args, 2);
        assert!(err.contains("--force") && err.contains("Output folders"), "{args:?}: {err}");
    };
    // Two runs to compare, and a sweep of two shards to merge.
    let (ra, rb) = (d.join("ra"), d.join("rb"));
    expect(&["run", s, "-q", "--no-figures", "--out", ra.to_str().unwrap()], 0);
    expect(&["run", s, "-q", "--no-figures", "--out", rb.to_str().unwrap(), "--set", "vehicle.mass_kg=0.9"], 0);
    let spec = write(
        &d,
        "s.toml",
        "flights = 2\nseed = 1\ncontrollers = [\"bsc\"]\n[set]\nduration_s = 1.0\n\"metrics.settle_time_s\" = 0.5\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"uniform\"\nmin = 0.7\nmax = 0.9\n",
    );
    let sp = spec.to_str().unwrap();
    let shard = d.join("shard");
    expect(&["sweep", sp, "-q", "--out", shard.to_str().unwrap()], 0);
    let shard_csv = shard.join("sweep.csv");
    let fis = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzzy/assets/abro2022_fbsc.fcl");
    let battery = write(
        &d,
        "b.toml",
        "name = \"b\"\nversion = 1\n[[condition]]\nname = \"c\"\ntrajectory = \"helix\"\nstart = \"x\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\n",
    );
    let tune = write(
        &d,
        "t.toml",
        &format!("contender = \"pid\"\nbudget = 4\n[cost]\niae_xyz = 1.0\n[[parameter]]\nname = \"p\"\npath = \"controller.pos_p[0]\"\nmin = 0.2\nmax = 5.0\n[train]\nscenarios = [\"{s}\"]\n[test]\nscenarios = [\"{s}\"]\n"),
    );
    let (b, t) = (battery.to_str().unwrap(), tune.to_str().unwrap());
    let (a, bb) = (ra.to_str().unwrap(), rb.to_str().unwrap());
    let csv = shard_csv.to_str().unwrap();
    // Refused before anything flies, each naming --force (a folder of someone's notes).
    for (i, cmd) in [
        vec!["run", s, "-q", "--no-figures"],
        vec!["compare", a, bb],
        vec!["fuzzy", "plot", fis],
        vec!["merge", csv],
        vec!["sweep", sp, "-q"],
        vec!["tune", t, "-q"],
        vec!["paper", "--duration", "1", "--skip", "beyond,tuned", "--no-figures", "-q"],
        vec!["robustness", "--duration", "31", "-q"],
        vec!["battery", b, "--no-tuned", "-q"],
        vec!["ablate", b, "-q"],
        vec!["fbsc-sweep", "--duration", "1", "-q"],
    ]
    .into_iter()
    .enumerate()
    {
        let o = foreign(&format!("f{i}"));
        refused(&[&cmd[..], &["--out", &o]].concat());
        assert_eq!(std::fs::read_to_string(Path::new(&o).join("notes.txt")).unwrap(), "mine");
        // --force writes (the cheap commands are flown; the others share the same helper).
        if i <= 6 {
            expect(&[&cmd[..], &["--out", &o, "--force"]].concat(), 0);
            // A rerun of the same job overwrites its own output (sweep and tune: --resume or --force).
            let again = [&cmd[..], &["--out", &o]].concat();
            match cmd[0] {
                "sweep" | "tune" => {
                    let (_, err) = expect(&again, 2);
                    assert!(err.contains("--resume") && err.contains("--force"), "{err}");
                    expect(&[&again[..], &["--resume"]].concat(), 0);
                }
                _ => {
                    expect(&again, 0);
                }
            }
        }
    }
    // Another command's folder is refused too, and a run of another scenario.
    refused(&["compare", a, bb, "--out", a]);
    let (_, err) = expect(&["run", s, "-q", "--no-figures", "--out", bb], 2);
    assert!(err.contains("different scenario"), "{err}");
}

#[test]
fn paper_logs_none_keeps_metrics_and_says_the_size() {
    let d = tmp("logs");
    let out = d.join("p");
    let o = out.to_str().unwrap();
    let (so, _) = expect(&["paper", "--duration", "1", "--skip", "beyond,tuned", "--logs", "none", "--out", o], 0);
    assert!(so.contains(&format!("{o} holds")) && so.contains("no logs"), "{so}");
    let run_dir = out.join("paper-helix-nominal-1ms-bsc");
    assert!(run_dir.join("metrics.json").is_file() && !run_dir.join("timeseries.csv").exists());
    assert!(out.join("report.html").is_file());
    // Nothing to draw: said, exit 2, no panic.
    let (_, err) = expect(&["plot", run_dir.to_str().unwrap()], 2);
    assert!(err.contains("--logs none"), "{err}");
    // The default thins each run's log to 10 Hz.
    let t = d.join("t");
    expect(
        &["paper", "--duration", "1", "--skip", "beyond,tuned", "--no-figures", "-q", "--out", t.to_str().unwrap()],
        0,
    );
    let rows = std::fs::read_to_string(t.join("paper-helix-nominal-1ms-bsc/timeseries.csv")).unwrap().lines().count();
    assert_eq!(rows, 1 + 11, "a header and 0.0, 0.1, ..., 1.0 s");
}

#[test]
fn scenario_help_lists_every_example_and_run_reports_name_their_scenario() {
    let (_, err) = expect(&["scenario", "--example", "nope"], 2);
    let names = err.split("expected one of ").nth(1).unwrap().trim();
    let (help, _) = expect(&["scenario", "--help"], 0);
    let names: Vec<&str> = names.split(", ").collect();
    assert!(names.len() >= 13, "{names:?}");
    for n in names {
        assert!(help.contains(n), "scenario --help lacks {n}:\n{help}");
    }
    let d = tmp("heading");
    let sc = short_scenario(&d, "mine", 1.0);
    let out = d.join("r");
    expect(&["run", sc.to_str().unwrap(), "-q", "--out", out.to_str().unwrap()], 0);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(!html.contains("embedded default") && html.contains("Scenario as flown"));
}
