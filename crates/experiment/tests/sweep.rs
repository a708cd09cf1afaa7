//! Monte Carlo sweeps: thread-count independence, resume, shards, bad specs.

use rotorlab_experiment::montecarlo::{self as sweep, SweepOptions, SweepSpec};
use rotorlab_experiment::report;
use std::path::{Path, PathBuf};

const SPEC: &str = r#"
flights = 1000
seed = 42
controllers = ["bsc", "fbsc"]

[set]
duration_s = 2.0
control_period_s = 0.01
"metrics.settle_time_s" = 1.0
"disturbance.wind" = [{ kind = "dryden", mean_mps = [2.0, 0.0, 0.0], w20_mps = 3.0 }]

[[vary]]
field = "vehicle.mass_kg"
dist = "normal"
mean = 0.8
std = 0.08

[[vary]]
field = "disturbance.wind[0].w20_mps"
dist = "uniform"
min = 0.0
max = 8.0

[[vary]]
field = "initial.position_m[0]"
dist = "lognormal"
mu = -2.0
sigma = 0.5
"#;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spec() -> SweepSpec {
    SweepSpec::from_toml_str(SPEC, Path::new(".")).unwrap()
}

fn run_with_threads(dir: &Path, threads: usize, opts: &SweepOptions) -> String {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| sweep::run_sweep(&spec(), dir, opts, &|_, _| {})).unwrap();
    std::fs::read_to_string(dir.join("sweep.csv")).unwrap()
}

#[test]
fn a_thousand_flights_give_the_same_csv_with_one_and_two_threads_and_resume_equals_uncut() {
    let d = tmp("threads");
    let one = run_with_threads(&d.join("one"), 1, &SweepOptions::default());
    let two = run_with_threads(&d.join("two"), 2, &SweepOptions::default());
    assert_eq!(one.lines().count(), 1 + 2 * 1000);
    assert!(one == two, "1 and 2 threads differ");
    // The flights really vary and really fly.
    assert!(one.contains(",flew,"));
    let masses: std::collections::HashSet<&str> = one.lines().skip(1).map(|l| l.split(',').nth(2).unwrap()).collect();
    assert!(masses.len() > 900);

    // Cut off after 137 flights, then a row torn in half, then resumed: the same file.
    let cut = d.join("cut");
    run_with_threads(&cut, 2, &SweepOptions { stop_after: Some(137), ..Default::default() });
    let partial = std::fs::read_to_string(cut.join("sweep.csv")).unwrap();
    assert_eq!(partial.lines().count(), 1 + 2 * 137);
    std::fs::write(cut.join("sweep.csv"), format!("{partial}{}", &one.lines().nth(1 + 2 * 137).unwrap()[..20]))
        .unwrap();
    let resumed = run_with_threads(&cut, 2, &SweepOptions { resume: true, ..Default::default() });
    assert!(resumed == one, "a cut-off and resumed sweep differs from an uncut one");

    // Shards 1/3, 2/3, 3/3 merged equal the whole, summaries too.
    let mut parts = Vec::new();
    for k in 1..=3 {
        let sd = d.join(format!("shard{k}"));
        run_with_threads(&sd, 2, &SweepOptions { shard: Some((k, 3)), ..Default::default() });
        parts.push(sd.join("sweep.csv"));
    }
    let merged = sweep::merge(&parts).unwrap();
    assert!(merged == one, "merged shards differ from the unsharded sweep");
    assert_eq!(sweep::summarize(&merged).unwrap(), sweep::summarize(&one).unwrap());
    // Overlapping inputs are refused.
    let dup = vec![parts[0].clone(), parts[0].clone()];
    assert!(sweep::merge(&dup).unwrap_err().to_string().contains("overlap"));
}

#[test]
fn flight_k_does_not_depend_on_anything_but_the_seed_and_k() {
    let s = spec();
    assert_eq!(s.sample(17), s.sample(17));
    assert_ne!(s.sample(17), s.sample(18));
    let sc = s.scenario(17, "fbsc").unwrap();
    assert_eq!(sc.vehicle.mass_kg, s.sample(17)[0]);
    assert!(matches!(
        sc.controller.as_backstepping().map(|b| &b.switching),
        Some(rotorlab::control::SwitchingConfig::Fuzzy { .. })
    ));
}

#[test]
fn the_summary_gives_mean_median_p95_and_failure_rate_per_controller() {
    let d = tmp("summary");
    let text = SPEC.replace("flights = 1000", "flights = 40");
    let s = SweepSpec::from_toml_str(&text, Path::new(".")).unwrap();
    sweep::run_sweep(&s, &d, &SweepOptions::default(), &|_, _| {}).unwrap();
    let (md, csv) = report::sweep_summary_md_csv(
        &sweep::summarize(&std::fs::read_to_string(d.join("sweep.csv")).unwrap()).unwrap(),
    );
    assert!(md.contains("| bsc |") && md.contains("| fbsc |"));
    assert!(csv.starts_with("controller,flew,diverged,invalid,failure_rate,iae_xyz_mean,iae_xyz_median,iae_xyz_p95"));
    assert_eq!(csv.lines().count(), 3);
}

#[test]
fn bad_specs_name_the_field() {
    let cases = [
        (SPEC.replace("flights = 1000", "flights = 0"), "flights"),
        (SPEC.replace("std = 0.08", "std = -0.08"), "vary[0].std"),
        (SPEC.replace("field = \"vehicle.mass_kg\"", "field = \"vehicle.mas_kg\""), "vary[0].field"),
        (SPEC.replace("dist = \"uniform\"", "dist = \"triangular\""), "vary[1].dist"),
        (SPEC.replace("max = 8.0", "max = -1.0"), "vary[1].max"),
        (SPEC.replace("controllers = [\"bsc\", \"fbsc\"]", "controllers = [\"nope\"]"), "controllers[0]"),
        (SPEC.replace("seed = 42", "seed = 42\nsteps = 3"), "line"),
        (SPEC.replace("field = \"initial.position_m[0]\"", "field = \"initial.position_m[7]\""), "vary[2].field"),
    ];
    for (text, field) in cases {
        let e = SweepSpec::from_toml_str(&text, Path::new(".")).unwrap_err();
        assert!(e.key.starts_with(field), "expected an error naming `{field}`, got `{e}`");
    }
    let e = SweepSpec::from_toml_str(
        &SPEC.replace("field = \"vehicle.mass_kg\"", "field = \"vehicle.mas_kg\""),
        Path::new("."),
    )
    .unwrap_err();
    assert!(e.message.contains("mas_kg"), "{e}");
}

#[test]
fn resume_and_merge_refuse_rows_of_another_spec_corrupt_rows_and_gaps() {
    let d = tmp("integrity");
    let small = SPEC.replace("flights = 1000", "flights = 30");
    let s = SweepSpec::from_toml_str(&small, Path::new(".")).unwrap();
    let dir = d.join("a");
    sweep::run_sweep(&s, &dir, &SweepOptions { stop_after: Some(10), ..Default::default() }, &|_, _| {}).unwrap();
    // Another seed: resume refuses to mix.
    let other = SweepSpec::from_toml_str(&small.replace("seed = 42", "seed = 43"), Path::new(".")).unwrap();
    let e =
        sweep::run_sweep(&other, &dir, &SweepOptions { resume: true, ..Default::default() }, &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("another spec"), "{e}");
    // Without --resume the unfinished sweep is not thrown away.
    let e = sweep::run_sweep(&s, &dir, &SweepOptions::default(), &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("--force"), "{e}");
    // A corrupt finished row is refused at once, naming its line, and the file is untouched.
    let csv = dir.join("sweep.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    let bad = text.replacen(",flew,", ",fl3w,", 1);
    std::fs::write(&csv, &bad).unwrap();
    let e = sweep::run_sweep(&s, &dir, &SweepOptions { resume: true, ..Default::default() }, &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("line"), "{e}");
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), bad);
    // --force starts anew; then resume completes it.
    std::fs::write(&csv, &text).unwrap();
    sweep::run_sweep(&s, &dir, &SweepOptions { resume: true, ..Default::default() }, &|_, _| {}).unwrap();
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 1 + 2 * 30);
    // Merge: shards of one spec only, and every flight covered.
    let mut parts = Vec::new();
    for k in [1, 3] {
        let sd = d.join(format!("shard{k}"));
        sweep::run_sweep(&s, &sd, &SweepOptions { shard: Some((k, 3)), ..Default::default() }, &|_, _| {}).unwrap();
        parts.push(sd.join("sweep.csv"));
    }
    let e = sweep::merge(&parts).unwrap_err().to_string();
    assert!(e.contains("[10, 20)") && e.contains("in no shard"), "{e}");
    let od = d.join("other2");
    sweep::run_sweep(&other, &od, &SweepOptions { shard: Some((2, 3)), ..Default::default() }, &|_, _| {}).unwrap();
    parts.insert(1, od.join("sweep.csv"));
    assert!(sweep::merge(&parts).unwrap_err().to_string().contains("another spec"));
    // Rows are checked as --resume checks them (issue 39 class 5): the middle shard of this
    // spec, then a duplicated row, a row beyond the shard, and an unfinished shard are refused.
    let mid = d.join("shard2");
    sweep::run_sweep(&s, &mid, &SweepOptions { shard: Some((2, 3)), ..Default::default() }, &|_, _| {}).unwrap();
    parts[1] = mid.join("sweep.csv");
    let whole = sweep::merge(&parts).unwrap();
    assert_eq!(whole.lines().count(), 1 + 2 * 30);
    let good = std::fs::read_to_string(&parts[1]).unwrap();
    let rows: Vec<&str> = good.split_inclusive('\n').collect();
    for (what, text) in [
        ("a duplicated row", format!("{}{}", good, rows[1])),
        ("a flight beyond the shard", format!("{}{}", good, rows[1].replacen("10,", "20,", 1))),
        ("an unfinished shard", rows[..rows.len() - 2].concat()),
    ] {
        std::fs::write(&parts[1], &text).unwrap();
        let e = sweep::merge(&parts).unwrap_err().to_string();
        assert!(e.contains("shard2"), "{what}: {e}");
    }
    std::fs::write(&parts[1], &good).unwrap();
    // Killed between sweep.json and sweep.csv: --resume starts the rows (another spec is refused).
    let fresh = d.join("fresh");
    sweep::run_sweep(&s, &fresh, &SweepOptions { stop_after: Some(0), ..Default::default() }, &|_, _| {}).unwrap();
    std::fs::remove_file(fresh.join("sweep.csv")).unwrap();
    let e =
        sweep::run_sweep(&other, &fresh, &SweepOptions { resume: true, ..Default::default() }, &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("another spec"), "{e}");
    sweep::run_sweep(&s, &fresh, &SweepOptions { resume: true, ..Default::default() }, &|_, _| {}).unwrap();
    assert_eq!(std::fs::read_to_string(fresh.join("sweep.csv")).unwrap(), std::fs::read_to_string(&csv).unwrap());
}

/// Rigid bodies, sampled vehicles (some of them invalid: a negative mass), wind, a rotor loss.
const RIGID: &str = r#"
flights = 42
seed = 5
controllers = ["bsc", "fbsc"]

[set]
"plant.model" = "rigid_body"
duration_s = 3.0
"metrics.settle_time_s" = 1.0
"disturbance.wind" = [{ kind = "dryden", mean_mps = [2.0, 0.0, 0.0], w20_mps = 3.0 }]
"disturbance.rotor_loss" = [{ rotor = 1, effectiveness = 1.0, time_s = 1.5 }]

[[vary]]
field = "vehicle.mass_kg"
dist = "normal"
mean = 0.5
std = 0.35

[[vary]]
field = "disturbance.rotor_loss[0].effectiveness"
dist = "uniform"
min = 0.6
max = 1.0
"#;

#[test]
fn flights_flown_in_lanes_give_the_rows_of_flights_flown_alone() {
    let s = SweepSpec::from_toml_str(RIGID, Path::new(".")).unwrap();
    let line = |r: &sweep::FlightRow| report::csv_line(&report::sweep_record(r));
    let mut invalid = 0;
    for c in ["bsc", "fbsc"] {
        // Groups of every size, at every offset.
        for (start, len) in [(0, 4), (4, 4), (8, 3), (11, 1), (12, 9), (21, 21)] {
            let together = sweep::fly_rows(&s, start..start + len, c);
            assert_eq!(together.len(), len);
            for (i, row) in together.iter().enumerate() {
                let alone = sweep::fly_row(&s, start + i, c);
                assert_eq!(line(row), line(&alone), "flight {} {c}", start + i);
                invalid += usize::from(matches!(alone.result, sweep::FlightResult::Invalid(_)));
            }
        }
    }
    assert!(invalid >= 4, "the test's premise: some sampled vehicles are invalid ({invalid})");

    // The whole sweep, on one and two threads, and cut mid-group then resumed: one file.
    let d = tmp("lanes");
    let run = |dir: &Path, threads: usize, opts: &SweepOptions| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| sweep::run_sweep(&s, dir, opts, &|_, _| {})).unwrap();
        std::fs::read_to_string(dir.join("sweep.csv")).unwrap()
    };
    let one = run(&d.join("one"), 1, &SweepOptions::default());
    let two = run(&d.join("two"), 2, &SweepOptions { chunk: Some(10), ..Default::default() });
    assert!(one == two, "1 and 2 threads differ");
    let expect: String = (0..42).flat_map(|k| ["bsc", "fbsc"].map(|c| line(&sweep::fly_row(&s, k, c)))).collect();
    assert!(one.ends_with(&expect), "the sweep's rows are not the flights flown alone");
    let cut = d.join("cut");
    run(&cut, 2, &SweepOptions { stop_after: Some(13), ..Default::default() });
    let resumed = run(&cut, 2, &SweepOptions { resume: true, ..Default::default() });
    assert!(resumed == one, "a cut and resumed sweep differs");
}

/// A sweep's base scenario names a recorded path relative to its own folder (as `rotorlab run`
/// reads it), not to the working directory or the spec's folder: the base sits in a subfolder of
/// the spec's, the CSV beside the base, and each flight's scenario holds the path made absolute,
/// so it flies from anywhere (issue 39, class 7).
#[test]
fn a_base_scenarios_recorded_path_is_relative_to_the_base_file() {
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/missions");
    let dir = std::env::temp_dir().join(format!("rotorlab-sweep-paths-{}", std::process::id()));
    let sub = dir.join("scenarios");
    std::fs::create_dir_all(&sub).unwrap();
    std::fs::copy(examples.join("recorded_loop_se3.toml"), sub.join("loop.toml")).unwrap();
    std::fs::copy(examples.join("recorded_loop.csv"), sub.join("recorded_loop.csv")).unwrap();
    let spec = "flights = 2\nseed = 1\nbase = \"scenarios/loop.toml\"\n[set]\nduration_s = 2.0\n\"metrics.settle_time_s\" = 1.0\n";
    let s = SweepSpec::from_toml_str(spec, &dir).expect("the spec and its base parse");
    for k in 0..2 {
        let sc = s.scenario(k, "base").expect("a flight's scenario");
        let rotorlab::trajectory::TrajectoryConfig::Csv(c) = &sc.trajectory else { panic!("a recorded path") };
        assert!(Path::new(&c.file).is_absolute(), "{}", c.file);
        assert!(Path::new(&c.file).starts_with(&sub), "{} under {}", c.file, sub.display());
        sc.build_trajectory().expect("the recorded path is read from the base's folder");
    }
    std::fs::remove_dir_all(&dir).ok();
}
