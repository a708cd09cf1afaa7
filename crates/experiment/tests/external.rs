//! A controller defined outside the library (`rotorlab::control::external`) is a contender like
//! any other: a `[[contender]]` file names it, and it flies the robustness campaign, a sweep and a
//! tuning, its parameters under `controller.params` tuned like any key.

use rotorlab::control::external::{self, ExternalKind};
use rotorlab::control::Controller;
use rotorlab::state::{Command, VehicleState};
use rotorlab::trajectory::Reference;
use rotorlab::vehicle::VehicleParams;
use rotorlab::FieldError;
use rotorlab_experiment::{contenders, montecarlo as mc, robustness, tune};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A position-attitude PD cascade in the paper's convention, built on the nominal vehicle only.
struct CascadePd {
    v: VehicleParams,
    kp: f64,
    kd: f64,
}

impl Controller for CascadePd {
    fn label(&self) -> &str {
        "cascade-pd"
    }
    fn update(&mut self, _t: f64, _dt_s: f64, x: &VehicleState, r: &Reference) -> Command {
        let (p, v) = (x.position_m, x.velocity_mps);
        let a: [f64; 3] =
            std::array::from_fn(|i| r.pos[2][i] + self.kp * (r.pos[0][i] - p[i]) + self.kd * (r.pos[1][i] - v[i]));
        let g = self.v.gravity_mps2;
        let az = (a[2] + g).max(0.2 * g);
        let thrust = self.v.mass_kg * (a[0] * a[0] + a[1] * a[1] + az * az).sqrt();
        // At psi = 0 the thrust points along (-sin theta, cos theta sin phi, cos theta cos phi).
        let theta_d = -a[0].atan2(az);
        let phi_d = (a[1] * theta_d.cos()).atan2(az);
        let [phi, theta, psi] = x.euler_rad;
        let [dphi, dtheta, dpsi] = x.euler_rate_radps;
        let l = self.v.arm_m;
        Command {
            thrust_n: thrust,
            tau_phi_n: (100.0 * (phi_d - phi) - 20.0 * dphi) * self.v.ixx / l,
            tau_theta_n: (100.0 * (theta_d - theta) - 20.0 * dtheta) * self.v.iyy / l,
            tau_psi_nm: (25.0 * (r.yaw[0] - psi) - 10.0 * dpsi) * self.v.izz,
        }
    }
}

struct CascadeKind;

impl ExternalKind for CascadeKind {
    fn validate(&self, params: &toml::Table) -> Result<(), FieldError> {
        for k in params.keys() {
            if k != "kp" && k != "kd" {
                return Err(FieldError::new(k.clone(), "unknown: the cascade takes kp and kd"));
            }
        }
        for k in ["kp", "kd"] {
            if external::param(params, k, 1.0)? <= 0.0 {
                return Err(FieldError::new(k, "must be > 0"));
            }
        }
        Ok(())
    }
    fn build(&self, params: &toml::Table, v: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
        Ok(Box::new(CascadePd { v, kp: external::param(params, "kp", 4.0)?, kd: external::param(params, "kd", 4.0)? }))
    }
}

const CONTENDERS: &str = r#"
[[contender]]
label = "cascade"
kind = "external"
controller = "rust_cascade"
params = { kp = 4.0, kd = 4.0 }
"#;

fn registered() -> Vec<contenders::Contender> {
    external::register("rust_cascade", Arc::new(CascadeKind)).unwrap();
    let mut list = contenders::paper_three();
    list.extend(contenders::parse(CONTENDERS).unwrap());
    list
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rotorlab-external-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn an_external_controller_flies_the_robustness_campaign_as_a_named_contender() {
    let list = registered();
    let (cases, res) = robustness::run_all(31.0, &list, |_| {}).unwrap();
    let mine: Vec<_> = res.iter().filter(|r| r.controller == "cascade").collect();
    assert_eq!(mine.len(), cases.len(), "one flight per case");
    let calm = mine.iter().find(|r| cases[r.case].factor == "none").unwrap();
    assert!(!calm.outcome.diverged(), "{:?}", calm.outcome);
    // Measured: 0.0064 m after t_s (the Python twin in python/tests flies the same).
    assert!(calm.metrics.tracking.x.after_settle.rmse < 0.02, "{:?}", calm.metrics.tracking.x);
    let (md, csv) = rotorlab_experiment::report::robustness_md_csv(&cases, &res, &list, 31.0);
    assert!(md.contains("cascade") && csv.contains("cascade"));
}

#[test]
fn an_external_contender_is_checked_where_it_is_read() {
    registered();
    let bad = CONTENDERS.replace("kd = 4.0", "kd = -1.0");
    let e = contenders::parse(&bad).unwrap_err();
    assert_eq!(e.key, "contender[0].params.kd", "{e}");
    let unknown = CONTENDERS.replace("rust_cascade", "nobody_registered_this");
    let e = contenders::parse(&unknown).unwrap_err();
    assert!(e.message.contains("not registered"), "{e}");
}

#[test]
fn an_external_controller_flies_a_sweep_and_is_tuned_on_its_params() {
    let list = registered();
    let dir = tmp("sweep");
    let spec = r#"
flights = 8
seed = 3
controllers = ["cascade", "bsc"]
[set]
"plant.model" = "rigid_body"
duration_s = 12.0
"metrics.settle_time_s" = 5.0
[[vary]]
field = "vehicle.mass_kg"
dist = "uniform"
min = 0.7
max = 0.9
"#;
    let s = mc::SweepSpec::with_contenders(spec, Path::new("."), list.clone()).unwrap();
    mc::run_sweep(&s, &dir, &mc::SweepOptions::default(), &|_, _| {}).unwrap();
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let summary = mc::summarize(&csv).unwrap();
    let mine = summary.iter().find(|c| c.controller == "cascade").expect("a summary row");
    assert_eq!((mine.flew, mine.diverged), (8, 0));

    let spec = r#"
contender = "cascade"
budget = 24
seed = 5
[cost]
iae_xyz = 1.0
[[parameter]]
name = "kp"
path = "controller.params.kp"
min = 0.5
max = 12.0
log = true
[train]
scenarios = ["tune/step_train.toml"]
[test]
scenarios = ["tune/step_test.toml"]
"#;
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let s = tune::TuneSpec::from_toml_str(spec, &examples, &list).unwrap();
    let fp = tune::run::fingerprint(spec, &s);
    let r = tune::tune(&s, &fp, &tmp("tune"), false, &|_| {}).unwrap();
    assert_eq!(r.history.len(), 24);
    assert_eq!(r.start_values, vec![4.0], "the start is the contender's own kp");
    assert!(r.train_cost_best < r.train_cost_start, "{} vs {}", r.train_cost_best, r.train_cost_start);
    let best = r.best_scenario.to_toml_string();
    assert!(best.contains("kind = \"external\"") && best.contains("rust_cascade"), "{best}");
}
