//! The run's checkpoint: a journal to which every completed episode is
//! appended as one checksummed record. The tuner's state, its history and
//! its random streams are a deterministic function of the config, the seed
//! and the episodes it saw, so the journal is all a resumed run needs: it
//! replays the recorded episodes to the same tuner (which must propose the
//! same gains, bit for bit, or the resume is refused) and runs the plant
//! only from the first episode not recorded. A record torn by a kill is
//! recognised by its length and dropped; a damaged one (a flipped byte) is
//! refused with its place, never silently cut with what follows it.

use crate::EpisodeRunner;
use crate::error::{Error, Result};
use pid_core::Gains;
use serde::{Deserialize, Serialize};
use sim::Episode;
use std::collections::VecDeque;
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use supervisor_core::EpisodeRecord;

/// The journal's first bytes: magic and format version.
const HEADER: &[u8; 8] = b"PIDJRNL1";

/// CRC-32 (ISO-HDLC), sixteen bytes a step: a record holds a whole
/// episode, and a byte-at-a-time checksum was the largest part of
/// appending one.
const CRC: crc::Crc<u32, crc::Table<16>> =
    crc::Crc::<u32, crc::Table<16>>::new(&crc::CRC_32_ISO_HDLC);

/// One episode as the journal keeps it.
#[derive(Serialize, Deserialize)]
struct Entry {
    /// The gains the run asked for.
    asked: [f32; 3],
    setpoint: f32,
    sample_time: f64,
    y: Vec<f32>,
    u: Vec<f32>,
    /// The supervisor's record (postcard writes its fields in order, so a
    /// journal holds the same bytes as when they were listed here).
    record: EpisodeRecord,
    explored: [f32; 3],
    implemented: [f32; 3],
}

fn bits(g: Gains) -> [u32; 3] {
    [g.kp().to_bits(), g.ti().to_bits(), g.td().to_bits()]
}

fn array(g: Gains) -> [f32; 3] {
    [g.kp(), g.ti(), g.td()]
}

impl Entry {
    fn of(asked: Gains, e: &Episode) -> Self {
        Self {
            asked: array(asked),
            setpoint: e.setpoint,
            sample_time: e.sample_time,
            y: e.y.clone(),
            u: e.u.clone(),
            record: e.record,
            explored: array(e.explored),
            implemented: array(e.implemented),
        }
    }

    fn episode(self) -> Result<(Gains, Episode)> {
        let gains = |[kp, ti, td]: [f32; 3]| Gains::new(kp, ti, td);
        Ok((
            gains(self.asked)?,
            Episode::from_trajectories(
                self.setpoint,
                self.sample_time,
                self.y,
                self.u,
                self.record,
                gains(self.explored)?,
                gains(self.implemented)?,
            ),
        ))
    }
}

/// Bytes buffered before a write: some forty simulated episodes.
const BUFFER: usize = 1 << 16;

/// The journal file, open for appending.
#[derive(Debug)]
pub struct Journal {
    /// Buffered: unsynced records (a simulated loop's) go out a buffer at a
    /// time; a kill loses the buffer's episodes, which the resumed run
    /// simply runs again, or tears its last record, which is dropped.
    file: BufWriter<File>,
    path: PathBuf,
    sync: bool,
}

impl Journal {
    /// A new, empty journal at `path`. `sync`: each record reaches the disk
    /// before the run goes on (episodes on a device are worth it; a
    /// simulated one is cheaper to run again than to sync).
    ///
    /// # Errors
    /// [`Error::Io`].
    pub fn create(path: &Path, sync: bool) -> Result<Self> {
        let mut file = File::create(path).map_err(|e| Error::io(path, e))?;
        file.write_all(HEADER).map_err(|e| Error::io(path, e))?;
        Ok(Self {
            file: BufWriter::with_capacity(BUFFER, file),
            path: path.to_path_buf(),
            sync,
        })
    }

    /// The journal at `path` and the episodes it holds. A torn last record
    /// (cut short by a kill: its stated length runs past the end, and
    /// nothing valid follows it) is cut off. A damaged record — a checksum
    /// that does not match, with valid records after it or a complete
    /// length — is refused, naming the record and how many valid ones
    /// follow, unless `cut_damaged` asks to cut the journal there (the
    /// episodes from it on then run again: on a device, real episodes).
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Checkpoint`] for a file that is not a journal
    /// or holds a damaged record.
    pub fn resume(
        path: &Path,
        sync: bool,
        cut_damaged: bool,
    ) -> Result<(Self, Vec<(Gains, Episode)>)> {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)
            .map_err(|e| Error::io(path, e))?;
        let checkpoint = |message: String| Error::Checkpoint {
            path: path.to_path_buf(),
            message,
        };
        let body_of = bytes
            .strip_prefix(HEADER.as_slice())
            .ok_or_else(|| checkpoint("not a pidtune journal (or another version)".into()))?;
        let mut rest = body_of;
        let mut episodes = Vec::new();
        let mut valid = HEADER.len();
        let mut longest = 0;
        while !rest.is_empty() {
            let whole = next_record(rest);
            let Some((len, _, body)) = whole.filter(|&(_, crc, body)| CRC.checksum(body) == crc)
            else {
                // Torn or damaged: damaged when it is whole (its checksum
                // is wrong) or when valid records follow it.
                let following = valid_records(rest, 1, longest);
                if whole.is_some() || following > 0 {
                    let n = episodes.len();
                    if !cut_damaged {
                        return Err(checkpoint(format!(
                            "record {} (episode {n}) is damaged ({}) and {following} valid records \
                             follow it: nothing was changed; `--cut-damaged` with --resume cuts the \
                             journal there and runs episode {n} and those after it again",
                            n + 1,
                            if whole.is_some() {
                                "its checksum does not match"
                            } else {
                                "its length runs past the end"
                            }
                        )));
                    }
                    eprintln!(
                        "{}: cut at damaged record {} (episode {n}): {following} valid records after it dropped, to be run again",
                        path.display(),
                        n + 1
                    );
                }
                break;
            };
            let entry: Entry = postcard::from_bytes(body)
                .map_err(|_| checkpoint("a record with a valid checksum does not decode".into()))?;
            episodes.push(entry.episode()?);
            longest = longest.max(len);
            valid += 8 + len;
            rest = &rest[8 + len..];
        }
        file.set_len(valid as u64).map_err(|e| Error::io(path, e))?;
        file.seek(SeekFrom::End(0))
            .map_err(|e| Error::io(path, e))?;
        Ok((
            Self {
                file: BufWriter::with_capacity(BUFFER, file),
                path: path.to_path_buf(),
                sync,
            },
            episodes,
        ))
    }

    /// Appends one episode; on a synced journal it is on the disk on
    /// return.
    ///
    /// # Errors
    /// [`Error::Io`].
    fn append(&mut self, asked: Gains, episode: &Episode) -> Result<()> {
        let body = postcard::to_stdvec(&Entry::of(asked, episode))
            .map_err(|e| Error::invalid(format!("cannot encode the journal's record: {e}")))?;
        let len = u32::try_from(body.len())
            .map_err(|_| Error::invalid("an episode too long for the journal"))?;
        let mut record = Vec::with_capacity(body.len() + 8);
        record.extend_from_slice(&len.to_le_bytes());
        record.extend_from_slice(&CRC.checksum(&body).to_le_bytes());
        record.extend_from_slice(&body);
        let io = |e| Error::io(&self.path, e);
        self.file.write_all(&record).map_err(io)?;
        if self.sync {
            self.file.flush().map_err(io)?;
            self.file
                .get_ref()
                .sync_data()
                .map_err(|e| Error::io(&self.path, e))?;
        }
        Ok(())
    }
}

/// `(length, checksum, body)` of the record `bytes` start with.
fn next_record(bytes: &[u8]) -> Option<(usize, u32, &[u8])> {
    let len = u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?) as usize;
    let crc = u32::from_le_bytes(bytes.get(4..8)?.try_into().ok()?);
    Some((len, crc, bytes.get(8..8usize.checked_add(len)?)?))
}

/// The valid records in `bytes` from offset `from` on: each found by its
/// checksum (and a body that decodes) at any offset, so a damaged length
/// does not hide what follows it. Records of one run are about one length;
/// a stated length above twice the longest valid one (64 KiB before any)
/// is not tried, which bounds the search.
fn valid_records(bytes: &[u8], from: usize, longest: usize) -> usize {
    let bound = if longest == 0 { 1 << 16 } else { 2 * longest };
    let mut count = 0;
    let mut at = from;
    while at + 8 <= bytes.len() {
        match next_record(&bytes[at..]) {
            Some((len, crc, body))
                if len <= bound
                    && CRC.checksum(body) == crc
                    && postcard::from_bytes::<Entry>(body).is_ok() =>
            {
                count += 1;
                at += 8 + len;
            }
            _ => at += 1,
        }
    }
    count
}

/// A runner whose episodes are journaled; after a resume it first replays
/// the journal's.
#[derive(Debug)]
pub struct Journaled<R> {
    inner: R,
    journal: Journal,
    replay: VecDeque<(Gains, Episode)>,
    replayed: usize,
}

impl<R> Journaled<R> {
    /// `inner` journaled to `journal`, replaying `recorded` first.
    pub fn new(inner: R, journal: Journal, recorded: Vec<(Gains, Episode)>) -> Self {
        Self {
            inner,
            journal,
            replay: recorded.into(),
            replayed: 0,
        }
    }
}

impl<R: EpisodeRunner> EpisodeRunner for Journaled<R> {
    fn run_episode(&mut self, gains: Gains) -> Result<Episode> {
        if let Some((asked, episode)) = self.replay.pop_front() {
            if bits(asked) != bits(gains) {
                return Err(Error::Checkpoint {
                    path: self.journal.path.clone(),
                    message: format!(
                        "its episode {} ran {:?}, this run asks for {:?}: not the same run \
                         (another config, seed or pidtune)",
                        self.replayed,
                        array(asked),
                        array(gains)
                    ),
                });
            }
            self.replayed += 1;
            return Ok(episode);
        }
        let episode = self.inner.run_episode(gains)?;
        self.journal.append(gains, &episode)?;
        Ok(episode)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(k: usize) -> (Gains, Episode) {
        let gains = Gains::new(1.0 + k as f32, 5.0, 0.5).unwrap();
        let y: Vec<f32> = (0..50).map(|n| (n * (k + 1)) as f32 * 0.01).collect();
        let u = y.iter().map(|v| 2.0 * v).collect();
        let record = EpisodeRecord {
            switched_at: None,
            reward_at_switch: None,
            running_reward: 0.5,
            samples: 50,
            faults: 0,
            failed: false,
        };
        let e = Episode::from_trajectories(1.0, 0.1, y, u, record, gains, gains);
        (gains, e)
    }

    /// A journal of `n` episodes and the offset of each record.
    fn journal(path: &Path, n: usize) -> Vec<usize> {
        let mut journal = Journal::create(path, false).unwrap();
        for k in 0..n {
            let (gains, e) = episode(k);
            journal.append(gains, &e).unwrap();
        }
        drop(journal);
        let bytes = std::fs::read(path).unwrap();
        let mut offsets = Vec::new();
        let mut at = HEADER.len();
        while let Some((len, _, _)) = next_record(&bytes[at..]) {
            offsets.push(at);
            at += 8 + len;
        }
        assert_eq!(offsets.len(), n);
        offsets
    }

    #[test]
    fn a_torn_last_record_is_cut() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.journal");
        let offsets = journal(&path, 5);
        let len = std::fs::metadata(&path).unwrap().len();
        let file = OpenOptions::new().write(true).open(&path).unwrap();
        file.set_len(len - 7).unwrap();
        let (_, recorded) = Journal::resume(&path, false, false).unwrap();
        assert_eq!(recorded.len(), 4);
        assert_eq!(std::fs::metadata(&path).unwrap().len(), offsets[4] as u64);
    }

    #[test]
    fn a_damaged_record_is_named_and_kept_unless_cut() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.journal");
        let offsets = journal(&path, 12);
        // A flipped byte in the body of record 4 (episode 3), then one in
        // the length of record 7: neither hides the valid records after.
        for (record, at, expect_following) in [(4, offsets[3] + 40, 8), (4, offsets[6] + 1, 7)] {
            let mut bytes = std::fs::read(&path).unwrap();
            bytes[at] ^= 0x10;
            std::fs::write(&path, &bytes).unwrap();
            let before = std::fs::read(&path).unwrap();
            let err = Journal::resume(&path, false, false)
                .unwrap_err()
                .to_string();
            assert!(
                err.contains(&format!("record {record} (episode 3) is damaged")),
                "{err}"
            );
            assert!(
                err.contains(&format!("{expect_following} valid records follow")),
                "{err}"
            );
            assert!(err.contains("--cut-damaged"), "{err}");
            assert_eq!(std::fs::read(&path).unwrap(), before, "nothing changed");
        }
        let (_, recorded) = Journal::resume(&path, false, true).unwrap();
        assert_eq!(recorded.len(), 3);
        assert_eq!(recorded[2].0, episode(2).0);
        assert_eq!(std::fs::metadata(&path).unwrap().len(), offsets[3] as u64);
    }
}
