//! Setting a scenario field by its key path (`disturbance.wind[0].w20_mps`) in the TOML value of
//! a scenario: the syntax of `set` and `vary` (and, later, of tuning).

use rotorlab::scenario::{parse_key_path, KeySegment};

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
}
