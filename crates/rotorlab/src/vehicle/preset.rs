//! Vehicle presets: airframes from published identifications, as scenario fragments. A scenario
//! names one with `vehicle.preset = "NAME"`; every key it writes itself still wins over the
//! preset's. Each file under `crates/rotorlab/presets/` cites its sources; docs/vehicles.md has
//! the table.

use serde::{Deserialize, Serialize};

/// The presets rotorlab ships.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The paper's vehicle, flagged non-physical (Iz > Ix + Iy).
    Paper,
    /// The paper's vehicle with an Iz a rigid body can have.
    PaperPhysical,
    /// Bitcraze Crazyflie 2.0 (Luis and Le Ny 2016).
    Crazyflie,
    /// AscTec Hummingbird as RotorPy ships it.
    Hummingbird,
    /// A 5-inch racing quadrotor: Agilicious (Foehn et al. 2022).
    Agilicious,
}

impl Preset {
    /// Every preset, in declaration order.
    pub const ALL: [Preset; 5] =
        [Preset::Paper, Preset::PaperPhysical, Preset::Crazyflie, Preset::Hummingbird, Preset::Agilicious];

    /// The preset's name as written in `vehicle.preset`.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Paper => "paper",
            Preset::PaperPhysical => "paper_physical",
            Preset::Crazyflie => "crazyflie",
            Preset::Hummingbird => "hummingbird",
            Preset::Agilicious => "agilicious",
        }
    }

    /// The preset as a scenario fragment (`[vehicle]`, `[plant.rigid_body]` and its rotor).
    pub fn toml(self) -> &'static str {
        match self {
            Preset::Paper => include_str!("../../presets/paper.toml"),
            Preset::PaperPhysical => include_str!("../../presets/paper_physical.toml"),
            Preset::Crazyflie => include_str!("../../presets/crazyflie.toml"),
            Preset::Hummingbird => include_str!("../../presets/hummingbird.toml"),
            Preset::Agilicious => include_str!("../../presets/agilicious.toml"),
        }
    }

    /// The hover rotor speed from the source's own numbers, rad/s: sqrt(m g / (4 k_f)) in the
    /// source's units (rpm for the Crazyflie's C_T), converted once here; `None` where rotorlab
    /// chose the rotors itself (the paper gives none).
    pub fn source_hover_speed_radps(self) -> Option<f64> {
        let rpm_to_radps = std::f64::consts::TAU / 60.0;
        match self {
            Preset::Paper | Preset::PaperPhysical => None,
            // Luis and Le Ny: C_T = 3.1582e-10 N/rpm^2, m 0.027 kg, g 9.81.
            Preset::Crazyflie => Some((0.027_f64 * 9.81 / (4.0 * 3.1582e-10)).sqrt() * rpm_to_radps),
            Preset::Hummingbird => Some((0.5_f64 * 9.81 / (4.0 * 5.57e-6)).sqrt()),
            Preset::Agilicious => Some((0.752_f64 * 9.81 / (4.0 * 1.562522e-6)).sqrt()),
        }
    }

    /// Merges the preset under a scenario's own table: the scenario's keys win, tables merge
    /// key by key.
    pub fn merge_under(self, scenario: toml::Table) -> Result<toml::Table, String> {
        let mut base: toml::Table =
            toml::from_str(self.toml()).map_err(|e| format!("preset `{}` is not valid TOML: {e}", self.name()))?;
        merge(&mut base, scenario);
        Ok(base)
    }

    /// Sets the airframe of a whole scenario table: the preset's keys win, and `vehicle.preset`
    /// names it (what setting one key of a built scenario means, as the Python API does).
    pub fn apply_over(self, scenario: &mut toml::Table) -> Result<(), String> {
        let top: toml::Table =
            toml::from_str(self.toml()).map_err(|e| format!("preset `{}` is not valid TOML: {e}", self.name()))?;
        merge(scenario, top);
        if let Some(toml::Value::Table(v)) = scenario.get_mut("vehicle") {
            v.insert("preset".into(), toml::Value::String(self.name().into()));
        }
        Ok(())
    }
}

/// Merges a battery pack's values (`pack_toml`, the pack named `name`) under the scenario
/// table's own `plant.rigid_body.battery` (its keys win).
pub fn merge_pack_under(name: &str, pack_toml: &str, scenario: &mut toml::Table) -> Result<(), String> {
    let values: toml::Table =
        toml::from_str(pack_toml).map_err(|e| format!("battery pack `{name}` is not valid TOML: {e}"))?;
    let battery = scenario
        .get_mut("plant")
        .and_then(|p| p.as_table_mut())
        .and_then(|p| p.get_mut("rigid_body"))
        .and_then(|r| r.as_table_mut())
        .and_then(|r| r.get_mut("battery"))
        .and_then(|b| b.as_table_mut())
        .ok_or_else(|| "a battery pack needs the table [plant.rigid_body.battery]".to_string())?;
    let own = std::mem::take(battery);
    let mut base = values;
    merge(&mut base, own);
    *battery = base;
    Ok(())
}

/// Puts a battery pack's values (`pack_toml`, the pack named `name`) over the scenario table's
/// `plant.rigid_body.battery` (creating it), the pack's keys winning, and names the pack there:
/// what setting `plant.rigid_body.battery.pack` of a built scenario means (its other battery
/// keys already hold values, so merging under them would leave the pack unused).
pub fn apply_pack_over(name: &str, pack_toml: &str, scenario: &mut toml::Table) -> Result<(), String> {
    let values: toml::Table =
        toml::from_str(pack_toml).map_err(|e| format!("battery pack `{name}` is not valid TOML: {e}"))?;
    let mut cur = scenario;
    for k in ["plant", "rigid_body", "battery"] {
        let next = cur.entry(k).or_insert_with(|| toml::Value::Table(Default::default()));
        cur = next.as_table_mut().ok_or_else(|| format!("`{k}` on the way to the battery is not a table"))?;
    }
    merge(cur, values);
    cur.insert("pack".into(), toml::Value::String(name.into()));
    Ok(())
}

/// Merges `over` into `base`, `over`'s keys winning, tables key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}
