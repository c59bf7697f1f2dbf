//! The one JSON encoding of serde data in cram's files (the learner checkpoint: config,
//! controller state, per-trial history).
//!
//! JSON has no number for a non-finite float, and `serde_json` writes one as `null`, which
//! then fails to load as a float: a checkpoint holding an overflowed torque or an `inf` RMS
//! torque in its history would save but not load. Here every float goes through
//! the value tree of [`crate::value`] (which keeps any `f64`) and a non-finite one is written as the one-entry
//! object `{"$f64": TEXT}`, `TEXT` being `"inf"`, `"-inf"`, `"nan"` (the canonical quiet NaN)
//! or `"nan:0x…"` (any other NaN, its 64 bits in hex). Reading turns exactly those objects
//! back into the same bits; finite floats round-trip exactly through `serde_json`'s
//! `float_roundtrip`. Whatever [`to_json`] encodes, [`from_json`] decodes bit for bit.

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value as Json;

use crate::value::Value;

/// The key of the object that stands for a non-finite float.
pub const FLOAT_TAG: &str = "$f64";

/// The text of a non-finite float.
fn float_text(x: f64) -> String {
    if x == f64::INFINITY {
        "inf".into()
    } else if x == f64::NEG_INFINITY {
        "-inf".into()
    } else if x.to_bits() == f64::NAN.to_bits() {
        "nan".into()
    } else {
        format!("nan:{:#018x}", x.to_bits())
    }
}

/// The float a tag's text stands for (`None`: not one of [`float_text`]'s).
fn parse_float_text(text: &str) -> Option<f64> {
    match text {
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        "nan" => Some(f64::NAN),
        _ => {
            let bits = u64::from_str_radix(text.strip_prefix("nan:0x")?, 16).ok()?;
            let x = f64::from_bits(bits);
            x.is_nan().then_some(x)
        }
    }
}

/// A float as JSON: a number, or the tagged object of a non-finite one.
pub fn float_json(x: f64) -> Json {
    match serde_json::Number::from_f64(x) {
        Some(n) => Json::Number(n),
        None => Json::Object([(FLOAT_TAG.to_string(), Json::String(float_text(x)))].into_iter().collect()),
    }
}

/// The float a JSON value stands for: a number, or a tagged non-finite float.
pub fn json_float(v: &Json) -> Option<f64> {
    match v {
        Json::Number(n) => n.as_f64(),
        Json::Object(map) if map.len() == 1 => match map.get(FLOAT_TAG) {
            Some(Json::String(text)) => parse_float_text(text),
            _ => None,
        },
        _ => None,
    }
}

/// Whether `v` is a tagged non-finite float.
pub fn is_tagged_float(v: &Json) -> bool {
    matches!(v, Json::Object(map) if map.len() == 1 && map.contains_key(FLOAT_TAG)) && json_float(v).is_some()
}

/// A JSON value as the value tree, a tagged non-finite float as that float.
fn tree_of(v: Json) -> Value {
    if let Some(x) = is_tagged_float(&v).then(|| json_float(&v)).flatten() {
        return Value::F64(x);
    }
    match v {
        Json::Null => Value::Null,
        Json::Bool(b) => Value::Bool(b),
        Json::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => Value::U64(u),
            (_, Some(i)) => Value::I64(i),
            _ => Value::F64(n.as_f64().unwrap_or(f64::NAN)),
        },
        Json::String(s) => Value::String(s),
        Json::Array(items) => Value::Seq(items.into_iter().map(tree_of).collect()),
        Json::Object(map) => Value::Map(map.into_iter().map(|(k, v)| (k, tree_of(v))).collect()),
    }
}

/// `value` as JSON, every float kept (non-finite ones tagged).
pub fn to_json<T: Serialize + ?Sized>(value: &T) -> Result<Json, String> {
    Ok(crate::value::to_value(value).map_err(|e| e.to_string())?.into_json_with(&float_json))
}

/// The value [`to_json`] encoded, every float bit for bit.
pub fn from_json<T: DeserializeOwned>(value: Json) -> Result<T, String> {
    crate::value::from_value(tree_of(value)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Serialize, serde::Deserialize, PartialEq)]
    struct Sample {
        xs: Vec<f64>,
        y: Option<f64>,
        label: String,
        n: u32,
    }

    #[test]
    fn every_float_round_trips_bit_for_bit() {
        let odd_nan = f64::from_bits(0xfff8_0000_0000_0001);
        let xs = vec![1.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, odd_nan, 1e-310, f64::MAX, 0.1 + 0.2];
        let s = Sample { xs: xs.clone(), y: Some(f64::NAN), label: "$f64".into(), n: 7 };
        let text = serde_json::to_vec(&to_json(&s).unwrap()).unwrap();
        let back: Sample = from_json(serde_json::from_slice(&text).unwrap()).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.xs), bits(&xs));
        assert_eq!(back.y.map(f64::to_bits), Some(f64::NAN.to_bits()));
        assert_eq!((back.label.as_str(), back.n), ("$f64", 7));
        let none: Sample = from_json(to_json(&Sample { y: None, ..s }).unwrap()).unwrap();
        assert_eq!(none.y, None);
    }

    #[test]
    fn a_tag_that_is_no_float_is_not_read_as_one() {
        assert_eq!(json_float(&serde_json::json!({"$f64": "zero"})), None);
        assert_eq!(json_float(&serde_json::json!({"$f64": "nan:0x0000000000000001"})), None); // not a NaN
        assert!(from_json::<f64>(serde_json::json!({"$f64": "zero"})).is_err());
    }
}
