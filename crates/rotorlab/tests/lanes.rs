//! Flights side by side in lanes (`rotorlab::fly_many`, `sim::fly_lanes`,
//! `RigidBody::advance_lanes`) are the flights flown one by one: outcome, samples, solver
//! counters, every logged number and every metric, whatever each lane's vehicle, disturbances,
//! controller and end. Held in the smooth tolerance of docs/conventions.md ("Golden results"):
//! every number within 1e-9 relative (plus 1e-12 absolute, for numbers that cross zero); every
//! word and count the same. (On x86-64 today they agree bit for bit: each lane does the scalar
//! flight's operations; the regime lets a lane type with its own rounding replace them.)

use rotorlab::run::{fly_on_logging, Logging, RunResult};
use rotorlab::{fly_many, Scenario};

/// The rigid-body helix with wind and a rotor loss (examples/), shortened, with `extra` TOML
/// appended (its tables replace nothing already there: only new keys).
fn scenario(name: &str, edit: impl FnOnce(&mut toml::Table)) -> Scenario {
    let src = include_str!("../../../examples/rigid_helix_wind_rotor_loss.toml");
    let mut t: toml::Table = src.parse().expect("the example parses");
    t.insert("duration_s".into(), 12.0.into());
    t.insert("name".into(), name.into());
    if let Some(toml::Value::Table(rl)) =
        t.get_mut("disturbance").and_then(|d| d.get_mut("rotor_loss")).and_then(|r| r.get_mut(0))
    {
        rl.insert("time_s".into(), 4.0.into());
    }
    edit(&mut t);
    let sc =
        Scenario::from_toml_str(&toml::to_string(&t).expect("serialises")).unwrap_or_else(|e| panic!("{name}: {e}"));
    sc.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    sc
}

fn table(src: &str) -> toml::Value {
    toml::Value::Table(src.parse().expect("valid TOML"))
}

/// Every number of a result (`Debug` prints each f64 as its shortest round trip, -0.0 and NaN
/// included), for `assert_close`.
fn fingerprint(r: &RunResult) -> String {
    format!("{:?} {:?} {} {:?}", r.flight.outcome, r.flight.solver, r.flight.samples, r.metrics)
}

/// Relative and absolute agreement of a number in the smooth regime (docs/conventions.md).
const SMOOTH_RELATIVE: f64 = 1e-9;
const SMOOTH_ABSOLUTE: f64 = 1e-12;

/// The tokens of a `Debug` text: numbers (a digit, or '-' and a digit, not inside a name) and
/// the words between them.
fn tokens(s: &str) -> Vec<&str> {
    let b = s.as_bytes();
    let (mut out, mut i, mut word) = (Vec::new(), 0, 0);
    while i < b.len() {
        let in_name = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let starts = b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && !in_name {
            out.push(&s[word..i]);
            let mut j = i + 1;
            while j < b.len()
                && (b[j].is_ascii_digit() || b[j] == b'.' || b[j] == b'e' || (b[j] == b'-' && b[j - 1] == b'e'))
            {
                j += 1;
            }
            out.push(&s[i..j]);
            (i, word) = (j, j);
        } else {
            i += 1;
        }
    }
    out.push(&s[word..]);
    out
}

/// `got` is `want` in the smooth regime: the same words, and each number within the tolerance
/// (integers, such as counts, exactly: they carry no rounding).
fn assert_close(got: &str, want: &str, what: &str) {
    let (g, w) = (tokens(got), tokens(want));
    assert_eq!(g.len(), w.len(), "{what}: another shape\n got: {got}\nwant: {want}");
    for (a, b) in g.iter().zip(&w) {
        match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(x), Ok(y)) if a.contains(['.', 'e']) || b.contains(['.', 'e']) => assert!(
                x == y || (x - y).abs() <= SMOOTH_RELATIVE * x.abs().max(y.abs()) + SMOOTH_ABSOLUTE,
                "{what}: {x} vs {y}"
            ),
            _ => assert_eq!(a, b, "{what}"),
        }
    }
}

fn assert_lanes_are_one_by_one(scs: &[Scenario]) {
    assert_lanes_are_one_by_one_logging(scs, Logging::Off);
}

/// `fly_many` with `logging` against each scenario flown alone: the whole log (its header and
/// every kept sample, each number to the bit) and everything else of the result.
fn assert_lanes_are_one_by_one_logging(scs: &[Scenario], logging: Logging) {
    let trajectory = scs[0].build_trajectory().expect("the helix builds");
    let together = fly_many(scs, &trajectory, logging);
    assert_eq!(together.len(), scs.len());
    for (sc, got) in scs.iter().zip(together) {
        let want = fly_on_logging(sc, &trajectory, logging).expect("flies");
        let got = got.expect("flies");
        if logging == Logging::Off {
            assert_eq!(got.flight.log.samples.len(), 0);
        }
        assert_close(&format!("{:?}", got.flight.log), &format!("{:?}", want.flight.log), &sc.name);
        assert_close(&fingerprint(&got), &fingerprint(&want), &sc.name);
    }
}

#[test]
fn four_different_vehicles_in_lanes_are_their_own_flights() {
    let mass = |m: f64| {
        move |t: &mut toml::Table| {
            t["vehicle"].as_table_mut().expect("vehicle table").insert("mass_kg".into(), m.into());
        }
    };
    let scs = [
        scenario("light", mass(0.72)),
        scenario("heavy, gusty", |t| {
            mass(0.9)(t);
            t["disturbance"]["wind"][0].as_table_mut().expect("wind").insert("w20_mps".into(), 6.0.into());
        }),
        scenario("calm, payload, noise, limits", |t| {
            let d = t["disturbance"].as_table_mut().expect("disturbance");
            d.remove("wind");
            d.insert(
                "payload".into(),
                toml::Value::Array(vec![table("time_s = 6.0\nmass_fraction = 0.3\ncom_offset_m = [0.01, 0.0, -0.01]")]),
            );
            d.insert("sensing".into(), table("position_noise_m = 0.01\nrate_noise_radps = 0.02\ndelay_s = 0.002"));
            d.insert("actuation".into(), table("max_tau_phi_n = 2.0\nmax_tau_theta_n = 2.0"));
        }),
        scenario("paper sine, slower motors", |t| {
            t["disturbance"]
                .as_table_mut()
                .expect("disturbance")
                .insert("sine".into(), toml::Value::Array(vec![table("amplitude = 1.5")]));
            t["plant"]
                .as_table_mut()
                .expect("plant")
                .insert("rigid_body".into(), table("rotor = { motor_time_constant_s = 0.04 }"));
        }),
    ];
    assert_lanes_are_one_by_one(&scs);
}

#[test]
fn lanes_whose_flights_end_early_leave_the_others_flying() {
    // Lane 1 starts past the tilt bound (it ends at its first sample); lane 3's rotors cannot
    // lift it (it falls out of the 50 m bound); lanes 0 and 2 fly the whole way.
    let scs = [
        scenario("fine", |_| {}),
        scenario("tilted past the bound", |t| {
            t["initial"]
                .as_table_mut()
                .expect("initial")
                .insert("euler_rad".into(), toml::Value::Array(vec![1.5.into(), 0.0.into(), 0.0.into()]));
        }),
        scenario("fine, another seed", |t| {
            t["disturbance"].as_table_mut().expect("disturbance").insert("seed".into(), 99.into());
        }),
        scenario("too weak to hover", |t| {
            t["plant"]
                .as_table_mut()
                .expect("plant")
                .insert("rigid_body".into(), table("rotor = { max_speed_radps = 250.0 }"));
        }),
    ];
    let trajectory = scs[0].build_trajectory().expect("builds");
    let alone: Vec<_> = scs.iter().map(|sc| fly_on_logging(sc, &trajectory, Logging::Off).expect("flies")).collect();
    let ended: Vec<bool> = alone.iter().map(|r| r.flight.outcome.diverged()).collect();
    assert_eq!(
        ended,
        [false, true, false, true],
        "the test's premise: {:?}",
        alone.iter().map(|r| r.flight.outcome).collect::<Vec<_>>()
    );
    assert_eq!(alone[1].flight.samples, 1);
    assert!(alone[3].flight.samples > 1 && alone[3].flight.samples < alone[0].flight.samples);
    assert_lanes_are_one_by_one(&scs);
}

#[test]
fn every_controller_and_both_frames_fly_in_lanes_as_alone() {
    for controller in [
        "kind = \"backstepping\"\nswitching = { kind = \"fuzzy\" }",
        "kind = \"se3\"",
        "kind = \"pid\"",
        "kind = \"sliding_mode\"",
    ] {
        for frame in ["plus", "x"] {
            let scs: Vec<Scenario> = (0..4)
                .map(|i| {
                    scenario(&format!("{controller} {frame} {i}"), |t| {
                        t.insert("controller".into(), table(controller));
                        t["plant"]
                            .as_table_mut()
                            .expect("plant")
                            .insert("rigid_body".into(), table(&format!("frame = \"{frame}\"")));
                        t["vehicle"]
                            .as_table_mut()
                            .expect("vehicle")
                            .insert("mass_kg".into(), (0.76 + 0.03 * i as f64).into());
                        t["initial"].as_table_mut().expect("initial").insert(
                            "position_m".into(),
                            toml::Value::Array(vec![0.0.into(), (0.05 * i as f64).into(), 0.0.into()]),
                        );
                    })
                })
                .collect();
            assert_lanes_are_one_by_one(&scs);
        }
    }
}

/// Backstepping of every switching law and other gains in one group (their lateral chains side
/// by side, `control::update_lanes`), and backstepping beside SE(3) in one group (each
/// controller alone): each flight its own, bit for bit, logs included.
#[test]
fn backstepping_laws_side_by_side_and_beside_other_controllers_fly_as_alone() {
    let with = |name: &str, controller: &str| {
        scenario(name, |t| {
            t.insert("controller".into(), table(controller));
        })
    };
    let bsc_gains = "kind = \"backstepping\"\ngains = { k5 = 0.2, alpha1 = 1.3 }";
    let laws = [
        with("bsc", "kind = \"backstepping\""),
        with("bsc_sat", "kind = \"backstepping\"\nswitching = { kind = \"sat\" }"),
        with("fbsc", "kind = \"backstepping\"\nswitching = { kind = \"fuzzy\" }"),
        with("bsc other gains", bsc_gains),
    ];
    assert_lanes_are_one_by_one_logging(&laws, Logging::Scenario);
    let mixed = [
        with("bsc", "kind = \"backstepping\""),
        with("se3", "kind = \"se3\""),
        with("fbsc", "kind = \"backstepping\"\nswitching = { kind = \"fuzzy\" }"),
        with("bsc other gains", bsc_gains),
    ];
    assert_lanes_are_one_by_one(&mixed);
}

#[test]
fn groups_that_cannot_share_lanes_fly_one_by_one_with_the_same_results() {
    // Products of inertia on one vehicle only, the design model, Dormand-Prince, a remainder of two.
    let scs = [
        scenario("diagonal", |_| {}),
        scenario("products", |t| {
            t["plant"]
                .as_table_mut()
                .expect("plant")
                .insert("rigid_body".into(), table("products_of_inertia = [1e-4, 0.0, 0.0]"));
        }),
        scenario("diagonal 2", |_| {}),
        scenario("diagonal 3", |_| {}),
        scenario("design model", |t| {
            t["plant"].as_table_mut().expect("plant").insert("model".into(), "paper".into());
        }),
        scenario("dopri", |t| {
            t.insert("solver".into(), table("method = \"dopri5\""));
        }),
        scenario("d", |_| {}),
        scenario("e", |_| {}),
        scenario("remainder 1", |_| {}),
        scenario("remainder 2", |_| {}),
    ];
    assert_lanes_are_one_by_one(&scs);
}

#[test]
fn fly_all_off_is_fly_scenario_logging_off_for_each_whatever_the_mix() {
    use rotorlab::{fly_all_off, fly_scenario_logging};
    let circle = |t: &mut toml::Table| {
        t.insert(
            "trajectory".into(),
            table("kind = \"circle\"\nradius_m = 1.0\nangular_rate_radps = 0.5\naltitude_m = 1.0"),
        );
    };
    let mut bad = scenario("invalid: negative mass later", |_| {});
    bad.vehicle.mass_kg = -1.0;
    let scs = vec![
        scenario("helix a", |_| {}),
        scenario("helix b", |t| {
            t["vehicle"].as_table_mut().expect("vehicle").insert("mass_kg".into(), 0.85.into());
        }),
        bad,
        scenario("helix c", |_| {}),
        scenario("helix d", |_| {}),
        scenario("helix e", |_| {}),
        scenario("helix f", |_| {}),
        scenario("circle a", circle),
        scenario("circle b", circle),
        scenario("design model", |t| {
            t["plant"].as_table_mut().expect("plant").insert("model".into(), "paper".into());
        }),
    ];
    let got = fly_all_off(&scs);
    assert_eq!(got.len(), scs.len());
    for (sc, got) in scs.iter().zip(got) {
        match (got, fly_scenario_logging(sc, Logging::Off)) {
            (Ok(g), Ok(w)) => assert_close(&fingerprint(&g), &fingerprint(&w), &sc.name),
            (Err(g), Err(w)) => assert_eq!(g.to_string(), w.to_string(), "{}", sc.name),
            (g, w) => {
                panic!("{}: {:?} against {:?}", sc.name, g.map(|r| r.flight.outcome), w.map(|r| r.flight.outcome))
            }
        }
    }
}

/// Lane counts other than four take the portable `Lanes<L>` path (what a CPU without AVX flies):
/// the same states, bit for bit, as each body alone; an inactive lane does not move.
#[test]
fn three_and_five_lanes_are_each_body_alone() {
    use rotorlab::plant::{LanePlant, Loads, Plant, RigidBody};
    use rotorlab::state::Command;
    fn check<const L: usize>() {
        let sc = scenario("lanes", |_| {});
        let tr = sc.build_trajectory().expect("builds");
        let bodies: [RigidBody; L] = std::array::from_fn(|l| {
            let mut v = sc.vehicle;
            v.mass_kg = 0.75 + 0.03 * l as f64;
            RigidBody::new(v, sc.plant.rigid_body, sc.initial_state(&tr), sc.solver)
        });
        let (mut together, mut alone) = (bodies.clone(), bodies);
        let calm: [&dyn Loads; L] = [&(); L];
        let mut active = [true; L];
        for k in 0..400 {
            let t = k as f64 * 1e-3;
            if k == 200 {
                active[L - 1] = false;
            }
            let cmds: [Command; L] = std::array::from_fn(|l| Command {
                thrust_n: 7.6 + 0.1 * l as f64,
                tau_phi_n: 0.01 * (t * 7.0).sin(),
                tau_theta_n: -0.02,
                tau_psi_nm: 0.001,
            });
            let r = RigidBody::advance_lanes(&mut together, t, t + 1e-3, &cmds, calm, active);
            for l in 0..L {
                if active[l] {
                    alone[l].advance(t, t + 1e-3, &cmds[l], &()).expect("flies");
                    assert!(r[l].is_ok());
                }
            }
        }
        for l in 0..L {
            let what = format!("lane {l} of {L}");
            assert_close(&format!("{:?}", together[l].state()), &format!("{:?}", alone[l].state()), &what);
            assert_close(
                &format!("{:?}", together[l].rotor_speeds()),
                &format!("{:?}", alone[l].rotor_speeds()),
                &what,
            );
            assert_eq!(together[l].solver_stats(), alone[l].solver_stats(), "lane {l} of {L}");
        }
    }
    check::<3>();
    check::<4>();
    check::<5>();
}

/// Groups shorter than four (padding lanes) and logged flights: every group size at the end of a
/// run (remainders 0 to 3), logs thinned differently in one group, a flight that diverges.
#[test]
fn logged_flights_and_short_groups_in_lanes_are_their_own_flights() {
    let flight = |i: usize| {
        scenario(&format!("flight {i}"), |t| {
            t["vehicle"].as_table_mut().expect("vehicle").insert("mass_kg".into(), (0.74 + 0.02 * i as f64).into());
            t.insert("duration_s".into(), 6.0.into());
            t.insert("metrics".into(), table("settle_time_s = 3.0"));
            let every = [1, 7, 10, 1, 3][i % 5];
            t.insert("output".into(), table(&format!("log_every = {every}")));
            if i == 5 {
                // Falls out of the bound part-way (its rotors cannot lift it).
                t["plant"]
                    .as_table_mut()
                    .expect("plant")
                    .insert("rigid_body".into(), table("rotor = { max_speed_radps = 250.0 }"));
            }
        })
    };
    let weak = flight(5);
    let alone = fly_on_logging(&weak, &weak.build_trajectory().expect("builds"), Logging::Off).expect("flies");
    assert!(alone.flight.outcome.diverged(), "the test's premise: flight 5 falls");
    for n in [2, 3, 5, 6, 7] {
        let scs: Vec<Scenario> = (0..n).map(flight).collect();
        assert_lanes_are_one_by_one_logging(&scs, Logging::Scenario);
        assert_lanes_are_one_by_one_logging(&scs, Logging::Off);
    }
}

/// The design model's flight of `scenario`'s helix, with `edit` after the plant is set.
fn design(name: &str, edit: impl FnOnce(&mut toml::Table)) -> Scenario {
    scenario(name, |t| {
        t["plant"].as_table_mut().expect("plant").insert("model".into(), "paper".into());
        edit(t);
    })
}

fn design_variants(period_s: f64) -> Vec<Scenario> {
    let period = move |t: &mut toml::Table| {
        t.insert("control_period_s".into(), period_s.into());
    };
    let mass = move |m: f64| {
        move |t: &mut toml::Table| {
            period(t);
            t["vehicle"].as_table_mut().expect("vehicle table").insert("mass_kg".into(), m.into());
        }
    };
    vec![
        // Dryden wind and a rotor loss (the example's).
        design("wind, rotor loss", mass(0.8)),
        // Calm air (no wind term at all) beside lanes with wind; the paper's sine.
        design("calm, paper sine", |t| {
            mass(0.76)(t);
            let d = t["disturbance"].as_table_mut().expect("disturbance");
            d.remove("wind");
            d.insert("sine".into(), toml::Value::Array(vec![table("amplitude = 1.5")]));
        }),
        design("payload, noise, delay", |t| {
            mass(0.84)(t);
            let d = t["disturbance"].as_table_mut().expect("disturbance");
            d.insert(
                "payload".into(),
                toml::Value::Array(vec![table("time_s = 6.0\nmass_fraction = 0.3\ncom_offset_m = [0.01, 0.0, -0.01]")]),
            );
            d.insert("sensing".into(), table("position_noise_m = 0.01\nrate_noise_radps = 0.02\ndelay_s = 0.002"));
        }),
        // Spun up hard: its angles leave the trigonometry's bases within a step (libm answers
        // for that lane) until it falls out of the bound.
        design("tumbling", |t| {
            mass(0.8)(t);
            t["initial"]
                .as_table_mut()
                .expect("initial")
                .insert("euler_rate_radps".into(), toml::Value::Array(vec![40.0.into(), (-25.0).into(), 60.0.into()]));
        }),
        design("heavy, gusty", |t| {
            mass(0.9)(t);
            t["disturbance"]["wind"][0].as_table_mut().expect("wind").insert("w20_mps".into(), 6.0.into());
        }),
        design("light", mass(0.7)),
        design("sine and wind", |t| {
            mass(0.78)(t);
            t["disturbance"]
                .as_table_mut()
                .expect("disturbance")
                .insert("sine".into(), toml::Value::Array(vec![table("amplitude = 1.0\nphase_rad = 0.4")]));
        }),
    ]
}

/// Design models in lanes (`PaperModel::advance_lanes`) are each flown alone, bit for bit: with
/// and without wind side by side, payload, sensor noise, a tumble past the trigonometry's range,
/// at 1 ms and at 10 ms (ten RK4 steps an interval), logged and not, groups of 3 to 7.
#[test]
fn design_models_in_lanes_are_their_own_flights() {
    for period_s in [0.001, 0.01] {
        let scs = design_variants(period_s);
        let tumbling = &scs[3];
        let alone =
            fly_on_logging(tumbling, &tumbling.build_trajectory().expect("builds"), Logging::Off).expect("flies");
        assert!(alone.flight.samples > 2, "the test's premise: the tumbling model flies a while");
        for n in [3, 4, 5, 7] {
            assert_lanes_are_one_by_one_logging(&scs[..n], Logging::Scenario);
            assert_lanes_are_one_by_one_logging(&scs[..n], Logging::Off);
        }
    }
}

/// The design model on the portable lanes (3 and 5) and on AVX (4): each model's state, solver
/// counters and flight the same as alone, an inactive lane unmoved, angles fast enough to leave
/// the trigonometry's bases mid-step in one lane.
#[test]
fn design_models_on_three_four_and_five_lanes_are_each_model_alone() {
    use rotorlab::plant::{LanePlant, Loads, PaperModel, Plant};
    use rotorlab::state::{Command, VehicleState};
    fn check<const L: usize>() {
        let sc = design("lanes", |_| {});
        let models: [PaperModel; L] = std::array::from_fn(|l| {
            let mut v = sc.vehicle;
            v.mass_kg = 0.75 + 0.03 * l as f64;
            let mut s = VehicleState::at_rest([0.1 * l as f64, 0.0, 1.0]);
            if l == 1 {
                s.euler_rate_radps = [30.0, -20.0, 5.0];
            }
            PaperModel::new(v, s, sc.solver)
        });
        let (mut together, mut alone) = (models.clone(), models);
        let calm: [&dyn Loads; L] = [&(); L];
        let mut active = [true; L];
        for k in 0..400 {
            let t = k as f64 * 2e-3;
            if k == 200 {
                active[L - 1] = false;
            }
            let cmds: [Command; L] = std::array::from_fn(|l| Command {
                thrust_n: 7.6 + 0.1 * l as f64,
                tau_phi_n: 0.01 * (t * 7.0).sin(),
                tau_theta_n: -0.002,
                tau_psi_nm: 0.001,
            });
            let r = PaperModel::advance_lanes(&mut together, t, t + 2e-3, &cmds, calm, active);
            for l in 0..L {
                if active[l] {
                    alone[l].advance(t, t + 2e-3, &cmds[l], &()).expect("flies");
                    assert!(r[l].is_ok());
                }
            }
        }
        for l in 0..L {
            let what = format!("lane {l} of {L}");
            assert_close(&format!("{:?}", together[l].state()), &format!("{:?}", alone[l].state()), &what);
            assert_eq!(together[l].solver_stats(), alone[l].solver_stats(), "lane {l} of {L}");
        }
    }
    check::<3>();
    check::<4>();
    check::<5>();
}

/// A lane without wind adds no wind term, not even a zero: at rest with a velocity of -0.0 and
/// no tilt (x'' = -a sin 0 = -0.0), a model alone keeps -0.0; beside a lane with (still) air it
/// must too. (Exact on purpose: what is checked is that no term is added, which no tolerance sees.)
#[test]
fn the_smooth_regime_compares_numbers_within_its_tolerance_and_words_exactly() {
    let a = "Flew { t: 1.5, v: [-0.25, 3e-7], n: 12, rk4: Rk4 }";
    assert_eq!(tokens(a), ["Flew { t: ", "1.5", ", v: [", "-0.25", ", ", "3e-7", "], n: ", "12", ", rk4: Rk4 }"]);
    assert_close(a, "Flew { t: 1.5000000001, v: [-0.25, 3.0000000001e-7], n: 12, rk4: Rk4 }", "within");
    let outside = [
        "Flew { t: 1.500001, v: [-0.25, 3e-7], n: 12, rk4: Rk4 }",
        "Flew { t: 1.5, v: [-0.25, 3e-7], n: 13, rk4: Rk4 }",
    ];
    for b in outside.into_iter().chain(["Diverged { t: 1.5, v: [-0.25, 3e-7], n: 12, rk4: Rk4 }"]) {
        let caught = std::panic::catch_unwind(|| assert_close(a, b, "outside"));
        assert!(caught.is_err(), "{b} passed as {a}");
    }
}

#[test]
fn a_design_model_without_wind_keeps_its_signed_zeros_beside_one_with_wind() {
    use rotorlab::plant::{LanePlant, Loads, PaperModel, Plant};
    use rotorlab::state::{Command, VehicleState};
    struct StillAir;
    impl Loads for StillAir {
        fn has_wind(&self) -> bool {
            true
        }
    }
    let sc = design("signed zeros", |_| {});
    let mut at_rest = VehicleState::at_rest([0.0, 0.0, 1.0]);
    at_rest.velocity_mps = [-0.0, -0.0, 0.0];
    let models: [PaperModel; 4] = std::array::from_fn(|_| PaperModel::new(sc.vehicle, at_rest, sc.solver));
    let (mut together, mut alone) = (models.clone(), models);
    let loads: [&dyn Loads; 4] = [&(), &StillAir, &(), &StillAir];
    let hover = [Command::hover(sc.vehicle.weight_n()); 4];
    for k in 0..10 {
        let t = k as f64 * 1e-3;
        let _ = PaperModel::advance_lanes(&mut together, t, t + 1e-3, &hover, loads, [true; 4]);
        for l in 0..4 {
            alone[l].advance(t, t + 1e-3, &hover[l], loads[l]).expect("flies");
        }
    }
    assert!(alone[0].state().velocity_mps[0].is_sign_negative(), "the test's premise: -0.0 kept alone");
    assert!(alone[1].state().velocity_mps[0].is_sign_positive(), "the test's premise: still air adds +0.0");
    for l in 0..4 {
        assert_eq!(format!("{:?}", together[l].state()), format!("{:?}", alone[l].state()), "lane {l}");
    }
}

/// `lane_groups`: classes of one plant kind, path and timing in order of first appearance,
/// whatever the controllers, cut into fours.
#[test]
fn lane_groups_are_classes_of_plant_path_and_timing_cut_into_fours() {
    use rotorlab::run::lane_groups;
    let rigid = |i: usize| {
        scenario(&format!("rigid {i}"), |t| {
            if i % 2 == 1 {
                t.insert("controller".into(), table("kind = \"se3\""));
            }
        })
    };
    let circle = scenario("circle", |t| {
        t.insert(
            "trajectory".into(),
            table("kind = \"circle\"\nradius_m = 1.0\nangular_rate_radps = 0.5\naltitude_m = 1.0"),
        );
    });
    let paper = design("design", |_| {});
    let slow = scenario("10 ms", |t| {
        t.insert("control_period_s".into(), 0.01.into());
    });
    let scs = [rigid(0), rigid(1), circle.clone(), paper.clone(), rigid(2), slow, rigid(3), rigid(4), paper, circle];
    let refs: Vec<&Scenario> = scs.iter().collect();
    assert_eq!(lane_groups(&refs), vec![vec![0, 1, 4, 6], vec![7], vec![2, 9], vec![3, 8], vec![5]]);
    // Many scenarios on as many paths: each its own group, in order.
    let many: Vec<Scenario> = (0..100)
        .map(|i| {
            let mut sc = rigid(0);
            sc.duration_s = 5.0 + i as f64 * 0.01;
            sc
        })
        .collect();
    let refs: Vec<&Scenario> = many.iter().collect();
    assert_eq!(lane_groups(&refs), (0..100).map(|i| vec![i]).collect::<Vec<_>>());
}

/// Rigid bodies with a battery, ground effect or rotor drag fly alone (`lanes_with` is false for
/// them), beside ones without: each flight in a group is its own, whatever the mix.
#[test]
fn bodies_with_battery_ground_effect_or_rotor_drag_in_a_group_are_their_own_flights() {
    let rigid = |extra: &'static str| {
        move |t: &mut toml::Table| {
            let p = t["plant"].as_table_mut().expect("plant");
            p.insert("rigid_body".into(), table(extra));
        }
    };
    let scs = [
        scenario("battery", rigid("battery = { cells = 3, capacity_ah = 2.2, r0_ohm = 0.02, r1_ohm = 0.01, c1_f = 2000.0, kv_rpm_per_v = 900.0, esc_bits = 11, esc_update_period_s = 0.0025, ocv_v = [[0.0, 3.3], [0.5, 3.8], [1.0, 4.2]] }")),
        scenario("plain", |_| {}),
        scenario("ground effect", rigid("ground_effect = { min_height_radii = 0.5 }")),
        scenario("rotor drag", rigid("rotor_drag = { k_d = 1.19e-4, k_z = 2.32e-4, k_flap = 1e-6 }")),
    ];
    assert_lanes_are_one_by_one(&scs);
    // And four with effects only.
    let scs = [
        scenario("drag 1", rigid("rotor_drag = { k_d = 1e-4 }")),
        scenario("drag 2", rigid("rotor_drag = { k_d = 2e-4 }")),
        scenario("drag 3", rigid("rotor_drag = { k_z = 2e-4 }")),
        scenario("ground", rigid("ground_effect = {}")),
    ];
    assert_lanes_are_one_by_one_logging(&scs, Logging::Scenario);
}
