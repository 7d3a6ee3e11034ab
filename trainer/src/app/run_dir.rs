//! Run directories: the outputs of one `tune` or `compare` run, held by one
//! process at a time, the names of the files a run writes there, and
//! `run.json` ([`RunArgs`]: what `--resume` continues a run with). This
//! module owns those names: `--replace` empties a directory only when every
//! entry in it is one of them, so it never deletes what pidtune did not
//! write (a checkout named as `--out` is refused, not emptied).

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::fs::{create_dir, write_file};
use runners::LinkTiming;
use runners::link::RunnerSpec;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The lock file of a run directory in use.
pub const LOCK: &str = ".pidtune-lock";

/// The checkpoint of a run in progress: its episodes, one record each
/// ([`runners::Journal`]); removed when the run has written its
/// outputs.
pub const JOURNAL: &str = "episodes.journal";

/// The arguments of a run, what `tune --resume` continues it with.
pub const RUN_ARGS: &str = "run.json";

/// Every file a run writes into its directory (`tune`, one seed or many,
/// and `compare`): what `--replace` may remove.
pub const RUN_FILES: [&str; 17] = [
    "episodes.csv",
    "summary.json",
    RUN_ARGS,
    JOURNAL,
    "link.json",
    "gains.bin",
    "gains.rs",
    "gains.h",
    "learning_curve.png",
    "gains.png",
    "map.png",
    "episodes.png",
    "compare.json",
    "compare.csv",
    "tuners.png",
    LOCK,
    crate::fs::RECORD,
];

/// Whether `name` is one of [`RUN_FILES`] or the temporary name a write of
/// one goes through (`.NAME.PID.tmp[.EXT]`, left by a killed write).
fn is_run_file(name: &str) -> bool {
    if RUN_FILES.contains(&name) {
        return true;
    }
    let Some(rest) = name.strip_prefix('.') else {
        return false;
    };
    RUN_FILES.iter().any(|file| {
        rest.strip_prefix(file)
            .and_then(|r| r.strip_prefix('.'))
            .and_then(|r| r.split_once(".tmp"))
            .is_some_and(|(pid, ext)| {
                !pid.is_empty()
                    && pid.bytes().all(|b| b.is_ascii_digit())
                    && (ext.is_empty() || ext.starts_with('.'))
            })
    })
}

/// Whether `name` is a multi-seed run's folder of one seed, `seed-N`.
fn is_seed_dir(name: &str) -> bool {
    name.strip_prefix("seed-")
        .is_some_and(|n| n.parse::<u64>().is_ok_and(|v| v.to_string() == n))
}

/// What a directory's entry is, as far as `--replace` is concerned.
enum Kind {
    File,
    Dir,
    /// Anything else: a symbolic link (never followed), a device, a FIFO.
    Other,
}

fn kind(entry: &std::fs::DirEntry) -> Result<Kind> {
    let t = entry.file_type().map_err(|e| Error::io(entry.path(), e))?;
    Ok(if t.is_file() {
        Kind::File
    } else if t.is_dir() {
        Kind::Dir
    } else {
        Kind::Other
    })
}

/// Collects into `own` what a run wrote in `dir` (files before the folders
/// that hold them), `level` 0 for the run directory itself: its own files,
/// its seeds' folders (`seed-N`, at level 0 or in a preset's folder) and
/// `compare`'s preset folders. `Err(path)` names the first entry that is
/// none of these.
fn collect_own(
    dir: &Path,
    level: u8,
    own: &mut Vec<(PathBuf, bool)>,
) -> Result<std::result::Result<(), PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let Some(name) = entry.file_name().to_str().map(str::to_owned) else {
            return Ok(Err(path));
        };
        if level == 0 && name == LOCK {
            // The lock this run holds.
            continue;
        }
        let ours = match kind(&entry)? {
            Kind::File => is_run_file(&name),
            Kind::Dir => {
                let seed = is_seed_dir(&name) && level <= 1;
                let preset = level == 0 && crate::config::PRESETS.contains(&name.as_str());
                if !(seed || preset) {
                    return Ok(Err(path));
                }
                if let Err(foreign) = collect_own(&path, if seed { 2 } else { 1 }, own)? {
                    return Ok(Err(foreign));
                }
                true
            }
            Kind::Other => false,
        };
        if !ours {
            return Ok(Err(path));
        }
        own.push((path, matches!(kind(&entry)?, Kind::Dir)));
    }
    Ok(Ok(()))
}

/// An output directory held by one run: created if missing, refused while
/// another run holds it (an advisory lock on its lock file, which the
/// system releases when the holder ends, `kill -9` included) or when it
/// holds files of an earlier run — whose `summary.json` and `gains.bin`
/// would otherwise pass for this run's — unless `replace` asks to empty it
/// first, which it does only when every entry is a run's own output. The
/// lock goes when the run ends (when this is dropped).
#[derive(Debug)]
pub struct RunDir {
    path: PathBuf,
    /// Whether this claim created the directory.
    created: bool,
    /// Holds the lock while open.
    _lock: std::fs::File,
}

impl RunDir {
    /// Claims `path` for one run.
    ///
    /// # Errors
    /// [`Error::Invalid`] for a directory in use, holding files (without
    /// `replace`) or holding anything but a run's outputs, [`Error::Io`].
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
            None => {
                let mut held = Self::claim(&new_run_dir(Path::new("runs"), seed)?, replace)?;
                held.created = true;
                Ok(held)
            }
        }
    }

    /// Holds `path` against other runs for a command that regenerates a
    /// fixed set of files there (`map`, `suite`, `reproduce`), each written
    /// atomically, or continues the run there (`tune --resume`): what it
    /// held stays.
    ///
    /// # Errors
    /// [`Error::Invalid`] for a directory in use or a path that is not a
    /// directory, [`Error::Io`].
    pub fn lock(path: &Path) -> Result<Self> {
        if path.exists() && !path.is_dir() {
            return Err(Error::invalid(format!(
                "{} is not a directory",
                path.display()
            )));
        }
        let created = !path.exists();
        create_dir(path)?;
        let lock = path.join(LOCK);
        // A holder unlinks the lock file as it ends: a file opened just
        // before that and locked just after is no longer the one the path
        // names, so it is opened again (at most a few times: each round
        // means another run ended meanwhile).
        for _ in 0..64 {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(false)
                .open(&lock)
                .map_err(|e| Error::io(&lock, e))?;
            if let Some(mut held) = Self::hold(path, file)? {
                held.created = created;
                return Ok(held);
            }
        }
        Err(Error::invalid(format!(
            "{} is in use by other runs that keep starting and ending",
            path.display()
        )))
    }

    /// Locks `file`, opened as `path`'s lock file; `None` when the path no
    /// longer names it (its holder removed it between the open and the
    /// lock).
    fn hold(path: &Path, file: std::fs::File) -> Result<Option<Self>> {
        let lock = path.join(LOCK);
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
        let held = file.metadata().map_err(|e| Error::io(&lock, e))?;
        match std::fs::metadata(&lock) {
            Ok(named) if same_file(&held, &named) => Ok(Some(Self {
                path: path.to_path_buf(),
                created: false,
                _lock: file,
            })),
            Ok(_) => Ok(None),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(Error::io(lock, e)),
        }
    }

    fn empty_unless_new(&self, replace: bool) -> Result<()> {
        let mut own = Vec::new();
        let foreign = collect_own(&self.path, 0, &mut own)?;
        if let Err(path) = foreign {
            return Err(Error::invalid(format!(
                "{} holds {}, which pidtune did not write: choose a new --out (--replace empties only a run's own outputs)",
                self.path.display(),
                path.strip_prefix(&self.path).unwrap_or(&path).display()
            )));
        }
        if own.is_empty() {
            return Ok(());
        }
        if !replace {
            let unfinished = self.path.join(JOURNAL).is_file();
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
        // Files before the folders that held them: collect_own pushes a
        // folder after its contents.
        for (item, is_dir) in own {
            let removed = if is_dir {
                std::fs::remove_dir(&item)
            } else {
                std::fs::remove_file(&item)
            };
            removed.map_err(|e| Error::io(item, e))?;
        }
        Ok(())
    }

    /// Ends a run that recorded nothing: removes `written`, the files this
    /// run wrote (names in the run directory), and the directory itself if
    /// this claim created it and nothing else is left, so that a run
    /// refused at its start leaves the directory as it found it.
    pub fn abandon(self, written: &[&str]) {
        let paths: Vec<PathBuf> = written.iter().map(|name| self.path.join(name)).collect();
        for path in &paths {
            let _ = std::fs::remove_file(path);
        }
        // Their entries too: the record goes with its last one.
        let _ = crate::fs::forget(&paths);
        let (path, created) = (self.path.clone(), self.created);
        drop(self);
        if created {
            // Fails, harmlessly, when anything is left in it.
            let _ = std::fs::remove_dir(&path);
        }
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    // Without file identities the lock file is never removed (see Drop),
    // so the path always names the file that was opened.
    true
}

impl Drop for RunDir {
    fn drop(&mut self) {
        // Removed while still locked (the file closes after this body): a
        // run that opened it meanwhile sees, once it holds the lock, that
        // the path no longer names it, and opens the path again.
        #[cfg(unix)]
        {
            let _ = std::fs::remove_file(self.path.join(LOCK));
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_dirs_are_never_shared() {
        let base = tempfile::tempdir().unwrap();
        let a = new_run_dir(base.path(), 7).unwrap();
        let b = new_run_dir(base.path(), 7).unwrap();
        assert_ne!(a, b);
        assert!(a.is_dir() && b.is_dir());
    }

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
        std::fs::write(dir.join("seed-1").join("episodes.csv"), b"x").unwrap();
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
    fn replace_never_removes_what_a_run_did_not_write() {
        let base = tempfile::tempdir().unwrap();
        let dir = base.path().join("checkout");
        std::fs::create_dir_all(dir.join(".git").join("objects")).unwrap();
        std::fs::write(dir.join(".git").join("HEAD"), b"ref").unwrap();
        std::fs::write(dir.join("summary.json"), b"{}").unwrap();
        std::fs::write(dir.join("README.md"), b"mine").unwrap();
        let refused = RunDir::claim(&dir, true).unwrap_err().to_string();
        assert!(refused.contains("pidtune did not write"), "{refused}");
        assert!(dir.join(".git").join("HEAD").is_file());
        assert!(dir.join("README.md").is_file());
        assert!(dir.join("summary.json").is_file(), "nothing removed");
        // A foreign file deep in a seed's folder refuses the whole.
        let run = base.path().join("run");
        std::fs::create_dir_all(run.join("safe-bo").join("seed-3")).unwrap();
        std::fs::write(run.join("safe-bo").join("seed-3").join("gains.h"), b"x").unwrap();
        std::fs::write(run.join("safe-bo").join("seed-3").join("notes.txt"), b"x").unwrap();
        assert!(RunDir::claim(&run, true).is_err());
        assert!(run.join("safe-bo").join("seed-3").join("gains.h").is_file());
        std::fs::remove_file(run.join("safe-bo").join("seed-3").join("notes.txt")).unwrap();
        // A symbolic link is never followed, never removed.
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&dir, run.join("seed-9")).unwrap();
            assert!(RunDir::claim(&run, true).is_err());
            std::fs::remove_file(run.join("seed-9")).unwrap();
        }
        std::fs::write(run.join(".gains.png.4242.tmp.png"), b"x").unwrap();
        drop(RunDir::claim(&run, true).unwrap());
        assert_eq!(std::fs::read_dir(&run).unwrap().count(), 0);
    }

    #[test]
    fn run_file_names() {
        assert!(is_run_file("gains.png"));
        assert!(is_run_file(".gains.png.123.tmp.png"));
        assert!(is_run_file(".episodes.journal.9.tmp.journal"));
        assert!(!is_run_file(".gains.png.tmp.png"));
        assert!(!is_run_file(".git"));
        assert!(!is_run_file("loop.toml"));
        assert!(is_seed_dir("seed-10"));
        assert!(!is_seed_dir("seed-010"));
        assert!(!is_seed_dir("seed-"));
    }

    #[cfg(unix)]
    #[test]
    fn the_lock_is_exclusive_across_its_removal() {
        let base = tempfile::tempdir().unwrap();
        let dir = base.path().join("run");
        let first = RunDir::lock(&dir).unwrap();
        // A second run opens the lock file while the first holds it ...
        let opened = std::fs::OpenOptions::new()
            .write(true)
            .open(dir.join(LOCK))
            .unwrap();
        // ... the first ends (removing it) and a third takes a new one.
        drop(first);
        let third = RunDir::lock(&dir).unwrap();
        // The second's lock on the removed file is no hold on the path.
        assert!(RunDir::hold(&dir, opened).unwrap().is_none());
        assert!(RunDir::lock(&dir).is_err(), "the third holds it");
        drop(third);
    }

    #[test]
    fn an_abandoned_new_directory_goes() {
        let base = tempfile::tempdir().unwrap();
        let dir = base.path().join("fresh");
        let held = RunDir::claim(&dir, false).unwrap();
        assert!(held.created);
        std::fs::write(dir.join(RUN_ARGS), b"{}").unwrap();
        held.abandon(&[RUN_ARGS]);
        assert!(!dir.exists());
        // One that was there stays, emptied of what the run wrote.
        std::fs::create_dir(&dir).unwrap();
        let held = RunDir::claim(&dir, false).unwrap();
        std::fs::write(dir.join("episodes.csv"), b"x").unwrap();
        held.abandon(&["episodes.csv"]);
        assert!(dir.is_dir());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }
}

/// `run.json`: what `--resume` needs to continue a run as it started.
#[derive(Serialize, Deserialize, Debug, Clone)]
#[serde(deny_unknown_fields)]
pub struct RunArgs {
    /// The run's configuration (its seed, for a multi-seed run the first).
    pub config: TrainConfig,
    /// `--plant-gain`.
    pub plant_gain: Option<f64>,
    /// `--loop`, as [`RunnerSpec`] writes it.
    #[serde(rename = "loop")]
    pub loop_spec: String,
    /// `--link-timeout`.
    pub link_timeout_s: f64,
    /// `--link-attempts`.
    pub link_attempts: u32,
    /// `--force`.
    pub force: bool,
    /// A multi-seed run's first and last seed: its folder holds one folder
    /// `seed-N` per seed, each a run with a `run.json` of its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<[u64; 2]>,
}

/// Largest `run.json` read back.
const MAX_RUN_ARGS_BYTES: u64 = 1 << 20;

impl RunArgs {
    /// The link's timing the arguments give.
    ///
    /// # Errors
    /// [`Error::Invalid`] for a timeout or attempts out of range.
    pub fn timing(&self) -> Result<LinkTiming> {
        Ok(LinkTiming::from_flags(
            self.link_timeout_s,
            self.link_attempts,
        )?)
    }

    /// One seed's run of a multi-seed run.
    pub(crate) fn for_seed(&self, seed: u64) -> Self {
        Self {
            config: TrainConfig {
                seed,
                ..self.config.clone()
            },
            loop_spec: RunnerSpec::Simulated.to_string(),
            seeds: None,
            ..self.clone()
        }
    }

    /// Writes `dir/run.json`.
    ///
    /// # Errors
    /// [`Error::Io`].
    pub fn write(&self, dir: &Path) -> Result<()> {
        write_file(
            &dir.join(RUN_ARGS),
            serde_json::to_string_pretty(self)?.as_bytes(),
        )
    }

    /// Reads `dir/run.json`.
    ///
    /// # Errors
    /// [`Error::Invalid`] when there is none or it is too large,
    /// [`Error::Config`] when it does not parse.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join(RUN_ARGS);
        if !path.is_file() {
            return Err(Error::invalid(format!(
                "{} holds no run to resume (no {RUN_ARGS})",
                dir.display()
            )));
        }
        let bytes = crate::fs::read_capped(&path, MAX_RUN_ARGS_BYTES, "a run's arguments")?;
        serde_json::from_slice(&bytes).map_err(|e| Error::Config {
            path: path.clone(),
            message: e.to_string(),
        })
    }
}

/// Whether the journal in `dir` holds no episode (absent, or its header
/// alone): a run that ends so recorded nothing worth resuming.
pub fn journal_is_empty(dir: &Path) -> bool {
    std::fs::metadata(dir.join(JOURNAL)).map_or(true, |m| m.len() <= 8)
}

/// The files a run writes before its first episode, which a run refused at
/// its start removes again ([`RunDir::abandon`]).
pub const STARTED_FILES: [&str; 4] = [RUN_ARGS, JOURNAL, "episodes.csv", "link.json"];
