//! The file-system helpers below the application layer: reading inputs
//! with a size cap, writing results atomically (a temporary file in the
//! same directory, flushed, then renamed), and checking before any work
//! that no output path is an input or unwritable — or holds a file
//! pidtune did not write ([`record`]: every output is recorded in its
//! directory, and only a recorded, unchanged file is ever replaced).

mod record;

pub use record::{RECORD, foreign, forget};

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
/// holds a complete result or what it held before, and only when `path`
/// is free or holds what pidtune wrote there ([`foreign`]); the directory's
/// record then names the new file.
///
/// # Errors
/// `make`'s error, [`Error::Invalid`] for a file pidtune did not write, or
/// [`Error::Io`] of the rename.
pub fn atomically(path: &Path, make: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    // A missing directory named as the system names it, rather than by
    // whichever writer `make` runs (the figure backend's is a debug dump).
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent {
        std::fs::metadata(dir).map_err(|e| Error::io(dir, e))?;
    }
    let temporary = temporary(path);
    let outcome = make(&temporary).and_then(|()| record::rename_recorded(&temporary, path));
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
/// trainer::fs::write_file(&path, b"{}")?;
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

/// Writes `contents` to `path` atomically, outside the record: the
/// record's own write.
fn replace_with(path: &Path, contents: &[u8]) -> Result<()> {
    let temporary = temporary(path);
    let outcome = std::fs::File::create(&temporary)
        .and_then(|mut file| {
            file.write_all(contents)?;
            file.sync_all()
        })
        .and_then(|()| std::fs::rename(&temporary, path))
        .map_err(|e| Error::io(path, e));
    if outcome.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    outcome
}

/// Whether `a` and `b` name one file (the same device and inode, so a
/// hard link or another spelling of the path counts too).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        #[cfg(unix)]
        (Ok(x), Ok(y)) => {
            use std::os::unix::fs::MetadataExt as _;
            x.dev() == y.dev() && x.ino() == y.ino()
        }
        #[cfg(not(unix))]
        (Ok(_), Ok(_)) => std::fs::canonicalize(a).ok() == std::fs::canonicalize(b).ok(),
        _ => std::path::absolute(a).ok() == std::path::absolute(b).ok(),
    }
}

/// Checks, before any work starts, that each of `outputs` (files a command
/// will write, each named by the flag that gives it) can be written: its
/// directory exists and takes a new file, it is not a directory, it holds
/// no file pidtune did not write, no two outputs are one file, and none is
/// one of `inputs` — so a run never
/// fails at its end for a path it could have refused at its start, and an
/// output never overwrites what the run reads.
///
/// # Errors
/// [`Error::Invalid`] naming the flag and the path.
pub fn check_outputs(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<()> {
    for (k, &(flag, path)) in outputs.iter().enumerate() {
        let refuse = |why: String| Err(Error::invalid(format!("{flag} {}: {why}", path.display())));
        if let Some(&(input, _)) = inputs.iter().find(|(_, i)| same_file(path, i)) {
            return refuse(format!(
                "is the input {input}: an output never replaces an input"
            ));
        }
        if let Some(&(other, _)) = outputs[..k].iter().find(|(_, o)| same_file(path, o)) {
            return refuse(format!("is also {other}: give each output its own path"));
        }
        if path.is_dir() {
            return refuse("is a directory: give a file's path".into());
        }
        if let Some(why) = foreign(path)? {
            return refuse(why);
        }
        if path.file_name().is_none() {
            return refuse("names no file".into());
        }
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        match std::fs::metadata(dir) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => return refuse(format!("{} is not a directory", dir.display())),
            Err(e) => return refuse(format!("its directory {}: {e}", dir.display())),
        }
        // The write itself goes through this temporary name: creating it
        // now shows that the directory takes new files (permissions, a
        // read-only mount) before the work, not after it.
        let probe = temporary(path);
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)
        {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return refuse(format!("cannot be written: {e}")),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_are_checked_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        let record = dir.path().join("rec.csv");
        std::fs::write(&record, b"t,u,y").unwrap();
        let loop_file = dir.path().join("rec.loop.toml");
        let inputs = [("the record", record.as_path())];
        check_outputs(&[("--out", &loop_file)], &inputs).unwrap();
        assert!(!loop_file.exists(), "the probe leaves nothing");
        let err =
            |outputs: &[(&str, &Path)]| check_outputs(outputs, &inputs).unwrap_err().to_string();
        assert!(err(&[("--out", &record)]).contains("is the input the record"));
        let spelled = dir.path().join(".").join("rec.csv");
        assert!(err(&[("--out", &spelled)]).contains("input"));
        assert!(err(&[("--out", &loop_file), ("--plot", &loop_file)]).contains("is also --out"));
        assert!(err(&[("--plot", dir.path())]).contains("directory"));
        let under_file = record.join("x.png");
        assert!(err(&[("--plot", &under_file)]).contains("not a directory"));
        let missing = dir.path().join("nowhere").join("x.png");
        assert!(err(&[("--plot", &missing)]).contains("nowhere"));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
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
        let mut left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        left.sort();
        assert_eq!(left, [RECORD, "gains.h"], "no temporary left");
        assert_eq!(
            foreign(&path).unwrap(),
            None,
            "the record still vouches for it"
        );
    }
}
