//! Config errors that name the field by its keys and, from a file, its line. serde decodes
//! the tagged sections (`arm`, `trajectory`, `controller`: a `kind` picks the type) from a
//! buffered copy that has lost its positions, so an error inside one is reported at the
//! section's header; such a section is decoded again here as the type its `kind` names (the
//! schema's [`kinds`](super::schema::kinds)), from the spanned document, to find the line and
//! the field. Non-finite numbers (`nan`, `inf`) are refused the same way: no config field
//! takes them.

use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::schema::{self, Fault, Key, Probe, SECTIONS};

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

/// `fault`, found inside the value at `prefix` of `text` whose span is `span`, as a located
/// error.
fn located(text: &str, span: std::ops::Range<usize>, prefix: &[Key], fault: Fault) -> FieldError {
    let mut loc = prefix.to_vec();
    loc.extend(fault.loc);
    let at = fault.span.unwrap_or(span).start;
    FieldError { loc, position: Some(position(text, at)), file: None, message: fault.message }
}

fn decode_as<T: DeserializeOwned>(text: &str, span: std::ops::Range<usize>, table: DeTable<'_>) -> Option<FieldError> {
    let de = toml::de::Deserializer::from(Spanned::new(span.clone(), table));
    let err = serde_path_to_error::deserialize::<_, T>(de).err()?;
    let loc = schema::keys_of(err.path());
    let inner = err.into_inner();
    Some(located(text, span, &[], Fault { loc, span: inner.span(), message: inner.message().to_string() }))
}

/// The located error of decoding `text` (as `One` experiment, or as a `Set` of
/// `[[experiment]]` tables if it has them), if one can be found: a non-finite number, or an
/// error inside a tagged section, or where the parser says.
pub(super) fn refine<const N: usize, One: DeserializeOwned, Set: DeserializeOwned>(text: &str) -> Option<FieldError> {
    let root = DeTable::parse(text).ok()?;
    let whole = Spanned::new(root.span(), DeValue::Table(root.get_ref().clone()));
    if let Some(found) = non_finite(text, &whole, &mut Vec::new()) {
        return Some(found);
    }
    for (prefix, table) in experiments(root.get_ref()) {
        for section in SECTIONS {
            let Some(value) = table.get(section) else { continue };
            let DeValue::Table(inner) = value.get_ref() else { continue };
            let Some(kind) = inner.get("kind").and_then(|k| k.get_ref().as_str()) else { continue };
            let Some(row) = schema::kind::<N>(section, kind) else { continue };
            let mut inner = inner.clone();
            inner.remove("kind");
            let mut loc = prefix.clone();
            loc.push(Key::from(section));
            if let Some(fault) = (row.check)(Probe::Toml(value.span(), inner)) {
                return Some(located(text, value.span(), &loc, fault));
            }
        }
    }
    // Elsewhere the parser knows the position; add the field's keys.
    let DeValue::Table(whole) = whole.into_inner() else { return None };
    match root.get_ref().get("experiment") {
        Some(_) => decode_as::<Set>(text, root.span(), whole),
        None => decode_as::<One>(text, root.span(), whole),
    }
}

/// The error of a TOML text that does not parse or decode: located by [`refine`] when it can
/// be, else where the parser says (its message without the source excerpt).
pub(super) fn toml_error<const N: usize, One: DeserializeOwned, Set: DeserializeOwned>(
    text: &str,
    e: &toml::de::Error,
) -> FieldError {
    refine::<N, One, Set>(text).unwrap_or_else(|| FieldError {
        loc: Vec::new(),
        position: e.span().map(|s| position(text, s.start)),
        file: None,
        message: e.message().to_string(),
    })
}

/// Why `value`, one tagged section of an experiment config (`arm`, `trajectory` or
/// `controller`, with its `kind`), does not decode, naming the field at fault inside it:
/// serde cannot follow a field path into an internally tagged enum, so the section is decoded
/// again as its kind's own type ([`kinds`](super::schema::kinds)). `None` if it decodes, or
/// its section or kind is unknown.
pub fn section_error<const N: usize>(section: &str, value: &serde_json::Value) -> Option<FieldError> {
    let mut fields = value.as_object()?.clone();
    let kind = fields.remove("kind")?;
    let row = schema::kind::<N>(section, kind.as_str()?)?;
    let fault = (row.check)(Probe::Json(serde_json::Value::Object(fields)))?;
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
