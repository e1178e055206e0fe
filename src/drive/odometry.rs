//! Wheel odometry (0x311) and dead-reckoning of the robot pose between track frames.
//!
//! The [`Odometer`] integrates the cumulative wheel travel into a pose in its own odometry
//! frame and keeps a short history. [`DeadReckoning`] anchors the tracking-frame pose of
//! each track message to the odometry pose at the message's time, and between messages
//! estimates `anchor ⊕ (odom(t_anchor)⁻¹ ⊕ odom(now))`.

use crate::math::wrap_angle;
use crate::types::{Instant, Pose2};

/// Odometry poses kept (50 Hz: 640 ms).
pub const ODOM_HISTORY: usize = 32;
/// A wheel step larger than this between two frames is a counter reset, not motion, m.
pub const MAX_STEP_M: f32 = 0.5;

/// Integrates 0x311 frames.
#[derive(Debug, Clone)]
pub struct Odometer {
    track: f32,
    last: Option<(i32, i32)>,
    pose: Pose2,
    /// The poses of the last frames with their times.
    history: heapless::HistoryBuf<(Instant, Pose2), ODOM_HISTORY>,
    resets: u32,
}

impl Odometer {
    /// An odometer for wheels `track` metres apart.
    pub fn new(track: f32) -> Self {
        Self {
            track,
            last: None,
            pose: Pose2::default(),
            history: heapless::HistoryBuf::new(),
            resets: 0,
        }
    }

    /// Feeds cumulative wheel travel (mm) measured at `now`.
    pub fn update(&mut self, now: Instant, left_mm: i32, right_mm: i32) {
        if let Some((l0, r0)) = self.last {
            let dl = left_mm.wrapping_sub(l0) as f32 * 1e-3;
            let dr = right_mm.wrapping_sub(r0) as f32 * 1e-3;
            if dl.abs() > MAX_STEP_M || dr.abs() > MAX_STEP_M {
                self.resets += 1;
                log::warn!("odometry: wheel counters jumped ({dl:.3} m, {dr:.3} m): re-based");
            } else {
                let ds = 0.5 * (dl + dr);
                let dth = (dr - dl) / self.track;
                let mid = self.pose.theta + 0.5 * dth;
                self.pose.x += ds * libm::cosf(mid);
                self.pose.y += ds * libm::sinf(mid);
                self.pose.theta = wrap_angle(self.pose.theta + dth);
            }
        }
        self.last = Some((left_mm, right_mm));
        self.history.write((now, self.pose));
    }

    /// Steps dropped as counter resets (robot reboot).
    pub fn resets(&self) -> u32 {
        self.resets
    }

    /// The newest odometry pose.
    pub fn pose(&self) -> Option<Pose2> {
        (!self.history.is_empty()).then_some(self.pose)
    }

    /// The odometry pose at `t`: the newest sample not after `t` (the oldest kept if all
    /// are after `t`); None without samples.
    pub fn pose_at(&self, t: Instant) -> Option<Pose2> {
        let mut best = None;
        for &(ts, p) in self.history.oldest_ordered().rev() {
            best = Some(p);
            if ts <= t {
                break;
            }
        }
        best
    }
}

/// `a ⊕ b`: b expressed in a's frame, composed.
pub fn compose(a: Pose2, b: Pose2) -> Pose2 {
    let (s, c) = (libm::sinf(a.theta), libm::cosf(a.theta));
    Pose2::new(
        a.x + c * b.x - s * b.y,
        a.y + s * b.x + c * b.y,
        wrap_angle(a.theta + b.theta),
    )
}

/// `a⁻¹ ⊕ b`: b relative to a.
pub fn relative(a: Pose2, b: Pose2) -> Pose2 {
    let (s, c) = (libm::sinf(a.theta), libm::cosf(a.theta));
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    Pose2::new(
        c * dx + s * dy,
        -s * dx + c * dy,
        wrap_angle(b.theta - a.theta),
    )
}

/// The tracking-frame pose between track frames.
#[derive(Debug, Clone, Copy, Default)]
pub struct DeadReckoning {
    anchor: Option<(Pose2, Option<Pose2>)>,
}

impl DeadReckoning {
    /// No anchor yet.
    pub const fn new() -> Self {
        Self { anchor: None }
    }

    /// A track message said the robot was at `pose` at `t`.
    pub fn anchor(&mut self, pose: Pose2, t: Instant, odo: &Odometer) {
        self.anchor = Some((pose, odo.pose_at(t)));
    }

    /// The pose now: the anchor moved by the odometry since (the anchor itself without
    /// odometry; None before the first track message).
    pub fn estimate(&self, odo: &Odometer) -> Option<Pose2> {
        let (pose, at) = self.anchor?;
        match (at, odo.pose()) {
            (Some(a), Some(now)) => Some(compose(pose, relative(a, now))),
            _ => Some(pose),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ms: i64) -> Instant {
        Instant::from_millis(ms)
    }

    #[test]
    fn straight_and_turning() {
        let mut o = Odometer::new(0.5);
        o.update(t(0), 1000, 1000);
        for k in 1..=10 {
            o.update(t(20 * k), 1000 + 10 * k as i32, 1000 + 10 * k as i32);
        }
        let p = o.pose().unwrap();
        assert!((p.x - 0.1).abs() < 1e-5 && p.y.abs() < 1e-6 && p.theta.abs() < 1e-6);
        // Spin in place: right +, left −: CCW.
        let mut o = Odometer::new(0.5);
        o.update(t(0), 0, 0);
        o.update(t(20), -100, 100);
        let p = o.pose().unwrap();
        assert!((p.theta - 0.4).abs() < 1e-5 && p.x.abs() < 1e-6);
    }

    #[test]
    fn counter_jumps_are_rebased_not_integrated() {
        let mut o = Odometer::new(0.5);
        o.update(t(0), 0, 0);
        o.update(t(20), 900_000, 0);
        assert_eq!(o.resets, 1);
        assert_eq!(o.pose().unwrap(), Pose2::default());
        o.update(t(40), 900_010, 10);
        assert!((o.pose().unwrap().x - 0.01).abs() < 1e-6);
        // i32 wrap-around is a small step.
        let mut o = Odometer::new(0.5);
        o.update(t(0), i32::MAX, i32::MAX);
        o.update(t(20), i32::MIN, i32::MIN);
        assert!((o.pose().unwrap().x - 0.001).abs() < 1e-6);
    }

    #[test]
    fn dead_reckoning_between_track_frames() {
        let mut o = Odometer::new(0.5);
        let mut dr = DeadReckoning::new();
        assert!(dr.estimate(&o).is_none());
        dr.anchor(Pose2::new(5.0, 5.0, core::f32::consts::FRAC_PI_2), t(0), &o);
        assert_eq!(
            dr.estimate(&o),
            Some(Pose2::new(5.0, 5.0, core::f32::consts::FRAC_PI_2))
        );
        for k in 0..=10 {
            o.update(t(20 * k), 20 * k as i32, 20 * k as i32);
        }
        // Anchor at t = 100 ms (odometry x = 0.1 then), robot facing +y in the track frame.
        dr.anchor(
            Pose2::new(5.0, 5.0, core::f32::consts::FRAC_PI_2),
            t(100),
            &o,
        );
        let p = dr.estimate(&o).unwrap();
        // Since then the robot drove 0.1 m forward: +y in the tracking frame.
        assert!(
            (p.x - 5.0).abs() < 1e-4 && (p.y - 5.1).abs() < 1e-4,
            "{p:?}"
        );
        // Old anchor times fall back to the oldest sample kept.
        assert!(o.pose_at(t(-1000)).is_some());
    }

    #[test]
    fn compose_relative_inverse() {
        let a = Pose2::new(1.0, 2.0, 0.7);
        let b = Pose2::new(-3.0, 0.5, -2.0);
        let r = compose(a, relative(a, b));
        assert!((r.x - b.x).abs() < 1e-5 && (r.y - b.y).abs() < 1e-5);
        assert!((r.theta - b.theta).abs() < 1e-5);
    }
}
