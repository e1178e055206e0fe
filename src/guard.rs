//! Speed-and-separation guard: the last filter on the planner's command.
//!
//! MPPI trades collision risk against goal tracking in a cost; this module is the hard rule
//! behind it, after ISO/TS 15066's speed-and-separation monitoring (and ISO 13482 for
//! personal-care robots): whatever the plan, the commanded speed toward a person is limited
//! so that the robot, reacting one control period later and braking at its deceleration
//! limit, stops before its footprint reaches that person, while the person walks on toward
//! it at their observed closing speed. Reversing is judged by the same rule toward the
//! people behind. Only what the planner was told is used (the track table's current
//! positions and velocities, an unseen track extrapolated as in the predictions).
//!
//! The rule, [`stop_fits`]: for the reaction time `t_r` the base goes from the velocity it
//! has toward the command (at most at `accel` and `accel_omega`; with both 0, as if it had
//! the command already), then brakes at `a` to standstill and its turn at `accel_omega`
//! (with 0, the turn goes on at the command until the travel stops); everyone is first
//! moved on along their velocity by the age of the observation (`sensing_ms`, in
//! [`limit_velocity`]); during that motion (sampled every [`SAMPLE_S`]) its footprint must
//! stay `margin` clear of every person it is moving toward (ahead of the footprint centre
//! in the direction of travel; for a turn on the spot, `v` = 0, everyone whose gap the
//! turn's sweep has closed: the gap against the footprint left where it was is larger),
//! whether the person keeps walking at their observed velocity (ISO/TS 15066's S_h =
//! v_h·(T_r + T_s): their own travel toward the robot during its reaction and stop) or
//! stops as hard as a walker can (a person ahead walking away is credited with no more than
//! their own stopping distance, as the leading road user in the RSS safe distance,
//! Shalev-Shwartz et al. 2017). Head-on, this is
//!
//! ```text
//! v·t_r + v²/(2a) + c·(t_r + v/a) ≤ g − margin
//! ```
//!
//! for clearance `g` and closing speed `c`, with the base already at `v`.
//! [`limit_velocity`] finds the largest speed in the commanded direction for which the stop
//! fits (the command unchanged when it already does); [`limit_command`] applies it to a
//! command against everyone predicted, and when the speed is cut to zero [`limit_turn`]
//! limits a turn on the spot whose sweep does not fit. A person beside or behind the
//! direction of travel (a turn on the spot: whom its sweep does not bring closer), or who
//! reaches the robot only after it has stopped, does not limit it: that contact would be
//! theirs, and a robot that stops for everyone walking toward it would never move in a
//! crowd.
//!
//! Someone whose velocity is not yet known (a track with fewer than two observations and no
//! reported velocity, `Prediction::velocity_known`: just appeared from behind someone, or
//! back after a blind scan) reads as standing; with
//! `unknown_speed` > 0 (off by default; 1.5 m/s a brisk walk) the guard counts them twice: standing where they
//! were seen, and standing where walking straight at the footprint centre at that speed
//! would bring them by the time their next observation gives their velocity (one
//! reaction time plus the observation's age, plus the time unseen for a track seen once
//! and then lost; the walk ends at the footprint's edge, [`unknown_copy`]); whichever
//! limits more decides. From then on their measured velocity is used. The copy stands: a
//! walker is not modelled walking on during the robot's stop, so if the next cycle's
//! measured velocity shows that the stop no longer fits, the base is already moving (the
//! residual risk of this weak form). (Taking them as walking at the robot for the whole
//! modelled stop, 1.6 s from the Scout Mini's 1.5 m/s at its 1 m/s² braking, was measured
//! and was too strong: docs/benchmark.md.)
//!
//! A blind scan stops the robot ([`sensor_covered`]): when someone seen stands closer
//! than `blind_radius` to the sensor (`sensor_offset` ahead of the pose origin), their body
//! hides everyone beyond them, so nothing above holds; the command is then zero until they
//! step away (the planner brakes to it within its acceleration bound,
//! `Planner::guard`; the benchmark's baselines, which call [`limit_command`] directly,
//! stop in one step). It is a speed limit like the rest, released when the sensor is
//! clear, not a latched stop. Found on generated crowd scenes whose people ignore the
//! robot and walk through it: the robot drove off blind into someone it had never seen.
//!
//! Known gaps of the two rules above (from an independent review; not measured): a
//! velocity counts as known after two observations or with a reported one, not when the
//! estimator says it has one (the Kalman estimator restarting after a gate failure gives
//! zero with more; a tracker's first report may be its prior, often zero); the
//! blind stop releases as soon as the person is `blind_radius` from the sensor unless
//! `blind_hold_ms` (off by default) holds it longer, and someone hidden meanwhile is
//! counted one walk nearer for their first cycle only; and someone pressed against the robot who hides a wide sector, but
//! not over the sensor, does not count as blinding it.
//!
//! Known gaps of the turn check (measured alternatives in docs/benchmark.md): a command
//! with any non-zero speed is judged by the speed rule alone, so a turn's sweep while
//! travelling (even at a few cm/s) is not checked; a turn on the spot models forward
//! coasting of the present travel (and counts the coasting's approach as the sweep's) but
//! treats backward travel as standing; and someone whose centre is already inside the
//! footprint has the smallest gap there is, so turning further into them is not seen as
//! closing it.
//!
//! Allocation-free and bounded: at most 2·[`crate::capacity::MAX_PEOPLE`] entries (each
//! person and, while their velocity is unknown, their copy), at
//! most [`MAX_SAMPLES`] samples per check, 2·(1 + [`BISECTIONS`]) checks (speed, then turn).

use crate::config::{duration, non_negative_upto, positive_upto, within, ConfigError};
use crate::predict::Predictions;
use crate::types::{Command, Millis, Pose2, Vec2};
use serde::{Deserialize, Serialize};

/// The guard's parameters: the robot's braking and size, the person's size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuardConfig {
    /// Apply the guard (default true).
    pub enabled: bool,
    /// Deceleration the base brakes at, m/s² (default 1.0: the firmware's watchdog
    /// `accel_v`, the rate the Scout Mini is allowed to change speed in normal driving;
    /// its emergency stop, `stop_decel_v` 2.0, is faster).
    pub decel: f32,
    /// Fastest the base gains speed toward a higher command, m/s² (default 1.0: the
    /// firmware's watchdog `accel_v`, as `decel`); 0 = it reaches the command at once.
    /// With it (and [`GuardConfig::accel_omega`]) the stop is modelled from the base's
    /// present velocity rather than from the command as if the base already had it.
    pub accel: f32,
    /// Fastest the base's turn rate changes toward the commanded one, rad/s² (default 2.0:
    /// the watchdog's `accel_omega`); 0 = at once.
    pub accel_omega: f32,
    /// Reaction time: from the observation to the base starting to brake (default 100 ms,
    /// one control period: the command computed now takes effect in the next period).
    pub reaction_ms: Millis,
    /// Age of what the planner is told about people when its command starts to act
    /// (default 100 ms: one control period, the benchmark's one-tick-old scan, and more
    /// than the firmware's measurement-to-release time): each person is first moved on
    /// along their velocity by this long (ISO/TS 15066 counts the sensing time in the
    /// person's approach, S_h = v_h·(T_r + T_s)).
    pub sensing_ms: Millis,
    /// Clearance kept at standstill, m (default 0.1: the detector's position noise σ
    /// 0.1 m, ISO/TS 15066's intrusion and uncertainty allowance C).
    pub margin: f32,
    /// Hardest deceleration assumed of a person walking away, m/s² (default 3.0: a walker
    /// stops from 1.5 m/s within about one step, 0.5 s); 0 = no credit for walking away.
    pub person_decel: f32,
    /// Radius of a person's disc, m (default 0.3: half a large adult's shoulder breadth
    /// plus arm swing; the benchmarks' person radius).
    pub person_radius: f32,
    /// Half the footprint's length, from its centre (`mppi.body_offset` ahead of the pose
    /// origin) to its front and rear edge, m (default 0.306: the Scout Mini is 0.612 m long).
    pub half_length: f32,
    /// Half the footprint's width, m (default 0.29: the Scout Mini is 0.580 m wide).
    pub half_width: f32,
    /// A person seen this cycle whose position is closer than this to the sensor covers it,
    /// m (default 0.3, the person's radius; 0 = never): the scan is then blind, nobody
    /// beyond that person can be seen, and the guard stops the robot ([`sensor_covered`]).
    pub blind_radius: f32,
    /// After a blind scan the robot stays stopped this much longer once the sensor is clear,
    /// ms (default 0 = it may move at once; not in the paper): people hidden meanwhile
    /// reappear as new tracks with no velocity, or not yet at all, and are seen again
    /// within a few scans (`Planner`'s guard holds the zero command; measured, docs/benchmark.md).
    pub blind_hold_ms: Millis,
    /// Where the people sensor (the lidar) is, m ahead of the pose origin along the heading
    /// (default 0: the perception host reports people from the pose origin).
    pub sensor_offset: f32,
    /// Speed assumed of someone whose velocity is not yet known (a track with fewer than two
    /// observations and no reported velocity: first seen this cycle, or seen once and then
    /// lost; with `predict.reported_velocity` and a host that reports velocities, nobody),
    /// walking straight at
    /// the footprint centre (up to its edge) until their next observation, m/s (default 0 =
    /// taken as standing; 1.5 is a brisk walk: measured and off, docs/benchmark.md). See
    /// [`unknown_copy`].
    pub unknown_speed: f32,
    /// The standstill clearance grows by this many times the detector's position noise
    /// estimated from the tracks (`predict::noise`, the same running estimate as
    /// `predict.auto_smooth`'s), m per m (default 0 = off; not in the paper): ISO/TS
    /// 15066's position uncertainty of the person Z_d, from what the sensor's own tracks
    /// show rather than a datasheet. Exact detections add nothing.
    pub noise_sigmas: f32,
}

impl Default for GuardConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            decel: 1.0,
            accel: 1.0,
            accel_omega: 2.0,
            reaction_ms: Millis::new(100),
            sensing_ms: Millis::new(100),
            margin: 0.1,
            person_decel: 3.0,
            person_radius: 0.3,
            half_length: 0.306,
            half_width: 0.29,
            blind_radius: 0.3,
            blind_hold_ms: Millis::ZERO,
            sensor_offset: 0.0,
            unknown_speed: 0.0,
            noise_sigmas: 0.0,
        }
    }
}

impl GuardConfig {
    /// The reaction time in seconds.
    pub fn reaction_s(&self) -> f32 {
        self.reaction_ms.as_secs_f32()
    }

    /// Checks every field (names them `planner.guard.*`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        duration("planner.guard.reaction_ms", self.reaction_ms, 0, 10_000)?;
        duration("planner.guard.sensing_ms", self.sensing_ms, 0, 10_000)?;
        positive_upto("planner.guard.decel", self.decel, 100.0)?;
        non_negative_upto("planner.guard.accel", self.accel, 100.0)?;
        non_negative_upto("planner.guard.accel_omega", self.accel_omega, 100.0)?;
        non_negative_upto("planner.guard.margin", self.margin, 10.0)?;
        non_negative_upto("planner.guard.person_decel", self.person_decel, 100.0)?;
        non_negative_upto("planner.guard.person_radius", self.person_radius, 10.0)?;
        non_negative_upto("planner.guard.half_length", self.half_length, 10.0)?;
        non_negative_upto("planner.guard.half_width", self.half_width, 10.0)?;
        non_negative_upto("planner.guard.blind_radius", self.blind_radius, 10.0)?;
        duration("planner.guard.blind_hold_ms", self.blind_hold_ms, 0, 10_000)?;
        non_negative_upto("planner.guard.unknown_speed", self.unknown_speed, 10.0)?;
        non_negative_upto("planner.guard.noise_sigmas", self.noise_sigmas, 10.0)?;
        within("planner.guard.sensor_offset", self.sensor_offset, -2.0, 2.0)?;
        Ok(())
    }
}

/// Distance the robot travels from speed `v` ≥ 0 to standstill: `v·t_r` while it reacts,
/// then `v²/(2a)` braking at `decel`, m.
pub fn stop_distance(v: f32, decel: f32, reaction_s: f32) -> f32 {
    v * reaction_s + v * v / (2.0 * decel)
}

/// Clearance between the footprint (a box of half-sizes `half_length` × `half_width`
/// centred at the origin of `rel`'s frame, x forward) and a person's disc at `rel`, m
/// (negative when they overlap: the disc's centre inside the box gives −radius).
pub fn footprint_gap(rel: Vec2, cfg: &GuardConfig) -> f32 {
    let dx = (rel.x.abs() - cfg.half_length).max(0.0);
    let dy = (rel.y.abs() - cfg.half_width).max(0.0);
    libm::sqrtf(dx * dx + dy * dy) - cfg.person_radius
}

/// Where a person at `p` walking at `vel` is after `t` seconds if they keep walking
/// (`stopping` false) or stop as hard as a walker can (`stopping` true: decelerating along
/// their velocity at `person_decel`, then standing).
pub fn person_at(p: Vec2, vel: Vec2, t: f32, stopping: bool, cfg: &GuardConfig) -> Vec2 {
    if !stopping || !(cfg.person_decel > 0.0) {
        return p + vel * t;
    }
    let speed = libm::sqrtf(vel.x * vel.x + vel.y * vel.y);
    if !(speed > 0.0) {
        return p;
    }
    let t_stop = speed / cfg.person_decel;
    let tt = t.min(t_stop);
    // Distance covered: speed·tt − b·tt²/2, along the unit velocity.
    p + vel * (tt - cfg.person_decel * tt * tt / (2.0 * speed))
}

/// Time sampling of the braking check, s: half a planning step of 0.1 s, so that a head-on
/// approach at 3.5 m/s moves 0.18 m between samples, less than the footprint's half-width.
pub const SAMPLE_S: f32 = 0.05;

/// Most samples of one braking check (a stop from 10 m/s at 0.1 m/s² would be longer; the
/// check then ends at this many samples, 20 s).
pub const MAX_SAMPLES: usize = 400;

/// Bisection steps of [`limit_velocity`] and [`limit_turn`] (7: to 1/128 of the command).
pub const BISECTIONS: usize = 7;

/// Up to this many people enter one check (the track table's capacity).
const CAP: usize = 2 * crate::capacity::MAX_PEOPLE;

/// The base's speed along its direction of travel `t` seconds into the reaction time, from
/// the present speed `s0` toward the commanded `s_cmd` (both ≥ 0): up at most at `accel`,
/// down at most at `decel`; with `accel` 0 the command at once (the base is taken to have
/// it already), m/s.
pub fn reaction_speed(cfg: &GuardConfig, s0: f32, s_cmd: f32, t: f32) -> f32 {
    if !(cfg.accel > 0.0) {
        s_cmd
    } else if s_cmd >= s0 {
        (s0 + cfg.accel * t).min(s_cmd)
    } else {
        (s0 - cfg.decel * t).max(s_cmd)
    }
}

/// The base's turn rate `t` seconds into the guard's motion, from the present `w0` toward
/// the commanded `w_cmd` at most at `accel_omega` (with 0: the command at once), rad/s.
pub fn turn_rate(cfg: &GuardConfig, w0: f32, w_cmd: f32, t: f32) -> f32 {
    if !(cfg.accel_omega > 0.0) {
        return w_cmd;
    }
    let step = cfg.accel_omega * t;
    if !(step >= 0.0 && step.is_finite()) {
        // An infinite rate (not a validated configuration): the command, once under way.
        return if t > 0.0 { w_cmd } else { w0 };
    }
    w0 + (w_cmd - w0).clamp(-step, step)
}

/// The turn rate `t` seconds into the guard's motion: toward the command while the base
/// reacts ([`turn_rate`]), then from `w_r` (its value at `t_r`) braking to zero at
/// `accel_omega`, rad/s. With `accel_omega` 0 (the base has the command at once, the model
/// before) the commanded rate all along.
pub fn braking_turn_rate(
    cfg: &GuardConfig,
    w0: f32,
    w_cmd: f32,
    w_r: f32,
    t_r: f32,
    t: f32,
) -> f32 {
    if t <= t_r || !(cfg.accel_omega > 0.0) {
        turn_rate(cfg, w0, w_cmd, t)
    } else {
        let left = (w_r.abs() - cfg.accel_omega * (t - t_r)).max(0.0);
        left.copysign(w_r)
    }
}

/// `w` (world frame) in the body frame of a robot heading (`cos`, `sin`).
fn to_body(w: Vec2, cos: f32, sin: f32) -> Vec2 {
    Vec2::new(w.x * cos + w.y * sin, -w.x * sin + w.y * cos)
}

/// A gap counts as closed by the robot when it is smaller than the standing robot's by
/// more than this, m (float noise).
const GAP_EPS: f32 = 1e-4;

/// Does the stop after command (`v`, `omega`) fit? `v`'s sign is the direction of travel;
/// `start` is the base's present velocity (measured, or the last command). The robot, from
/// `pose` with its footprint centre `body_offset` ahead, moves for `reaction_s` from its
/// present speed toward the command ([`reaction_speed`]), then brakes at `decel` to
/// standstill, its turn rate moving toward `omega` while it reacts and then braking
/// ([`braking_turn_rate`]); every `SAMPLE_S` of that motion, each person it is moving
/// toward (ahead of the footprint centre in the direction of travel; with `v` = 0, each
/// person whose gap the turn's sweep has closed) must be at least `margin` from the footprint,
/// whether they keep walking at their velocity or stop ([`person_at`]). People it moves
/// away from, and anyone after the robot has stopped, do not count: that contact would be
/// theirs. With `v` = 0 the motion is the turn and the stop of the present travel. A
/// present velocity against the direction of travel counts as standing (the
/// base reverses through zero); a non-finite one as the command itself. A non-finite `v`,
/// or a gap the arithmetic loses, does not fit. `people` are
/// (position, velocity) as they are when the command acts ([`limit_velocity`] moves them
/// on by `sensing_ms` first).
pub fn stop_fits(
    cfg: &GuardConfig,
    pose: &Pose2,
    body_offset: f32,
    start: Command,
    v: f32,
    omega: f32,
    people: &[(Vec2, Vec2)],
) -> bool {
    if !v.is_finite() {
        return false;
    }
    let speed = v.abs();
    let omega = if omega.is_finite() { omega } else { 0.0 };
    if !(speed > 0.0) && omega == 0.0 {
        return true;
    }
    let dir = if v < 0.0 { -1.0 } else { 1.0 };
    let s0 = if start.v.is_finite() {
        (dir * start.v).max(0.0)
    } else {
        speed
    };
    let w0 = if start.omega.is_finite() {
        start.omega
    } else {
        omega
    };
    let t_r = cfg.reaction_s();
    let s_r = reaction_speed(cfg, s0, speed, t_r);
    // The motion ends when both the travel and the turn have stopped.
    let w_r = turn_rate(cfg, w0, omega, t_r);
    let t_turn = if cfg.accel_omega > 0.0 {
        t_r + w_r.abs() / cfg.accel_omega
    } else {
        t_r
    };
    let t_stop = (t_r + s_r / cfg.decel).max(t_turn);
    // Speed profile: toward the command while reacting, then braking at `decel`.
    let sp = |t: f32| {
        if t <= t_r {
            reaction_speed(cfg, s0, speed, t)
        } else {
            (s_r - cfg.decel * (t - t_r)).max(0.0)
        }
    };
    let mut theta = pose.theta;
    let mut pos = Vec2::new(pose.x, pose.y);
    let (sin0, cos0) = (libm::sinf(theta), libm::cosf(theta));
    let centre0 = pos + Vec2::new(cos0, sin0) * body_offset;
    let mut t = 0.0f32;
    for _ in 0..MAX_SAMPLES {
        if !(t < t_stop) {
            break;
        }
        let t1 = (t + SAMPLE_S).min(t_stop);
        // Mean speed and turn rate over [t, t1] (trapezoid).
        let ds = 0.5 * (sp(t) + sp(t1)) * (t1 - t);
        let wr = |t: f32| braking_turn_rate(cfg, w0, omega, w_r, t_r, t);
        let dth = 0.5 * (wr(t) + wr(t1)) * (t1 - t);
        let mid = theta + 0.5 * dth;
        pos += Vec2::new(libm::cosf(mid), libm::sinf(mid)) * (dir * ds);
        theta += dth;
        t = t1;
        let (sin, cos) = (libm::sinf(theta), libm::cosf(theta));
        let centre = pos + Vec2::new(cos, sin) * body_offset;
        for &(p, vel) in people {
            for stopping in [false, true] {
                let q = person_at(p, vel, t, stopping, cfg);
                let gap = footprint_gap(to_body(q - centre, cos, sin), cfg);
                if !gap.is_finite() {
                    // A position the arithmetic lost (overflow): not known to fit.
                    return false;
                }
                if gap >= cfg.margin {
                    continue;
                }
                // Someone ahead of the footprint centre in the direction of travel counts;
                // so does anyone whose gap the robot's own motion (travel and turn, as a
                // turn's sweep) has closed: the same person against the footprint left
                // where it was.
                let rel = to_body(q - centre, cos, sin);
                let counts = if speed > 0.0 {
                    dir * rel.x > 0.0
                } else {
                    gap < footprint_gap(to_body(q - centre0, cos0, sin0), cfg) - GAP_EPS
                };
                if counts {
                    return false;
                }
            }
        }
    }
    true
}

/// `v` limited so that [`stop_fits`] (the largest such speed, same sign, to 1/128 of
/// `|v|` by bisection: 0.016 m/s at 2 m/s); unchanged when its stop already fits. Returns the velocity and the
/// limit (∞ when `v` was not limited). `start` is the base's present velocity (see
/// [`stop_fits`]). Non-finite people are ignored; at most 2·[`crate::capacity::MAX_PEOPLE`]
/// are considered (the first ones).
pub fn limit_velocity(
    cfg: &GuardConfig,
    pose: &Pose2,
    body_offset: f32,
    start: Command,
    v: f32,
    omega: f32,
    people: impl Iterator<Item = (Vec2, Vec2)>,
) -> (f32, f32) {
    if !(v.abs() > 0.0) || !v.is_finite() {
        return (v, f32::INFINITY);
    }
    let at = Scene {
        cfg,
        pose,
        body_offset,
        start,
    };
    at.speed_limit(v, omega, &at.near(v, omega, people))
}

/// The turn rate of a robot commanded to stand (`v` = 0) limited so that the sweep of its
/// footprint while it turns and stops fits ([`stop_fits`] with `v` = 0): `omega`
/// unchanged when it fits, else the largest rate of the same sign that does (bisection,
/// [`BISECTIONS`] steps); a non-finite `omega` gives 0. People as for [`limit_velocity`].
pub fn limit_turn(
    cfg: &GuardConfig,
    pose: &Pose2,
    body_offset: f32,
    start: Command,
    omega: f32,
    people: impl Iterator<Item = (Vec2, Vec2)>,
) -> f32 {
    if !omega.is_finite() {
        return 0.0;
    }
    if !(omega.abs() > 0.0) {
        return omega;
    }
    let at = Scene {
        cfg,
        pose,
        body_offset,
        start,
    };
    at.turn_limit(omega, &at.near(0.0, omega, people))
}

/// What every check of one cycle shares: the guard's parameters, the robot's pose and
/// footprint offset, and the base's present velocity.
struct Scene<'a> {
    cfg: &'a GuardConfig,
    pose: &'a Pose2,
    body_offset: f32,
    start: Command,
}

impl Scene<'_> {
    /// [`stop_fits`] for command (`v`, `omega`).
    fn fits(&self, v: f32, omega: f32, near: &[(Vec2, Vec2)]) -> bool {
        stop_fits(
            self.cfg,
            self.pose,
            self.body_offset,
            self.start,
            v,
            omega,
            near,
        )
    }

    /// The people (moved on by `sensing_ms`) who could be reached within the stop after
    /// command (`v`, `omega`): robot travel plus the footprint's reach plus their walk
    /// while the robot moves, at the faster of the command and the present speed and turn
    /// rate. Non-finite positions are dropped, non-finite velocities read as standing; at
    /// most [`CAP`].
    fn near(
        &self,
        v: f32,
        omega: f32,
        people: impl Iterator<Item = (Vec2, Vec2)>,
    ) -> heapless::Vec<(Vec2, Vec2), CAP> {
        let cfg = self.cfg;
        let size = |x: f32| if x.is_finite() { x.abs() } else { 0.0 };
        let s_max = size(v).max(size(self.start.v));
        let w_max = size(omega).max(size(self.start.omega));
        // The motion lasts until both the travel and the turn have stopped.
        let t_turn = if cfg.accel_omega > 0.0 {
            w_max / cfg.accel_omega
        } else {
            0.0
        };
        let t_stop = cfg.reaction_s() + (s_max / cfg.decel).max(t_turn);
        let reach = stop_distance(s_max, cfg.decel, cfg.reaction_s())
            + libm::sqrtf(cfg.half_length * cfg.half_length + cfg.half_width * cfg.half_width)
            + self.body_offset.abs()
            + cfg.person_radius
            + cfg.margin;
        let mut near = heapless::Vec::<(Vec2, Vec2), CAP>::new();
        let origin = Vec2::new(self.pose.x, self.pose.y);
        for (p, vel) in people {
            if near.is_full() {
                break;
            }
            if !(p.x.is_finite() && p.y.is_finite()) {
                continue;
            }
            let vel = if vel.x.is_finite() && vel.y.is_finite() {
                vel
            } else {
                Vec2::zeros()
            };
            // Where the person is by the time the command acts (the observation's age).
            let p = p + vel * cfg.sensing_ms.as_secs_f32();
            if (p - origin).norm() > reach + vel.norm() * t_stop {
                continue;
            }
            let _ = near.push((p, vel));
        }
        near
    }

    /// [`limit_velocity`] for a finite, non-zero `v` against people from [`Self::near`].
    fn speed_limit(&self, v: f32, omega: f32, near: &[(Vec2, Vec2)]) -> (f32, f32) {
        match limited(v, |x| self.fits(x, omega, near)) {
            Some(lo) => (v.signum() * lo, lo),
            None => (v, f32::INFINITY),
        }
    }

    /// [`limit_turn`] for a finite, non-zero `omega` against people from [`Self::near`].
    fn turn_limit(&self, omega: f32, near: &[(Vec2, Vec2)]) -> f32 {
        limited(omega, |w| self.fits(0.0, w, near)).map_or(omega, |lo| omega.signum() * lo)
    }
}

/// `None` when `fits(value)` holds; otherwise the largest magnitude in [0, |`value`|] of
/// `value`'s sign that fits, by [`largest_fitting`] (`fits` takes the signed value).
fn limited(value: f32, fits: impl Fn(f32) -> bool) -> Option<f32> {
    if fits(value) {
        return None;
    }
    Some(largest_fitting(value.abs(), |x| fits(value.signum() * x)))
}

/// The largest magnitude in [0, `max`] for which `fits` holds, to `max`/2^[`BISECTIONS`]
/// by bisection (`fits(0)` taken as true, `fits(max)` as false); the midpoint is
/// `lo + (hi − lo)/2`, which cannot overflow.
fn largest_fitting(max: f32, fits: impl Fn(f32) -> bool) -> f32 {
    let (mut lo, mut hi) = (0.0f32, max);
    for _ in 0..BISECTIONS {
        let mid = lo + 0.5 * (hi - lo);
        if fits(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// What [`limit_command`] decided for one command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guarded {
    /// The command to send.
    pub command: Command,
    /// The speed limit, m/s (∞ when nothing limits the speed or the guard is off; 0 while
    /// the sensor is covered).
    pub limit: f32,
    /// Someone seen stands over the sensor ([`sensor_covered`]): the command is zero.
    pub sensor_covered: bool,
}

/// The point `d` metres ahead of `pose` along its heading.
fn ahead(pose: &Pose2, d: f32) -> Vec2 {
    pose.position() + Vec2::new(libm::cosf(pose.theta), libm::sinf(pose.theta)) * d
}

/// The guard on `cmd` against everyone in `preds` (each one's position now, `path[0]`, and
/// velocity): zero while someone seen covers the sensor ([`sensor_covered`]); otherwise
/// `cmd` with its linear velocity limited by [`limit_velocity`] and, when that leaves it
/// standing, its turn rate by [`limit_turn`]; with the speed limit. `start` is the base's
/// present velocity. The one entry point of the planner and of the benchmark's baselines.
pub fn limit_command(
    cfg: &GuardConfig,
    pose: &Pose2,
    body_offset: f32,
    start: Command,
    cmd: Command,
    preds: &Predictions,
) -> Guarded {
    let pass = |command| Guarded {
        command,
        limit: f32::INFINITY,
        sensor_covered: false,
    };
    if !cfg.enabled {
        return pass(cmd);
    }
    if sensor_covered(cfg, pose, preds.iter().map(|q| (q.path[0], q.seen))) {
        return Guarded {
            command: Command::ZERO,
            limit: 0.0,
            sensor_covered: true,
        };
    }
    if cmd.v == 0.0 && cmd.omega == 0.0 {
        return pass(cmd);
    }
    let at = Scene {
        cfg,
        pose,
        body_offset,
        start,
    };
    // One filter for both checks: the reach of (v, ω) covers that of the turn alone.
    let centre = ahead(pose, body_offset);
    // Someone whose velocity is unknown counts twice, where seen and where a walk at the
    // robot until the next observation would bring them: whichever limits more.
    let near = at.near(
        cmd.v,
        cmd.omega,
        preds.iter().flat_map(|q| {
            core::iter::once((q.path[0], q.velocity))
                .chain(unknown_copy(cfg, centre, pose.theta, q))
        }),
    );
    let (v, limit) = if cmd.v.abs() > 0.0 && cmd.v.is_finite() {
        at.speed_limit(cmd.v, cmd.omega, &near)
    } else {
        (cmd.v, f32::INFINITY)
    };
    // Standing, the turn itself may sweep the footprint into someone (as `limit_turn`).
    let omega = if v != 0.0 || cmd.omega == 0.0 {
        cmd.omega
    } else if !cmd.omega.is_finite() {
        0.0
    } else {
        at.turn_limit(cmd.omega, &near)
    };
    Guarded {
        command: Command::new(v, omega),
        limit,
        sensor_covered: false,
    }
}

/// The second copy the guard counts of `q` while its velocity is unknown (a track with one
/// observation has none yet, and zero counts them as standing), as (position, velocity):
/// standing where walking at `unknown_speed` straight at the footprint centre `centre`
/// would bring them by their next observation, which measures their velocity: within
/// `reaction_ms` + `sensing_ms`, plus the time they have been unseen (`unseen_s`, a track
/// seen once and then lost). Someone who appears beside the robot (from behind someone
/// else, or back from a blind scan) may be walking into it. The walk ends at the
/// footprint's edge (`half_length` × `half_width` about `centre`, facing `heading`): a
/// disc centred inside the box has the same gap whatever the robot does
/// ([`footprint_gap`]), and one at the centre is ahead of no motion, so walking further
/// would make a faster walker count for less. Someone already at or inside the edge is
/// copied where they are. `None` when the velocity is known, the option is off
/// (`unknown_speed` 0) or the position or heading is not finite.
pub fn unknown_copy(
    cfg: &GuardConfig,
    centre: Vec2,
    heading: f32,
    q: &crate::predict::Prediction,
) -> Option<(Vec2, Vec2)> {
    if q.velocity_known || !(cfg.unknown_speed > 0.0) || !heading.is_finite() {
        return None;
    }
    let p = q.path[0];
    let d = centre - p;
    let n = libm::sqrtf(d.x * d.x + d.y * d.y);
    if !n.is_finite() {
        return None;
    }
    let unseen = if q.unseen_s.is_finite() {
        q.unseen_s.max(0.0)
    } else {
        0.0
    };
    let walk = cfg.unknown_speed * (cfg.reaction_s() + cfg.sensing_ms.as_secs_f32() + unseen);
    let edge = edge_distance(cfg, -d, n, heading);
    if !(n > edge) {
        return Some((p, Vec2::zeros()));
    }
    let to = (n - walk).max(edge);
    Some((p + d * ((n - to) / n), Vec2::zeros()))
}

/// How far from the footprint centre, along the world-frame direction `dir` (length `n`
/// > 0) of the robot facing `heading`, a point leaves the footprint box, plus 1 cm, m.
fn edge_distance(cfg: &GuardConfig, dir: Vec2, n: f32, heading: f32) -> f32 {
    let (s, c) = (libm::sinf(heading), libm::cosf(heading));
    // The unit direction in the robot's frame.
    let ux = (c * dir.x + s * dir.y) / n;
    let uy = (-s * dir.x + c * dir.y) / n;
    let along = |half: f32, u: f32| {
        if u.abs() > 1e-6 {
            half / u.abs()
        } else {
            f32::INFINITY
        }
    };
    along(cfg.half_length, ux).min(along(cfg.half_width, uy)) + 0.01
}

/// Whether someone seen this cycle stands closer than `blind_radius` to the sensor
/// (`sensor_offset` ahead of the pose origin); `people` are (position, seen now). Their
/// body covers it, so the scan shows nothing beyond them and the people near the robot
/// are unknown; the robot then stops (and stays stopped while it lasts): moving blind, it
/// may drive into someone it cannot see. People extrapolated while unseen do not count
/// (their position is a guess). Non-finite positions never cover it.
pub fn sensor_covered(
    cfg: &GuardConfig,
    pose: &Pose2,
    people: impl IntoIterator<Item = (Vec2, bool)>,
) -> bool {
    if !(cfg.blind_radius > 0.0) {
        return false;
    }
    let at = ahead(pose, cfg.sensor_offset);
    let r2 = cfg.blind_radius * cfg.blind_radius;
    people.into_iter().any(|(p, seen)| {
        let d = p - at;
        seen && d.x * d.x + d.y * d.y < r2
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Problem;

    /// A prediction of someone at `p` (velocity `v`, known or not) for the unit tests.
    fn person(p: (f32, f32), v: (f32, f32), known: bool) -> crate::predict::Prediction {
        crate::predict::Prediction {
            id: 7,
            velocity: Vec2::new(v.0, v.1),
            seen: true,
            unseen_s: 0.0,
            velocity_known: known,
            path: [Vec2::new(p.0, p.1); crate::capacity::MAX_HORIZON + 1],
        }
    }

    /// The sensor is `sensor_offset` ahead of the pose origin along the heading: robot at
    /// (1, 2) facing +y with the sensor 0.25 m ahead, so at (1, 2.25).
    #[test]
    fn the_covered_sensor_is_where_the_offset_puts_it() {
        let cfg = GuardConfig {
            sensor_offset: 0.25,
            ..GuardConfig::default()
        };
        let pose = Pose2::new(1.0, 2.0, core::f32::consts::FRAC_PI_2);
        let at =
            |x: f32, y: f32, seen: bool| sensor_covered(&cfg, &pose, [(Vec2::new(x, y), seen)]);
        assert!(at(1.0, 2.45, true), "0.2 m from the sensor");
        assert!(
            !at(1.0, 1.85, true),
            "0.15 m behind the pose origin: 0.4 m from the sensor"
        );
        assert!(
            at(1.0, 1.98, true),
            "0.27 m from the sensor, behind the pose origin"
        );
        assert!(
            !at(1.0, 2.25, false),
            "extrapolated, not seen: a guess covers nothing"
        );
        assert!(!at(f32::NAN, 2.25, true) && !at(f32::INFINITY, 2.25, true));
        let off = GuardConfig {
            blind_radius: 0.0,
            ..cfg
        };
        assert!(!sensor_covered(&off, &pose, [(Vec2::new(1.0, 2.25), true)]));
        // The default puts the sensor at the pose origin.
        let d = GuardConfig::default();
        assert!(sensor_covered(&d, &pose, [(Vec2::new(1.1, 2.1), true)]));
        assert!(!sensor_covered(&d, &pose, [(Vec2::new(1.0, 2.45), true)]));
    }

    /// An unknown velocity adds a standing copy moved `unknown_speed` · (reaction +
    /// sensing + time unseen) straight toward the footprint centre (world frame), ending at
    /// the footprint's edge; a known velocity, `unknown_speed` 0 or a non-finite position
    /// or heading adds none.
    #[test]
    fn an_unknown_velocity_adds_a_copy_nearer_the_footprint_centre() {
        let cfg = GuardConfig {
            unknown_speed: 1.5,
            ..GuardConfig::default()
        };
        // 1.5 m/s for 100 ms reaction + 100 ms sensing: 0.3 m. The robot faces +y, so its
        // box reaches half_length (0.306 m) along y and half_width (0.29 m) along x.
        let centre = Vec2::new(1.0, 2.25);
        let heading = core::f32::consts::FRAC_PI_2;
        let copy = |c: &GuardConfig, p: (f32, f32), v: (f32, f32), known: bool| {
            unknown_copy(c, centre, heading, &person(p, v, known))
        };
        let (p, v) = copy(&cfg, (1.0, 4.25), (0.0, 0.0), false).unwrap();
        assert!((p - Vec2::new(1.0, 3.95)).norm() < 1e-5, "{p:?}");
        assert_eq!(v, Vec2::zeros());
        let (p, _) = copy(&cfg, (-2.0, 2.25), (0.0, 0.0), false).unwrap();
        assert!((p - Vec2::new(-1.7, 2.25)).norm() < 1e-5, "{p:?}");
        // Nearer than the walk from the edge: the walk ends 1 cm outside the box.
        let (p, _) = copy(&cfg, (1.0, 2.75), (0.0, 0.0), false).unwrap();
        assert!((p - Vec2::new(1.0, 2.25 + 0.316)).norm() < 1e-5, "{p:?}");
        let (p, _) = copy(&cfg, (1.5, 2.25), (0.0, 0.0), false).unwrap();
        assert!((p - Vec2::new(1.0 + 0.30, 2.25)).norm() < 1e-5, "{p:?}");
        // Already inside the edge, or at the centre: copied where they are.
        let (p, _) = copy(&cfg, (1.0, 2.45), (0.0, 0.0), false).unwrap();
        assert_eq!(p, Vec2::new(1.0, 2.45));
        let (p, _) = copy(&cfg, (1.0, 2.25), (0.0, 0.0), false).unwrap();
        assert_eq!(p, centre);
        let slow = GuardConfig {
            reaction_ms: Millis::new(50),
            sensing_ms: Millis::ZERO,
            ..cfg
        };
        let (p, _) = copy(&slow, (1.0, 4.25), (0.0, 0.0), false).unwrap();
        assert!((p - Vec2::new(1.0, 4.175)).norm() < 1e-5, "{p:?}");
        // Seen once, then unseen for 0.4 s: they may have walked 0.6 s at the robot.
        let mut lost = person((1.0, 4.25), (0.0, 0.0), false);
        lost.seen = false;
        lost.unseen_s = 0.4;
        let (p, _) = unknown_copy(&cfg, centre, heading, &lost).unwrap();
        assert!((p - Vec2::new(1.0, 3.35)).norm() < 1e-5, "{p:?}");
        lost.unseen_s = f32::NAN;
        let (p, _) = unknown_copy(&cfg, centre, heading, &lost).unwrap();
        assert!((p - Vec2::new(1.0, 3.95)).norm() < 1e-5, "{p:?}");
        assert_eq!(copy(&cfg, (1.0, 4.25), (0.3, 0.0), true), None);
        let off = GuardConfig {
            unknown_speed: 0.0,
            ..cfg
        };
        assert_eq!(copy(&off, (1.0, 4.25), (0.0, 0.0), false), None);
        assert_eq!(copy(&cfg, (f32::NAN, 2.0), (0.0, 0.0), false), None);
        assert_eq!(copy(&cfg, (f32::INFINITY, 2.0), (0.0, 0.0), false), None);
        let q = person((1.0, 4.25), (0.0, 0.0), false);
        assert_eq!(unknown_copy(&cfg, centre, f32::NAN, &q), None);
    }

    /// Forward, with the footprint centre 0.25 m ahead of the pose and the robot facing
    /// +y: someone first seen 1.15 m ahead of the centre limits the speed more than the
    /// same person measured standing; and a faster assumed walk never limits less (the
    /// copy stops at the footprint's edge, not at the centre, where it would count for
    /// nothing).
    #[test]
    fn someone_first_seen_ahead_limits_the_speed() {
        // The copy stands 0.3 m nearer: 1.5 m/s for reaction 100 ms + sensing 100 ms.
        let cfg = GuardConfig {
            accel: 0.0,
            accel_omega: 0.0,
            unknown_speed: 1.5,
            ..GuardConfig::default()
        };
        let pose = Pose2::new(0.0, 0.0, core::f32::consts::FRAC_PI_2);
        let mut preds = Predictions::new();
        let cmd = Command::new(1.5, 0.0);
        let limit = |c: &GuardConfig, preds: &Predictions| {
            limit_command(c, &pose, 0.25, STILL, cmd, preds).limit
        };
        preds.push_for_test(person((0.0, 1.15 + 0.25), (0.0, 0.0), true));
        let standing = limit(&cfg, &preds);
        preds.clear_for_test();
        preds.push_for_test(person((0.0, 1.15 + 0.25), (0.0, 0.0), false));
        let first = limit(&cfg, &preds);
        assert!(first < standing, "first seen {first} < standing {standing}");
        // First seen 0.75 m ahead of the centre, 0.14 m clear of the footprint: the limit
        // falls as the assumed walking speed rises, and stays at zero.
        preds.clear_for_test();
        preds.push_for_test(person((0.0, 0.75 + 0.25), (0.0, 0.0), false));
        let mut last = f32::INFINITY;
        for speed in [0.0, 0.5, 1.5, 3.5, 5.0, 10.0] {
            let c = GuardConfig {
                unknown_speed: speed,
                ..cfg
            };
            let l = limit(&c, &preds);
            assert!(l <= last, "unknown_speed {speed}: limit {l} above {last}");
            if speed >= 1.5 {
                assert_eq!(l, 0.0, "unknown_speed {speed}");
            }
            last = l;
        }
    }

    /// Standing and turning: someone first seen beside the front corner limits the turn
    /// when their velocity is unknown (their copy one walk nearer), not when it is known
    /// to be zero or the option is off.
    #[test]
    fn someone_first_seen_beside_limits_a_turn_on_the_spot() {
        let cfg = GuardConfig {
            unknown_speed: 1.5,
            ..GuardConfig::default()
        };
        let off = GuardConfig {
            unknown_speed: 0.0,
            ..cfg
        };
        let pose = pose();
        let start = Command::new(0.0, 1.0);
        let cmd = Command::new(0.0, 1.0);
        let turn = |c: &GuardConfig, known: bool| {
            let mut preds = Predictions::new();
            preds.push_for_test(person((0.5, 0.866), (0.0, 0.0), known));
            limit_command(c, &pose, 0.0, start, cmd, &preds)
                .command
                .omega
        };
        assert_eq!(turn(&off, false), 1.0);
        assert_eq!(turn(&cfg, true), 1.0);
        let first = turn(&cfg, false);
        assert!(first < 0.5, "first seen: turn {first}");
    }

    fn pose() -> Pose2 {
        Pose2::new(0.0, 0.0, 0.0)
    }

    /// The defaults with a base that reaches any command at once (the stop modelled from
    /// the command): the closed forms below hold for it.
    fn instant() -> GuardConfig {
        GuardConfig {
            accel: 0.0,
            accel_omega: 0.0,
            sensing_ms: Millis::ZERO,
            ..GuardConfig::default()
        }
    }

    const STILL: Command = Command::ZERO;

    /// The limited speed for command (`v`, `w`) with the footprint centre `off` ahead, the
    /// base at `start` and one person at `p` walking at `vel`.
    fn at(
        cfg: &GuardConfig,
        off: f32,
        start: Command,
        (v, w): (f32, f32),
        p: (f32, f32),
        vel: (f32, f32),
    ) -> f32 {
        limit_velocity(cfg, &pose(), off, start, v, w, one(p, vel)).0
    }

    fn one(p: (f32, f32), v: (f32, f32)) -> impl Iterator<Item = (Vec2, Vec2)> {
        core::iter::once((Vec2::new(p.0, p.1), Vec2::new(v.0, v.1)))
    }

    fn lim(v: f32, p: (f32, f32), vel: (f32, f32)) -> f32 {
        limit_velocity(&instant(), &pose(), 0.0, STILL, v, 0.0, one(p, vel)).0
    }

    #[test]
    fn head_on_pedestrian_caps_the_command_so_the_stop_fits() {
        let cfg = instant();
        // A person 3 m ahead walking toward the robot at 1.2 m/s; the planner asks 2 m/s.
        let (v, limit) = limit_velocity(
            &cfg,
            &pose(),
            0.0,
            STILL,
            2.0,
            0.0,
            one((3.0, 0.0), (-1.2, 0.0)),
        );
        assert!(v < 2.0 && v > 0.1, "capped, not stopped: {v}");
        assert_eq!(v, limit);
        // The closed form: robot's stop plus the person's walk in the same time.
        let gap = 3.0 - cfg.half_length - cfg.person_radius - cfg.margin;
        let need = |v: f32| {
            stop_distance(v, cfg.decel, cfg.reaction_s()) + 1.2 * (cfg.reaction_s() + v / cfg.decel)
        };
        assert!(need(v) <= gap + 1e-3, "the stop fits: {} <= {gap}", need(v));
        assert!(need(v + 0.05) > gap, "and not much more: {v}");
        // Standing still, the same person 3 m ahead allows more.
        let still = lim(2.0, (3.0, 0.0), (0.0, 0.0));
        assert!(still > v, "{still} > {v}");
        // Close and closing fast: no forward motion at all.
        assert_eq!(lim(1.0, (0.8, 0.0), (-1.5, 0.0)), 0.0);
    }

    #[test]
    fn clear_path_leaves_the_command_unchanged() {
        let cfg = instant();
        let (v, limit) = limit_velocity(&cfg, &pose(), 0.0, STILL, 1.7, 0.3, core::iter::empty());
        assert_eq!((v, limit), (1.7, f32::INFINITY));
        // Far ahead, behind while driving forward, beside: unchanged.
        assert_eq!(lim(2.0, (10.0, 0.0), (0.0, 0.0)), 2.0);
        assert_eq!(lim(2.0, (-0.7, 0.0), (1.0, 0.0)), 2.0);
        assert_eq!(lim(2.0, (0.0, 0.8), (0.0, 0.0)), 2.0);
        // Crossing ahead, gone before the robot gets there: unchanged.
        assert_eq!(lim(1.0, (1.5, -1.0), (0.0, -1.5)), 1.0);
        // Rotated pose: a person in the world's +y is ahead of a robot facing +y.
        let p = Pose2::new(0.0, 0.0, core::f32::consts::FRAC_PI_2);
        assert!(
            limit_velocity(&cfg, &p, 0.0, STILL, 2.0, 0.0, one((0.0, 1.5), (0.0, 0.0))).0 < 2.0
        );
        assert_eq!(
            limit_velocity(&cfg, &p, 0.0, STILL, 2.0, 0.0, one((1.5, 0.0), (0.0, 0.0))).0,
            2.0
        );
    }

    #[test]
    fn someone_walking_away_is_credited_only_with_their_own_stop() {
        // Following someone 2 m ahead: walking away at 1.5 m/s allows more than standing,
        // but no more than if they stopped hard.
        let standing = lim(2.0, (2.0, 0.0), (0.0, 0.0));
        let leaving = lim(2.0, (2.0, 0.0), (1.5, 0.0));
        assert!(leaving > standing, "{leaving} > {standing}");
        let cfg = instant();
        let gap = 2.0 - cfg.half_length - cfg.person_radius - cfg.margin;
        let credit = 1.5 * 1.5 / (2.0 * cfg.person_decel);
        assert!(stop_distance(leaving, cfg.decel, cfg.reaction_s()) <= gap + credit + 1e-3);
    }

    #[test]
    fn reversing_into_someone_behind_is_refused() {
        // Someone 0.7 m behind the footprint centre (0.094 m from its rear edge's disc).
        assert_eq!(lim(-0.5, (-0.7, 0.1), (0.0, 0.0)), 0.0, "reverse refused");
        // The same person does not hold back forward motion.
        assert_eq!(lim(0.5, (-0.7, 0.1), (0.0, 0.0)), 0.5);
        // With the space behind clear, reversing is allowed.
        assert_eq!(lim(-0.5, (-4.0, 0.0), (0.0, 0.0)), -0.5);
    }

    #[test]
    fn footprint_offset_and_turning_are_modelled() {
        let cfg = instant();
        // With the footprint centre 0.25 m ahead the person is nearer: a lower limit.
        let a = at(&cfg, 0.0, STILL, (2.0, 0.0), (1.6, 0.0), (0.0, 0.0));
        let b = at(&cfg, 0.25, STILL, (2.0, 0.0), (1.6, 0.0), (0.0, 0.0));
        assert!(b < a, "{b} < {a}");
        // Turning left toward someone ahead-left limits more than driving straight past.
        let straight = at(&cfg, 0.0, STILL, (2.0, 0.0), (1.5, 0.9), (0.0, 0.0));
        let turning = at(&cfg, 0.0, STILL, (2.0, 1.0), (1.5, 0.9), (0.0, 0.0));
        assert!(turning < straight, "{turning} < {straight}");
    }

    /// The benchmark's robot: footprint centre 0.25 m ahead, box 0.7 × 0.55 m, braking
    /// 4 m/s², gaining speed at 2 m/s² and turn rate at π rad/s².
    fn bench_robot() -> GuardConfig {
        GuardConfig {
            decel: 4.0,
            accel: 2.0,
            accel_omega: core::f32::consts::PI,
            half_length: 0.35,
            half_width: 0.275,
            // The positions as seen now (the tests below are about the base's motion).
            sensing_ms: Millis::ZERO,
            ..GuardConfig::default()
        }
    }

    #[test]
    fn the_stop_is_modelled_from_the_base_velocity_not_the_command() {
        // Traced on the recordings (UNIV, target 232): someone beside the front half of the
        // footprint, 0.06 m ahead of its centre, stepping forward and toward its side; the
        // base at 0.45 m/s turning right at 0.3 rad/s, MPPI asking 2 m/s at −1.5 rad/s.
        let cfg = bench_robot();
        let at_once = GuardConfig {
            accel: 0.0,
            accel_omega: 0.0,
            ..cfg
        };
        let base = Command::new(0.45, -0.3);
        let person = || one((0.25 + 0.06, 0.65), (0.9, -0.7));
        // Modelled as if the base had the command now, its centre passes the person within
        // the first sample and the stop "fits".
        let (v, limit) = limit_velocity(&at_once, &pose(), 0.25, base, 2.0, -1.5, person());
        assert_eq!((v, limit), (2.0, f32::INFINITY));
        // From the base's own velocity the person stays ahead of the centre and the side
        // closes in: no forward command fits.
        let (v, _) = limit_velocity(&cfg, &pose(), 0.25, base, 2.0, -1.5, person());
        assert_eq!(v, 0.0);
        // Without anyone near, the same command passes unchanged.
        let far = one((6.0, 3.0), (0.0, 0.0));
        assert_eq!(
            limit_velocity(&cfg, &pose(), 0.25, base, 2.0, -1.5, far).0,
            2.0
        );
    }

    #[test]
    fn a_turn_that_sweeps_the_footprint_into_someone_is_limited() {
        // Someone standing just off the front-left corner of a standing robot. Turning
        // left on the spot sweeps the corner into them; a turn on the spot always passed
        // before (only the speed was limited).
        let cfg = bench_robot();
        let spot = (0.25 + 0.35 + 0.1, 0.275 + 0.3 + 0.05);
        let person = || one(spot, (0.0, 0.0));
        let near = [(Vec2::new(spot.0, spot.1), Vec2::zeros())];
        assert!(!stop_fits(&cfg, &pose(), 0.25, STILL, 0.0, 1.57, &near));
        assert!(stop_fits(&cfg, &pose(), 0.25, STILL, 0.0, -1.57, &near));
        // Already inside the margin, every turn toward them is refused: limited to 0.
        let w = limit_turn(&cfg, &pose(), 0.25, STILL, 1.57, person());
        assert_eq!(w, 0.0);
        // A little farther out (0.68 m ahead-left, 0.13 m clear), with the base already
        // turning at 0.5 rad/s: a slower turn fits, and the limit keeps it rather than
        // dropping to zero.
        let farther = (0.65, 0.72);
        let start = Command::new(0.0, 0.5);
        let w = limit_turn(&cfg, &pose(), 0.25, start, 1.57, one(farther, (0.0, 0.0)));
        assert!(w > 0.1 && w < 1.57, "{w}");
        let far_near = [(Vec2::new(farther.0, farther.1), Vec2::zeros())];
        assert!(stop_fits(&cfg, &pose(), 0.25, start, 0.0, w, &far_near));
        assert!(!stop_fits(&cfg, &pose(), 0.25, start, 0.0, 1.57, &far_near));
        // Turning away passes unchanged.
        assert_eq!(
            limit_turn(&cfg, &pose(), 0.25, STILL, -1.57, person()),
            -1.57
        );
        // Someone walking into a robot that turns away does not limit the turn: the gap
        // is closed by them, not by the robot's sweep.
        let walker = || one((0.25 + 0.35 + 0.1, 0.6), (-1.0, -1.0));
        assert_eq!(limit_turn(&cfg, &pose(), 0.25, STILL, -1.0, walker()), -1.0);
        // Nobody near: unchanged.
        assert_eq!(
            limit_turn(&cfg, &pose(), 0.25, STILL, 1.57, core::iter::empty()),
            1.57
        );
    }

    #[test]
    fn people_who_reach_the_sweep_while_the_turn_stops_are_checked() {
        // Standing, turning left at 1.5 rad/s, asked to go on: the turn takes
        // 0.1 + 1.5/π ≈ 0.58 s to stop. Someone 1.3 m to the left walks toward the robot at
        // 1.2 m/s: beyond the reach of a stop of the travel alone (0.1 s: footprint reach
        // 1.10 m plus 0.12 m of walk), within that of the turn's; the sweep meets them.
        let cfg = bench_robot();
        let start = Command::new(0.0, 1.5);
        let walker = || one((0.0, 1.3), (0.0, -1.2));
        let w = limit_turn(&cfg, &pose(), 0.25, start, 1.5, walker());
        assert!(w < 1.5, "{w}");
        // The same person walking away from the robot does not limit the turn.
        let leaving = one((0.0, 1.3), (0.0, 1.2));
        assert_eq!(limit_turn(&cfg, &pose(), 0.25, start, 1.5, leaving), 1.5);
    }

    #[test]
    fn non_finite_inputs_do_not_pass_as_fitting() {
        let cfg = bench_robot();
        let near = [(Vec2::new(3.0, 0.0), Vec2::zeros())];
        let far = || one((3.0, 0.0), (0.0, 0.0));
        for bad in [f32::INFINITY, f32::NAN] {
            assert!(
                !stop_fits(&cfg, &pose(), 0.25, STILL, bad, 0.0, &near),
                "{bad}"
            );
            assert_eq!(
                limit_turn(&cfg, &pose(), 0.25, STILL, bad, far()),
                0.0,
                "{bad}"
            );
        }
        // A huge finite turn with the turn taken at once: the heading overflows, and the
        // stop is not taken to fit.
        let at_once = GuardConfig {
            accel_omega: 0.0,
            ..cfg
        };
        let close = [(Vec2::new(0.9, 0.5), Vec2::zeros())];
        assert!(!stop_fits(
            &at_once,
            &pose(),
            0.25,
            STILL,
            0.0,
            3e38,
            &close
        ));
        // An infinite turn acceleration (an unvalidated configuration) does not panic.
        let wild = GuardConfig {
            accel_omega: f32::INFINITY,
            ..cfg
        };
        let _ = limit_turn(
            &wild,
            &pose(),
            0.25,
            STILL,
            1.0,
            one((0.9, 0.5), (0.0, 0.0)),
        );
        assert_eq!(turn_rate(&wild, 0.3, 1.0, 0.0), 0.3);
        assert_eq!(turn_rate(&wild, 0.3, 1.0, 0.1), 1.0);
        // The bisection's midpoint does not overflow for the largest finite speed.
        let (v, _) = limit_velocity(
            &cfg,
            &pose(),
            0.25,
            STILL,
            f32::MAX,
            0.0,
            one((3.0, 0.0), (0.0, 0.0)),
        );
        assert!(v.is_finite(), "{v}");
    }

    #[test]
    fn the_turn_brakes_with_the_travel() {
        // After the reaction time the turn rate falls to zero at accel_omega (π rad/s²
        // from 1.5 rad/s: 0.48 s); with accel_omega 0 it stays the command.
        let cfg = bench_robot();
        let w_r = turn_rate(&cfg, 1.5, 1.5, 0.1);
        assert_eq!(braking_turn_rate(&cfg, 1.5, 1.5, w_r, 0.1, 0.05), 1.5);
        let mid = braking_turn_rate(&cfg, 1.5, 1.5, w_r, 0.1, 0.3);
        assert!(
            (mid - (1.5 - core::f32::consts::PI * 0.2)).abs() < 1e-5,
            "{mid}"
        );
        assert_eq!(braking_turn_rate(&cfg, 1.5, 1.5, w_r, 0.1, 1.0), 0.0);
        assert_eq!(braking_turn_rate(&cfg, -1.5, -1.5, -1.5, 0.1, 1.0), 0.0);
        let at_once = GuardConfig {
            accel_omega: 0.0,
            ..cfg
        };
        assert_eq!(braking_turn_rate(&at_once, 0.0, 1.5, 1.5, 0.1, 1.0), 1.5);
    }

    #[test]
    fn a_fast_base_is_carried_by_its_own_speed() {
        // Someone standing 1.5 m ahead; the planner asks 0.5 m/s. From standstill that stop
        // fits; a base already at 2 m/s, braking at 1 m/s², cannot stop before them
        // whatever is commanded: the guard asks for zero.
        let cfg = GuardConfig::default();
        let person = || one((1.5, 0.0), (0.0, 0.0));
        assert_eq!(
            limit_velocity(&cfg, &pose(), 0.0, STILL, 0.5, 0.0, person()).0,
            0.5
        );
        let fast = Command::new(2.0, 0.0);
        assert_eq!(
            limit_velocity(&cfg, &pose(), 0.0, fast, 0.5, 0.0, person()).0,
            0.0
        );
        // The speed ramp: up at `accel`, down at `decel`, the command at once without it.
        assert!((reaction_speed(&cfg, 0.2, 2.0, 0.1) - 0.3).abs() < 1e-6);
        assert!((reaction_speed(&cfg, 2.0, 0.5, 0.1) - 1.9).abs() < 1e-6);
        assert_eq!(reaction_speed(&cfg, 2.0, 0.5, 10.0), 0.5);
        assert_eq!(reaction_speed(&instant(), 2.0, 0.5, 0.0), 0.5);
        assert!((turn_rate(&cfg, 0.0, -1.5, 0.1) + 0.2).abs() < 1e-6);
        assert_eq!(turn_rate(&cfg, 0.0, -1.5, 10.0), -1.5);
        assert_eq!(turn_rate(&instant(), 0.0, -1.5, 0.0), -1.5);
    }

    #[test]
    fn without_base_limits_the_present_velocity_is_ignored() {
        // accel = accel_omega = 0: the stop is the command's, whatever the base does now
        // (the model before the base's limits were added).
        let cfg = instant();
        for (p, vel, v, w) in [
            ((3.0, 0.0), (-1.2, 0.0), 2.0, 0.0),
            ((1.5, 0.9), (0.0, 0.0), 2.0, 1.0),
            ((-0.9, 0.2), (0.3, 0.0), -0.5, 0.2),
        ] {
            let a = limit_velocity(&cfg, &pose(), 0.25, STILL, v, w, one(p, vel));
            let b = limit_velocity(
                &cfg,
                &pose(),
                0.25,
                Command::new(1.7, -2.0),
                v,
                w,
                one(p, vel),
            );
            let c = limit_velocity(
                &cfg,
                &pose(),
                0.25,
                Command::new(f32::NAN, 0.0),
                v,
                w,
                one(p, vel),
            );
            assert_eq!(a, b);
            assert_eq!(a, c);
        }
    }

    #[test]
    fn people_walk_on_while_the_observation_ages() {
        // Someone 3 m ahead walking toward the robot at 1.5 m/s, seen 0.1 s ago: they are
        // 0.15 m nearer by the time the command acts, so the limit is lower; someone
        // standing is where they were seen.
        let fresh = instant();
        let aged = GuardConfig {
            sensing_ms: Millis::new(100),
            ..fresh
        };
        let walker = ((3.0, 0.0), (-1.5, 0.0));
        let a = at(&fresh, 0.0, STILL, (2.0, 0.0), walker.0, walker.1);
        let b = at(&aged, 0.0, STILL, (2.0, 0.0), walker.0, walker.1);
        assert!(b < a, "{b} < {a}");
        let standing = ((2.0, 0.0), (0.0, 0.0));
        assert_eq!(
            at(&fresh, 0.0, STILL, (2.0, 0.0), standing.0, standing.1),
            at(&aged, 0.0, STILL, (2.0, 0.0), standing.0, standing.1)
        );
    }

    #[test]
    fn bad_input_is_ignored_and_bad_config_named() {
        let cfg = instant();
        assert_eq!(lim(1.0, (f32::NAN, 0.0), (0.0, 0.0)), 1.0);
        // A NaN velocity counts as standing: the same limit as for a standing person.
        assert_eq!(
            lim(1.0, (1.0, 0.0), (f32::NAN, 0.0)),
            lim(1.0, (1.0, 0.0), (0.0, 0.0))
        );
        assert!(lim(1.0, (1.0, 0.0), (0.0, 0.0)) < 1.0);
        let mut c = cfg;
        c.decel = 0.0;
        assert_eq!(c.validate().unwrap_err().field, "planner.guard.decel");
        c = cfg;
        c.accel = -1.0;
        assert_eq!(c.validate().unwrap_err().field, "planner.guard.accel");
        c = cfg;
        c.accel_omega = f32::NAN;
        assert_eq!(c.validate().unwrap_err().field, "planner.guard.accel_omega");
        c = cfg;
        c.margin = -1.0;
        assert_eq!(c.validate().unwrap_err().problem, Problem::Negative);
        c = cfg;
        c.noise_sigmas = 11.0;
        let e = c.validate().unwrap_err();
        assert_eq!(
            (e.field, e.problem),
            ("planner.guard.noise_sigmas", Problem::TooLarge)
        );
        c.noise_sigmas = f32::NAN;
        assert_eq!(c.validate().unwrap_err().problem, Problem::NotFinite);
        cfg.validate().unwrap();
    }
}
