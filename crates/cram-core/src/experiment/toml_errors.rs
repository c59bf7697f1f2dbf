//! The TOML reader: a file is parsed into its spanned document, converted by hand into the
//! one value tree ([`crate::value`]) and decoded from that, so every config type meets one
//! deserializer whatever it is read from. Errors name the field by its keys and, from the
//! document's spans, its line and column: the value at fault, or the key itself for an
//! unknown field.
//!
//! serde decodes the tagged sections (`arm`, `trajectory`, `controller`: a `kind` picks the
//! type) from a buffered copy that has lost the keys inside them, so an error inside one would
//! be reported at the section; such a section is decoded again here as the type its `kind`
//! names (the schema's [`kinds`](super::schema::kinds)), to find the field. Non-finite numbers
//! (`nan`, `inf`) are refused the same way: no config field takes them.

use std::ops::Range;

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::schema::{self, Fault, Key, SECTIONS};
use crate::value::Value;

/// A config field at fault: its location (keys from the top of the config, and the line and
/// column in the file it was read from, if any) and what is wrong with it. The message is
/// built from these once, here.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// The keys of the field, from the top of the config (`["controller", "beta"]`).
    pub loc: Vec<Key>,
    /// Line and column (1-based) in the TOML text, when read from one.
    pub position: Option<(usize, usize)>,
    /// The file the text came from, when known.
    pub file: Option<String>,
    /// What is wrong, without the location.
    pub message: String,
}

impl FieldError {
    /// A fault at `loc`, read from no file.
    pub fn at(loc: Vec<Key>, message: impl Into<String>) -> Self {
        Self { loc, position: None, file: None, message: message.into() }
    }

    /// The same fault, read from `file`.
    pub fn in_file(mut self, file: impl Into<String>) -> Self {
        self.file = Some(file.into());
        self
    }

    /// The line in the file, when read from one.
    pub fn line(&self) -> Option<usize> {
        self.position.map(|(line, _)| line)
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(file) = &self.file {
            write!(f, "{file}: ")?;
        }
        if let Some((line, column)) = self.position {
            write!(f, "line {line}, column {column}: ")?;
        }
        if !self.loc.is_empty() {
            write!(f, "`{}`: ", schema::dotted(&self.loc))?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for FieldError {}

/// Line and column (1-based) of byte `at` of `text`.
fn position(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// A parsed TOML document, spanned.
pub(super) type Document<'i> = Spanned<DeTable<'i>>;

/// Parse `text`; a syntax error is located where the parser says (its message without the
/// source excerpt).
pub(super) fn parse(text: &str) -> Result<Document<'_>, FieldError> {
    DeTable::parse(text).map_err(|e| FieldError {
        loc: Vec::new(),
        position: e.span().map(|s| position(text, s.start)),
        file: None,
        message: e.message().to_string(),
    })
}

/// The experiments' tables of a document, with the keys that lead to them: the document
/// itself, or each `[[experiment]]`.
fn experiments<'a, 'i>(root: &'a DeTable<'i>) -> Vec<(Vec<Key>, &'a DeTable<'i>)> {
    match root.get("experiment").map(Spanned::get_ref) {
        Some(DeValue::Array(items)) => items
            .iter()
            .enumerate()
            .filter_map(|(i, t)| match t.get_ref() {
                DeValue::Table(t) => Some((vec![Key::from("experiment"), Key::Index(i)], t)),
                _ => None,
            })
            .collect(),
        _ => vec![(Vec::new(), root)],
    }
}

/// The first non-finite float in `value`, located.
fn non_finite(text: &str, value: &Spanned<DeValue<'_>>, loc: &mut Vec<Key>) -> Option<FieldError> {
    match value.get_ref() {
        DeValue::Float(f) => {
            let literal = f.as_str();
            (literal.contains("nan") || literal.contains("inf")).then(|| FieldError {
                loc: loc.clone(),
                position: Some(position(text, value.span().start)),
                file: None,
                message: format!("{literal}: config numbers must be finite"),
            })
        }
        DeValue::Table(t) => t.iter().find_map(|(k, v)| {
            loc.push(Key::from(&**k.get_ref()));
            let found = non_finite(text, v, loc);
            loc.pop();
            found
        }),
        DeValue::Array(a) => a.iter().enumerate().find_map(|(i, v)| {
            loc.push(Key::Index(i));
            let found = non_finite(text, v, loc);
            loc.pop();
            found
        }),
        _ => None,
    }
}

/// The key of the one-entry map that stands for a TOML date or time in the value tree.
const DATETIME_KEY: &str = "$__toml_private_datetime";

/// The value tree of a parsed TOML value (integers as signed, as TOML has them; a date or
/// time as a one-entry map holding its text). An integer or float out of range is a located error.
fn tree(text: &str, value: &Spanned<DeValue<'_>>, loc: &mut Vec<Key>) -> Result<Value, FieldError> {
    let overflow = |what: &str, loc: &[Key]| FieldError {
        loc: loc.to_vec(),
        position: Some(position(text, value.span().start)),
        file: None,
        message: format!("{what} number overflowed"),
    };
    Ok(match value.get_ref() {
        DeValue::String(s) => Value::String(s.to_string()),
        DeValue::Integer(i) => match i64::from_str_radix(i.as_str(), i.radix()) {
            Ok(v) => Value::I64(v),
            Err(_) => match u64::from_str_radix(i.as_str(), i.radix()) {
                Ok(v) => Value::U64(v),
                Err(_) => return Err(overflow("integer", loc)),
            },
        },
        DeValue::Float(f) => match f.as_str().parse::<f64>() {
            Ok(x) if x.is_finite() || f.as_str().contains("inf") => Value::F64(x),
            _ => return Err(overflow("floating-point", loc)),
        },
        DeValue::Boolean(b) => Value::Bool(*b),
        // As the `toml` crate hands a date or time to serde: no config field takes one.
        DeValue::Datetime(d) => Value::Map(vec![(DATETIME_KEY.to_string(), Value::String(d.to_string()))]),
        DeValue::Array(items) => {
            let mut out = Vec::with_capacity(items.len());
            for (i, item) in items.iter().enumerate() {
                loc.push(Key::Index(i));
                out.push(tree(text, item, loc)?);
                loc.pop();
            }
            Value::Seq(out)
        }
        DeValue::Table(table) => {
            let mut out = Vec::with_capacity(table.len());
            for (k, v) in table.iter() {
                loc.push(Key::from(&**k.get_ref()));
                out.push((k.get_ref().to_string(), tree(text, v, loc)?));
                loc.pop();
            }
            Value::Map(out)
        }
    })
}

/// TOML text as JSON (to read the joint count or a URDF arm before decoding); `None` if it
/// does not parse.
pub(super) fn json_of(text: &str) -> Option<serde_json::Value> {
    let root = DeTable::parse(text).ok()?;
    let whole = Spanned::new(root.span(), DeValue::Table(root.into_inner()));
    tree(text, &whole, &mut Vec::new()).ok().map(Value::into_json)
}

/// The span of `fault` under `value`: of the value at its keys (of the innermost key itself,
/// or of the key of that value's one entry, when the fault is there), or of the innermost
/// value on the way that the document has.
fn span_at(value: &Spanned<DeValue<'_>>, loc: &[Key], fault: &Fault) -> Range<usize> {
    let Some((first, rest)) = loc.split_first() else {
        let variant = fault.variant.as_deref().and_then(|v| value.get_ref().as_table()?.get_key_value(v));
        return variant.map_or_else(|| value.span(), |(key, _)| key.span());
    };
    match (value.get_ref(), first) {
        (DeValue::Table(table), Key::Field(name)) => match table.get_key_value(name.as_str()) {
            Some((key, _)) if rest.is_empty() && fault.at_key => key.span(),
            Some((_, inner)) => span_at(inner, rest, fault),
            None => value.span(),
        },
        (DeValue::Array(items), Key::Index(i)) => match items.get(*i) {
            Some(inner) => span_at(inner, rest, fault),
            None => value.span(),
        },
        _ => value.span(),
    }
}

/// `fault`, found inside `value` (at keys `prefix` from the top of `text`), as a located
/// error.
fn located(text: &str, value: &Spanned<DeValue<'_>>, prefix: &[Key], fault: Fault) -> FieldError {
    let at = span_at(value, &fault.loc, &fault).start;
    let mut loc = prefix.to_vec();
    loc.extend(fault.loc);
    FieldError { loc, position: Some(position(text, at)), file: None, message: fault.message }
}

/// The located error of a tagged section of an experiment of `root` that does not decode as
/// the type its `kind` names, if one does not.
fn section_fault<const N: usize>(text: &str, root: &DeTable<'_>) -> Option<FieldError> {
    for (prefix, table) in experiments(root) {
        for section in SECTIONS {
            let Some(value) = table.get(section) else { continue };
            let DeValue::Table(inner) = value.get_ref() else { continue };
            let Some(kind) = inner.get("kind").and_then(|k| k.get_ref().as_str()) else { continue };
            let Some(row) = schema::kind::<N>(section, kind) else { continue };
            let mut loc = prefix.clone();
            loc.push(Key::from(section));
            let Ok(mut fields) = tree(text, value, &mut loc.clone()) else { continue };
            fields.remove("kind");
            if let Some(fault) = (row.check)(fields) {
                return Some(located(text, value, &loc, fault));
            }
        }
    }
    None
}

/// Decode `root` (parsed from `text`) as `T`, an experiment or a set of them of `N` joints.
/// The error is located: a non-finite number first, then an error inside a tagged section,
/// then wherever decoding stopped.
pub(super) fn decode<const N: usize, T: DeserializeOwned>(text: &str, root: &Document<'_>) -> Result<T, FieldError> {
    let whole = Spanned::new(root.span(), DeValue::Table(root.get_ref().clone()));
    if let Some(found) = non_finite(text, &whole, &mut Vec::new()) {
        return Err(found);
    }
    let decoded = crate::value::from_value::<T>(tree(text, &whole, &mut Vec::new())?);
    if let Some(found) = section_fault::<N>(text, root.get_ref()) {
        return Err(found);
    }
    decoded.map_err(|e| located(text, &whole, &[], Fault::of(e)))
}

/// Why `value`, one tagged section of an experiment config (`arm`, `trajectory` or
/// `controller`, with its `kind`), does not decode, naming the field at fault inside it:
/// serde cannot follow a field path into an internally tagged enum, so the section is decoded
/// again as its kind's own type ([`kinds`](super::schema::kinds)). `None` if it decodes, or
/// its section or kind is unknown.
pub fn section_error<const N: usize>(section: &str, value: &serde_json::Value) -> Option<FieldError> {
    let mut fields = Value::from_json(value);
    let kind = fields.remove("kind")?;
    let Value::String(kind) = kind else { return None };
    let row = schema::kind::<N>(section, &kind)?;
    let fault = (row.check)(fields)?;
    let mut loc = vec![Key::from(section)];
    loc.extend(fault.loc);
    Some(FieldError::at(loc, fault.message))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::{ExperimentConfig, ExperimentError, ExperimentSet};

    fn field_error(text: &str) -> FieldError {
        match ExperimentSet::<2>::from_toml(text) {
            Err(ExperimentError::Field(e)) => e,
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn an_error_inside_a_tagged_section_names_its_keys_and_line() {
        let e = field_error("name = \"x\"\n[controller]\nkind = \"neuroadaptive\"\nbeta = \"big\"\n");
        assert_eq!(e.loc, vec![Key::from("controller"), Key::from("beta")]);
        assert_eq!(e.line(), Some(4));
        assert!(e.message.contains("invalid type"), "{}", e.message);
        assert_eq!(e.to_string(), format!("line 4, column 8: `controller.beta`: {}", e.message));
        let e = field_error("[controller]\nkind = \"neuroadaptive\"\n[[controller.networks]]\nlayers = -1\n");
        assert_eq!(e.loc[..3], [Key::from("controller"), Key::from("networks"), Key::Index(0)]);
        assert_eq!(e.line(), Some(4));
    }

    #[test]
    fn errors_elsewhere_and_in_sets_are_located_too() {
        let e = field_error("trials = \"many\"\n");
        assert_eq!((e.loc.clone(), e.line()), (vec![Key::from("trials")], Some(1)));
        let e = field_error("[[experiment]]\nname = \"a\"\n[[experiment]]\n[experiment.trial]\nperiod = nan\n");
        assert_eq!(e.loc, vec![Key::from("experiment"), Key::Index(1), Key::from("trial"), Key::from("period")]);
        assert_eq!(e.line(), Some(5));
        let e = field_error("name = \"bad\"\n[arm\n");
        assert_eq!((e.loc.len(), e.line()), (0, Some(2)));
        assert!(!e.message.contains('|'), "no source excerpt: {}", e.message);
        assert_eq!(e.clone().in_file("x.toml").to_string(), format!("x.toml: {e}"));
    }

    /// The link parameters, held flattened in the arms' configs, are located like any field.
    #[test]
    fn an_error_in_an_arms_link_parameter_names_its_key_and_line() {
        for (kind, field) in [("elastic", "lengths"), ("rigid", "link_masses"), ("elastic", "tip_masses")] {
            let text = format!(
                "name = \"x\"\n[arm]\nkind = \"{kind}\"\nmotor_inertias = [0.4, 0.2]\n{field} = [1.0, \"x\"]\n"
            );
            let e = field_error(&text);
            assert_eq!(e.loc, vec![Key::from("arm"), Key::from(field), Key::Index(1)], "{kind}");
            assert_eq!(e.line(), Some(5), "{kind}");
        }
        let e = field_error("[arm]\nkind = \"rigid\"\n\ngravity = \"down\"\n");
        assert_eq!((e.loc.clone(), e.line()), (vec![Key::from("arm"), Key::from("gravity")], Some(4)));
        // A field of neither the links nor the arm is still refused, by name.
        let e = field_error("[arm]\nkind = \"elastic\"\nlength = [1.0, 1.0]\n");
        assert!(e.message.contains("unknown field `length`"), "{}", e.message);
        let data = serde_json::json!({"kind": "elastic", "lengths": [1.0, "x"]});
        let e = section_error::<2>("arm", &data).unwrap();
        assert_eq!(e.loc, vec![Key::from("arm"), Key::from("lengths"), Key::Index(1)]);
    }

    #[test]
    fn a_data_section_error_names_the_field() {
        let value = serde_json::json!({"kind": "motor_pd", "kp": "x"});
        let e = section_error::<2>("controller", &value).unwrap();
        assert_eq!(e.loc, vec![Key::from("controller"), Key::from("kp")]);
        assert_eq!(e.line(), None);
        assert!(section_error::<2>(
            "controller",
            &serde_json::to_value(ExperimentConfig::<2>::default().controller).unwrap()
        )
        .is_none());
    }
}
