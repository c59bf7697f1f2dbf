//! The network's configuration: plain data, validated once when the network is built.

use serde::{Deserialize, Serialize};

use super::NetworkError;
use crate::budget;

/// Default number of CMAC layers (the paper's L = 25).
pub const DEFAULT_LAYERS: usize = 25;
/// Default RBF width σ_s (the paper's σ4 = 0.1, read as σ_s: `docs/controllers.md`).
pub const DEFAULT_SIGMA: f64 = 0.1;
/// Default capacity limit on stored cells.
pub const DEFAULT_MAX_CELLS: usize = 1 << 20;
/// Default number of cells preallocated at construction.
pub const DEFAULT_RESERVE_CELLS: usize = 4096;
/// Largest accepted number of layers.
pub const MAX_LAYERS: usize = 1 << 16;
/// Largest accepted `max_cells`: cell ids are `u32` and `u32::MAX` means "no cell".
pub const MAX_CELLS_LIMIT: usize = u32::MAX as usize - 1;
/// Largest `reserve_cells`: 2^22 cells are allocated at construction (≈ 0.3 GB for Γ3).
pub const MAX_RESERVE_CELLS: usize = 1 << 22;

/// How the L layers are displaced against each other (in units of a cell).
///
/// With `L` layers, layer `j ∈ 0..L` and input `i ∈ 0..index_dim`, the offset is
/// - [`OffsetScheme::Uniform`]: `offset_{j,i} = j / L` in every input (Albus's original CMAC:
///   the layers are shifted along the main diagonal of the input space);
/// - [`OffsetScheme::Asymmetric`]: `offset_{j,i} = ((j · (2i + 1)) mod L) / L`, i.e. the
///   displacement vector `(1, 3, 5, …)` of Sutton's tile coding, which spreads the layers over
///   the cell instead of along its diagonal. For every input to get `L` distinct offsets, `L`
///   must be coprime with `1, 3, …, 2·index_dim − 1` (a power of two always is); with `L = 25`
///   the input with displacement 5 only takes 5 distinct offsets (layers still differ in the
///   other inputs).
///
/// The input `v_i` lies in layer `j` at the scaled coordinate `s_i = v_i / cell_size_i + offset_{j,i}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OffsetScheme {
    /// Albus's diagonal: every input of layer `j` shifted by `j / L` of a cell.
    #[default]
    Uniform,
    /// Sutton's asymmetric displacement `(1, 3, 5, …)`: input `i` of layer `j` shifted by
    /// `((j · (2i + 1)) mod L) / L` of a cell.
    Asymmetric,
}

impl OffsetScheme {
    /// The offset of input `input` in layer `layer` of `layers`, in units of a cell, in `[0, 1)`.
    ///
    /// # Panics
    /// If `layers == 0`.
    pub fn offset(self, layer: usize, input: usize, layers: usize) -> f64 {
        let numerator = match self {
            OffsetScheme::Uniform => layer % layers,
            OffsetScheme::Asymmetric => {
                // (j · (2i + 1)) mod L without overflow for any usize inputs.
                let step = ((2 * (input as u128) + 1) % layers as u128) as usize;
                ((layer as u128 * step as u128) % layers as u128) as usize
            }
        };
        numerator as f64 / layers as f64
    }
}

/// Which basis each active cell contributes before normalisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// CRAM: spline × RBF, `F_j = f_j · exp(−‖x − c_j‖² / (2σ_s²))` (eq. 96).
    #[default]
    Cram,
    /// Plain CMAC with spline cells: `F_j = f_j` (eq. 95), the RBF factor off. The state input
    /// is ignored by the basis (centres are still tracked, so the memory stays interchangeable).
    Cmac,
    /// Albus's original hypercube CMAC: `F_j = 1` inside the active cell of every layer (a
    /// binary, discontinuous receptive field), so the normalised basis is `1 / L` for every
    /// layer wherever the index is, and the output jumps when a layer changes cell. Neither the
    /// spline nor the state input enters the basis (centres are still tracked). Serde `"binary"`.
    Binary,
}

/// What the leakage term of [`Cram::update`](super::Cram::update) pulls the active weights toward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeakTarget {
    /// `α = 0`: plain e-modification, weights leak toward zero.
    Zero,
    /// `α_k` = the mean over the site's L active cells of the weights of output `k`, taken
    /// before the update (`docs/controllers.md`): removes weight drift without unlearning the output.
    #[default]
    ActiveMean,
}

fn default_layers() -> usize {
    DEFAULT_LAYERS
}
fn default_sigma() -> f64 {
    DEFAULT_SIGMA
}
fn default_max_cells() -> usize {
    DEFAULT_MAX_CELLS
}
fn default_reserve_cells() -> usize {
    DEFAULT_RESERVE_CELLS
}

/// Configuration of one CRAM network. Plain data; [`CramConfig::validate`] checks it and
/// [`Cram::new`](super::Cram::new) refuses an invalid one.
///
/// In a serialized config (JSON, TOML) only `index_dim`, `state_dim`, `outputs` and
/// `cell_sizes` are required; the other fields take the defaults of [`CramConfig::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CramConfig {
    /// Number of CMAC layers L (one active cell per layer, so L active weights per output).
    /// Default 25, as in the paper.
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Number of components of the index input `v` that selects the cells (the controller's
    /// `(θ_d, θ̇_d, θ̈_d)`: 3n). At least 1.
    pub index_dim: usize,
    /// Number of components of the state input `x` fed to the cells' RBFs. May be 0, which
    /// makes the network a pure CMAC whatever `basis` says.
    pub state_dim: usize,
    /// Number of outputs; each cell holds one weight per output (eq. 97). At least 1.
    pub outputs: usize,
    /// Cell width along each index input, in the input's units; length `index_dim`, each
    /// finite and > 0.
    pub cell_sizes: Vec<f64>,
    /// How the layers are displaced against each other. Default [`OffsetScheme::Uniform`].
    #[serde(default)]
    pub offsets: OffsetScheme,
    /// Spline × RBF (CRAM) or spline-only (CMAC) basis. Default [`BasisKind::Cram`].
    #[serde(default)]
    pub basis: BasisKind,
    /// RBF width σ_s, in the state's units; finite and > 0 (and `1/(2σ²)` finite). Default 0.1.
    #[serde(default = "default_sigma")]
    pub sigma: f64,
    /// Capacity limit on stored cells: creating one more gives
    /// [`NetworkError::MemoryFull`]. At least 1, at most `u32::MAX − 1`. Default `1 << 20`.
    #[serde(default = "default_max_cells")]
    pub max_cells: usize,
    /// Cells preallocated at construction: nothing is allocated until this many cells are
    /// stored (beyond, storage and hash table grow by doubling). At most `max_cells`.
    /// Default 4096.
    #[serde(default = "default_reserve_cells")]
    pub reserve_cells: usize,
}

impl CramConfig {
    /// A configuration with the given dimensions and cell sizes and the defaults for the rest:
    /// 25 layers, uniform offsets, CRAM basis, σ_s = 0.1, `max_cells = 1 << 20`,
    /// `reserve_cells = 4096`.
    pub fn new(index_dim: usize, state_dim: usize, outputs: usize, cell_sizes: Vec<f64>) -> Self {
        Self {
            layers: DEFAULT_LAYERS,
            index_dim,
            state_dim,
            outputs,
            cell_sizes,
            offsets: OffsetScheme::default(),
            basis: BasisKind::default(),
            sigma: DEFAULT_SIGMA,
            max_cells: DEFAULT_MAX_CELLS,
            reserve_cells: DEFAULT_RESERVE_CELLS,
        }
    }

    /// Check every field, naming the first offending one.
    pub fn validate(&self) -> Result<(), NetworkError> {
        let config = |field: &'static str, reason: String| Err(NetworkError::Config { field, reason });
        if self.layers == 0 || self.layers > MAX_LAYERS {
            return config("layers", format!("must be in 1..={MAX_LAYERS}, got {}", self.layers));
        }
        if self.index_dim == 0 {
            return config("index_dim", "must be >= 1, got 0".into());
        }
        if self.outputs == 0 {
            return config("outputs", "must be >= 1, got 0".into());
        }
        if self.cell_sizes.len() != self.index_dim {
            return Err(NetworkError::Dimension {
                field: "cell_sizes",
                expected: self.index_dim,
                actual: self.cell_sizes.len(),
            });
        }
        if let Some((i, &c)) = self.cell_sizes.iter().enumerate().find(|(_, &c)| !(c.is_finite() && c > 0.0)) {
            return config("cell_sizes", format!("component {i} must be finite and > 0, got {c}"));
        }
        let inv = 1.0 / (2.0 * self.sigma * self.sigma);
        if !(self.sigma.is_finite() && self.sigma > 0.0 && inv.is_finite() && inv > 0.0) {
            return config("sigma", format!("must be finite and > 0 with 1/(2σ²) finite, got {}", self.sigma));
        }
        if self.max_cells == 0 || self.max_cells > MAX_CELLS_LIMIT {
            return config("max_cells", format!("must be in 1..={MAX_CELLS_LIMIT}, got {}", self.max_cells));
        }
        if self.reserve_cells > MAX_RESERVE_CELLS {
            // Reserved up front: an unchecked request would abort the process on allocation.
            return config("reserve_cells", format!("must be <= {MAX_RESERVE_CELLS}, got {}", self.reserve_cells));
        }
        if self.reserve_cells > self.max_cells {
            return config(
                "reserve_cells",
                format!("must be <= max_cells = {}, got {}", self.max_cells, self.reserve_cells),
            );
        }
        // All sizes together: the most the network can ever hold must fit the budget.
        let (d, s, o, l, m) = (self.index_dim, self.state_dim, self.outputs, self.layers, self.max_cells);
        budget::check_memory(
            "max_cells",
            || format!("max_cells = {m} cells of index_dim {d} + state_dim {s} + outputs {o}, with layers = {l},"),
            self.footprint(),
        )
        .map_err(|e| NetworkError::Config { field: "max_cells", reason: e.to_string() })?;
        Ok(())
    }

    /// Bytes the network may hold at most (an upper bound, for the memory budget): storage for
    /// `max_cells` cells as it grows by doubling (key, weights, centre), the hash table at load
    /// factor ≥ 1/4, and the per-layer buffers of the network, its scratch and a handful of
    /// evaluation sites and positions.
    pub fn footprint(&self) -> u128 {
        let (d, s, o) = (self.index_dim, self.state_dim, self.outputs);
        let lp = self.layers.div_ceil(4) * 4;
        let cell = 4 + 8 * (d as u128 + s as u128 + o as u128);
        let cells = 2 * self.max_cells as u128 * cell + 4 * 8 * self.max_cells as u128;
        // offsets, scratch, positions (×3) and sites (×6): per padded layer.
        let per_layer = budget::bytes(&[(lp, 8 * (d + 3)), (3 * lp, 8 * (2 * d + 2)), (6 * lp, 8 * (3 + d + s))]);
        cells.saturating_add(per_layer).saturating_add(budget::bytes(&[(8, 2 * o + d)]))
    }
}
