//! Config-file errors that name the line and the dotted field. serde decodes the tagged
//! sections (`arm`, `trajectory`, `controller`: a `kind` picks the type) from a buffered copy
//! that has lost its positions, so an error inside one is reported at the section's header;
//! such a section is decoded again here as the type its `kind` names, from the spanned
//! document, to find the line and the field. Non-finite numbers (`nan`, `inf`) are refused
//! the same way: no config field takes them.

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::controller::{
    JointPdConfig, ModelBasedConfig, MotorPdConfig, NeuroadaptiveConfig, RigidNeuroadaptiveConfig,
};
use crate::plant::{ElasticArmConfig, RigidArmConfig};
use crate::trajectory::{CatchingTaskConfig, PointToPointConfig, SampledTrajectoryConfig};

/// `line L, column C` of byte `at` of `text`.
fn position(text: &str, at: usize) -> String {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("line {line}, column {column}")
}

/// The experiments' tables of a document: the document itself, or each `[[experiment]]`.
fn experiments<'a, 'i>(root: &'a DeTable<'i>) -> Vec<(String, &'a DeTable<'i>)> {
    match root.get("experiment").map(Spanned::get_ref) {
        Some(DeValue::Array(items)) => items
            .iter()
            .enumerate()
            .filter_map(|(i, t)| match t.get_ref() {
                DeValue::Table(t) => Some((format!("experiment[{i}]."), t)),
                _ => None,
            })
            .collect(),
        _ => vec![(String::new(), root)],
    }
}

/// The first non-finite float in `value`, with its dotted path and position.
fn non_finite(text: &str, value: &Spanned<DeValue<'_>>, path: &str) -> Option<String> {
    match value.get_ref() {
        DeValue::Float(f) => {
            let literal = f.as_str();
            (literal.contains("nan") || literal.contains("inf")).then(|| {
                format!(
                    "TOML config error at {}: `{path}` = {literal}: config numbers must be finite",
                    position(text, value.span().start)
                )
            })
        }
        DeValue::Table(t) => t.iter().find_map(|(k, v)| non_finite(text, v, &join(path, k.get_ref()))),
        DeValue::Array(a) => a.iter().enumerate().find_map(|(i, v)| non_finite(text, v, &format!("{path}[{i}]"))),
        _ => None,
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// Decode `table` as `T`, reporting the first error with its position and dotted path.
fn decode<T: DeserializeOwned>(
    text: &str,
    span: std::ops::Range<usize>,
    table: DeTable<'_>,
    path: &str,
) -> Option<String> {
    let de = toml::de::Deserializer::from(Spanned::new(span.clone(), table));
    let err = serde_path_to_error::deserialize::<_, T>(de).err()?;
    let field = err.path().to_string();
    let inner = err.into_inner();
    let at = inner.span().unwrap_or(span).start;
    let field = if field == "." { path.to_string() } else { format!("{path}.{field}") };
    Some(format!("TOML parse error at {}: `{field}`: {}", position(text, at), inner.message()))
}

/// A better message for the error of decoding `text` (as `One` experiment, or as a `Set` of
/// `[[experiment]]` tables if it has them), if one can be found: a non-finite number, or an
/// error inside a tagged section, each with its line and dotted field.
pub(super) fn refine<One: DeserializeOwned, Set: DeserializeOwned>(text: &str) -> Option<String> {
    let root = DeTable::parse(text).ok()?;
    if let Some(message) = non_finite(text, &Spanned::new(root.span(), DeValue::Table(root.get_ref().clone())), "") {
        return Some(message);
    }
    for (prefix, table) in experiments(root.get_ref()) {
        for section in ["arm", "trajectory", "controller"] {
            let Some(value) = table.get(section) else { continue };
            let DeValue::Table(inner) = value.get_ref() else { continue };
            let Some(kind) = inner.get("kind").and_then(|k| k.get_ref().as_str()).map(str::to_string) else {
                continue;
            };
            let mut inner = inner.clone();
            inner.remove("kind");
            let (span, path) = (value.span(), format!("{prefix}{section}"));
            let found = match (section, kind.as_str()) {
                ("arm", "elastic") => decode::<ElasticArmConfig<2>>(text, span, inner, &path),
                ("arm", "rigid") => decode::<RigidArmConfig<2>>(text, span, inner, &path),
                ("trajectory", "catching") => decode::<CatchingTaskConfig>(text, span, inner, &path),
                ("trajectory", "point_to_point") => decode::<PointToPointConfig<2>>(text, span, inner, &path),
                ("trajectory", "sampled") => decode::<SampledTrajectoryConfig<2>>(text, span, inner, &path),
                ("controller", "neuroadaptive") => decode::<NeuroadaptiveConfig<2>>(text, span, inner, &path),
                ("controller", "model_based") => decode::<ModelBasedConfig<2>>(text, span, inner, &path),
                ("controller", "motor_pd") => decode::<MotorPdConfig<2>>(text, span, inner, &path),
                ("controller", "rigid_neuroadaptive") => {
                    decode::<RigidNeuroadaptiveConfig<2>>(text, span, inner, &path)
                }
                ("controller", "joint_pd") => decode::<JointPdConfig<2>>(text, span, inner, &path),
                _ => None,
            };
            if found.is_some() {
                return found;
            }
        }
    }
    // Elsewhere the parser knows the position; add the dotted field.
    let whole = DeValue::Table(root.get_ref().clone());
    match root.get_ref().get("experiment") {
        Some(_) => decode::<Set>(text, root.span(), table_of(whole), ""),
        None => decode::<One>(text, root.span(), table_of(whole), ""),
    }
    .map(|m| m.replace("`.", "`"))
}

fn table_of(value: DeValue<'_>) -> DeTable<'_> {
    match value {
        DeValue::Table(t) => t,
        _ => DeTable::default(),
    }
}

/// Why `value`, one tagged section of an experiment config (`arm`, `trajectory` or
/// `controller`, with its `kind`), does not decode, naming the field at fault inside it:
/// serde cannot follow a field path into an internally tagged enum, so the section is decoded
/// again as its kind's own type. `None` if it decodes, or its section or kind is unknown.
pub fn section_error(section: &str, value: &serde_json::Value) -> Option<String> {
    fn explain<T: serde::de::DeserializeOwned>(value: serde_json::Value) -> Option<String> {
        serde_path_to_error::deserialize::<_, T>(value).err().map(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            if path == "." {
                inner.to_string()
            } else {
                format!("`{path}`: {inner}")
            }
        })
    }
    let mut fields = value.as_object()?.clone();
    let kind = fields.remove("kind")?.as_str()?.to_string();
    let fields = serde_json::Value::Object(fields);
    match (section, kind.as_str()) {
        ("arm", "elastic") => explain::<ElasticArmConfig<2>>(fields),
        ("arm", "rigid") => explain::<RigidArmConfig<2>>(fields),
        ("trajectory", "catching") => explain::<CatchingTaskConfig>(fields),
        ("trajectory", "point_to_point") => explain::<PointToPointConfig<2>>(fields),
        ("controller", "neuroadaptive") => explain::<NeuroadaptiveConfig<2>>(fields),
        ("controller", "model_based") => explain::<ModelBasedConfig<2>>(fields),
        ("controller", "motor_pd") => explain::<MotorPdConfig<2>>(fields),
        ("controller", "rigid_neuroadaptive") => explain::<RigidNeuroadaptiveConfig<2>>(fields),
        ("controller", "joint_pd") => explain::<JointPdConfig<2>>(fields),
        _ => None,
    }
}
