//! `[arm] urdf = "robot.urdf"`: an elastic arm read from a URDF file in a config, expanded into
//! the elastic arm with a spatial chain it describes before the config is decoded, so the
//! config a run writes back holds the model itself (it reproduces without the file).
//!
//! ```toml
//! [arm]
//! urdf = "panda.urdf"      # relative to the config file's folder
//! base = "panda_link0"     # optional: the file's root link
//! tip = "panda_hand"       # optional: where the chain stops or branches
//! stiffness = 1e4          # N·m/rad, one number or one per joint
//! motor_inertia = 0.5      # kg·m² after the gear, one number or one per joint
//! damping = 0.0            # N·m·s/rad; default: the file's <dynamics damping>
//! gravity = [0, 0, -9.81]  # m/s², in the base frame
//! effort_limits = true     # the file's effort limits as trial.actuator.torque_limit
//! velocity_limits = true   # the file's velocity limits as trial.actuator.speed_limit
//! ```

use std::path::Path;

use nalgebra::Vector3;
use serde_json::{json, Map, Value};

use super::joints::MAX_JOINTS;
use super::{ExperimentError, FieldError, Key};
use crate::plant::UrdfChain;

/// The keys of an `[arm]` section that reads a URDF.
const KEYS: [&str; 10] = [
    "urdf",
    "kind",
    "base",
    "tip",
    "stiffness",
    "motor_inertia",
    "damping",
    "gravity",
    "effort_limits",
    "velocity_limits",
];

fn error(field: &str, message: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Field(FieldError::at(vec![Key::from("arm"), Key::from(field)], message.to_string()))
}

/// One value per joint from a number or an array of `n`.
fn per_joint(
    arm: &Map<String, Value>,
    field: &str,
    n: usize,
    default: Option<Vec<f64>>,
) -> Result<Vec<f64>, ExperimentError> {
    match arm.get(field) {
        None => default.ok_or_else(|| error(field, "missing: give one number or one per joint")),
        Some(Value::Number(x)) => Ok(vec![x.as_f64().unwrap_or(f64::NAN); n]),
        Some(Value::Array(items)) if items.len() == n || items.len() == 1 => {
            let v: Option<Vec<f64>> = items.iter().map(Value::as_f64).collect();
            let v = v.ok_or_else(|| error(field, "must be numbers"))?;
            Ok(if v.len() == 1 { vec![v[0]; n] } else { v })
        }
        Some(Value::Array(items)) => {
            Err(error(field, format!("has {} values, but the chain has {n} joints", items.len())))
        }
        Some(other) => Err(error(field, format!("must be a number or an array, got {other}"))),
    }
}

fn spatial(chain: &UrdfChain, gravity: Vector3<f64>) -> Result<Value, ExperimentError> {
    macro_rules! at {
        ($($n:literal),+) => {
            match chain.joints.len() {
                $($n => crate::value::to_json(&chain.config::<$n>(gravity).map_err(|e| error("urdf", e))?),)+
                n => return Err(error("urdf", format!("the chain from `{}` to `{}` has {n} joints; cram drives 1 to {MAX_JOINTS}", chain.base, chain.tip))),
            }
        };
    }
    at!(1, 2, 3, 4, 5, 6, 7).map_err(|e| error("urdf", e))
}

/// Expand the `[arm]` section of `config` (an experiment config as plain data) if it reads a
/// URDF (`urdf = "…"`, a path relative to `folder`): the chain from `base` to `tip` as the
/// spatial chain of an elastic arm with the given stiffness, motor inertia and damping, and,
/// unless `effort_limits = false` or the config sets its own, the file's effort limits as
/// `trial.actuator.torque_limit` (likewise `velocity_limits` and `trial.actuator.speed_limit`).
/// A config without `arm.urdf` is left as it is.
pub fn expand_urdf(config: &mut Value, folder: &Path) -> Result<(), ExperimentError> {
    let Some(Value::Object(arm)) = config.get("arm") else { return Ok(()) };
    let Some(file) = arm.get("urdf") else { return Ok(()) };
    let arm = arm.clone();
    if let Some(unknown) = arm.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return Err(error(unknown, format!("unknown field of a URDF arm; expected one of {}", KEYS.join(", "))));
    }
    if arm.get("kind").is_some_and(|k| k != "elastic") {
        return Err(error("kind", "a URDF arm is elastic"));
    }
    let file = file.as_str().ok_or_else(|| error("urdf", "must be a path"))?;
    let name = |field: &str| -> Result<Option<String>, ExperimentError> {
        match arm.get(field) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(error(field, format!("must be a link name, got {other}"))),
        }
    };
    let (base, tip) = (name("base")?, name("tip")?);
    let path = folder.join(file);
    let chain = UrdfChain::from_file(&path, base.as_deref(), tip.as_deref())
        .map_err(|e| error("urdf", format!("{}: {e}", path.display())))?;
    let n = chain.joints.len();
    let gravity = match arm.get("gravity") {
        None => Vector3::new(0.0, 0.0, -9.81),
        Some(Value::Array(g)) if g.len() == 3 && g.iter().all(Value::is_number) => {
            Vector3::new(g[0].as_f64().unwrap_or(0.0), g[1].as_f64().unwrap_or(0.0), g[2].as_f64().unwrap_or(0.0))
        }
        Some(other) => return Err(error("gravity", format!("must be [x, y, z] in m/s², got {other}"))),
    };
    let stiffness = per_joint(&arm, "stiffness", n, None)?;
    let motor = per_joint(&arm, "motor_inertia", n, None)?;
    let damping = per_joint(&arm, "damping", n, Some(chain.joints.iter().map(|j| j.damping).collect()))?;
    let flag = |field: &str| match arm.get(field) {
        None | Some(Value::Bool(true)) => Ok(true),
        Some(Value::Bool(false)) => Ok(false),
        Some(other) => Err(error(field, format!("must be true or false, got {other}"))),
    };
    let (efforts_on, velocities_on) = (flag("effort_limits")?, flag("velocity_limits")?);
    let expanded = json!({
        "kind": "elastic",
        "stiffness": stiffness,
        "motor_inertias": motor,
        "damping": damping,
        "spatial": spatial(&chain, gravity)?,
    });
    let efforts: Vec<f64> = chain.joints.iter().map(|j| j.effort).collect();
    let velocities: Vec<f64> = chain.joints.iter().map(|j| j.velocity).collect();
    let Value::Object(root) = config else { return Ok(()) };
    root.insert("arm".into(), expanded);
    for (on, field, limits) in [(efforts_on, "torque_limit", efforts), (velocities_on, "speed_limit", velocities)] {
        // A file that leaves one joint unlimited gives no default: a partial limit would surprise.
        if on && limits.iter().all(|v| v.is_finite() && *v > 0.0) {
            let trial = root.entry("trial").or_insert_with(|| json!({}));
            if let Value::Object(trial) = trial {
                let actuator = trial.entry("actuator").or_insert_with(|| json!({}));
                if let Value::Object(actuator) = actuator {
                    actuator.entry(field).or_insert_with(|| json!(limits));
                }
            }
        }
    }
    Ok(())
}

/// The experiments of TOML `text` as plain data with their URDF arms expanded
/// ([`expand_urdf`], paths relative to `folder`), or `None` if no experiment reads a URDF (or
/// the text is not TOML: decoding it then reports the error with its line).
pub fn experiments_with_urdf(text: &str, folder: &Path) -> Result<Option<Vec<Value>>, ExperimentError> {
    let Some(value) = super::toml_errors::json_of(text) else { return Ok(None) };
    let mut items = match value.get("experiment") {
        Some(Value::Array(items)) => items.clone(),
        _ => vec![value],
    };
    if !items.iter().any(|c| c.get("arm").and_then(|a| a.get("urdf")).is_some()) {
        return Ok(None);
    }
    for item in &mut items {
        expand_urdf(item, folder)?;
    }
    Ok(Some(items))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINKS: &str = r#"<robot name="two">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit effort="30" velocity="2" lower="-3" upper="3"/><dynamics damping="0.1"/></joint>
  <link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/><limit effort="20" velocity="2" lower="-3" upper="3"/></joint>
  <link name="l2"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"#;

    /// A folder holding `two.urdf`, one per test (tests run in parallel threads of one
    /// process: a shared file rewritten by one test was read empty by the other).
    fn folder(test: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("cram-urdf-arm-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("two.urdf"), TWO_LINKS).unwrap();
        dir
    }

    #[test]
    fn a_urdf_arm_becomes_the_spatial_elastic_arm_with_the_file_limits() {
        let mut config = json!({"arm": {"urdf": "two.urdf", "stiffness": 100.0, "motor_inertia": [0.5, 0.25]}});
        expand_urdf(&mut config, &folder("a_urdf_arm_becomes_the_spatial_elastic_arm_with_the_file_limits")).unwrap();
        assert_eq!(config["arm"]["kind"], "elastic");
        assert_eq!(config["arm"]["stiffness"], json!([100.0, 100.0]));
        assert_eq!(config["arm"]["motor_inertias"], json!([0.5, 0.25]));
        assert_eq!(config["arm"]["damping"], json!([0.1, 0.0]), "the file's <dynamics damping>");
        assert_eq!(config["arm"]["spatial"]["masses"], json!([1.0, 1.0]));
        assert_eq!(config["trial"]["actuator"]["torque_limit"], json!([30.0, 20.0]));
        assert_eq!(config["trial"]["actuator"]["speed_limit"], json!([2.0, 2.0]));
        let built: super::super::ExperimentConfig<2> = serde_json::from_value(config).unwrap();
        assert!(matches!(built.arm, super::super::ArmConfig::Elastic(ref a) if a.spatial.is_some()));
    }

    #[test]
    fn errors_name_the_field() {
        let e = |arm: Value| {
            expand_urdf(&mut json!({ "arm": arm }), &folder("errors_name_the_field")).unwrap_err().to_string()
        };
        assert!(e(json!({"urdf": "two.urdf", "motor_inertia": 1.0})).contains("`arm.stiffness`: missing"));
        assert!(e(json!({"urdf": "two.urdf", "stiffness": [1.0, 2.0, 3.0], "motor_inertia": 1.0}))
            .contains("`arm.stiffness`: has 3 values, but the chain has 2 joints"));
        assert!(e(json!({"urdf": "nope.urdf", "stiffness": 1.0, "motor_inertia": 1.0})).contains("`arm.urdf`"));
        assert!(e(json!({"urdf": "two.urdf", "stiffness": 1.0, "motor_inertia": 1.0, "lengths": [1.0]}))
            .contains("`arm.lengths`: unknown field"));
        assert!(e(json!({"urdf": "two.urdf", "stiffness": 1.0, "motor_inertia": 1.0, "velocity_limits": 1}))
            .contains("`arm.velocity_limits`: must be true or false"));
        let mut own = json!({"arm": {"urdf": "two.urdf", "stiffness": 1.0, "motor_inertia": 1.0,
            "effort_limits": false, "velocity_limits": false}});
        expand_urdf(&mut own, &folder("errors_name_the_field")).unwrap();
        assert!(own.get("trial").is_none());
        let mut speed_only =
            json!({"arm": {"urdf": "two.urdf", "stiffness": 1.0, "motor_inertia": 1.0, "effort_limits": false}});
        expand_urdf(&mut speed_only, &folder("errors_name_the_field")).unwrap();
        assert_eq!(speed_only["trial"]["actuator"], json!({"speed_limit": [2.0, 2.0]}));
        let mut plain = json!({"arm": {"kind": "elastic"}});
        expand_urdf(&mut plain, &folder("errors_name_the_field")).unwrap();
        assert_eq!(plain, json!({"arm": {"kind": "elastic"}}));
    }
}
