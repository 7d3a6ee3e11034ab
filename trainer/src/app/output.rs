//! Reading inputs with a size cap, and writing results atomically (a
//! temporary file in the same directory, flushed, then renamed) into run
//! directories that no two runs share.

use crate::error::{Error, Result};
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};

/// The bytes of `path`, a regular file of at most `limit` bytes (`what`
/// names it in the refusal). A FIFO or `/dev/zero` is refused, not read
/// forever.
///
/// # Errors
/// [`Error::Io`], or [`Error::Invalid`] for a file that is not regular or
/// too large.
pub fn read_capped(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    let not_regular = || Error::invalid(format!("{} is not a regular file", path.display()));
    // Checked before opening too: opening a FIFO blocks until a writer
    // comes; checked again on the open file, which is what is read.
    if !std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .is_file()
    {
        return Err(not_regular());
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let metadata = file.metadata().map_err(|e| Error::io(path, e))?;
    if !metadata.is_file() {
        return Err(not_regular());
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(Error::invalid(format!(
            "{} is larger than the {limit} bytes {what} may have",
            path.display()
        )));
    }
    Ok(bytes)
}

/// Creates `dir` and its parents.
///
/// # Errors
/// [`Error::Io`].
pub fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// `path`'s temporary sibling: hidden, named by the process, and with the
/// same extension (the figure writer picks its format by it).
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let extension = path
        .extension()
        .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    path.with_file_name(format!(".{name}.{}.tmp{extension}", std::process::id()))
}

/// Produces `path` through `make`, which writes a temporary sibling; the
/// sibling is renamed onto `path` only when `make` succeeded, so `path`
/// holds a complete result or what it held before.
///
/// # Errors
/// `make`'s error, or [`Error::Io`] of the rename.
pub fn atomically(path: &Path, make: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    // A missing directory named as the system names it, rather than by
    // whichever writer `make` runs (the figure backend's is a debug dump).
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent {
        std::fs::metadata(dir).map_err(|e| Error::io(dir, e))?;
    }
    let temporary = temporary(path);
    let outcome = make(&temporary)
        .and_then(|()| std::fs::rename(&temporary, path).map_err(|e| Error::io(path, e)));
    if outcome.is_err() {
        // Best effort: the temporary name is the only trace left.
        let _ = std::fs::remove_file(&temporary);
    }
    outcome
}

/// Writes `contents` to `path` atomically.
///
/// ```
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("summary.json");
/// trainer::app::write_file(&path, b"{}")?;
/// assert_eq!(std::fs::read(&path)?, b"{}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`Error::Io`]: `path` is then untouched.
pub fn write_file(path: &Path, contents: &[u8]) -> Result<()> {
    atomically(path, |temporary| {
        let mut file = std::fs::File::create(temporary).map_err(|e| Error::io(path, e))?;
        file.write_all(contents)
            .and_then(|()| file.sync_all())
            .map_err(|e| Error::io(path, e))
    })
}

/// A new directory `base/<unix time>-<seed>-<n>` with the least `n` not
/// taken: created with `create_dir`, which fails when it exists, so two
/// runs never share one, even when they start in the same second.
///
/// # Errors
/// [`Error::Io`].
pub fn new_run_dir(base: &Path, seed: u64) -> Result<PathBuf> {
    create_dir(base)?;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    for n in 0u32.. {
        let dir = base.join(format!("{now}-{seed}-{n}"));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(Error::io(dir, e)),
        }
    }
    Err(Error::invalid(format!(
        "no free run directory under {}",
        base.display()
    )))
}

/// The lock file of a run directory in use.
const LOCK: &str = ".pidtune-lock";

/// An output directory held by one run: created if missing, refused while
/// another run holds it (an advisory lock on its lock file, which the
/// system releases when the holder ends, `kill -9` included) or when it
/// holds files of an earlier run — whose `summary.json` and `gains.bin`
/// would otherwise pass for this run's — unless `replace` asks to empty it
/// first. The lock goes when the run ends (when this is dropped).
#[derive(Debug)]
pub struct RunDir {
    path: PathBuf,
    /// Holds the lock while open.
    _lock: std::fs::File,
}

impl RunDir {
    /// Claims `path` for one run.
    ///
    /// # Errors
    /// [`Error::Invalid`] for a directory in use or holding files (without
    /// `replace`), [`Error::Io`].
    pub fn claim(path: &Path, replace: bool) -> Result<Self> {
        let held = Self::lock(path)?;
        held.empty_unless_new(replace)?;
        Ok(held)
    }

    /// Claims `out`, or without it a new `runs/<unix time>-<seed>-<n>`
    /// ([`new_run_dir`]).
    ///
    /// # Errors
    /// As [`RunDir::claim`] and [`new_run_dir`].
    pub fn claim_or_new(out: Option<&Path>, seed: u64, replace: bool) -> Result<Self> {
        match out {
            Some(dir) => Self::claim(dir, replace),
            None => Self::claim(&new_run_dir(Path::new("runs"), seed)?, replace),
        }
    }

    /// Holds `path` against other runs for a command that regenerates a
    /// fixed set of files there (`map`, `suite`, `reproduce`), each written
    /// atomically, or continues the run there (`tune --resume`): what it
    /// held stays.
    ///
    /// # Errors
    /// [`Error::Invalid`] for a directory in use, [`Error::Io`].
    pub fn lock(path: &Path) -> Result<Self> {
        create_dir(path)?;
        let lock = path.join(LOCK);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock)
            .map_err(|e| Error::io(&lock, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(Error::invalid(format!(
                    "{} is in use by another run",
                    path.display()
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(Error::io(lock, e)),
        }
        Ok(Self {
            path: path.to_path_buf(),
            _lock: file,
        })
    }

    fn empty_unless_new(&self, replace: bool) -> Result<()> {
        let entries = std::fs::read_dir(&self.path).map_err(|e| Error::io(&self.path, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(&self.path, e))?;
            if entry.file_name() == LOCK {
                continue;
            }
            if !replace {
                let unfinished = self.path.join(super::tune::JOURNAL).is_file();
                return Err(Error::invalid(if unfinished {
                    format!(
                        "{} holds an unfinished run: `pidtune tune --resume {0}` continues it, --replace empties it",
                        self.path.display()
                    )
                } else {
                    format!(
                        "{} holds files of an earlier run: choose a new --out, or --replace to empty it first",
                        self.path.display()
                    )
                }));
            }
            let item = entry.path();
            let removed = if entry.file_type().is_ok_and(|t| t.is_dir()) {
                std::fs::remove_dir_all(&item)
            } else {
                std::fs::remove_file(&item)
            };
            removed.map_err(|e| Error::io(item, e))?;
        }
        Ok(())
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(self.path.join(LOCK));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_dir_holds_one_run() {
        let base = tempfile::tempdir().unwrap();
        let dir = base.path().join("run");
        let held = RunDir::claim(&dir, false).unwrap();
        assert!(RunDir::claim(&dir, true).is_err(), "in use");
        std::fs::write(dir.join("summary.json"), b"{}").unwrap();
        drop(held);
        let refused = RunDir::claim(&dir, false).unwrap_err().to_string();
        assert!(refused.contains("earlier run"), "{refused}");
        std::fs::create_dir(dir.join("seed-1")).unwrap();
        let replaced = RunDir::claim(&dir, true).unwrap();
        let left: Vec<_> = std::fs::read_dir(replaced.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "only the lock");
        drop(replaced);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        // A regenerating command only locks: files stay, a second waits.
        std::fs::write(dir.join("map.csv"), b"x").unwrap();
        let locked = RunDir::lock(&dir).unwrap();
        assert!(RunDir::lock(&dir).is_err());
        assert!(dir.join("map.csv").exists());
        drop(locked);
        assert!(RunDir::lock(&dir).is_ok());
    }

    #[test]
    fn run_dirs_are_never_shared() {
        let base = tempfile::tempdir().unwrap();
        let a = new_run_dir(base.path(), 7).unwrap();
        let b = new_run_dir(base.path(), 7).unwrap();
        assert_ne!(a, b);
        assert!(a.is_dir() && b.is_dir());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("gains.h");
        write_file(&path, b"old").unwrap();
        let failed = atomically(&path, |t| {
            std::fs::write(t, b"partial").unwrap();
            Err(Error::invalid("disk full"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
