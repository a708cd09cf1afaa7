//! Contenders: named controller configurations, from one place. The defaults are the paper's
//! three (BSC, BSC-sat, FBSC, with the matrix's boundary layers at the control period flown) and
//! the baselines a reviewer asks for (PID, SE(3), SMC, STSMC, LQR) at their documented defaults. A
//! user's file (`--contenders FILE`) holds `[[contender]]` tables: `label` plus a `[controller]`
//! table's keys (`kind = "pid"`, gains ...).

use crate::paper::{controller, PaperController, PaperSettings};
use crate::RunError;
use rotorlab::control::{ControllerConfig, PidConfig, Se3Config, SlidingModeConfig};
use rotorlab::FieldError;
use std::path::Path;

/// A named controller configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Contender {
    /// Name in tables and file names.
    pub label: String,
    /// The controller; for the paper's backstepping laws, `None` here means "the matrix's law at
    /// the flight's control period" (their boundary layers scale with T).
    pub controller: Option<ControllerConfig>,
    /// Which of the paper's laws, where it is one (built per control period).
    pub paper: Option<PaperController>,
}

impl Contender {
    /// The controller at control period `control_period_s`, carrying the label as its name.
    pub fn config(&self, control_period_s: f64) -> ControllerConfig {
        let mut c = match (&self.controller, self.paper) {
            (Some(c), _) => c.clone(),
            (None, Some(p)) => controller(p, &PaperSettings::default(), control_period_s),
            (None, None) => ControllerConfig::default(),
        };
        c.set_name(&self.label);
        c
    }

    /// Puts this contender in `sc`'s controller: a paper law (`controller` None) is its switching
    /// law on `sc`'s own backstepping gains and limits at `sc`'s control period; any other, its
    /// configuration. What a sweep's `controllers` and `rotorlab run --contender` fly.
    pub fn apply(&self, sc: &mut rotorlab::Scenario) {
        match (&self.controller, self.paper) {
            (None, Some(p)) => {
                let switching = crate::paper::switching(p, &PaperSettings::default(), sc.control_period_s);
                let mut b = sc.controller.as_backstepping().cloned().unwrap_or_default();
                b.switching = switching;
                b.name = Some(p.name().into());
                sc.controller = ControllerConfig::Backstepping(b);
            }
            _ => sc.controller = self.config(sc.control_period_s),
        }
    }

    fn fixed(label: &str, c: ControllerConfig) -> Self {
        Self { label: label.into(), controller: Some(c), paper: None }
    }
}

/// The paper's three laws.
pub fn paper_three() -> Vec<Contender> {
    PaperController::ALL
        .iter()
        .map(|p| Contender { label: p.name().into(), controller: None, paper: Some(*p) })
        .collect()
}

/// Every built-in contender: the paper's three and the seven baselines.
pub fn defaults() -> Vec<Contender> {
    let mut v = paper_three();
    v.push(Contender::fixed("pid", ControllerConfig::Pid(PidConfig::default())));
    v.push(Contender::fixed("se3", ControllerConfig::Se3(Se3Config::default())));
    v.push(Contender::fixed("smc", ControllerConfig::SlidingMode(SlidingModeConfig::default())));
    v.push(Contender::fixed("stsmc", ControllerConfig::SlidingMode(SlidingModeConfig::super_twisting())));
    v.push(Contender::fixed("lqr", ControllerConfig::Lqr(rotorlab::control::lqr::LqrConfig::default())));
    v.push(Contender::fixed("indi", ControllerConfig::Indi(rotorlab::control::IndiConfig::default())));
    v.push(Contender::fixed("nmpc", ControllerConfig::Nmpc(rotorlab::control::nmpc::NmpcConfig::default())));
    v
}

/// Parses a contenders file: `[[contender]]` tables, each a `label` and a controller's keys.
/// Errors name `contender[i].key`.
pub fn parse(src: &str) -> Result<Vec<Contender>, FieldError> {
    let doc: toml::Table = toml::from_str(src).map_err(|e| {
        let line = e.span().map(|s| src[..s.start.min(src.len())].matches('\n').count() + 1);
        FieldError::new(line.map(|l| format!("line {l}")).unwrap_or_default(), e.message().to_string())
    })?;
    for k in doc.keys() {
        if k != "contender" {
            return Err(FieldError::new(k.clone(), "unknown key: a contenders file holds [[contender]] tables only"));
        }
    }
    let list = match doc.get("contender") {
        Some(toml::Value::Array(a)) => a.clone(),
        Some(_) => return Err(FieldError::new("contender", "write [[contender]] tables")),
        None => return Err(FieldError::new("contender", "no [[contender]] table: add one per controller")),
    };
    if list.len() > MAX_CONTENDERS {
        return Err(FieldError::new(
            "contender",
            format!("{} contenders: at most {MAX_CONTENDERS} (each flies every flight of a campaign)", list.len()),
        ));
    }
    let mut out: Vec<Contender> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, v) in list.into_iter().enumerate() {
        let at = |e: FieldError| e.at("contender", i);
        let toml::Value::Table(mut t) = v else {
            return Err(at(FieldError::new("", "must be a table")));
        };
        let label = match t.remove("label") {
            Some(toml::Value::String(s)) if !s.trim().is_empty() => s,
            Some(_) => return Err(at(FieldError::new("label", "must be a non-empty string"))),
            None => return Err(at(FieldError::new("label", "missing: name the contender (label = \"pid-soft\")"))),
        };
        check_label(&label).map_err(|m| at(FieldError::new("label", m)))?;
        if !seen.insert(label.clone()) {
            return Err(at(FieldError::new("label", format!("`{label}` is used twice"))));
        }
        if t.is_empty() {
            // A label alone names a built-in.
            match find(&defaults(), &label) {
                Some(b) => {
                    out.push(b.clone());
                    continue;
                }
                None => {
                    let names: Vec<String> = defaults().into_iter().map(|c| c.label).collect();
                    return Err(at(FieldError::new(
                        "kind",
                        format!("missing: `{label}` is no built-in ({}); give kind and its keys", names.join(", ")),
                    )));
                }
            }
        }
        let c: ControllerConfig = toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| at(FieldError::new("", e.message().to_string())))?;
        c.validate().map_err(at)?;
        out.push(Contender::fixed(&label, c));
    }
    Ok(out)
}

/// The most contenders a file may hold.
pub const MAX_CONTENDERS: usize = 1000;
/// The longest label (it names folders and table columns).
pub const MAX_LABEL_CHARS: usize = 64;

/// A label names run folders, CSV cells and Markdown and HTML table columns: 1 to 64 of ASCII
/// letters, digits and `-_.+`, so that nothing downstream has to escape it (a `/` made every
/// flight invalid, a `|` added table columns, a newline broke `--resume`).
pub fn check_label(label: &str) -> Result<(), String> {
    let ok = |c: char| c.is_ascii_alphanumeric() || "-_.+".contains(c);
    if label.is_empty() || label.chars().count() > MAX_LABEL_CHARS || !label.chars().all(ok) || label.starts_with('.') {
        return Err(format!(
            "`{}`: a label is 1 to {MAX_LABEL_CHARS} ASCII letters, digits and - _ . + (not starting with .)",
            label.escape_debug()
        ));
    }
    Ok(())
}

/// Reads a contenders file.
pub fn load(path: &Path) -> Result<Vec<Contender>, RunError> {
    let src = crate::fs::read_input(path).map_err(|e| RunError::Input(format!("contenders file: {e}")))?;
    parse(&src).map_err(|e| RunError::Input(format!("{}: {e}", path.display())))
}

/// `base` with the contenders of `file` added; a label already in `base` is replaced (what every
/// campaign's `--contenders FILE` does).
pub fn with_file(mut base: Vec<Contender>, file: Option<&Path>) -> Result<Vec<Contender>, RunError> {
    if let Some(f) = file {
        for c in load(f)? {
            match base.iter_mut().find(|d| d.label == c.label) {
                Some(d) => *d = c,
                None => base.push(c),
            }
        }
    }
    Ok(base)
}

/// The contender named `label` among `list`.
pub fn find<'a>(list: &'a [Contender], label: &str) -> Option<&'a Contender> {
    list.iter().find(|c| c.label == label)
}

/// The contender named `label` among `list`, or an error keyed `key` listing the labels present.
pub fn find_or_list<'a>(list: &'a [Contender], label: &str, key: &str) -> Result<&'a Contender, FieldError> {
    find(list, label).ok_or_else(|| {
        let names: Vec<&str> = list.iter().map(|c| c.label.as_str()).collect();
        FieldError::new(key, format!("`{label}` is no contender here: expected one of {}", names.join(", ")))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_parse_and_errors_name_the_entry() {
        let src = "[[contender]]\nlabel = \"pid-soft\"\nkind = \"pid\"\npos_p = [0.5, 0.5, 0.8]\n\n[[contender]]\nlabel = \"se3-stiff\"\nkind = \"se3\"\nkp_pos = [10.0, 10.0, 20.0]\n";
        let c = parse(src).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].config(0.001).label(), "pid-soft");
        let bad = src.replace("kp_pos = [10.0, 10.0, 20.0]", "kp_pos = [10.0, -1.0, 20.0]");
        assert_eq!(parse(&bad).unwrap_err().key, "contender[1].kp_pos[1]");
        let unknown = src.replace("pos_p", "pos_pp");
        let e = parse(&unknown).unwrap_err();
        assert!(e.key.starts_with("contender[0]") && e.message.contains("pos_pp"), "{e}");
        assert_eq!(
            parse(&src.replace("label = \"se3-stiff\"", "label = \"pid-soft\"")).unwrap_err().key,
            "contender[1].label"
        );
    }

    #[test]
    fn defaults_have_distinct_labels_and_validate() {
        let d = defaults();
        assert_eq!(
            d.iter().map(|c| c.label.as_str()).collect::<Vec<_>>(),
            ["bsc", "bsc_sat", "fbsc", "pid", "se3", "smc", "stsmc", "lqr", "indi", "nmpc"]
        );
        for c in &d {
            c.config(0.001).validate().unwrap();
            assert_eq!(c.config(0.01).label(), c.label);
        }
    }
}
