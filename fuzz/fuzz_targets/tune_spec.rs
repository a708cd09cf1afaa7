//! Tuning specs and checkpoints: a spec (parse, with the built-in contenders), and a checkpoint
//! read as `tune --resume` reads it (parse, the state checked against the spec's settings), each
//! accepted state then stepped: no accepted checkpoint may panic CMA-ES or run without end.
//! Input: the spec's TOML, then a line `---`, then the checkpoint's JSON.
#![no_main]
use libfuzzer_sys::fuzz_target;
use rotorlab_experiment::contenders;
use rotorlab_experiment::tune::cmaes::{CmaesSettings, CmaesState};
use rotorlab_experiment::tune::run::Checkpoint;
use rotorlab_experiment::tune::TuneSpec;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let (spec_text, ck_text) = text.split_once("\n---\n").unwrap_or((text, ""));
    let spec = TuneSpec::from_toml_str(spec_text, std::path::Path::new("/nonexistent"), &contenders::defaults()).ok();
    let settings = match &spec {
        Some(s) => {
            let x0: Vec<f64> = s.parameters.iter().map(|p| p.unit(p.start)).collect();
            CmaesSettings { sigma0: s.sigma0, ..CmaesSettings::new(x0, s.budget, s.seed) }
        }
        None => CmaesSettings::new(vec![0.5, 0.5], 40, 7),
    };
    let Ok(ck) = serde_json::from_str::<Checkpoint>(ck_text) else { return };
    let mut st: CmaesState = ck.state;
    if st.check(&settings).is_err() {
        return;
    }
    // An accepted state: a few generations on a smooth cost, and it ends within its budget.
    let mut generations = 0;
    while !st.done() && generations < 3 {
        let (xs, _) = st.ask();
        assert!(xs.iter().all(|x| x.len() == settings.dim));
        let f: Vec<f64> = xs.iter().map(|x| x.iter().map(|v| (v - 0.3) * (v - 0.3)).sum()).collect();
        st.tell(&xs, &f);
        generations += 1;
        assert!(st.evaluations <= settings.budget + xs.len());
    }
});
