//! One call per datagram: every check in order, every rejection counted.
//!
//! Order: source address → envelope (length, magic, version, kind) → MAC → timestamp
//! freshness → replay window → persisted high-water mark → forward-jump bound → timestamp
//! order → body → write-ahead of the high-water mark. Nothing is recorded for a datagram
//! that fails a check, so a forged packet cannot move the replay window.
//!
//! Replay across restarts: the window lives in memory and freshness is judged by the wall
//! clock, which may be set back after a reboot (no RTC, unauthenticated NTP). So the
//! receiver also keeps, per message kind, a high-water mark of accepted sequence numbers in a
//! [`MarkStore`] (a file, on the robot). The stored value is reserved ahead by
//! [`RxConfig::mark_margin`]: it is written before a datagram above the stored value is
//! accepted, so a crash can never leave it below an accepted number. After a restart, every
//! number at or below it is refused, whatever the clock says. The loop writes it ahead
//! ([`Receiver::refresh_marks`]) between cycles, once three quarters of the reserved
//! headroom are used, so that in steady state no datagram waits for the store.
//!
//! Forward jumps are bounded: a sequence number may run ahead of the last accepted one by at
//! most the microseconds its timestamp advanced plus [`RxConfig::max_seq_jump`]. Senders that
//! number from their wall clock in µs (the convention of every sender here) or from zero
//! always pass; one buggy `u64::MAX` is refused instead of locking out every later datagram.

use super::auth::{AllowList, Key, ReplayError, ReplayWindow};
use super::packet::{Kind, Packet, PacketError};
use super::{BodyError, MapMsg, ResumeMsg, TrackMsg};
use crate::types::Millis;
use core::net::IpAddr;

/// Message kinds the firmware accepts, each with its own window and mark: tracks, map, resume.
pub const ACCEPTED_KINDS: usize = 3;

/// The window / mark slot of an accepted kind.
const fn slot(kind: Kind) -> Option<usize> {
    match kind {
        Kind::Tracks => Some(0),
        Kind::Map => Some(1),
        Kind::Resume => Some(2),
        Kind::Telemetry => None,
    }
}

/// Freshness, replay and filtering limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RxConfig {
    /// Oldest accepted timestamp, before the receiver's wall clock.
    pub max_age: Millis,
    /// Furthest accepted timestamp, after the receiver's wall clock (clock skew).
    pub max_future: Millis,
    /// Most a sequence number may run ahead of the last accepted one beyond the µs its
    /// timestamp advanced.
    pub max_seq_jump: u64,
    /// How far ahead of an accepted sequence number the stored high-water mark is written
    /// (datagrams per store write; after a crash, at most this many are refused).
    pub mark_margin: u64,
}

impl Default for RxConfig {
    fn default() -> Self {
        Self {
            max_age: Millis::new(250),
            max_future: Millis::new(50),
            max_seq_jump: 1_000_000,
            mark_margin: 20,
        }
    }
}

/// One kind's high-water mark: no sequence number at or below `seq` is accepted again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SeqMark {
    /// The sequence number.
    pub seq: u64,
    /// The timestamp of the datagram that set it, µs since the Unix epoch.
    pub timestamp_us: i64,
}

/// The high-water marks of the accepted kinds (tracks, map, resume).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SeqMarks(pub [Option<SeqMark>; ACCEPTED_KINDS]);

/// Durable storage of the high-water marks (a file on the robot, nothing in tests).
pub trait MarkStore {
    /// Stores `marks` durably; false when that failed (the datagram is then refused).
    fn save(&mut self, marks: &SeqMarks) -> bool;
}

/// No persistence: marks live as long as the receiver.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoStore;

impl MarkStore for NoStore {
    fn save(&mut self, _: &SeqMarks) -> bool {
        true
    }
}

/// An optional store: `None` keeps the marks in memory only.
impl<T: MarkStore> MarkStore for Option<T> {
    fn save(&mut self, marks: &SeqMarks) -> bool {
        self.as_mut().is_none_or(|s| s.save(marks))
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
    /// The timestamp is older than `max_age`.
    Stale,
    /// The timestamp is further ahead than `max_future`.
    Future,
    /// The sequence number was seen before or is older than the window.
    Replay(ReplayError),
    /// The sequence number is at or below the stored high-water mark (a replay across a
    /// restart, or a sender whose numbering went back).
    BelowMark,
    /// The sequence number jumps further ahead than its timestamp allows.
    SeqJump,
    /// The timestamp is not newer than the last accepted message of the same kind.
    Reordered,
    /// A valid envelope of a kind the firmware does not accept (telemetry).
    UnexpectedKind,
    /// The body is malformed or invalid.
    Body(BodyError),
    /// The high-water mark could not be stored, so replay protection cannot be promised.
    MarkStore,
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
            RxError::BelowMark => {
                f.write_str("sequence number at or below the stored high-water mark")
            }
            RxError::SeqJump => f.write_str("sequence number jumps too far ahead"),
            RxError::Reordered => f.write_str("timestamp not newer than the last accepted"),
            RxError::UnexpectedKind => f.write_str("unexpected message kind"),
            RxError::Body(e) => write!(f, "{e}"),
            RxError::MarkStore => f.write_str("high-water mark could not be stored"),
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
    /// Resume messages accepted.
    pub resumes: u32,
    /// Dropped: source.
    pub source: u32,
    /// Dropped: envelope.
    pub malformed: u32,
    /// Dropped: MAC.
    pub bad_mac: u32,
    /// Dropped: stale or future timestamp, or reordered.
    pub stale: u32,
    /// Dropped: replayed, too old or at/below the stored high-water mark.
    pub replayed: u32,
    /// Dropped: sequence number jumped too far ahead.
    pub seq_jump: u32,
    /// Dropped: unexpected kind.
    pub unexpected: u32,
    /// Dropped: body malformed or invalid.
    pub bad_body: u32,
    /// Dropped: the high-water mark could not be stored.
    pub mark_store: u32,
    /// High-water mark writes (both kinds below).
    pub mark_writes: u32,
    /// Of those, the writes done ahead by [`Receiver::refresh_marks`], off the datagram path.
    pub mark_refreshes: u32,
    /// [`Receiver::refresh_marks`] calls whose write failed (the datagram path then writes
    /// before it accepts above the stored mark, and refuses the datagram if that fails too).
    pub mark_refresh_failures: u32,
}

impl RxCounters {
    /// All drops.
    pub fn rejected(&self) -> u32 {
        [
            self.source,
            self.malformed,
            self.bad_mac,
            self.stale,
            self.replayed,
            self.seq_jump,
            self.unexpected,
            self.bad_body,
            self.mark_store,
        ]
        .iter()
        .fold(0u32, |a, &b| a.saturating_add(b))
    }

    fn count(&mut self, e: &RxError) {
        let c = match e {
            RxError::Source => &mut self.source,
            RxError::Packet(_) => &mut self.malformed,
            RxError::BadMac => &mut self.bad_mac,
            RxError::Stale | RxError::Future | RxError::Reordered => &mut self.stale,
            RxError::Replay(_) | RxError::BelowMark => &mut self.replayed,
            RxError::SeqJump => &mut self.seq_jump,
            RxError::UnexpectedKind => &mut self.unexpected,
            RxError::Body(_) => &mut self.bad_body,
            RxError::MarkStore => &mut self.mark_store,
        };
        *c = c.saturating_add(1);
    }
}

/// What an accepted datagram carried; the message itself is in [`Receiver::tracks`],
/// [`Receiver::map`] or [`Receiver::take_resume`].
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
    windows: [ReplayWindow; ACCEPTED_KINDS],
    last_ts: [Option<i64>; ACCEPTED_KINDS],
    /// Highest accepted (or, after a restart, stored) number per kind and its timestamp.
    top: [Option<SeqMark>; ACCEPTED_KINDS],
    /// What the store holds (written ahead of `top`).
    stored: SeqMarks,
    /// The marks restored at start-up: nothing at or below them is accepted.
    floor: SeqMarks,
    /// The last refresh failed and nothing was accepted since (no retry at every tick).
    refresh_failed: bool,
    tracks: TrackMsg,
    map: Option<MapMsg>,
    resume: Option<ResumeMsg>,
    counters: RxCounters,
}

impl Receiver {
    /// A receiver for datagrams authenticated with `key` from the `allow`ed sources.
    pub fn new(key: Key, allow: AllowList, cfg: RxConfig) -> Self {
        Self {
            key,
            allow,
            cfg,
            windows: [ReplayWindow::new(); ACCEPTED_KINDS],
            last_ts: [None; ACCEPTED_KINDS],
            top: [None; ACCEPTED_KINDS],
            stored: SeqMarks::default(),
            floor: SeqMarks::default(),
            refresh_failed: false,
            tracks: TrackMsg::default(),
            map: None,
            resume: None,
            counters: RxCounters::default(),
        }
    }

    /// Starts from stored high-water marks (at start-up, before the first datagram): every
    /// sequence number at or below them is refused.
    pub fn restore_marks(&mut self, marks: &SeqMarks) {
        self.stored = *marks;
        self.floor = *marks;
        self.top = marks.0;
    }

    /// The highest sequence number accepted per kind (or restored): what a clean shutdown
    /// stores.
    pub fn marks(&self) -> SeqMarks {
        SeqMarks(self.top)
    }

    /// Checks and decodes one datagram from `src` without persisting marks (tests, tools).
    pub fn receive(
        &mut self,
        src: IpAddr,
        bytes: &[u8],
        wall_us: i64,
    ) -> Result<Received, RxError> {
        self.receive_with(src, bytes, wall_us, &mut NoStore)
    }

    /// Checks and decodes one datagram from `src`; `wall_us` is the receiver's wall clock
    /// (µs since the Unix epoch) at reception; `store` keeps the high-water marks. Every
    /// rejection is counted.
    pub fn receive_with(
        &mut self,
        src: IpAddr,
        bytes: &[u8],
        wall_us: i64,
        store: &mut impl MarkStore,
    ) -> Result<Received, RxError> {
        let r = self.receive_inner(src, bytes, wall_us, store);
        match &r {
            Ok(rx) => {
                let c = match rx.kind {
                    Kind::Tracks => &mut self.counters.tracks,
                    Kind::Map => &mut self.counters.maps,
                    _ => &mut self.counters.resumes,
                };
                *c = c.saturating_add(1);
            }
            Err(e) => self.counters.count(e),
        }
        r
    }

    fn receive_inner(
        &mut self,
        src: IpAddr,
        bytes: &[u8],
        wall_us: i64,
        store: &mut impl MarkStore,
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
        if age > self.cfg.max_age.as_micros() {
            return Err(RxError::Stale);
        }
        if age < -self.cfg.max_future.as_micros() {
            return Err(RxError::Future);
        }
        let kind = p.kind();
        let w = slot(kind).ok_or(RxError::UnexpectedKind)?;
        let seq = p.seq();
        self.windows[w].check(seq).map_err(RxError::Replay)?;
        if self.floor.0[w].is_some_and(|f| seq <= f.seq) {
            return Err(RxError::BelowMark);
        }
        if !jump_allowed(self.top[w], seq, ts, self.cfg.max_seq_jump) {
            return Err(RxError::SeqJump);
        }
        if self.last_ts[w].is_some_and(|last| ts <= last) {
            return Err(RxError::Reordered);
        }
        match kind {
            Kind::Tracks => self.tracks = TrackMsg::parse(p.body()).map_err(RxError::Body)?,
            Kind::Map => self.map = Some(MapMsg::parse(p.body()).map_err(RxError::Body)?),
            _ => self.resume = Some(ResumeMsg::parse(p.body()).map_err(RxError::Body)?),
        }
        if self.stored.0[w].is_none_or(|m| seq > m.seq) {
            let mut next = self.stored;
            next.0[w] = Some(SeqMark {
                seq: seq.saturating_add(self.cfg.mark_margin),
                timestamp_us: ts,
            });
            if !store.save(&next) {
                return Err(RxError::MarkStore);
            }
            self.stored = next;
            self.counters.mark_writes = self.counters.mark_writes.saturating_add(1);
        }
        self.windows[w].accept(seq).map_err(RxError::Replay)?;
        self.refresh_failed = false;
        self.last_ts[w] = Some(ts);
        if self.top[w].is_none_or(|t| seq > t.seq) {
            self.top[w] = Some(SeqMark {
                seq,
                timestamp_us: ts,
            });
        }
        Ok(Received {
            kind,
            seq,
            timestamp_us: ts,
            age_us: age,
        })
    }

    /// True when some kind's accepted numbers have used up three quarters of the headroom
    /// its stored mark reserves (less than `mark_margin / 4`, at least one number, left):
    /// [`Receiver::refresh_marks`] should write a new mark ahead now, at a moment the loop
    /// chooses (no planning cycle in flight), so that no datagram waits for the store.
    pub fn marks_due(&self) -> bool {
        (0..ACCEPTED_KINDS).any(|w| self.refresh_due(w))
    }

    fn refresh_due(&self, w: usize) -> bool {
        let (Some(top), Some(stored)) = (self.top[w], self.stored.0[w]) else {
            return false;
        };
        let fresh = self.floor.0[w].is_none_or(|f| top.seq > f.seq);
        !self.refresh_failed
            && fresh
            && stored.seq.saturating_sub(top.seq) < (self.cfg.mark_margin / 4).max(1)
    }

    /// Writes the marks ahead for every kind [`Receiver::marks_due`] names: the highest
    /// accepted number plus `mark_margin`, as the datagram path would, but before a
    /// datagram needs it. True when nothing was due or the write succeeded; on a failed
    /// write nothing changes (counted), no refresh is due again until the next datagram is
    /// accepted, and the datagram path still guards the invariant (the stored mark is never
    /// below an accepted number).
    pub fn refresh_marks(&mut self, store: &mut impl MarkStore) -> bool {
        let mut next = self.stored;
        let mut any = false;
        for w in 0..ACCEPTED_KINDS {
            if let (true, Some(top)) = (self.refresh_due(w), self.top[w]) {
                next.0[w] = Some(SeqMark {
                    seq: top.seq.saturating_add(self.cfg.mark_margin),
                    timestamp_us: top.timestamp_us,
                });
                any = true;
            }
        }
        if !any {
            return true;
        }
        if !store.save(&next) {
            self.counters.mark_refresh_failures =
                self.counters.mark_refresh_failures.saturating_add(1);
            self.refresh_failed = true;
            return false;
        }
        self.stored = next;
        self.counters.mark_writes = self.counters.mark_writes.saturating_add(1);
        self.counters.mark_refreshes = self.counters.mark_refreshes.saturating_add(1);
        true
    }

    /// Datagrams accepted and rejected (by reason) since start-up, and mark writes.
    pub fn counters(&self) -> &RxCounters {
        &self.counters
    }

    /// What the store holds (the marks written ahead).
    pub fn stored_marks(&self) -> SeqMarks {
        self.stored
    }

    /// The last accepted tracks message.
    pub fn tracks(&self) -> &TrackMsg {
        &self.tracks
    }

    /// The last accepted map message, if any.
    pub fn map(&self) -> Option<&MapMsg> {
        self.map.as_ref()
    }

    /// The last accepted resume message, once.
    pub fn take_resume(&mut self) -> Option<ResumeMsg> {
        self.resume.take()
    }
}

/// The forward-jump bound: `seq` may exceed the reference (`top`, or 0 at time 0 when none)
/// by the µs its timestamp advanced plus `max_jump`.
fn jump_allowed(top: Option<SeqMark>, seq: u64, ts: i64, max_jump: u64) -> bool {
    let (ref_seq, ref_ts) = top.map_or((0, 0), |m| (m.seq, m.timestamp_us));
    let advanced = ts.saturating_sub(ref_ts).max(0) as u64;
    seq <= ref_seq.saturating_add(advanced).saturating_add(max_jump)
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

    /// A store that records what it was given and can be made to fail.
    #[derive(Default)]
    struct Recording {
        saved: heapless::Vec<SeqMarks, 64>,
        fail: bool,
    }

    impl MarkStore for Recording {
        fn save(&mut self, m: &SeqMarks) -> bool {
            if self.fail {
                return false;
            }
            let _ = self.saved.push(*m);
            true
        }
    }

    #[test]
    fn marks_refreshed_between_datagrams_keep_the_datagram_path_free_of_writes() {
        let src = SRC.parse().unwrap();
        let mut st = Recording::default();
        let mut r = rx();
        let mut b = [0u8; MAX_DATAGRAM];
        for k in 0..200u64 {
            let ts = WALL + k as i64 * 100_000;
            let n = tracks_dgram(&key(), 1000 + k, ts, &mut b);
            let writes = st.saved.len();
            assert!(r.receive_with(src, &b[..n], ts, &mut st).is_ok());
            if k > 0 {
                // Only the very first datagram, with nothing stored yet, waits for a write.
                assert_eq!(st.saved.len(), writes, "datagram {k} waited for the store");
            }
            // The invariant: never an accepted number above the stored mark.
            let stored = r.stored_marks().0[0].unwrap().seq;
            assert!(stored >= 1000 + k);
            // The loop's idle moment: refresh when due.
            let due = r.marks_due();
            assert_eq!(due, stored - (1000 + k) < 5, "margin 20: due below 5 left");
            assert!(r.refresh_marks(&mut st));
            if due {
                assert_eq!(r.stored_marks().0[0].unwrap().seq, 1000 + k + 20);
            }
        }
        // One write per 16 datagrams (margin 20, refreshed with 4 left), none on the path.
        assert_eq!(r.counters.mark_writes, 1 + 12);
        assert_eq!(r.counters.mark_refreshes, 12);
        // A failed refresh changes nothing; the datagram path still writes (and refuses
        // when that fails too).
        let before = r.stored_marks();
        st.fail = true;
        let mut k = 200u64;
        while !r.marks_due() {
            let ts = WALL + k as i64 * 100_000;
            let n = tracks_dgram(&key(), 1000 + k, ts, &mut b);
            assert!(r.receive_with(src, &b[..n], ts, &mut st).is_ok());
            k += 1;
        }
        assert!(!r.refresh_marks(&mut st));
        assert_eq!(r.stored_marks(), before);
        assert_eq!(r.counters.mark_refresh_failures, 1);
        // Not retried at every tick: due again only after the next accepted datagram.
        assert!(!r.marks_due());
        assert!(r.refresh_marks(&mut st));
        assert_eq!(r.counters.mark_refresh_failures, 1);
        let top = before.0[0].unwrap().seq;
        let ts = WALL + (top - 1000 + 1) as i64 * 100_000;
        let n = tracks_dgram(&key(), top + 1, ts, &mut b);
        assert_eq!(
            r.receive_with(src, &b[..n], ts, &mut st),
            Err(RxError::MarkStore)
        );
        st.fail = false;
        assert!(r.receive_with(src, &b[..n], ts, &mut st).is_ok());
        assert_eq!(r.stored_marks().0[0].unwrap().seq, top + 1 + 20);
    }

    #[test]
    fn restored_marks_are_not_rewritten_until_something_is_accepted() {
        let mut r = rx();
        let m = SeqMark {
            seq: 5000,
            timestamp_us: WALL,
        };
        r.restore_marks(&SeqMarks([Some(m), None, None]));
        assert!(!r.marks_due());
        let mut st = Recording::default();
        assert!(r.refresh_marks(&mut st));
        assert!(st.saved.is_empty());
    }

    #[test]
    fn marks_are_written_ahead_once_per_margin_and_survive_a_restart() {
        let src = SRC.parse().unwrap();
        let mut st = Recording::default();
        let mut r = rx();
        let mut b = [0u8; MAX_DATAGRAM];
        // A session: seq 1000..1049, one every 100 ms.
        let mut session = heapless::Vec::<([u8; MAX_DATAGRAM], usize, i64), 50>::new();
        for k in 0..50 {
            let ts = WALL + k * 100_000;
            let n = tracks_dgram(&key(), 1000 + k as u64, ts, &mut b);
            assert!(r.receive_with(src, &b[..n], ts, &mut st).is_ok());
            let _ = session.push((b, n, ts));
        }
        // Written ahead: one write per margin (20) datagrams, always above the accepted.
        assert_eq!(st.saved.len(), 3);
        assert_eq!(r.counters.mark_writes, 3);
        assert_eq!(st.saved[0].0[0].unwrap().seq, 1020);
        let stored = *st.saved.last().unwrap();
        assert!(stored.0[0].unwrap().seq >= 1049);
        // "Restart" with the clock set back to the session's start: every recorded datagram
        // is fresh again, and every one is refused.
        let mut r2 = rx();
        r2.restore_marks(&stored);
        for (d, n, ts) in &session {
            assert_eq!(
                r2.receive_with(src, &d[..*n], *ts, &mut st),
                Err(RxError::BelowMark)
            );
        }
        assert_eq!((r2.counters.tracks, r2.counters.replayed), (0, 50));
        // Without the marks (today's in-memory window only) the replay is accepted in full.
        let mut r3 = rx();
        for (d, n, ts) in &session {
            assert!(r3.receive(src, &d[..*n], *ts).is_ok());
        }
        // The live sender goes on above the mark and is accepted.
        let ts = WALL + 60 * 100_000;
        let n = tracks_dgram(&key(), 1200, ts, &mut b);
        assert!(r2.receive_with(src, &b[..n], ts, &mut st).is_ok());
    }

    #[test]
    fn forward_jumps_are_bounded_by_the_timestamp() {
        let src = SRC.parse().unwrap();
        let mut r = rx();
        let mut b = [0u8; MAX_DATAGRAM];
        // Senders number from their wall clock in µs: accepted.
        let n = tracks_dgram(&key(), WALL as u64, WALL, &mut b);
        assert!(r.receive(src, &b[..n], WALL).is_ok());
        // One buggy u64::MAX is refused and does not lock out the stream.
        let n = tracks_dgram(&key(), u64::MAX, WALL + 1, &mut b);
        assert_eq!(r.receive(src, &b[..n], WALL), Err(RxError::SeqJump));
        let n = tracks_dgram(&key(), WALL as u64 + 1, WALL + 2, &mut b);
        assert!(r.receive(src, &b[..n], WALL).is_ok());
        // A sender restarted 10 s later (seq = its new wall clock) is accepted ...
        let later = WALL + 10_000_000;
        let n = tracks_dgram(&key(), later as u64, later, &mut b);
        assert!(r.receive(src, &b[..n], later).is_ok());
        // ... one 2 s further ahead than its timestamp advanced is not.
        let n = tracks_dgram(&key(), later as u64 + 2_100_000, later + 100_000, &mut b);
        assert_eq!(
            r.receive(src, &b[..n], later + 100_000),
            Err(RxError::SeqJump)
        );
        assert_eq!(r.counters.seq_jump, 2);
        // First datagram ever: bounded by its timestamp too.
        let mut r = rx();
        let n = tracks_dgram(&key(), u64::MAX / 2, WALL, &mut b);
        assert_eq!(r.receive(src, &b[..n], WALL), Err(RxError::SeqJump));
    }

    #[test]
    fn a_failing_store_refuses_rather_than_accepts() {
        let src = SRC.parse().unwrap();
        let mut st = Recording {
            fail: true,
            ..Default::default()
        };
        let mut r = rx();
        let mut b = [0u8; MAX_DATAGRAM];
        let n = tracks_dgram(&key(), 7, WALL, &mut b);
        assert_eq!(
            r.receive_with(src, &b[..n], WALL, &mut st),
            Err(RxError::MarkStore)
        );
        assert_eq!((r.counters.mark_store, r.counters.tracks), (1, 0));
        // Nothing was recorded: once the store works, the same datagram is accepted.
        st.fail = false;
        assert!(r.receive_with(src, &b[..n], WALL, &mut st).is_ok());
    }
}
