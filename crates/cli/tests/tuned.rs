//! The committed tuned contenders regenerate to the byte (issue 35, item 2): each spec of
//! examples/tuned/ tuned again by this binary gives the committed tune.md, history.csv and
//! best_contender.toml of examples/tuned/results/<name>/, and contenders.toml (embedded in the
//! binary and flown by `rotorlab paper`, section (f)) is their join. A change to any arithmetic a
//! tuned flight passes through fails here: rerun examples/tuned/regenerate.sh and restate
//! docs/tuning.md's numbers (the boundary-layer flights are chaotic: a last-bit change moves them).

use std::path::{Path, PathBuf};
use std::process::Command;

const CONTENDERS: [&str; 8] = ["bsc_sat", "fbsc", "pid", "se3", "stsmc", "lqr", "indi", "nmpc"];

fn tuned() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/tuned")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn committed_tuned_contenders_regenerate_bit_for_bit() {
    let out = std::env::temp_dir().join(format!("rotorlab-tuned-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut joined = String::from(
        "# Tuned by examples/tuned/regenerate.sh (CMA-ES, 600 evaluations each on the same training battery).\n",
    );
    for c in CONTENDERS {
        let dir = out.join(c);
        let r = Command::new(env!("CARGO_BIN_EXE_rotorlab"))
            .args(["tune", "-q", "--no-figures", "--out"])
            .arg(&dir)
            .arg(tuned().join(format!("{c}.toml")))
            .output()
            .unwrap();
        assert!(r.status.success(), "{c}: {}", String::from_utf8_lossy(&r.stderr));
        for f in ["tune.md", "history.csv", "best_contender.toml"] {
            let committed = tuned().join("results").join(c).join(f);
            assert!(
                read(&dir.join(f)) == read(&committed),
                "{c}: {f} differs from {}: rerun examples/tuned/regenerate.sh and restate docs/tuning.md",
                committed.display()
            );
        }
        joined.push_str(&read(&dir.join("best_contender.toml")));
        joined.push('\n');
    }
    assert!(
        joined == read(&tuned().join("contenders.toml")),
        "contenders.toml is not the join of results/*/best_contender.toml"
    );
    let _ = std::fs::remove_dir_all(&out);
}
