//! The output directory's guard: one run at a time (an advisory `flock` on
//! `DIR/.deltafish.lock`, held for the whole run and released by the kernel when the process
//! ends, however it ends), and no symbolic link anywhere among the names a run writes, so a
//! link planted in a shared directory cannot redirect a write onto another file.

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
