//! The CRAM network (CMAC-RBF Associative Memory, Section 4 of the paper, `SPEC.md` §2).
//!
//! # Structure
//! One CMAC of `L` layers (default 25) indexed by the *index* input `v` (`index_dim`
//! components; in the controllers `(θ_d, θ̇_d, θ̈_d)`). Layer `j` is displaced by an offset
//! vector ([`OffsetScheme`]); with
//!
//! ```text
//! s_i = v_i / cell_size_i + offset_{j,i},   k_i = floor(s_i),   h_i = s_i − k_i ∈ [0, 1)
//! ```
//!
//! the active cell of layer `j` is the one with integer coordinates `k = (k_1, …, k_d)`, and
//! `h` is the normalised position of `v` inside it. Each cell has
//! - the spline factor `f_j = Π_i h_i²(1 − h_i)²` (eq. 95, [`spline_factor`]);
//! - an RBF centre `c_j` over the *state* input `x` (`state_dim` components), giving the CRAM
//!   basis `F_j = f_j · exp(−‖x − c_j‖² / (2σ_s²))` (eq. 96), or `F_j = f_j` with
//!   [`BasisKind::Cmac`], or Albus's hypercube `F_j = 1` (so `F̄_j = 1 / L`) with
//!   [`BasisKind::Binary`];
//! - one weight per output (eq. 97).
//!
//! The output is `y_k = Σ_j F̄_j w_{j,k}` with the normalised basis `F̄_j = F_j / Σ_l F_l`.
//!
//! # Normalisation guard
//! `F̄` is finite, in `[0, 1]` and sums to 1 for every finite input. The RBF factor is computed
//! as `exp(−(d_j² − d_min²) / (2σ²))`, `d_min²` being the smallest squared distance among the
//! active cells with a nonzero spline factor (identical after normalisation; the nearest such
//! cell gets exactly 1, so a state far from every centre cannot underflow the sum). If the sum
//! is still zero or not a normal number, the spline-only normalisation `f_j / Σ f_l` is used;
//! if that is zero too (e.g. `h` exactly 0 in some input of every layer), the basis is uniform
//! `1 / L`.
//!
//! # Centres and evaluation sites
//! A cell's centre is set to the current state each time the cell is *entered* at an
//! evaluation [`Site`]: the site remembers the previous active cell of every layer, and a layer
//! whose active cell differs from it (or a fresh or [reset](Site::reset) site, or a new cell)
//! moves that cell's centre to `x`. Two sites over one memory — the controller's `Γ` indexed by
//! the desired trajectory and `Γ'` indexed by the actual state — keep separate histories.
//!
//! # Memory
//! Sparse: a cell exists once touched, keyed by `(layer, k)` in an open-addressing hash table
//! with a fixed, documented hash ([`Cram::key_hash`]); the per-evaluation cost is that of the
//! `L` active cells whatever the number of stored cells. See [`CramConfig::max_cells`] and
//! [`CramConfig::reserve_cells`] for the capacity limit and preallocation.
//!
//! # Files
//! [`Cram::save`] / [`Cram::load`] use a versioned, checksummed format (see [`io`]); `Cram` is
//! also `serde` (config, cell keys, weights and centres; the table is rebuilt on load).
//!
//! # Determinism
//! Everything is plain IEEE `f64` arithmetic in a fixed order (Rust never contracts `a·b + c`
//! into an FMA on its own), and the RBF's exponential is a portable polynomial rather than the
//! C library's `exp`, so a network gives the same bits on every platform and after a reload.
//! (In floating point `h` can round to exactly 1 for an `s` a hair below an integer; the
//! spline factor is 0 there, as at `h = 0`, so nothing depends on it.)
//!
//! # Cost
//! `evaluate` works on all layers at once in vectorizable loops (layers in blocks of 4): cell
//! coordinates and spline factors, a comparison with the site's previous coordinates (an
//! unchanged cell needs no hash lookup), the state distances, the exponentials and the
//! normalisation. Only layers that entered another cell touch the hash table. Nothing is
//! allocated unless a cell is created beyond [`CramConfig::reserve_cells`].
//!
//! The first step depends only on the index and the geometry (layers, offsets, cell sizes):
//! [`Cram::positions`] computes it once into a [`Positions`] that [`Cram::evaluate_at`] of
//! several networks of that geometry consume (bitwise the same as [`Cram::evaluate`]). The
//! positions also record which layers changed cell since their previous computation, so a
//! site evaluated at every computation needs no comparison of its own. On
//! x86-64 the vector loops also exist compiled for AVX2 and are chosen at run time; the
//! operations and their order are the same (no FMA), so are the bits.

mod basis;
mod config;
pub mod io;
mod memory;
mod predict;
mod weights;

pub use predict::Prediction;

use serde::{Deserialize, Serialize};

pub use basis::spline_factor;
pub use config::{
    BasisKind, CramConfig, LeakTarget, OffsetScheme, DEFAULT_LAYERS, DEFAULT_MAX_CELLS, DEFAULT_RESERVE_CELLS,
    DEFAULT_SIGMA, MAX_CELLS_LIMIT, MAX_LAYERS,
};
pub use memory::{HASH_MUL, HASH_SEED, MIX_MUL_1, MIX_MUL_2};

use basis::{blocked, changed, distances_blocked, gather_centres, normalise_cram, normalise_spline, padded, LANES};
use memory::Memory;
use weights::{output_into, update_cells};

/// Whether every component is finite: one branch-free pass (the inputs are checked at every
/// evaluation).
#[inline]
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// The "no cell" marker in a [`Site`]'s per-layer cell lists.
pub const NO_CELL: u32 = u32::MAX;

/// Largest accepted `|v_i / cell_size_i|` (2^40 cells from the origin): beyond it the position
/// inside a cell has fewer than 12 significant bits, so [`Cram::evaluate`] refuses the input
/// with [`NetworkError::OutOfRange`] rather than compute a meaningless basis.
pub const INDEX_LIMIT: f64 = (1u64 << 40) as f64;

/// Why a network could not be built, evaluated, saved or loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NetworkError {
    /// A configuration field is out of range.
    #[error("invalid network config `{field}`: {reason}")]
    Config {
        /// The offending field.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// An input slice (or a config vector, or a site) has the wrong length.
    #[error("`{field}` must have length {expected}, got {actual}")]
    Dimension {
        /// The offending input.
        field: &'static str,
        /// The length the network was built for.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// An input contains NaN or an infinity.
    #[error("`{field}` contains a non-finite value")]
    NonFinite {
        /// The offending input (`"index"` or `"state"`).
        field: &'static str,
    },
    /// An index input is finite but so far out that it is `> INDEX_LIMIT` cells from the origin.
    #[error("`{field}` component {component} = {value} is out of range (|value| must be <= {limit})")]
    OutOfRange {
        /// The offending input.
        field: &'static str,
        /// Which component.
        component: usize,
        /// Its value.
        value: f64,
        /// The largest accepted magnitude for this component (`INDEX_LIMIT · cell_size`).
        limit: f64,
    },
    /// Creating one more cell would exceed `max_cells`.
    #[error("CRAM memory full: max_cells = {max_cells} cells are stored")]
    MemoryFull {
        /// The configured capacity limit.
        max_cells: usize,
    },
    /// A saved network could not be decoded: bad magic, unsupported version, truncated,
    /// checksum mismatch, or inconsistent contents. The message says which.
    #[error("CRAM network format error: {0}")]
    Format(String),
    /// Reading or writing a network file failed.
    #[error("CRAM network I/O error: {0}")]
    Io(String),
}

/// One evaluation site over a [`Cram`] memory: the previous active cell of every layer (which
/// decides when a cell is *entered* and its centre moves), and the active cells and normalised
/// basis of the last evaluation (which [`Cram::output`] and [`Cram::update`] use). All buffers
/// are allocated at creation ([`Cram::new_site`]).
///
/// A site belongs to the network that made it (or a clone or reload of it taken before the
/// site's cells were created): used with another network it may select wrong cells or make
/// `output`/`update` panic on an out-of-range cell id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Site {
    /// Active cell per layer at the previous successful evaluation (`NO_CELL` = none).
    previous: Vec<u32>,
    /// Active cell per layer at the last evaluation.
    cells: Vec<u32>,
    /// Normalised basis `F̄_j` per layer at the last evaluation.
    basis: Vec<f64>,
    /// Cell coordinates (as `f64`, in the blocked layout of the offsets) of the `previous`
    /// cells, so that an unchanged cell is recognised without touching the memory.
    floors: Vec<f64>,
    /// Whether the last evaluation succeeded (otherwise output is zero and update a no-op).
    valid: bool,
    /// Where the last evaluation was, and a copy of its active centres.
    #[serde(skip)]
    cache: SiteCache,
}

/// What a site remembers of its last successful evaluation to do less at the next one: which
/// positions and memory it was on, and a copy of the active cells' centres in the [`blocked`]
/// layout over the state components (so that the distances of a block of layers are vertical
/// vector work). Derived, never saved, not part of the site's value.
#[derive(Debug, Clone, Default)]
struct SiteCache {
    /// The [`Positions`] (id, generation): at the next generation of the same positions, the
    /// layers that changed cell are known.
    positions: Option<(u64, u64)>,
    /// `(memory token, centre moves)` at the last successful evaluation, if any: then that
    /// evaluation's cells (which `previous` and `cells` hold) are cells of that memory in their
    /// layers, and `centres` holds their centres as they were at that many centre moves.
    memory: Option<(u64, u64)>,
    /// Centre component `k` of layer `j`'s cell at `blocked(j, k, state_dim)`, layers padded.
    centres: Vec<f64>,
}

impl PartialEq for SiteCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Site {
    fn new(layers: usize, index_dim: usize, state_dim: usize) -> Self {
        Self {
            previous: vec![NO_CELL; layers],
            cells: vec![NO_CELL; layers],
            basis: vec![0.0; layers],
            floors: vec![0.0; padded(layers) * index_dim],
            valid: false,
            cache: SiteCache { centres: vec![0.0; padded(layers) * state_dim], ..SiteCache::default() },
        }
    }

    /// The active cell of each layer at the last evaluation: `cells()[j]` is a cell of layer `j`.
    /// Meaningful only if [`is_valid`](Self::is_valid) (`NO_CELL` on a fresh site).
    pub fn cells(&self) -> &[u32] {
        &self.cells
    }

    /// The normalised basis `F̄_j` of each layer at the last evaluation (zeros before the first
    /// successful one).
    pub fn basis(&self) -> &[f64] {
        &self.basis
    }

    /// Whether the last evaluation succeeded, so that `cells` and `basis` are meaningful.
    pub fn is_valid(&self) -> bool {
        self.valid
    }

    /// Whether the last evaluation succeeded on the memory with this token: then `cells` are
    /// cells of that memory (the weight kernels index it without a check per cell).
    #[inline]
    fn evaluated_on(&self, memory_token: u64) -> bool {
        self.valid && self.cache.memory.is_some_and(|(token, _)| token == memory_token)
    }

    /// Forget the previous cells (e.g. at the start of a trial): at the next evaluation every
    /// active cell counts as entered and its centre moves to the state. The last evaluation's
    /// cells and basis stay usable for output and update.
    pub fn reset(&mut self) {
        self.previous.fill(NO_CELL);
        self.cache.positions = None;
        self.cache.memory = None;
    }
}

/// Per-call scratch buffers, allocated once. Not part of the network's value.
#[derive(Clone, Debug)]
struct Scratch {
    /// The positions of the index of the current [`Cram::evaluate`] call.
    own: Positions,
    /// Integer coordinates of the current layer's cell.
    coords: Vec<i64>,
    /// Per layer, 0 if the cell coordinates equal the site's previous ones.
    changed: Vec<u64>,
    /// Squared state distance per layer (padded layers: finite or +∞, never NaN, and times a
    /// zero spline factor in the basis); the normalisation's scratch after it.
    d2: Vec<f64>,
    /// The basis factors `F_j` before normalisation, per layer, padded.
    factors: Vec<f64>,
    /// Leak target per output.
    alpha: Vec<f64>,
    /// Output, then gradient, for `learn`.
    out: Vec<f64>,
}

/// The positions of one index input in every layer of a network: the cell coordinates and the
/// spline factors (step 1 of [`Cram::evaluate`]), computed by [`Cram::positions`] and consumed
/// by [`Cram::evaluate_at`].
///
/// They depend only on the index, the number of layers, the offset scheme and the cell sizes,
/// so networks that agree on these (the controller's Γ1, Γ2, Γ3, all indexed by
/// `(θ_d, θ̇_d, θ̈_d)`) can share one computation: `evaluate_at` with shared positions gives
/// bitwise the same result as `evaluate` with the index. A `Positions` remembers the geometry
/// it was computed for, and `evaluate_at` refuses positions of another geometry.
#[derive(Debug)]
pub struct Positions {
    /// Unique among all `Positions` of the process (a clone gets a new one), so a site can
    /// tell whether it was last evaluated at the previous generation of these positions.
    id: u64,
    /// Successful [`Cram::positions`] calls so far.
    generation: u64,
    /// Per layer (padded), 0 if its cell coordinates equal those of the previous generation;
    /// meaningful if `moved_valid`.
    moved: Vec<u64>,
    /// Whether the previous call succeeded too, with the same geometry, so `moved` holds.
    moved_valid: bool,
    /// The floors of the previous generation.
    previous_floors: Vec<f64>,
    layers: usize,
    offset_scheme: OffsetScheme,
    cell_sizes: Vec<f64>,
    /// `v_i / cell_size_i`.
    scaled: Vec<f64>,
    /// `floor(s)` per layer and input, in the blocked layout of the offsets.
    floors: Vec<f64>,
    /// Spline factor per layer (padded).
    spline: Vec<f64>,
    /// Whether the last [`Cram::positions`] call succeeded.
    valid: bool,
}

/// A process-wide unique id, for a new [`Positions`] or memory token.
fn fresh_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl Default for Positions {
    /// Empty and invalid, with no identity yet (id 0): it gets one when first computed for a
    /// geometry, so `std::mem::take` of a scratch `Positions` costs nothing.
    fn default() -> Self {
        Self {
            id: 0,
            generation: 0,
            moved: Vec::new(),
            moved_valid: false,
            previous_floors: Vec::new(),
            layers: 0,
            offset_scheme: OffsetScheme::default(),
            cell_sizes: Vec::new(),
            scaled: Vec::new(),
            floors: Vec::new(),
            spline: Vec::new(),
            valid: false,
        }
    }
}

impl Clone for Positions {
    /// A copy with its own identity: sites evaluated at the original do not count as
    /// evaluated at the copy.
    fn clone(&self) -> Self {
        Self {
            id: fresh_id(),
            generation: self.generation,
            moved: self.moved.clone(),
            moved_valid: false,
            previous_floors: self.previous_floors.clone(),
            layers: self.layers,
            offset_scheme: self.offset_scheme,
            cell_sizes: self.cell_sizes.clone(),
            scaled: self.scaled.clone(),
            floors: self.floors.clone(),
            spline: self.spline.clone(),
            valid: self.valid,
        }
    }
}

impl PartialEq for Positions {
    /// The same geometry and computed positions (identity and history aside).
    fn eq(&self, other: &Self) -> bool {
        self.layers == other.layers
            && self.offset_scheme == other.offset_scheme
            && self.cell_sizes == other.cell_sizes
            && self.scaled == other.scaled
            && self.floors == other.floors
            && self.spline == other.spline
            && self.valid == other.valid
    }
}

impl Positions {
    /// Whether the last computation succeeded.
    pub fn is_valid(&self) -> bool {
        self.valid
    }

    /// The spline factor `f_j` of each layer's active cell.
    pub fn spline(&self) -> &[f64] {
        &self.spline[..self.layers.min(self.spline.len())]
    }

    fn for_config(config: &CramConfig) -> Self {
        let lp = padded(config.layers);
        Self {
            id: fresh_id(),
            moved: vec![0; lp],
            previous_floors: vec![0.0; lp * config.index_dim],
            layers: config.layers,
            offset_scheme: config.offsets,
            cell_sizes: config.cell_sizes.clone(),
            scaled: vec![0.0; config.index_dim],
            floors: vec![0.0; lp * config.index_dim],
            spline: vec![0.0; lp],
            ..Self::default()
        }
    }

    fn fits(&self, config: &CramConfig) -> bool {
        // An element loop: slice `==` calls `memcmp`, which costs more than the six compares.
        self.layers == config.layers
            && self.offset_scheme == config.offsets
            && self.cell_sizes.len() == config.cell_sizes.len()
            && self.cell_sizes.iter().zip(&config.cell_sizes).fold(true, |eq, (a, b)| eq & (a == b))
    }
}

impl PartialEq for Scratch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The CRAM network: configuration, precomputed layer offsets and the sparse cell memory.
///
/// `PartialEq` compares the configuration and the stored cells (keys, weights, centres, in
/// creation order). `Serialize`/`Deserialize` write the configuration and the cells and
/// rebuild the hash table (see [`io`]).
#[derive(Clone, PartialEq)]
pub struct Cram {
    config: CramConfig,
    /// Layer offsets in a blocked layout, so that the work of a block of layers vectorizes:
    /// `offsets[blocked(j, i, d)] = offset_{j,i}`, layers padded to a multiple of the block
    /// size (padding offsets are 0).
    offsets: Vec<f64>,
    /// `1 / (2σ²)`.
    inv_two_sigma2: f64,
    /// Whether the RBF factor is on (CRAM basis and `state_dim > 0`).
    rbf: bool,
    mem: Memory,
    scratch: Scratch,
}

impl std::fmt::Debug for Cram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cram")
            .field("config", &self.config)
            .field("stored_cells", &self.mem.len())
            .field("weight_norm", &self.weight_norm())
            .finish_non_exhaustive()
    }
}

impl Cram {
    /// An empty network (no stored cells) with `reserve_cells` cells preallocated.
    pub fn new(config: CramConfig) -> Result<Self, NetworkError> {
        let reserve = config.reserve_cells;
        Self::with_reserve(config, reserve)
    }

    fn with_reserve(config: CramConfig, reserve: usize) -> Result<Self, NetworkError> {
        config.validate()?;
        let (l, d) = (config.layers, config.index_dim);
        let lp = padded(l);
        let mut offsets = vec![0.0; lp * d];
        for j in 0..l {
            for i in 0..d {
                offsets[blocked(j, i, d)] = config.offsets.offset(j, i, l);
            }
        }
        let mem = Memory::new(d, config.state_dim, config.outputs, config.max_cells, reserve);
        let scratch = Scratch {
            own: Positions::for_config(&config),
            coords: vec![0; d],
            changed: vec![0; lp],
            d2: vec![0.0; lp],
            factors: vec![0.0; lp],
            alpha: vec![0.0; config.outputs],
            out: vec![0.0; config.outputs],
        };
        Ok(Self {
            inv_two_sigma2: 1.0 / (2.0 * config.sigma * config.sigma),
            rbf: config.basis == BasisKind::Cram && config.state_dim > 0,
            offsets,
            mem,
            scratch,
            config,
        })
    }

    /// The configuration the network was built with.
    pub fn config(&self) -> &CramConfig {
        &self.config
    }

    /// A fresh evaluation site (no previous cells) for this network.
    pub fn new_site(&self) -> Site {
        Site::new(self.config.layers, self.config.index_dim, self.config.state_dim)
    }

    /// Buffers for the [`Positions`] of an index in this network (and in any network of the
    /// same geometry), allocated once.
    pub fn new_positions(&self) -> Positions {
        Positions::for_config(&self.config)
    }

    /// The offset of input `input` in layer `layer`, in units of a cell (precomputed from
    /// [`OffsetScheme::offset`]).
    ///
    /// # Panics
    /// If `layer >= layers` or `input >= index_dim`.
    pub fn offset(&self, layer: usize, input: usize) -> f64 {
        assert!(layer < self.config.layers && input < self.config.index_dim, "layer or input out of range");
        self.offsets[blocked(layer, input, self.config.index_dim)]
    }

    /// The checks `evaluate` and `evaluate_at` share: the state's length and finiteness, and a
    /// site of this network's shape.
    fn check_site_and_state(&self, site: &Site, state: &[f64]) -> Result<(), NetworkError> {
        let (l, d, n) = (self.config.layers, self.config.index_dim, self.config.state_dim);
        if state.len() != n {
            return Err(NetworkError::Dimension { field: "state", expected: n, actual: state.len() });
        }
        for (len, expected) in
            [(site.previous.len(), l), (site.cells.len(), l), (site.basis.len(), l), (site.floors.len(), padded(l) * d)]
        {
            if len != expected {
                return Err(NetworkError::Dimension { field: "site", expected, actual: len });
            }
        }
        if !all_finite(state) {
            return Err(NetworkError::NonFinite { field: "state" });
        }
        Ok(())
    }

    /// Find (or create) the active cell of every layer for `index`, move the centres of the
    /// cells entered at this site to `state`, and write the cells and the normalised basis into
    /// `site`.
    ///
    /// Errors, with nothing changed: wrong `index`/`state`/`site` length
    /// ([`NetworkError::Dimension`]), NaN or infinite input ([`NetworkError::NonFinite`]), an
    /// index component more than [`INDEX_LIMIT`] cells from the origin
    /// ([`NetworkError::OutOfRange`]). [`NetworkError::MemoryFull`] is raised when a new cell
    /// is needed and `max_cells` are stored; cells created and centres moved in the layers
    /// before stay so, and the site is left invalid (output zero, update a no-op) with its
    /// history unchanged.
    ///
    /// No allocation once the active cells exist (creating a cell beyond `reserve_cells` may).
    pub fn evaluate(&mut self, site: &mut Site, index: &[f64], state: &[f64]) -> Result<(), NetworkError> {
        let d = self.config.index_dim;
        if index.len() != d {
            return Err(NetworkError::Dimension { field: "index", expected: d, actual: index.len() });
        }
        self.check_site_and_state(site, state)?;
        if !all_finite(index) {
            return Err(NetworkError::NonFinite { field: "index" });
        }
        let mut own = std::mem::take(&mut self.scratch.own);
        let result = self.positions(&mut own, index).and_then(|()| self.evaluate_unchecked(site, &own, state));
        self.scratch.own = own;
        result
    }

    /// Step 1 of [`evaluate`](Self::evaluate) alone: the cell coordinates and spline factors of
    /// `index` in every layer, written into `positions` (whose buffers are sized on first use
    /// and reused after). The result can be passed to [`evaluate_at`](Self::evaluate_at) of
    /// this network or of any network with the same layers, offset scheme and cell sizes.
    ///
    /// Errors (and `positions` marked invalid): wrong length ([`NetworkError::Dimension`]),
    /// non-finite ([`NetworkError::NonFinite`]) or out-of-range ([`NetworkError::OutOfRange`])
    /// index. No allocation after the first call with a given `positions`.
    pub fn positions(&self, positions: &mut Positions, index: &[f64]) -> Result<(), NetworkError> {
        let config = &self.config;
        let (l, d) = (config.layers, config.index_dim);
        let lp = padded(l);
        let same_geometry = positions.fits(config);
        // Whether this call's floors can be compared with the previous call's.
        let continues = positions.valid && same_geometry;
        positions.valid = false;
        positions.moved_valid = false;
        if index.len() != d {
            return Err(NetworkError::Dimension { field: "index", expected: d, actual: index.len() });
        }
        if !all_finite(index) {
            return Err(NetworkError::NonFinite { field: "index" });
        }
        if !same_geometry {
            positions.layers = l;
            positions.offset_scheme = config.offsets;
            positions.cell_sizes.clone_from(&config.cell_sizes);
            // The buffers follow the geometry (only here: it is what sized them).
            positions.scaled.resize(d, 0.0);
            positions.floors.resize(lp * d, 0.0);
            positions.previous_floors.resize(lp * d, 0.0);
            positions.spline.resize(lp, 0.0);
            positions.moved.resize(lp, 0);
            // Another geometry: no site evaluated before may take these for the next generation.
            positions.id = fresh_id();
        }
        for (i, ((s, &v), &c)) in positions.scaled.iter_mut().zip(index).zip(&config.cell_sizes).enumerate() {
            *s = v / c;
            // `s` is never NaN (finite / finite positive); an infinity fails the test.
            if s.abs() > INDEX_LIMIT {
                return Err(NetworkError::OutOfRange {
                    field: "index",
                    component: i,
                    value: v,
                    limit: INDEX_LIMIT * c,
                });
            }
        }
        std::mem::swap(&mut positions.floors, &mut positions.previous_floors);
        // The layers that changed cell since the previous generation come in the same pass,
        // once here for every site that was evaluated at it (meaningless unless `continues`).
        basis::positions(
            &positions.scaled,
            &self.offsets,
            &positions.previous_floors,
            &mut positions.floors,
            &mut positions.spline,
            &mut positions.moved,
        );
        // Padding layers get a zero spline factor, so that they drop out of the basis.
        positions.spline[l..].fill(0.0);
        positions.moved_valid = continues;
        positions.generation += 1;
        positions.valid = true;
        Ok(())
    }

    /// [`evaluate`](Self::evaluate) with the index's [`Positions`] already computed (by
    /// [`positions`](Self::positions) of this or a network of the same geometry): bitwise the
    /// same result as `evaluate(site, index, state)`.
    ///
    /// Errors, with nothing changed: positions invalid or of another geometry
    /// ([`NetworkError::Config`] with field `"positions"`), and as `evaluate` for the state and
    /// the site.
    pub fn evaluate_at(&mut self, site: &mut Site, positions: &Positions, state: &[f64]) -> Result<(), NetworkError> {
        self.check_site_and_state(site, state)?;
        if !positions.valid || !positions.fits(&self.config) {
            return Err(NetworkError::Config {
                field: "positions",
                reason: "invalid, or computed for another layer count, offset scheme or cell sizes".into(),
            });
        }
        self.evaluate_unchecked(site, positions, state)
    }

    /// Steps 2–4 of `evaluate`, inputs already checked.
    fn evaluate_unchecked(
        &mut self,
        site: &mut Site,
        positions: &Positions,
        state: &[f64],
    ) -> Result<(), NetworkError> {
        let (l, d) = (self.config.layers, self.config.index_dim);
        let binary = &(self.config.basis == BasisKind::Binary);
        let Self { inv_two_sigma2, rbf, mem, scratch, .. } = self;
        site.valid = false;
        let rbf = *rbf;
        // Which layers' coordinates differ from the site's previous cells: known from the
        // positions if the site was last evaluated at their previous generation (then the
        // site's floors are that generation's), else compared.
        let follows =
            positions.moved_valid && site.cache.positions.take() == Some((positions.id, positions.generation - 1));
        let changed_layers = if follows {
            &positions.moved
        } else {
            changed(d, &positions.floors, &site.floors, &mut scratch.changed);
            &scratch.changed
        };
        // The last successful evaluation's cells, if it was on this memory: `cells` and
        // `previous` hold them, each a cell of its layer (cells are never removed). Forgotten
        // until this evaluation succeeds.
        let remembered = site.cache.memory.take();
        let same_memory = remembered.is_some_and(|(token, _)| token == mem.token());
        // `changed` is 0 exactly when the coordinates are equal.
        let unchanged = changed_layers[..l].iter().fold(0, |bits, &c| bits | c) == 0;
        let all_kept = same_memory && unchanged;
        // 2. The active cell of each layer: the site's previous one if its coordinates are
        //    unchanged (the common case, decided for all layers at once above), else looked up
        //    or created; an entered cell's centre moves to the state.
        if !all_kept {
            for (j, ((cell, &previous), &changed)) in
                site.cells.iter_mut().zip(&site.previous).zip(changed_layers).enumerate()
            {
                if changed == 0 && mem.is_in_layer(previous, j) {
                    *cell = previous;
                    continue;
                }
                let first = blocked(j, 0, d);
                for (k, &f) in scratch.coords.iter_mut().zip(positions.floors[first..].iter().step_by(LANES)) {
                    *k = f as i64;
                }
                let (id, created) = mem.find_or_insert(j, &scratch.coords, state)?;
                if !created {
                    mem.centre_mut(id).copy_from_slice(state);
                }
                *cell = id;
            }
        }
        let memory = (mem.token(), mem.centre_moves());
        // 3–4. Squared state distances (exactly 0 for entered cells, whose centre is the
        //    state) and the nearest active one, from the site's copy of the active centres,
        //    refreshed when a cell changed or any centre of the memory moved since it was taken
        //    (e.g. at the memory's other site); then the guarded normalisation.
        if rbf {
            let centres = &mut site.cache.centres;
            centres.resize(padded(l) * state.len(), 0.0);
            if !(all_kept && remembered == Some(memory)) {
                gather_centres(&mem.centres, &site.cells, state.len(), centres);
            }
            // Padding lanes: the distance to a zero centre; their spline factor is 0, so they
            // are not the nearest either.
            let d_min = distances_blocked(centres, state, &positions.spline, &mut scratch.d2);
            // Over the padded layers, the shares of the real ones written to the site.
            let (spline, d2, factors) = (&positions.spline, &mut scratch.d2, &mut scratch.factors);
            normalise_cram(spline, d2, d_min, *inv_two_sigma2, factors, &mut site.basis);
        } else if *binary {
            site.basis.fill(1.0 / l as f64);
        } else {
            normalise_spline(&positions.spline[..l], &mut site.basis);
        }
        if !all_kept {
            site.previous.copy_from_slice(&site.cells);
            site.floors.copy_from_slice(&positions.floors);
        }
        site.valid = true;
        site.cache.positions = Some((positions.id, positions.generation));
        // Without the RBF factor no centres were copied: no move count can vouch for them.
        site.cache.memory = Some(if rbf { memory } else { (memory.0, u64::MAX) });
        Ok(())
    }

    /// The network output `Γŵ` at the site's last evaluation, `y_k = Σ_j F̄_j w_{j,k}`, written
    /// into `out` (zeros if the site has no valid evaluation). No allocation.
    ///
    /// # Panics
    /// If `out.len() != outputs`, or the site comes from a different network.
    pub fn output(&self, site: &Site, out: &mut [f64]) {
        assert_eq!(out.len(), self.config.outputs, "`out` must have length `outputs`");
        output_into(&self.mem, site, out);
    }

    /// The weight update over the site's active cells (eq. 88 of the paper, forward Euler):
    /// for every active cell `j` and output `k`,
    ///
    /// ```text
    /// w_{j,k} += dt · (F̄_j · gradient_k − leak · (w_{j,k} − α_k))
    /// ```
    ///
    /// with `α_k = 0` ([`LeakTarget::Zero`], plain e-modification) or the mean over the site's
    /// `L` active cells of `w_{·,k}` before the update ([`LeakTarget::ActiveMean`]). For the
    /// paper's (88), `ŵ̇ = β(Γᵀz − ν‖z‖(ŵ − α) + η‖z‖Γ'ᵀr)` at control period `h`, this is
    /// `update(Γ site, z, ν‖z‖, target, βh)` and, for the on-line learning term,
    /// `update(Γ' site, η‖z‖ r, leak', target, βh)` (how the leak is split between the two
    /// sites is the controller's choice).
    ///
    /// Does nothing if the site has no valid evaluation, or if `leak`, `dt` or a gradient
    /// component is not finite (so the weights are never poisoned by NaN). No allocation.
    ///
    /// # Panics
    /// If `gradient.len() != outputs`, or the site comes from a different network.
    pub fn update(&mut self, site: &Site, gradient: &[f64], leak: f64, target: LeakTarget, dt: f64) {
        assert_eq!(gradient.len(), self.config.outputs, "`gradient` must have length `outputs`");
        update_cells(&mut self.mem, &mut self.scratch.alpha, site, gradient, leak, target, dt);
    }

    /// One LMS step toward `target` at the site's last evaluation, for using the network
    /// standalone: [`update`](Self::update) with `gradient = rate · (target − output)`, no
    /// leak and `dt = 1`. Does nothing on a non-finite `target` or `rate`. No allocation.
    ///
    /// # Panics
    /// If `target.len() != outputs`, or the site comes from a different network.
    pub fn learn(&mut self, site: &Site, target: &[f64], rate: f64) {
        assert_eq!(target.len(), self.config.outputs, "`target` must have length `outputs`");
        let Self { mem, scratch, .. } = self;
        output_into(mem, site, &mut scratch.out);
        for (g, &t) in scratch.out.iter_mut().zip(target) {
            *g = rate * (t - *g);
        }
        update_cells(mem, &mut scratch.alpha, site, &scratch.out, 0.0, LeakTarget::Zero, 1.0);
    }

    /// Number of stored cells (over all layers).
    pub fn stored_cells(&self) -> usize {
        self.mem.len()
    }

    /// Capacity, in cells, of the allocated cell storage: at least `reserve_cells`; grows only
    /// when more cells are created.
    pub fn cell_capacity(&self) -> usize {
        self.mem.capacity()
    }

    /// Number of slots of the hash table (a power of two, at least twice the stored cells).
    pub fn table_slots(&self) -> usize {
        self.mem.table_slots()
    }

    /// Euclidean norm of all stored weights.
    pub fn weight_norm(&self) -> f64 {
        // Scaled by the largest weight, so weights near f64::MAX do not overflow the squares.
        let scale = self.max_abs_weight();
        if scale == 0.0 {
            return 0.0;
        }
        scale * self.mem.weights.iter().map(|w| (w / scale) * (w / scale)).sum::<f64>().sqrt()
    }

    /// Largest absolute stored weight (0 with no cells).
    pub fn max_abs_weight(&self) -> f64 {
        self.mem.weights.iter().fold(0.0, |m, w| m.max(w.abs()))
    }

    /// The key of stored cell `cell`: its layer and integer coordinates.
    ///
    /// # Panics
    /// If `cell >= stored_cells()`.
    pub fn cell_key(&self, cell: u32) -> (usize, &[i64]) {
        (self.mem.layer(cell), self.mem.coords(cell))
    }

    /// The weights (one per output) of stored cell `cell`.
    ///
    /// # Panics
    /// If `cell >= stored_cells()`.
    pub fn cell_weights(&self, cell: u32) -> &[f64] {
        self.mem.weights(cell)
    }

    /// The RBF centre (`state_dim` components) of stored cell `cell`.
    ///
    /// # Panics
    /// If `cell >= stored_cells()`.
    pub fn cell_centre(&self, cell: u32) -> &[f64] {
        self.mem.centre(cell)
    }

    /// The id of the stored cell with key `(layer, coords)`, if any. Does not create it.
    pub fn find_cell(&self, layer: usize, coords: &[i64]) -> Option<u32> {
        if coords.len() != self.config.index_dim {
            return None;
        }
        self.mem.find(layer, coords)
    }

    /// The fixed, documented 64-bit hash of the cell key `(layer, coords)` used by the memory's
    /// hash table. All arithmetic wrapping on `u64`:
    ///
    /// ```text
    /// h = (HASH_SEED ^ layer) * HASH_MUL
    /// for each coordinate c (its two's complement as u64):  h = (rotl(h, 26) ^ c) * HASH_MUL
    /// h ^= h >> 30;  h *= MIX_MUL_1;  h ^= h >> 27;  h *= MIX_MUL_2;  h ^= h >> 31
    /// ```
    ///
    /// `HASH_SEED = 0x243F6A8885A308D3` (π), `HASH_MUL = 0x9E3779B97F4A7C15` (2^64/φ), and
    /// the splitmix64 finaliser constants `MIX_MUL_1 = 0xBF58476D1CE4E5B9`,
    /// `MIX_MUL_2 = 0x94D049BB133111EB`. Never process-dependent.
    pub fn key_hash(layer: usize, coords: &[i64]) -> u64 {
        memory::key_hash(layer, coords)
    }
}
