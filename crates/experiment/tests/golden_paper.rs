//! The paper matrix against recorded outputs of `rotorlab paper --duration 3`.
//!
//! - `golden/paper_3s_summary_v6.csv`: written after the rigid body's readout took its attitude
//!   angles from atan2 bases kept across steps (`rotorlab::trig::Atan2Follow`), the sine
//!   disturbance and the circle's and helix's phase their sines from libm bases kept across stages
//!   and samples (`SinCosFollow`) (issue 12, tenth pass). Every cell must parse to the same bits:
//!   any change to the arithmetic of the reproduction shows here.
//! - `golden/paper_3s_summary_v5.csv`: written after the backstepping laws and the design
//!   model's stages took the sines and cosines of phi and theta from a libm base kept across
//!   steps and FBSC's boundary layer multiplied by reciprocals where it divided (issue 12, fourth
//!   pass). Against it the design-model and rigid-body BSC cells agree to 1e-9 (measured at the
//!   tenth pass: 8.9e-12 and 3.6e-11 relative) and every cell keeps its outcome (the chaotic
//!   rigid-body cells, as below, only that). v4 (the third pass) was held the same way by v5 and
//!   is gone, as v3 and v2 before it.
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

#[test]
fn every_number_of_the_paper_matrix_is_unchanged() {
    let now = now();
    let golden = cells(include_str!("golden/paper_3s_summary_v6.csv"));
    assert_eq!(now.len(), golden.len());
    assert_eq!(now[0], golden[0], "header");
    for (a, b) in now.iter().zip(&golden).skip(1) {
        assert_eq!(a.len(), b.len());
        for (k, (x, y)) in a.iter().zip(b).enumerate() {
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => assert!(x.to_bits() == y.to_bits(), "{} {}: {x} vs {y}", a[0], golden[0][k]),
                _ => assert_eq!(x, y, "{} {}", a[0], golden[0][k]),
            }
        }
    }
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
