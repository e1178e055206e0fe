//! The pure scheduler: a 50 Hz I/O tick on an absolute grid, planning cycles started by
//! fresh tracks the moment they arrive, and the release rule. No clock: time is passed in.
//!
//! Tick `n` is due at `t0 + n·io_period` (absolute deadlines: no drift, whatever the
//! wake-up latency); the motion command is sent at every tick. A planning cycle starts as
//! soon as a tracks datagram that no cycle has used yet has been read (the loop wakes on its
//! arrival, between ticks), at most once per `min_plan_interval_ms` (the planning rate stays
//! bounded near the track rate); when no fresh tracks come, a fallback cycle starts at the
//! first tick `plan_period_ms + io_period_ms` after the last cycle (the planner keeps
//! extrapolating when tracks stop; the extra tick lets a stream at the planning rate, with
//! jitter, always start its own cycles). Cycle `c`'s command is released exactly
//! `release_offset_ms` after the cycle started, whatever the compute time, and sent on the
//! bus at once (an extra motion frame between ticks): a plan not finished by then is replaced
//! by a fallback and counted as an overrun; a result arriving after its release is
//! discarded; a release the caller reaches more than an I/O period late is a fallback too.
//! Starting on arrival instead of on a grid removes the wait for the next tick between a
//! datagram's arrival and the plan that uses it; the release offset is set from the measured
//! worst-case cycle time with a margin (docs/firmware.md).

use crate::config::{duration, ConfigError, Problem};
use crate::types::{Instant, Millis};
use serde::{Deserialize, Serialize};

/// Loop timing (TOML section `[timing]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimingConfig {
    /// I/O tick period, ms (motion commands are sent every tick).
    pub io_period_ms: Millis,
    /// Planning period, ms (a multiple of `io_period_ms`; the planner's `dt`): without
    /// fresh tracks, a fallback cycle starts one I/O tick after this.
    pub plan_period_ms: Millis,
    /// Shortest time between two cycles started by fresh tracks, ms, in
    /// `[release_offset_ms, plan_period_ms]`.
    pub min_plan_interval_ms: Millis,
    /// Release offset after the start of each cycle, ms, in `[1, min_plan_interval_ms]`:
    /// the measured worst-case cycle time plus a margin; a plan not done by then is an
    /// overrun (the fallback is released).
    pub release_offset_ms: Millis,
}

impl Default for TimingConfig {
    fn default() -> Self {
        Self {
            io_period_ms: Millis::new(20),
            plan_period_ms: Millis::new(100),
            min_plan_interval_ms: Millis::new(80),
            release_offset_ms: Millis::new(5),
        }
    }
}

impl TimingConfig {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // The robot stops by itself 500 ms after its last command.
        duration("timing.io_period_ms", self.io_period_ms, 5, 100)?;
        let (io, plan) = (self.io_period_ms.get(), self.plan_period_ms.get());
        if plan < io || plan % io != 0 || plan > 1000 {
            return Err(ConfigError::new(
                "timing.plan_period_ms",
                Problem::OutOfRange,
            ));
        }
        duration(
            "timing.min_plan_interval_ms",
            self.min_plan_interval_ms,
            1,
            plan,
        )?;
        duration(
            "timing.release_offset_ms",
            self.release_offset_ms,
            1,
            self.min_plan_interval_ms.get(),
        )?;
        Ok(())
    }
}

/// What is due at one call of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickEvents {
    /// The I/O tick run now (motion frame, watchdog), if one is due.
    pub io_tick: Option<u64>,
    /// When this call was due: the I/O tick's deadline, or the release instant for a call
    /// that runs only a release, or `now` for a call that only read inputs.
    pub deadline: Instant,
    /// The cycle whose command is released now (handled before `plan`).
    pub release: Option<u64>,
    /// True when `release` is reached more than an I/O period after its instant (the
    /// caller woke too late): the firmware releases the fallback and counts it.
    pub release_late: bool,
    /// The cycle started now (decided by [`Scheduler::plan_now`] after the inputs are read).
    pub plan: Option<u64>,
    /// Ticks skipped because the caller woke too late.
    pub skipped: u64,
}

/// The scheduler.
#[derive(Debug, Clone)]
pub struct Scheduler {
    t0: Instant,
    period_us: i64,
    plan_period_us: i64,
    min_interval_us: i64,
    release_us: i64,
    next: u64,
    next_cycle: u64,
    last_plan: Option<Instant>,
    /// Start of the last cycle started by fresh tracks (the minimum interval counts from
    /// it: a fallback cycle never delays the next fresh tracks beyond its own release).
    last_fresh: Option<Instant>,
    /// The cycle in flight and its release instant.
    pending: Option<(u64, Instant)>,
    skipped: u64,
}

impl Scheduler {
    /// A scheduler whose tick 0 is at `t0` (the configuration must be valid).
    pub fn new(t0: Instant, cfg: &TimingConfig) -> Self {
        let ms = |x: Millis| x.as_micros().max(1000);
        Self {
            t0,
            period_us: ms(cfg.io_period_ms),
            plan_period_us: ms(cfg.plan_period_ms),
            min_interval_us: ms(cfg.min_plan_interval_ms),
            release_us: ms(cfg.release_offset_ms),
            next: 0,
            next_cycle: 0,
            last_plan: None,
            last_fresh: None,
            pending: None,
            skipped: 0,
        }
    }

    /// Ticks skipped since start (the caller woke whole periods late).
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// True while a cycle has started and its release has not come yet.
    pub fn in_flight(&self) -> bool {
        self.pending.is_some()
    }

    /// Deadline of tick `n`.
    pub fn deadline(&self, n: u64) -> Instant {
        self.t0
            .add_micros((n as i64).saturating_mul(self.period_us))
    }

    /// When the loop must run next: the next I/O tick or the pending release, whichever
    /// comes first (it may also run earlier, when a datagram arrives).
    pub fn next_deadline(&self) -> Instant {
        let tick = self.deadline(self.next);
        match self.pending {
            Some((_, at)) if at < tick => at,
            _ => tick,
        }
    }

    /// When fresh tracks that arrive (or wait) now may start a cycle: the end of the minimum
    /// interval after the last cycle they started; `None` while a cycle is in flight (its
    /// release is a deadline already) or before the first.
    pub fn next_fresh_start(&self) -> Option<Instant> {
        if self.pending.is_some() {
            return None;
        }
        self.last_fresh.map(|t| t.add_micros(self.min_interval_us))
    }

    /// The release instant of the cycle in flight, if it is `c`.
    pub fn release_deadline(&self, c: u64) -> Option<Instant> {
        self.pending.filter(|p| p.0 == c).map(|(_, at)| at)
    }

    /// What is due at `now`: the I/O tick (when its deadline has come; when the caller is
    /// late by whole periods, the missed ticks are skipped and counted, and the latest due
    /// tick is run: deadlines stay on the grid) and the pending release (when its instant
    /// has come; marked late when that was more than an I/O period ago). A call with
    /// nothing due returns events with neither (the loop still reads its inputs and may
    /// start a cycle on fresh tracks).
    pub fn poll(&mut self, now: Instant) -> TickEvents {
        let mut ev = TickEvents {
            io_tick: None,
            deadline: now,
            release: None,
            release_late: false,
            plan: None,
            skipped: 0,
        };
        if now >= self.deadline(self.next) {
            let due = (now.micros.saturating_sub(self.t0.micros) / self.period_us).max(0) as u64;
            let n = due.max(self.next);
            ev.skipped = n - self.next;
            self.skipped += ev.skipped;
            self.next = n + 1;
            ev.io_tick = Some(n);
            ev.deadline = self.deadline(n);
        }
        if let Some((c, at)) = self.pending {
            if at <= now {
                self.pending = None;
                ev.release = Some(c);
                ev.release_late = now.micros.saturating_sub(at.micros) > self.period_us;
                if ev.io_tick.is_none() {
                    ev.deadline = at;
                }
            }
        }
        ev
    }

    /// Whether a cycle starts now: `fresh` says a tracks datagram came that no cycle has
    /// used yet, `io_tick` that this call runs an I/O tick (fallback cycles start only on
    /// ticks). Returns the new cycle's number; its release is `release_offset_ms` later.
    pub fn plan_now(&mut self, now: Instant, fresh: bool, io_tick: bool) -> Option<u64> {
        if self.pending.is_some() {
            return None;
        }
        let since = |t: Option<Instant>| t.map(|t| now.micros.saturating_sub(t.micros));
        let by_tracks = fresh && since(self.last_fresh).is_none_or(|s| s >= self.min_interval_us);
        let fallback = io_tick
            && since(self.last_plan).is_none_or(|s| s >= self.plan_period_us + self.period_us);
        if !(by_tracks || fallback) {
            return None;
        }
        if by_tracks {
            self.last_fresh = Some(now);
        }
        let c = self.next_cycle;
        self.next_cycle += 1;
        self.last_plan = Some(now);
        self.pending = Some((c, now.add_micros(self.release_us)));
        Some(c)
    }
}

/// What the release rule decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Release<T> {
    /// The plan was ready in time.
    Planned(T),
    /// It was not: a fallback is released, the overrun counted.
    Fallback,
}

/// Holds at most one plan in flight and applies the release rule.
#[derive(Debug, Clone)]
pub struct ReleaseGate<T> {
    in_flight: Option<u64>,
    ready: Option<(u64, Instant, T)>,
    overruns: u32,
    late_results: u32,
}

impl<T: Copy + PartialEq> Default for ReleaseGate<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy + PartialEq> ReleaseGate<T> {
    /// Overruns: fallbacks released because the plan was not ready by its release.
    pub fn overruns(&self) -> u32 {
        self.overruns
    }

    /// Results discarded because they came after their release.
    pub fn late_results(&self) -> u32 {
        self.late_results
    }

    /// A gate with nothing in flight, nothing ready and no overrun counted.
    pub const fn new() -> Self {
        Self {
            in_flight: None,
            ready: None,
            overruns: 0,
            late_results: 0,
        }
    }

    /// Planning of cycle `c` started.
    pub fn start(&mut self, c: u64) {
        self.in_flight = Some(c);
    }

    /// A plan for cycle `c` finished at `finished`. Results for other cycles are late.
    pub fn complete(&mut self, c: u64, finished: Instant, v: T) {
        if self.in_flight == Some(c) {
            self.ready = Some((c, finished, v));
        } else {
            self.late_results += 1;
        }
    }

    /// Cycle `c`'s release came too late to use its plan: the fallback, counted as an
    /// overrun; its result, if any, is discarded.
    pub fn abandon(&mut self, c: u64) -> Release<T> {
        if self.ready.take().is_some() {
            self.late_results += 1;
        }
        if self.in_flight == Some(c) {
            self.in_flight = None;
        }
        self.overruns += 1;
        Release::Fallback
    }

    /// The release of cycle `c` at `now`.
    pub fn release(&mut self, c: u64, now: Instant) -> Release<T> {
        let r = match self.ready.take() {
            Some((rc, fin, v)) if rc == c && fin <= now => Release::Planned(v),
            Some((rc, _, _)) if rc == c => {
                self.late_results += 1;
                Release::Fallback
            }
            _ => Release::Fallback,
        };
        if self.in_flight == Some(c) {
            self.in_flight = None;
        }
        if r == Release::Fallback {
            self.overruns += 1;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(x: i64) -> Instant {
        Instant::from_millis(x)
    }

    /// (ms, cycle) pairs.
    type Events = heapless::Vec<(i64, u64), 32>;

    /// What a loop that wakes at every deadline (`late` ms late) and on each arrival saw
    /// until `end` ms: (ms, cycle) of every start and every release.
    fn run(s: &mut Scheduler, end: i64, late: i64, arrivals: &[i64]) -> (Events, Events) {
        let (mut plans, mut releases) = (heapless::Vec::new(), heapless::Vec::new());
        let mut next_arrival = 0;
        let mut fresh = false;
        loop {
            let due = s.next_deadline().add_micros(late * 1000);
            let now = match arrivals.get(next_arrival) {
                Some(&a) if ms(a) < due => {
                    next_arrival += 1;
                    fresh = true;
                    ms(a)
                }
                _ => due,
            };
            if now.micros > end * 1000 {
                break;
            }
            let mut e = s.poll(now);
            if let Some(c) = e.release {
                assert!(!e.release_late);
                releases.push((now.micros / 1000, c)).unwrap();
            }
            e.plan = s.plan_now(now, fresh, e.io_tick.is_some());
            if let Some(c) = e.plan {
                fresh = false;
                plans.push((now.micros / 1000, c)).unwrap();
            }
        }
        (plans, releases)
    }

    #[test]
    fn without_tracks_fallback_cycles_start_on_ticks_and_release_at_the_offset() {
        let cfg = TimingConfig::default();
        cfg.validate().unwrap();
        let mut s = Scheduler::new(ms(1000), &cfg);
        assert_eq!(s.poll(ms(999)).io_tick, None);
        // Woken 3 ms late every time: ticks stay on the grid (a cycle every 120 ms, the
        // planning period plus a tick), each released 5 ms after its start (+ 3 ms late).
        let (plans, releases) = run(&mut s, 1500, 3, &[]);
        let at = |v: &Events| -> heapless::Vec<i64, 8> { v.iter().map(|p| p.0).collect() };
        assert_eq!(at(&plans).as_slice(), &[1003, 1123, 1243, 1363, 1483]);
        assert_eq!(at(&releases).as_slice(), &[1011, 1131, 1251, 1371, 1491]);
        let cycles: heapless::Vec<u64, 8> = releases.iter().map(|p| p.1).collect();
        assert_eq!(cycles.as_slice(), &[0, 1, 2, 3, 4]);
        assert_eq!(s.skipped(), 0);
    }

    #[test]
    fn fresh_tracks_start_a_cycle_on_arrival_but_not_faster_than_the_minimum_interval() {
        let mut s = Scheduler::new(ms(1000), &TimingConfig::default());
        // The first tick (1000) has no tracks yet: a fallback cycle. Tracks at 1007 wait for
        // its release (1005 < 1007: already done), so they start their own cycle at once.
        // 1047 is too soon (40 ms < 80 ms); 1090 starts one (83 ms); 1171 too (81 ms);
        // then the stream stops: the fallback 120 ms after the last start, on a tick.
        let arrivals = [1007, 1047, 1090, 1171];
        let (plans, releases) = run(&mut s, 1400, 0, &arrivals);
        assert_eq!(
            plans.as_slice(),
            &[(1000, 0), (1007, 1), (1090, 2), (1171, 3), (1300, 4)]
        );
        assert_eq!(
            releases.as_slice(),
            &[(1005, 0), (1012, 1), (1095, 2), (1176, 3), (1305, 4)]
        );
        // Latency from arrival to release: the offset, whatever the phase of the ticks.
        for (p, r) in plans.iter().zip(&releases) {
            assert_eq!(r.0 - p.0, 5);
        }
    }

    #[test]
    fn tracks_during_a_cycle_in_flight_start_the_next_one_at_its_release() {
        let cfg = TimingConfig {
            release_offset_ms: Millis::new(60),
            ..Default::default()
        };
        cfg.validate().unwrap();
        let mut s = Scheduler::new(ms(0), &cfg);
        let e = s.poll(ms(0));
        assert_eq!(s.plan_now(ms(0), false, e.io_tick.is_some()), Some(0));
        assert_eq!(
            s.next_deadline(),
            ms(20),
            "the tick before the release at 60"
        );
        // Tracks at 30: cycle 0 is in flight until 60.
        s.poll(ms(30));
        assert_eq!(s.plan_now(ms(30), true, false), None);
        s.poll(ms(40));
        s.poll(ms(60));
        let e = s.poll(ms(60));
        assert_eq!(e.release, None, "released once");
        // The release happened in the poll at 60 (tick 3); the fresh tracks start now.
        assert_eq!(s.plan_now(ms(60), true, true), Some(1));
        assert_eq!(s.release_deadline(1), Some(ms(120)));
    }

    #[test]
    fn late_wakeups_skip_ticks_but_keep_the_grid() {
        let cfg = TimingConfig {
            release_offset_ms: Millis::new(60),
            ..Default::default()
        };
        let mut s = Scheduler::new(ms(0), &cfg);
        let e = s.poll(ms(0));
        assert_eq!(s.plan_now(ms(0), false, e.io_tick.is_some()), Some(0));
        let e = s.poll(ms(75));
        assert_eq!((e.io_tick, e.skipped, e.deadline), (Some(3), 2, ms(60)));
        assert_eq!(e.release, Some(0));
        assert!(!e.release_late, "15 ms after its instant: within a period");
        assert_eq!(s.next_deadline(), ms(80));
        assert_eq!(s.skipped(), 2);
        let e = s.poll(ms(100));
        assert_eq!(s.plan_now(ms(100), true, e.io_tick.is_some()), Some(1));
        // Waking at 185 ms skips ticks 6..8 and reaches cycle 1's release (160 ms) 25 ms
        // late: released now, as a late release, instead of not at all.
        let e = s.poll(ms(185));
        assert_eq!((e.io_tick, e.skipped), (Some(9), 3));
        assert_eq!((e.release, e.release_late), (Some(1), true));
        // A wake-up that skips only ticks without a release releases nothing.
        let e = s.poll(ms(225));
        assert_eq!((e.io_tick, e.skipped, e.release), (Some(11), 1, None));
        // A call between ticks with nothing pending runs nothing.
        let e = s.poll(ms(230));
        assert_eq!((e.io_tick, e.release, e.deadline), (None, None, ms(230)));
    }

    #[test]
    fn release_rule() {
        let mut g = ReleaseGate::<u8>::new();
        g.start(0);
        g.complete(0, ms(30), 7);
        assert_eq!(g.release(0, ms(60)), Release::Planned(7));
        // Not done by the release: fallback, and the late result is discarded.
        g.start(1);
        assert_eq!(g.release(1, ms(160)), Release::Fallback);
        g.complete(1, ms(170), 8);
        assert_eq!((g.overruns, g.late_results), (1, 1));
        // Finished after the release instant (a result stamped late) is a fallback too.
        g.start(2);
        g.complete(2, ms(261), 9);
        assert_eq!(g.release(2, ms(260)), Release::Fallback);
        assert_eq!((g.overruns, g.late_results), (2, 2));
        // A stale result never leaks into a later cycle.
        g.start(3);
        g.complete(3, ms(310), 10);
        assert_eq!(g.release(4, ms(460)), Release::Fallback);
        assert_eq!(g.overruns, 3);
    }

    #[test]
    fn timing_validation() {
        TimingConfig::default().validate().unwrap();
        let d = TimingConfig::default;
        let cases = [
            (
                "timing.release_offset_ms",
                TimingConfig {
                    release_offset_ms: Millis::new(100),
                    ..d()
                },
            ),
            (
                "timing.release_offset_ms",
                TimingConfig {
                    release_offset_ms: Millis::new(0),
                    ..d()
                },
            ),
            (
                "timing.min_plan_interval_ms",
                TimingConfig {
                    min_plan_interval_ms: Millis::new(120),
                    ..d()
                },
            ),
            (
                "timing.plan_period_ms",
                TimingConfig {
                    plan_period_ms: Millis::new(90),
                    ..d()
                },
            ),
            (
                "timing.io_period_ms",
                TimingConfig {
                    io_period_ms: Millis::new(0),
                    ..d()
                },
            ),
        ];
        for (field, bad) in cases {
            let e = bad.validate().unwrap_err();
            assert_eq!(e.field, field, "{bad:?}: {e}");
        }
    }
}
