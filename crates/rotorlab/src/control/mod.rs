//! Controllers, one file each, behind one trait. A controller sees only the measured state, the
//! reference and its own nominal vehicle parameters; it never reads the plant.

pub mod bsc;
pub mod fbsc;
pub mod jet;
pub mod switching;

pub use bsc::{Backstepping, BscGains, BscInternals, BscLimits};
pub use switching::{Switching, SwitchingConfig};

use crate::plant::{Command, VehicleState};
use crate::trajectory::Reference;

/// A sampled controller: called once per control period, its command is held until the next call.
pub trait Controller: Send {
    /// Short name for tables ("bsc", "bsc_sat", "fbsc").
    fn name(&self) -> &str;
    /// The command for this sample. `dt_s` is the control period.
    fn update(&mut self, t: f64, dt_s: f64, measured: &VehicleState, reference: &Reference) -> Command;
    /// The sliding variables of the four channels (z, phi, theta, psi) at the last update, for logs.
    fn surfaces(&self) -> [f64; 4] {
        [0.0; 4]
    }
}
