//! Many flights on all cores, side by side in lanes where they may share them: the flights of
//! one plant kind, path and timing (`rotorlab::run::lane_groups`) four at a time
//! (`rotorlab::fly_all`), the groups, most work first, to whichever core is free. Each result is
//! its flight's flown alone, bit for bit, so a campaign hands its flights here in any order and
//! gets them back in its own.

use crate::RunError;
use rayon::prelude::*;
use rotorlab::error::FieldError;
use rotorlab::{Logging, RunResult, Scenario};

/// Flies `scs` keeping what `logging` asks for, and hands each result with its index to `each`
/// (from any thread, in no set order: to write it, count it, reduce it); returns what `each`
/// returned, in `scs`' order. The first error (a scenario's or `each`'s) ends it.
pub fn fly_each<T: Send>(
    scs: &[Scenario],
    logging: Logging,
    each: impl Fn(usize, RunResult) -> Result<T, RunError> + Sync,
) -> Result<Vec<T>, RunError> {
    fly_each_result(scs, logging, |i, r| each(i, r?))
}

/// `fly_each` handing `each` every flight's result, a scenario's error too (result i is
/// `rotorlab::fly_scenario_logging(&scs[i], logging)`'s); only `each`'s own error ends it.
pub fn fly_each_result<T: Send>(
    scs: &[Scenario],
    logging: Logging,
    each: impl Fn(usize, Result<RunResult, FieldError>) -> Result<T, RunError> + Sync,
) -> Result<Vec<T>, RunError> {
    let refs: Vec<&Scenario> = scs.iter().collect();
    let mut groups = rotorlab::run::lane_groups(&refs);
    // Control samples to fly: the longest groups start first, so that none is left for the end.
    let work = |g: &[usize]| -> f64 { g.iter().map(|&i| scs[i].duration_s / scs[i].control_period_s).sum() };
    groups.sort_by(|a, b| work(b).total_cmp(&work(a)));
    let done: Vec<Vec<(usize, T)>> = groups
        .iter()
        .par_bridge()
        .map(|g| {
            let group: Vec<Scenario> = g.iter().map(|&i| scs[i].clone()).collect();
            g.iter()
                .zip(rotorlab::fly_all(&group, logging))
                .map(|(&i, r)| Ok((i, each(i, r)?)))
                .collect::<Result<Vec<_>, RunError>>()
        })
        .collect::<Result<_, RunError>>()?;
    let mut out: Vec<Option<T>> = (0..scs.len()).map(|_| None).collect();
    for (i, v) in done.into_iter().flatten() {
        out[i] = Some(v);
    }
    // `lane_groups` puts every index in exactly one group.
    Ok(out.into_iter().map(|v| v.expect("every flight was flown")).collect())
}

/// The most worker threads a campaign may ask for (`--threads`, Python's `threads=`): far past
/// any machine's cores, short of the minutes a million threads take to spawn.
pub const MAX_THREADS: usize = 1024;

/// A thread count asked for, checked: 1 to `MAX_THREADS`.
pub fn check_threads(n: usize) -> Result<usize, String> {
    if (1..=MAX_THREADS).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} threads: ask for 1 to {MAX_THREADS} (or leave it out for all cores)"))
    }
}
