//! The files cram writes and reads (`cram_core::container`): atomic writes with short temporary
//! names that a later write cleans up, and files over the memory budget refused before reading.

use std::path::Path;

use cram_core::budget::MEMORY_BYTES;
use cram_core::container::{self, TEMP_PREFIX};
use cram_core::network::Cram;

#[test]
fn hardening_temporary_names_are_short_and_stale_ones_are_removed() {
    let dir = std::env::temp_dir().join(format!("cram-hardening-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let target = dir.join("x".repeat(250));
    // A temporary file that a dead process left (a pid above Linux's largest pid_max).
    let name = std::ffi::OsStr::new(target.file_name().unwrap());
    let stale = dir.join(format!("{TEMP_PREFIX}{:016x}-4194305-0", container::fnv1a64(name.as_encoded_bytes())));
    std::fs::write(&stale, b"half a file").unwrap();
    container::write_atomic(&target, b"data").unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), b"data");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    if Path::new("/proc/self").exists() && !Path::new("/proc/4194305").exists() {
        assert_eq!(left, vec![target.file_name().unwrap().to_owned()], "stale temporary file kept");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn hardening_files_over_the_budget_are_refused_before_reading() {
    let path = std::env::temp_dir().join(format!("cram-sparse-{}", std::process::id()));
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(MEMORY_BYTES + 1).unwrap(); // sparse: no disk used
    let e = Cram::load(&path).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    assert!(e.to_string().contains("budget"), "{e}");
}
