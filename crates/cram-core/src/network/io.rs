//! Serialization of a [`Cram`] network: `serde` for embedding in checkpoints, and a
//! versioned, checksummed binary file format for [`Cram::save`] / [`Cram::load`].
//!
//! # What is stored
//! The configuration and, for every cell in creation order, its layer, integer coordinates,
//! weights and RBF centre (the fields `config`, `layers`, `coords`, `weights`, `centres`, the
//! last three flattened cell-major). The hash table is not stored: it is rebuilt on load, and
//! the lengths, layers, finiteness and uniqueness of the keys are validated. Cell ids, and so
//! the outputs, are reproduced exactly (bitwise, with a bit-exact format such as postcard).
//!
//! Note on JSON: `serde_json` without its `float_roundtrip` feature parses an `f64` only to
//! within an ulp (about 17 % of random values come back with a different last bit), so a
//! network embedded in a JSON checkpoint reloads with the same cells but not bitwise the same
//! weights unless that feature is enabled. Postcard and the file format below are exact.
//!
//! # File format, version 2
//! | bytes | content |
//! |---|---|
//! | 8 | magic `b"CRAMNET\0"` |
//! | 4 | format version, `u32` little-endian (`2`) |
//! | 8 | payload length `P`, `u64` little-endian |
//! | P | payload: the postcard encoding of the stored fields above |
//! | 4 | checksum: CRC-32C of the payload, `u32` little-endian |
//!
//! Version 1 differs only in its checksum: 8 bytes, FNV-1a 64 of the payload
//! (`h = 0xcbf29ce484222325`; for each byte `h = (h ^ byte) · 0x100000001b3`, wrapping);
//! such files still load (see [`crate::container`]). Decoding checks, in order, the magic, the version, the length (truncation or
//! trailing bytes), the checksum, then the payload's contents, and names the first problem in
//! a [`NetworkError::Format`].

use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::memory::Memory;
use super::{Cram, CramConfig, NetworkError};
use crate::container;

/// The file magic.
pub const MAGIC: [u8; 8] = *b"CRAMNET\0";
/// The file format version written by this build (it reads versions 1 to this one).
pub const FORMAT_VERSION: u32 = 2;
pub use crate::container::{fnv1a64, HEADER_LEN, TRAILER_LEN};

/// The stored fields, borrowed for serializing.
#[derive(Serialize)]
#[serde(rename = "Cram")]
struct RawRef<'a> {
    config: &'a CramConfig,
    layers: &'a [u32],
    coords: &'a [i64],
    weights: &'a [f64],
    centres: &'a [f64],
}

/// The stored fields, owned, as deserialized (then validated by [`Cram::from_raw`]).
#[derive(Deserialize)]
#[serde(rename = "Cram", deny_unknown_fields)]
struct Raw {
    config: CramConfig,
    layers: Vec<u32>,
    coords: Vec<i64>,
    weights: Vec<f64>,
    centres: Vec<f64>,
}

impl Cram {
    fn raw(&self) -> RawRef<'_> {
        RawRef {
            config: &self.config,
            layers: self.mem.layers(),
            coords: self.mem.all_coords(),
            weights: &self.mem.weights,
            centres: &self.mem.centres,
        }
    }

    /// Rebuild a network from stored fields, validating everything.
    fn from_raw(raw: Raw) -> Result<Self, NetworkError> {
        let Raw { config, layers, coords, weights, centres } = raw;
        config.validate()?;
        let n = layers.len();
        if n > config.max_cells {
            return Err(NetworkError::Format(format!("{n} cells stored but max_cells = {}", config.max_cells)));
        }
        let (d, o, s) = (config.index_dim, config.outputs, config.state_dim);
        for (field, len, stride) in
            [("coords", coords.len(), d), ("weights", weights.len(), o), ("centres", centres.len(), s)]
        {
            if len != n * stride {
                return Err(NetworkError::Dimension { field, expected: n * stride, actual: len });
            }
        }
        if let Some(j) = layers.iter().find(|&&j| j as usize >= config.layers) {
            return Err(NetworkError::Format(format!("cell layer {j} >= layers = {}", config.layers)));
        }
        if !weights.iter().all(|w| w.is_finite()) {
            return Err(NetworkError::Format("non-finite weight".into()));
        }
        if !centres.iter().all(|c| c.is_finite()) {
            return Err(NetworkError::Format("non-finite centre".into()));
        }
        let reserve = config.reserve_cells.max(n);
        let mut net = Cram::with_reserve(config, reserve)?;
        let mem: &mut Memory = &mut net.mem;
        for (id, &layer) in layers.iter().enumerate() {
            mem.push_cell(
                layer as usize,
                &coords[id * d..(id + 1) * d],
                &weights[id * o..(id + 1) * o],
                &centres[id * s..(id + 1) * s],
            )
            .map_err(NetworkError::Format)?;
        }
        Ok(net)
    }

    /// The network as a file image of the current version (see the [module docs](self)).
    pub fn to_bytes(&self) -> Vec<u8> {
        let payload = postcard::to_stdvec(&self.raw()).expect("postcard encoding into a Vec cannot fail");
        container::frame(&MAGIC, FORMAT_VERSION, &payload)
    }

    /// Decode a file image written by [`to_bytes`](Self::to_bytes). Any problem (bad magic,
    /// unsupported version, truncated or over-long data, checksum mismatch, invalid contents)
    /// is a [`NetworkError::Format`] naming it.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, NetworkError> {
        let (_, payload) = container::unframe("CRAM network", &MAGIC, FORMAT_VERSION, bytes)
            .map_err(|e| NetworkError::Format(e.to_string()))?;
        let raw: Raw =
            postcard::from_bytes(payload).map_err(|e| NetworkError::Format(format!("payload does not decode: {e}")))?;
        Cram::from_raw(raw).map_err(|e| match e {
            NetworkError::Format(m) => NetworkError::Format(format!("invalid network data: {m}")),
            e => NetworkError::Format(format!("invalid network data: {e}")),
        })
    }

    /// Write the network to `path` atomically ([`container::write_atomic`]): a crash leaves
    /// either the old file or the new one.
    pub fn save(&self, path: &Path) -> Result<(), NetworkError> {
        container::write_atomic(path, &self.to_bytes()).map_err(|e| NetworkError::Io(e.to_string()))
    }

    /// Read a network written by [`save`](Self::save) (or any [`to_bytes`](Self::to_bytes)
    /// image). I/O failures are [`NetworkError::Io`], bad contents [`NetworkError::Format`].
    pub fn load(path: &Path) -> Result<Self, NetworkError> {
        let bytes = container::read(path).map_err(|e| NetworkError::Io(format!("cannot read {e}")))?;
        Self::from_bytes(&bytes)
    }
}

impl Serialize for Cram {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.raw().serialize(serializer)
    }
}

impl<'de> Deserialize<'de> for Cram {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let raw = Raw::deserialize(deserializer)?;
        Cram::from_raw(raw).map_err(serde::de::Error::custom)
    }
}
