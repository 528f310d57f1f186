//! The output directory's guard: one run at a time (an advisory `flock` on
//! `DIR/.deltafish.lock`, held for the whole run and released by the kernel when the process
//! ends, however it ends); no symbolic link anywhere among the names a run writes, so a link
//! planted in a shared directory cannot redirect a write onto another file; and a manifest
//! (run.json's `files`) of what each run wrote, so that the next run into the directory clears
//! exactly those files and refuses to write over any file no run wrote.

use std::path::{Path, PathBuf};

/// The names a run writes directly in its output directory (`docs/outputs.md`).
pub const OUTPUT_NAMES: [&str; 7] = [
    "series.csv",
    "bodies.csv",
    "run.json",
    "case.toml",
    "recording.rrd",
    "vtk",
    "checkpoints",
];

/// Why an output directory cannot be used.
#[derive(Debug)]
pub enum Refusal {
    /// Another live process holds the lock (its pid as written in the lock file).
    Busy {
        dir: PathBuf,
        holder: String,
    },
    /// A name the run would write is a symbolic link.
    Link(PathBuf),
    /// A file the run would write over, which no deltafish run in the directory wrote (or,
    /// with `--no-clobber`, which the previous run wrote).
    Foreign {
        path: PathBuf,
        previous: bool,
    },
    Io(PathBuf, std::io::Error),
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::Busy { dir, holder } => write!(
                f,
                "the output directory {} is in use by another deltafish run ({holder}); give another --out",
                dir.display()
            ),
            Refusal::Link(p) => write!(
                f,
                "{} is a symbolic link: deltafish writes its outputs only to files it creates itself, \
                 and follows no link (remove it, or give another --out)",
                p.display()
            ),
            Refusal::Foreign { path, previous: false } => write!(
                f,
                "{} exists and is not in the manifest of a deltafish run in that directory (run.json's `files`): \
                 deltafish does not write over a file it did not create (move it, or give another --out)",
                path.display()
            ),
            Refusal::Foreign { path, previous: true } => write!(
                f,
                "{} holds a previous run's outputs ({} among them) and --no-clobber was given (give another --out, \
                 or leave out --no-clobber to clear that run's files)",
                path.parent().map_or(path.clone(), |p| p.to_path_buf()).display(),
                path.file_name()
                    .map_or(String::new(), |n| n.to_string_lossy().into_owned())
            ),
            Refusal::Io(p, e) => write!(f, "{}: {e}", p.display()),
        }
    }
}

/// The lock on an output directory; dropping it (or the process ending) releases it.
pub struct DirLock {
    _file: std::fs::File,
}

/// Every output name in `dir`, and everything in its `vtk/` and `checkpoints/`, must not be a
/// symbolic link.
pub fn refuse_links(dir: &Path) -> Result<(), Refusal> {
    for name in OUTPUT_NAMES {
        let p = dir.join(name);
        let Ok(m) = std::fs::symlink_metadata(&p) else { continue };
        if m.file_type().is_symlink() {
            return Err(Refusal::Link(p));
        }
        if m.is_dir() {
            let entries = std::fs::read_dir(&p).map_err(|e| Refusal::Io(p.clone(), e))?;
            for e in entries.flatten() {
                if e.file_type().is_ok_and(|t| t.is_symlink()) {
                    return Err(Refusal::Link(e.path()));
                }
            }
        }
    }
    Ok(())
}

/// The files under `dir` a run may write (relative paths): the output names, `recording*.rrd`
/// (a resumed run's recording), and what lies in `vtk/` and `checkpoints/`. Links excluded.
pub fn outputs_present(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return v };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Ok(t) = e.file_type() else { continue };
        if t.is_file()
            && (OUTPUT_NAMES.contains(&name.as_str()) || (name.starts_with("recording") && name.ends_with(".rrd")))
        {
            v.push(name);
        } else if t.is_dir() && (name == "vtk" || name == "checkpoints") {
            for f in std::fs::read_dir(e.path()).into_iter().flatten().flatten() {
                if f.file_type().is_ok_and(|t| t.is_file()) {
                    v.push(format!("{name}/{}", f.file_name().to_string_lossy()));
                }
            }
        }
    }
    v.sort();
    v
}

/// The files the previous run in `dir` lists in its run.json (`files`), if it is a deltafish
/// run.json; each a relative path without `..`.
pub fn previous_manifest(dir: &Path) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("run.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("deltafish_version")?;
    let files = v.get("files")?.as_array()?;
    Some(
        files
            .iter()
            .filter_map(|f| f.as_str())
            .filter(|f| !f.starts_with('/') && !f.split('/').any(|p| p == ".." || p.is_empty()))
            .map(str::to_string)
            .collect(),
    )
}

/// Make `dir` ready for a new run (not a resumed one): every output file in it must be in the
/// previous run's manifest, and those files are removed (with `no_clobber`, any of them is a
/// refusal instead). Call with the lock held.
pub fn clear_previous(dir: &Path, no_clobber: bool) -> Result<(), Refusal> {
    let present = outputs_present(dir);
    if present.is_empty() {
        return Ok(());
    }
    // A run killed before its end listed only the files it meant to write first: the frames
    // and checkpoints it wrote after are known by their own names.
    let manifest = previous_manifest(dir);
    let own_name = |f: &str| match f.split_once('/') {
        Some(("checkpoints", n)) => n.starts_with("step_") && (n.ends_with(".dfc") || n.ends_with(".tmp")),
        Some(("vtk", n)) => n.ends_with(".vtp") || n.ends_with(".pvd"),
        _ => false,
    };
    let ours = |f: &String| manifest.as_ref().is_some_and(|m| m.contains(f) || own_name(f));
    if let Some(f) = present.iter().find(|f| !ours(f)) {
        return Err(Refusal::Foreign {
            path: dir.join(f),
            previous: false,
        });
    }
    if no_clobber {
        return Err(Refusal::Foreign {
            path: dir.join(&present[0]),
            previous: true,
        });
    }
    for f in &present {
        let p = dir.join(f);
        std::fs::remove_file(&p).map_err(|e| Refusal::Io(p.clone(), e))?;
    }
    Ok(())
}

/// Take the directory's lock (creating `dir` if need be) and check it for planted links.
pub fn acquire(dir: &Path) -> Result<DirLock, Refusal> {
    use std::io::{Read, Seek, Write};
    if dir.exists() {
        refuse_links(dir)?; // before the lock file is made: a refusal leaves nothing behind
    }
    std::fs::create_dir_all(dir).map_err(|e| Refusal::Io(dir.to_path_buf(), e))?;
    let path = dir.join(".deltafish.lock");
    if std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(Refusal::Link(path));
    }
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| Refusal::Io(path.clone(), e))?;
    #[cfg(unix)]
    {
        use std::os::unix::io::AsRawFd;
        if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let mut holder = String::new();
            file.read_to_string(&mut holder).ok();
            let holder = holder.trim();
            return Err(Refusal::Busy {
                dir: dir.to_path_buf(),
                holder: if holder.is_empty() {
                    "pid unknown".into()
                } else {
                    holder.to_string()
                },
            });
        }
    }
    file.set_len(0).ok();
    file.rewind().ok();
    write!(file, "pid {}", std::process::id()).ok();
    refuse_links(dir)?;
    Ok(DirLock { _file: file })
}
