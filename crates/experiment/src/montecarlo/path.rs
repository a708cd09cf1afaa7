//! Setting a scenario field by its key path (`disturbance.wind[0].w20_mps`) in the TOML value of
//! a scenario: the syntax of `set` and `vary` (and, later, of tuning).

use rotorlab::plant::battery::BatteryPack;
use rotorlab::scenario::{parse_key_path, KeySegment};
use rotorlab::vehicle::preset::{apply_pack_over, merge_pack_under};
use rotorlab::vehicle::Preset;

/// Sets `path` in a TOML value, creating tables on the way (an unknown key is caught when the
/// scenario is read back, with its name).
pub fn set_path(v: &mut toml::Value, path: &str, x: toml::Value) -> Result<(), String> {
    let segs = parse_key_path(path)?;
    let mut cur = v;
    for (i, s) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        match s {
            KeySegment::Key(k) => {
                let t = cur
                    .as_table_mut()
                    .ok_or_else(|| format!("`{path}`: `{k}` is inside something that is not a table"))?;
                if last {
                    t.insert(k.clone(), x);
                    return Ok(());
                }
                let next_is_index = matches!(segs[i + 1], KeySegment::Index(_));
                cur = t.entry(k.clone()).or_insert_with(|| {
                    if next_is_index {
                        toml::Value::Array(vec![])
                    } else {
                        toml::Value::Table(Default::default())
                    }
                });
            }
            KeySegment::Index(n) => {
                let a = cur
                    .as_array_mut()
                    .ok_or_else(|| format!("`{path}`: index [{n}] of something that is not a list"))?;
                let len = a.len();
                let slot = a.get_mut(*n).ok_or_else(|| {
                    format!("`{path}`: index [{n}] but the list has {len} entries (set the list first)")
                })?;
                if last {
                    *slot = x;
                    return Ok(());
                }
                cur = slot;
            }
        }
    }
    Ok(())
}

/// The path of a battery's pack name.
const PACK_PATH: [&str; 4] = ["plant", "rigid_body", "battery", "pack"];

/// Sets every `(key path, value)` of `sets` in the TOML value of a built scenario. Naming a
/// preset or a pack means its values, as in a scenario file: `vehicle.preset` puts the preset's
/// values over the scenario's (its keys are all filled already), and so does
/// `plant.rigid_body.battery.pack`; a battery table set whole with a `pack` in it
/// (`"plant.rigid_body.battery" = { pack = "...", initial_soc = 0.2 }`) gets the pack's values
/// under its own keys. The set's own keys win over the preset's and the pack's whatever their
/// order. An error is the key at fault and what is wrong.
pub fn set_all(v: &mut toml::Value, sets: &[(&str, &toml::Value)]) -> Result<(), (String, String)> {
    let name_of = |k: &str, x: &toml::Value| {
        x.as_str().map(str::to_string).ok_or_else(|| (k.to_string(), format!("`{k}` takes a name (a string), not {x}")))
    };
    let pack_named = |k: &str, x: &toml::Value| -> Result<BatteryPack, (String, String)> {
        let name = name_of(k, x)?;
        toml::Value::String(name).try_into().map_err(|e: toml::de::Error| (k.to_string(), e.message().to_string()))
    };
    for &(k, x) in sets {
        let not_table = || (k.to_string(), "the scenario is not a table".to_string());
        if k == "vehicle.preset" {
            let name = name_of(k, x)?;
            let preset = Preset::ALL.into_iter().find(|p| p.name() == name).ok_or_else(|| {
                let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
                (k.to_string(), format!("`{name}` is not one of {}", names.join(", ")))
            })?;
            preset.apply_over(v.as_table_mut().ok_or_else(not_table)?).map_err(|m| (k.to_string(), m))?;
        } else if k == PACK_PATH.join(".") {
            let pack = pack_named(k, x)?;
            apply_pack_over(pack.name(), pack.toml(), v.as_table_mut().ok_or_else(not_table)?)
                .map_err(|m| (k.to_string(), m))?;
        }
    }
    for &(k, x) in sets {
        let segs: Vec<&str> = k.split('.').collect();
        let covers_pack = segs.len() < PACK_PATH.len() && PACK_PATH.starts_with(&segs);
        let named = covers_pack.then(|| PACK_PATH[segs.len()..].iter().try_fold(x, |t, seg| t.get(seg))).flatten();
        match named {
            Some(name) => {
                // The value nested under its own key path, the pack merged under its battery table,
                // and taken back out.
                let pack = pack_named(&format!("{k}.{}", PACK_PATH[segs.len()..].join(".")), name)?;
                let mut whole = segs.iter().rev().fold(x.clone(), |inner, seg| {
                    toml::Value::Table(toml::Table::from_iter([(seg.to_string(), inner)]))
                });
                let table = whole.as_table_mut().ok_or_else(|| (k.to_string(), "not a table".to_string()))?;
                merge_pack_under(pack.name(), pack.toml(), table).map_err(|m| (k.to_string(), m))?;
                let inner = segs.iter().try_fold(&whole, |t, seg| t.get(seg)).cloned();
                let inner = inner.ok_or_else(|| (k.to_string(), "the battery table was lost".to_string()))?;
                set_path(v, k, inner).map_err(|m| (k.to_string(), m))?;
            }
            None => set_path(v, k, x.clone()).map_err(|m| (k.to_string(), m))?,
        }
    }
    Ok(())
}

/// Parses `KEY=VALUE` (a `--set`): the key path and the value as TOML (`3.5`, `[1.0, 0.0, 0.0]`,
/// `true`, `"text"`); a bare word that is no TOML value is taken as a string (`kind=pid`).
pub fn parse_assignment(s: &str) -> Result<(String, toml::Value), String> {
    let (k, v) = s.split_once('=').ok_or_else(|| format!("`{s}`: write KEY=VALUE, e.g. vehicle.mass_kg=1.2"))?;
    let (k, v) = (k.trim(), v.trim());
    parse_key_path(k)?;
    let value = match toml::from_str::<toml::Table>(&format!("v = {v}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(v.to_string())),
        Err(_) if !v.is_empty() && v.chars().all(|c| c.is_ascii_alphanumeric() || "-_.+/".contains(c)) => {
            toml::Value::String(v.to_string())
        }
        Err(e) => return Err(format!("`{k}`: `{v}` is no TOML value ({})", e.message())),
    };
    Ok((k.to_string(), value))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_set_values_and_refuse_missing_entries() {
        let mut v: toml::Value = toml::from_str("[x]\ny = [1.0, 2.0]\n").unwrap();
        set_path(&mut v, "x.y[1]", toml::Value::Float(5.0)).unwrap();
        assert_eq!(v["x"]["y"][1].as_float(), Some(5.0));
        assert!(set_path(&mut v, "x.y[7]", toml::Value::Float(5.0)).is_err());
        assert!(set_path(&mut v, "a..b", toml::Value::Float(5.0)).is_err());
        set_path(&mut v, "new.table.key", toml::Value::Integer(3)).unwrap();
        assert_eq!(v["new"]["table"]["key"].as_integer(), Some(3));
    }

    /// A pack named through a key path fills the battery as the same pack in a scenario file
    /// does, in either form (the dotted key, or the battery table set whole), under the set's own
    /// keys; naming a preset gives its airframe.
    #[test]
    fn a_pack_or_preset_named_by_key_path_is_applied_as_in_a_file() {
        use rotorlab::Scenario;
        let file = Scenario::from_toml_str(
            "name = \"x\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[plant]\nmodel = \"rigid_body\"\n[plant.rigid_body.battery]\npack = \"crazyflie_250mah_1s\"\ninitial_soc = 0.2\n",
        )
        .unwrap();
        let want = file.plant.rigid_body.battery.unwrap();
        assert_eq!(want.capacity_ah, 0.25);
        let mut base = Scenario::paper_default();
        base.plant.model = rotorlab::scenario::PlantKind::RigidBody;
        let pack = toml::Value::String("crazyflie_250mah_1s".into());
        let soc = toml::Value::Float(0.2);
        let table: toml::Value = toml::from_str("pack = \"crazyflie_250mah_1s\"\ninitial_soc = 0.2\n").unwrap();
        let forms: [Vec<(&str, &toml::Value)>; 3] = [
            vec![("plant.rigid_body.battery.initial_soc", &soc), ("plant.rigid_body.battery.pack", &pack)],
            vec![("plant.rigid_body.battery.pack", &pack), ("plant.rigid_body.battery.initial_soc", &soc)],
            vec![("plant.rigid_body.battery", &table)],
        ];
        for sets in forms {
            let mut v = toml::Value::try_from(&base).unwrap();
            set_all(&mut v, &sets).unwrap();
            let sc: Scenario = v.try_into().unwrap();
            sc.validate().unwrap();
            assert_eq!(sc.plant.rigid_body.battery, Some(want), "{sets:?}");
        }
        // Over a battery already there, the pack's values win over the old ones.
        let mut with_battery = file.clone();
        with_battery.plant.rigid_body.battery.as_mut().unwrap().pack = None;
        with_battery.plant.rigid_body.battery.as_mut().unwrap().capacity_ah = 9.0;
        let mut v = toml::Value::try_from(&with_battery).unwrap();
        set_all(&mut v, &[("plant.rigid_body.battery.pack", &pack), ("plant.rigid_body.battery.initial_soc", &soc)])
            .unwrap();
        let sc: Scenario = v.try_into().unwrap();
        assert_eq!(sc.plant.rigid_body.battery, Some(want));
        // A preset by key path: its airframe, the set's own keys winning.
        let cf = Scenario::from_toml_str(
            "name = \"x\"\nduration_s = 20.0\ncontrol_period_s = 0.001\n[vehicle]\npreset = \"crazyflie\"\n",
        )
        .unwrap();
        let mut v = toml::Value::try_from(&base).unwrap();
        let (name, mass) = (toml::Value::String("crazyflie".into()), toml::Value::Float(0.04));
        set_all(&mut v, &[("vehicle.mass_kg", &mass), ("vehicle.preset", &name)]).unwrap();
        let sc: Scenario = v.try_into().unwrap();
        assert_eq!(sc.vehicle.mass_kg, 0.04);
        assert_eq!(sc.vehicle.ixx, cf.vehicle.ixx);
        assert_eq!(sc.plant.rigid_body.rotor, cf.plant.rigid_body.rotor);
        // A name that is no pack is refused by its key.
        let bad = toml::Value::String("nope".into());
        let mut v = toml::Value::try_from(&base).unwrap();
        let e = set_all(&mut v, &[("plant.rigid_body.battery.pack", &bad)]).unwrap_err();
        assert_eq!(e.0, "plant.rigid_body.battery.pack", "{e:?}");
    }
}
