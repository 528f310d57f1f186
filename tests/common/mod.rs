//! Helpers shared by the integration tests (each test binary uses some of them).
#![allow(dead_code)]

use deltafish::case::Case;
use std::path::PathBuf;

/// A case file of `cases/` with `--set` overrides.
pub fn load(path: &str, sets: &[&str]) -> Case {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::load(std::path::Path::new(path), &sets).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// A fresh, empty temporary directory for one test (`group` keeps test binaries apart).
pub fn tmp(group: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("deltafish-{group}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The deltafish binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_deltafish")
}

/// FNV-1a 64, the checksum that ends a checkpoint (format 3).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Wait (at most 60 s) until `dir/series.csv` has `rows` lines, header included.
pub fn wait_for_rows(dir: &std::path::Path, rows: usize) {
    let t0 = std::time::Instant::now();
    while std::fs::read_to_string(dir.join("series.csv")).map_or(0, |s| s.lines().count()) < rows {
        assert!(
            t0.elapsed().as_secs() < 60,
            "the run never wrote {rows} rows into {}",
            dir.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// The one checkpoint in `dir/checkpoints/`: its bytes and the end of its header line.
pub fn only_checkpoint(dir: &std::path::Path) -> (Vec<u8>, usize) {
    let path = std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let bytes = std::fs::read(path).unwrap();
    let nl = bytes.iter().position(|&b| b == b'\n').unwrap();
    (bytes, nl)
}
