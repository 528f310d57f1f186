//! Hostile and careless input (issue 26): each is refused with exit 2 and a message naming the
//! field and its limit, before anything is built or written, under an address-space limit of
//! 1 GB (the default fish, run or explained, fits in 0.4 GB: measured with prlimit); signals end
//! a run as an interrupted run with exit 128 + the signal; a closed stdout ends `explain` quietly.

mod common;
use common::{fnv1a, only_checkpoint, wait_for_rows};
use std::process::{Command, Stdio};

/// The address-space limit every hostile input runs under (bytes).
const AS_LIMIT: &str = "1000000000";

fn deltafish_limited(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new("prlimit")
        .arg(format!("--as={AS_LIMIT}"))
        .arg(env!("CARGO_BIN_EXE_deltafish"))
        .args(args)
        .env_remove("DELTAFISH_MAX_PARTICLES")
        .output()
        .expect("prlimit (util-linux)");
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn tempdir(tag: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("deltafish-hostile-{}-{tag}", std::process::id()))
}

/// (case, --set values, texts the message must hold)
const REFUSED: &[(&str, &[&str], &[&str])] = &[
    (
        "cases/fish.toml",
        &["discretisation.dx=1e-6"],
        &["discretisation.dx", "1e-6", "budget of 5000000", "--max-particles"],
    ),
    (
        "cases/fish.toml",
        &["domain.max=[1e6,1e6]"],
        &["discretisation.dx", "budget"],
    ),
    (
        "cases/fish.toml",
        &["discretisation.skin=1e300"],
        &["discretisation.skin", "1e300", "at most 1"],
    ),
    (
        "cases/fish.toml",
        &["output.every=1e-300"],
        &["output.every", "1e-300", "output rows"],
    ),
    (
        "cases/fish.toml",
        &["output.every=1e-6"],
        &["output.every", "more than 1e6"],
    ),
    (
        "cases/fish.toml",
        &["bodies[0].undulation.period=1e-10"],
        &["bodies[0].undulation.period", "1e-10"],
    ),
    (
        "cases/fish.toml",
        &["fluid.c0_factor=1e-6"],
        &["fluid.c0_factor", "at least 1"],
    ),
    (
        "cases/fish.toml",
        &["bodies[0].mass=1e-300"],
        &["bodies[0].mass", "1e-300"],
    ),
    (
        "cases/fish.toml",
        &["bodies[0].mass=0.1"],
        &["bodies[0].mass", "at least 1 %"],
    ),
    (
        "cases/fish.toml",
        &["bodies[0].undulation.period=0.01"],
        &["bodies[0].undulation.period", "20 time steps"],
    ),
    (
        "cases/fish.toml",
        &["fluid.c0_factor=0.5"],
        &["fluid.c0_factor", "at least 1"],
    ),
    (
        "cases/fish.toml",
        &["discretisation.skin=2"],
        &["discretisation.skin", "at most 1"],
    ),
    (
        "cases/fish.toml",
        &["bodies[0].name=\"a,b c\""],
        &["bodies[0].name", "letters, digits"],
    ),
    (
        "cases/fish.toml",
        &["bodies[0].name=\"\""],
        &["bodies[0].name", "1–64 characters"],
    ),
    ("cases/fish.toml", &["bodies[0].name=\"../../x\""], &["bodies[0].name"]),
    (
        "cases/fish.toml",
        &["walls[0].name=\".hidden\""],
        &["walls[0].name", "not starting with `.`"],
    ),
    ("cases/fish.toml", &["name=\"a/b\""], &["`name`", "letters, digits"]),
    (
        "cases/dam_break.toml",
        &["diagnostics.probes[0].name=\"a,b\\nc [Pa]\""],
        &["diagnostics.probes[0].name"],
    ),
    (
        "cases/dam_break.toml",
        &["diagnostics.probes[1].name=\"dc_p1\""],
        &["diagnostics.probes[5].name", "\"dc_p1\"", "two probes"],
    ),
    (
        "cases/dam_break.toml",
        &["diagnostics.probes[0].name=\"t\""],
        &["diagnostics.probes[0].name", "series column"],
    ),
    (
        "cases/dam_break.toml",
        &["diagnostics.probes[0].name=\"front_x\""],
        &["diagnostics.probes[0].name", "series column"],
    ),
    (
        "cases/hydrostatic.toml",
        &["fluid.blocks=[[0.0,0.0,0.5,0.5],[0.25,0.0,1.0,0.5]]"],
        &["fluid.blocks[1]", "overlaps fluid.blocks[0]"],
    ),
    (
        "cases/fish_school.toml",
        &["bodies[1].head=[1.2,0.75]"],
        &["bodies[1].head", "overlaps body `leader`"],
    ),
    (
        "cases/dam_break.toml",
        &["check[0].quantity=\"no_such_column\""],
        &["check[0].quantity", "no_such_column"],
    ),
    (
        "cases/dam_break.toml",
        &["check[0].curve=\"missing.csv\"", "check[0].kind=\"curve\""],
        &["check[0].curve", "missing.csv"],
    ),
];

#[test]
fn hostile_cases_are_refused_within_memory_and_write_nothing() {
    let body_name = "x".repeat(300);
    let long = format!("bodies[0].name=\"{body_name}\"");
    let deep = format!("{}=1", vec!["a"; 65_000].join("."));
    let mut all: Vec<(&str, Vec<String>, Vec<&str>)> = REFUSED
        .iter()
        .map(|(c, s, n)| (*c, s.iter().map(|x| x.to_string()).collect(), n.to_vec()))
        .collect();
    all.push(("cases/fish.toml", vec![long], vec!["bodies[0].name", "1–64 characters"]));
    all.push(("cases/fish.toml", vec![deep], vec!["at most 8 dotted parts"]));
    for (i, (case, sets, needles)) in all.iter().enumerate() {
        for cmd in ["run", "explain", "check"] {
            let dir = tempdir(&format!("{i}-{cmd}"));
            let mut args = vec![cmd, case];
            let d = dir.to_string_lossy().into_owned();
            if cmd != "explain" {
                args.extend(["--out", d.as_str()]);
            }
            if cmd == "run" {
                args.push("--headless");
            }
            for s in sets {
                args.extend(["--set", s.as_str()]);
            }
            let (code, err) = deltafish_limited(&args);
            let shown: Vec<String> = sets.iter().map(|s| s.chars().take(60).collect()).collect();
            assert_eq!(code, Some(2), "{case} {shown:?} ({cmd}): exit {code:?}, stderr: {err}");
            for n in needles {
                assert!(err.contains(n), "{case} {shown:?} ({cmd}): `{n}` not in: {err}");
            }
            assert!(!err.contains("panicked"), "{err}");
            assert!(!dir.exists(), "{case} {shown:?} ({cmd}) wrote {}", dir.display());
        }
    }
}

#[test]
fn the_particle_budget_is_raised_only_by_whoever_runs_it() {
    // fish at L/Δx 50: 85 006 particles; a budget of 50 000 refuses it, naming the budget.
    let (code, err) = deltafish_limited(&[
        "explain",
        "cases/fish.toml",
        "--set",
        "discretisation.dx=0.0074",
        "--max-particles",
        "50000",
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("budget of 50000"), "{err}");
    let (code, err) = deltafish_limited(&["explain", "cases/fish.toml", "--set", "discretisation.dx=0.0074"]);
    assert_eq!(code, Some(0), "{err}");
    // The estimate bounds the built count from above, within a factor 1.5, for every case (a
    // refined case's every level).
    for entry in std::fs::read_dir("cases").unwrap() {
        let path = entry.unwrap().path();
        let case = deltafish::setup::load(&path, &[]).unwrap();
        let n = match &case.refinement {
            None => deltafish::setup::particles_and_bodies(&case).0.len(),
            Some(r) => deltafish::refine::Hierarchy::new(&case, &r.refinement())
                .unwrap()
                .levels
                .iter()
                .map(|l| l.solver.parts.len())
                .sum(),
        } as f64;
        let est = case.particle_estimate();
        assert!(
            est >= n && est <= 1.5 * n,
            "{}: estimate {est} against {n} built",
            path.display()
        );
    }
}

#[test]
fn bench_refuses_empty_sizes_and_threads() {
    for a in [["--sizes", "0"], ["--threads", "0"], ["--steps", "0"]] {
        let (code, err) = deltafish_limited(&["bench", a[0], a[1]]);
        assert_eq!(code, Some(2), "{a:?}: {err}");
        assert!(err.contains(a[0]) && !err.contains("panicked"), "{a:?}: {err}");
    }
    // Any case file is timed as it is, beside Taylor–Green, a row each.
    let out = Command::new(env!("CARGO_BIN_EXE_deltafish"))
        .args([
            "bench",
            "--sizes",
            "400",
            "--threads",
            "1",
            "--steps",
            "1",
            "--cases",
            "cases/fish.toml",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let fish: Vec<&str> = text.lines().filter(|l| l.starts_with("fish ")).collect();
    assert_eq!(fish.len(), 1, "{text}");
    let cols: Vec<&str> = fish[0].split_whitespace().collect();
    assert_eq!(cols[1], "19954", "the fish's own fluid particles: {text}");
    assert!(cols[5].parse::<f64>().unwrap() > 0.0, "{text}");
    assert!(text.lines().any(|l| l.starts_with("taylor_green ")), "{text}");
}

#[test]
fn a_closed_stdout_ends_explain_and_check_quietly() {
    let dir = tempdir("pipe");
    let d = dir.to_string_lossy().into_owned();
    let check = [
        "check",
        "cases/taylor_green.toml",
        "--out",
        &d,
        "--set",
        "time.t_end=0.05",
    ];
    for args in [&["explain", "cases/fish_school.toml"][..], &check[..]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_deltafish"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take()); // the reader goes away before the first line
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("panicked") && !err.contains("error"), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `deltafish run cases/taylor_green.toml --out DIR ARGS...` under the address-space limit.
fn tg(dir: &str, args: &[&str]) -> (Option<i32>, String) {
    let mut a = vec!["run", "cases/taylor_green.toml", "--out", dir];
    a.extend_from_slice(args);
    deltafish_limited(&a)
}

/// A Taylor–Green run to t = 0.01 s into `dir`, under the address-space limit.
fn short_run(dir: &str) -> (Option<i32>, String) {
    deltafish_limited(&[
        "run",
        "cases/taylor_green.toml",
        "--headless",
        "--out",
        dir,
        "--set",
        "time.t_end=0.01",
    ])
}

/// A Taylor–Green run to t = 100 s into `dir`, returned once it is stepping (its series has a
/// row beyond the header); stderr piped.
fn long_run(dir: &std::path::Path) -> std::process::Child {
    let d = dir.to_string_lossy().into_owned();
    let child = Command::new(env!("CARGO_BIN_EXE_deltafish"))
        .args([
            "run",
            "cases/taylor_green.toml",
            "--headless",
            "--out",
            &d,
            "--set",
            "time.t_end=100",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_rows(dir, 2);
    child
}

#[cfg(unix)]
#[test]
fn sigterm_and_sighup_end_a_run_as_an_interrupted_run() {
    for (sig, name, code) in [(15, "SIGTERM", 143), (1, "SIGHUP", 129), (2, "SIGINT", 130)] {
        let dir = tempdir(&format!("sig{sig}"));
        let mut child = long_run(&dir);
        let series = dir.join("series.csv");
        let ok = Command::new("kill")
            .args([format!("-{sig}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let status = child.wait().unwrap();
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(code), "{name}: {err}");
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
        assert_eq!(run["ending"], format!("interrupted ({name})"), "{name}");
        let text = std::fs::read_to_string(&series).unwrap();
        assert!(text.ends_with('\n'), "{name}: the last row is whole");
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// A run of `args` whose files may not grow past `limit` bytes (RLIMIT_FSIZE, SIGXFSZ ignored:
/// writes past it fail with EFBIG, as a full disk fails them with ENOSPC).
#[cfg(unix)]
fn run_with_file_size_limit(args: &[&str], limit: u64) -> std::process::Output {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_deltafish"));
    cmd.args(args);
    unsafe {
        cmd.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: limit,
                rlim_max: limit,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            Ok(())
        });
    }
    cmd.output().unwrap()
}

#[cfg(unix)]
#[test]
fn a_recording_that_cannot_be_written_stops_the_run_with_exit_3() {
    // Each Taylor–Green frame is ≈ 0.2 MB of recording: at a 1 MB limit the recording fails
    // within a few frames while series.csv (a few kB) still fits.
    let dir = tempdir("rrd-full");
    let d = dir.to_string_lossy().into_owned();
    let out = run_with_file_size_limit(
        &[
            "run",
            "cases/taylor_green.toml",
            "--out",
            &d,
            "--set",
            "time.t_end=1.0",
            "--set",
            "output.every=0.005",
        ],
        1 << 20,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("recording.rrd") && !err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn a_full_disk_stops_the_run_with_exit_3_and_whole_rows() {
    // RLIMIT_FSIZE stands in for a full disk wherever the test runs (no mount needed): writes
    // past 16 kB fail with EFBIG (SIGXFSZ ignored, as a full disk gives ENOSPC, not a signal).
    let dir = tempdir("fsize");
    let d = dir.to_string_lossy().into_owned();
    let args = [
        "run",
        "cases/taylor_green.toml",
        "--headless",
        "--out",
        &d,
        "--set",
        "output.every=0.0005",
        "--set",
        "time.t_end=0.5",
    ];
    let out = run_with_file_size_limit(&args, 16 << 10);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("series.csv") && !err.contains("panicked"), "{err}");
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    assert!(
        text.len() <= 16 << 10 && text.ends_with('\n'),
        "rows whole: {} bytes",
        text.len()
    );
    let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert!(
        run["ending"].as_str().unwrap_or("").starts_with("output failed"),
        "{}",
        run["ending"]
    );
    // A checkpoint (≈ 0.5 MB) that cannot be written: exit 3 naming it, no .tmp left.
    let out = run_with_file_size_limit(
        &[
            "run",
            "cases/taylor_green.toml",
            "--headless",
            "--out",
            &d,
            "--set",
            "output.checkpoint_every=0.02",
        ],
        100 << 10,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains(".dfc"), "{err}");
    let left: Vec<_> = std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert!(left.is_empty(), "nothing left in checkpoints/: {left:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_second_run_into_a_busy_directory_is_refused() {
    let dir = tempdir("busy");
    let d = dir.to_string_lossy().into_owned();
    let mut first = long_run(&dir);
    let before = std::fs::read(dir.join("series.csv")).unwrap();
    let (code, err) = deltafish_limited(&["run", "cases/taylor_green.toml", "--headless", "--out", &d]);
    first.kill().ok();
    first.wait().ok();
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("in use by another deltafish run") && err.contains(&format!("pid {}", first.id())),
        "{err}"
    );
    let after = std::fs::read(dir.join("series.csv")).unwrap();
    assert!(
        after.starts_with(&before),
        "the second run touched the first one's series"
    );
    // The killed run's lock is gone with it: the directory is free again.
    let (code, err) = short_run(&d);
    assert_eq!(code, Some(0), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn a_planted_symlink_is_refused_and_its_target_left_untouched() {
    for name in ["series.csv", "run.json", "checkpoints", "vtk/x.vtp"] {
        let dir = tempdir(&format!("link-{}", name.replace('/', "_")));
        std::fs::create_dir_all(dir.join("vtk")).unwrap();
        let target = dir.with_extension("target");
        std::fs::write(&target, b"precious").unwrap();
        std::os::unix::fs::symlink(&target, dir.join(name)).unwrap();
        let d = dir.to_string_lossy().into_owned();
        let (code, err) = short_run(&d);
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(
            err.contains("is a symbolic link") && err.contains(name.rsplit('/').next().unwrap()),
            "{name}: {err}"
        );
        assert_eq!(
            std::fs::read(&target).unwrap(),
            b"precious",
            "{name}: the target was written"
        );
        assert!(
            !dir.join(".deltafish.lock").exists(),
            "{name}: a refusal leaves nothing behind"
        );
        std::fs::remove_dir_all(&dir).ok();
        std::fs::remove_file(&target).ok();
    }
}

/// A checkpoint whose header (the first line's JSON) `edit` changes, with its checksum
/// recomputed, so that only the field checks can refuse it.
fn resealed(file: &[u8], edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let nl = file.iter().position(|&b| b == b'\n').unwrap();
    let mut h: serde_json::Value = serde_json::from_slice(&file[..nl]).unwrap();
    edit(&mut h);
    let mut out = serde_json::to_vec(&h).unwrap();
    out.extend_from_slice(&file[nl..file.len() - 8]);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

#[test]
fn hostile_checkpoints_are_refused_before_anything_is_built() {
    let dir = tempdir("ckpt");
    let d = dir.to_string_lossy().into_owned();
    let (code, err) = deltafish_limited(&[
        "run",
        "cases/taylor_green.toml",
        "--headless",
        "--out",
        &d,
        "--set",
        "time.t_end=0.02",
        "--set",
        "output.every=0.01",
        "--set",
        "output.checkpoint_every=0.02",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (good, nl) = only_checkpoint(&dir);
    let mut flipped = good.clone();
    flipped[nl + 100] ^= 0x40;
    let case_with = |from: &str, to: &str| {
        resealed(&good, |h| {
            let text = h["case_toml"].as_str().unwrap().replace(from, to);
            assert_ne!(text, h["case_toml"].as_str().unwrap(), "{from} not in the stored case");
            h["case_hash"] = format!("{:016x}", fnv1a(text.as_bytes())).into();
            h["case_toml"] = text.into();
        })
    };
    let dx_line = {
        let h: serde_json::Value = serde_json::from_slice(&good[..nl]).unwrap();
        let toml = h["case_toml"].as_str().unwrap().to_string();
        toml.lines().find(|l| l.starts_with("dx =")).unwrap().to_string()
    };
    let mut kind = good.clone();
    kind[nl + 1 + 8] = 7; // particle 0's kind
    let kind = resealed(&kind, |_| {});
    let bad: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty", Vec::new(), "no header line"),
        ("half", good[..good.len() / 2].to_vec(), "truncated or damaged"),
        ("flipped byte", flipped, "checksum"),
        (
            "n = 10¹²",
            resealed(&good, |h| h["n"] = 1_000_000_000_000u64.into()),
            "truncated or damaged",
        ),
        (
            "10¹⁸ series rows",
            resealed(&good, |h| h["series_rows"] = 1_000_000_000_000_000_000u64.into()),
            "2⁶⁴",
        ),
        (
            "t = −1e300",
            resealed(&good, |h| h["t"] = (-1e300).into()),
            "outside what its case allows",
        ),
        (
            "step past the budget",
            resealed(&good, |h| h["step"] = u64::MAX.into()),
            "outside what its case allows",
        ),
        ("a kind of 7", kind, "kind 7"),
        (
            "dx = 1e-6 in the stored case",
            case_with(&dx_line, "dx = 1e-6"),
            "budget",
        ),
    ];
    for (what, bytes, needle) in bad {
        let path = dir.join("checkpoints").join("hostile.dfc");
        std::fs::write(&path, &bytes).unwrap();
        let p = path.to_string_lossy().into_owned();
        let out = dir.join("resumed");
        let (code, err) = deltafish_limited(&["resume", &p, "--headless", "--out", &out.to_string_lossy()]);
        assert_eq!(code, Some(2), "{what}: {err}");
        assert!(
            err.contains(needle) && err.contains("hostile.dfc"),
            "{what}: `{needle}` not in {err}"
        );
        assert!(!err.contains("panicked"), "{what}: {err}");
        assert!(!out.exists(), "{what}: wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn inspect_reports_empty_truncated_and_lying_recordings() {
    let dir = tempdir("inspect");
    let d = dir.to_string_lossy().into_owned();
    let (code, err) = tg(&d, &["--set", "time.t_end=0.05", "--set", "output.every=0.01"]);
    assert_eq!(code, Some(0), "{err}");
    let good = std::fs::read(dir.join("recording.rrd")).unwrap();
    let inspect = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = Command::new("prlimit")
            .arg(format!("--as={AS_LIMIT}"))
            .arg(env!("CARGO_BIN_EXE_deltafish"))
            .args(["inspect", &p.to_string_lossy()])
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, out, err) = inspect("whole.rrd", &good);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("/fluid"), "{out}");
    let (code, _, err) = inspect("empty.rrd", b"");
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("empty"), "{err}");
    let (code, out, err) = inspect("half.rrd", &good[..good.len() / 2]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("cut short") && err.contains("what could be read"), "{err}");
    assert!(out.contains("frames"), "what could be read is listed: {out}");
    // A stream header, then one message header claiming 5 GB: refused from the framing alone.
    let mut liar = good[..12].to_vec();
    liar.extend_from_slice(&2u64.to_le_bytes());
    liar.extend_from_slice(&(5u64 << 30).to_le_bytes());
    liar.resize(128, 0);
    let (code, _, err) = inspect("liar.rrd", &liar);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("claims 5368709120 bytes") && !err.contains("memory"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn sigterm_with_checkpoints_on_leaves_a_checkpoint_that_resumes_bit_for_bit() {
    let sets = [
        "discretisation.dx=0.01",
        "time.t_end=0.3",
        "output.every=0.01",
        "output.checkpoint_every=0.3",
    ];
    let run_args = |dir: &std::path::Path| {
        let mut a: Vec<String> = ["run", "cases/taylor_green.toml", "--headless", "--out"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.push(dir.to_string_lossy().into_owned());
        for s in sets {
            a.extend(["--set".to_string(), s.to_string()]);
        }
        a
    };
    let whole = tempdir("ck-whole");
    let out = Command::new(env!("CARGO_BIN_EXE_deltafish"))
        .args(run_args(&whole))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let cut = tempdir("ck-cut");
    let mut child = Command::new(env!("CARGO_BIN_EXE_deltafish"))
        .args(run_args(&cut))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_rows(&cut, 4);
    Command::new("kill")
        .args(["-15", &child.id().to_string()])
        .status()
        .unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(143));
    let cps: Vec<_> = std::fs::read_dir(cut.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(
        cps.len(),
        1,
        "one checkpoint, where the signal stopped the run: {cps:?}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_deltafish"))
        .args(["resume", &cps[0].to_string_lossy(), "--headless"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        std::fs::read(whole.join("series.csv")).unwrap(),
        std::fs::read(cut.join("series.csv")).unwrap(),
        "the interrupted and resumed run's series equals the uninterrupted one"
    );
    std::fs::remove_dir_all(&whole).ok();
    std::fs::remove_dir_all(&cut).ok();
}

#[test]
fn a_reused_directory_is_cleared_by_its_manifest_and_a_foreign_file_is_refused() {
    let dir = tempdir("reuse");
    let d = dir.to_string_lossy().into_owned();
    // A file no deltafish run wrote, under an output name: refused, left as it was.
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("series.csv"), b"mine").unwrap();
    let (code, err) = short_run(&d);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("series.csv") && err.contains("did not create"), "{err}");
    assert_eq!(std::fs::read(dir.join("series.csv")).unwrap(), b"mine");
    assert!(!dir.join(".deltafish.lock").exists(), "the refusal left its lock file");
    std::fs::remove_file(dir.join("series.csv")).unwrap();
    // A run with a recording and checkpoints, then a headless one without: the first run's
    // recording and checkpoints go, and the manifest lists what is there.
    let (code, err) = tg(
        &d,
        &["--set", "time.t_end=0.02", "--set", "output.checkpoint_every=0.02"],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(dir.join("recording.rrd").exists() && dir.join("checkpoints").read_dir().unwrap().count() == 1);
    let (code, err) = tg(&d, &["--headless", "--no-clobber"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--no-clobber") && dir.join("recording.rrd").exists(),
        "{err}"
    );
    let (code, err) = short_run(&d);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        !dir.join("recording.rrd").exists(),
        "the previous run's recording was cleared"
    );
    assert_eq!(
        dir.join("checkpoints").read_dir().unwrap().count(),
        0,
        "and its checkpoints"
    );
    let run: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    let files: Vec<&str> = run["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(files, ["case.toml", "run.json", "series.csv"], "the manifest");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_refused_start_leaves_no_directory_behind() {
    // The recording's path cannot be made: refused after the lock was taken, and the output
    // directory the run made for itself is gone again.
    let dir = tempdir("undo");
    let d = dir.to_string_lossy().into_owned();
    let (code, err) = tg(&d, &["--save", "/proc/deltafish-no/rec.rrd"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("/proc/deltafish-no"), "{err}");
    assert!(!dir.exists(), "{} was left behind", dir.display());
}
