//! The matrix and the flights beyond it flown together (`beyond::run_with_matrix`) and apart
//! (`paper::run_cases`, `beyond::run`), side by side in lanes, give what each flight flown alone
//! gives, flying each shared flight once.

use rotorlab_experiment::beyond;
use rotorlab_experiment::contenders;
use rotorlab_experiment::paper::{self, PaperSettings};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

#[test]
fn flying_the_matrix_and_beyond_together_changes_no_result() {
    // Together, the flights that share a path fly side by side in lanes (rigid bodies, with their
    // logs): every log handed to the callbacks is the one flown alone, to the bit.
    let settings = PaperSettings { duration_s: 2.0, ..PaperSettings::default() };
    let cases = paper::matrix();
    let contenders = contenders::defaults();
    let log_of = |r: &rotorlab::RunResult| format!("{:?}", r.flight.log);
    let (logs_apart, logs_together) = (Mutex::new(HashMap::new()), Mutex::new(HashMap::new()));
    let keep = |logs: &Mutex<HashMap<String, String>>, id: String, log: String| {
        logs.lock().expect("no test thread panicked").insert(id, log);
    };
    // The oracle: each flight flown alone, in turn.
    let apart: Vec<_> = cases
        .iter()
        .map(|c| {
            let sc = c.scenario(&settings);
            let r = rotorlab::fly_scenario(&sc).expect("flies");
            keep(&logs_apart, format!("case {}", c.id()), log_of(&r));
            (*c, sc, r)
        })
        .collect();
    let rows_apart: Vec<_> = beyond::cells()
        .into_iter()
        .flat_map(|cell| contenders.iter().map(move |c| (cell, c)))
        .map(|(cell, c)| {
            let sc = beyond::scenario(cell, c, &settings);
            let r = rotorlab::fly_scenario(&sc).expect("flies");
            keep(&logs_apart, format!("row {}", sc.name), log_of(&r));
            (sc.name.clone(), r)
        })
        .collect();
    // And the same flights through the campaign's own two calls (side by side in lanes).
    let cases_alone = paper::run_cases(&cases, &settings, |_, _| Ok(())).unwrap();
    let rows_alone = beyond::run(&contenders, &settings, |_, _, _| Ok(())).unwrap();
    let (seen_cases, seen_rows, twins) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let (together, rows_together) = beyond::run_with_matrix(
        &cases,
        &contenders,
        &settings,
        |cr, r| {
            assert_eq!(cr.samples, r.flight.samples);
            keep(&logs_together, format!("case {}", cr.case.id()), log_of(r));
            seen_cases.fetch_add(1, Ordering::Relaxed);
            Ok(())
        },
        |row, sc, r, twin| {
            assert_eq!(sc.name, row.id());
            // The matrix's case of the same flight, where the matrix asked for it too.
            if let Some(cr) = twin {
                assert!(beyond::same_flight(&cr.scenario, sc), "{} is not {}", cr.case.id(), row.id());
                twins.fetch_add(1, Ordering::Relaxed);
            }
            keep(&logs_together, format!("row {}", row.id()), log_of(r));
            seen_rows.fetch_add(1, Ordering::Relaxed);
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(seen_cases.into_inner(), cases.len());
    assert_eq!(seen_rows.into_inner(), rows_apart.len());
    // BSC, BSC-sat and FBSC on the four rigid-body cells at 1 ms.
    assert_eq!(twins.into_inner(), 12);
    assert_eq!(together.len(), apart.len());
    for (((case, sc, a), b), c) in apart.iter().zip(&together).zip(&cases_alone) {
        for b in [b, c] {
            assert_eq!(*case, b.case);
            assert_eq!(*sc, b.scenario);
            assert_eq!((a.flight.outcome, a.flight.samples), (b.outcome, b.samples), "{}", case.id());
            assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics), "{}", case.id());
        }
    }
    assert_eq!(rows_together.len(), rows_apart.len());
    for (((id, a), b), c) in rows_apart.iter().zip(&rows_together).zip(&rows_alone) {
        for b in [b, c] {
            assert_eq!((id.clone(), a.flight.outcome), (b.id(), b.outcome));
            assert_eq!(format!("{:?}", a.metrics), format!("{:?}", b.metrics), "{id}");
        }
    }
    let (apart, together) = (logs_apart.into_inner().unwrap(), logs_together.into_inner().unwrap());
    assert_eq!(apart.len(), cases.len() + rows_apart.len());
    assert_eq!(apart.len(), together.len());
    for (id, log) in &apart {
        assert!(together.get(id) == Some(log), "{id}: the log flown together differs");
    }
}

#[test]
fn the_built_in_paper_contenders_fly_the_matrix_flights_at_1_ms_on_the_rigid_body() {
    let settings = PaperSettings::default();
    let contenders = contenders::defaults();
    let matrix: Vec<_> = paper::matrix().iter().map(|c| c.scenario(&settings)).collect();
    let mut shared = Vec::new();
    for cell in beyond::cells() {
        for c in &contenders {
            let sc = beyond::scenario(cell, c, &settings);
            if matrix.iter().any(|m| beyond::same_flight(m, &sc)) {
                shared.push(c.label.clone());
            }
        }
    }
    shared.sort();
    shared.dedup_by(|a, b| a == b);
    assert_eq!(shared, ["bsc", "bsc_sat", "fbsc"]);
    // A different name or description is still the same flight; a different gain is not.
    let mut renamed = matrix[0].clone();
    renamed.name = "other".into();
    renamed.description = "other".into();
    assert!(beyond::same_flight(&matrix[0], &renamed));
    let mut longer = matrix[0].clone();
    longer.duration_s += 1.0;
    assert!(!beyond::same_flight(&matrix[0], &longer));
}
