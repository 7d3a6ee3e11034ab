//! The record of what pidtune wrote in a directory: `.pidtune-outputs`,
//! one line per file, `SHA-256  name`, the format `sha256sum` prints and
//! checks (`sha256sum -c .pidtune-outputs` in that directory). An output
//! replaces an existing file only when the record names it with the
//! file's present hash: a file the user put there, or one pidtune wrote
//! and someone changed since, is never overwritten.

use crate::error::{Error, Result};
use sha2::{Digest as _, Sha256};
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The name of a directory's record.
pub const RECORD: &str = ".pidtune-outputs";

/// The largest record read (about 40 000 entries).
const RECORD_LIMIT: u64 = 4 << 20;

/// Serialises this process's updates of records: two threads writing into
/// one directory would otherwise each write back a record without the
/// other's file (other processes are kept out by the run lock).
static UPDATES: Mutex<()> = Mutex::new(());

/// A file's SHA-256 as 64 lowercase hex digits.
fn hash(path: &Path) -> Result<String> {
    let mut file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 16];
    loop {
        let n = file.read(&mut buffer).map_err(|e| Error::io(path, e))?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// `path`'s directory and its name in the record.
fn split(path: &Path) -> Result<(PathBuf, String)> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .filter(|n| !n.contains(['\n', '\r']))
        .ok_or_else(|| {
            Error::invalid(format!(
                "{}: pidtune writes only files whose names are UTF-8 on one line",
                path.display()
            ))
        })?;
    Ok((dir, name.to_owned()))
}

/// The entries of `dir`'s record, `(hash, name)`; none when it has no
/// record. A line that does not parse names nothing: a damaged record can
/// only make pidtune refuse a file, never overwrite one.
fn entries(dir: &Path) -> Result<Vec<(String, String)>> {
    let path = dir.join(RECORD);
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(Vec::new());
    }
    let bytes = super::read_capped(&path, RECORD_LIMIT, "pidtune's record of its outputs")?;
    let text = String::from_utf8_lossy(&bytes);
    Ok(text.lines().filter_map(entry).collect())
}

/// One line of a record, `(hash, name)`; `None` for a line that is not one.
fn entry(line: &str) -> Option<(String, String)> {
    let (digest, name) = line.split_once("  ")?;
    (digest.len() == 64 && digest.bytes().all(|b| b.is_ascii_hexdigit()) && !name.is_empty())
        .then(|| (digest.to_ascii_lowercase(), name.to_owned()))
}

/// [`entries`] of a record about to be rewritten: a file of that name
/// holding any line that is not an entry is not one pidtune can rewrite
/// (it is someone's file, or a record damaged past reading), so it is
/// refused rather than replaced.
fn entries_to_update(dir: &Path) -> Result<Vec<(String, String)>> {
    let path = dir.join(RECORD);
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(Vec::new());
    }
    let bytes = super::read_capped(&path, RECORD_LIMIT, "pidtune's record of its outputs")?;
    let text = String::from_utf8_lossy(&bytes);
    text.lines()
        .filter(|line| !line.is_empty())
        .map(|line| {
            entry(line).ok_or_else(|| {
                Error::invalid(format!(
                    "{} is not a record pidtune can update (a line is not `SHA-256  name`): move it",
                    path.display()
                ))
            })
        })
        .collect()
}

/// Writes `dir`'s record (removes it when it holds nothing), sorted by
/// name so that a rerun that writes the same files writes the same record.
fn store(dir: &Path, mut entries: Vec<(String, String)>) -> Result<()> {
    let path = dir.join(RECORD);
    if entries.is_empty() {
        return match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(path, e)),
            _ => Ok(()),
        };
    }
    entries.sort_by(|a, b| a.1.cmp(&b.1).then(a.0.cmp(&b.0)));
    entries.dedup();
    let text: String = entries
        .iter()
        .map(|(digest, name)| format!("{digest}  {name}\n"))
        .collect();
    super::replace_with(&path, text.as_bytes())
}

/// Why `path` may not be written, if it may not: something is there that
/// pidtune did not write, or changed since it did. `None` when it is free
/// or holds a file the record vouches for.
///
/// # Errors
/// [`Error::Io`] reading the file or the record.
pub fn foreign(path: &Path) -> Result<Option<String>> {
    let Ok(metadata) = std::fs::symlink_metadata(path) else {
        return Ok(None);
    };
    let (dir, name) = split(path)?;
    if name == RECORD {
        return Ok(Some("is pidtune's record of its outputs".into()));
    }
    if !metadata.is_file() {
        return Ok(Some(
            "exists and is not a regular file pidtune wrote: move it, or choose another path"
                .into(),
        ));
    }
    let recorded: Vec<String> = entries(&dir)?
        .into_iter()
        .filter(|(_, n)| *n == name)
        .map(|(digest, _)| digest)
        .collect();
    if recorded.is_empty() {
        return Ok(Some(format!(
            "exists and pidtune did not write it (it is not in {}): move it, or choose another path",
            dir.join(RECORD).display()
        )));
    }
    if !recorded.contains(&hash(path)?) {
        return Ok(Some(
            "was written by pidtune but has changed since: move it, or choose another path".into(),
        ));
    }
    Ok(None)
}

/// Renames `temporary` (complete) onto `path`, recording it in the
/// directory's record: first beside the hash of what `path` holds, then
/// alone once the rename is done, so that a run killed between the steps
/// leaves a record that still vouches for whichever file is there.
///
/// # Errors
/// [`Error::Invalid`] when `path` holds a file pidtune did not write;
/// [`Error::Io`].
pub(super) fn rename_recorded(temporary: &Path, path: &Path) -> Result<()> {
    let (dir, name) = split(path)?;
    let digest = hash(temporary)?;
    let _serial = UPDATES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(why) = foreign(path)? {
        return Err(Error::invalid(format!("{}: {why}", path.display())));
    }
    let mut entries = entries_to_update(&dir)?;
    entries.push((digest.clone(), name.clone()));
    store(&dir, entries.clone())?;
    std::fs::rename(temporary, path).map_err(|e| Error::io(path, e))?;
    entries.retain(|(d, n)| *n != name || *d == digest);
    store(&dir, entries)
}

/// Takes `paths` out of their directories' records (a run that ended
/// without results removing what it wrote); a record left empty goes too.
///
/// # Errors
/// [`Error::Io`].
pub fn forget(paths: &[PathBuf]) -> Result<()> {
    let _serial = UPDATES
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    for path in paths {
        let (dir, name) = split(path)?;
        let mut entries = entries_to_update(&dir)?;
        let before = entries.len();
        entries.retain(|(_, n)| *n != name);
        if entries.len() != before {
            store(&dir, entries)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_recorded_unchanged_files_are_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("map.json");
        assert_eq!(foreign(&path).unwrap(), None, "a free path");
        crate::fs::write_file(&path, b"first").unwrap();
        assert_eq!(foreign(&path).unwrap(), None, "pidtune wrote it");
        crate::fs::write_file(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let record = std::fs::read_to_string(dir.path().join(RECORD)).unwrap();
        assert_eq!(record.lines().count(), 1, "{record}");
        assert!(record.ends_with("  map.json\n"), "{record}");

        // Changed by hand: pidtune keeps off it.
        std::fs::write(&path, b"edited").unwrap();
        let refused = crate::fs::write_file(&path, b"third")
            .unwrap_err()
            .to_string();
        assert!(refused.contains("changed since"), "{refused}");
        assert_eq!(std::fs::read(&path).unwrap(), b"edited");

        // Never written by pidtune.
        let mine = dir.path().join("notes.txt");
        std::fs::write(&mine, b"mine").unwrap();
        let refused = crate::fs::write_file(&mine, b"x").unwrap_err().to_string();
        assert!(refused.contains("did not write it"), "{refused}");
        assert_eq!(std::fs::read(&mine).unwrap(), b"mine");
        assert!(foreign(&dir.path().join(RECORD)).unwrap().is_some());

        // Forgotten: the record goes with its last entry.
        std::fs::write(&path, b"second").unwrap();
        forget(std::slice::from_ref(&path)).unwrap();
        assert!(!dir.path().join(RECORD).exists());
        assert!(foreign(&path).unwrap().is_some());
    }

    #[test]
    fn a_damaged_record_vouches_for_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        crate::fs::write_file(&path, b"1").unwrap();
        std::fs::write(dir.path().join(RECORD), b"not a record\n").unwrap();
        assert!(foreign(&path).unwrap().is_some());
        // Nor is it rewritten: it may be someone's file of that name.
        let other = dir.path().join("b.csv");
        let refused = crate::fs::write_file(&other, b"2").unwrap_err().to_string();
        assert!(
            refused.contains("not a record pidtune can update"),
            "{refused}"
        );
        assert!(!other.exists());
        assert_eq!(
            std::fs::read(dir.path().join(RECORD)).unwrap(),
            b"not a record\n"
        );
    }

    #[test]
    fn the_record_is_what_sha256sum_checks() {
        let dir = tempfile::tempdir().unwrap();
        crate::fs::write_file(&dir.path().join("x"), b"abc").unwrap();
        let record = std::fs::read_to_string(dir.path().join(RECORD)).unwrap();
        // SHA-256("abc"), FIPS 180-2 appendix B.1.
        assert_eq!(
            record,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad  x\n"
        );
    }
}
