//! Fuzzy formats: parse (each format), validate, write all three, re-parse, evaluate.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rotorlab_fuzzy::{format, Engine, Format};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    for f in [Format::Fis, Format::Fll, Format::Fcl] {
        let Ok(sys) = format::parse(text, f) else { continue };
        for g in [Format::Fis, Format::Fll, Format::Fcl] {
            if let Ok(out) = format::write(&sys, g) {
                // What a writer accepts, its reader reads back.
                let back = format::parse(&out, g).expect("a written system reads back");
                assert_eq!(format::write(&back, g).expect("and writes again"), out);
            }
        }
        if let Ok(mut e) = Engine::new(sys.clone()) {
            let mut y = vec![0.0; sys.outputs.len()];
            let x: Vec<f64> = sys.inputs.iter().map(|v| 0.5 * (v.min + v.max)).collect();
            let _ = e.evaluate(&x, &mut y);
        }
    }
});
