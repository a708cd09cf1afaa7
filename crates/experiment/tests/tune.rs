//! Tuning end to end: the PID on a step (examples/tune_pid_step.toml).

use rotorlab::Scenario;
use rotorlab_experiment::contenders;
use rotorlab_experiment::tune::{self, run::tune_until, TuneSpec};
use std::path::{Path, PathBuf};

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn spec(budget: usize) -> (TuneSpec, String) {
    let text = std::fs::read_to_string(examples().join("tune_pid_step.toml"))
        .unwrap()
        .replace("budget = 120", &format!("budget = {budget}"));
    (TuneSpec::from_toml_str(&text, &examples(), &contenders::defaults()).unwrap(), text)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-tune-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn tuning_a_pid_on_a_step_halves_its_cost_and_best_toml_reproduces_it() {
    let (s, text) = spec(120);
    let fp = tune::run::fingerprint(&text, &s);
    let r = tune::tune(&s, &fp, &tmp("pid"), false, &|_| {}).unwrap();
    assert_eq!(r.history.len(), 120);
    // Measured: 2.60 -> 1.05 on the training step, 2.88 -> 1.51 on the unseen one.
    assert!(r.train_cost_best * 2.0 < r.train_cost_start, "{} vs {}", r.train_cost_best, r.train_cost_start);
    let (tb, ts) = (r.test_cost_best.unwrap(), r.test_cost_start.unwrap());
    assert!(tb * 1.5 < ts, "test {tb} vs start {ts}");
    // Every evaluated point inside the bounds.
    for e in &r.history {
        for (p, v) in s.parameters.iter().zip(&e.values) {
            assert!(*v >= p.min && *v <= p.max, "{} = {v}", p.name);
        }
    }
    // best.toml, written and read back, flies at exactly the reported cost.
    let back = Scenario::from_toml_str(&r.best_scenario.to_toml_string()).unwrap();
    let c = tune::run::scenario_cost(&s, &back).unwrap();
    assert!(c.to_bits() == r.best_scenario_cost.to_bits(), "{c} vs {}", r.best_scenario_cost);
}

#[test]
fn a_resumed_tuning_equals_an_uninterrupted_one_and_threads_do_not_matter() {
    let (s, text) = spec(60);
    let fp = tune::run::fingerprint(&text, &s);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let whole = one.install(|| tune::tune(&s, &fp, &tmp("whole"), false, &|_| {})).unwrap();
    let d = tmp("cut");
    assert!(tune_until(&s, &fp, &d, false, Some(3), &|_| {}).unwrap().is_none());
    let resumed = tune_until(&s, &fp, &d, true, None, &|_| {}).unwrap().unwrap();
    assert!(resumed.history == whole.history, "resumed history differs");
    assert_eq!(resumed.best_values, whole.best_values);
    // A checkpoint of another spec is refused.
    let (s2, text2) = spec(61);
    let fp2 = tune::run::fingerprint(&text2, &s2);
    assert!(tune_until(&s2, &fp2, &d, true, None, &|_| {}).is_err());
}

#[test]
fn bad_specs_name_the_field() {
    let (_, text) = spec(10);
    let cases = [
        (text.replace("contender = \"pid\"", "contender = \"nope\""), "contender"),
        (text.replace("budget = 10", "budget = 0"), "budget"),
        (text.replace("path = \"controller.pos_p[2]\"", "path = \"controller.pos_pp[2]\""), "parameter[2].paths[0]"),
        (text.replace("min = 0.5", "min = -0.5"), "parameter[1].min"),
        (text.replace("combine = \"mean\"", "combine = \"median\""), "combine"),
        (text.replace("combine = \"mean\"", "combine = \"cvar\""), "cvar_level"),
        (text.replace("tv = 0.01", "tv = -1.0"), "cost.tv"),
    ];
    for (t, key) in cases {
        let e = TuneSpec::from_toml_str(&t, &examples(), &contenders::defaults()).unwrap_err();
        assert!(e.key.starts_with(key), "expected `{key}`, got `{e}`");
    }
}

/// The oracle: point x's cost on `flights`, each flight built and flown alone.
fn alone(spec: &TuneSpec, flights: &[Scenario], x: &[f64]) -> (f64, Vec<f64>) {
    use rotorlab_experiment::tune::run::{combine, flight_cost};
    let per: Vec<f64> = flights
        .iter()
        .map(|base| {
            let flown =
                spec.scenario(base, x).ok().map(|sc| (rotorlab::fly_scenario_logging(&sc, rotorlab::Logging::Off), sc));
            match flown {
                Some((Ok(r), sc)) => {
                    flight_cost(&spec.cost, spec.divergence_penalty, &r.flight.outcome, &r.metrics, sc.duration_s)
                }
                _ => 2.0 * spec.divergence_penalty,
            }
        })
        .collect();
    (combine(spec.combine, &per), per)
}

fn bits(c: &(f64, Vec<f64>)) -> (u64, Vec<u64>) {
    (c.0.to_bits(), c.1.iter().map(|v| v.to_bits()).collect())
}

/// A generation evaluated together (its candidates' flights side by side in lanes, on all cores)
/// costs what each point's flights flown alone cost, flight by flight: the step example's
/// training and test flights, and the tuned PID's rigid-body flights (three per path: lanes
/// across candidates).
#[test]
fn a_generation_evaluated_together_costs_what_each_point_does_alone() {
    use rotorlab_experiment::tune::run::{evaluate, evaluate_all};
    let (s, _) = spec(10);
    let n = s.parameters.len();
    // Points in the unit box; one far outside it.
    let xs: Vec<Vec<f64>> = (0..7)
        .map(|j| (0..n).map(|i| if j == 6 { 3.0 } else { ((j * 7 + i * 3) % 10) as f64 / 9.0 }).collect())
        .collect();
    for flights in [&s.train, &s.test] {
        let together = evaluate_all(&s, flights, &xs);
        assert_eq!(together.len(), xs.len());
        for (x, c) in xs.iter().zip(&together) {
            let c = (c.cost, c.per_flight.clone());
            assert_eq!(bits(&c), bits(&alone(&s, flights, x)), "{x:?}");
            assert_eq!(bits(&c), bits(&evaluate(&s, flights, x)), "{x:?}");
        }
    }
    let text = std::fs::read_to_string(examples().join("tuned/pid.toml")).unwrap();
    let spec = TuneSpec::from_toml_str(&text, &examples().join("tuned"), &contenders::defaults()).unwrap();
    let m = spec.parameters.len();
    let xs: Vec<Vec<f64>> = (0..5).map(|j| (0..m).map(|i| ((j + 2 * i) % 5) as f64 / 4.0).collect()).collect();
    let short: Vec<Scenario> = spec
        .train
        .iter()
        .map(|sc| {
            let mut sc = sc.clone();
            sc.duration_s = 3.0;
            sc.metrics.settle_time_s = sc.metrics.settle_time_s.min(1.5);
            sc
        })
        .collect();
    assert!(short.len() >= 6 && short[0].plant.model == rotorlab::scenario::PlantKind::RigidBody, "the premise");
    let together = evaluate_all(&spec, &short, &xs);
    assert_eq!(together.len(), xs.len());
    for (x, c) in xs.iter().zip(&together) {
        assert_eq!(bits(&(c.cost, c.per_flight.clone())), bits(&alone(&spec, &short, x)), "{x:?}");
    }
}

/// A candidate whose scenario is invalid takes no other candidate's flights: every point of a
/// generation is credited with its own cost (today's bug: an eager `Option::and` handed every
/// point after an invalid one its successor's cost), and the invalid one is counted.
#[test]
fn an_invalid_candidate_takes_no_other_candidates_cost() {
    use rotorlab_experiment::tune::run::evaluate_all;
    let (base, _) = spec(10);
    // A linear range reaching below zero: vel_p_xy < 0 is refused by the PID's validation.
    let text = std::fs::read_to_string(examples().join("tune_pid_step.toml"))
        .unwrap()
        .replace("min = 0.5\nmax = 10.0\nlog = true", "min = -0.5\nmax = 10.0\nlog = false");
    let s = TuneSpec::from_toml_str(&text, &examples(), &contenders::defaults()).unwrap();
    let n = s.parameters.len();
    assert_eq!(n, base.parameters.len());
    // Point 1 sets parameter 1 to -0.5 (invalid); the others are valid and all different.
    let xs: Vec<Vec<f64>> = (0..5)
        .map(|j| {
            (0..n).map(|i| if j == 1 && i == 1 { 0.0 } else { 0.55 + 0.08 * j as f64 + 0.01 * i as f64 }).collect()
        })
        .collect();
    assert!(s.scenario(&s.train[0], &xs[1]).is_err() && s.scenario(&s.train[0], &xs[2]).is_ok(), "the premise");
    let together = evaluate_all(&s, &s.train, &xs);
    for (j, (x, c)) in xs.iter().zip(&together).enumerate() {
        assert_eq!(bits(&(c.cost, c.per_flight.clone())), bits(&alone(&s, &s.train, x)), "point {j}: {x:?}");
        assert_eq!(c.invalid_flights, if j == 1 { s.train.len() } else { 0 }, "point {j}");
    }
}

/// The start of each committed tuning is the contender as shipped: its test cost (tune.md's
/// "start" column) is section (f)'s "default" row, bit for bit, and the spec's cost and penalty are
/// the section's (issue 35, item 2: "say what the start point is exactly").
#[test]
fn each_tunings_start_is_section_f_default_row() {
    use rotorlab_experiment::tune::run::evaluate_values;
    use rotorlab_experiment::tuned;
    let section = tuned::run().unwrap();
    for c in tuned::TUNED {
        let dir = examples().join("tuned");
        let text = std::fs::read_to_string(dir.join(format!("{c}.toml"))).unwrap();
        let spec = TuneSpec::from_toml_str(&text, &dir, &contenders::defaults()).unwrap();
        assert_eq!(
            (spec.cost, spec.divergence_penalty, spec.budget),
            (tuned::COST, tuned::PENALTY, tuned::BUDGET),
            "{c}"
        );
        assert_eq!(spec.parameters.len(), 8, "{c}: the same number of tuned parameters for every contender");
        let start = evaluate_values(&spec, &spec.test, &[spec.start_values()]).remove(0).cost;
        let i = section.field.iter().position(|(l, t)| l == c && !t).unwrap();
        let row = section.mean_cost[i];
        assert_eq!(start.to_bits(), row.to_bits(), "{c}: start {start} vs default row {row}");
    }
}

/// Editing a file the spec names (a training battery here) changes the fingerprint, so a resume
/// onto the edited problem is refused (issue 39, class 1: the fingerprint covered the spec's text only).
#[test]
fn the_fingerprint_covers_the_contents_of_every_file_the_spec_names() {
    let dir = tmp("files");
    std::fs::create_dir_all(&dir).unwrap();
    let battery = |mass: f64| {
        format!("name = \"b\"\nversion = 1\n[set]\nduration_s = 2.0\n\"metrics.settle_time_s\" = 1.0\n\"vehicle.mass_kg\" = {mass}\n[[condition]]\nname = \"c\"\ntrajectory = \"helix\"\nstart = \"x\"\ndisturbance = \"calm\"\nvehicle = \"paper\"\n")
    };
    let spec = "contender = \"pid\"\nbudget = 4\n[train]\nbattery = \"b.toml\"\n[[parameter]]\nname = \"k\"\npath = \"controller.pos_p[0]\"\nmin = 0.5\nmax = 2.0\n";
    let fp = |mass: f64| {
        std::fs::write(dir.join("b.toml"), battery(mass)).unwrap();
        let s = TuneSpec::from_toml_str(spec, &dir, &contenders::defaults()).unwrap();
        assert_eq!(s.train.len(), 1);
        tune::run::fingerprint(spec, &s)
    };
    let (a, b, c) = (fp(0.8), fp(0.9), fp(0.8));
    assert!(a != b && a == c, "{a} {b} {c}");
}

/// A checkpoint is not trusted (issue 39, class 1): every field a resume reads is checked against
/// the spec, and a corrupt one is refused with the field named, never a panic or an endless run.
#[test]
fn a_corrupt_checkpoint_is_refused_naming_what_is_wrong() {
    let (s, text) = spec(40);
    let fp = tune::run::fingerprint(&text, &s);
    let d = tmp("corrupt");
    assert!(tune_until(&s, &fp, &d, false, Some(2), &|_| {}).unwrap().is_none());
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("checkpoint.json")).unwrap()).unwrap();
    let n = s.parameters.len();
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|v| {
                v["state"]["mean"].as_array_mut().unwrap().pop();
            }),
            "state.mean",
        ),
        (Box::new(|v| v["state"]["cov"] = serde_json::json!(vec![0.0; 1_000_000])), "state.cov"),
        (Box::new(|v| v["state"]["settings"]["dim"] = serde_json::json!(1000)), "settings"),
        (Box::new(|v| v["state"]["settings"]["budget"] = serde_json::json!(1_000_000_000_000u64)), "settings"),
        (Box::new(|v| v["state"]["evaluations"] = serde_json::json!(41)), "state.evaluations"),
        (
            Box::new(|v| {
                v["history"].as_array_mut().unwrap().pop();
            }),
            "history",
        ),
        (Box::new(|v| v["state"]["sigma"] = serde_json::json!(-1.0)), "state.sigma"),
        (Box::new(|v| v["state"]["lambda"] = serde_json::json!(0)), "state.lambda"),
        (Box::new(|v| v["state"]["restart"] = serde_json::json!(1000)), "state.lambda"),
        (Box::new(move |v| v["history"][0]["values"] = serde_json::json!(vec![0.5; n + 3])), "history entry 0"),
        (Box::new(|v| v["state"]["cov"][1] = serde_json::json!(0.25)), "symmetric"),
    ];
    for (i, (edit, want)) in cases.iter().enumerate() {
        let mut v = good.clone();
        edit(&mut v);
        std::fs::write(d.join("checkpoint.json"), v.to_string()).unwrap();
        let e = tune_until(&s, &fp, &d, true, None, &|_| {}).err().unwrap_or_else(|| panic!("case {i} was accepted"));
        let m = e.to_string();
        assert!(e.is_input() && m.contains(want) && m.contains("drop --resume"), "case {i}: {m}");
    }
    // The untouched checkpoint still resumes.
    std::fs::write(d.join("checkpoint.json"), good.to_string()).unwrap();
    assert!(tune_until(&s, &fp, &d, true, None, &|_| {}).unwrap().is_some());
}
