//! `rotorlab fbsc-sweep`: the Phi / tau_d sweep behind FBSC's defaults.

use anyhow::{Context, Result};
use clap::Args;
use rotorlab::experiment::paper::{fbsc_sweep, SweepPoint};
use rotorlab::sim::log::write_atomic;
use std::fmt::Write as _;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args)]
pub struct SweepArgs {
    /// Output folder for sweep.csv and sweep.md.
    #[arg(long, default_value = "out/fbsc-sweep")]
    pub out: PathBuf,
    /// Flight duration, s.
    #[arg(long, default_value_t = 100.0)]
    pub duration: f64,
    /// Print nothing but errors.
    #[arg(short, long)]
    pub quiet: bool,
}

pub const PERIODS: [f64; 2] = [0.001, 0.01];
pub const NUMBERS: [f64; 7] = [0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0];
pub const FRACTIONS: [f64; 4] = [0.0, 0.25, 0.5, 0.9];

pub fn table(points: &[SweepPoint]) -> String {
    let mut s = String::from(
        "| T, ms | kappa | rho | outcome | IAE x+y+z (t > t_s) | worst RMSE (t > t_s), m | chattering / BSC (sum of 4 inputs) | energy / BSC (sum of 4 inputs) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for p in points {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.4} | {:.3e} | {:.4} | {:.4} |",
            p.control_period_s * 1000.0,
            p.layer_number,
            p.rate_fraction,
            p.outcome,
            p.iae_xyz_after_settle,
            p.worst_rmse_after_settle_m,
            p.chattering_vs_bsc,
            p.energy_vs_bsc
        );
    }
    s
}

pub fn run(a: SweepArgs) -> Result<ExitCode> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(crate::BadInput(format!("--duration {}: must be a positive number of seconds", a.duration)).into());
    }
    let pts = fbsc_sweep(a.duration, &PERIODS, &NUMBERS, &FRACTIONS).map_err(anyhow::Error::msg)?;
    let md = format!(
        "# FBSC sweep: kappa x rho (Phi = kappa T Delta, tau_d = rho min(1/k, Phi/Delta))\n\nDisturbed helix, design model, {} s. Chattering and energy: per input divided by BSC-sgn's on the same flight, summed over the four inputs (BSC-sgn = 4).\n\n{}",
        a.duration,
        table(&pts)
    );
    if !a.quiet {
        print!("{md}");
    }
    write_atomic(&a.out.join("sweep.md"), |f| f.write_all(md.as_bytes())).context("writing sweep.md")?;
    write_atomic(&a.out.join("sweep.csv"), |f| {
        let mut w = csv::Writer::from_writer(f);
        for p in &pts {
            w.serialize(p).map_err(std::io::Error::other)?;
        }
        w.flush()
    })
    .context("writing sweep.csv")?;
    Ok(ExitCode::SUCCESS)
}
