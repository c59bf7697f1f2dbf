//! How many joints an experiment config describes, read from the config itself before it is
//! decoded as the [`ExperimentConfig<N>`](super::ExperimentConfig) of that size: a front end
//! (the Python binding, the command line) reads a file or a dict, asks [`joints_of`], and
//! decodes and builds the monomorphised size (one of `1..=`[`MAX_JOINTS`]).
//!
//! The rule: the length of the arm's per-joint arrays (`lengths`, `stiffness`, …, or
//! `spatial.masses`); failing those, that of the trajectory's joint vectors (`start`, `goal`,
//! `center`, or a row of `theta`, `sine`); failing those, that of the controller's per-joint
//! gains that do not fit any arm; failing all, the paper's two joints. Gains given as one
//! number, as equal numbers (the presets'), or left at their two-joint default fit any arm
//! ([`fit_controller`]). Which fields are per-joint is not listed by
//! hand: a field is per-joint when its default is an array whose length follows `N`.

use serde::Serialize;
use serde_json::Value;

use super::config::ControllerConfig;
use crate::controller::{
    JointPdConfig, ModelBasedConfig, MotorPdConfig, NeuroadaptiveConfig, RigidNeuroadaptiveConfig,
};
use crate::plant::{ElasticArmConfig, RigidArmConfig};
use crate::trajectory::{PeriodicConfig, PointToPointConfig};

/// Most joints an experiment may have (the sizes the front ends instantiate).
pub const MAX_JOINTS: usize = 7;

/// Why the number of joints of a config cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointsError {
    /// The count is outside `1..=MAX_JOINTS`.
    #[error("`{field}` describes {joints} joints: cram drives arms of 1 to {MAX_JOINTS} joints")]
    OutOfRange {
        /// The field the count was read from.
        field: String,
        /// The count.
        joints: usize,
    },
    /// Two per-joint fields disagree.
    #[error("`{field}` has {got} values, but `{from}` gives the arm {joints} joints")]
    Mismatch {
        /// The field at fault.
        field: String,
        /// Its length.
        got: usize,
        /// The field the count was read from.
        from: String,
        /// The count.
        joints: usize,
    },
}

/// The keys of `value` (a serialised config) whose arrays change length with the joints.
fn per_joint_keys<A: Serialize, B: Serialize>(one: &A, two: &B) -> Vec<String> {
    let (Ok(Value::Object(a)), Ok(Value::Object(b))) = (crate::value::to_json(one), crate::value::to_json(two)) else {
        return Vec::new();
    };
    a.iter()
        .filter_map(|(k, va)| match (va, b.get(k)) {
            (Value::Array(x), Some(Value::Array(y))) if x.len() != y.len() => Some(k.clone()),
            _ => None,
        })
        .collect()
}

/// Length of `v` if it is an array of numbers.
fn numbers(v: &Value) -> Option<usize> {
    match v {
        Value::Array(items) if items.iter().all(Value::is_number) => Some(items.len()),
        _ => None,
    }
}

/// Length of the first row of `v` if it is an array of arrays of numbers.
fn first_row(v: &Value) -> Option<usize> {
    match v {
        Value::Array(rows) => rows.first().and_then(numbers),
        _ => None,
    }
}

/// The per-joint keys of every controller kind.
fn controller_keys() -> Vec<String> {
    let mut keys = per_joint_keys(&NeuroadaptiveConfig::<1>::default(), &NeuroadaptiveConfig::<2>::default());
    keys.extend(per_joint_keys(&ModelBasedConfig::<1>::default(), &ModelBasedConfig::<2>::default()));
    keys.extend(per_joint_keys(&MotorPdConfig::<1>::default(), &MotorPdConfig::<2>::default()));
    keys.extend(per_joint_keys(&RigidNeuroadaptiveConfig::<1>::default(), &RigidNeuroadaptiveConfig::<2>::default()));
    keys.extend(per_joint_keys(&JointPdConfig::<1>::default(), &JointPdConfig::<2>::default()));
    keys
}

/// An array of numbers all equal to its first: one gain for every joint.
fn uniform(v: &Value) -> bool {
    match v {
        Value::Array(items) => items.iter().all(|x| x.is_number() && x == &items[0]),
        _ => false,
    }
}

/// The default of a controller kind at `N` joints, as plain data (`None` for an unknown kind).
fn kind_default<const N: usize>(kind: &Value) -> Option<Value> {
    let config: ControllerConfig<N> = crate::value::from_json(&serde_json::json!({ "kind": kind })).ok()?;
    crate::value::to_json(&config).ok()
}

/// A per-joint gain that fits any arm: one number, equal numbers, or the two-joint default of
/// its field (`two`: the kind's default at two joints).
fn fits_any_arm(key: &str, v: &Value, two: Option<&Value>) -> bool {
    v.is_number() || uniform(v) || two.and_then(|t| t.get(key)) == Some(v)
}

/// Fit a controller section (plain data, with its `kind`) to an arm of `N` joints: a per-joint
/// gain left at the two-joint default of its kind becomes the `N`-joint default (extra joints
/// copy joint 2), and one given as one number or as equal numbers (the presets' gains) becomes
/// that number on every joint. Other arrays stay as they are (a wrong length is then an error
/// naming the field).
pub fn fit_controller<const N: usize>(section: &mut Value) {
    let Some(kind) = section.get("kind").cloned() else { return };
    let (two, here) = (kind_default::<2>(&kind), kind_default::<N>(&kind));
    let Value::Object(fields) = section else { return };
    for key in controller_keys() {
        let Some(v) = fields.get_mut(&key) else { continue };
        if two.as_ref().and_then(|t| t.get(&key)) == Some(&*v) {
            if let Some(default) = here.as_ref().and_then(|h| h.get(&key)) {
                *v = default.clone();
            }
            continue;
        }
        let one = match &*v {
            Value::Number(_) => Some(v.clone()),
            Value::Array(items) if !items.is_empty() && uniform(v) => Some(items[0].clone()),
            _ => None,
        };
        if let Some(one) = one {
            *v = Value::Array(vec![one; N]);
        }
    }
}

/// [`fit_controller`] on the `controller` section of an experiment config.
pub fn fit_experiment<const N: usize>(config: &mut Value) {
    if let Some(section) = config.get_mut("controller") {
        fit_controller::<N>(section);
    }
}

/// Every per-joint length in the config, with its dotted field, in the order of the rule.
fn lengths(config: &Value) -> Vec<(String, usize)> {
    let mut found = Vec::new();
    let mut section = |name: &str, keys: &[String], rows: &[&str], fitted: bool| {
        let Some(Value::Object(fields)) = config.get(name) else { return };
        let two = if fitted { fields.get("kind").and_then(kind_default::<2>) } else { None };
        // The catching task's vectors are the tip's, in the plane: not per joint.
        if fields.get("kind").and_then(Value::as_str) == Some("catching") {
            return;
        }
        for (k, v) in fields {
            if keys.iter().any(|key| key == k) {
                if fitted && fits_any_arm(k, v, two.as_ref()) {
                    continue; // fitted to the arm (see `fit_controller`)
                }
                if let Some(n) = numbers(v) {
                    found.push((format!("{name}.{k}"), n));
                }
            } else if rows.contains(&k.as_str()) {
                if let Some(n) = first_row(v) {
                    found.push((format!("{name}.{k}[0]"), n));
                }
            }
        }
        if let Some(n) = fields.get("spatial").and_then(|s| s.get("masses")).and_then(numbers) {
            found.push((format!("{name}.spatial.masses"), n));
        }
    };
    let mut arm = per_joint_keys(&ElasticArmConfig::<1>::default(), &ElasticArmConfig::<2>::default());
    arm.extend(per_joint_keys(&RigidArmConfig::<1>::default(), &RigidArmConfig::<2>::default()));
    section("arm", &arm, &[], false);
    let mut trajectory = per_joint_keys(&PointToPointConfig::<1>::default(), &PointToPointConfig::<2>::default());
    trajectory.extend(per_joint_keys(&PeriodicConfig::<1>::default(), &PeriodicConfig::<2>::default()));
    section("trajectory", &trajectory, &["theta", "theta_dot", "theta_ddot", "sine", "cosine"], false);
    section("controller", &controller_keys(), &[], true);
    found
}

/// The number of joints of `config` (an experiment config as plain data: a decoded TOML or
/// JSON document, or a Python dict), by the rule of this module; every per-joint field must
/// agree with it.
pub fn joints_of(config: &Value) -> Result<usize, JointsError> {
    let found = lengths(config);
    let Some((from, joints)) = found.first().cloned() else { return Ok(2) };
    if !(1..=MAX_JOINTS).contains(&joints) {
        return Err(JointsError::OutOfRange { field: from, joints });
    }
    match found.into_iter().find(|(_, n)| *n != joints) {
        Some((field, got)) => Err(JointsError::Mismatch { field, got, from, joints }),
        None => Ok(joints),
    }
}

/// The number of joints of an experiment in TOML text (see [`joints_of`]); `None` if the text
/// is not TOML (decoding it then reports the error with its line).
pub fn joints_of_toml(text: &str) -> Option<Result<usize, JointsError>> {
    let value = super::toml_errors::json_of(text)?;
    Some(match value.get("experiment") {
        Some(Value::Array(items)) => joints_of_set(items),
        _ => joints_of(&value),
    })
}

/// The one number of joints of every experiment in a set (two joints for an empty set).
fn joints_of_set(items: &[Value]) -> Result<usize, JointsError> {
    let mut first = None;
    for (i, item) in items.iter().enumerate() {
        let n = joints_of(item)?;
        match first {
            None => first = Some(n),
            Some(joints) if joints != n => {
                return Err(JointsError::Mismatch {
                    field: format!("experiment[{i}]"),
                    got: n,
                    from: "experiment[0]".into(),
                    joints,
                })
            }
            Some(_) => {}
        }
    }
    Ok(first.unwrap_or(2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn reads_the_arm_first_then_the_trajectory_then_the_controller() {
        assert_eq!(joints_of(&json!({})), Ok(2));
        let catching = json!({"kind": "catching", "start": [1.2, 0.0]});
        assert_eq!(joints_of(&json!({"arm": {"lengths": [1.0, 1.0, 1.0]}, "trajectory": catching})), Ok(3));
        assert_eq!(joints_of(&json!({"arm": {"kind": "elastic", "stiffness": [1.0, 2.0, 3.0]}})), Ok(3));
        assert_eq!(joints_of(&json!({"trajectory": {"kind": "point_to_point", "start": [0.0], "goal": [1.0]}})), Ok(1));
        assert_eq!(joints_of(&json!({"trajectory": {"kind": "periodic", "sine": [[0.1, 0.2, 0.3]]}})), Ok(3));
        assert_eq!(joints_of(&json!({"trajectory": {"kind": "sampled", "theta": [[0.0, 0.0, 0.0, 0.0]]}})), Ok(4));
        assert_eq!(
            joints_of(&json!({"controller": {"kind": "motor_pd", "kp": [1.0, 2.0, 3.0], "kd": [1.0, 1.0, 1.0]}})),
            Ok(3)
        );
        // Equal gains fit any arm: they do not decide the count.
        assert_eq!(
            joints_of(&json!({"controller": {"kind": "motor_pd", "kp": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]}})),
            Ok(2)
        );
        assert_eq!(
            joints_of(&json!({"arm": {"kind": "elastic", "spatial": {"masses": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]}}})),
            Ok(6)
        );
        // gamma and robust_gain_limit are per stage, not per joint.
        assert_eq!(joints_of(&json!({"controller": {"kind": "neuroadaptive", "gamma": [1e-6, 1e-6, 1e-6]}})), Ok(2));
    }

    #[test]
    fn refuses_counts_out_of_range_and_disagreeing_fields_by_name() {
        let e = joints_of(&json!({"arm": {"kind": "elastic", "lengths": [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]}}))
            .unwrap_err();
        assert!(e.to_string().contains("`arm.lengths` describes 8 joints"), "{e}");
        let e = joints_of(&json!({"arm": {"kind": "rigid", "lengths": []}})).unwrap_err();
        assert!(matches!(e, JointsError::OutOfRange { joints: 0, .. }));
        let e = joints_of(&json!({
            "arm": {"kind": "elastic", "lengths": [1.0, 1.0, 1.0]},
            "controller": {"kind": "neuroadaptive", "lambda": [2.0, 3.0]},
        }))
        .unwrap_err();
        assert_eq!(e.to_string(), "`controller.lambda` has 2 values, but `arm.lengths` gives the arm 3 joints");
    }

    #[test]
    fn equal_gains_and_single_numbers_fit_the_arm() {
        let mut c = json!({"kind": "neuroadaptive", "lambda": [2.0, 2.0], "g1": 3.0, "g2": [1.0, 2.0], "gamma": [1.0, 1.0, 1.0]});
        fit_controller::<3>(&mut c);
        assert_eq!(c["lambda"], json!([2.0, 2.0, 2.0]));
        assert_eq!(c["g1"], json!([3.0, 3.0, 3.0]));
        assert_eq!(c["g2"], json!([1.0, 2.0]), "unequal gains are the user's: left to fail by name");
        assert_eq!(c["gamma"], json!([1.0, 1.0, 1.0]), "per stage, not per joint");
        // The PD defaults differ per joint: left at the two-joint default they take the N-joint one.
        let mut pd = json!({"kind": "motor_pd", "kp": [45.0, 20.0], "kd": [6.0, 3.0]});
        fit_controller::<3>(&mut pd);
        assert_eq!(pd["kp"], json!([45.0, 20.0, 20.0]));
        assert_eq!(pd["kd"], json!([6.0, 3.0]), "changed by the user: not a default");
        let arm3 = json!({"kind": "elastic", "lengths": [1.0, 1.0, 1.0]});
        assert_eq!(joints_of(&json!({"arm": arm3, "controller": {"kind": "motor_pd", "kp": [45.0, 20.0]}})), Ok(3));
    }

    #[test]
    fn reads_toml_and_experiment_sets() {
        assert_eq!(joints_of_toml("[arm]\nkind = \"rigid\"\nlengths = [1.0]\n"), Some(Ok(1)));
        let set = "[[experiment]]\n[experiment.arm]\nlengths = [1.0, 1.0, 1.0]\n[[experiment]]\n";
        assert!(matches!(joints_of_toml(set), Some(Err(JointsError::Mismatch { .. }))));
        assert_eq!(joints_of_toml("not toml ["), None);
    }
}
