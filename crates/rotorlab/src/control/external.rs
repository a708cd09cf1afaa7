//! Controllers from outside the library. A crate that depends on rotorlab, or Python
//! (`rotorlab.register_controller`), registers a kind under a name; a scenario or a
//! `[[contender]]` table names it:
//!
//! ```toml
//! [controller]
//! kind = "external"
//! controller = "lqr_hover"   # the registered name
//! name = "lqr-a"             # name in tables (default: the registered name)
//! [controller.params]        # handed to the kind as it is; `controller.params.q_z` in sweeps and tuning
//! q_z = 4.0
//! ```
//!
//! From then on it is a controller like any other: it flies `fly_scenario`, `fly_many` and every
//! campaign of the experiment crate (paper sections, robustness, batteries, sweeps, tuning), one
//! by one where the built-in laws share lanes. The registry is process-wide: a name must be
//! registered before a scenario naming it is validated, and a kind must give the same controller
//! for the same parameters (determinism across threads and reruns rests on it, as on every
//! built-in). Controllers see what the built-ins see: the measured state, the reference and the
//! nominal `VehicleParams`.
//!
//! ```
//! use rotorlab::control::external::{self, ExternalKind};
//! use rotorlab::control::Controller;
//! use rotorlab::state::{Command, VehicleState};
//! use rotorlab::trajectory::Reference;
//! use rotorlab::vehicle::VehicleParams;
//! use rotorlab::FieldError;
//!
//! /// Hover thrust with a PD on altitude; level attitude.
//! struct AltitudePd { weight_n: f64, mass_kg: f64, kp: f64 }
//! impl Controller for AltitudePd {
//!     fn label(&self) -> &str { "altitude-pd" }
//!     fn update(&mut self, _t: f64, _dt: f64, x: &VehicleState, r: &Reference) -> Command {
//!         let e = r.pos[0][2] - x.position_m[2];
//!         let thrust = self.weight_n + self.mass_kg * (self.kp * e - 2.0 * self.kp.sqrt() * x.velocity_mps[2]);
//!         Command::from_array([thrust, 0.0, 0.0, 0.0])
//!     }
//! }
//! struct Kind;
//! impl ExternalKind for Kind {
//!     fn build(&self, params: &toml::Table, v: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
//!         let kp = external::param(params, "kp", 4.0)?;
//!         Ok(Box::new(AltitudePd { weight_n: v.weight_n(), mass_kg: v.mass_kg, kp }))
//!     }
//! }
//! external::register("altitude_pd", std::sync::Arc::new(Kind)).unwrap();
//! let mut sc = rotorlab::Scenario::paper_default();
//! sc.duration_s = 2.0;
//! sc.metrics.settle_time_s = 1.0;
//! sc.controller = rotorlab::control::ControllerConfig::External(external::ExternalConfig {
//!     controller: "altitude_pd".into(),
//!     name: None,
//!     nominal: None,
//!     params: toml::from_str("kp = 9.0").unwrap(),
//! });
//! let r = rotorlab::fly_scenario(&sc).unwrap();
//! assert!(!r.flight.outcome.diverged());
//! assert_eq!(r.flight.log.controller, "altitude_pd");
//! ```

use super::Controller;
use crate::error::{FieldError, Within};
use crate::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::{Arc, RwLock};

/// A controller kind defined outside the library: its validation and construction from the
/// scenario's `[controller.params]`.
pub trait ExternalKind: Send + Sync {
    /// Checks `params` (keys relative to `[controller.params]`); the default accepts any.
    fn validate(&self, params: &toml::Table) -> Result<(), FieldError> {
        let _ = params;
        Ok(())
    }
    /// A controller on `nominal`, its model of the vehicle (keys relative to `[controller.params]`).
    fn build(&self, params: &toml::Table, nominal: VehicleParams) -> Result<Box<dyn Controller>, FieldError>;
    /// What the design assumes of the heading, where it assumes something.
    fn heading_assumption(&self) -> Option<&'static str> {
        None
    }
}

/// The longest registered name.
pub const MAX_NAME_CHARS: usize = 64;

type Registry = BTreeMap<String, Arc<dyn ExternalKind>>;

fn registry() -> &'static RwLock<Registry> {
    static REGISTRY: RwLock<Registry> = RwLock::new(BTreeMap::new());
    &REGISTRY
}

/// Registers `kind` as `name` (1 to 64 of ASCII letters, digits and `-_.`), replacing a kind
/// registered under that name before (an interpreter session redefines its classes).
pub fn register(name: &str, kind: Arc<dyn ExternalKind>) -> Result<(), FieldError> {
    let ok = (1..=MAX_NAME_CHARS).contains(&name.len())
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b))
        && !name.starts_with('.');
    if !ok {
        return Err(FieldError::new(
            "controller",
            format!("`{name}`: a registered name is 1 to {MAX_NAME_CHARS} of ASCII letters, digits and -_. (not starting with .)"),
        ));
    }
    // A poisoned lock holds a whole map (insertions do not panic halfway): keep using it.
    registry().write().unwrap_or_else(|p| p.into_inner()).insert(name.to_string(), kind);
    Ok(())
}

/// Removes the kind registered as `name`; true where there was one.
pub fn unregister(name: &str) -> bool {
    registry().write().unwrap_or_else(|p| p.into_inner()).remove(name).is_some()
}

/// The registered names, in order.
pub fn registered() -> Vec<String> {
    registry().read().unwrap_or_else(|p| p.into_inner()).keys().cloned().collect()
}

/// The kind registered as `name`.
fn lookup(name: &str) -> Result<Arc<dyn ExternalKind>, FieldError> {
    let r = registry().read().unwrap_or_else(|p| p.into_inner());
    r.get(name).cloned().ok_or_else(|| {
        let known: Vec<&str> = r.keys().map(String::as_str).collect();
        let known = if known.is_empty() { "none is".to_string() } else { format!("{} are", known.join(", ")) };
        FieldError::new(
            "controller",
            format!(
                "`{name}` is not registered ({known}): register it before the scenario is read \
                 (rotorlab::control::external::register in Rust, rotorlab.register_controller in Python)"
            ),
        )
    })
}

/// A number of `params` (an integer is taken as a float), `default` where absent.
pub fn param(params: &toml::Table, key: &str, default: f64) -> Result<f64, FieldError> {
    match params.get(key) {
        None => Ok(default),
        Some(toml::Value::Float(x)) if x.is_finite() => Ok(*x),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(v) => Err(FieldError::new(key, format!("{v}: must be a finite number"))),
    }
}

/// The scenario's `[controller]` of `kind = "external"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalConfig {
    /// The registered name of the kind.
    pub controller: String,
    /// Name in tables (default: the registered name).
    #[serde(default)]
    pub name: Option<String>,
    /// The controller's own vehicle model (default: the plant's).
    #[serde(default)]
    pub nominal: Option<VehicleParams>,
    /// Handed to the kind as written.
    #[serde(default)]
    pub params: toml::Table,
}

impl super::ControllerSpec for ExternalConfig {
    fn label(&self) -> String {
        self.name.clone().unwrap_or_else(|| self.controller.clone())
    }

    fn set_name(&mut self, name: Option<String>) {
        self.name = name;
    }

    fn nominal(&self) -> Option<VehicleParams> {
        self.nominal
    }

    fn validate(&self) -> Result<(), FieldError> {
        if let Some(v) = &self.nominal {
            v.validate().within("nominal")?;
        }
        lookup(&self.controller)?.validate(&self.params).within("params")
    }

    fn build(&self, nominal: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
        let inner = lookup(&self.controller)?.build(&self.params, nominal).within("params")?;
        Ok(Box::new(Labelled { inner, label: self.label() }))
    }

    fn heading_assumption(&self) -> Option<&'static str> {
        lookup(&self.controller).ok().and_then(|k| k.heading_assumption())
    }
}

/// An external controller under its scenario's label (a contender's, or the registered name),
/// whatever it calls itself: tables, folders and logs name what the scenario named.
struct Labelled {
    inner: Box<dyn Controller>,
    label: String,
}

impl Controller for Labelled {
    fn label(&self) -> &str {
        &self.label
    }
    fn update(
        &mut self,
        t: f64,
        dt_s: f64,
        measured: &crate::state::VehicleState,
        reference: &crate::trajectory::Reference,
    ) -> crate::state::Command {
        self.inner.update(t, dt_s, measured, reference)
    }
    fn diagnostic_names(&self) -> &'static [&'static str] {
        let n = self.inner.diagnostic_names();
        &n[..n.len().min(super::MAX_DIAGNOSTICS)]
    }
    fn diagnostics(&self, out: &mut [f64]) {
        self.inner.diagnostics(out)
    }
    fn reads_telemetry(&self) -> bool {
        self.inner.reads_telemetry()
    }
    fn telemetry(&mut self, telemetry: &super::Telemetry) {
        self.inner.telemetry(telemetry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerSpec;
    use crate::state::{Command, VehicleState};
    use crate::trajectory::Reference;

    struct Hold(f64);
    impl Controller for Hold {
        fn label(&self) -> &str {
            "hold"
        }
        fn update(&mut self, _: f64, _: f64, _: &VehicleState, _: &Reference) -> Command {
            Command::from_array([self.0, 0.0, 0.0, 0.0])
        }
    }
    struct HoldKind;
    impl ExternalKind for HoldKind {
        fn validate(&self, params: &toml::Table) -> Result<(), FieldError> {
            match param(params, "thrust_n", 1.0)? {
                t if t > 0.0 => Ok(()),
                t => Err(FieldError::new("thrust_n", format!("{t}: must be > 0"))),
            }
        }
        fn build(&self, params: &toml::Table, _: VehicleParams) -> Result<Box<dyn Controller>, FieldError> {
            Ok(Box::new(Hold(param(params, "thrust_n", 1.0)?)))
        }
    }

    #[test]
    fn a_registered_kind_is_validated_and_built_with_keys_under_params() {
        register("test_hold", Arc::new(HoldKind)).unwrap();
        let mut c =
            ExternalConfig { controller: "test_hold".into(), name: None, nominal: None, params: Default::default() };
        assert_eq!(c.label(), "test_hold");
        c.validate().unwrap();
        c.params.insert("thrust_n".into(), toml::Value::Float(-1.0));
        assert_eq!(c.validate().unwrap_err().key, "params.thrust_n");
        c.params.insert("thrust_n".into(), toml::Value::String("x".into()));
        assert_eq!(c.validate().unwrap_err().key, "params.thrust_n");
        c.params.insert("thrust_n".into(), toml::Value::Integer(3));
        let mut built = c.build(VehicleParams::default()).unwrap();
        let s = VehicleState::default();
        let r = Reference::default();
        assert_eq!(built.update(0.0, 1e-3, &s, &r).thrust_n, 3.0);
        assert!(registered().contains(&"test_hold".to_string()));
        assert!(unregister("test_hold"));
        let e = c.validate().unwrap_err();
        assert_eq!(e.key, "controller");
        assert!(e.message.contains("not registered"), "{e}");
    }

    #[test]
    fn names_are_checked() {
        for bad in ["", ".x", "a b", "a/b", &"x".repeat(65)] {
            assert!(register(bad, Arc::new(HoldKind)).is_err(), "{bad:?}");
        }
    }
}
