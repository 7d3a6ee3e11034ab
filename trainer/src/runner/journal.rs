//! The run's checkpoint: a journal to which every completed episode is
//! appended as one checksummed record. The tuner's state, its history and
//! its random streams are a deterministic function of the config, the seed
//! and the episodes it saw, so the journal is all a resumed run needs: it
//! replays the recorded episodes to the same tuner (which must propose the
//! same gains, bit for bit, or the resume is refused) and runs the plant
//! only from the first episode not recorded. A record torn by a kill is
//! recognised by its length or checksum and dropped.

use super::EpisodeRunner;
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
    switched_at: Option<u32>,
    reward_at_switch: Option<f32>,
    running_reward: f32,
    samples: u32,
    faults: u16,
    failed: bool,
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
        let r = e.record;
        Self {
            asked: array(asked),
            setpoint: e.setpoint,
            sample_time: e.sample_time,
            y: e.y.clone(),
            u: e.u.clone(),
            switched_at: r.switched_at,
            reward_at_switch: r.reward_at_switch,
            running_reward: r.running_reward,
            samples: r.samples,
            faults: r.faults,
            failed: r.failed,
            explored: array(e.explored),
            implemented: array(e.implemented),
        }
    }

    fn episode(self) -> Result<(Gains, Episode)> {
        let gains = |[kp, ti, td]: [f32; 3]| Gains::new(kp, ti, td);
        let record = EpisodeRecord {
            switched_at: self.switched_at,
            reward_at_switch: self.reward_at_switch,
            running_reward: self.running_reward,
            samples: self.samples,
            faults: self.faults,
            failed: self.failed,
        };
        Ok((
            gains(self.asked)?,
            Episode::from_trajectories(
                self.setpoint,
                self.sample_time,
                self.y,
                self.u,
                record,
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

    /// The journal at `path` and the episodes it holds; a torn last record
    /// is cut off.
    ///
    /// # Errors
    /// [`Error::Io`], [`Error::Checkpoint`] for a file that is not a journal.
    pub fn resume(path: &Path, sync: bool) -> Result<(Self, Vec<(Gains, Episode)>)> {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)
            .map_err(|e| Error::io(path, e))?;
        let checkpoint = |message: &str| Error::Checkpoint {
            path: path.to_path_buf(),
            message: message.into(),
        };
        let mut rest = bytes
            .strip_prefix(HEADER.as_slice())
            .ok_or_else(|| checkpoint("not a pidtune journal (or another version)"))?;
        let mut episodes = Vec::new();
        let mut valid = HEADER.len();
        while let Some((len, crc, body)) = next_record(rest) {
            if CRC.checksum(body) != crc {
                break;
            }
            let entry: Entry = postcard::from_bytes(body)
                .map_err(|_| checkpoint("a record with a valid checksum does not decode"))?;
            episodes.push(entry.episode()?);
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
