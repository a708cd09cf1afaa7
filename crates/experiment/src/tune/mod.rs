//! Tuning: every contender tuned with the same optimiser (CMA-ES with IPOP restarts, `cmaes`) and
//! budget on training flights (`spec`), then judged on test flights it never saw (`run`).

pub mod cmaes;
pub mod run;
pub mod spec;

pub use run::{tune, Evaluation, GenerationReport, TuneResult};
pub use spec::{Parameter, TuneSpec};
