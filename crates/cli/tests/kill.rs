//! kill -9 at moments spread over a run (seeded, so the test is repeatable in what it tries):
//! `paper` and `run` never leave a final file half-written, and `sweep` killed and resumed again and again
//! never loses a finished flight and ends equal to an uninterrupted sweep.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-kill-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn rotorlab(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_rotorlab"));
    c.args(args).stdout(Stdio::null()).stderr(Stdio::null());
    c
}

/// Starts `args`, kills it with SIGKILL after `ms` (if still running); true if it was killed.
fn kill_after(args: &[&str], ms: u64) -> bool {
    let mut child = rotorlab(args).spawn().unwrap();
    std::thread::sleep(Duration::from_millis(ms));
    let killed = child.try_wait().unwrap().is_none();
    let _ = child.kill(); // SIGKILL on Unix
    let _ = child.wait();
    killed
}

/// Every file under `dir` that a run writes is whole: JSON parses, TOML parses, CSV rows all have
/// the header's field count, and no temporary survives except beside a killed write.
fn assert_whole(dir: &Path) {
    for e in walk(dir) {
        let name = e.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue; // a killed write's temporary: never a final name
        }
        let text = std::fs::read_to_string(&e).unwrap_or_default();
        if name.ends_with(".json") {
            assert!(serde_json::from_str::<serde_json::Value>(&text).is_ok(), "{} is half-written", e.display());
        } else if name.ends_with(".toml") {
            assert!(rotorlab::Scenario::from_toml_str(&text).is_ok(), "{} is half-written", e.display());
        } else if name == "timeseries.csv" {
            let mut lines = text.lines();
            let n = lines.next().map(|h| h.split(',').count()).unwrap_or(0);
            assert!(n > 0 && text.ends_with('\n'), "{} is half-written", e.display());
            assert!(lines.all(|l| l.split(',').count() == n), "{} has a torn row", e.display());
        }
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn a_killed_paper_run_leaves_no_half_written_file() {
    let d = tmp("paper");
    let out = d.join("paper");
    let o = out.to_str().unwrap();
    // Moments from the first flights to the figures and the report.
    for ms in [150, 600, 1500, 3000] {
        kill_after(&["paper", "--duration", "20", "-q", "--out", o], ms);
        assert_whole(&out);
    }
}

/// `run` writes timeseries.csv while the vehicle flies, into a temporary: killed at moments from
/// the flight to the figures, it leaves no half-written final file; the next run removes a killed
/// run's temporaries (a log's and a figure's are planted, so that this does not hang on when the
/// kills land) and leaves the whole folder with no temporary.
#[test]
fn a_killed_run_leaves_no_half_written_file_and_the_next_run_clears_its_temporary() {
    let d = tmp("run");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    for ms in [20, 60, 120, 200] {
        kill_after(&["run", "-q", "--out", o], ms);
        assert_whole(&out);
    }
    // A pid above the kernel's pid_max (4194304) never runs: a killed run's temporaries, the
    // log's and a figure's (a kill that lands while the figures are written: on a fast host the
    // 120 and 200 ms kills do, and a figure's temporary once outlived the next run).
    std::fs::create_dir_all(out.join("figures")).unwrap();
    std::fs::write(out.join(".timeseries.csv.tmp4999999"), "t,x\n0.0,1").unwrap();
    std::fs::write(out.join("figures").join(".positions.png.tmp4999999"), "half a png").unwrap();
    assert!(rotorlab(&["run", "-q", "--out", o]).status().unwrap().success());
    assert_whole(&out);
    // Hidden files but the folder's job marker (README, "Output folders").
    let hidden =
        |p: &PathBuf| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.') && n != ".rotorlab-job.json");
    let left: Vec<_> = walk(&out).into_iter().filter(hidden).collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
    assert!(out.join("timeseries.csv").exists() && out.join("report.html").exists());
}

#[test]
fn a_sweep_killed_and_resumed_again_and_again_equals_an_uncut_one() {
    let d = tmp("sweep");
    let spec = d.join("spec.toml");
    std::fs::write(
        &spec,
        "flights = 4000\nseed = 5\ncontrollers = [\"bsc\", \"fbsc\"]\n[set]\nduration_s = 2.0\ncontrol_period_s = 0.01\n\"metrics.settle_time_s\" = 1.0\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"uniform\"\nmin = 0.7\nmax = 0.9\n",
    )
    .unwrap();
    let s = spec.to_str().unwrap();
    let whole = d.join("whole");
    assert!(rotorlab(&["sweep", s, "-q", "--out", whole.to_str().unwrap()]).status().unwrap().success());
    let cut = d.join("cut");
    let c = cut.to_str().unwrap();
    let mut first = true;
    let mut kills = 0;
    for ms in [150, 250, 350, 450, 550, 650] {
        let args: Vec<&str> =
            if first { vec!["sweep", s, "-q", "--out", c] } else { vec!["sweep", s, "--resume", "-q", "--out", c] };
        first = false;
        if kill_after(&args, ms) {
            kills += 1;
        }
        // Whatever was killed, the next resume accepts what is on disk (every finished row intact).
    }
    assert!(kills >= 3, "only {kills} of the runs were still running when killed: lengthen the sweep");
    assert!(rotorlab(&["sweep", s, "--resume", "-q", "--out", c]).status().unwrap().success());
    let a = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let b = std::fs::read_to_string(cut.join("sweep.csv")).unwrap();
    assert!(a == b, "killed {kills} times and resumed: sweep.csv differs from the uncut one");
}

/// Polls `done` every 20 ms until it holds, at most `ceiling`; panics saying what did not happen.
fn wait_for(what: &str, ceiling: Duration, done: impl Fn() -> bool) {
    let t0 = std::time::Instant::now();
    while !done() {
        assert!(t0.elapsed() < ceiling, "timed out after {ceiling:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_second_writer_of_a_folder_is_refused_while_the_first_runs_and_admitted_after_a_kill() {
    let d = tmp("lock");
    let spec = d.join("spec.toml");
    // Far more flights than the test waits for: the first sweep is still running when asked.
    std::fs::write(
        &spec,
        "flights = 10000000\nseed = 5\ncontrollers = [\"bsc\"]\n[set]\nduration_s = 2.0\ncontrol_period_s = 0.01\n\"metrics.settle_time_s\" = 1.0\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"uniform\"\nmin = 0.7\nmax = 0.9\n",
    )
    .unwrap();
    let (s, out) = (spec.to_str().unwrap(), d.join("out"));
    let o = out.to_str().unwrap();
    let lock = out.join(".rotorlab.lock");
    let holder = |pid: u32| {
        let lock = lock.clone();
        move || std::fs::read_to_string(&lock).is_ok_and(|t| t.trim() == pid.to_string())
    };
    let mut first = rotorlab(&["sweep", s, "-q", "--out", o]).spawn().unwrap();
    wait_for("the first sweep to hold its folder's lock", Duration::from_secs(120), holder(first.id()));
    for args in [vec!["sweep", s, "-q", "--out", o], vec!["sweep", s, "--resume", "-q", "--out", o]] {
        let r = Command::new(env!("CARGO_BIN_EXE_rotorlab")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("pid {}", first.id())), "{args:?}: {err}");
    }
    assert!(first.try_wait().unwrap().is_none(), "the first sweep ended while the second was refused");
    let _ = first.kill(); // SIGKILL: the kernel releases its lock
    let _ = first.wait();
    // The lock file of the killed sweep is still there; its lock is not.
    assert!(lock.exists());
    let mut resumed = rotorlab(&["sweep", s, "--resume", "-q", "--out", o]).spawn().unwrap();
    wait_for("the resumed sweep to take the lock the killed one held", Duration::from_secs(120), holder(resumed.id()));
    let _ = resumed.kill();
    let _ = resumed.wait();
}
