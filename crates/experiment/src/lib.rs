//! rotorlab-experiment: campaigns over the simulation library. Contenders (`contenders`: named
//! controller configurations, from one place), the comparison beyond the paper (`beyond`), many
//! flights on all cores in lanes (`flights`). Run folders (`run_folder`,
//! `timeseries`, `fs`), the paper matrix and its verdicts (`paper`), the FBSC design sweep
//! (`fbsc_sweep`), robustness to each unmodelled factor (`robustness`), Monte Carlo sweeps
//! (`montecarlo`), statistics (`stats`), and the one place that renders results as Markdown and
//! CSV (`report`). Results are typed rows; no sentence is built outside `report`.
#![warn(missing_docs)]

pub mod ablation;
pub mod battery;
pub mod beyond;
pub mod contenders;
pub mod error;
pub mod fbsc_sweep;
pub mod flights;
pub mod fs;
pub mod montecarlo;
pub mod paper;
pub mod report;
pub mod robustness;
pub mod run_folder;
pub mod stats;
pub mod timeseries;
pub mod tune;
pub mod tuned;

pub use error::RunError;
pub use run_folder::{
    read_run, stream_csv, write_run, write_run_as, write_run_copying, write_run_streamed, write_run_without_log,
    StreamedCsv,
};
