//! The track table: id → FIFO history of timestamped positions, fixed capacity.

use crate::capacity::{HISTORY, MAX_PEOPLE};
use crate::types::{Instant, PersonObs, Vec2};

/// One timestamped observed position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSample {
    /// When it was observed.
    pub time: Instant,
    /// Where, metres.
    pub pos: Vec2,
}

/// One person's FIFO history (the newest [`HISTORY`] observations, never empty) and the
/// velocity reported with the newest one, if any.
#[derive(Debug, Clone)]
pub struct Track {
    id: u32,
    history: heapless::HistoryBuf<TrackSample, HISTORY>,
    reported: Option<Vec2>,
}

impl Track {
    fn new(id: u32, first: TrackSample, reported: Option<Vec2>) -> Self {
        let mut history = heapless::HistoryBuf::new();
        history.write(first);
        Self {
            id,
            history,
            reported,
        }
    }

    /// The track id.
    #[inline]
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Observations held (1..=[`HISTORY`]).
    #[inline]
    pub fn len(&self) -> usize {
        self.history.len()
    }

    /// Never true: a track holds at least its first observation.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.history.is_empty()
    }

    /// Observation `i`, oldest first (`i < len()`; larger values give the newest).
    #[inline]
    pub fn sample(&self, i: usize) -> TrackSample {
        let (old, new) = self.history.as_slices();
        let i = i.min(self.len() - 1);
        match old.get(i) {
            Some(s) => *s,
            None => new[i - old.len()],
        }
    }

    /// Every observation held, oldest first.
    #[inline]
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = &TrackSample> + Clone + '_ {
        self.history.oldest_ordered()
    }

    /// The newest observation.
    #[inline]
    pub fn newest(&self) -> TrackSample {
        self.sample(usize::MAX)
    }

    /// When the track was last observed.
    #[inline]
    pub fn last_seen(&self) -> Instant {
        self.newest().time
    }

    /// The velocity the perception stack reported with the newest observation (finite;
    /// `None` when that observation came without one).
    #[inline]
    pub fn reported_velocity(&self) -> Option<Vec2> {
        self.reported
    }

    fn push(&mut self, s: TrackSample, reported: Option<Vec2>) {
        self.history.write(s);
        self.reported = reported;
    }
}

/// What one [`TrackTable::update`] did with its input.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UpdateReport {
    /// Observations appended to a track.
    pub accepted: u32,
    /// Dropped because more people were seen than [`MAX_PEOPLE`] (the farthest go).
    pub dropped_capacity: u32,
    /// Dropped because their id appeared earlier in the same observation.
    pub dropped_duplicate: u32,
    /// Dropped because a coordinate was not finite.
    pub dropped_invalid: u32,
    /// Dropped because their time was not after the track's newest observation.
    pub dropped_stale: u32,
    /// Tracks removed because they were unseen for longer than the age limit.
    pub expired: u32,
    /// Observations accepted whose reported velocity was not finite (the velocity is
    /// ignored: the track's history gives it).
    pub velocity_ignored: u32,
}

/// Running totals of every [`UpdateReport`].
pub type TrackStats = UpdateReport;

impl UpdateReport {
    /// Nothing done.
    pub const ZERO: UpdateReport = UpdateReport {
        accepted: 0,
        dropped_capacity: 0,
        dropped_duplicate: 0,
        dropped_invalid: 0,
        dropped_stale: 0,
        expired: 0,
        velocity_ignored: 0,
    };

    fn add(&mut self, o: &UpdateReport) {
        self.accepted = self.accepted.saturating_add(o.accepted);
        self.dropped_capacity = self.dropped_capacity.saturating_add(o.dropped_capacity);
        self.dropped_duplicate = self.dropped_duplicate.saturating_add(o.dropped_duplicate);
        self.dropped_invalid = self.dropped_invalid.saturating_add(o.dropped_invalid);
        self.dropped_stale = self.dropped_stale.saturating_add(o.dropped_stale);
        self.expired = self.expired.saturating_add(o.expired);
        self.velocity_ignored = self.velocity_ignored.saturating_add(o.velocity_ignored);
    }
}

/// Fixed-capacity table of tracks, [`MAX_PEOPLE`] of them.
#[derive(Debug, Clone)]
pub struct TrackTable {
    tracks: heapless::Vec<Track, MAX_PEOPLE>,
    max_unseen_micros: i64,
    target_max_unseen_micros: i64,
    stats: TrackStats,
}

impl Default for TrackTable {
    fn default() -> Self {
        Self::new()
    }
}

impl TrackTable {
    /// An empty table; unseen tracks (the target's too) expire after 1 s.
    pub const fn new() -> Self {
        Self {
            tracks: heapless::Vec::new(),
            max_unseen_micros: 1_000_000,
            target_max_unseen_micros: 1_000_000,
            stats: UpdateReport::ZERO,
        }
    }

    /// Sets the age limit of unseen tracks, seconds.
    pub fn set_max_unseen(&mut self, secs: f32) {
        self.max_unseen_micros = (secs.clamp(0.0, 3600.0) * 1e6) as i64;
    }

    /// Sets the age limit of the target's track, seconds (the larger of this and the
    /// general limit applies to it).
    pub fn set_target_max_unseen(&mut self, secs: f32) {
        self.target_max_unseen_micros = (secs.clamp(0.0, 3600.0) * 1e6) as i64;
    }

    /// Every track, in insertion order.
    #[inline]
    pub fn tracks(&self) -> impl Iterator<Item = &Track> {
        self.tracks.iter()
    }

    /// Tracks held.
    #[inline]
    pub fn len(&self) -> usize {
        self.tracks.len()
    }

    /// True when no track is held.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.tracks.is_empty()
    }

    /// The track with `id`.
    #[inline]
    pub fn get(&self, id: u32) -> Option<&Track> {
        self.tracks.iter().find(|t| t.id == id)
    }

    /// Totals since creation.
    #[inline]
    pub fn stats(&self) -> &TrackStats {
        &self.stats
    }

    /// Forgets every track.
    pub fn clear(&mut self) {
        self.tracks.clear();
    }

    /// Appends the observation `people` made at `time`.
    ///
    /// When more than [`MAX_PEOPLE`] valid, distinct people are seen, the ones nearest to
    /// `robot` are kept (the target always) and the rest are dropped and counted. Tracks not
    /// seen for longer than the age limit are removed; others keep their history so that
    /// they can be extrapolated. Bounded work: O(people × [`MAX_PEOPLE`]).
    pub fn update(
        &mut self,
        time: Instant,
        people: &[PersonObs],
        robot: Vec2,
        target_id: Option<u32>,
    ) -> UpdateReport {
        let mut rep = UpdateReport::default();

        // 1. Choose who is admitted: valid, first of its id, nearest MAX_PEOPLE.
        //    `chosen` holds (key, index); the target's key is −1 so it is never evicted.
        let mut chosen: heapless::Vec<(f32, usize), MAX_PEOPLE> = heapless::Vec::new();
        for (i, p) in people.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                rep.dropped_invalid += 1;
                continue;
            }
            if chosen.iter().any(|&(_, j)| people[j].id == p.id) {
                rep.dropped_duplicate += 1;
                continue;
            }
            let key = if Some(p.id) == target_id {
                -1.0
            } else {
                let d = (p.position() - robot).norm_squared();
                if d.is_finite() {
                    d
                } else {
                    f32::MAX
                }
            };
            if chosen.push((key, i)).is_err() {
                // Full: replace the farthest if this one is nearer.
                let (worst, _) =
                    chosen
                        .iter()
                        .enumerate()
                        .fold(
                            (0, f32::MIN),
                            |(bi, bk), (ci, &(k, _))| if k > bk { (ci, k) } else { (bi, bk) },
                        );
                if key < chosen[worst].0 {
                    chosen[worst] = (key, i);
                }
                rep.dropped_capacity += 1;
            }
        }
        // Input order, so that the table's order does not depend on distances.
        chosen.sort_unstable_by_key(|&(_, i)| i);

        // 2. Expire old tracks (before inserting, to free their slots).
        let max_age = self.max_unseen_micros;
        let target_age = max_age.max(self.target_max_unseen_micros);
        let before = self.tracks.len();
        self.tracks.retain(|t| {
            let limit = if Some(t.id) == target_id {
                target_age
            } else {
                max_age
            };
            time.micros.saturating_sub(t.last_seen().micros) <= limit
        });
        rep.expired = (before - self.tracks.len()) as u32;

        // 3. Append or insert.
        for &(_, i) in chosen.iter() {
            let p = people[i];
            let s = TrackSample {
                time,
                pos: p.position(),
            };
            let reported = p.reported_velocity();
            let ignored = u32::from(p.velocity.is_some() && reported.is_none());
            if let Some(t) = self.tracks.iter_mut().find(|t| t.id == p.id) {
                if time > t.last_seen() {
                    t.push(s, reported);
                    rep.accepted += 1;
                    rep.velocity_ignored += ignored;
                } else {
                    rep.dropped_stale += 1;
                }
                continue;
            }
            let track = Track::new(p.id, s, reported);
            if let Err(track) = self.tracks.push(track) {
                // Full of tracks: evict the one unseen the longest, if not seen now.
                let victim = self
                    .tracks
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.last_seen() < time)
                    .min_by_key(|(_, t)| t.last_seen())
                    .map(|(k, _)| k);
                match victim {
                    Some(k) => {
                        self.tracks.remove(k);
                        // Cannot fail: one slot was just freed.
                        let _ = self.tracks.push(track);
                        rep.accepted += 1;
                        rep.expired += 1;
                        rep.velocity_ignored += ignored;
                    }
                    None => rep.dropped_capacity += 1,
                }
            } else {
                rep.accepted += 1;
                rep.velocity_ignored += ignored;
            }
        }
        self.stats.add(&rep);
        rep
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_keeps_the_newest_history() {
        let mut t = TrackTable::new();
        for k in 0..20 {
            t.update(
                Instant::from_millis(k * 100),
                &[PersonObs::new(3, k as f32, 0.0)],
                Vec2::zeros(),
                None,
            );
        }
        let tr = t.get(3).unwrap();
        assert_eq!(tr.len(), HISTORY);
        assert_eq!(tr.sample(0).pos.x, (20 - HISTORY) as f32);
        assert_eq!(tr.newest().pos.x, 19.0);
        let xs: heapless::Vec<f32, HISTORY> = tr.iter().map(|s| s.pos.x).collect();
        for (i, &x) in xs.iter().enumerate() {
            assert_eq!(x, (20 - HISTORY + i) as f32);
            assert_eq!(tr.sample(i).pos.x, x);
        }
    }

    #[test]
    fn capacity_keeps_the_nearest_and_the_target() {
        let mut t = TrackTable::new();
        let mut people = [PersonObs::new(0, 0.0, 0.0); MAX_PEOPLE + 10];
        for (i, p) in people.iter_mut().enumerate() {
            *p = PersonObs::new(i as u32, 100.0 - i as f32, 0.0); // later = nearer
        }
        let r = t.update(Instant::from_millis(0), &people, Vec2::zeros(), Some(0));
        assert_eq!(r.dropped_capacity, 10);
        assert_eq!(t.len(), MAX_PEOPLE);
        assert!(t.get(0).is_some(), "the target (farthest) is kept");
        assert!(t.get(1).is_none() && t.get(10).is_none());
        assert!(t.get(11).is_some() && t.get((MAX_PEOPLE + 9) as u32).is_some());
    }

    #[test]
    fn duplicates_invalid_and_stale_are_counted() {
        let mut t = TrackTable::new();
        let p = [
            PersonObs::new(1, 0.0, 0.0),
            PersonObs::new(1, 5.0, 0.0),
            PersonObs::new(2, f32::NAN, 0.0),
            PersonObs::new(3, 0.0, f32::INFINITY),
        ];
        let r = t.update(Instant::from_millis(100), &p, Vec2::zeros(), None);
        assert_eq!(
            (r.accepted, r.dropped_duplicate, r.dropped_invalid),
            (1, 1, 2)
        );
        assert_eq!(t.get(1).unwrap().newest().pos.x, 0.0);
        let r = t.update(
            Instant::from_millis(50),
            &[PersonObs::new(1, 1.0, 0.0)],
            Vec2::zeros(),
            None,
        );
        assert_eq!(r.dropped_stale, 1);
        assert_eq!(t.get(1).unwrap().len(), 1);
        assert_eq!(t.stats().dropped_invalid, 2);
    }

    #[test]
    fn the_newest_reported_velocity_is_kept_and_a_non_finite_one_ignored() {
        let mut t = TrackTable::new();
        let at = Instant::from_millis;
        let p = [
            PersonObs::new(1, 0.0, 0.0).with_velocity(1.0, -0.5),
            PersonObs::new(2, 1.0, 0.0).with_velocity(f32::NAN, 0.0),
            PersonObs::new(3, 2.0, 0.0),
        ];
        let r = t.update(at(0), &p, Vec2::zeros(), None);
        assert_eq!((r.accepted, r.velocity_ignored), (3, 1));
        assert_eq!(
            t.get(1).unwrap().reported_velocity(),
            Some(Vec2::new(1.0, -0.5))
        );
        assert_eq!(t.get(2).unwrap().reported_velocity(), None, "NaN ignored");
        assert_eq!(t.get(3).unwrap().reported_velocity(), None);
        // A later observation without a velocity clears it (it belonged to the old one);
        // an infinite one is ignored and counted too, the position kept.
        let p = [
            PersonObs::new(1, 0.1, 0.0),
            PersonObs::new(3, 2.0, 0.1).with_velocity(0.0, f32::INFINITY),
        ];
        let r = t.update(at(100), &p, Vec2::zeros(), None);
        assert_eq!((r.accepted, r.velocity_ignored), (2, 1));
        assert_eq!(t.get(1).unwrap().reported_velocity(), None);
        assert_eq!(t.get(3).unwrap().newest().pos.y, 0.1);
        assert_eq!(t.stats().velocity_ignored, 2);
        // A stale observation changes nothing, its velocity neither.
        let r = t.update(
            at(50),
            &[PersonObs::new(1, 9.0, 9.0).with_velocity(3.0, 3.0)],
            Vec2::zeros(),
            None,
        );
        assert_eq!(r.dropped_stale, 1);
        assert_eq!(t.get(1).unwrap().reported_velocity(), None);
    }

    #[test]
    fn unseen_tracks_expire_after_the_age_limit() {
        let mut t = TrackTable::new();
        t.set_max_unseen(0.5);
        t.update(
            Instant::from_millis(0),
            &[PersonObs::new(1, 0.0, 0.0)],
            Vec2::zeros(),
            None,
        );
        t.update(Instant::from_millis(400), &[], Vec2::zeros(), None);
        assert!(t.get(1).is_some());
        let r = t.update(Instant::from_millis(600), &[], Vec2::zeros(), None);
        assert_eq!(r.expired, 1);
        assert!(t.is_empty());
    }

    #[test]
    fn the_target_track_has_its_own_age_limit() {
        let mut t = TrackTable::new();
        t.set_max_unseen(0.5);
        t.set_target_max_unseen(2.0);
        let p = [PersonObs::new(1, 0.0, 0.0), PersonObs::new(2, 1.0, 0.0)];
        t.update(Instant::from_millis(0), &p, Vec2::zeros(), Some(2));
        t.update(Instant::from_millis(1000), &[], Vec2::zeros(), Some(2));
        assert!(t.get(1).is_none() && t.get(2).is_some());
        t.update(Instant::from_millis(2100), &[], Vec2::zeros(), Some(2));
        assert!(t.is_empty());
    }

    #[test]
    fn full_table_evicts_the_longest_unseen() {
        let mut t = TrackTable::new();
        let mut people = [PersonObs::new(0, 0.0, 0.0); MAX_PEOPLE];
        for (i, p) in people.iter_mut().enumerate() {
            *p = PersonObs::new(i as u32, i as f32, 0.0);
        }
        t.update(Instant::from_millis(0), &people, Vec2::zeros(), None);
        t.update(
            Instant::from_millis(100),
            &[PersonObs::new(999, 0.0, 0.0)],
            Vec2::zeros(),
            None,
        );
        assert_eq!(t.len(), MAX_PEOPLE);
        assert!(t.get(999).is_some());
    }
}
