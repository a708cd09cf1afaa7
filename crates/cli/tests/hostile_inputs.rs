//! Hostile inputs, by defect class (issue 13): each must exit 2 with a message naming the key (or
//! finish), within a time bound and under a memory limit, never panic, hang or abort.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// Runs the binary under a 4 GB address-space limit and a 60 s time bound: (exit code, stderr).
fn run(args: &[&str]) -> (i32, String) {
    let exe = env!("CARGO_BIN_EXE_rotorlab");
    let quoted: Vec<String> = args.iter().map(|a| format!("'{}'", a.replace('\'', "'\\''"))).collect();
    let script = format!("ulimit -v 4000000; exec '{exe}' {}", quoted.join(" "));
    let t0 = Instant::now();
    let mut child = Command::new("bash")
        .args(["-c", &script])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Read stderr while the child runs: a full pipe would block it.
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut err = String::new();
        use std::io::Read;
        let _ = pipe.read_to_string(&mut err);
        err
    });
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let err = reader.join().unwrap();
            assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
            assert!(err.len() < 10_000, "{args:?}: a {} byte message", err.len());
            return (status.code().unwrap_or(-1), err);
        }
        // A ceiling, not a timing assertion: bad input is refused in milliseconds; 300 s leaves
        // room for a host with a load of 10+.
        if t0.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("{args:?} ran past the 300 s ceiling without exiting (it should refuse the input at once)");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn expect_2(args: &[&str], key: &str) {
    let (code, err) = run(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, {err}");
    assert!(err.contains(key), "{args:?}: the message should name `{key}`: {err}");
}

fn scenario_with(d: &Path, name: &str, edit: impl Fn(String) -> String) -> String {
    let base = rotorlab::scenario::PAPER_HELIX_TOML.to_string();
    write(d, name, &edit(base)).to_str().unwrap().to_string()
}

#[test]
fn sizes_and_work_the_user_controls_are_bounded_before_anything_is_allocated() {
    let d = tmp("sizes");
    let out = d.join("out");
    let o = out.to_str().unwrap();
    for delay in ["1e9", "1e15"] {
        let p = scenario_with(&d, "delay.toml", |s| format!("{s}\n[disturbance.sensing]\ndelay_s = {delay}\n"));
        expect_2(&["run", &p, "--out", o, "--no-figures"], "disturbance.sensing.delay_s");
    }
    let p = scenario_with(&d, "step.toml", |s| s.replace("step_s = 0.001", "step_s = 1e-300"));
    expect_2(&["run", &p, "--out", o, "--no-figures"], "solver.step_s");
    let p = scenario_with(&d, "long.toml", |s| {
        s.replace("duration_s = 100.0", "duration_s = 1e12")
            .replace("control_period_s = 0.001", "control_period_s = 1e5")
    });
    expect_2(&["run", &p, "--out", o, "--no-figures"], "duration_s");
    let p = scenario_with(&d, "many.toml", |s| s.replace("duration_s = 100.0", "duration_s = 40000.0"));
    expect_2(&["run", &p, "--out", o, "--no-figures"], "GB");
    let p = scenario_with(&d, "dopri.toml", |s| {
        s.replace("method = \"rk4\"\nstep_s = 0.001", "method = \"dopri5\"\nrtol = 1e-300")
    });
    expect_2(&["run", &p, "--out", o, "--no-figures"], "solver.rtol");
    for cmd in ["paper", "robustness", "fbsc-sweep"] {
        expect_2(&[cmd, "--duration", "1e12", "-q", "--out", o], "--duration");
    }
    // Dormand-Prince's largest step bounds its work as RK4's step does (1e-9 asked for 9e10 steps;
    // 1e-12 was a divergence at t = 0).
    for tiny in ["1e-9", "1e-12"] {
        let p = scenario_with(&d, "dopri_step.toml", |s| {
            s.replace("method = \"rk4\"\nstep_s = 0.001", &format!("method = \"dopri5\"\nmax_step_s = {tiny}"))
        });
        expect_2(&["run", &p, "--out", o, "--no-figures"], "solver.max_step_s");
        expect_2(&["check", &p], "solver.max_step_s");
    }
    // A CSV trajectory's knot intervals come from its span: a time gap (1e9 s after 0.1 s of
    // samples) or a tiny knot spacing asked the spline fit for 1e11 to 1e16 bytes.
    let mut rows = String::from("t,x,y,z\n");
    for k in 0..20 {
        rows.push_str(&format!("{},{},0,1\n", k as f64 * 0.01, k as f64 * 0.001));
    }
    rows.push_str("1e9,0,0,1\n");
    write(&d, "gap.csv", &rows);
    let csv_scenario = |knots: &str| {
        format!(
            "name = \"gap\"\nduration_s = 1.0\ncontrol_period_s = 0.001\n[metrics]\nsettle_time_s = 0.5\n[trajectory]\nkind = \"csv\"\nfile = \"gap.csv\"\n{knots}"
        )
    };
    let p = write(&d, "gap.toml", &csv_scenario(""));
    expect_2(&["run", p.to_str().unwrap(), "--out", o, "--no-figures"], "trajectory.file");
    expect_2(&["check", p.to_str().unwrap()], "trajectory.file");
    let mut fine = String::from("t,x,y,z\n");
    for k in 0..200 {
        fine.push_str(&format!("{},{},0,1\n", k as f64 * 0.01, k as f64 * 0.001));
    }
    write(&d, "gap.csv", &fine);
    let p = write(&d, "tiny.toml", &csv_scenario("knot_spacing_s = 1e-12\n"));
    expect_2(&["run", p.to_str().unwrap(), "--out", o, "--no-figures"], "trajectory.knot_spacing_s");
}

#[test]
fn fuzzy_files_cannot_recurse_or_allocate_without_bound() {
    let d = tmp("fuzzy");
    let fll = include_str!("../../fuzzy/assets/abro2022_fbsc.fll");
    let deep = format!("\n  rule: if {}ls is NB{} then u is Z\n", "(".repeat(30_000), ")".repeat(30_000));
    let p = write(&d, "deep.fll", &format!("{}{deep}", fll.trim_end()));
    expect_2(&["fuzzy", "eval", p.to_str().unwrap(), "ls=0", "dls=0"], "nests deeper");
    let chain = format!("\n  rule: if ls is NB{} then u is Z\n", " and dls is Z".repeat(100_000));
    let p = write(&d, "chain.fll", &format!("{}{chain}", fll.trim_end()));
    expect_2(&["fuzzy", "eval", p.to_str().unwrap(), "ls=0", "dls=0"], "nests deeper");
    let p = write(&d, "points.fll", &format!("# rotorlab: points=1000000000000\n{fll}"));
    expect_2(&["fuzzy", "eval", p.to_str().unwrap(), "ls=0", "dls=0"], "points");
    let wide = fll.replacen("range: -0.6 0.6", "range: -1e308 1e308", 1);
    assert_ne!(wide, fll);
    let p = write(&d, "wide.fll", &wide);
    expect_2(&["fuzzy", "eval", p.to_str().unwrap(), "ls=0", "dls=0"], "range");
    let sys = d.join("ok.fll");
    std::fs::write(&sys, fll).unwrap();
    expect_2(&["fuzzy", "eval", sys.to_str().unwrap(), "ls=nan", "dls=0"], "finite number");
}

#[test]
fn sweeps_with_extreme_ranges_and_counts_are_refused() {
    let d = tmp("sweep");
    let o = d.join("out");
    let spec = "flights = 3\n[set]\nduration_s = 2.0\n\"metrics.settle_time_s\" = 1.0\n[[vary]]\nfield = \"vehicle.mass_kg\"\ndist = \"uniform\"\nmin = -1e308\nmax = 1e308\n";
    let p = write(&d, "wide.toml", spec);
    expect_2(&["sweep", p.to_str().unwrap(), "-q", "--out", o.to_str().unwrap()], "vary[0].max");
    let p = write(
        &d,
        "huge.toml",
        &spec
            .replace("flights = 3", "flights = 9223372036854775807")
            .replace("min = -1e308\nmax = 1e308", "min = 0.7\nmax = 0.9"),
    );
    expect_2(&["sweep", p.to_str().unwrap(), "--shard", "2/8", "-q", "--out", o.to_str().unwrap()], "flights");
    // A tuning whose test set is a 1e8-flight sweep, or 20,000 scenarios: refused before a
    // flight is expanded (it aborted at 3 GB), naming the key and the limit.
    let big =
        spec.replace("flights = 3", "flights = 100000000").replace("min = -1e308\nmax = 1e308", "min = 0.7\nmax = 0.9");
    write(&d, "big_sweep.toml", &big);
    let head = "contender = \"pid\"\nbudget = 10\n[cost]\niae_xyz = 1.0\n[[parameter]]\nname = \"p\"\npath = \"controller.pos_p[0]\"\nmin = 0.2\nmax = 5.0\n[train]\nscenarios = [\"default\"]\n";
    let t = write(&d, "tune_big.toml", &format!("{head}[test]\nsweeps = [\"big_sweep.toml\"]\n"));
    expect_2(&["tune", t.to_str().unwrap(), "-q", "--out", o.to_str().unwrap()], "test.sweeps[0]");
    let many = vec!["\"default\""; 20_000].join(", ");
    let t = write(&d, "tune_many.toml", &format!("{head}[test]\nscenarios = [{many}]\n"));
    expect_2(&["tune", t.to_str().unwrap(), "-q", "--out", o.to_str().unwrap()], "test.scenarios");
}

#[test]
fn plots_of_extreme_values_finish() {
    let d = tmp("plot");
    let run_dir = d.join("run");
    let p = scenario_with(&d, "short.toml", |s| {
        s.replace("duration_s = 100.0", "duration_s = 2.0").replace("settle_time_s = 10.0", "settle_time_s = 1.0")
    });
    let (code, err) = run(&["run", &p, "--out", run_dir.to_str().unwrap(), "--no-figures", "-q"]);
    assert_eq!(code, 0, "{err}");
    // Overwrite a few cells of the time series with +-1.7e308 and redraw.
    let ts = run_dir.join("timeseries.csv");
    let text = std::fs::read_to_string(&ts).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for (k, v) in [(5, "1.7e308"), (9, "-1.7e308")] {
        let mut cells: Vec<String> = lines[k].split(',').map(String::from).collect();
        cells[1] = v.into();
        cells[3] = v.into();
        lines[k] = cells.join(",");
    }
    std::fs::write(&ts, lines.join("\n") + "\n").unwrap();
    let (code, err) = run(&["plot", run_dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn run_folders_whose_log_is_endless_or_one_endless_line_are_refused() {
    // Issue 39 class 3: `compare` and `plot` read /dev/zero until an 8 GB allocation aborted.
    let d = tmp("reads");
    let good = d.join("good");
    let p = scenario_with(&d, "short.toml", |s| {
        s.replace("duration_s = 100.0", "duration_s = 1.0").replace("settle_time_s = 10.0", "settle_time_s = 0.5")
    });
    let (code, err) = run(&["run", &p, "--out", good.to_str().unwrap(), "--no-figures", "-q"]);
    assert_eq!(code, 0, "{err}");
    let bad = d.join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::copy(good.join("scenario.toml"), bad.join("scenario.toml")).unwrap();
    let ts = bad.join("timeseries.csv");
    std::os::unix::fs::symlink("/dev/zero", &ts).unwrap();
    let (g, b, out) = (good.to_str().unwrap(), bad.to_str().unwrap(), d.join("cmp"));
    expect_2(&["plot", b], "not a regular file");
    expect_2(&["compare", g, b, "--out", out.to_str().unwrap()], "not a regular file");
    // A regular file of one 100 MB line: refused at its header, not buffered whole.
    std::fs::remove_file(&ts).unwrap();
    std::fs::write(&ts, vec![b'x'; 100 << 20]).unwrap();
    expect_2(&["plot", b], "no header line within");
}

/// Every input file read whole (a scenario, sweep and tuning specs, a contenders file, a CSV
/// trajectory) is checked before it is read: not a regular file (/dev/zero, a FIFO, a folder) or
/// larger than its limit is exit 2 naming the file's role, never an allocation of its size.
#[test]
fn input_files_that_are_endless_or_huge_are_refused_before_they_are_read() {
    let d = tmp("input-files");
    // 17 MiB of comment lines: valid TOML past `fs::MAX_INPUT_BYTES` (16 MiB).
    let line = format!("# {}\n", "x".repeat(1021));
    let huge = write(&d, "huge.toml", &line.repeat(17 * 1024));
    let huge = huge.to_str().unwrap();
    let zero = "/dev/zero";
    let folder = d.to_str().unwrap();
    for input in [huge, zero, folder] {
        let why = if input == huge { "limit of an input file" } else { "not a regular file" };
        expect_2(&["run", input, "--no-figures", "--out", d.join("o").to_str().unwrap()], why);
        expect_2(&["check", input], why);
        expect_2(&["sweep", input, "--out", d.join("s").to_str().unwrap()], why);
        expect_2(&["tune", input, "--out", d.join("t").to_str().unwrap()], why);
        let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/tuned/pid.toml");
        expect_2(&["tune", spec, "--contenders", input, "--out", d.join("c").to_str().unwrap()], why);
    }
    // A CSV trajectory that is /dev/zero: refused naming `trajectory.file`.
    let sc = scenario_with(&d, "csv.toml", |s| {
        let s = s.replace("kind = \"helix\"", "kind = \"csv\"\nfile = \"/dev/zero\"");
        ["radius_m = 1.0\n", "angular_rate_radps = 0.5\n", "climb_rate_mps = 0.2\n"]
            .iter()
            .fold(s, |s, l| s.replacen(l, "", 1))
    });
    expect_2(&["check", &sc], "trajectory.file");
}

#[test]
fn an_output_path_naming_a_file_is_bad_input() {
    let d = tmp("outfile");
    let f = write(&d, "a-file", "x");
    expect_2(&["run", "--out", f.to_str().unwrap(), "--no-figures", "-q"], "is a file, not a folder");
}

#[test]
fn messages_name_the_key_where_it_is() {
    let d = tmp("messages");
    let o = d.join("out");
    let o = o.to_str().unwrap();
    let base = rotorlab::scenario::PAPER_HELIX_TOML;
    let p = write(&d, "noname.toml", &base.lines().filter(|l| !l.starts_with("name =")).collect::<Vec<_>>().join("\n"));
    expect_2(&["run", p.to_str().unwrap(), "--out", o], "`name`: missing field `name`");
    let p = write(&d, "table.toml", &format!("{base}\n[extra.table]\nx = 1\n"));
    expect_2(&["run", p.to_str().unwrap(), "--out", o], "`extra`: unknown field");
    let wind = "\n[[disturbance.wind]]\nkind = \"constant\"\nvelocity_mps = [1.0, 0.0, 0.0]\n";
    let p = write(&d, "second.toml", &format!("{base}{wind}{wind}bogus = 1\n"));
    let (code, err) = run(&["run", p.to_str().unwrap(), "--out", o]);
    assert_eq!(code, 2);
    let want = format!("{base}{wind}{wind}bogus = 1\n").lines().position(|l| l == "bogus = 1").unwrap() + 1;
    assert!(err.contains("`disturbance.wind[1].bogus`") && err.contains(&format!("line {want}")), "{err}");
    let p = write(&d, "escape.toml", &base.replace("name = \"paper-helix-bsc\"", "name = \"../../escape\""));
    expect_2(&["run", p.to_str().unwrap(), "--no-figures"], "`name`");
    let spec = write(&d, "set.toml", "flights = 2\n[set]\nduration_s = \"long\"\n");
    expect_2(&["sweep", spec.to_str().unwrap(), "-q", "--out", o], "`set.duration_s`");
}

/// `check` reports the feasibility: exit 1 and the reason for a start it flags, or for a
/// reference the rotors cannot fly; `run` warns before flying the same.
#[test]
fn check_says_what_the_vehicle_cannot_follow() {
    let d = tmp("feasible");
    let ground = scenario_with(&d, "ground.toml", |s| {
        s.replace("kind = \"helix\"", "kind = \"circle\"\naltitude_m = 1.0").replace("climb_rate_mps = 0.2\n", "")
    });
    let out = Command::new(env!("CARGO_BIN_EXE_rotorlab")).args(["check", &ground]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("start: FLAGGED") && text.contains("on_reference"), "{text}");
    let out = Command::new(env!("CARGO_BIN_EXE_rotorlab"))
        .args(["run", &ground, "--no-figures", "--out", d.join("o").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("feasibility check"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fast = scenario_with(&d, "fast.toml", |s| {
        s.replace("model = \"paper\"", "model = \"rigid_body\"")
            .replace("angular_rate_radps = 0.5", "angular_rate_radps = 8.0")
    });
    let out = Command::new(env!("CARGO_BIN_EXE_rotorlab")).args(["check", &fast]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("reference: NOT feasible") && text.contains("required"), "{text}");
}

#[test]
fn check_validates_without_flying_and_every_example_template_is_valid() {
    let d = tmp("check");
    for name in [
        "paper-helix-bsc",
        "paper-helix-fbsc",
        "paper-circle-bsc",
        "rigid-wind-rotor-loss",
        "rigid-figure-eight-se3",
        "crazyflie-waypoints",
        "hummingbird-waypoints",
        "agilicious-waypoints",
        "paper-physical-waypoints",
        "lissajous-crazyflie",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_rotorlab")).args(["scenario", "--example", name]).output().unwrap();
        assert!(out.status.success(), "{name}");
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, &out.stdout).unwrap();
        let (code, err) = run(&["check", p.to_str().unwrap()]);
        assert_eq!(code, 0, "{name}: {err}");
    }
    let p = scenario_with(&d, "bad.toml", |s| s.replace("k_z = 1.0", "k_z = -1.0"));
    expect_2(&["check", &p], "controller.gains.k_z");
    // The recorded-path example reads its CSV relative to its own folder, from anywhere.
    let rec = format!("{}/../../examples/missions/recorded_loop_se3.toml", env!("CARGO_MANIFEST_DIR"));
    let (code, err) = run(&["check", &rec]);
    assert_eq!(code, 0, "{err}");
    expect_2(&["scenario", "--example", "nope"], "expected one of");
}

/// Battery files (`battery`, `ablate`, a tuning spec's `battery`): a missing file, a directory, a
/// bad key, a condition past the flight limit exit 2 naming the key, before anything is flown.
#[test]
fn bad_batteries_are_refused_naming_the_key() {
    let d = tmp("battery");
    let o = d.join("out");
    let o = o.to_str().unwrap();
    let dir = d.to_str().unwrap();
    for cmd in ["battery", "ablate"] {
        expect_2(&[cmd, "no-such-battery.toml", "-q", "--out", o], "no-such-battery.toml");
        expect_2(&[cmd, dir, "-q", "--out", o], "not a regular file");
    }
    let cond = "[[condition]]\nname = \"c\"\ntrajectory = \"helix\"\nstart = \"x\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\n";
    let p = write(&d, "big.toml", &format!("name = \"b\"\nversion = 1\n{cond}flights = 1000000\n"));
    expect_2(&["battery", p.to_str().unwrap(), "-q", "--out", o], "condition[0].flights");
    let p = write(&d, "key.toml", &format!("name = \"b\"\nversion = 1\n{cond}set.\"controller.nope\" = 1.0\n"));
    expect_2(&["ablate", p.to_str().unwrap(), "-q", "--out", o], "condition[0]");
    let p = write(
        &d,
        "csv.toml",
        &format!("name = \"b\"\nversion = 1\n{cond}set.trajectory = {{ kind = \"csv\", file = \"/dev/zero\" }}\n"),
    );
    expect_2(&["battery", p.to_str().unwrap(), "-q", "--out", o], "not a regular file");
    assert!(!d.join("out").join("battery.md").exists(), "no output for refused input");
}

/// `--threads` is bounded at the flag (issue 39, class 4: a million threads took minutes to spawn).
#[test]
fn thread_counts_are_bounded_at_the_flag() {
    let d = tmp("threads");
    let o = d.join("out");
    let o = o.to_str().unwrap();
    for n in ["1000000", "0"] {
        expect_2(&["battery", "train", "--threads", n, "-q", "--out", o], "--threads");
        expect_2(&["ablate", "train", "--threads", n, "-q", "--out", o], "--threads");
        let spec = write(&d, "s.toml", "flights = 2\n[set]\nduration_s = 1.0\n\"metrics.settle_time_s\" = 0.5\n");
        expect_2(&["sweep", spec.to_str().unwrap(), "--threads", n, "-q", "--out", o], "--threads");
    }
}

/// Contender labels are checked where they are read (issue 39, class 8: a newline broke the
/// sweep's own --resume, `/` made every flight invalid, `|` and backquotes added table columns),
/// and a contenders file is bounded (class 4: 100,000 made the duplicate check quadratic).
#[test]
fn contender_labels_and_counts_are_checked_where_they_are_read() {
    let d = tmp("labels");
    let o = d.join("out");
    let o = o.to_str().unwrap();
    for bad in ["a/b", "a|b", "a`b", "**b**", "a\\nb", ".hidden", &"x".repeat(119)] {
        let f = write(&d, "c.toml", &format!("[[contender]]\nlabel = \"{bad}\"\nkind = \"pid\"\n"));
        expect_2(
            &["battery", "train", "--no-tuned", "--contenders", f.to_str().unwrap(), "-q", "--out", o],
            "contender[0].label",
        );
    }
    let many: String = (0..1001).map(|i| format!("[[contender]]\nlabel = \"p{i}\"\nkind = \"pid\"\n")).collect();
    let f = write(&d, "many.toml", &many);
    expect_2(&["battery", "train", "--contenders", f.to_str().unwrap(), "-q", "--out", o], "at most 1000");
}
