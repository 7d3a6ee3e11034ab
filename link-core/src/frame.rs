//! Frames on the wire: `COBS(version ‖ postcard(message) ‖ CRC-32) 0x00`.
//!
//! COBS leaves no zero byte inside a frame, so the zero that ends it also
//! resynchronises a reader after lost or inserted bytes; the CRC-32 (the gain
//! table's, ISO-HDLC) refuses everything else a faulty link delivers before
//! one byte of it is parsed.

use crate::message::Reason;
use crc::{CRC_32_ISO_HDLC, Crc, NoTable};
use serde::{Deserialize, Serialize};

/// The newest protocol version this crate speaks: the first byte of every
/// frame. Version 2 adds the commissioning experiments to version 1's
/// messages, version 3 a host's loop adopted inside the device's envelope,
/// version 4 that loop at an operating point (a device that reports
/// absolute measurements), version 5 an episode with a load step after the
/// setpoint step, version 6 a relay that only switches and records (the
/// host reads its record; version 2's experiments are retired); a frame of any is read, and a device answers in the
/// version it was asked in (docs/WIRE.md, "Versions").
pub const PROTOCOL_VERSION: u8 = 6;

/// The oldest version still spoken.
pub const OLDEST_PROTOCOL_VERSION: u8 = 1;

/// Longest frame on the wire in either direction, its COBS bytes without the
/// delimiter: a [`crate::SampleChunk`] of 32 samples needs at most 276.
pub const MAX_FRAME: usize = 320;

/// The frame's contents before COBS: version, message, CRC.
const MAX_RAW: usize = MAX_FRAME - cobs::max_encoding_overhead(MAX_FRAME);

/// Bytes of the version and of the CRC around the message.
const ENVELOPE: usize = 1 + 4;

/// The bitwise CRC the gain-table reader uses: in a firmware image that reads
/// tables the same code serves both.
const CRC: Crc<u32, NoTable> = Crc::<u32, NoTable>::new(&CRC_32_ISO_HDLC);

/// A message that does not fit in [`MAX_FRAME`] (only a sender's bug).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TooLong;

/// Encodes `message` as one frame, delimiter included, into `out`; returns
/// its length.
///
/// ```
/// use link_core::{Request, decode, encode, MAX_FRAME};
/// let mut wire = [0u8; MAX_FRAME + 1];
/// let len = encode(&Request::Hello, &mut wire)?;
/// assert_eq!(wire[len - 1], 0);
/// assert_eq!(decode::<Request>(&mut wire[..len - 1]), Ok(Request::Hello));
/// # Ok::<(), link_core::TooLong>(())
/// ```
///
/// # Errors
/// [`TooLong`]: the frame would not fit in `out` or in [`MAX_FRAME`].
pub fn encode<T: Serialize>(message: &T, out: &mut [u8]) -> Result<usize, TooLong> {
    encode_as(PROTOCOL_VERSION, message, out)
}

/// [`encode`] in protocol `version` (a host talking to an older device, a
/// device answering an older host).
///
/// # Errors
/// [`TooLong`]: the frame would not fit in `out` or in [`MAX_FRAME`].
pub fn encode_as<T: Serialize>(version: u8, message: &T, out: &mut [u8]) -> Result<usize, TooLong> {
    let mut raw = [0u8; MAX_RAW];
    let (first, rest) = raw.split_first_mut().ok_or(TooLong)?;
    *first = version;
    let body = postcard::to_slice(message, rest)
        .map_err(|_| TooLong)?
        .len();
    let crc_at = body.checked_add(1).ok_or(TooLong)?;
    let end = crc_at.checked_add(4).ok_or(TooLong)?;
    let checksum = CRC.checksum(raw.get(..crc_at).ok_or(TooLong)?);
    raw.get_mut(crc_at..end)
        .ok_or(TooLong)?
        .copy_from_slice(&checksum.to_le_bytes());
    let limit = out.len().min(MAX_FRAME.saturating_add(1));
    let (frame, _) = out.split_at_mut_checked(limit).ok_or(TooLong)?;
    // One byte kept back for the delimiter.
    let (_, body_out) = frame.split_last_mut().ok_or(TooLong)?;
    let len = cobs::try_encode(raw.get(..end).ok_or(TooLong)?, body_out).map_err(|_| TooLong)?;
    let delimiter = frame.get_mut(len).ok_or(TooLong)?;
    *delimiter = 0;
    len.checked_add(1).ok_or(TooLong)
}

/// Decodes one frame's bytes (between delimiters, in place): COBS, then the
/// CRC, then the version, then the message, which must use every byte.
///
/// # Errors
/// The [`Reason`] of the first check that fails: [`Reason::Framing`],
/// [`Reason::Checksum`], [`Reason::Version`], [`Reason::Malformed`].
pub fn decode<'a, T: Deserialize<'a>>(frame: &'a mut [u8]) -> Result<T, Reason> {
    decode_versioned(frame).map(|(_, message)| message)
}

/// [`decode`], with the frame's protocol version (any from
/// [`OLDEST_PROTOCOL_VERSION`] to [`PROTOCOL_VERSION`]).
///
/// # Errors
/// As [`decode`].
pub fn decode_versioned<'a, T: Deserialize<'a>>(frame: &'a mut [u8]) -> Result<(u8, T), Reason> {
    let len = cobs::decode_in_place(frame).map_err(|_| Reason::Framing)?;
    let raw = frame.get(..len).ok_or(Reason::Framing)?;
    if raw.len() < ENVELOPE {
        return Err(Reason::Framing);
    }
    let (content, stored) = raw
        .split_at_checked(raw.len().saturating_sub(4))
        .ok_or(Reason::Framing)?;
    let stored = <[u8; 4]>::try_from(stored).map_err(|_| Reason::Framing)?;
    if CRC.checksum(content) != u32::from_le_bytes(stored) {
        return Err(Reason::Checksum);
    }
    let (&version, body) = content.split_first().ok_or(Reason::Framing)?;
    if !(OLDEST_PROTOCOL_VERSION..=PROTOCOL_VERSION).contains(&version) {
        return Err(Reason::Version);
    }
    match postcard::take_from_bytes(body) {
        Ok((message, [])) => Ok((version, message)),
        _ => Err(Reason::Malformed),
    }
}

/// Collects bytes into frames: [`FrameReader::push`] hands a frame back at
/// each delimiter.
#[derive(Debug)]
pub struct FrameReader<const N: usize = MAX_FRAME> {
    buffer: [u8; N],
    len: usize,
    overflowed: bool,
}

impl<const N: usize> Default for FrameReader<N> {
    fn default() -> Self {
        Self {
            buffer: [0; N],
            len: 0,
            overflowed: false,
        }
    }
}

impl<const N: usize> FrameReader<N> {
    /// Takes one byte; at a delimiter returns the frame before it (to
    /// [`decode`]), or [`Reason::Oversized`] when it was longer than `N`.
    /// Empty frames (delimiters in a row) are skipped.
    ///
    /// ```
    /// use link_core::{FrameReader, Reason};
    /// let mut reader = FrameReader::<4>::default();
    /// assert!(b"\x01\x02".iter().all(|&b| reader.push(b).is_none()));
    /// assert_eq!(reader.push(0).map(|f| f.map(|f| f.len())), Some(Ok(2)));
    /// for &b in b"\x01\x02\x03\x04\x05" { reader.push(b); }
    /// assert_eq!(reader.push(0).map(|f| f.map(|f| f.len())), Some(Err(Reason::Oversized)));
    /// ```
    pub fn push(&mut self, byte: u8) -> Option<Result<&mut [u8], Reason>> {
        if byte != 0 {
            match self.buffer.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len = self.len.saturating_add(1);
                }
                None => self.overflowed = true,
            }
            return None;
        }
        let len = core::mem::take(&mut self.len);
        if core::mem::take(&mut self.overflowed) {
            return Some(Err(Reason::Oversized));
        }
        if len == 0 {
            return None;
        }
        self.buffer.get_mut(..len).map(Ok)
    }
}

impl core::fmt::Display for TooLong {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "the message does not fit in a frame of {MAX_FRAME} bytes"
        )
    }
}

impl core::error::Error for TooLong {}
