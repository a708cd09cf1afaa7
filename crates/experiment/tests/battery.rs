//! The benchmark battery (issue 35, items 6 and 7): the shipped batteries parse, the test battery
//! differs from the training one on every axis, a battery's version and contents are in its id,
//! bad input names its key, and the verdict compares only the flights every contender flew.

use rotorlab::sim::{Divergence, Outcome};
use rotorlab_experiment::battery::{self, Battery, FlightRow, AXES};
use rotorlab_experiment::contenders;

fn no_files(f: &str) -> Result<String, String> {
    Err(format!("no file `{f}` here"))
}

#[test]
fn the_test_battery_differs_from_training_on_every_axis() {
    let (train, test) = (Battery::shipped("train").unwrap(), Battery::shipped("test").unwrap());
    for (a, name) in AXES.iter().enumerate() {
        let new = test.labels_not_in(&train, a);
        assert!(!new.is_empty(), "the test battery has no {name} the training battery lacks");
    }
    // At least two vehicles besides the training one; no test flight is a training flight.
    assert!(test.labels_not_in(&train, 3).len() >= 2);
    for (_, _, t) in test.flights() {
        for (_, _, r) in train.flights() {
            let (mut a, mut b) = (t.clone(), r.clone());
            a.name.clear();
            b.name.clear();
            assert_ne!(a, b, "a test flight is a training flight");
        }
    }
    assert!(test.flight_count() > 4 * train.flight_count() / 2 && train.flight_count() == 6);
    assert!(test.id().starts_with("test v1 (") && train.id().starts_with("train v1 ("), "{}", test.id());
    // The recorded path is inlined: the shipped battery flies without the repository's files.
    let csv = test.flights().filter(|(_, _, s)| s.trajectory.name() == "csv").count();
    assert!(csv >= 2, "the recorded path");
}

#[test]
fn a_battery_file_reads_its_files_and_its_fingerprint_covers_their_contents() {
    let dir = std::env::temp_dir().join(format!("rotorlab-battery-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = "name = \"b\"\nversion = 3\n[[condition]]\nname = \"c\"\ntrajectory = \"recorded\"\nstart = \"on_reference\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\nset.initial = \"on_reference\"\nset.trajectory = { kind = \"csv\", file = \"p.csv\" }\n";
    std::fs::write(dir.join("b.toml"), src).unwrap();
    let csv = |z: f64| {
        (0..200).map(|k| format!("{},{},0,{z}\n", k as f64 * 0.1, (k as f64 * 0.01).sin())).collect::<String>()
    };
    std::fs::write(dir.join("p.csv"), format!("t,x,y,z\n{}", csv(1.0))).unwrap();
    let one = Battery::from_file(&dir.join("b.toml")).unwrap();
    std::fs::write(dir.join("p.csv"), format!("t,x,y,z\n{}", csv(1.5))).unwrap();
    let two = Battery::from_file(&dir.join("b.toml")).unwrap();
    assert!(one.id().starts_with("b v3 (") && one.fingerprint != two.fingerprint, "{} {}", one.id(), two.id());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_batteries_name_the_key_and_the_fix() {
    let cond = "[[condition]]\nname = \"c\"\ntrajectory = \"helix\"\nstart = \"x\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\n";
    let cases = [
        ("name = \"b\"\nversion = 1\n".to_string(), "condition"),
        (format!("name = \"b\"\nversion = 1\n{cond}{cond}"), "condition[1].name"),
        (
            format!("name = \"b\"\nversion = 1\n{}", cond.replace("vehicle = \"paper\"", "vehicle = \" \"")),
            "condition[0].vehicle",
        ),
        (format!("name = \"b\"\nversion = 1\n{cond}preset = \"nope\"\n"), "condition[0].preset"),
        (format!("name = \"b\"\nversion = 1\n{cond}flights = 20000\n"), "condition[0].flights"),
        (format!("name = \"b\"\nversion = 1\n{cond}set.duration_s = -1.0\n"), "condition[0]"),
        (
            format!("name = \"b\"\nversion = 1\n{cond}set.trajectory = {{ kind = \"csv\", file = \"gone.csv\" }}\n"),
            "condition[0].set.trajectory.file",
        ),
    ];
    for (src, key) in cases {
        let e = Battery::from_toml_str(&src, &no_files).expect_err(&src);
        assert!(e.key.starts_with(key), "{src}\n-> {e}");
    }
}

/// Synthetic rows: contender 1 diverges on flight (0, 1), so the common set is the other three;
/// its short, small RMSE there must not enter any comparison.
#[test]
fn the_verdict_compares_only_common_flights_and_counts_failures_over_all() {
    let src = "name = \"b\"\nversion = 1\nflights = 2\n[set]\nduration_s = 2.0\n\"metrics.settle_time_s\" = 1.0\n[[condition]]\nname = \"a\"\ntrajectory = \"helix\"\nstart = \"s\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\n[[condition]]\nname = \"b\"\ntrajectory = \"circle\"\nstart = \"s\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\nset.trajectory = { kind = \"circle\" }\n";
    let b = Battery::from_toml_str(src, &no_files).unwrap();
    let mut rows = Vec::new();
    for (ci, label) in ["one", "two"].iter().enumerate() {
        for (c, k, _) in b.flights() {
            let mut m = rotorlab::metrics::Metrics::default();
            let e = if ci == 0 { 0.1 } else { 0.2 } * (1 + c) as f64;
            m.tracking.x.after_settle.rmse = e;
            let diverged = ci == 1 && c == 0 && k == 1;
            if diverged {
                m.tracking.x.after_settle.rmse = 1e-6;
            }
            rows.push(FlightRow {
                contender: label.to_string(),
                condition: c,
                flight: k,
                outcome: if diverged {
                    Outcome::Diverged { t_s: 0.5, why: Divergence::NonFinite }
                } else {
                    Outcome::Completed
                },
                metrics: m,
                vitals: Default::default(),
            });
        }
    }
    let v = battery::verdict(&b, &["one".into(), "two".into()], &rows);
    assert_eq!(v.common_flights, 3);
    let (one, two) = (&v.standings[0], &v.standings[1]);
    // Conditions' means on the common flights: one (0.1, 0.2) -> 0.15; two (0.2, 0.4) -> 0.3.
    assert!((one.rmse_m - 0.15).abs() < 1e-12 && (two.rmse_m - 0.3).abs() < 1e-12, "{one:?} {two:?}");
    assert_eq!((one.failures, two.failures, two.flights), (0, 1, 4));
    assert!(one.pareto && !two.pareto);
    assert!(v.standings.iter().all(|s| s.ranks.len() == battery::WEIGHTINGS.len()));
    assert!(one.ranks.iter().all(|r| *r == 1) && v.order_holds);
    let cell = v.cells.iter().find(|c| c.contender == "two" && c.condition == 0).unwrap();
    assert_eq!((cell.flown, cell.first_divergence.as_ref().map(|d| d.0)), (1, Some(0.5)));
    let (md, csv) = rotorlab_experiment::report::battery_md_csv("# t", &b, &v, &rows);
    assert!(md.contains("**3 of 4 flights every contender flew**") && md.contains("1/2 div 0.50 s"), "{md}");
    assert_eq!(csv.lines().count(), 1 + rows.len());
    assert!(csv.lines().any(|l| l.contains(",two,diverged,0.5,") && l.contains(",,,")), "{csv}");
}

/// The flown rows: a short battery with every built-in, bit for bit across thread counts.
#[test]
fn a_battery_flies_every_contender_the_same_on_any_thread_count() {
    let src = "name = \"b\"\nversion = 1\nflights = 2\n[set]\nduration_s = 3.0\n\"metrics.settle_time_s\" = 1.0\n[[condition]]\nname = \"a\"\ntrajectory = \"helix\"\nstart = \"on_reference\"\ndisturbance = \"dryden\"\nvehicle = \"paper\"\nset.initial = \"on_reference\"\nset.\"disturbance.wind\" = [{ kind = \"dryden\", mean_mps = [1.0, 0.0, 0.0], w20_mps = 2.0 }]\n";
    let b = Battery::from_toml_str(src, &no_files).unwrap();
    let cs = contenders::defaults();
    let fly = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| battery::fly(&b, &cs, |_| {}).unwrap())
    };
    let (a, c) = (fly(1), fly(2));
    assert_eq!(a.len(), 2 * cs.len());
    for (x, y) in a.iter().zip(&c) {
        assert_eq!(format!("{x:?}"), format!("{y:?}"));
    }
    // The two flights of the condition draw different turbulence.
    assert_ne!(a[0].metrics.iae_xyz().to_bits(), a[1].metrics.iae_xyz().to_bits());
    assert!(a.iter().all(|r| r.vitals.rms_rotor_accel_per_s.is_some()));
}

/// The ablation campaign: every feature changes the flights it says it changes (and only the
/// plant or the sensing), every finding is checked under every feature, and the design model has
/// no rotors to read vitals from.
#[test]
fn ablation_changes_one_feature_at_a_time_and_checks_every_finding() {
    use rotorlab_experiment::ablation;
    let src = "name = \"b\"\nversion = 1\nflights = 1\n[set]\nduration_s = 3.0\n\"metrics.settle_time_s\" = 1.0\n[[condition]]\nname = \"a\"\ntrajectory = \"helix\"\nstart = \"on_reference\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\nset.initial = \"on_reference\"\n";
    let b = Battery::from_toml_str(src, &no_files).unwrap();
    let base = &b.conditions[0].flights[0];
    let mut prints = std::collections::HashSet::new();
    for f in ablation::features() {
        let v = ablation::variant(&b, &f).unwrap();
        let sc = &v.conditions[0].flights[0];
        assert_ne!(sc, base, "{} changed nothing", f.name);
        let (mut a, mut c) = (sc.clone(), base.clone());
        a.plant = c.plant.clone();
        a.disturbance.sensing = c.disturbance.sensing;
        c.name = a.name.clone();
        assert_eq!(a, c, "{} changed more than the plant or the sensing", f.name);
        assert!(prints.insert(v.fingerprint.clone()) && v.fingerprint != b.fingerprint);
    }
    let cs: Vec<_> = contenders::defaults().into_iter().filter(|c| c.label == "pid" || c.label == "stsmc").collect();
    let a = ablation::run(&b, &cs, |_| {}).unwrap();
    assert_eq!(a.verdicts.len(), 1 + ablation::features().len());
    assert!(!a.findings.is_empty());
    assert!(a.findings.iter().all(|f| f.under.len() == ablation::features().len()));
    let design = ablation::features().iter().position(|f| f.name == "design_model").unwrap();
    assert!(a.verdicts[0].standings.iter().all(|s| s.effort_per_s.is_finite()));
    assert!(a.verdicts[1 + design].standings.iter().all(|s| s.effort_per_s.is_nan()));
    let md = rotorlab_experiment::report::ablation_md(&a);
    assert!(md.contains("| design_model |") && md.contains("flipped by"), "{md}");
}

/// Battery, condition and axis names reach Markdown and CSV cells: the label rule holds for them.
#[test]
fn battery_names_follow_the_label_rule() {
    let cond = |name: &str, axis: &str| {
        format!("name = \"b\"\nversion = 1\n[[condition]]\nname = \"{name}\"\ntrajectory = \"{axis}\"\nstart = \"x\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\n")
    };
    for (src, key) in [
        (cond("a|b", "helix"), "condition[0].name"),
        (cond("ok", "he lix"), "condition[0].trajectory"),
        (cond("ok", "`x`"), "condition[0].trajectory"),
        (cond("ok", "helix").replace("name = \"b\"", "name = \"b/c\""), "name"),
    ] {
        let e = Battery::from_toml_str(&src, &no_files).expect_err(&src);
        assert_eq!(e.key, key, "{src}: {e}");
    }
}

/// The loop battery (issue 37) parses, every flight of it validates, and each condition flies the
/// onboard effect its name says: sensors and an estimator, a battery, ground effect, rotor drag,
/// a computation delay.
#[test]
fn the_loop_battery_flies_what_its_conditions_name() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/battery");
    let b = Battery::load_from("loop.toml", &dir).expect("examples/battery/loop.toml");
    assert!(b.id().starts_with("loop v1 ("), "{}", b.id());
    let mut seen = [0usize; 5];
    for (_, _, sc) in b.flights() {
        sc.validate().unwrap_or_else(|e| panic!("{}: {e}", sc.name));
        let rb = &sc.plant.rigid_body;
        if let Some(p) = rb.battery.filter(|p| p.initial_soc < 0.5) {
            // The Crazyflie's pack named by key path: its values, the condition's charge.
            let pack = rotorlab::Scenario::from_toml_str(
                "name = \"x\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[plant]\nmodel = \"rigid_body\"\n[plant.rigid_body.battery]\npack = \"crazyflie_250mah_1s\"\ninitial_soc = 0.2\n",
            )
            .unwrap();
            assert_eq!(Some(p), pack.plant.rigid_body.battery, "{}", sc.name);
        }
        let effects = [
            sc.estimator.is_some_and(|e| e.estimates()),
            rb.battery.is_some_and(|p| p.initial_soc < 0.5),
            rb.ground_effect.is_some(),
            rb.rotor_drag.is_some(),
            sc.computation_delay_s > 0.0,
        ];
        assert!(effects.iter().any(|x| *x), "{}: flies none of the loop's effects", sc.name);
        for (n, e) in seen.iter_mut().zip(effects) {
            *n += usize::from(e);
        }
    }
    assert!(seen.iter().all(|n| *n >= 2), "each effect in at least one condition's two flights: {seen:?}");
}
