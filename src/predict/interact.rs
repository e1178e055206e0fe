//! An optional interaction-aware correction of the constant-velocity predictions: people
//! keep their predicted (preferred) velocity but are pushed apart from each other and from
//! the robot, step by step, social-force style. Fixed capacity, no heap: O(people² × steps).

use super::Predictions;
use crate::capacity::MAX_PEOPLE;
use crate::types::Vec2;

/// Social-force parameters; `strength` 0 disables the correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interaction {
    /// Push between two people at contact, m/s².
    pub strength: f32,
    /// Centre distance within which people push each other, m (linear fall-off to 0).
    pub range: f32,
    /// Time constant of the return to the predicted velocity, s.
    pub relax_s: f32,
    /// Speed bound of the corrected paths, m/s.
    pub max_speed: f32,
}

/// The push on a person at `p` from someone at `q`: along `p − q`, `strength` at zero
/// distance falling linearly to 0 at `range`; zero when they coincide or are out of range.
fn push(p: Vec2, q: Vec2, strength: f32, range: f32) -> Vec2 {
    let d = p - q;
    let n = d.norm();
    if !(n > 1e-4 && n < range && n.is_finite()) {
        return Vec2::zeros();
    }
    d * (strength * (1.0 - n / range) / n)
}

/// Re-integrates every predicted path of `preds` with the pushes of the others' corrected
/// positions at the same step and of the robot (held at `robot`). Paths start where they
/// started (each `path[0]` is kept); each [`Prediction::velocity`](super::Prediction::velocity)
/// keeps the CVM velocity.
pub fn apply(preds: &mut Predictions, robot: Vec2, dt: f32, it: &Interaction) {
    if !(it.strength > 0.0 && it.range > 0.0 && dt > 0.0 && it.strength.is_finite()) {
        return;
    }
    let steps = preds.steps;
    let people = &mut preds.people;
    let n = people.len();
    let relax = it.relax_s.max(dt);
    let mut vel = [Vec2::zeros(); MAX_PEOPLE];
    for (v, p) in vel.iter_mut().zip(people.iter()) {
        *v = p.velocity;
    }
    for k in 1..=steps {
        for i in 0..n {
            let p = people[i].path[k - 1];
            let mut f =
                (people[i].velocity - vel[i]) / relax + push(p, robot, it.strength, it.range);
            for j in 0..n {
                if j != i {
                    f += push(p, people[j].path[k - 1], it.strength, it.range);
                }
            }
            let mut v = vel[i] + f * dt;
            let s = v.norm();
            if !s.is_finite() {
                v = people[i].velocity;
            } else if s > it.max_speed {
                v *= it.max_speed / s;
            }
            vel[i] = v;
        }
        for (p, v) in people.iter_mut().zip(vel.iter()) {
            p.path[k] = p.path[k - 1] + *v * dt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_walking_at_each_other() -> Predictions {
        let mut p = Predictions::new();
        p.steps = 20;
        for (sign, y) in [(-1.0, 0.05), (1.0, -0.05)] {
            let mut q = super::super::Prediction::EMPTY;
            q.velocity = Vec2::new(-sign, 0.0);
            for k in 0..=20 {
                let t = k as f32 * 0.1;
                q.path[k] = Vec2::new(sign * (2.0 - t), y);
            }
            assert!(p.people.push(q).is_ok());
        }
        p
    }

    #[test]
    fn people_walking_at_each_other_are_predicted_to_pass_apart() {
        let mut p = two_walking_at_each_other();
        let it = Interaction {
            strength: 3.0,
            range: 1.2,
            relax_s: 0.5,
            max_speed: 2.0,
        };
        let cvm_min = (0..=20)
            .map(|k| (p[0].path[k] - p[1].path[k]).norm())
            .fold(f32::MAX, f32::min);
        apply(&mut p, Vec2::new(0.0, 50.0), 0.1, &it);
        let min = (0..=20)
            .map(|k| (p[0].path[k] - p[1].path[k]).norm())
            .fold(f32::MAX, f32::min);
        assert!(
            cvm_min < 0.15 && min > 0.25,
            "cvm {cvm_min}, interacting {min}"
        );
        assert_eq!(p[0].path[0], Vec2::new(-2.0, 0.05), "the start is kept");
        // Off: nothing changes.
        let mut q = two_walking_at_each_other();
        apply(
            &mut q,
            Vec2::zeros(),
            0.1,
            &Interaction {
                strength: 0.0,
                ..it
            },
        );
        assert_eq!(q.as_slice(), two_walking_at_each_other().as_slice());
    }

    #[test]
    fn push_is_zero_out_of_range_and_at_coincidence() {
        assert_eq!(push(Vec2::zeros(), Vec2::zeros(), 1.0, 1.0), Vec2::zeros());
        assert_eq!(
            push(Vec2::new(2.0, 0.0), Vec2::zeros(), 1.0, 1.0),
            Vec2::zeros()
        );
        let f = push(Vec2::new(0.5, 0.0), Vec2::zeros(), 2.0, 1.0);
        assert!((f - Vec2::new(1.0, 0.0)).norm() < 1e-6);
        assert_eq!(
            push(Vec2::new(f32::NAN, 0.0), Vec2::zeros(), 1.0, 1.0),
            Vec2::zeros()
        );
    }
}
