//! The one schema of the experiment config: every tagged section's kinds with the type each
//! decodes to ([`kinds`]), and every field's type, doc line and unit ([`describe`], from the
//! types' `schemars` derive, whose descriptions are the fields' `///` doc comments).
//!
//! It feeds the TOML decoding's errors (a tagged section is decoded again as the type its kind
//! names, to find the field at fault: `Kind::check`), the kind lists
//! ([`ControllerConfig::KINDS`](super::ControllerConfig::KINDS) is checked against it), the
//! commented `cram config` output and the Python field docs (`_cram.config_schema()`).
//!
//! Units: a field's doc line states its unit after a comma at the end of a clause
//! ("Joint stiffnesses, the diagonal of K, N·m/rad."); a field whose unit follows from an
//! equation (a feedback gain) names it with `#[schemars(extend("unit" = …))]`.

use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde_json::{json, Map, Value};

use crate::controller::{
    JointPdConfig, ModelBasedConfig, MotorPdConfig, NeuroadaptiveConfig, RigidNeuroadaptiveConfig,
};
use crate::plant::{ElasticArmConfig, LinkConfig, RigidArmConfig};
use crate::trajectory::{CatchingTaskConfig, PeriodicConfig, PointToPointConfig, SampledTrajectoryConfig};

/// One key of a location in a config: a field's name or an index into a list.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Key {
    /// A field (a TOML key).
    Field(String),
    /// An item of a list (0-based).
    Index(usize),
}

impl From<&str> for Key {
    fn from(s: &str) -> Self {
        Self::Field(s.to_string())
    }
}

/// The keys of a dotted location (`networks[0].sigma` → `networks`, 0, `sigma`).
pub fn parse_dotted(text: &str) -> Vec<Key> {
    let mut out = Vec::new();
    for part in text.split('.').filter(|p| !p.is_empty()) {
        let mut pieces = part.split('[');
        if let Some(name) = pieces.next().filter(|n| !n.is_empty()) {
            out.push(Key::Field(name.to_string()));
        }
        for index in pieces {
            match index.trim_end_matches(']').parse() {
                Ok(i) => out.push(Key::Index(i)),
                Err(_) => out.push(Key::Field(index.trim_end_matches(']').to_string())),
            }
        }
    }
    out
}

/// `a.b[0].c`: the dotted form of a location, as messages give it.
pub fn dotted(loc: &[Key]) -> String {
    let mut out = String::new();
    for key in loc {
        match key {
            Key::Field(f) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(f);
            }
            Key::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

/// Why a value does not decode as a type: the keys inside it, whether the innermost key is
/// itself at fault (an unknown field) or the key of the value's one entry (an unknown enum
/// variant written as a table), and the decoder's message.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Fault {
    pub(super) loc: Vec<Key>,
    pub(super) at_key: bool,
    pub(super) variant: Option<String>,
    pub(super) message: String,
}

impl Fault {
    /// The fault of a decoding error.
    pub(super) fn of(e: crate::value::Error) -> Self {
        Self {
            loc: e.loc(),
            at_key: e.at_key(),
            variant: e.variant().map(str::to_string),
            message: e.message().to_string(),
        }
    }
}

/// The first fault of decoding `value` (a tagged section without its `kind`) as `T`.
fn check<T: DeserializeOwned>(value: crate::value::Value) -> Option<Fault> {
    crate::value::from_value::<T>(value).err().map(Fault::of)
}

/// [`check`] of an arm section: its link parameters first, on their own (the arm's config
/// holds them flattened, and serde decodes a flattened struct from a buffer that keeps neither
/// a field's key nor its line), then the whole section.
fn check_arm<T: DeserializeOwned, const N: usize>(value: crate::value::Value) -> Option<Fault> {
    check::<LinkConfig<N>>(value.clone()).or_else(|| check::<T>(value))
}

/// One kind of a tagged section of the experiment config.
#[derive(Clone, Copy)]
pub struct Kind {
    /// The section: `"arm"`, `"trajectory"` or `"controller"`.
    pub section: &'static str,
    /// The value of its `kind` key.
    pub kind: &'static str,
    /// Decode a section of this kind as its own type, returning the first fault.
    pub(super) check: fn(crate::value::Value) -> Option<Fault>,
}

/// The tagged sections of the experiment config of an arm of `N` joints: `kind` → the type a
/// section of that kind decodes to. A test checks it against the config enums' own variants.
pub fn kinds<const N: usize>() -> [Kind; 11] {
    [
        Kind { section: "arm", kind: "elastic", check: check_arm::<ElasticArmConfig<N>, N> },
        Kind { section: "arm", kind: "rigid", check: check_arm::<RigidArmConfig<N>, N> },
        Kind { section: "trajectory", kind: "catching", check: check::<CatchingTaskConfig> },
        Kind { section: "trajectory", kind: "point_to_point", check: check::<PointToPointConfig<N>> },
        Kind { section: "trajectory", kind: "sampled", check: check::<SampledTrajectoryConfig<N>> },
        Kind { section: "trajectory", kind: "periodic", check: check::<PeriodicConfig<N>> },
        Kind { section: "controller", kind: "neuroadaptive", check: check::<NeuroadaptiveConfig<N>> },
        Kind { section: "controller", kind: "model_based", check: check::<ModelBasedConfig<N>> },
        Kind { section: "controller", kind: "motor_pd", check: check::<MotorPdConfig<N>> },
        Kind { section: "controller", kind: "rigid_neuroadaptive", check: check::<RigidNeuroadaptiveConfig<N>> },
        Kind { section: "controller", kind: "joint_pd", check: check::<JointPdConfig<N>> },
    ]
}

/// The sections that [`kinds`] describes, in the config's order.
pub const SECTIONS: [&str; 3] = ["arm", "trajectory", "controller"];

/// The row of [`kinds`] for `kind` of `section`, at `N` joints.
pub fn kind<const N: usize>(section: &str, kind: &str) -> Option<Kind> {
    kinds::<N>().into_iter().find(|k| k.section == section && k.kind == kind)
}

/// Units as doc lines write them, longest first (so `N·m/rad` is not read as `N·m`).
const UNIT_WORDS: [&str; 14] =
    ["N·m·s/rad", "N·m/rad", "N·m/s", "N·m", "kg·m²", "kg", "rad/s²", "rad/s", "rad", "m/s²", "m/s", "m", "s", "Hz"];

/// The unit a doc line states: after a comma, closing a clause (followed by `.`, `;`, `:`,
/// `)`, ` (` or the end).
pub fn unit_in_doc(doc: &str) -> Option<&'static str> {
    let mut rest = doc;
    let mut found = None;
    while let Some(at) = rest.find(',') {
        let after = rest[at + 1..].trim_start();
        for unit in UNIT_WORDS {
            if let Some(tail) = after.strip_prefix(unit) {
                let closes = tail.is_empty()
                    || tail.trim_end().is_empty()
                    || tail.starts_with(['.', ';', ':', ')'])
                    || tail.starts_with(" (");
                if closes {
                    found.get_or_insert(unit);
                }
                break;
            }
        }
        if found.is_some() {
            return found;
        }
        rest = &rest[at + 1..];
    }
    None
}

/// One line of text: a doc comment's lines joined.
fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn doc_of(schema: &Value) -> String {
    let title = schema.get("title").and_then(Value::as_str).unwrap_or("");
    let description = schema.get("description").and_then(Value::as_str).unwrap_or("");
    one_line(&format!("{title} {description}"))
}

/// The name of the definition `schema` refers to (through `$ref`, an `allOf` of one, an
/// `anyOf` with null for an option, or the items of an array), if any.
fn type_of(schema: &Value) -> Option<String> {
    if let Some(r) = schema.get("$ref").and_then(Value::as_str) {
        return r.rsplit('/').next().map(str::to_string);
    }
    for key in ["allOf", "anyOf", "oneOf"] {
        if let Some(Value::Array(items)) = schema.get(key) {
            if let Some(t) = items.iter().find_map(type_of) {
                return Some(t);
            }
        }
    }
    match schema.get("items") {
        Some(Value::Array(items)) => items.iter().find_map(type_of),
        Some(items) => type_of(items),
        None => schema.get("prefixItems").and_then(Value::as_array).and_then(|i| i.iter().find_map(type_of)),
    }
}

/// `field → {"type", "doc", "unit", "unit_in_doc"}` of an object schema's properties (`tag`
/// left out): `unit_in_doc` tells whether the doc line states the unit itself.
fn fields_of(schema: &Value, tag: Option<&str>) -> Map<String, Value> {
    let mut out = Map::new();
    let Some(Value::Object(properties)) = schema.get("properties") else { return out };
    for (name, field) in properties {
        if Some(name.as_str()) == tag {
            continue;
        }
        let doc = doc_of(field);
        let stated = unit_in_doc(&doc);
        let unit = field.get("unit").and_then(Value::as_str).or(stated);
        out.insert(
            name.clone(),
            json!({"type": type_of(field), "doc": doc, "unit": unit, "unit_in_doc": stated.is_some()}),
        );
    }
    out
}

/// The value of a variant schema's tag (`properties.kind.const`, or a one-value `enum`),
/// also inside an `allOf`.
fn tag_value(variant: &Value, tag: &str) -> Option<String> {
    let own = variant.get("properties").and_then(|p| p.get(tag)).and_then(|t| {
        t.get("const")
            .or_else(|| t.get("enum").and_then(|e| e.as_array()).and_then(|e| e.first()))
            .and_then(Value::as_str)
            .map(str::to_string)
    });
    own.or_else(|| variant.get("allOf")?.as_array()?.iter().find_map(|v| tag_value(v, tag)))
}

/// The config type `T` described as plain data, the one table the binding gives Python:
/// `{"root": T's name, "structs": {type: {field: {"type", "doc", "unit", "unit_in_doc"}}},
/// "tagged": {type: [[kind, doc, payload], …]}, "choices": {type: [values]}}`, where a field's
/// type is the name of the struct or enum it holds (null for numbers, strings, flags and
/// lists of them), a tagged enum's payload is a type's name, the table of the variant's
/// fields or null, and `choices` are the enums of plain values. Kinds and choices are in
/// declaration order (fields come in the order of the config's own data).
pub fn describe<T: JsonSchema>() -> Value {
    let generator = schemars::generate::SchemaSettings::draft2020_12().into_generator();
    let root = generator.into_root_schema_for::<T>();
    let root = root.as_value();
    let mut defs: Vec<(String, Value)> = root
        .get("$defs")
        .and_then(Value::as_object)
        .map(|d| d.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
        .unwrap_or_default();
    let name = root.get("title").and_then(Value::as_str).unwrap_or("Root").to_string();
    let mut top = root.clone();
    if let Some(o) = top.as_object_mut() {
        o.remove("$defs");
    }
    defs.push((name.clone(), top));
    let (mut structs, mut tagged, mut choices) = (Map::new(), Map::new(), Map::new());
    for (def, schema) in defs {
        let variants = schema.get("oneOf").or_else(|| schema.get("anyOf")).and_then(Value::as_array);
        if let Some(values) = schema.get("enum").and_then(Value::as_array) {
            choices.insert(def, Value::Array(values.clone()));
        } else if let Some(variants) = variants {
            let consts: Option<Vec<Value>> = variants.iter().map(|v| v.get("const").cloned()).collect();
            if let Some(values) = consts {
                choices.insert(def, Value::Array(values));
                continue;
            }
            let mut kinds = Vec::new();
            for variant in variants {
                let Some(kind) = tag_value(variant, "kind") else { continue };
                let payload = match type_of(variant) {
                    Some(t) => Value::String(t),
                    None => {
                        let own = fields_of(variant, Some("kind"));
                        if own.is_empty() {
                            Value::Null
                        } else {
                            Value::Object(own)
                        }
                    }
                };
                kinds.push(json!([kind, doc_of(variant), payload]));
            }
            if !kinds.is_empty() {
                tagged.insert(def, Value::Array(kinds));
            }
        } else if schema.get("properties").is_some() {
            structs.insert(def, Value::Object(fields_of(&schema, None)));
        }
    }
    json!({"root": name, "structs": structs, "tagged": tagged, "choices": choices})
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::{ArmConfig, ControllerConfig, ExperimentConfig};
    use crate::trajectory::TrajectoryConfig;

    #[test]
    fn units_are_read_from_doc_lines() {
        assert_eq!(unit_in_doc("Joint stiffnesses, the diagonal of K, N·m/rad."), Some("N·m/rad"));
        assert_eq!(unit_in_doc("Mass of each uniform rod, kg."), Some("kg"));
        assert_eq!(unit_in_doc("Control period, s (the paper's h)."), Some("s"));
        assert_eq!(unit_in_doc("Number of learning trials."), None);
        assert_eq!(unit_in_doc("Speed, seconds later."), None);
    }

    /// The table names exactly the kinds serde reads, per section.
    #[test]
    fn kinds_are_the_config_enums_variants() {
        let described = describe::<ExperimentConfig>();
        let tagged = &described["tagged"];
        for (section, enum_name) in
            [("arm", "ArmConfig"), ("trajectory", "TrajectoryConfig"), ("controller", "ControllerConfig")]
        {
            let from_serde: Vec<&str> =
                tagged[enum_name].as_array().unwrap().iter().map(|k| k[0].as_str().unwrap()).collect();
            let from_table: Vec<&str> = kinds::<2>().iter().filter(|k| k.section == section).map(|k| k.kind).collect();
            assert_eq!(from_serde, from_table, "{section}");
        }
        let controllers: Vec<&str> = ControllerConfig::KINDS.iter().map(|k| k.kind).collect();
        let table: Vec<&str> = kinds::<2>().iter().filter(|k| k.section == "controller").map(|k| k.kind).collect();
        assert_eq!(controllers, table);
        // Each row's type decodes what the enum's default of that kind writes.
        let samples = [
            ("arm", crate::value::to_json(&ArmConfig::<2>::default()).unwrap()),
            ("trajectory", crate::value::to_json(&TrajectoryConfig::<2>::default()).unwrap()),
            ("controller", crate::value::to_json(&ControllerConfig::<2>::default()).unwrap()),
        ];
        for (section, mut value) in samples {
            let kind_name = value["kind"].as_str().unwrap().to_string();
            value.as_object_mut().unwrap().remove("kind");
            let row = kind::<2>(section, &kind_name).unwrap();
            assert_eq!((row.check)(crate::value::Value::from_json(&value)), None, "{section}.{kind_name}");
        }
    }

    #[test]
    fn every_field_has_a_doc_line_and_the_gains_their_units() {
        let described = describe::<ExperimentConfig>();
        assert_eq!(described["root"], "ExperimentConfig");
        let mut tables: Vec<(String, &Value)> =
            described["structs"].as_object().unwrap().iter().map(|(ty, f)| (ty.clone(), f)).collect();
        for (ty, kinds) in described["tagged"].as_object().unwrap() {
            for k in kinds.as_array().unwrap() {
                assert!(k[1].as_str().unwrap().len() > 3, "{ty} {} has no doc line", k[0]);
                if k[2].is_object() {
                    tables.push((format!("{ty}.{}", k[0]), &k[2]));
                }
            }
        }
        assert!(tables.len() > 20);
        for (ty, fields) in tables {
            for (field, row) in fields.as_object().unwrap() {
                assert!(row["doc"].as_str().unwrap().len() > 3, "{ty}.{field} has no doc line");
            }
        }
        let kind = |section: &str, kind: &str| {
            described["tagged"][section].as_array().unwrap().iter().find(|k| k[0] == kind).unwrap().clone()
        };
        let stiffness = &kind("ArmConfig", "elastic")[2]["stiffness"];
        assert_eq!(stiffness["doc"], "Joint stiffnesses, the diagonal of K, N·m/rad.");
        assert_eq!((&stiffness["unit"], &stiffness["unit_in_doc"]), (&json!("N·m/rad"), &json!(true)));
        let neuroadaptive = &kind("ControllerConfig", "neuroadaptive")[2];
        assert_eq!(
            (&neuroadaptive["g3"]["unit"], &neuroadaptive["g3"]["unit_in_doc"]),
            (&json!("N·m·s/rad"), &json!(false))
        );
        assert_eq!(neuroadaptive["lambda"]["unit"], "1/s");
        assert_eq!(neuroadaptive["networks"]["type"], "NetworkConfig");
        assert_eq!(neuroadaptive["scheme"]["type"], "Scheme");
        assert_eq!(kind("ControllerConfig", "rigid_neuroadaptive")[2]["g"]["unit"], "N·m·s/rad");
        assert_eq!(kind("ControllerConfig", "model_based")[2]["g1"]["unit"], "s");
        assert_eq!(described["structs"]["TrialConfig"]["period"]["unit"], "s");
        assert_eq!(described["structs"]["ExperimentConfig"]["trials"]["unit"], Value::Null);
        assert_eq!(kind("ArmConfig", "rigid")[1], "The rigid arm (Section 2).");
        assert_eq!(
            kind("ArmConfig", "rigid")[2]["lengths"],
            json!({"type": null, "doc": "Length of each link, m.", "unit": "m", "unit_in_doc": true})
        );
        assert_eq!(described["choices"]["OffsetScheme"], json!(["uniform", "asymmetric"]));
        assert_eq!(described["choices"]["Scheme"], json!(["A", "B", "C", "D", "E", "F"]));
    }
}
