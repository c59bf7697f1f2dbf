//! The versioned, checksummed file container shared by saved networks and learner
//! checkpoints: `magic (8 bytes) | format version (u32 LE) | payload length (u64 LE) |
//! payload (postcard) | FNV-1a 64 checksum of the payload (u64 LE)`. Writes are atomic: a
//! temporary file in the same directory, synced, then renamed over the target.

use std::io::Write;
use std::path::Path;

/// Why a container could not be read or written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContainerError {
    /// The file does not start with the expected magic bytes.
    #[error("not a {expected} file (bad magic bytes)")]
    Magic { expected: &'static str },
    /// The file was written by a newer format version.
    #[error("{kind} format version {found} is not supported (this build reads up to {supported})")]
    Version { kind: &'static str, found: u32, supported: u32 },
    /// The file is shorter than its header says.
    #[error("{kind} file is truncated: expected {expected} bytes, found {found}")]
    Truncated { kind: &'static str, expected: usize, found: usize },
    /// The payload does not match its checksum.
    #[error("{kind} file is corrupted: checksum mismatch")]
    Checksum { kind: &'static str },
    /// The payload did not decode.
    #[error("{kind} payload does not decode: {reason}")]
    Decode { kind: &'static str, reason: String },
    /// An I/O error, with the path.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
}

/// FNV-1a, 64 bit: offset basis 0xcbf29ce484222325, prime 0x100000001b3.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

const HEADER: usize = 8 + 4 + 8;

/// Frame `payload` with `magic` and `version`.
pub fn frame(magic: &[u8; 8], version: u32, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len() + 8);
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    out.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    out
}

/// Check the frame and return `(version, payload)`.
pub fn unframe<'a>(
    kind: &'static str,
    magic: &[u8; 8],
    supported: u32,
    bytes: &'a [u8],
) -> Result<(u32, &'a [u8]), ContainerError> {
    if bytes.len() < 8 || &bytes[..8] != magic {
        return Err(ContainerError::Magic { expected: kind });
    }
    if bytes.len() < HEADER {
        return Err(ContainerError::Truncated { kind, expected: HEADER, found: bytes.len() });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version == 0 || version > supported {
        return Err(ContainerError::Version { kind, found: version, supported });
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let expected = usize::try_from(len).ok().and_then(|l| l.checked_add(HEADER + 8)).unwrap_or(usize::MAX);
    if bytes.len() < expected {
        return Err(ContainerError::Truncated { kind, expected, found: bytes.len() });
    }
    let payload = &bytes[HEADER..expected - 8];
    let checksum = u64::from_le_bytes(bytes[expected - 8..expected].try_into().expect("8 bytes"));
    if bytes.len() != expected || checksum != fnv1a64(payload) {
        return Err(ContainerError::Checksum { kind });
    }
    Ok((version, payload))
}

/// Write `bytes` to `path` atomically: temporary file beside it, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ContainerError> {
    let io = |e: std::io::Error| ContainerError::Io { path: path.display().to_string(), reason: e.to_string() };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| io(std::io::Error::other("not a file path")))?;
    // Unique per process and per write, so concurrent saves to one path never share a file.
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{}.tmp-{}-{n}", name.to_string_lossy(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Read a whole file, naming the path in the error.
pub fn read(path: &Path) -> Result<Vec<u8>, ContainerError> {
    std::fs::read(path).map_err(|e| ContainerError::Io { path: path.display().to_string(), reason: e.to_string() })
}
