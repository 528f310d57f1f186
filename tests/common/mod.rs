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
