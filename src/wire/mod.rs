//! Wire formats: postcard messages for people tracks, the local map and telemetry, and
//! their authentication.
//!
//! Every UDP datagram is one [`packet::Packet`]: a fixed 20-byte header (magic, version,
//! kind, sequence number, timestamp), a postcard-encoded body and a 32-byte HMAC-SHA256 tag
//! over everything before it. `docs/wire-format.md` gives the byte layout.
//!
//! - [`packet`]: the checked header view and the emitter;
//! - [`auth`]: the key, the MAC, the sliding replay window, the source allow-list;
//! - [`tracks`], [`map`], [`telemetry`], [`resume`]: the message bodies (parse + emit
//!   representations);
//! - [`receiver`]: all checks in order, one call per datagram, every rejection counted;
//! - [`sender`]: the producer side (numbering and signing).

pub mod auth;
pub mod map;
pub mod packet;
pub mod receiver;
pub mod resume;
pub mod sender;
pub mod telemetry;
pub mod tracks;

pub use auth::{Key, KeyError, ReplayWindow};
pub use map::MapMsg;
pub use packet::{Kind, Packet, HEADER_LEN, MAX_DATAGRAM, TAG_LEN};
pub use receiver::{
    MarkStore, NoStore, Received, Receiver, RxConfig, RxCounters, RxError, SeqMark, SeqMarks,
};
pub use resume::ResumeMsg;
pub use sender::Sender;
pub use telemetry::{Candidate as TelemetryCandidate, TelemetryMsg};
pub use tracks::{TrackMsg, WireTrack};

/// Why a message body could not be parsed or emitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyError {
    /// postcard could not decode the body (truncated, bad varint, bad enum tag, ...).
    Malformed,
    /// Bytes left over after the body.
    TrailingBytes,
    /// More items than the fixed capacity (e.g. more than `MAX_PEOPLE` tracks).
    TooMany,
    /// A NaN or infinite number, or a value out of its documented range.
    Invalid,
    /// The output buffer is too small.
    BufferTooSmall,
}

impl core::fmt::Display for BodyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            BodyError::Malformed => "malformed body",
            BodyError::TrailingBytes => "trailing bytes after the body",
            BodyError::TooMany => "more items than the capacity",
            BodyError::Invalid => "non-finite or out-of-range value",
            BodyError::BufferTooSmall => "output buffer too small",
        })
    }
}

/// Decodes a postcard body, mapping errors and rejecting trailing bytes.
pub(crate) fn decode_body<'de, T: serde::Deserialize<'de>>(
    bytes: &'de [u8],
) -> Result<T, BodyError> {
    match postcard::take_from_bytes::<T>(bytes) {
        Ok((v, [])) => Ok(v),
        Ok(_) => Err(BodyError::TrailingBytes),
        // heapless reports "more than the capacity" as a custom serde error.
        Err(postcard::Error::SerdeDeCustom) => Err(BodyError::TooMany),
        Err(_) => Err(BodyError::Malformed),
    }
}

/// Encodes a postcard body into `out`, returning the bytes written.
pub(crate) fn encode_body<T: serde::Serialize>(v: &T, out: &mut [u8]) -> Result<usize, BodyError> {
    postcard::to_slice(v, out)
        .map(|s| s.len())
        .map_err(|_| BodyError::BufferTooSmall)
}

/// True when every value is finite.
pub(crate) fn all_finite(xs: &[f32]) -> bool {
    xs.iter().all(|x| x.is_finite())
}
