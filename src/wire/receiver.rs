//! One call per datagram: every check in order, every rejection counted.
//!
//! Order: source address → envelope (length, magic, version, kind) → MAC → timestamp
//! freshness → replay window → timestamp order → body. Nothing is recorded for a datagram that fails a
//! check, so a forged packet cannot move the replay window.

use super::auth::{AllowList, Key, ReplayError, ReplayWindow};
use super::packet::{Kind, Packet, PacketError};
use super::{BodyError, MapMsg, TrackMsg};
use core::net::IpAddr;

/// Freshness and filtering limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RxConfig {
    /// Oldest accepted timestamp, µs before the receiver's wall clock.
    pub max_age_us: i64,
    /// Furthest accepted timestamp, µs after the receiver's wall clock (clock skew).
    pub max_future_us: i64,
}

impl Default for RxConfig {
    fn default() -> Self {
        Self {
            max_age_us: 250_000,
            max_future_us: 50_000,
        }
    }
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RxError {
    /// The source address is not in the allow-list.
    Source,
    /// The envelope is malformed.
    Packet(PacketError),
    /// The MAC does not verify.
    BadMac,
    /// The timestamp is older than `max_age_us`.
    Stale,
    /// The timestamp is further ahead than `max_future_us`.
    Future,
    /// The sequence number was seen before or is older than the window.
    Replay(ReplayError),
    /// The timestamp is not newer than the last accepted message of the same kind.
    Reordered,
    /// A valid envelope of a kind the firmware does not accept (telemetry).
    UnexpectedKind,
    /// The body is malformed or invalid.
    Body(BodyError),
}

impl core::fmt::Display for RxError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RxError::Source => f.write_str("source address not allowed"),
            RxError::Packet(e) => write!(f, "{e}"),
            RxError::BadMac => f.write_str("MAC does not verify"),
            RxError::Stale => f.write_str("stale timestamp"),
            RxError::Future => f.write_str("timestamp in the future"),
            RxError::Replay(ReplayError::Replayed) => f.write_str("replayed sequence number"),
            RxError::Replay(ReplayError::TooOld) => f.write_str("sequence number too old"),
            RxError::Reordered => f.write_str("timestamp not newer than the last accepted"),
            RxError::UnexpectedKind => f.write_str("unexpected message kind"),
            RxError::Body(e) => write!(f, "{e}"),
        }
    }
}

/// Counters of accepted and rejected datagrams.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RxCounters {
    /// Track messages accepted.
    pub tracks: u32,
    /// Map messages accepted.
    pub maps: u32,
    /// Dropped: source.
    pub source: u32,
    /// Dropped: envelope.
    pub malformed: u32,
    /// Dropped: MAC.
    pub bad_mac: u32,
    /// Dropped: stale or future timestamp.
    pub stale: u32,
    /// Dropped: replayed or too old sequence number.
    pub replayed: u32,
    /// Dropped: unexpected kind.
    pub unexpected: u32,
    /// Dropped: body malformed or invalid.
    pub bad_body: u32,
}

impl RxCounters {
    /// All drops.
    pub fn rejected(&self) -> u32 {
        self.source
            .saturating_add(self.malformed)
            .saturating_add(self.bad_mac)
            .saturating_add(self.stale)
            .saturating_add(self.replayed)
            .saturating_add(self.unexpected)
            .saturating_add(self.bad_body)
    }

    fn count(&mut self, e: &RxError) {
        let c = match e {
            RxError::Source => &mut self.source,
            RxError::Packet(_) => &mut self.malformed,
            RxError::BadMac => &mut self.bad_mac,
            RxError::Stale | RxError::Future | RxError::Reordered => &mut self.stale,
            RxError::Replay(_) => &mut self.replayed,
            RxError::UnexpectedKind => &mut self.unexpected,
            RxError::Body(_) => &mut self.bad_body,
        };
        *c = c.saturating_add(1);
    }
}

/// What an accepted datagram carried; the message itself is in [`Receiver::tracks`] or
/// [`Receiver::map`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Received {
    /// Its kind.
    pub kind: Kind,
    /// Its sequence number.
    pub seq: u64,
    /// Its timestamp, µs since the Unix epoch.
    pub timestamp_us: i64,
    /// Receiver's wall clock minus the timestamp, µs (negative: sender's clock ahead).
    pub age_us: i64,
}

/// The firmware's datagram receiver.
#[derive(Debug, Clone)]
pub struct Receiver {
    key: Key,
    allow: AllowList,
    cfg: RxConfig,
    windows: [ReplayWindow; 2],
    last_ts: [Option<i64>; 2],
    tracks: TrackMsg,
    map: Option<MapMsg>,
    /// Counters.
    pub counters: RxCounters,
}

impl Receiver {
    /// A receiver for datagrams authenticated with `key` from the `allow`ed sources.
    pub fn new(key: Key, allow: AllowList, cfg: RxConfig) -> Self {
        Self {
            key,
            allow,
            cfg,
            windows: [ReplayWindow::new(); 2],
            last_ts: [None; 2],
            tracks: TrackMsg::default(),
            map: None,
            counters: RxCounters::default(),
        }
    }

    /// Checks and decodes one datagram from `src`; `wall_us` is the receiver's wall clock
    /// (µs since the Unix epoch) at reception. Every rejection is counted.
    pub fn receive(
        &mut self,
        src: IpAddr,
        bytes: &[u8],
        wall_us: i64,
    ) -> Result<Received, RxError> {
        let r = self.receive_inner(src, bytes, wall_us);
        match &r {
            Ok(rx) if rx.kind == Kind::Tracks => self.counters.tracks += 1,
            Ok(_) => self.counters.maps += 1,
            Err(e) => self.counters.count(e),
        }
        r
    }

    fn receive_inner(
        &mut self,
        src: IpAddr,
        bytes: &[u8],
        wall_us: i64,
    ) -> Result<Received, RxError> {
        if !self.allow.allows(src) {
            return Err(RxError::Source);
        }
        let p = Packet::new_checked(bytes).map_err(RxError::Packet)?;
        if !p.verify(&self.key) {
            return Err(RxError::BadMac);
        }
        let ts = p.timestamp_us();
        let age = wall_us.saturating_sub(ts);
        if age > self.cfg.max_age_us {
            return Err(RxError::Stale);
        }
        if age < -self.cfg.max_future_us {
            return Err(RxError::Future);
        }
        let kind = p.kind();
        let w = match kind {
            Kind::Tracks => 0,
            Kind::Map => 1,
            Kind::Telemetry => return Err(RxError::UnexpectedKind),
        };
        let seq = p.seq();
        self.windows[w].check(seq).map_err(RxError::Replay)?;
        if self.last_ts[w].is_some_and(|last| ts <= last) {
            return Err(RxError::Reordered);
        }
        match kind {
            Kind::Tracks => self.tracks = TrackMsg::parse(p.body()).map_err(RxError::Body)?,
            _ => self.map = Some(MapMsg::parse(p.body()).map_err(RxError::Body)?),
        }
        self.windows[w].accept(seq).map_err(RxError::Replay)?;
        self.last_ts[w] = Some(ts);
        Ok(Received {
            kind,
            seq,
            timestamp_us: ts,
            age_us: age,
        })
    }

    /// The last accepted tracks message.
    pub fn tracks(&self) -> &TrackMsg {
        &self.tracks
    }

    /// The last accepted map message, if any.
    pub fn map(&self) -> Option<&MapMsg> {
        self.map.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Pose2;
    use crate::wire::{packet::emit, WireTrack, MAX_DATAGRAM};

    const WALL: i64 = 1_700_000_000_000_000;

    fn key() -> Key {
        Key::new(b"0123456789abcdef0123456789abcdef").unwrap()
    }

    fn rx() -> Receiver {
        let mut a = AllowList::new();
        a.push("10.0.0.2".parse().unwrap()).unwrap();
        Receiver::new(key(), a, RxConfig::default())
    }

    fn tracks_dgram(k: &Key, seq: u64, ts: i64, buf: &mut [u8; MAX_DATAGRAM]) -> usize {
        let mut m = TrackMsg::new(Pose2::new(0.0, 0.0, 0.0), Some(1));
        m.tracks.push(WireTrack::new(1, 2.0, 0.0)).unwrap();
        emit(buf, k, Kind::Tracks, seq, ts, |b| m.emit(b)).unwrap()
    }

    const SRC: &str = "10.0.0.2";

    #[test]
    fn accepts_fresh_authentic_tracks() {
        let mut r = rx();
        let mut b = [0u8; MAX_DATAGRAM];
        let n = tracks_dgram(&key(), 5, WALL - 10_000, &mut b);
        let got = r.receive(SRC.parse().unwrap(), &b[..n], WALL).unwrap();
        assert_eq!(got.seq, 5);
        assert_eq!(got.age_us, 10_000);
        assert_eq!(r.tracks().target().map(|t| t.x), Some(2.0));
        assert_eq!(r.counters.tracks, 1);
    }

    #[test]
    fn each_rejection_is_counted() {
        let mut r = rx();
        let src = SRC.parse().unwrap();
        let mut b = [0u8; MAX_DATAGRAM];
        let n = tracks_dgram(&key(), 5, WALL, &mut b);
        assert_eq!(
            r.receive("10.0.0.3".parse().unwrap(), &b[..n], WALL),
            Err(RxError::Source)
        );
        assert_eq!(
            r.receive(src, &b[..10], WALL),
            Err(RxError::Packet(PacketError::BadLength))
        );
        let forged = Key::new(&[1; 32]).unwrap();
        let mut f = [0u8; MAX_DATAGRAM];
        let fnn = tracks_dgram(&forged, 6, WALL, &mut f);
        assert_eq!(r.receive(src, &f[..fnn], WALL), Err(RxError::BadMac));
        assert_eq!(r.receive(src, &b[..n], WALL + 300_000), Err(RxError::Stale));
        assert_eq!(r.receive(src, &b[..n], WALL - 60_000), Err(RxError::Future));
        assert!(r.receive(src, &b[..n], WALL).is_ok());
        assert_eq!(
            r.receive(src, &b[..n], WALL),
            Err(RxError::Replay(ReplayError::Replayed))
        );
        // A forged packet did not move the window: seq 6 is still fresh.
        let n6 = tracks_dgram(&key(), 6, WALL + 1, &mut f);
        assert!(r.receive(src, &f[..n6], WALL).is_ok());
        let nt = emit(&mut f, &key(), Kind::Telemetry, 7, WALL, |_| {
            Ok::<usize, ()>(0)
        })
        .unwrap();
        assert_eq!(r.receive(src, &f[..nt], WALL), Err(RxError::UnexpectedKind));
        let nb = emit(&mut f, &key(), Kind::Tracks, 8, WALL + 2, |b| {
            b[0] = 1;
            Ok::<usize, ()>(1)
        })
        .unwrap();
        assert_eq!(
            r.receive(src, &f[..nb], WALL),
            Err(RxError::Body(BodyError::Malformed))
        );
        // ... and a bad body did not consume its sequence number either.
        let n8 = tracks_dgram(&key(), 8, WALL + 2, &mut f);
        assert!(r.receive(src, &f[..n8], WALL).is_ok());
        // A newer sequence number with an older timestamp is reordered.
        let n9 = tracks_dgram(&key(), 9, WALL + 1, &mut f);
        assert_eq!(r.receive(src, &f[..n9], WALL), Err(RxError::Reordered));
        let c = r.counters;
        assert_eq!(
            (
                c.source,
                c.malformed,
                c.bad_mac,
                c.stale,
                c.replayed,
                c.unexpected,
                c.bad_body
            ),
            (1, 1, 1, 3, 1, 1, 1)
        );
        assert_eq!(c.rejected(), 9);
        assert_eq!(c.tracks, 3);
    }
}
