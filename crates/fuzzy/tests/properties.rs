//! Property tests: the compiled path equals the general engine; round trips through every
//! format; parsers never panic; the paper's system is odd, bounded and linear in its interior.

use proptest::prelude::*;
use rotorlab_fuzzy::*;
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A random grid system: two inputs partitioned by triangles over sorted random breakpoints.
fn grid_system(
    cuts_a: Vec<f64>,
    cuts_b: Vec<f64>,
    table: Vec<f64>,
    weights: Vec<f64>,
    holes: Vec<bool>,
    product: bool,
    wsum: bool,
) -> FuzzySystem {
    let mut s = FuzzySystem::new("random", Kind::Sugeno);
    s.and = if product { TNorm::Product } else { TNorm::Minimum };
    s.defuzzifier = if wsum { Defuzzifier::WeightedSum } else { Defuzzifier::WeightedAverage };
    for (name, cuts) in [("a", &cuts_a), ("b", &cuts_b)] {
        let mut p = cuts.clone();
        p.sort_by(f64::total_cmp);
        p.dedup();
        let (lo, hi) = (p[0], p[p.len() - 1]);
        let mut v = Variable::new(name, lo, hi);
        // Shoulders at both ends: (p0, p0, p1) ... (p_{n-2}, p_{n-1}, p_{n-1}).
        for k in 0..p.len() {
            let a = p[k.saturating_sub(1)];
            let c = p[(k + 1).min(p.len() - 1)];
            v = v.with_term(format!("t{k}"), Term::Triangle { a, b: p[k], c });
        }
        s.inputs.push(v);
    }
    let mut out = Variable::new("u", -10.0, 10.0);
    for (k, z) in table.iter().enumerate() {
        out = out.with_term(format!("o{k}"), Term::Constant(*z));
    }
    s.outputs.push(out);
    let (na, nb) = (s.inputs[0].terms.len(), s.inputs[1].terms.len());
    let mut k = 0;
    for i in 0..na {
        for j in 0..nb {
            let idx = (i * nb + j) % table.len();
            if holes[(i * 7 + j) % holes.len()] {
                continue;
            }
            s.rules.push(Rule {
                antecedent: Antecedent::And(
                    Box::new(Antecedent::Is(Proposition::new(0, i))),
                    Box::new(Antecedent::Is(Proposition::new(1, j))),
                ),
                consequents: vec![Proposition::new(0, idx)],
                weight: weights[k % weights.len()],
            });
            k += 1;
        }
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn compiled_path_equals_the_general_engine(
        cuts_a in prop::collection::vec(-5.0..5.0f64, 2..9),
        cuts_b in prop::collection::vec(-5.0..5.0f64, 2..9),
        table in prop::collection::vec(-10.0..10.0f64, 1..12),
        weights in prop::collection::vec(0.0..=1.0f64, 1..6),
        holes in prop::collection::vec(prop::bool::weighted(0.15), 1..10),
        product: bool,
        wsum: bool,
        xs in prop::collection::vec((-7.0..7.0f64, -7.0..7.0f64), 40),
    ) {
        let sys = grid_system(cuts_a, cuts_b, table, weights, holes, product, wsum);
        prop_assume!(sys.validate().is_ok());
        let compiled = CompiledGrid2::compile(&sys).unwrap();
        let mut engine = Engine::new(sys.clone()).unwrap();
        // Include every breakpoint: segment boundaries are where a fast path goes wrong.
        let mut pts: Vec<(f64, f64)> = xs;
        for t in &sys.inputs[0].terms {
            if let Term::Triangle { b, .. } = t.term {
                pts.push((b, sys.inputs[1].min));
                pts.push((b, 0.3));
            }
        }
        for (a, b) in pts {
            let g = engine.evaluate1(&[a, b]).unwrap();
            let c = compiled.eval(a, b);
            prop_assert!((g - c).abs() <= 1e-12 * (1.0 + g.abs()), "({a}, {b}): general {g}, compiled {c}");
        }
    }
}

#[test]
fn compiled_paper_system_equals_general_on_a_fine_grid() {
    let sys = paper::paper_system();
    let compiled = CompiledGrid2::compile(&sys).unwrap();
    let mut e = Engine::new(sys).unwrap();
    for i in 0..=300 {
        for j in 0..=300 {
            let (a, b) = (-0.75 + 0.005 * i as f64, -0.75 + 0.005 * j as f64);
            let g = e.evaluate1(&[a, b]).unwrap();
            assert!((g - compiled.eval(a, b)).abs() <= 1e-12, "({a}, {b})");
        }
    }
}

#[test]
fn compiled_path_refuses_what_it_cannot_do_and_says_why() {
    let mut s = paper::paper_system();
    s.inputs[0].terms[0].term = Term::Gaussian { mean: -0.6, sigma: 0.1 };
    let e = CompiledGrid2::compile(&s).unwrap_err();
    assert!(e.to_string().contains("not a triangle"), "{e}");
    let mut s = paper::paper_system();
    s.inputs[0].terms[1].term = Term::Triangle { a: -0.8, b: -0.4, c: 0.6 };
    let e = CompiledGrid2::compile(&s).unwrap_err();
    assert!(e.to_string().contains("overlap"), "{e}");
}

#[test]
fn paper_system_is_odd_bounded_and_linear_inside() {
    let mut e = Engine::new(paper::paper_system()).unwrap();
    for i in 0..=120 {
        for j in 0..=120 {
            let (x, y) = (-0.6 + 0.01 * i as f64, -0.6 + 0.01 * j as f64);
            let f = e.evaluate1(&[x, y]).unwrap();
            let g = e.evaluate1(&[-x, -y]).unwrap();
            assert!((f + g).abs() < 1e-12, "odd at ({x}, {y})");
            assert!(f.abs() <= 0.6 + 1e-12);
            if x.abs() + y.abs() <= 0.4 {
                assert!((f - (x + y)).abs() < 1e-12, "F({x}, {y}) = {f}, want x + y");
            }
        }
    }
    // The printed table breaks the symmetry at (NB, PS).
    let mut p = Engine::new(paper::paper_system_variant(true)).unwrap();
    let (a, b) = (p.evaluate1(&[-0.6, 0.2]).unwrap(), p.evaluate1(&[0.6, -0.2]).unwrap());
    assert!((a + b).abs() > 0.1, "{a} {b}");
}

fn systems_on_disk() -> Vec<(String, FuzzySystem)> {
    let mut v = Vec::new();
    for entry in std::fs::read_dir(dir().join("tests/golden/systems")).unwrap() {
        let p = entry.unwrap().path();
        v.push((p.file_name().unwrap().to_string_lossy().into_owned(), format::load(&p).unwrap()));
    }
    for ext in ["fis", "fll", "fcl"] {
        let p = dir().join(format!("assets/abro2022_fbsc.{ext}"));
        v.push((format!("abro2022_fbsc.{ext}"), format::load(&p).unwrap()));
    }
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn random_inputs(sys: &FuzzySystem, n: usize, seed: u64) -> Vec<Vec<f64>> {
    // A small LCG: deterministic, no extra dependency.
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    let mut next = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n).map(|_| sys.inputs.iter().map(|v| v.min + (v.max - v.min) * next()).collect()).collect()
}

#[test]
fn round_trips_through_every_format_give_the_same_outputs() {
    let mut expressible = 0;
    for (name, sys) in systems_on_disk() {
        let mut original = Engine::new(sys.clone()).unwrap();
        for f in [Format::Fis, Format::Fll, Format::Fcl] {
            let text = match format::write(&sys, f) {
                Ok(t) => t,
                Err(FuzzyError::Unsupported { .. }) => continue,
                Err(e) => panic!("{name} -> {f:?}: {e}"),
            };
            expressible += 1;
            let back = format::parse(&text, f).unwrap_or_else(|e| panic!("{name} -> {f:?} -> parse: {e}\n{text}"));
            let mut e2 = Engine::new(back.clone()).unwrap();
            let mut o1 = vec![0.0; sys.outputs.len()];
            let mut o2 = o1.clone();
            for x in random_inputs(&sys, 200, 7) {
                original.evaluate(&x, &mut o1).unwrap();
                e2.evaluate(&x, &mut o2).unwrap();
                for (a, b) in o1.iter().zip(&o2) {
                    assert!(
                        (a - b).abs() <= 1e-12 || (a.is_nan() && b.is_nan()),
                        "{name} via {f:?} at {x:?}: {a} vs {b}"
                    );
                }
            }
            // Writing again gives the same text: nothing drifts.
            assert_eq!(format::write(&back, f).unwrap(), text, "{name} via {f:?} is not a fixed point");
        }
    }
    eprintln!("{expressible} system/format pairs round-tripped");
    assert!(expressible >= 20, "only {expressible} system/format pairs were expressible");
}

#[test]
fn the_tipper_goes_fis_to_all_three() {
    let sys = format::load(&dir().join("tests/golden/systems/sk_tipper.fis")).unwrap();
    for f in [Format::Fis, Format::Fll, Format::Fcl] {
        format::write(&sys, f).unwrap_or_else(|e| panic!("{f:?}: {e}"));
    }
}

#[test]
fn rule_text_parses_prints_and_reports_errors() {
    let mut s = paper::paper_system();
    s.rules.clear();
    s.add_rule_text("if ls is NB and dls is not PS then u is Z with 0.5").unwrap();
    s.add_rule_text("if (ls is very NB or ls is somewhat PB) and dls is extremely Z then u is PB").unwrap();
    s.add_rule_text("if ls is NB or ls is PB and dls is Z then u is NM").unwrap();
    assert_eq!(s.rule_text(&s.rules[0]), "if ls is NB and dls is not PS then u is Z with 0.5");
    assert_eq!(s.rule_text(&s.rules[1]), "if (ls is very NB or ls is somewhat PB) and dls is extremely Z then u is PB");
    assert_eq!(s.rule_text(&s.rules[2]), "if ls is NB or (ls is PB and dls is Z) then u is NM");
    for (bad, needle) in [
        ("if x is NB then u is Z", "no input variable `x`"),
        ("if ls is HUGE then u is Z", "has no term `HUGE`"),
        ("if ls is NB then u is Z with 2", "must lie in [0, 1]"),
        ("ls is NB then u is Z", "expected `if`"),
        ("if ls is NB u is Z", "expected `then`"),
        ("if (ls is NB then u is Z", "expected `)`"),
    ] {
        let e = s.add_rule_text(bad).unwrap_err().to_string();
        assert!(e.contains(needle), "`{bad}`: {e}");
    }
}

#[test]
fn trace_reports_strengths_and_the_aggregated_set() {
    let sys = format::load(&dir().join("tests/golden/systems/tipper.fll")).unwrap();
    let mut e = Engine::new(sys).unwrap();
    let t = e.trace(&[3.0, 8.0]).unwrap();
    assert_eq!(t.rule_strengths.len(), 3);
    assert!(t.rule_strengths.iter().all(|w| (0.0..=1.0).contains(w)));
    let agg = t.aggregated[0].as_ref().unwrap();
    assert_eq!(agg.len(), 100);
    let top = agg.iter().map(|p| p.1).fold(0.0, f64::max);
    let max_w = t.rule_strengths.iter().copied().fold(0.0, f64::max);
    assert!(top <= max_w + 1e-12 && top > 0.0);
    assert!((t.outputs[0] - e.evaluate1(&[3.0, 8.0]).unwrap()).abs() < 1e-15);
}

#[test]
fn policies_for_out_of_range_and_no_rule() {
    let mut s = paper::paper_system();
    let mut e = Engine::new(s.clone()).unwrap();
    // Clamp (default): far outside equals the corner.
    assert_eq!(e.evaluate1(&[5.0, 5.0]).unwrap(), e.evaluate1(&[0.6, 0.6]).unwrap());
    s.out_of_range = OutOfRange::Default;
    s.no_rule = NoRuleFired::Value(-9.0);
    let mut e = Engine::new(s.clone()).unwrap();
    assert_eq!(e.evaluate1(&[5.0, 0.0]).unwrap(), -9.0);
    assert_eq!(CompiledGrid2::compile(&s).unwrap().eval(5.0, 0.0), -9.0);
    s.out_of_range = OutOfRange::AsIs;
    s.no_rule = NoRuleFired::Midpoint;
    let mut e = Engine::new(s).unwrap();
    assert_eq!(e.evaluate1(&[5.0, 5.0]).unwrap(), 0.0, "nothing fires outside every triangle: the midpoint");
    assert!(e.evaluate1(&[f64::NAN, 0.0]).unwrap().is_nan());
}

fn mutate(text: &str, ops: &[(u8, usize, char)]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for &(op, at, c) in ops {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = at % lines.len();
        match op % 6 {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => {
                let j = (at / 7) % lines.len();
                lines.swap(i, j);
            }
            3 => {
                let l = &mut lines[i];
                let k = (at / 3) % (l.len() + 1);
                let k = (0..=k).rev().find(|k| l.is_char_boundary(*k)).unwrap_or(0);
                l.insert(k, c);
            }
            4 => {
                let l = &mut lines[i];
                if !l.is_empty() {
                    let k = (at / 5) % l.len();
                    if l.is_char_boundary(k) && l.is_char_boundary(k + 1) {
                        l.replace_range(k..k + 1, "");
                    }
                }
            }
            _ => {
                let l = &mut lines[i];
                *l = l.replace(|ch: char| ch.is_ascii_digit(), &c.to_string());
            }
        }
    }
    lines.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn parsers_never_panic_on_random_text(s in "\\PC{0,400}") {
        for f in [Format::Fis, Format::Fll, Format::Fcl] {
            let _ = format::parse(&s, f);
        }
    }

    #[test]
    fn parsers_never_panic_on_mutated_files(
        which in 0usize..64,
        ops in prop::collection::vec((any::<u8>(), any::<usize>(), prop::char::any()), 1..8),
    ) {
        let files = systems_on_disk();
        let (name, sys) = &files[which % files.len()];
        for f in [Format::Fis, Format::Fll, Format::Fcl] {
            if let Ok(text) = format::write(sys, f) {
                let m = mutate(&text, &ops);
                if let Ok(parsed) = format::parse(&m, f) {
                    // Whatever parses must also build an engine and evaluate without panicking.
                    if let Ok(mut e) = Engine::new(parsed.clone()) {
                        let mut out = vec![0.0; parsed.outputs.len()];
                        for x in random_inputs(&parsed, 3, 1) {
                            let _ = e.evaluate(&x, &mut out);
                        }
                    }
                }
                let _ = name;
            }
        }
    }
}

#[test]
fn malformed_files_name_the_line_and_what_was_expected() {
    let cases = [
        (Format::Fis, "[System]\nName='x'\nType='fuzzy'\n", "line 3", "expected 'mamdani' or 'sugeno'"),
        (
            Format::Fis,
            "[System]\nName='x'\nType='mamdani'\n[Input1]\nName='a'\nRange=[0 1]\nMF1='lo':'trimf',[0 1]\n",
            "line 7",
            "trimf takes 3 parameters",
        ),
        (
            Format::Fll,
            "Engine: e\nInputVariable: a\n  range: 0 1\n  term: lo Cosine 0 1\n",
            "line 4",
            "unsupported term type `Cosine`",
        ),
        (Format::Fll, "Engine: e\nInputVariable: a\n  range: zero 1\n", "line 3", "range takes two numbers"),
        (
            Format::Fcl,
            "FUNCTION_BLOCK f\nVAR_INPUT\n  a : REAL;\nEND_VAR\nFUZZIFY b\nEND_FUZZIFY\n",
            "line 5",
            "not declared in VAR_INPUT",
        ),
        (Format::Fcl, "FUNCTION_BLOCK f\n(* open comment\n", "line 2", "unterminated comment"),
    ];
    for (f, text, line, what) in cases {
        let e = format::parse(text, f).unwrap_err().to_string();
        assert!(e.contains(line) && e.contains(what), "{f:?}: `{e}` should say {line} and `{what}`");
    }
}

#[test]
fn input_sized_recursion_and_grids_are_refused_not_overflowed() {
    use rotorlab_fuzzy::paper::paper_system as abro2022;
    // 30,000 nested parentheses: a clear error, no stack overflow.
    let mut s = abro2022();
    let deep = format!("if {}ls is NB{} then u is Z", "(".repeat(30_000), ")".repeat(30_000));
    let e = s.add_rule_text(&deep).unwrap_err().to_string();
    assert!(e.contains("nests deeper"), "{e}");
    // A 100,000-term AND chain: refused at parse time.
    let chain = format!("if ls is NB{} then u is Z", " and dls is Z".repeat(100_000));
    assert!(s.add_rule_text(&chain).unwrap_err().to_string().contains("nests deeper"));
    // Built in code past the limit: validation refuses it before any evaluation (and dropping it
    // does not recurse).
    use rotorlab_fuzzy::{Antecedent, Proposition};
    let mut a = Antecedent::Is(Proposition::new(0, 0));
    for _ in 0..200_000 {
        a = Antecedent::And(Box::new(a), Box::new(Antecedent::Is(Proposition::new(1, 3))));
    }
    let mut t = abro2022();
    t.rules[0].antecedent = a;
    assert!(t.validate().unwrap_err().to_string().contains("nests"));
    drop(t);
    // A resolution of 1e11 points is refused before anything is allocated.
    let mut r = abro2022();
    r.resolution.points = 100_000_000_000;
    assert!(r.validate().unwrap_err().to_string().contains("resolution"));
    let fll =
        rotorlab_fuzzy::format::write(&rotorlab_fuzzy::paper::paper_system_mamdani(101), rotorlab_fuzzy::Format::Fll)
            .unwrap()
            .replace(" 101", " 1000000000000");
    assert!(fll.contains("1000000000000"), "{fll}");
    assert!(rotorlab_fuzzy::format::parse(&fll, rotorlab_fuzzy::Format::Fll).is_err());
}

/// A system with awkward names and terms: spaces, quotes, keywords, a singleton input term.
fn awkward_system(name: &str, var: &str, term: &str, singleton_input: bool) -> FuzzySystem {
    let mut s = FuzzySystem::new(name, Kind::Sugeno);
    let second = if singleton_input { Term::Singleton { at: 0.3 } } else { Term::Triangle { a: 0.0, b: 0.5, c: 1.0 } };
    let a = Variable::new(var, -1.0, 1.0)
        .with_term(term, Term::Triangle { a: -1.0, b: -0.5, c: 0.0 })
        .with_term("s", second);
    let u = Variable::new("u", -1.0, 1.0).with_term("lo", Term::Constant(-1.0)).with_term("hi", Term::Constant(1.0));
    s.inputs.push(a);
    s.outputs.push(u);
    s.rules.push(Rule {
        antecedent: Antecedent::Is(Proposition::new(0, 0)),
        consequents: vec![Proposition::new(0, 0)],
        weight: 1.0,
    });
    s.rules.push(Rule {
        antecedent: Antecedent::Is(Proposition::new(0, 1)),
        consequents: vec![Proposition::new(0, 1)],
        weight: 1.0,
    });
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Whatever a writer accepts, its reader reads back to the same system (and the same text).
    #[test]
    fn whatever_a_writer_accepts_its_reader_reads_back(
        name in "[a-zA-Z0-9 _'\\-]{1,12}",
        var in "[a-zA-Z0-9 _'\\-]{1,8}",
        term in "[a-zA-Z0-9 _'\\-]{1,8}",
        singleton in any::<bool>(),
    ) {
        let sys = awkward_system(&name, &var, &term, singleton);
        if sys.validate().is_err() {
            return Ok(());
        }
        for f in [Format::Fis, Format::Fll, Format::Fcl] {
            if let Ok(text) = format::write(&sys, f) {
                let back = format::parse(&text, f);
                prop_assert!(back.is_ok(), "{f:?} wrote what it cannot read: {:?}\n{text}", back.err());
                let back = back.unwrap();
                prop_assert_eq!(format::write(&back, f).unwrap(), text);
                prop_assert_eq!(back.inputs[0].terms.len(), sys.inputs[0].terms.len());
            }
        }
    }
}

#[test]
fn a_name_with_a_space_and_a_singleton_input_term_are_refused_where_unreadable() {
    for (sys, what) in [
        (awkward_system("two words", "a", "lo", false), "name"),
        (awkward_system("x", "a b", "lo", false), "variable"),
        (awkward_system("x", "a", "lo", true), "singleton"),
    ] {
        for f in [Format::Fis, Format::Fll, Format::Fcl] {
            match format::write(&sys, f) {
                Ok(text) => {
                    let back =
                        format::parse(&text, f).unwrap_or_else(|e| panic!("{what} {f:?}: wrote unreadable text: {e}"));
                    assert_eq!(format::write(&back, f).unwrap(), text);
                }
                Err(e) => {
                    assert!(matches!(e, FuzzyError::Unsupported { .. } | FuzzyError::Invalid(_)), "{what} {f:?}: {e}")
                }
            }
        }
    }
}
