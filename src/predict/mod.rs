//! Prediction (paper Sec. III-A), once per cycle:
//!
//! 1. [`TrackTable::update`] appends the observation to each person's fixed-capacity
//!    history (a `heapless::HistoryBuf`, oldest first), admitting the nearest when full;
//! 2. [`Predictions::compute`] runs a [`Predictor`] over every track, one [`Prediction`] per
//!    person: the constant-velocity model [`ConstantVelocity`] (another model can replace
//!    it behind the small trait);
//! 3. optionally [`interact::apply`] corrects the paths for interactions between people,
//!    which needs every track at once and so runs on the whole [`Predictions`].

mod cvm;
pub mod interact;
pub mod kalman;
pub mod noise;
mod tracks;

pub use cvm::ConstantVelocity;
pub use tracks::{Track, TrackSample, TrackStats, TrackTable, UpdateReport};

use crate::capacity::{MAX_HORIZON, MAX_PEOPLE};
use crate::types::{Instant, Vec2};

/// Predicts a track's future positions.
///
/// `out[0]` is the position at `now`, `out[k]` the position at `now + k·dt`; the predictor
/// fills `out[..=steps]` and returns the velocity it used (m/s).
pub trait Predictor {
    /// Fills the predicted positions of `track`.
    fn predict(&self, track: &Track, now: Instant, dt: f32, steps: usize, out: &mut [Vec2])
        -> Vec2;

    /// Whether the velocity [`Predictor::predict`] uses for `track` is measured rather than
    /// zero for want of data (default: the track has the two observations a velocity
    /// needs).
    fn velocity_known(&self, track: &Track) -> bool {
        track.len() >= 2
    }
}

/// One tracked person's predicted future, as [`Predictions::compute`] made it.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// The track id.
    pub id: u32,
    /// Velocity the predictor used, m/s.
    pub velocity: Vec2,
    /// Seen in the current observation (false: extrapolated).
    pub seen: bool,
    /// Seconds since last seen (0 when seen now).
    pub unseen_s: f32,
    /// The velocity is measured: the track has the two observations a velocity needs, or
    /// (with `predict.reported_velocity`) a reported one (false: seen once, now or before,
    /// without a velocity; its `velocity` is zero for want of data, not measured).
    pub velocity_known: bool,
    /// Predicted positions: `path[k]` at `now + k·dt` (`k = 0` is now), valid for
    /// `k ≤` [`Predictions::steps`].
    pub path: [Vec2; MAX_HORIZON + 1],
}

impl Prediction {
    const EMPTY: Prediction = Prediction {
        id: 0,
        velocity: Vec2::new(0.0, 0.0),
        seen: false,
        unseen_s: 0.0,
        velocity_known: false,
        path: [Vec2::new(0.0, 0.0); MAX_HORIZON + 1],
    };

    /// Holds the person still at `path[0]` over `steps` steps.
    fn freeze(&mut self, steps: usize) {
        let p0 = self.path[0];
        self.path[1..=steps].fill(p0);
    }
}

/// The predicted futures of every tracked person for one cycle, at most [`MAX_PEOPLE`], in
/// the track table's order; index `i` is the person in slot `i` (`preds[i]`).
///
/// Only [`Predictions::compute`] fills it, so the slots, the target's slot and the horizon
/// always agree.
#[derive(Debug, Clone)]
pub struct Predictions {
    people: heapless::Vec<Prediction, MAX_PEOPLE>,
    target: Option<usize>,
    steps: usize,
}

impl Predictions {
    /// No predictions.
    pub const fn new() -> Self {
        Self {
            people: heapless::Vec::new(),
            target: None,
            steps: 0,
        }
    }

    /// Predicts every track of `table` with `predictor`; `target_id` marks the target.
    pub fn compute<P: Predictor>(
        &mut self,
        table: &TrackTable,
        predictor: &P,
        now: Instant,
        dt: f32,
        steps: usize,
        target_id: Option<u32>,
    ) {
        let steps = steps.min(MAX_HORIZON);
        self.people.clear();
        self.target = None;
        self.steps = steps;
        for track in table.tracks() {
            if self.people.push(Prediction::EMPTY).is_err() {
                break;
            }
            let i = self.people.len() - 1;
            let p = &mut self.people[i];
            p.id = track.id();
            p.seen = track.last_seen() == now;
            p.unseen_s = now.secs_since(track.last_seen()).max(0.0);
            p.velocity_known = predictor.velocity_known(track);
            p.velocity = predictor.predict(track, now, dt, steps, &mut p.path);
            if Some(track.id()) == target_id {
                self.target = Some(i);
            }
        }
    }

    /// Adds one prediction as it is (unit tests of the guard); false when full.
    #[cfg(test)]
    pub(crate) fn push_for_test(&mut self, p: Prediction) -> bool {
        self.people.push(p).is_ok()
    }

    /// Removes every prediction (unit tests of the guard).
    #[cfg(test)]
    pub(crate) fn clear_for_test(&mut self) {
        self.people.clear();
        self.target = None;
    }

    /// People predicted (target included).
    #[inline]
    pub fn len(&self) -> usize {
        self.people.len()
    }

    /// True when nobody is predicted.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.people.is_empty()
    }

    /// Every prediction, slot order.
    #[inline]
    pub fn as_slice(&self) -> &[Prediction] {
        &self.people
    }

    /// Every prediction, slot order.
    #[inline]
    pub fn iter(&self) -> core::slice::Iter<'_, Prediction> {
        self.people.iter()
    }

    /// The prediction in slot `i`, if there is one.
    #[inline]
    pub fn get(&self, i: usize) -> Option<&Prediction> {
        self.people.get(i)
    }

    /// Slot of the target, if it is tracked.
    #[inline]
    pub fn target(&self) -> Option<usize> {
        self.target
    }

    /// Steps predicted (the horizon N, at most [`MAX_HORIZON`]).
    #[inline]
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The same predictions with everyone held still at `path[0]` (the ablation "no
    /// prediction").
    pub(crate) fn freeze(&mut self) {
        let steps = self.steps;
        for p in self.people.iter_mut() {
            p.freeze(steps);
        }
    }

    /// Holds person `i` still at `path[0]` with zero velocity (a target being searched
    /// for); out-of-range slots are ignored.
    pub(crate) fn hold(&mut self, i: usize) {
        let steps = self.steps;
        if let Some(p) = self.people.get_mut(i) {
            p.freeze(steps);
            p.velocity = Vec2::zeros();
        }
    }

    /// Slots of everyone but the target.
    pub fn pedestrians(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.people.len()).filter(move |&i| Some(i) != self.target)
    }
}

impl core::ops::Index<usize> for Predictions {
    type Output = Prediction;

    /// The prediction in slot `i`; panics when `i >= len()`.
    #[inline]
    fn index(&self, i: usize) -> &Prediction {
        &self.people[i]
    }
}

impl<'a> IntoIterator for &'a Predictions {
    type Item = &'a Prediction;
    type IntoIter = core::slice::Iter<'a, Prediction>;

    fn into_iter(self) -> Self::IntoIter {
        self.people.iter()
    }
}

impl Default for Predictions {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::VelocityEstimator;
    use crate::types::PersonObs;

    #[test]
    fn a_first_seen_person_with_a_reported_velocity_has_a_known_one() {
        let mut table = TrackTable::new();
        let now = Instant::from_millis(0);
        let seen = [
            PersonObs::new(1, 2.0, 0.0).with_velocity(-1.0, 0.5),
            PersonObs::new(2, 3.0, 1.0),
        ];
        table.update(now, &seen, Vec2::zeros(), Some(1));
        let mut preds = Predictions::new();
        let cvm = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        for (on, known) in [(true, [true, false]), (false, [false, false])] {
            preds.compute(
                &table,
                &cvm.with_reported_velocity(on),
                now,
                0.1,
                5,
                Some(1),
            );
            let first = preds.iter().find(|p| p.id == 1).unwrap();
            let other = preds.iter().find(|p| p.id == 2).unwrap();
            assert_eq!(
                [first.velocity_known, other.velocity_known],
                known,
                "on: {on}"
            );
            let v = if on {
                Vec2::new(-1.0, 0.5)
            } else {
                Vec2::zeros()
            };
            assert_eq!(first.velocity, v);
            assert!((first.path[5] - (Vec2::new(2.0, 0.0) + v * 0.5)).norm() < 1e-5);
        }
    }
}
