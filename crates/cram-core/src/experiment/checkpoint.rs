//! Checkpoints: the config, everything learning changed and the history, in one container;
//! restored by rebuilding from the config and checking every stored value against it.

use serde::{Deserialize, Serialize};

use super::config::ExperimentConfig;
use super::dispatch::{AnyController, AnyLearner, ElasticLaw, RigidLaw};
use super::ExperimentError;
use crate::container::{self, ContainerError};
use crate::trial::TrialMetrics;

/// What a checkpoint holds besides the config: everything the learner changed.
#[derive(Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)] // transient (checkpoint encoding)
enum LearnedState<const N: usize> {
    Elastic(ElasticLaw<N>),
    Rigid(RigidLaw<N>),
}

#[derive(Serialize, Deserialize)]
struct Checkpoint<const N: usize> {
    config: ExperimentConfig<N>,
    state: LearnedState<N>,
    history: Vec<TrialMetrics>,
}

impl<const N: usize> Checkpoint<N> {
    fn encode(&self) -> Vec<u8> {
        // JSON (exact floats, non-finite ones too: `serial`): the config's tagged enums need a
        // self-describing format.
        let mut value = crate::serial::to_json(self).expect("checkpoint serialises");
        reset_derived(&mut value, false);
        let payload = serde_json::to_vec(&value).expect("checkpoint serialises");
        container::frame(CHECKPOINT_MAGIC, CHECKPOINT_VERSION, &payload)
    }

    fn disagree() -> ExperimentError {
        ContainerError::Decode { kind: "learner checkpoint", reason: "arm and controller disagree".into() }.into()
    }
}

/// A checkpoint as read: the state still as data, to be checked against the config.
struct StoredCheckpoint<const N: usize> {
    config: ExperimentConfig<N>,
    state: serde_json::Value,
    history: Vec<TrialMetrics>,
}

/// Write the derived parts of a serialized state (the evaluation sites, [`Role::Derived`]) as a
/// fresh build has them, so that a checkpoint holds only what the config and learning decide
/// (and a loaded learner saves the same bytes).
fn reset_derived(value: &mut serde_json::Value, derived: bool) {
    use serde_json::Value;
    match value {
        Value::Object(map) => {
            for (key, v) in map.iter_mut() {
                let inner = derived || role_of(key, Role::Config, false) == Role::Derived;
                let reset = SITE_RESETS.iter().find(|(f, _)| inner && f.key == key.as_str()).map(|(_, r)| *r);
                match (reset, &mut *v) {
                    (Some(Reset::NoCell), Value::Array(a)) => a.fill(Value::from(crate::network::NO_CELL)),
                    (Some(Reset::Zero), Value::Array(a)) => a.fill(Value::from(0.0)),
                    (Some(Reset::Invalid), v) => *v = Value::Bool(false),
                    _ => reset_derived(v, inner),
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(|v| reset_derived(v, derived)),
        _ => {}
    }
}

/// What a stored value is to the rebuilt learner.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    /// Follows from the config: the stored value must equal the rebuilt one.
    Config,
    /// Changed by learning: taken from the file, with the rebuilt value's shape (and checked
    /// again when decoded: a network validates its cells).
    Learned,
    /// Derived and reset at every trial: taken from the rebuilt learner.
    Derived,
}

/// The types of a controller's serialized state that hold fields a checkpoint treats by
/// name ([`StateField`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Holder {
    /// [`Neuroadaptive`](crate::controller::Neuroadaptive).
    Neuroadaptive,
    /// What the neuroadaptive controller remembers of its last period.
    NeuroadaptivePrevious,
    /// [`NeuroadaptiveConfig`](crate::controller::NeuroadaptiveConfig).
    NeuroadaptiveConfig,
    /// [`Modifications`](crate::controller::Modifications).
    Modifications,
    /// [`RigidNeuroadaptive`](crate::controller::RigidNeuroadaptive).
    RigidNeuroadaptive,
    /// [`ModelBased`](crate::controller::ModelBased).
    ModelBased,
    /// A network, [`Cram`](crate::network::Cram).
    Network,
    /// An evaluation site, [`Site`](crate::network::Site).
    Site,
}

/// A field of a [`Holder`] by the name serde gives it. A test checks every one against the
/// holder's own `Deserialize`, so renaming a field fails that test instead of silently
/// turning a learned or derived field into config (or a new field into a missing one).
#[derive(Debug, Clone, Copy)]
struct StateField {
    #[cfg_attr(not(test), allow(dead_code))]
    holder: Holder,
    key: &'static str,
}

const fn field(holder: Holder, key: &'static str) -> StateField {
    StateField { holder, key }
}

/// The evaluation sites: [`Role::Derived`].
const DERIVED: [StateField; 3] = [
    field(Holder::Neuroadaptive, "sites"),
    field(Holder::RigidNeuroadaptive, "site"),
    field(Holder::RigidNeuroadaptive, "site_actual"),
];

/// The controllers' memory of their last period: [`Role::Learned`].
const LEARNED: [StateField; 3] = [
    field(Holder::Neuroadaptive, "previous"),
    field(Holder::RigidNeuroadaptive, "previous"),
    field(Holder::ModelBased, "previous_torque"),
];

/// A network's cells, weights and centres: [`Role::Learned`] (an object holding all four is
/// a network).
const NETWORK_LEARNED: [StateField; 4] = [
    field(Holder::Network, "layers"),
    field(Holder::Network, "coords"),
    field(Holder::Network, "weights"),
    field(Holder::Network, "centres"),
];

/// How a field of a derived site is written as a fresh build has it.
#[derive(Debug, Clone, Copy)]
enum Reset {
    /// Every entry [`NO_CELL`](crate::network::NO_CELL).
    NoCell,
    /// Every entry 0.
    Zero,
    /// `false`.
    Invalid,
}

/// The fields of a site [`reset_derived`] rewrites.
const SITE_RESETS: [(StateField, Reset); 5] = [
    (field(Holder::Site, "previous"), Reset::NoCell),
    (field(Holder::Site, "cells"), Reset::NoCell),
    (field(Holder::Site, "basis"), Reset::Zero),
    (field(Holder::Site, "floors"), Reset::Zero),
    (field(Holder::Site, "valid"), Reset::Invalid),
];

/// Fields of a controller's state added after checkpoints of this version were first written
/// (the anti-windup flags of `Modifications`, the applied torque and torque limit the
/// controller remembers from its last period, the neuroadaptive config's `fit`, which a
/// built controller always holds as `as_written`, and its scheme label): a checkpoint without
/// them restores them as its config builds them (flags off, nothing remembered, no label), so
/// older files still load.
const ADDED_FIELDS: [StateField; 6] = [
    field(Holder::Modifications, "applied_torque_error"),
    field(Holder::Modifications, "limited_robust_torque"),
    field(Holder::NeuroadaptivePrevious, "applied"),
    field(Holder::NeuroadaptivePrevious, "torque_limit"),
    field(Holder::NeuroadaptiveConfig, "fit"),
    field(Holder::NeuroadaptiveConfig, "scheme"),
];

fn named(fields: &[StateField], key: &str) -> bool {
    fields.iter().any(|f| f.key == key)
}

/// The role of field `key` of a controller's serialized state, given the role of its parent.
fn role_of(key: &str, parent: Role, in_network: bool) -> Role {
    match parent {
        Role::Learned | Role::Derived => parent,
        _ if named(&DERIVED, key) => Role::Derived,
        _ if named(&LEARNED, key) => Role::Learned,
        _ if in_network && named(&NETWORK_LEARNED, key) => Role::Learned,
        _ => Role::Config,
    }
}

/// The state to restore: `stored` checked against `fresh` (the state the config builds) field
/// by field, by [`Role`]. Errors name the first field that disagrees, by its path.
fn rebuild(
    fresh: &serde_json::Value,
    stored: &serde_json::Value,
    path: &mut String,
    role: Role,
) -> Result<serde_json::Value, String> {
    use serde_json::Value;
    let disagree = |path: &str, what: String| {
        Err(format!("`{path}` disagrees with the checkpoint's config: {what} (the config builds another controller)"))
    };
    match role {
        Role::Derived => return Ok(fresh.clone()),
        Role::Learned if crate::serial::json_float(fresh).is_some() => {
            // A float (finite or tagged non-finite) is learned as any float.
            return if crate::serial::json_float(stored).is_some() {
                Ok(stored.clone())
            } else {
                disagree(path, format!("stored {stored}, expected a value like {fresh}"))
            };
        }
        Role::Learned if !matches!((fresh, stored), (Value::Object(_), _) | (Value::Array(_), _)) => {
            return if std::mem::discriminant(fresh) == std::mem::discriminant(stored) {
                Ok(stored.clone())
            } else {
                disagree(path, format!("stored {stored}, expected a value like {fresh}"))
            };
        }
        _ => {}
    }
    match (fresh, stored) {
        (f, s) if crate::serial::is_tagged_float(f) || crate::serial::is_tagged_float(s) => {
            // A float that follows from the config, one side non-finite: equal bits or differ.
            match (crate::serial::json_float(f), crate::serial::json_float(s)) {
                (Some(a), Some(b)) if a.to_bits() == b.to_bits() => Ok(s.clone()),
                _ => disagree(path, format!("stored {s}, the config gives {f}")),
            }
        }
        (Value::Object(f), Value::Object(s)) => {
            if let Some(extra) = s.keys().find(|k| !f.contains_key(*k)) {
                return disagree(path, format!("unexpected field `{extra}`"));
            }
            let in_network = NETWORK_LEARNED.iter().all(|n| f.contains_key(n.key));
            let mut out = serde_json::Map::new();
            for (key, fv) in f {
                let len = path.len();
                path.push('.');
                path.push_str(key);
                let role = role_of(key, role, in_network);
                let Some(sv) = s.get(key) else {
                    if named(&ADDED_FIELDS, key) {
                        // Written before the field existed: it takes the value the config builds.
                        out.insert(key.clone(), fv.clone());
                        path.truncate(len);
                        continue;
                    }
                    return disagree(path, "missing".into());
                };
                // A network's cell arrays grow with learning: their length is the network's to check.
                let value =
                    if role == Role::Learned && in_network { Ok(sv.clone()) } else { rebuild(fv, sv, path, role) }?;
                out.insert(key.clone(), value);
                path.truncate(len);
            }
            Ok(Value::Object(out))
        }
        (Value::Array(f), Value::Array(s)) => {
            if f.len() != s.len() {
                return disagree(path, format!("{} entries stored, {} expected", s.len(), f.len()));
            }
            let mut out = Vec::with_capacity(f.len());
            for (i, (fv, sv)) in f.iter().zip(s).enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                out.push(rebuild(fv, sv, path, role)?);
                path.truncate(len);
            }
            Ok(Value::Array(out))
        }
        (f, s) if role == Role::Config => {
            if f == s {
                Ok(s.clone())
            } else {
                disagree(path, format!("stored {s}, the config gives {f}"))
            }
        }
        (f, s) => disagree(path, format!("stored {s}, expected a value like {f}")),
    }
}

/// The payload of a checkpoint as JSON.
fn payload(bytes: &[u8]) -> Result<serde_json::Value, ExperimentError> {
    let (_, payload) = container::unframe("learner checkpoint", CHECKPOINT_MAGIC, CHECKPOINT_VERSION, bytes)?;
    serde_json::from_slice(payload).map_err(|e| decode_error(e.to_string()))
}

/// The number of joints of the experiment a checkpoint holds (see [`joints_of`](super::joints_of)),
/// to restore it at its size.
pub fn checkpoint_joints(bytes: &[u8]) -> Result<usize, ExperimentError> {
    let value = payload(bytes)?;
    let config = value.get("config").ok_or_else(|| decode_error("missing field `config`".into()))?;
    Ok(super::joints_of(config)?)
}

impl<const N: usize> StoredCheckpoint<N> {
    fn decode(bytes: &[u8]) -> Result<Self, ExperimentError> {
        let value = payload(bytes)?;
        let serde_json::Value::Object(mut parts) = value else {
            return Err(decode_error("the payload is not a JSON object".into()));
        };
        let mut take = |key: &str| parts.remove(key).ok_or_else(|| decode_error(format!("missing field `{key}`")));
        let (config, state, history) = (take("config")?, take("state")?, take("history")?);
        if let Some(extra) = parts.keys().next() {
            return Err(decode_error(format!("unknown field `{extra}`")));
        }
        Ok(Self {
            config: crate::serial::from_json(config).map_err(|e| decode_error(format!("config: {e}")))?,
            state,
            history: crate::serial::from_json(history).map_err(|e| decode_error(format!("history: {e}")))?,
        })
    }

    /// The stored state, checked field by field against `fresh` (what the checkpoint's config
    /// builds) and rebuilt: the one way a checkpoint's state is restored.
    fn state(&self, fresh: LearnedState<N>) -> Result<LearnedState<N>, ExperimentError> {
        let fresh = crate::serial::to_json(&fresh).map_err(decode_error)?;
        let merged = rebuild(&fresh, &self.state, &mut String::from("state"), Role::Config).map_err(decode_error)?;
        crate::serial::from_json(merged).map_err(|e| decode_error(format!("state: {e}")))
    }
}

fn decode_error(reason: String) -> ExperimentError {
    ExperimentError::Checkpoint(ContainerError::Decode { kind: "learner checkpoint", reason })
}

const CHECKPOINT_MAGIC: &[u8; 8] = b"CRAMLRN\0";
/// Version 2 closes the file with CRC-32C, version 1 (still read) with FNV-1a 64; the
/// payload is the same.
const CHECKPOINT_VERSION: u32 = 2;

/// The checkpoint of `controller`, built from `config`, after the trials of `history`: the one
/// writer of the format (a learner's and a controller's checkpoints differ only in history).
fn encode<const N: usize>(
    config: &ExperimentConfig<N>,
    controller: &AnyController<N>,
    history: &[TrialMetrics],
) -> Vec<u8> {
    let state = match controller {
        AnyController::Elastic(c) => LearnedState::Elastic(c.law.clone()),
        AnyController::Rigid(c) => LearnedState::Rigid(c.law.clone()),
    };
    Checkpoint { config: config.clone(), state, history: history.to_vec() }.encode()
}

/// The config, the controller it builds with the stored learned state in place, and the
/// history of a checkpoint: the one reader of the format.
///
/// The config is the one source of truth: the controller is built from it (within the
/// budget), and the stored state only supplies what learning changed — the networks' cells,
/// weights and centres and the controller's memory of the last period — after every other
/// stored value (gains, network layouts, the model) has been checked equal to what the config
/// builds. The evaluation sites are derived, so taken from the new build.
#[allow(clippy::type_complexity)]
fn decode<const N: usize>(
    bytes: &[u8],
) -> Result<(ExperimentConfig<N>, AnyController<N>, Vec<TrialMetrics>), ExperimentError> {
    let cp = StoredCheckpoint::<N>::decode(bytes)?;
    let mut built = cp.config.build_controller()?;
    let state = cp.state(match &built {
        AnyController::Elastic(t) => LearnedState::Elastic(t.law.clone()),
        AnyController::Rigid(t) => LearnedState::Rigid(t.law.clone()),
    })?;
    match (&mut built, state) {
        (AnyController::Elastic(t), LearnedState::Elastic(c)) => t.law = c,
        (AnyController::Rigid(t), LearnedState::Rigid(c)) => t.law = c,
        _ => return Err(Checkpoint::<N>::disagree()),
    }
    built.reset();
    Ok((cp.config, built, cp.history))
}

impl<const N: usize> AnyLearner<N> {
    /// Serialise config, learned state and history into a checkpoint.
    pub fn checkpoint_bytes(&self, config: &ExperimentConfig<N>) -> Vec<u8> {
        encode(config, &self.controller, &self.history)
    }

    /// Restore a learner of `N` joints (and its config) from
    /// [`checkpoint_bytes`](Self::checkpoint_bytes) or a controller's checkpoint (no history);
    /// [`checkpoint_joints`] tells `N`.
    pub fn restore(bytes: &[u8]) -> Result<(ExperimentConfig<N>, Self), ExperimentError> {
        let (config, controller, history) = decode(bytes)?;
        Ok((config, Self::around(controller, history)))
    }

    /// Save a checkpoint atomically.
    pub fn save(&self, config: &ExperimentConfig<N>, path: &std::path::Path) -> Result<(), ExperimentError> {
        Ok(container::write_atomic(path, &self.checkpoint_bytes(config))?)
    }
}

impl AnyLearner {
    /// Restore a two-joint learner (and its config) from
    /// [`checkpoint_bytes`](Self::checkpoint_bytes) or a controller's checkpoint (no history);
    /// see [`AnyController::from_checkpoint_bytes`] and, for any size, [`restore`](Self::restore).
    pub fn from_checkpoint_bytes(bytes: &[u8]) -> Result<(ExperimentConfig, Self), ExperimentError> {
        Self::restore(bytes)
    }

    /// Load a checkpoint.
    pub fn load(path: &std::path::Path) -> Result<(ExperimentConfig, Self), ExperimentError> {
        Self::from_checkpoint_bytes(&container::read(path)?)
    }
}

impl<const N: usize> AnyController<N> {
    /// Serialise `config` (which built it) and the learned state into the learner's
    /// checkpoint format, with no history.
    pub fn checkpoint_bytes(&self, config: &ExperimentConfig<N>) -> Vec<u8> {
        encode(config, self, &[])
    }

    /// Restore a controller of `N` joints (and its config) from a controller's or a learner's
    /// checkpoint, as [`from_checkpoint_bytes`](AnyController::from_checkpoint_bytes) does;
    /// [`checkpoint_joints`] tells `N`.
    pub fn restore(bytes: &[u8]) -> Result<(ExperimentConfig<N>, Self), ExperimentError> {
        decode(bytes).map(|(config, controller, _)| (config, controller))
    }
}

impl AnyController {
    /// Restore a controller (and its config) from a controller's or a learner's checkpoint.
    ///
    /// The config is the one source of truth: the controller is built from it (within the
    /// budget), and the stored state only supplies what learning changed — the networks'
    /// cells, weights and centres and the controller's memory of the last period — after
    /// every other stored value (gains, network layouts, the model) has been checked equal to
    /// what the config builds. The evaluation sites are derived, so taken from the new build.
    /// The controller begins a trial.
    pub fn from_checkpoint_bytes(bytes: &[u8]) -> Result<(ExperimentConfig, Self), ExperimentError> {
        Self::restore(bytes)
    }

    /// Load a checkpoint.
    pub fn load(path: &std::path::Path) -> Result<(ExperimentConfig, Self), ExperimentError> {
        Self::from_checkpoint_bytes(&container::read(path)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{
        ModelBased, Modifications, Neuroadaptive, NeuroadaptiveConfig, NeuroadaptivePrevious, RigidNeuroadaptive,
    };
    use crate::network::{Cram, Site};

    /// The names serde reads for the fields of struct `T`: its `Deserialize` hands them to
    /// `deserialize_struct`, which this deserializer records before it gives up.
    fn serde_fields<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
        use serde::de::{value::Error, Error as _, Visitor};
        struct Fields<'a>(&'a mut &'static [&'static str]);
        impl<'de> serde::Deserializer<'de> for Fields<'_> {
            type Error = Error;
            fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Error> {
                Err(Error::custom("not a struct"))
            }
            fn deserialize_struct<V: Visitor<'de>>(
                self,
                _: &'static str,
                fields: &'static [&'static str],
                _: V,
            ) -> Result<V::Value, Error> {
                *self.0 = fields;
                Err(Error::custom("fields read"))
            }
            serde::forward_to_deserialize_any! {
                bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
                option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
                ignored_any
            }
        }
        let mut out: &'static [&'static str] = &[];
        assert!(T::deserialize(Fields(&mut out)).is_err());
        out
    }

    fn fields_of(holder: Holder) -> &'static [&'static str] {
        match holder {
            Holder::Neuroadaptive => serde_fields::<Neuroadaptive<2>>(),
            Holder::NeuroadaptivePrevious => serde_fields::<NeuroadaptivePrevious<2>>(),
            Holder::NeuroadaptiveConfig => serde_fields::<NeuroadaptiveConfig<2>>(),
            Holder::Modifications => serde_fields::<Modifications>(),
            Holder::RigidNeuroadaptive => serde_fields::<RigidNeuroadaptive<2>>(),
            Holder::ModelBased => serde_fields::<ModelBased<2>>(),
            Holder::Network => serde_fields::<Cram>(),
            Holder::Site => serde_fields::<Site>(),
        }
    }

    /// Every field a checkpoint treats by name is a field of its holder as serde reads it:
    /// renaming one (or its holder's serde name for it) fails here.
    #[test]
    fn every_named_state_field_is_its_holders_serde_field() {
        let all = DERIVED
            .iter()
            .chain(&LEARNED)
            .chain(&NETWORK_LEARNED)
            .chain(SITE_RESETS.iter().map(|(f, _)| f))
            .chain(&ADDED_FIELDS);
        for f in all {
            let fields = fields_of(f.holder);
            assert!(!fields.is_empty(), "{:?} reads no fields", f.holder);
            assert!(fields.contains(&f.key), "{:?} has no field `{}` (it has {fields:?})", f.holder, f.key);
        }
        // The holders' fields the tables leave out are config, checked equal on load; a
        // network is recognised by its learned fields.
        assert!(fields_of(Holder::Network).contains(&"config"));
    }

    #[test]
    fn roles_follow_the_tables() {
        assert!(role_of("sites", Role::Config, false) == Role::Derived);
        assert!(role_of("previous", Role::Config, false) == Role::Learned);
        assert!(role_of("weights", Role::Config, true) == Role::Learned);
        assert!(role_of("weights", Role::Config, false) == Role::Config);
        assert!(role_of("beta", Role::Config, false) == Role::Config);
        assert!(role_of("beta", Role::Derived, false) == Role::Derived);
    }
}
