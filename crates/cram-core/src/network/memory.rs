//! The sparse cell memory: flat per-cell storage plus an open-addressing hash table.
//!
//! A cell is identified by its key `(layer, k_1, …, k_d)` (the layer and the integer cell
//! coordinates in that layer) and exists once it has been touched. Cell `id` (a `u32`) is its
//! index in the flat storage:
//! - `layers[id]`, the layer;
//! - `coords[id·d .. (id+1)·d]`, the integer coordinates (`i64`);
//! - `weights[id·outputs ..]`, one weight per output;
//! - `centres[id·state_dim ..]`, the RBF centre.
//!
//! The full key is stored, so a lookup is exact: two keys with the same hash are still two
//! cells. The table is linear probing over a power-of-two number of `u64` slots, kept at a
//! load factor ≤ 1/2; a slot holds `(hash >> 32) << 32 | id` (the high hash half as a tag that
//! rejects most non-matching probes without touching the key), or `u64::MAX` when empty. The
//! probe starts at `hash & (slots − 1)`. The hash is [`Cram::key_hash`](super::Cram::key_hash),
//! fixed and documented, so cell ids, table layout and saved files do not depend on the process
//! or the release.

use super::NetworkError;

const EMPTY: u64 = u64::MAX;
const MIN_SLOTS: usize = 16;

/// Seed of [`Cram::key_hash`](super::Cram::key_hash): the first 64 bits of the fractional part of π.
pub const HASH_SEED: u64 = 0x243F_6A88_85A3_08D3;
/// Per-word multiplier of [`Cram::key_hash`](super::Cram::key_hash): 2^64 / φ (the golden ratio), odd.
pub const HASH_MUL: u64 = 0x9E37_79B9_7F4A_7C15;
/// First multiplier of the splitmix64 finaliser used by [`Cram::key_hash`](super::Cram::key_hash).
pub const MIX_MUL_1: u64 = 0xBF58_476D_1CE4_E5B9;
/// Second multiplier of the splitmix64 finaliser used by [`Cram::key_hash`](super::Cram::key_hash).
pub const MIX_MUL_2: u64 = 0x94D0_49BB_1331_11EB;

/// The fixed 64-bit hash of a cell key. All arithmetic is wrapping on `u64`:
///
/// ```text
/// h = (HASH_SEED ^ layer) * HASH_MUL
/// for each coordinate c (as the u64 of its two's complement):
///     h = (rotl(h, 26) ^ c) * HASH_MUL
/// h ^= h >> 30;  h *= MIX_MUL_1      // splitmix64 finaliser
/// h ^= h >> 27;  h *= MIX_MUL_2
/// h ^= h >> 31
/// ```
///
/// with `HASH_SEED = 0x243F6A8885A308D3`, `HASH_MUL = 0x9E3779B97F4A7C15`,
/// `MIX_MUL_1 = 0xBF58476D1CE4E5B9`, `MIX_MUL_2 = 0x94D049BB133111EB`. It never depends on
/// the process (no `RandomState`), so it is part of the stable format; golden tests pin it.
#[inline]
pub fn key_hash(layer: usize, coords: &[i64]) -> u64 {
    let mut h = (HASH_SEED ^ layer as u64).wrapping_mul(HASH_MUL);
    for &c in coords {
        h = (h.rotate_left(26) ^ c as u64).wrapping_mul(HASH_MUL);
    }
    h ^= h >> 30;
    h = h.wrapping_mul(MIX_MUL_1);
    h ^= h >> 27;
    h = h.wrapping_mul(MIX_MUL_2);
    h ^ (h >> 31)
}

/// Number of table slots that holds `cells` cells at load factor ≤ 1/2.
fn slots_for(cells: usize) -> usize {
    cells.saturating_mul(2).next_power_of_two().max(MIN_SLOTS)
}

/// Result of a table probe.
enum Probe {
    Found(u32),
    Vacant(usize),
}

/// Flat cell storage and its hash index.
pub(crate) struct Memory {
    /// Unique among the memories of the process (a clone or reload gets a new one), so that a
    /// site can tell that the cells it remembers are cells of this memory.
    token: u64,
    /// Centre moves so far (cells are only ever added, and only a move changes a stored
    /// centre), so that a site's copy of its active centres is known to be current.
    centre_moves: u64,
    index_dim: usize,
    state_dim: usize,
    outputs: usize,
    max_cells: usize,
    layers: Vec<u32>,
    coords: Vec<i64>,
    pub(crate) weights: Vec<f64>,
    pub(crate) centres: Vec<f64>,
    slots: Vec<u64>,
}

impl Clone for Memory {
    /// A copy with its own token: a site evaluated on the original re-checks its cells on the copy.
    fn clone(&self) -> Self {
        Self {
            token: super::fresh_id(),
            centre_moves: self.centre_moves,
            index_dim: self.index_dim,
            state_dim: self.state_dim,
            outputs: self.outputs,
            max_cells: self.max_cells,
            layers: self.layers.clone(),
            coords: self.coords.clone(),
            weights: self.weights.clone(),
            centres: self.centres.clone(),
            slots: self.slots.clone(),
        }
    }
}

impl PartialEq for Memory {
    /// Same cells with the same keys, weights and centres, in the same order. The table layout
    /// is derived from these and not compared.
    fn eq(&self, other: &Self) -> bool {
        self.index_dim == other.index_dim
            && self.state_dim == other.state_dim
            && self.outputs == other.outputs
            && self.layers == other.layers
            && self.coords == other.coords
            && self.weights == other.weights
            && self.centres == other.centres
    }
}

impl Memory {
    /// An empty memory with room for `reserve` cells allocated up front.
    pub(crate) fn new(index_dim: usize, state_dim: usize, outputs: usize, max_cells: usize, reserve: usize) -> Self {
        Self {
            token: super::fresh_id(),
            centre_moves: 0,
            index_dim,
            state_dim,
            outputs,
            max_cells,
            layers: Vec::with_capacity(reserve),
            coords: Vec::with_capacity(reserve * index_dim),
            weights: Vec::with_capacity(reserve * outputs),
            centres: Vec::with_capacity(reserve * state_dim),
            slots: vec![EMPTY; slots_for(reserve)],
        }
    }

    /// Number of stored cells.
    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.layers.len()
    }

    /// The stored layers of all cells.
    pub(crate) fn layers(&self) -> &[u32] {
        &self.layers
    }

    /// The stored coordinates of all cells, `index_dim` per cell.
    pub(crate) fn all_coords(&self) -> &[i64] {
        &self.coords
    }

    /// Layer of cell `id`.
    #[inline]
    pub(crate) fn layer(&self, id: u32) -> usize {
        self.layers[id as usize] as usize
    }

    /// Integer coordinates of cell `id`.
    #[inline]
    pub(crate) fn coords(&self, id: u32) -> &[i64] {
        let d = self.index_dim;
        &self.coords[id as usize * d..][..d]
    }

    /// Weights of cell `id`.
    #[inline]
    pub(crate) fn weights(&self, id: u32) -> &[f64] {
        let o = self.outputs;
        &self.weights[id as usize * o..][..o]
    }

    /// All weights as one `[f64; O]` per cell (`O` must be `outputs`).
    #[inline]
    pub(crate) fn weights_n<const O: usize>(&self) -> &[[f64; O]] {
        debug_assert_eq!(O, self.outputs);
        self.weights.as_chunks::<O>().0
    }

    /// All weights as one `[f64; O]` per cell, mutable (`O` must be `outputs`).
    #[inline]
    pub(crate) fn weights_n_mut<const O: usize>(&mut self) -> &mut [[f64; O]] {
        debug_assert_eq!(O, self.outputs);
        self.weights.as_chunks_mut::<O>().0
    }

    /// Weights of cell `id`, mutable.
    #[inline]
    pub(crate) fn weights_mut(&mut self, id: u32) -> &mut [f64] {
        let o = self.outputs;
        &mut self.weights[id as usize * o..][..o]
    }

    /// RBF centre of cell `id`.
    #[inline]
    pub(crate) fn centre(&self, id: u32) -> &[f64] {
        let n = self.state_dim;
        &self.centres[id as usize * n..][..n]
    }

    /// This memory's identity (see the field).
    #[inline]
    pub(crate) fn token(&self) -> u64 {
        self.token
    }

    /// Centre moves so far: a stored centre differs from what it was when this last had the
    /// same value only if it was created since.
    #[inline]
    pub(crate) fn centre_moves(&self) -> u64 {
        self.centre_moves
    }

    /// RBF centre of cell `id`, mutable (counts as a centre move).
    #[inline]
    pub(crate) fn centre_mut(&mut self, id: u32) -> &mut [f64] {
        self.centre_moves += 1;
        let n = self.state_dim;
        &mut self.centres[id as usize * n..][..n]
    }

    /// Whether `id` is a stored cell with key `(layer, coords)`. Safe for any `id`.
    #[inline]
    pub(crate) fn is_key(&self, id: u32, layer: usize, coords: &[i64]) -> bool {
        let i = id as usize;
        // An explicit loop: slice `==` calls `memcmp`, which costs more than the compare.
        i < self.len()
            && self.layers[i] as usize == layer
            && self.coords(id).iter().zip(coords).fold(true, |eq, (a, b)| eq & (a == b))
    }

    /// Whether `id` is a stored cell of layer `layer`. Safe for any `id`.
    #[inline]
    pub(crate) fn is_in_layer(&self, id: u32, layer: usize) -> bool {
        self.layers.get(id as usize).is_some_and(|&j| j as usize == layer)
    }

    #[inline]
    fn probe(&self, hash: u64, layer: usize, coords: &[i64]) -> Probe {
        let mask = self.slots.len() - 1;
        let tag = hash >> 32;
        let mut i = hash as usize & mask;
        loop {
            let slot = self.slots[i];
            if slot == EMPTY {
                return Probe::Vacant(i);
            }
            if slot >> 32 == tag {
                let id = slot as u32;
                if self.is_key(id, layer, coords) {
                    return Probe::Found(id);
                }
            }
            i = (i + 1) & mask;
        }
    }

    /// The id of the cell with key `(layer, coords)`, if stored.
    pub(crate) fn find(&self, layer: usize, coords: &[i64]) -> Option<u32> {
        match self.probe(key_hash(layer, coords), layer, coords) {
            Probe::Found(id) => Some(id),
            Probe::Vacant(_) => None,
        }
    }

    /// The id of the cell with key `(layer, coords)`, creating it (zero weights, centre
    /// `centre`) if absent. Returns `(id, created)`.
    pub(crate) fn find_or_insert(
        &mut self,
        layer: usize,
        coords: &[i64],
        centre: &[f64],
    ) -> Result<(u32, bool), NetworkError> {
        let hash = key_hash(layer, coords);
        match self.probe(hash, layer, coords) {
            Probe::Found(id) => Ok((id, false)),
            Probe::Vacant(slot) => self.insert_at(slot, hash, layer, coords, centre, None).map(|id| (id, true)),
        }
    }

    /// Append a cell whose key is known to be absent, `slot` being the vacant slot its probe
    /// ended on. `weights = None` means zero weights.
    fn insert_at(
        &mut self,
        mut slot: usize,
        hash: u64,
        layer: usize,
        coords: &[i64],
        centre: &[f64],
        weights: Option<&[f64]>,
    ) -> Result<u32, NetworkError> {
        let n = self.len();
        if n >= self.max_cells {
            return Err(NetworkError::MemoryFull { max_cells: self.max_cells });
        }
        // Every allocation a new cell may need is made first and fallibly: a failed one (an
        // address-space limit) is an error, never an abort, and leaves the memory as it was.
        let oom = |_| NetworkError::OutOfMemory { cells: n };
        self.layers.try_reserve(1).map_err(oom)?;
        self.coords.try_reserve(self.index_dim).map_err(oom)?;
        self.weights.try_reserve(self.outputs).map_err(oom)?;
        self.centres.try_reserve(self.state_dim).map_err(oom)?;
        if (n + 1) * 2 > self.slots.len() {
            self.grow().map_err(oom)?;
            slot = match self.probe(hash, layer, coords) {
                Probe::Vacant(s) => s,
                Probe::Found(_) => unreachable!("key absent before growing"),
            };
        }
        let id = n as u32;
        self.slots[slot] = (hash >> 32) << 32 | u64::from(id);
        self.layers.push(layer as u32);
        self.coords.extend_from_slice(coords);
        match weights {
            Some(w) => self.weights.extend_from_slice(w),
            None => self.weights.resize(self.weights.len() + self.outputs, 0.0),
        }
        self.centres.extend_from_slice(centre);
        Ok(id)
    }

    /// Double the table and re-insert every cell (allocates; only called when a cell is created).
    fn grow(&mut self) -> Result<(), std::collections::TryReserveError> {
        let len = self.slots.len() * 2;
        self.slots.try_reserve_exact(len - self.slots.len())?;
        self.slots.clear();
        self.slots.resize(len, EMPTY);
        let mask = len - 1;
        for id in 0..self.len() as u32 {
            let hash = key_hash(self.layer(id), self.coords(id));
            let mut i = hash as usize & mask;
            while self.slots[i] != EMPTY {
                i = (i + 1) & mask;
            }
            self.slots[i] = (hash >> 32) << 32 | u64::from(id);
        }
        Ok(())
    }

    /// Append a cell with given contents (used when rebuilding from serialized data).
    /// Rejects duplicate keys.
    pub(crate) fn push_cell(
        &mut self,
        layer: usize,
        coords: &[i64],
        weights: &[f64],
        centre: &[f64],
    ) -> Result<u32, String> {
        let hash = key_hash(layer, coords);
        match self.probe(hash, layer, coords) {
            Probe::Found(id) => Err(format!("duplicate cell key (layer {layer}, {coords:?}) at cell {id}")),
            Probe::Vacant(slot) => {
                self.insert_at(slot, hash, layer, coords, centre, Some(weights)).map_err(|e| e.to_string())
            }
        }
    }

    /// Allocated capacity, in cells, of the flat storage (the smallest over its vectors).
    pub(crate) fn capacity(&self) -> usize {
        let cap = |len: usize, stride: usize| len.checked_div(stride).unwrap_or(usize::MAX);
        self.layers
            .capacity()
            .min(cap(self.coords.capacity(), self.index_dim))
            .min(cap(self.weights.capacity(), self.outputs))
            .min(cap(self.centres.capacity(), self.state_dim))
    }

    /// Number of slots of the hash table.
    pub(crate) fn table_slots(&self) -> usize {
        self.slots.len()
    }
}
