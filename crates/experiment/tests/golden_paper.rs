//! The paper matrix against recorded outputs of `rotorlab paper --duration 3`, held in the
//! tolerance regime of docs/conventions.md ("Golden results"):
//!
//! - `golden/paper_3s_envelope_v7.csv`: every cell of the summary, recorded with the start moved
//!   by j x 1e-12 m (j = 0..16, `record_the_envelope_of_the_paper_matrix`, ignored: run it on
//!   purpose). A number agrees when it is within 1e-9 relative of the nominal (j = 0) one, or, for
//!   a cell whose flight amplifies such a move (chattering, tumbling), within its envelope over the
//!   17 starts widened by the envelope's width on each side; a word (outcome, reason) is one of
//!   those seen. The nominal numbers are those of v6 (issue 12, tenth pass), bit for bit.
//! - `golden/paper_3s_summary_v5.csv`: written after the backstepping laws and the design
//!   model's stages took the sines and cosines of phi and theta from a libm base kept across
//!   steps and FBSC's boundary layer multiplied by reciprocals where it divided (issue 12, fourth
//!   pass). Against it the design-model and rigid-body BSC cells agree to 1e-9 (measured at the
//!   tenth pass: 8.9e-12 and 3.6e-11 relative) and every cell keeps its outcome (the chaotic
//!   rigid-body cells, as below, only that).
//! - `golden/paper_3s_summary_v1.csv`: written before the architecture redesign (commit 97ec9ec).
//!   Against it the design-model cells agree to rounding (measured worst: 1.1e-11 relative) and
//!   every cell keeps its outcome. The rigid-body cells whose flights are chaotic (BSC-sat and FBSC
//!   at 1 ms, FBSC at 10 ms, the diverging BSC-sat circles) do not: there a change in the last bit
//!   of one command grows to a different flight, as it does for a 1e-12 m change of the start
//!   (docs/performance.md measures both), so they are held to their outcome only.

use rotorlab_experiment::paper::{self, PaperSettings};
use rotorlab_experiment::report;

fn cells(text: &str) -> Vec<Vec<String>> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes())
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect()
}

/// How far apart two flights of a diverging cell may tip over. The BSC-sat circles on the rigid
/// body tumble at about 0.67 s, and where exactly is chaotic: moving the start by 1e-12 to 4e-11 m
/// moved it anywhere in 0.660-0.733 s (nominal) and 0.669-0.680 s (disturbed), with the binaries
/// before and after the tenth pass alike (docs/performance.md).
const DIVERGENCE_SPREAD_S: f64 = 0.08;

/// Row `a` of `header`'s table flies as row `b` of an older table did: the same cell, the same
/// outcome, a divergence within `DIVERGENCE_SPREAD_S` of the older one.
fn assert_same_outcome(header: &[String], a: &[String], b: &[String], older: &str) {
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (outcome, at) = (col("outcome"), col("diverged_at_s"));
    assert_eq!(a[0], b[0]);
    assert_eq!(a[outcome], b[outcome], "{}: outcome", a[0]);
    if let (Ok(x), Ok(y)) = (a[at].parse::<f64>(), b[at].parse::<f64>()) {
        assert!((x - y).abs() <= DIVERGENCE_SPREAD_S, "{}: diverged at {x} s, in {older} at {y} s", a[0]);
    }
}

fn now() -> Vec<Vec<String>> {
    let settings = PaperSettings { duration_s: 3.0, ..PaperSettings::default() };
    let results = paper::run_cases(&paper::matrix(), &settings, |_, _| Ok(())).unwrap();
    cells(&report::paper_summary_csv(&results))
}

/// Relative agreement of a number that does not amplify a move of the start (docs/conventions.md).
const SMOOTH_RELATIVE: f64 = 1e-9;
/// The moves of the start by which a cell's sensitivity is recorded: x0 + j * 1e-12 m, j = 0..=16.
const STARTS: usize = 16;
const START_STEP_M: f64 = 1e-12;

/// The summary of the 3 s matrix with every start moved by `dx_m` along x.
fn flown_from(dx_m: f64) -> Vec<Vec<String>> {
    use rotorlab::scenario::Initial;
    let settings = PaperSettings { duration_s: 3.0, ..PaperSettings::default() };
    let cases = paper::matrix();
    let scs: Vec<rotorlab::Scenario> = cases
        .iter()
        .map(|c| {
            let mut sc = c.scenario(&settings);
            match &mut sc.initial {
                Initial::State(s) => s.position_m[0] += dx_m,
                Initial::OnReference => panic!("the paper's cells start from a state"),
            }
            sc
        })
        .collect();
    let results = rotorlab_experiment::flights::fly_each(&scs, rotorlab::run::Logging::Scenario, |i, r| {
        Ok(paper::CaseResult::of(cases[i], &scs[i], &r))
    })
    .unwrap();
    cells(&report::paper_summary_csv(&results))
}

/// A word cell's record of the words seen: `|`-joined, the empty word as `(blank)`.
fn word(s: &str) -> &str {
    if s.is_empty() {
        "(blank)"
    } else {
        s
    }
}

/// Writes `golden/paper_3s_envelope_v7.csv` (`id,column,nominal,lo,hi,seen`): run on purpose, with
/// `cargo test --release -p rotorlab-experiment --test golden_paper -- --ignored record`, after a
/// change whose moved cells the note explains.
#[test]
#[ignore = "records the golden envelope: run on purpose"]
fn record_the_envelope_of_the_paper_matrix() {
    let runs: Vec<Vec<Vec<String>>> = (0..=STARTS).map(|j| flown_from(j as f64 * START_STEP_M)).collect();
    let header = &runs[0][0];
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["id", "column", "nominal", "lo", "hi", "seen"]).unwrap();
    for row in 1..runs[0].len() {
        for k in 1..header.len() {
            let values: Vec<&str> = runs.iter().map(|r| r[row][k].as_str()).collect();
            let numbers: Vec<f64> = values.iter().filter_map(|v| v.parse::<f64>().ok()).collect();
            let (lo, hi) = match numbers.iter().copied().reduce(f64::min).zip(numbers.iter().copied().reduce(f64::max))
            {
                Some((lo, hi)) => (lo.to_string(), hi.to_string()),
                None => (String::new(), String::new()),
            };
            let mut words: Vec<&str> = values.iter().filter(|v| v.parse::<f64>().is_err()).map(|v| word(v)).collect();
            words.sort_unstable();
            words.dedup();
            w.write_record([&runs[0][row][0], &header[k], values[0], &lo, &hi, &words.join("|")]).unwrap();
        }
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/paper_3s_envelope_v7.csv");
    std::fs::write(path, w.into_inner().unwrap()).unwrap();
}

#[test]
fn every_number_of_the_paper_matrix_holds_in_the_tolerance_regime() {
    let now = now();
    let col = |name: &str| now[0].iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let row = |id: &str| now.iter().position(|r| r[0] == id).unwrap_or_else(|| panic!("no cell {id}"));
    let golden = include_str!("golden/paper_3s_envelope_v7.csv");
    let mut records = 0;
    let (mut smooth, mut amplified, mut worst_smooth) = (0usize, 0usize, 0.0f64);
    for rec in csv::Reader::from_reader(golden.as_bytes()).records() {
        let rec = rec.unwrap();
        let (id, column, nominal, lo, hi, seen) = (&rec[0], &rec[1], &rec[2], &rec[3], &rec[4], &rec[5]);
        let got = now[row(id)][col(column)].as_str();
        records += 1;
        let Ok(x) = got.parse::<f64>() else {
            assert!(
                got == nominal || seen.split('|').any(|s| s == word(got)),
                "{id} {column}: {got:?}, recorded {nominal:?} (seen {seen})"
            );
            continue;
        };
        let (Ok(lo), Ok(hi)) = (lo.parse::<f64>(), hi.parse::<f64>()) else {
            panic!("{id} {column}: {x}, where every recorded start gave {seen}");
        };
        let n: f64 = nominal.parse().unwrap_or(f64::NAN);
        let rel = if x == n { 0.0 } else { (x - n).abs() / x.abs().max(n.abs()) };
        let band = hi - lo;
        if band <= SMOOTH_RELATIVE * lo.abs().max(hi.abs()) {
            smooth += 1;
            worst_smooth = worst_smooth.max(rel);
            assert!(rel <= SMOOTH_RELATIVE, "{id} {column}: {x} vs {n} (relative {rel:e} > {SMOOTH_RELATIVE:e})");
        } else {
            amplified += 1;
            assert!(
                rel <= SMOOTH_RELATIVE || (lo - band..=hi + band).contains(&x),
                "{id} {column}: {x} outside [{lo}, {hi}] widened by {band} (the envelope over {} starts)",
                STARTS + 1
            );
        }
    }
    assert_eq!(records, (now.len() - 1) * (now[0].len() - 1), "one record per cell");
    assert!(smooth > 0 && amplified > 0, "the premise: both kinds of number are in the matrix");
    println!("{smooth} numbers held to {SMOOTH_RELATIVE:e} (worst {worst_smooth:e}), {amplified} to their envelope");
}

#[test]
fn the_design_model_and_rigid_bsc_cells_match_v5_to_rounding_and_every_cell_keeps_its_outcome() {
    let now = now();
    let v5 = cells(include_str!("golden/paper_3s_summary_v5.csv"));
    assert_eq!(now[0], v5[0], "header");
    let col = |name: &str| now[0].iter().position(|h| h == name).unwrap();
    let (plant, controller, reason) = (col("plant"), col("controller"), col("reason"));
    let mut worst = [0.0f64; 2];
    for (a, b) in now.iter().zip(&v5).skip(1) {
        assert_same_outcome(&now[0], a, b, "v5");
        let (design, bsc) = (a[plant] == "paper", a[controller] == "bsc");
        if !(design || bsc) {
            continue;
        }
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => {
                    let rel = if x == y { 0.0 } else { (x - y).abs() / x.abs().max(y.abs()) };
                    let w = &mut worst[usize::from(!design)];
                    *w = w.max(rel);
                    assert!(rel <= 1e-9, "{} {}: {x} vs {y} (relative {rel:e})", a[0], now[0][k]);
                }
                _ if k == reason => {}
                _ => assert_eq!(x, y, "{} {}", a[0], now[0][k]),
            }
        }
    }
    println!("worst relative change against v5: design model {:e}, rigid-body BSC {:e}", worst[0], worst[1]);
}

#[test]
fn the_design_model_cells_match_the_pre_redesign_numbers_to_rounding() {
    let now = now();
    let old = cells(include_str!("golden/paper_3s_summary_v1.csv"));
    assert_eq!(now[0], old[0], "header");
    let col = |name: &str| now[0].iter().position(|h| h == name).unwrap();
    let plant = col("plant");
    let mut worst = 0.0f64;
    for (a, b) in now.iter().zip(&old).skip(1) {
        assert_same_outcome(&now[0], a, b, "v1");
        if a[plant] != "paper" {
            continue;
        }
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            if k == col("reason") {
                continue;
            }
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => {
                    let rel = if x == y { 0.0 } else { (x - y).abs() / x.abs().max(y.abs()) };
                    worst = worst.max(rel);
                    assert!(rel <= 1e-9, "{} {}: {x} vs {y} (relative {rel:e})", a[0], now[0][k]);
                }
                _ => assert_eq!(x, y, "{} {}", a[0], now[0][k]),
            }
        }
    }
    println!("design model: worst relative change against v1 {worst:e}");
}

/// Section (d) counts wins and losses only over pairs where both flew; a cell where only one
/// diverged is its own count, never a win (issue 35, defect 4: "FBSC better in 5, worse in 3 over
/// 5 pairs"). The 3 s matrix has cells where only BSC diverges (the rigid body at 10 ms).
#[test]
fn the_verdicts_count_wins_only_where_both_flew() {
    use rotorlab_experiment::paper::{Evidence, Verdict};
    let settings = PaperSettings { duration_s: 3.0, ..PaperSettings::default() };
    let results = paper::run_cases(&paper::matrix(), &settings, |_, _| Ok(())).unwrap();
    let mut divergences = 0;
    for v in paper::verdicts(&results) {
        if let Evidence::Ratios(e) = &v.evidence {
            assert_eq!(e.better + e.worse, e.ratios.len(), "{}: wins and losses over the pairs both flew", v.claim);
            divergences += e.only_other_diverged + e.only_fbsc_diverged + e.both_diverged;
            if e.only_fbsc_diverged > 0 {
                assert_ne!(v.verdict, Verdict::Holds, "{}: FBSC diverged where BSC flew", v.claim);
            }
            let text = report::evidence_text(&v.evidence);
            assert!(text.contains("Divergences (not counted above)"), "{text}");
        }
    }
    assert!(divergences > 0, "the premise: some pair has a divergence");
}
