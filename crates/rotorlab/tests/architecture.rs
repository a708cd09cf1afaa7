//! The invariants of docs/ARCHITECTURE.md that a reading of the source can check.
//!
//! - The library's modules are layered: each imports (outside its `#[cfg(test)]` module) only
//!   modules of lower levels.
//! - Only `plant/` matches on plant kinds and only `control/` on controller kinds: a new kind is
//!   its file and its registration, and no other crate has an arm to add.
//! - The library reads no file but the two a scenario names (a CSV trajectory, a fuzzy system).

use std::path::{Path, PathBuf};

/// Bottom-up: a module imports only modules of lower levels.
const LEVELS: [&[&str]; 10] = [
    &["error", "lanes", "spare"],
    &["trig", "vehicle"],
    &["state", "ode"],
    &["trajectory"],
    &["plant", "sensors"],
    &["control", "disturbance", "estimator"],
    &["sim"],
    &["metrics", "limit_cycle"],
    &["vitals", "scenario"],
    &["feasibility", "run"],
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// A file's text without its test module (`#[cfg(test)]` followed by `mod`, to the end: the
/// convention of every file here) and without comments; nothing of a test module's own file
/// (`tests.rs`, declared `#[cfg(test)] mod tests;` at the end of its parent).
fn code(path: &Path) -> String {
    if path.file_name().is_some_and(|n| n == "tests.rs") {
        return String::new();
    }
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let end = (0..lines.len())
        .find(|&i| {
            lines[i].trim() == "#[cfg(test)]"
                && lines[i + 1..]
                    .iter()
                    .find(|l| !l.trim().is_empty())
                    .is_some_and(|l| l.trim_start().starts_with("mod "))
        })
        .unwrap_or(lines.len());
    lines[..end]
        .iter()
        .map(|l| {
            let t = l.trim_start();
            if t.starts_with("//") {
                ""
            } else {
                l.split(" // ").next().unwrap_or("")
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The module of the library a source file belongs to (`src/plant/rotor.rs` -> "plant").
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    let m = first.trim_end_matches(".rs");
    (m != "lib").then(|| m.to_string())
}

#[test]
fn each_library_module_imports_only_lower_levels() {
    let src = root().join("crates/rotorlab/src");
    let level = |m: &str| LEVELS.iter().position(|l| l.contains(&m));
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut checked = 0;
    for f in &files {
        let Some(m) = module_of(&src, f) else { continue };
        let Some(own) = level(&m) else { panic!("{}: module `{m}` has no level in LEVELS: add it", f.display()) };
        let text = code(f);
        for (i, _) in text.match_indices("crate::") {
            let name: String = text[i + 7..].chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            if name == m || name.chars().next().is_some_and(|c| c.is_ascii_uppercase()) {
                continue; // itself, or an item re-exported at the root (FieldError)
            }
            match level(&name) {
                Some(l) => assert!(
                    l < own,
                    "{}: `{m}` (level {own}) imports `crate::{name}` (level {l}): only lower levels",
                    f.display()
                ),
                None if name == "fly_scenario" => {
                    panic!("{}: `{m}` imports the root's re-export of `run`", f.display())
                }
                None => {}
            }
            checked += 1;
        }
    }
    assert!(checked > 100, "the premise: the library's files import each other ({checked} imports seen)");
}

/// `PlantKind::X =>` (or in a pattern list) and `ControllerConfig::X(..) =>`: a match on a kind.
fn kind_arms(text: &str, kind: &str) -> Vec<String> {
    text.lines()
        .filter(|l| {
            let l = l.trim();
            l.contains(&format!("{kind}::")) && l.contains("=>") && l.find(&format!("{kind}::")) < l.find("=>")
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn only_plant_and_control_match_on_their_kinds() {
    let mut files = Vec::new();
    for dir in ["crates/rotorlab/src", "crates/experiment/src", "crates/cli/src", "python/src"] {
        rust_files(&root().join(dir), &mut files);
    }
    let plant = root().join("crates/rotorlab/src/plant");
    let control = root().join("crates/rotorlab/src/control");
    for f in &files {
        let text = code(f);
        if !f.starts_with(&plant) {
            let arms = kind_arms(&text, "PlantKind");
            assert!(arms.is_empty(), "{}: matches plant kinds (plant/ answers for them): {arms:?}", f.display());
        }
        if !f.starts_with(&control) {
            let arms = kind_arms(&text, "ControllerConfig");
            let arms: Vec<_> = arms.iter().filter(|a| !a.contains("ControllerConfig::default()")).collect();
            assert!(arms.is_empty(), "{}: matches controller kinds (control/ answers for them): {arms:?}", f.display());
        }
    }
    // The check sees what it looks for: plant/ and control/ do match.
    let mut own = Vec::new();
    rust_files(&plant, &mut own);
    assert!(own.iter().any(|f| !kind_arms(&code(f), "PlantKind").is_empty()));
}

#[test]
fn the_library_reads_only_the_files_a_scenario_names() {
    // The CSV trajectory (`trajectory.file`) and, through rotorlab-fuzzy, FBSC's `system` file.
    let allowed = ["crates/rotorlab/src/trajectory/spline.rs", "crates/fuzzy/src/format/mod.rs"];
    let mut files = Vec::new();
    rust_files(&root().join("crates/rotorlab/src"), &mut files);
    rust_files(&root().join("crates/fuzzy/src"), &mut files);
    let mut found = Vec::new();
    for f in &files {
        let text = code(f);
        let io = ["std::fs", "fs::read", "File::open", "File::create", "OpenOptions", "fs::write"];
        if io.iter().any(|k| text.contains(k)) {
            let rel = f.strip_prefix(root()).unwrap().to_string_lossy().replace("crates/rotorlab/../../", "");
            found.push(rel.trim_start_matches("./").to_string());
        }
    }
    for f in &found {
        assert!(
            allowed.iter().any(|a| f.ends_with(a)),
            "{f} touches the file system: files are the experiment crate's (rotorlab-experiment::fs)"
        );
    }
    assert_eq!(found.len(), allowed.len(), "each allowed reader still reads: {found:?}");
}
