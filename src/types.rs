//! Plain data types shared by the pipeline: time, poses, observations, commands.

use crate::capacity::{MAP_BYTES, MAP_SIDE, MAX_PEOPLE};
use serde::{Deserialize, Serialize};

/// A 2-D vector in the world (tracking) frame, metres.
pub type Vec2 = nalgebra::Vector2<f32>;

/// A point in time, microseconds on some monotonic clock chosen by the caller.
///
/// The planner never reads a clock: every call receives the time (as smoltcp's `poll`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Instant {
    /// Microseconds since an arbitrary epoch.
    pub micros: i64,
}

impl Instant {
    /// The instant `micros` microseconds after the epoch.
    pub const fn from_micros(micros: i64) -> Self {
        Self { micros }
    }

    /// The instant `millis` milliseconds after the epoch.
    pub const fn from_millis(millis: i64) -> Self {
        Self {
            micros: millis.saturating_mul(1000),
        }
    }

    /// Seconds from `earlier` to `self` (negative when `earlier` is later).
    pub fn secs_since(self, earlier: Instant) -> f32 {
        (self.micros.saturating_sub(earlier.micros)) as f32 * 1e-6
    }

    /// This instant `d` later (saturating).
    pub const fn after(self, d: Millis) -> Self {
        self.add_micros(d.as_micros())
    }

    /// This instant shifted by `micros` microseconds (saturating).
    pub const fn add_micros(self, micros: i64) -> Self {
        Self {
            micros: self.micros.saturating_add(micros),
        }
    }
}

/// A duration in whole milliseconds: the one type of every duration in the configuration
/// (in a file, an integer under a key ending in `_ms`; at most `u32::MAX` ms, 49 days).
/// Points in time are [`Instant`]s, in µs; [`Instant::after`] and [`Millis::as_secs_f32`]
/// bridge the two.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct Millis(u32);

impl Millis {
    /// No time.
    pub const ZERO: Millis = Millis(0);

    /// `ms` milliseconds.
    pub const fn new(ms: u32) -> Self {
        Self(ms)
    }

    /// `s` whole seconds (saturating at `u32::MAX` ms).
    pub const fn from_secs(s: u32) -> Self {
        Self(s.saturating_mul(1000))
    }

    /// The number of milliseconds.
    pub const fn get(self) -> u32 {
        self.0
    }

    /// The number of microseconds (exact).
    pub const fn as_micros(self) -> i64 {
        self.0 as i64 * 1000
    }

    /// Seconds, for the planner's maths: `ms / 1000` rounded once, so that e.g. 800 ms is
    /// exactly the `f32` nearest 0.8.
    pub fn as_secs_f32(self) -> f32 {
        self.0 as f32 / 1000.0
    }

    /// True for zero.
    pub const fn is_zero(self) -> bool {
        self.0 == 0
    }
}

impl core::fmt::Display for Millis {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} ms", self.0)
    }
}

impl From<Millis> for core::time::Duration {
    fn from(m: Millis) -> Self {
        core::time::Duration::from_millis(m.0 as u64)
    }
}

/// A planar pose: position in metres, heading in radians (CCW from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, metres.
    pub x: f32,
    /// y, metres.
    pub y: f32,
    /// Heading, radians.
    pub theta: f32,
}

impl Pose2 {
    /// A pose from its three components.
    pub const fn new(x: f32, y: f32, theta: f32) -> Self {
        Self { x, y, theta }
    }

    /// The position part.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// True when all three components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// The people of one observation, at most [`MAX_PEOPLE`] (the capacity is the type's).
pub type People = heapless::Vec<PersonObs, MAX_PEOPLE>;

/// One tracked person in one observation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersonObs {
    /// Track id from the perception stack (stable while the person is tracked).
    pub id: u32,
    /// Position in the world frame, metres.
    pub x: f32,
    /// Position in the world frame, metres.
    pub y: f32,
    /// Velocity in the world frame, m/s, when the perception stack reports one (its
    /// tracker's estimate, or the simulator's exact value); `None`: the planner estimates
    /// it from the track's history. Used when `predict.reported_velocity` is on; a
    /// non-finite value is ignored and counted (`UpdateReport::velocity_ignored`).
    pub velocity: Option<[f32; 2]>,
}

impl PersonObs {
    /// A person observation, position only.
    pub const fn new(id: u32, x: f32, y: f32) -> Self {
        Self {
            id,
            x,
            y,
            velocity: None,
        }
    }

    /// The same observation with a reported velocity (vx, vy), m/s.
    pub const fn with_velocity(mut self, vx: f32, vy: f32) -> Self {
        self.velocity = Some([vx, vy]);
        self
    }

    /// The position.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// The reported velocity when there is one and both components are finite.
    pub fn reported_velocity(&self) -> Option<Vec2> {
        self.velocity
            .filter(|v| v[0].is_finite() && v[1].is_finite())
            .map(|v| Vec2::new(v[0], v[1]))
    }
}

/// Everything the planner sees in one cycle. Borrowed: the caller owns the storage.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// When the observation was made.
    pub time: Instant,
    /// Robot pose in the world frame.
    pub robot: Pose2,
    /// Id of the person to follow, if the perception stack knows one.
    pub target_id: Option<u32>,
    /// Every tracked person seen now, the target included. More than
    /// [`crate::capacity::MAX_PEOPLE`] is allowed: the nearest are kept, the rest counted.
    pub people: &'a [PersonObs],
    /// Optional local occupancy grid of static obstacles.
    pub map: Option<&'a LocalMap>,
}

/// A velocity command for a differential-drive base.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Command {
    /// Linear velocity, m/s (forward positive).
    pub v: f32,
    /// Angular velocity, rad/s (CCW positive).
    pub omega: f32,
}

impl Command {
    /// The standstill command: v = 0, ω = 0.
    pub const ZERO: Command = Command { v: 0.0, omega: 0.0 };

    /// A command from its two components.
    pub const fn new(v: f32, omega: f32) -> Self {
        Self { v, omega }
    }
}

/// A fixed-size occupancy grid of static obstacles, [`MAP_SIDE`]² cells, one bit a cell.
///
/// Cell `(col, row)` covers `[origin_x + col·res, origin_x + (col+1)·res) ×
/// [origin_y + row·res, ...)`; bit `row·MAP_SIDE + col` (LSB first in each byte) is 1 when
/// the cell is occupied. Points outside the grid count as free.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalMap {
    /// World x of the grid's lower-left corner, metres.
    pub origin_x: f32,
    /// World y of the grid's lower-left corner, metres.
    pub origin_y: f32,
    /// Cell side, metres (> 0).
    pub resolution: f32,
    /// Occupancy bits.
    pub bits: [u8; MAP_BYTES],
}

impl LocalMap {
    /// An empty map (every cell free).
    pub const fn empty(origin_x: f32, origin_y: f32, resolution: f32) -> Self {
        Self {
            origin_x,
            origin_y,
            resolution,
            bits: [0; MAP_BYTES],
        }
    }

    /// Marks cell `(col, row)` occupied or free; out-of-range cells are ignored.
    pub fn set(&mut self, col: usize, row: usize, occupied: bool) {
        if col < MAP_SIDE && row < MAP_SIDE {
            let i = row * MAP_SIDE + col;
            if occupied {
                self.bits[i / 8] |= 1 << (i % 8);
            } else {
                self.bits[i / 8] &= !(1 << (i % 8));
            }
        }
    }

    /// True when the world point `p` falls in an occupied cell.
    pub fn is_occupied(&self, p: Vec2) -> bool {
        if !(self.resolution > 0.0) || !self.resolution.is_finite() {
            return false;
        }
        let cx = (p.x - self.origin_x) / self.resolution;
        let cy = (p.y - self.origin_y) / self.resolution;
        if !(cx >= 0.0 && cy >= 0.0 && cx < MAP_SIDE as f32 && cy < MAP_SIDE as f32) {
            return false;
        }
        let i = (cy as usize) * MAP_SIDE + cx as usize;
        self.bits[i / 8] & (1 << (i % 8)) != 0
    }
}
