//! What can go wrong with a network: one error type for building, evaluating, saving and
//! loading it.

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
    #[error("`{field}` component {component} = {value:.6e} is out of range (|value| must be <= {limit:.6e})")]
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
    /// The process has no memory for one more cell (an address-space limit below what
    /// `max_cells` allows): the allocation failed and nothing changed.
    #[error("CRAM memory: no memory left to store cell {cells} (lower max_cells or raise the process's memory limit)")]
    OutOfMemory {
        /// Cells stored.
        cells: usize,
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
