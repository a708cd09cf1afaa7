//! The paper matrix against recorded outputs of `rotorlab paper --duration 3`.
//!
//! - `golden/paper_3s_summary_v5.csv`: written after the backstepping laws and the design
//!   model's stages took the sines and cosines of phi and theta from a libm base kept across
//!   steps (`rotorlab::trig::SinCosFollow`) and FBSC's boundary layer multiplied by reciprocals
//!   where it divided (issue 12, fourth pass).
//!   Every cell must parse to the same bits: any change to the arithmetic of the reproduction
//!   shows here.
//! - `golden/paper_3s_summary_v4.csv`: written after the design model's stages took their sines
//!   and cosines from the step's start by angle addition (`rotorlab::trig::SinCosNear`) and the
//!   helix and circle their x and y from one sine and cosine (issue 12, third pass). Against it the
//!   design-model and rigid-body BSC cells agree to 1e-9 and every cell keeps its outcome (the
//!   chaotic rigid-body cells, as below, only that). v3 (the second pass) was held the same way
//!   by v4 and is gone.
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

/// Row `a` of `header`'s table flies as row `b` of an older table did: the same cell, the same
/// outcome, a divergence within 5.5 ms of the older one.
fn assert_same_outcome(header: &[String], a: &[String], b: &[String], older: &str) {
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (outcome, at) = (col("outcome"), col("diverged_at_s"));
    assert_eq!(a[0], b[0]);
    assert_eq!(a[outcome], b[outcome], "{}: outcome", a[0]);
    if let (Ok(x), Ok(y)) = (a[at].parse::<f64>(), b[at].parse::<f64>()) {
        assert!((x - y).abs() <= 0.0055, "{}: diverged at {x} s, in {older} at {y} s", a[0]);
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
    let golden = cells(include_str!("golden/paper_3s_summary_v5.csv"));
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
fn the_design_model_and_rigid_bsc_cells_match_v4_to_rounding_and_every_cell_keeps_its_outcome() {
    let now = now();
    let v4 = cells(include_str!("golden/paper_3s_summary_v4.csv"));
    assert_eq!(now[0], v4[0], "header");
    let col = |name: &str| now[0].iter().position(|h| h == name).unwrap();
    let (plant, controller, reason) = (col("plant"), col("controller"), col("reason"));
    let mut worst = [0.0f64; 2];
    for (a, b) in now.iter().zip(&v4).skip(1) {
        assert_same_outcome(&now[0], a, b, "v4");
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
    println!("worst relative change against v4: design model {:e}, rigid-body BSC {:e}", worst[0], worst[1]);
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
