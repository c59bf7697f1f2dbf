//! The versioned, checksummed file container shared by saved networks and learner
//! checkpoints: `magic (8 bytes) | format version (u32 LE) | payload length (u64 LE) |
//! payload | checksum of the payload`. The format version says which checksum closes the
//! file ([`Checksum::of_version`]): from version 2 on, CRC-32C (Castagnoli, the polynomial of
//! iSCSI, ext4 and SCTP; u32 LE), an error-detecting code that catches every burst of up to
//! 32 flipped bits; version 1 files, written before, carry FNV-1a 64 (u64 LE), a hash, and
//! still load. Writes are atomic: a temporary file in the same directory, synced, then
//! renamed over the target.

use std::io::Write;
use std::path::Path;

/// Why a container could not be read or written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ContainerError {
    /// The file does not start with the expected magic bytes.
    #[error("bad magic bytes: not a {expected} file")]
    Magic { expected: &'static str },
    /// The file was written by another (newer) format version.
    #[error("{kind}: unsupported format version {found} (this build reads versions 1 to {supported})")]
    Version { kind: &'static str, found: u32, supported: u32 },
    /// The file is shorter than its header says.
    #[error("{kind} file is truncated: expected {expected} bytes, found {found}")]
    Truncated { kind: &'static str, expected: usize, found: usize },
    /// Bytes follow the checksum.
    #[error("{kind} file has {extra} trailing bytes after the payload and checksum")]
    Trailing { kind: &'static str, extra: usize },
    /// The payload does not match its checksum.
    #[error("{kind} file is corrupted: {checksum} mismatch (stored {stored:#x}, computed {computed:#x})")]
    Checksum { kind: &'static str, checksum: &'static str, stored: u64, computed: u64 },
    /// The payload did not decode.
    #[error("{kind} payload does not decode: {reason}")]
    Decode { kind: &'static str, reason: String },
    /// An I/O error, with the path (the target's, also when a temporary file beside it
    /// failed) and the operating system's error number when it gave one.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String, errno: Option<i32> },
}

/// FNV-1a, 64 bit: offset basis 0xcbf29ce484222325, prime 0x100000001b3. The checksum of
/// version 1 files, and the hash of a target's name in temporary file names.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// The code that closes a file, chosen by its format version.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Checksum {
    /// FNV-1a 64 ([`fnv1a64`]), 8 bytes: format version 1.
    Fnv1a64,
    /// CRC-32C (the `crc32c` crate), 4 bytes: format version 2 and later.
    Crc32c,
}

impl Checksum {
    /// The checksum of files of format `version`.
    pub fn of_version(version: u32) -> Self {
        if version <= 1 {
            Self::Fnv1a64
        } else {
            Self::Crc32c
        }
    }

    /// Its name, as errors give it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Fnv1a64 => "FNV-1a 64 checksum",
            Self::Crc32c => "CRC-32C",
        }
    }

    /// Bytes it takes after the payload.
    pub fn width(self) -> usize {
        match self {
            Self::Fnv1a64 => 8,
            Self::Crc32c => 4,
        }
    }

    /// Its value for `payload`.
    pub fn compute(self, payload: &[u8]) -> u64 {
        match self {
            Self::Fnv1a64 => fnv1a64(payload),
            Self::Crc32c => u64::from(crc32c::crc32c(payload)),
        }
    }

    /// The stored value in `trailer` (exactly [`width`](Self::width) bytes).
    fn read(self, trailer: &[u8]) -> u64 {
        match self {
            Self::Fnv1a64 => u64::from_le_bytes(trailer.try_into().expect("8 bytes")),
            Self::Crc32c => u64::from(u32::from_le_bytes(trailer.try_into().expect("4 bytes"))),
        }
    }

    /// Append its value for `payload` to `out`.
    fn write(self, payload: &[u8], out: &mut Vec<u8>) {
        match self {
            Self::Fnv1a64 => out.extend_from_slice(&fnv1a64(payload).to_le_bytes()),
            Self::Crc32c => out.extend_from_slice(&crc32c::crc32c(payload).to_le_bytes()),
        }
    }
}

/// Bytes before the payload: magic, version, payload length.
pub const HEADER_LEN: usize = 8 + 4 + 8;
/// Bytes after the payload of the files written today: the CRC-32C.
pub const TRAILER_LEN: usize = 4;

/// Frame `payload` with `magic` and `version`, closed by the checksum of that version
/// ([`Checksum::of_version`]).
pub fn frame(magic: &[u8; 8], version: u32, payload: &[u8]) -> Vec<u8> {
    let checksum = Checksum::of_version(version);
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len() + checksum.width());
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(payload);
    checksum.write(payload, &mut out);
    out
}

/// Check the frame — magic, version (1 to `supported`), length, checksum (the version's), in
/// that order, naming the first problem — and return `(version, payload)`.
pub fn unframe<'a>(
    kind: &'static str,
    magic: &[u8; 8],
    supported: u32,
    bytes: &'a [u8],
) -> Result<(u32, &'a [u8]), ContainerError> {
    if bytes.len() < magic.len() {
        return Err(ContainerError::Truncated { kind, expected: HEADER_LEN, found: bytes.len() });
    }
    if &bytes[..8] != magic {
        return Err(ContainerError::Magic { expected: kind });
    }
    if bytes.len() < HEADER_LEN {
        return Err(ContainerError::Truncated { kind, expected: HEADER_LEN, found: bytes.len() });
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version == 0 || version > supported {
        return Err(ContainerError::Version { kind, found: version, supported });
    }
    let checksum = Checksum::of_version(version);
    let declared = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let expected = usize::try_from(declared).ok().and_then(|l| l.checked_add(HEADER_LEN + checksum.width()));
    let Some(expected) = expected.filter(|&e| e <= bytes.len()) else {
        return Err(ContainerError::Truncated { kind, expected: expected.unwrap_or(usize::MAX), found: bytes.len() });
    };
    if bytes.len() > expected {
        return Err(ContainerError::Trailing { kind, extra: bytes.len() - expected });
    }
    let payload = &bytes[HEADER_LEN..expected - checksum.width()];
    let stored = checksum.read(&bytes[expected - checksum.width()..]);
    let computed = checksum.compute(payload);
    if stored != computed {
        return Err(ContainerError::Checksum { kind, checksum: checksum.name(), stored, computed });
    }
    Ok((version, payload))
}

/// Where the temporary files of [`write_atomic`] start their names: `.cram-tmp-`, then the
/// FNV-1a hash of the target's file name (16 hex digits), the writing process's id and a
/// per-process write counter, so that a temporary name is short (≤ 60 bytes, whatever the
/// target's name) and tells whose it is.
pub const TEMP_PREFIX: &str = ".cram-tmp-";

/// The temporary name of write `n` by process `pid` to the file named `name`.
fn temp_name(name: &std::ffi::OsStr, pid: u32, n: u64) -> String {
    format!("{TEMP_PREFIX}{:016x}-{pid}-{n}", fnv1a64(name.as_encoded_bytes()))
}

/// Whether process `pid` is gone: known only where `/proc` lists processes (elsewhere no
/// temporary file is taken for stale).
fn process_is_dead(pid: u32) -> bool {
    let proc = Path::new("/proc");
    proc.join("self").exists() && !proc.join(pid.to_string()).exists()
}

/// Remove the temporary files that writes to `name` in `dir` by dead processes left behind
/// (a kill between create and rename); best effort.
fn remove_stale_temps(dir: &Path, name: &std::ffi::OsStr) {
    let prefix = format!("{TEMP_PREFIX}{:016x}-", fnv1a64(name.as_encoded_bytes()));
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else { continue };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else { continue };
        if pid != std::process::id() && process_is_dead(pid) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// Write `bytes` to `path` atomically: a temporary file beside it (unique per process and per
/// write, so concurrent saves never share one, and short, so any legal target name works),
/// fsync, rename, then a best-effort sync of the directory. A crash leaves either the old file
/// or the new one; the temporary files a killed writer left are removed by the next write to
/// the same path. The file is created with the process umask, like any other file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ContainerError> {
    write_atomic_with(path, bytes, true)
}

/// [`write_atomic`], with the fsyncs only when `durable` (a file every run makes again needs
/// atomicity, not durability). Errors name `path`, the target, whichever step failed.
pub fn write_atomic_with(path: &Path, bytes: &[u8], durable: bool) -> Result<(), ContainerError> {
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let io = |what: &str, e: std::io::Error| ContainerError::Io {
        path: path.display().to_string(),
        reason: format!("{what}: {e}"),
        errno: e.raw_os_error(),
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| io("not a file path", std::io::Error::other("no file name")))?;
    remove_stale_temps(dir, name);
    let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(temp_name(name, std::process::id(), n));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io("cannot create a temporary file beside it", e))?;
        f.write_all(bytes).map_err(|e| io("cannot write", e))?;
        if durable {
            f.sync_all().map_err(|e| io("cannot sync", e))?;
        }
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| io("cannot rename the temporary file over it", e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return result;
    }
    // Make the rename durable; not every platform can open a directory, so best effort.
    if durable {
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Read a whole file (refusing one over the memory budget), naming the path in the error.
pub fn read(path: &Path) -> Result<Vec<u8>, ContainerError> {
    crate::budget::read_file(path).map_err(|e| ContainerError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
        errno: e.raw_os_error(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MAGIC: &[u8; 8] = b"CRAMTST\0";

    #[test]
    fn new_versions_close_with_crc32c_and_version_1_with_fnv() {
        let payload = b"123456789";
        let new = frame(MAGIC, 2, payload);
        assert_eq!(new.len(), HEADER_LEN + payload.len() + 4);
        // The CRC-32C check value of "123456789" (RFC 3720, B.4).
        assert_eq!(&new[new.len() - 4..], &0xe306_9283u32.to_le_bytes());
        let old = frame(MAGIC, 1, payload);
        assert_eq!(&old[old.len() - 8..], &fnv1a64(payload).to_le_bytes());
        assert_eq!(unframe("test", MAGIC, 2, &new), Ok((2, &payload[..])));
        assert_eq!(unframe("test", MAGIC, 2, &old), Ok((1, &payload[..])));
    }

    #[test]
    fn every_flipped_bit_is_detected_in_either_version() {
        let payload: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
        for version in [1, 2] {
            let bytes = frame(MAGIC, version, &payload);
            for bit in HEADER_LEN * 8..bytes.len() * 8 {
                let mut damaged = bytes.clone();
                damaged[bit / 8] ^= 1 << (bit % 8);
                let err = unframe("test", MAGIC, 2, &damaged).expect_err("a flipped bit loaded");
                let ContainerError::Checksum { checksum, .. } = err else { panic!("{err}") };
                assert_eq!(checksum, Checksum::of_version(version).name());
            }
        }
    }
}
