//! The one tree of plain data between cram's serde types (configs, controller states, trial
//! metrics) and every format that carries them: TOML files, Python objects, JSON and the
//! checkpoint's float-preserving JSON.
//!
//! Each type's `Serialize` is compiled against this module's one serializer and its
//! `Deserialize` against this module's one deserializer; the formats convert to and from the
//! tree by hand (or, for writing TOML, through the tree's own `Serialize`). A generic config
//! type is compiled for each joint count the front ends serve, so meeting one serializer and
//! one deserializer instead of one per format keeps the build small.
//!
//! The tree keeps any `f64` (non-finite ones too) and a map's entries in order. A decoding
//! error carries the keys of the value at fault (`["controller", "beta"]`) and whether it is
//! the key itself that is wrong (an unknown field), so a reader that knows positions (TOML)
//! can point at the line.

use std::fmt;

use serde::de::{self, DeserializeOwned, DeserializeSeed, IntoDeserializer, Unexpected, Visitor};
use serde::ser::{self, Serialize};

use crate::experiment::Key;

/// Plain data: what a serde type serializes to and deserializes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// No value (`None`, unit).
    Null,
    /// A flag.
    Bool(bool),
    /// A signed integer.
    I64(i64),
    /// An unsigned integer.
    U64(u64),
    /// A float, any bits.
    F64(f64),
    /// A string (also a unit enum variant).
    String(String),
    /// A list (also a tuple).
    Seq(Vec<Value>),
    /// A map or struct, entries in order (an enum variant with data is a one-entry map).
    Map(Vec<(String, Value)>),
}

/// Why a value does not serialize or decode: the keys of the value at fault and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    /// Keys from the top, innermost first (reversed by [`loc`](Self::loc)).
    keys: Vec<Key>,
    /// The fault is the innermost key itself (an unknown field), not its value.
    at_key: bool,
    /// The fault is the key of the one entry of the value, read as an enum's variant.
    variant: Option<String>,
    message: String,
}

impl Error {
    /// The keys of the value at fault, from the top of the decoded value.
    pub fn loc(&self) -> Vec<Key> {
        self.keys.iter().rev().cloned().collect()
    }

    /// Whether the innermost key is itself at fault (an unknown field) rather than its value.
    pub fn at_key(&self) -> bool {
        self.at_key
    }

    /// The key of the one entry of the value at fault, when it is that key that is wrong (an
    /// unknown enum variant written as a table).
    pub fn variant(&self) -> Option<&str> {
        self.variant.as_deref()
    }

    /// What is wrong, without the location.
    pub fn message(&self) -> &str {
        &self.message
    }

    fn under(mut self, key: Key) -> Self {
        self.keys.push(key);
        self
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

impl de::Error for Error {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Self { keys: Vec::new(), at_key: false, variant: None, message: msg.to_string() }
    }

    fn invalid_type(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        // A missing value is `null` in the data it comes from (JSON, Python's `None`).
        match unexp {
            Unexpected::Unit => de::Error::custom(format_args!("invalid type: null, expected {exp}")),
            unexp => de::Error::custom(format_args!("invalid type: {unexp}, expected {exp}")),
        }
    }
}

impl ser::Error for Error {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        <Self as de::Error>::custom(msg)
    }
}

/// `value` as a tree.
pub fn to_value<T: Serialize + ?Sized>(value: &T) -> Result<Value, Error> {
    value.serialize(Serializer)
}

/// The `T` a tree holds; errors name the keys of the value at fault.
pub fn from_value<T: DeserializeOwned>(value: Value) -> Result<T, Error> {
    T::deserialize(value)
}

/// `value` as JSON (a non-finite float becomes `null`, as `serde_json` writes it).
pub fn to_json<T: Serialize + ?Sized>(value: &T) -> Result<serde_json::Value, Error> {
    to_value(value).map(Value::into_json)
}

/// The `T` a JSON value holds; errors name the keys of the value at fault.
pub fn from_json<T: DeserializeOwned>(value: &serde_json::Value) -> Result<T, Error> {
    from_value(Value::from_json(value))
}

impl Value {
    /// A JSON value as a tree (numbers as `serde_json` reads them: unsigned, signed, float).
    pub fn from_json(value: &serde_json::Value) -> Self {
        use serde_json::Value as J;
        match value {
            J::Null => Self::Null,
            J::Bool(b) => Self::Bool(*b),
            J::Number(n) => match (n.as_u64(), n.as_i64()) {
                (Some(u), _) => Self::U64(u),
                (_, Some(i)) => Self::I64(i),
                _ => Self::F64(n.as_f64().unwrap_or(f64::NAN)),
            },
            J::String(s) => Self::String(s.clone()),
            J::Array(items) => Self::Seq(items.iter().map(Self::from_json).collect()),
            J::Object(map) => Self::Map(map.iter().map(|(k, v)| (k.clone(), Self::from_json(v))).collect()),
        }
    }

    /// The tree as JSON: a non-finite float becomes `null`, as `serde_json` writes it.
    pub fn into_json(self) -> serde_json::Value {
        self.into_json_with(&|_| serde_json::Value::Null)
    }

    /// The tree as JSON, a non-finite float written by `non_finite`.
    pub fn into_json_with(self, non_finite: &dyn Fn(f64) -> serde_json::Value) -> serde_json::Value {
        use serde_json::Value as J;
        match self {
            Self::Null => J::Null,
            Self::Bool(b) => J::Bool(b),
            Self::I64(i) => J::from(i),
            Self::U64(u) => J::from(u),
            Self::F64(x) => serde_json::Number::from_f64(x).map_or_else(|| non_finite(x), J::Number),
            Self::String(s) => J::String(s),
            Self::Seq(items) => J::Array(items.into_iter().map(|v| v.into_json_with(non_finite)).collect()),
            Self::Map(entries) => {
                J::Object(entries.into_iter().map(|(k, v)| (k, v.into_json_with(non_finite))).collect())
            }
        }
    }

    /// The entry `key` of a map.
    pub fn get(&self, key: &str) -> Option<&Value> {
        match self {
            Self::Map(entries) => entries.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// Take out the entry `key` of a map.
    pub fn remove(&mut self, key: &str) -> Option<Value> {
        match self {
            Self::Map(entries) => entries.iter().position(|(k, _)| k == key).map(|i| entries.remove(i).1),
            _ => None,
        }
    }

    fn unexpected(&self) -> Unexpected<'_> {
        match self {
            Self::Null => Unexpected::Unit,
            Self::Bool(b) => Unexpected::Bool(*b),
            Self::I64(i) => Unexpected::Signed(*i),
            Self::U64(u) => Unexpected::Unsigned(*u),
            Self::F64(x) => Unexpected::Float(*x),
            Self::String(s) => Unexpected::Str(s),
            Self::Seq(_) => Unexpected::Seq,
            Self::Map(_) => Unexpected::Map,
        }
    }
}

/// Written as the data it holds (`Null` as none, which a TOML table leaves out).
impl Serialize for Value {
    fn serialize<S: ser::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use ser::SerializeMap as _;
        match self {
            Self::Null => s.serialize_none(),
            Self::Bool(b) => s.serialize_bool(*b),
            Self::I64(i) => s.serialize_i64(*i),
            Self::U64(u) => s.serialize_u64(*u),
            Self::F64(x) => s.serialize_f64(*x),
            Self::String(text) => s.serialize_str(text),
            Self::Seq(items) => s.collect_seq(items),
            Self::Map(entries) => {
                let mut map = s.serialize_map(Some(entries.len()))?;
                for (k, v) in entries {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// The one serializer.

struct Serializer;

/// The items of a list being serialized.
struct SeqBuilder(Vec<Value>);

/// The entries of a map being serialized (and the key waiting for its value).
struct MapBuilder {
    entries: Vec<(String, Value)>,
    key: Option<String>,
}

/// An enum variant's data being serialized, to be wrapped as `{variant: data}`.
struct VariantBuilder<B> {
    variant: &'static str,
    inner: B,
}

fn variant(name: &'static str, value: Value) -> Value {
    Value::Map(vec![(name.to_string(), value)])
}

/// A map key as a string: strings as they are, numbers and flags as text (as JSON keys).
fn key_text(key: Value) -> Result<String, Error> {
    match key {
        Value::String(s) => Ok(s),
        Value::Bool(b) => Ok(b.to_string()),
        Value::I64(i) => Ok(i.to_string()),
        Value::U64(u) => Ok(u.to_string()),
        Value::F64(x) if x.is_finite() => Ok(x.to_string()),
        _ => Err(ser::Error::custom("a map key must be a string or a number")),
    }
}

impl ser::Serializer for Serializer {
    type Ok = Value;
    type Error = Error;
    type SerializeSeq = SeqBuilder;
    type SerializeTuple = SeqBuilder;
    type SerializeTupleStruct = SeqBuilder;
    type SerializeTupleVariant = VariantBuilder<SeqBuilder>;
    type SerializeMap = MapBuilder;
    type SerializeStruct = MapBuilder;
    type SerializeStructVariant = VariantBuilder<MapBuilder>;

    fn serialize_bool(self, v: bool) -> Result<Value, Error> {
        Ok(Value::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<Value, Error> {
        Ok(Value::I64(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<Value, Error> {
        Ok(Value::I64(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<Value, Error> {
        Ok(Value::I64(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<Value, Error> {
        Ok(Value::I64(v))
    }
    fn serialize_u8(self, v: u8) -> Result<Value, Error> {
        Ok(Value::U64(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<Value, Error> {
        Ok(Value::U64(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<Value, Error> {
        Ok(Value::U64(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<Value, Error> {
        Ok(Value::U64(v))
    }
    fn serialize_f32(self, v: f32) -> Result<Value, Error> {
        Ok(Value::F64(v.into()))
    }
    fn serialize_f64(self, v: f64) -> Result<Value, Error> {
        Ok(Value::F64(v))
    }
    fn serialize_char(self, v: char) -> Result<Value, Error> {
        Ok(Value::String(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Value, Error> {
        Ok(Value::String(v.to_string()))
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<Value, Error> {
        Ok(Value::Seq(v.iter().map(|b| Value::U64((*b).into())).collect()))
    }
    fn serialize_none(self) -> Result<Value, Error> {
        Ok(Value::Null)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<Value, Error> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<Value, Error> {
        Ok(Value::Null)
    }
    fn serialize_unit_struct(self, _name: &'static str) -> Result<Value, Error> {
        Ok(Value::Null)
    }
    fn serialize_unit_variant(self, _name: &'static str, _index: u32, variant: &'static str) -> Result<Value, Error> {
        Ok(Value::String(variant.to_string()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _name: &'static str, value: &T) -> Result<Value, Error> {
        value.serialize(self)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _name: &'static str,
        _index: u32,
        name: &'static str,
        value: &T,
    ) -> Result<Value, Error> {
        Ok(variant(name, value.serialize(self)?))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<SeqBuilder, Error> {
        Ok(SeqBuilder(Vec::with_capacity(len.unwrap_or(0))))
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqBuilder, Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_struct(self, _name: &'static str, len: usize) -> Result<SeqBuilder, Error> {
        self.serialize_seq(Some(len))
    }
    fn serialize_tuple_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<VariantBuilder<SeqBuilder>, Error> {
        Ok(VariantBuilder { variant, inner: self.serialize_seq(Some(len))? })
    }
    fn serialize_map(self, len: Option<usize>) -> Result<MapBuilder, Error> {
        Ok(MapBuilder { entries: Vec::with_capacity(len.unwrap_or(0)), key: None })
    }
    fn serialize_struct(self, _name: &'static str, len: usize) -> Result<MapBuilder, Error> {
        self.serialize_map(Some(len))
    }
    fn serialize_struct_variant(
        self,
        _name: &'static str,
        _index: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<VariantBuilder<MapBuilder>, Error> {
        Ok(VariantBuilder { variant, inner: self.serialize_map(Some(len))? })
    }
}

impl ser::SerializeSeq for SeqBuilder {
    type Ok = Value;
    type Error = Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Error> {
        self.0.push(value.serialize(Serializer)?);
        Ok(())
    }
    fn end(self) -> Result<Value, Error> {
        Ok(Value::Seq(self.0))
    }
}

impl ser::SerializeTuple for SeqBuilder {
    type Ok = Value;
    type Error = Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Error> {
        ser::SerializeSeq::serialize_element(self, value)
    }
    fn end(self) -> Result<Value, Error> {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeTupleStruct for SeqBuilder {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Error> {
        ser::SerializeSeq::serialize_element(self, value)
    }
    fn end(self) -> Result<Value, Error> {
        ser::SerializeSeq::end(self)
    }
}

impl ser::SerializeTupleVariant for VariantBuilder<SeqBuilder> {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Error> {
        ser::SerializeSeq::serialize_element(&mut self.inner, value)
    }
    fn end(self) -> Result<Value, Error> {
        Ok(variant(self.variant, ser::SerializeSeq::end(self.inner)?))
    }
}

impl ser::SerializeMap for MapBuilder {
    type Ok = Value;
    type Error = Error;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), Error> {
        self.key = Some(key_text(key.serialize(Serializer)?)?);
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), Error> {
        let key = self.key.take().ok_or_else(|| ser::Error::custom("a map value without its key"))?;
        self.entries.push((key, value.serialize(Serializer)?));
        Ok(())
    }
    fn end(self) -> Result<Value, Error> {
        Ok(Value::Map(self.entries))
    }
}

impl ser::SerializeStruct for MapBuilder {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Error> {
        self.entries.push((key.to_string(), value.serialize(Serializer)?));
        Ok(())
    }
    fn end(self) -> Result<Value, Error> {
        Ok(Value::Map(self.entries))
    }
}

impl ser::SerializeStructVariant for VariantBuilder<MapBuilder> {
    type Ok = Value;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, value: &T) -> Result<(), Error> {
        ser::SerializeStruct::serialize_field(&mut self.inner, key, value)
    }
    fn end(self) -> Result<Value, Error> {
        Ok(variant(self.variant, ser::SerializeStruct::end(self.inner)?))
    }
}

// ---------------------------------------------------------------------------------------
// The one deserializer: the tree itself.

/// A list's items, decoded in order; an error names the item's index.
struct SeqReader {
    items: std::vec::IntoIter<Value>,
    index: usize,
}

/// A map's entries, decoded in order; an error names the entry's key.
struct MapReader {
    entries: std::vec::IntoIter<(String, Value)>,
    value: Option<(String, Value)>,
}

/// An enum's variant and its data (none for a unit variant written as a string).
struct EnumReader {
    variant: String,
    value: Option<Value>,
}

/// What a list or map with entries left over was expected to hold (serde's own wording).
struct ExpectedIn(usize, &'static str);

impl de::Expected for ExpectedIn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            1 => write!(f, "1 element in {}", self.1),
            n => write!(f, "{n} elements in {}", self.1),
        }
    }
}

fn visit_seq<'de, V: Visitor<'de>>(items: Vec<Value>, visitor: V) -> Result<V::Value, Error> {
    let len = items.len();
    let mut reader = SeqReader { items: items.into_iter(), index: 0 };
    let out = visitor.visit_seq(&mut reader)?;
    match reader.items.len() {
        0 => Ok(out),
        left => Err(de::Error::invalid_length(len, &ExpectedIn(len - left, "sequence"))),
    }
}

fn visit_map<'de, V: Visitor<'de>>(entries: Vec<(String, Value)>, visitor: V) -> Result<V::Value, Error> {
    let len = entries.len();
    let mut reader = MapReader { entries: entries.into_iter(), value: None };
    let out = visitor.visit_map(&mut reader)?;
    match reader.entries.len() {
        0 => Ok(out),
        left => Err(de::Error::invalid_length(len, &ExpectedIn(len - left, "map"))),
    }
}

impl<'de> de::Deserializer<'de> for Value {
    type Error = Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        match self {
            Self::Null => visitor.visit_unit(),
            Self::Bool(b) => visitor.visit_bool(b),
            Self::I64(i) => visitor.visit_i64(i),
            Self::U64(u) => visitor.visit_u64(u),
            Self::F64(x) => visitor.visit_f64(x),
            Self::String(s) => visitor.visit_string(s),
            Self::Seq(items) => visit_seq(items, visitor),
            Self::Map(entries) => visit_map(entries, visitor),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        match self {
            Self::Null => visitor.visit_none(),
            value => visitor.visit_some(value),
        }
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(self, _name: &'static str, visitor: V) -> Result<V::Value, Error> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Error> {
        match self {
            Self::String(variant) => visitor.visit_enum(EnumReader { variant, value: None }),
            Self::Map(mut entries) if entries.len() == 1 => {
                let (variant, value) = entries.pop().expect("one entry");
                visitor.visit_enum(EnumReader { variant, value: Some(value) })
            }
            Self::Map(_) => Err(de::Error::invalid_value(Unexpected::Map, &"map with a single key")),
            other => Err(de::Error::invalid_type(other.unexpected(), &"string or map")),
        }
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Error> {
        visitor.visit_unit()
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf unit
        unit_struct seq tuple tuple_struct map struct identifier
    }
}

impl<'de> IntoDeserializer<'de, Error> for Value {
    type Deserializer = Self;
    fn into_deserializer(self) -> Self {
        self
    }
}

impl<'de> de::SeqAccess<'de> for SeqReader {
    type Error = Error;
    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>, Error> {
        let Some(item) = self.items.next() else { return Ok(None) };
        let index = self.index;
        self.index += 1;
        seed.deserialize(item).map(Some).map_err(|e| e.under(Key::Index(index)))
    }
    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

impl<'de> de::MapAccess<'de> for MapReader {
    type Error = Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(&mut self, seed: K) -> Result<Option<K::Value>, Error> {
        let Some((key, value)) = self.entries.next() else { return Ok(None) };
        let read = seed.deserialize(key.as_str().into_deserializer()).map_err(|e: Error| {
            let e = Error { at_key: e.keys.is_empty(), ..e };
            e.under(Key::Field(key.clone()))
        });
        self.value = Some((key, value));
        read.map(Some)
    }
    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, Error> {
        let (key, value) = self.value.take().ok_or_else(|| de::Error::custom("a map value without its key"))?;
        seed.deserialize(value).map_err(|e| e.under(Key::Field(key)))
    }
    fn size_hint(&self) -> Option<usize> {
        Some(self.entries.len())
    }
}

impl<'de> de::EnumAccess<'de> for EnumReader {
    type Error = Error;
    type Variant = Self;
    fn variant_seed<V: DeserializeSeed<'de>>(self, seed: V) -> Result<(V::Value, Self), Error> {
        let read =
            seed.deserialize(self.variant.as_str().into_deserializer()).map_err(|e: Error| match self.value {
                // Written as a table: the fault is its key.
                Some(_) => Error { variant: Some(self.variant.clone()), ..e },
                None => e,
            })?;
        Ok((read, self))
    }
}

impl<'de> de::VariantAccess<'de> for EnumReader {
    type Error = Error;

    fn unit_variant(self) -> Result<(), Error> {
        match self.value {
            None | Some(Value::Null) => Ok(()),
            Some(other) => Err(de::Error::invalid_type(other.unexpected(), &"unit variant")),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, Error> {
        match self.value {
            Some(value) => seed.deserialize(value).map_err(|e| e.under(Key::Field(self.variant))),
            None => Err(de::Error::invalid_type(Unexpected::UnitVariant, &"newtype variant")),
        }
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value, Error> {
        match self.value {
            Some(Value::Seq(items)) => visit_seq(items, visitor).map_err(|e| e.under(Key::Field(self.variant))),
            Some(other) => Err(de::Error::invalid_type(other.unexpected(), &"tuple variant")),
            None => Err(de::Error::invalid_type(Unexpected::UnitVariant, &"tuple variant")),
        }
    }

    fn struct_variant<V: Visitor<'de>>(self, _fields: &'static [&'static str], visitor: V) -> Result<V::Value, Error> {
        match self.value {
            Some(Value::Map(entries)) => visit_map(entries, visitor).map_err(|e| e.under(Key::Field(self.variant))),
            Some(other) => Err(de::Error::invalid_type(other.unexpected(), &"struct variant")),
            None => Err(de::Error::invalid_type(Unexpected::UnitVariant, &"struct variant")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::{Deserialize, Serialize};

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        x: f64,
        at: When,
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum When {
        Stop,
        Time(f64),
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Outer {
        name: String,
        items: Vec<Inner>,
        limit: Option<u32>,
        pair: [f64; 2],
    }

    fn sample() -> Outer {
        Outer {
            name: "a".into(),
            items: vec![Inner { x: f64::NAN, at: When::Stop }, Inner { x: -0.0, at: When::Time(0.5) }],
            limit: None,
            pair: [1.0, f64::INFINITY],
        }
    }

    #[test]
    fn a_value_round_trips_with_its_field_order_and_every_float() {
        let value = to_value(&sample()).unwrap();
        let Value::Map(entries) = &value else { panic!("a struct is a map") };
        let keys: Vec<&str> = entries.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["name", "items", "limit", "pair"]);
        assert_eq!(
            value.get("items").and_then(|i| match i {
                Value::Seq(items) => items[1].get("at").cloned(),
                _ => None,
            }),
            Some(Value::Map(vec![("time".into(), Value::F64(0.5))]))
        );
        let back: Outer = from_value(value).unwrap();
        assert!(back.items[0].x.is_nan() && back.items[1].x.to_bits() == (-0.0f64).to_bits());
        assert_eq!((back.pair[1], back.limit, &back.name), (f64::INFINITY, None, &sample().name));
    }

    #[test]
    fn an_error_names_the_keys_of_the_value_at_fault() {
        let mut value = to_value(&sample()).unwrap();
        let Value::Map(entries) = &mut value else { unreachable!() };
        let Value::Seq(items) = &mut entries[1].1 else { unreachable!() };
        items[1] =
            Value::Map(vec![("x".into(), Value::F64(1.0)), ("at".into(), variant("time", Value::String("x".into())))]);
        let e = from_value::<Outer>(value.clone()).unwrap_err();
        let field = |k: &str| Key::Field(k.into());
        assert_eq!(e.loc(), vec![field("items"), Key::Index(1), field("at"), field("time")]);
        assert_eq!(e.message(), "invalid type: string \"x\", expected f64");
        assert!(!e.at_key());
        let Value::Map(entries) = &mut value else { unreachable!() };
        let Value::Seq(items) = &mut entries[1].1 else { unreachable!() };
        items[0] = Value::Map(vec![("y".into(), Value::Null)]);
        let e = from_value::<Outer>(value).unwrap_err();
        assert_eq!(e.loc(), vec![field("items"), Key::Index(0), field("y")]);
        assert!(e.at_key() && e.message().starts_with("unknown field `y`"), "{e}");
        let e = from_value::<f64>(Value::Null).unwrap_err();
        assert_eq!((e.loc(), e.message()), (vec![], "invalid type: null, expected f64"));
        // A fixed-length list refuses extra items.
        let e = from_value::<[f64; 2]>(Value::Seq(vec![Value::F64(1.0); 3])).unwrap_err();
        assert_eq!(e.message(), "invalid length 3, expected 2 elements in sequence");
        // An unknown variant written as a table: the fault is its key.
        let e = from_value::<When>(variant("later", Value::F64(1.0))).unwrap_err();
        assert_eq!((e.loc(), e.variant()), (vec![], Some("later")));
    }

    #[test]
    fn json_conversion_matches_serde_json() {
        // A non-finite float is `null` in JSON, as `serde_json` writes it.
        assert_eq!(to_json(&sample()).unwrap(), serde_json::to_value(sample()).unwrap());
        let s = Outer { items: vec![Inner { x: 1.5, at: When::Time(2.0) }], pair: [1.0, -2.5], ..sample() };
        let mut expected = serde_json::to_value(&s).unwrap();
        assert_eq!(to_json(&s).unwrap(), expected);
        expected["limit"] = serde_json::json!(3);
        let back: Outer = from_json(&expected).unwrap();
        assert_eq!(back.limit, Some(3));
    }
}
