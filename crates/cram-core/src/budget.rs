//! The limits on memory and work that every constructor, file load and long call checks
//! before it allocates or starts: sizes are never checked one at a time, but as the bytes
//! (or integrator steps) they imply together, so no combination of individually plausible
//! sizes can make an allocation abort the process or a call run for days.
//!
//! - Memory: the worst case a built object may reach (for a network: `max_cells` cells of
//!   its dimensions, its hash table and its evaluation buffers), summed over everything one
//!   experiment builds, must fit in [`MEMORY_BYTES`].
//! - Work: RK4 steps of one trial (periods × substeps) or of one call (`step`, `simulate`)
//!   must fit in [`WORK_STEPS`]; long work also polls for interrupts (see
//!   [`trial::run_trial_interruptible`](crate::trial::run_trial_interruptible)).
//! - Files: a file longer than [`MEMORY_BYTES`] is refused before it is read.

/// Most bytes one experiment, network or file load may need (4 GiB), less where the process
/// has an address-space limit ([`memory_bytes`]).
pub const MEMORY_BYTES: u64 = 4 << 30;

/// The memory budget now: [`MEMORY_BYTES`], or what the process's address-space limit
/// (`ulimit -v`, `prlimit --as`, as batch schedulers set) leaves above what it maps already,
/// when that is less. Under such a limit an allocation past it fails, and Rust aborts the
/// process on a failed allocation: a request over this budget is refused before it allocates.
pub fn memory_bytes() -> u64 {
    MEMORY_BYTES.min(address_space_left().unwrap_or(u64::MAX))
}

/// Bytes the address-space limit leaves (`None`: no limit, or not known on this platform).
fn address_space_left() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max address space"))?;
    let limit: u64 = line.split_whitespace().nth(3)?.parse().ok()?; // "unlimited" → None
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib: u64 = status.lines().find_map(|l| l.strip_prefix("VmSize:"))?.split_whitespace().next()?.parse().ok()?;
    Some(limit.saturating_sub(kib.saturating_mul(1024)))
}

/// Most RK4 steps of one trial or one simulation call (2^30 ≈ 1.1·10⁹: minutes, not days).
pub const WORK_STEPS: u64 = 1 << 30;

/// Why a request exceeds the budget.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BudgetError {
    /// The memory the sizes imply exceeds the budget ([`memory_bytes`]).
    #[error("`{field}`: {what} would need {} (more than the memory budget of {})", human(*bytes), human(*budget as u128))]
    Memory {
        /// The size to lower.
        field: &'static str,
        /// The sizes, spelled out.
        what: String,
        /// Bytes implied (saturating).
        bytes: u128,
        /// The budget it exceeds.
        budget: u64,
    },
    /// The work the sizes imply exceeds [`WORK_STEPS`].
    #[error("`{field}`: {what} = {steps:.3e} RK4 steps (more than the budget of {:.3e} per call or trial)", WORK_STEPS as f64)]
    Work {
        /// The size to lower.
        field: &'static str,
        /// The sizes, spelled out.
        what: String,
        /// Steps implied.
        steps: f64,
    },
}

/// Bytes in a readable unit.
fn human(bytes: u128) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

/// `Σ count × size` in exact 128-bit arithmetic (saturating: no product of `usize`s
/// overflows it, but a sum of many might).
pub fn bytes(terms: &[(usize, usize)]) -> u128 {
    terms.iter().fold(0u128, |sum, &(count, size)| sum.saturating_add(count as u128 * size as u128))
}

/// `bytes` within [`MEMORY_BYTES`], else a [`BudgetError::Memory`] naming `field`.
pub fn check_memory(field: &'static str, what: impl FnOnce() -> String, bytes: u128) -> Result<(), BudgetError> {
    // The fixed budget, not the process's limit: whether a config is valid does not depend
    // on the machine (allocations themselves are fallible where a limit can bite).
    if bytes <= MEMORY_BYTES as u128 {
        Ok(())
    } else {
        Err(BudgetError::Memory { field, what: what(), bytes, budget: MEMORY_BYTES })
    }
}

/// `steps` within [`WORK_STEPS`] (NaN counts as over), else a [`BudgetError::Work`].
pub fn check_work(field: &'static str, what: impl FnOnce() -> String, steps: f64) -> Result<(), BudgetError> {
    if steps <= WORK_STEPS as f64 {
        Ok(())
    } else {
        Err(BudgetError::Work { field, what: what(), steps })
    }
}

/// Read a whole file, refusing one longer than [`MEMORY_BYTES`] before allocating for it.
pub fn read_file(path: &std::path::Path) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    let budget = memory_bytes();
    if len > budget {
        return Err(std::io::Error::other(format!(
            "the file is {} long, more than the memory budget of {}",
            human(len as u128),
            human(budget as u128)
        )));
    }
    // Read at most one byte more than the budget, whatever the file grows to meanwhile.
    let mut bytes = Vec::new();
    bytes.try_reserve_exact(len as usize).map_err(|e| std::io::Error::other(e.to_string()))?;
    file.take(budget + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > budget {
        return Err(std::io::Error::other("the file grew past the memory budget while being read"));
    }
    Ok(bytes)
}
