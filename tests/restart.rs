//! Exact restart (issue 6): N steps, checkpoint, resume for N more gives series and final state
//! bitwise equal to 2N uninterrupted steps — on Taylor–Green and on the fish (bodies, free
//! surge, the thin-body cut), on refined runs (a moving box, a box following the fish) — and a
//! checkpoint from another case or version is refused.

use deltafish::case::Case;
use deltafish::run::{self, Options};
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("deltafish-restart-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

fn opts(dir: &Path) -> Options {
    Options {
        out_dir: Some(dir.to_path_buf()),
        progress: false,
        max_steps: None,
    }
}

/// Run `path` with `sets` in one go, and again from its middle checkpoint; compare.
/// `tag` names the test's own scratch directories (tests run in parallel).
fn restart_is_exact(tag: &str, path: &str, sets: &[&str], files: &[&str]) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let case = Case::load(Path::new(path), &sets).unwrap();
    let whole = tmp(&format!("{tag}-whole"));
    let s = run::run(&case, &opts(&whole)).unwrap();
    assert_eq!(s.ending, run::Ending::Completed);
    let cps = checkpoints(&whole);
    assert_eq!(cps.len(), 2, "a checkpoint half-way and one at the end: {cps:?}");
    let half = tmp(&format!("{tag}-resumed"));
    let (c2, st, lp) = deltafish::output::checkpoint::read(&cps[0], Some(&case)).unwrap();
    let step = st.base().step;
    assert!(step > 0 && step < s.steps, "checkpoint at step {step} of {}", s.steps);
    let s2 = run::run_from(&c2, &opts(&half), &mut [], Some((st, lp))).unwrap();
    assert_eq!(s2.steps, s.steps);
    assert_eq!(s2.rows.len(), s.rows.len());
    for (a, b) in s.rows.iter().zip(&s2.rows) {
        assert!(
            a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
            "series rows differ:\n{a:?}\n{b:?}"
        );
    }
    for f in files {
        assert_eq!(
            std::fs::read(whole.join(f)).unwrap(),
            std::fs::read(half.join(f)).unwrap(),
            "{f} differs"
        );
    }
    // The final state: the end-of-run checkpoints are byte-for-byte the same.
    let end_a = checkpoints(&whole).pop().unwrap();
    let end_b = checkpoints(&half).pop().unwrap();
    assert_eq!(end_a.file_name(), end_b.file_name());
    assert!(
        std::fs::read(&end_a).unwrap() == std::fs::read(&end_b).unwrap(),
        "final states differ"
    );
    std::fs::remove_dir_all(&whole).ok();
    std::fs::remove_dir_all(&half).ok();
}

#[test]
fn taylor_green_restarts_bit_for_bit() {
    restart_is_exact(
        "tg",
        "cases/taylor_green.toml",
        &["time.t_end=0.2", "output.every=0.05", "output.checkpoint_every=0.1"],
        &["series.csv"],
    );
}

#[test]
fn the_fish_restarts_bit_for_bit() {
    restart_is_exact(
        "fish",
        "cases/fish.toml",
        &[
            "time.t_end=0.1112",
            "output.every=0.0278",
            "output.checkpoint_every=0.0556",
            "discretisation.dx=0.0185",
        ],
        &["series.csv", "bodies.csv"],
    );
}

#[test]
fn a_fish_free_in_yaw_restarts_bit_for_bit() {
    // The rigid state of a turning body (centroid, heading, ω, α) goes through the checkpoint.
    // At L/Δx = 25: at 20, free in x, y and yaw at once, the explicit coupling of this light body
    // runs away at t ≈ 0.02 s (docs/model.md, "Fluid–body coupling").
    restart_is_exact(
        "fish-yaw",
        "cases/fish.toml",
        &[
            "time.t_end=0.1112",
            "output.every=0.0278",
            "output.checkpoint_every=0.0556",
            "discretisation.dx=0.0148",
            "bodies[0].free=[\"x\", \"y\", \"yaw\"]",
        ],
        &["series.csv", "bodies.csv"],
    );
}

#[test]
fn a_refined_run_whose_box_moves_restarts_bit_for_bit() {
    // The box crosses the lattice at 0.5 m/s: children made and fine particles deleted between
    // the checkpoint and the end, so the levels' counts, ids, roles and the parents' flags go
    // through the checkpoint (and a level whose lists a creation left stale).
    restart_is_exact(
        "tg-refined",
        "cases/taylor_green_refined.toml",
        &[
            "time.t_end=0.1",
            "output.every=0.025",
            "output.checkpoint_every=0.05",
            "refinement.velocity=[0.5, 0.3]",
        ],
        &["series.csv"],
    );
}

#[test]
fn a_refined_fish_restarts_bit_for_bit() {
    // Two levels following the free fish: every level's copy of the body and its ghosts.
    restart_is_exact(
        "fish-refined",
        "cases/fish_refined.toml",
        &[
            "refinement.levels=1",
            "time.t_end=0.0556",
            "output.every=0.0139",
            "output.checkpoint_every=0.0278",
        ],
        &["series.csv", "bodies.csv"],
    );
}

#[test]
fn a_checkpoint_of_another_case_or_version_is_refused() {
    let dir = tmp("refuse");
    let sets = ["time.t_end=0.02", "output.every=0.01", "output.checkpoint_every=0.01"].map(String::from);
    let case = Case::load(Path::new("cases/taylor_green.toml"), &sets).unwrap();
    run::run(&case, &opts(&dir)).unwrap();
    let cp = checkpoints(&dir).remove(0);
    let other = Case::load(Path::new("cases/taylor_green.toml"), &["fluid.nu=0.02".to_string()]).unwrap();
    let e = deltafish::output::checkpoint::read(&cp, Some(&other))
        .err()
        .expect("another case is refused")
        .to_string();
    assert!(
        e.contains("is from case `taylor_green`") && e.contains("case hash"),
        "{e}"
    );
    // Another version: rewrite the header's version.
    let bytes = std::fs::read(&cp).unwrap();
    let text = String::from_utf8_lossy(&bytes[..bytes.iter().position(|&b| b == b'\n').unwrap()]).to_string();
    let forged = text.replace(
        &format!("\"deltafish_version\":\"{}\"", deltafish::VERSION),
        "\"deltafish_version\":\"0.0.1\"",
    );
    assert_ne!(forged, text);
    let mut out = forged.into_bytes();
    out.extend_from_slice(&bytes[text.len()..]);
    let cp2 = dir.join("forged.dfc");
    std::fs::write(&cp2, out).unwrap();
    let e = deltafish::output::checkpoint::read(&cp2, None)
        .err()
        .expect("another version is refused")
        .to_string();
    assert!(
        e.contains("written by deltafish 0.0.1") && e.contains("only resumed by the version that wrote it"),
        "{e}"
    );
    // A damaged file is refused, not a panic.
    std::fs::write(&cp2, &bytes[..bytes.len() / 2]).unwrap();
    let e = deltafish::output::checkpoint::read(&cp2, None)
        .err()
        .expect("a truncated checkpoint is refused")
        .to_string();
    assert!(e.contains("truncated"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
