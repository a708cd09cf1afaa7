//! The paper's system ships as .fis, .fll and .fcl: the files equal what the writers produce
//! (regenerate with ROTORLAB_BLESS=1 cargo test -p rotorlab-fuzzy --test assets) and all three
//! evaluate like the built-in system.

use rotorlab_fuzzy::{format, paper, Engine, Format};
use std::path::PathBuf;

fn asset(ext: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets").join(format!("abro2022_fbsc.{ext}"))
}

#[test]
fn shipped_assets_are_what_the_writers_produce() {
    let sys = paper::paper_system();
    for (ext, f) in [("fis", Format::Fis), ("fll", Format::Fll), ("fcl", Format::Fcl)] {
        let text = format::write(&sys, f).unwrap();
        let path = asset(ext);
        if std::env::var_os("ROTORLAB_BLESS").is_some() {
            std::fs::write(&path, &text).unwrap();
        }
        let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
        assert_eq!(on_disk, text, "{} is stale: rerun with ROTORLAB_BLESS=1", path.display());
    }
}

#[test]
fn every_asset_evaluates_like_the_built_in_system() {
    let mut reference = Engine::new(paper::paper_system()).unwrap();
    for ext in ["fis", "fll", "fcl"] {
        let sys = format::load(&asset(ext)).unwrap();
        let mut e = Engine::new(sys).unwrap();
        for i in 0..=40 {
            for j in 0..=40 {
                let x = [-0.6 + 0.03 * i as f64, -0.6 + 0.03 * j as f64];
                let (a, b) = (reference.evaluate1(&x).unwrap(), e.evaluate1(&x).unwrap());
                assert!((a - b).abs() < 1e-12, "{ext} at {x:?}: {a} vs {b}");
            }
        }
    }
}
