//! The detector's position noise, estimated from the tracks themselves (not in the paper).
//!
//! A person walking at a constant velocity for the length of a track's window lies on a
//! straight line in (t, x) and (t, y); what the line leaves over is the detector's noise
//! (and any turn or change of speed within the window). With n observations and exact
//! positions on a line the residual is zero; with independent per-axis noise of standard
//! deviation σ the residual sum of squares of the least-squares line has expectation
//! (n − 2)·σ² per axis, so RSS / (2(n − 2)) estimates σ² from one track
//! ([`residual_variance`]). People who turn inflate their own estimate; the median over
//! every track long enough ([`pooled_noise`]) is robust to a few of them, and is shared:
//! the noise is the sensor's, not the person's; and since the sensor's noise does not
//! change between cycles, the estimate used is a running mean of the cycles' ([`running`]).
//!
//! Allocation-free: at most [`crate::capacity::MAX_PEOPLE`] values on the stack, sorted in
//! place. Non-finite positions or times make a track not count.

use super::{Track, TrackTable};
use crate::capacity::MAX_PEOPLE;

/// Fewest observations a track's window must hold to count (the line then has at least
/// four degrees of freedom left for the noise).
pub const MIN_SAMPLES: usize = 6;

/// Fewest counting tracks for a pooled estimate: with fewer the noise is unknown.
pub const MIN_TRACKS: usize = 3;

/// Per-axis residual variance of the least-squares line through the newest `window`
/// observations of `track` (both axes pooled), m²: RSS / (2(n − 2)). `None` with fewer
/// than [`MIN_SAMPLES`] observations in the window, times that do not spread, or a
/// non-finite result.
pub fn residual_variance(track: &Track, window: usize) -> Option<f32> {
    let n = track.len().min(window);
    if n < MIN_SAMPLES {
        return None;
    }
    let first = track.len() - n;
    let t0 = track.sample(first).time;
    let p0 = track.sample(first).pos;
    let nf = n as f32;
    let (mut st, mut sx, mut sy) = (0.0f32, 0.0f32, 0.0f32);
    for i in first..track.len() {
        let s = track.sample(i);
        st += s.time.secs_since(t0);
        sx += s.pos.x - p0.x;
        sy += s.pos.y - p0.y;
    }
    let (mt, mx, my) = (st / nf, sx / nf, sy / nf);
    let (mut stt, mut stx, mut sty) = (0.0f32, 0.0f32, 0.0f32);
    for i in first..track.len() {
        let s = track.sample(i);
        let t = s.time.secs_since(t0) - mt;
        stt += t * t;
        stx += t * (s.pos.x - p0.x - mx);
        sty += t * (s.pos.y - p0.y - my);
    }
    if !(stt > 1e-9) {
        return None;
    }
    let (bx, by) = (stx / stt, sty / stt);
    let mut rss = 0.0f32;
    for i in first..track.len() {
        let s = track.sample(i);
        let t = s.time.secs_since(t0) - mt;
        let ex = s.pos.x - p0.x - mx - bx * t;
        let ey = s.pos.y - p0.y - my - by * t;
        rss += ex * ex + ey * ey;
    }
    let var = rss / (2.0 * (nf - 2.0));
    var.is_finite().then_some(var)
}

/// The detector's position noise per axis, m: the square root of the median of
/// [`residual_variance`] over every track of `table` that counts; `None` with fewer than
/// [`MIN_TRACKS`] of them.
pub fn pooled_noise(table: &TrackTable, window: usize) -> Option<f32> {
    let mut v = [0.0f32; MAX_PEOPLE];
    let mut n = 0;
    for track in table.tracks() {
        if n == v.len() {
            break;
        }
        if let Some(r) = residual_variance(track, window) {
            v[n] = r;
            n += 1;
        }
    }
    if n < MIN_TRACKS {
        return None;
    }
    let v = &mut v[..n];
    // Finite by construction: a total order.
    v.sort_unstable_by(f32::total_cmp);
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    Some(libm::sqrtf(median.max(0.0)))
}

/// Time constant of the running estimate ([`running`]), s: the sensor's noise does not
/// change from cycle to cycle, a crowd's turning people do, so a few cycles' spike of the
/// pooled estimate (many people turning at once) is averaged away.
pub const TIME_CONSTANT_S: f32 = 2.0;

/// The running estimate of the detector's noise after a cycle `dt` s long whose pooled
/// estimate was `now` ([`pooled_noise`]): exponentially smoothed, weight
/// dt / [`TIME_CONSTANT_S`] (at most 1) on the new value; the first estimate as it is; kept
/// through cycles without one. A non-finite `dt` or value changes nothing.
pub fn running(previous: Option<f32>, now: Option<f32>, dt: f32) -> Option<f32> {
    let Some(n) = now.filter(|n| n.is_finite()) else {
        return previous;
    };
    match previous {
        None => Some(n),
        Some(e) => {
            let w = dt / TIME_CONSTANT_S;
            if w.is_finite() {
                Some(e + w.clamp(0.0, 1.0) * (n - e))
            } else {
                Some(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::{Instant, PersonObs, Vec2};

    /// Deterministic Gaussian numbers (xorshift + Box-Muller).
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 40) as f32 + 0.5) / (1u64 << 24) as f32
        }
        fn gauss(&mut self) -> f32 {
            let (u, v) = (self.uniform(), self.uniform());
            libm::sqrtf(-2.0 * libm::logf(u)) * libm::cosf(2.0 * core::f32::consts::PI * v)
        }
    }

    /// `people` people observed every 0.1 s for `steps` cycles, person `i` at step `k` at
    /// `at(i, k)`.
    fn table_with(people: usize, steps: i64, at: impl Fn(usize, i64) -> (f32, f32)) -> TrackTable {
        let mut t = TrackTable::new();
        let mut obs = [PersonObs::new(0, 0.0, 0.0); 16];
        for k in 0..steps {
            for (i, o) in obs.iter_mut().enumerate().take(people) {
                let (x, y) = at(i, k);
                *o = PersonObs::new(i as u32, x, y);
            }
            t.update(
                Instant::from_millis(k * 100),
                &obs[..people],
                Vec2::zeros(),
                None,
            );
        }
        t
    }

    /// Walkers at 1 m/s in different directions with per-axis noise `sigma`.
    fn table(people: usize, steps: i64, sigma: f32, seed: u64) -> TrackTable {
        let rng = core::cell::RefCell::new(Rng(seed));
        table_with(people, steps, |i, k| {
            let (a, s) = (i as f32, 0.1 * k as f32);
            let mut r = rng.borrow_mut();
            (
                3.0 + a + libm::cosf(a) * s + sigma * r.gauss(),
                -2.0 + libm::sinf(a) * s + sigma * r.gauss(),
            )
        })
    }

    #[test]
    fn the_running_estimate_averages_spikes_and_keeps_through_gaps() {
        assert_eq!(running(None, None, 0.1), None);
        assert_eq!(running(None, Some(0.1), 0.1), Some(0.1));
        assert_eq!(running(Some(0.1), None, 0.1), Some(0.1));
        // dt / τ = 0.05 of the way to the new value.
        let e = running(Some(0.0), Some(0.2), 0.1).unwrap();
        assert!((e - 0.01).abs() < 1e-6, "{e}");
        // A long cycle takes the new value.
        assert_eq!(running(Some(0.0), Some(0.2), 5.0), Some(0.2));
        for bad in [f32::NAN, f32::INFINITY] {
            assert_eq!(running(Some(0.1), Some(bad), 0.1), Some(0.1));
            assert_eq!(running(Some(0.1), Some(0.3), bad), Some(0.1));
        }
        // Three cycles of a 0.2 m spike over exact detections stay far below 0.05 m.
        let mut e = Some(0.0);
        for _ in 0..3 {
            e = running(e, Some(0.2), 0.1);
        }
        assert!(e.unwrap() < 0.03, "{e:?}");
    }

    #[test]
    fn exact_straight_walks_have_no_noise() {
        let t = table(5, 10, 0.0, 1);
        let s = pooled_noise(&t, 8).unwrap();
        assert!(s < 1e-3, "{s}");
    }

    #[test]
    fn the_estimate_finds_the_detector_noise() {
        for sigma in [0.05f32, 0.1, 0.2] {
            let t = table(12, 10, sigma, 7);
            let s = pooled_noise(&t, 8).unwrap();
            assert!((s - sigma).abs() < 0.3 * sigma, "σ {sigma}: estimated {s}");
        }
    }

    #[test]
    fn hand_computed_residual() {
        // x = 0, 0, 0, 0, 0, 0.6 at t = 0, 0.1, …, 0.5 s, y = 0. With t̄ = 0.25 and x̄ = 0.1:
        // Σ(x − x̄)² = 0.36 − 6·0.01 = 0.30, Σ(t − t̄)(x − x̄) = 0.25·0.6 = 0.15,
        // Σ(t − t̄)² = 0.175, so RSS = 0.30 − 0.15²/0.175 = 0.171429 and the per-axis
        // variance RSS / (2·(6 − 2)) = 0.0214286 m².
        let t = table_with(1, 6, |_, k| (if k == 5 { 0.6 } else { 0.0 }, 0.0));
        let v = residual_variance(t.get(0).unwrap(), 8).unwrap();
        assert!((v - 0.021_428_6).abs() < 1e-5, "{v}");
    }

    #[test]
    fn too_few_samples_or_tracks_give_none() {
        let t = table(5, MIN_SAMPLES as i64 - 1, 0.1, 3);
        assert_eq!(pooled_noise(&t, 8), None);
        let t = table(MIN_TRACKS - 1, 10, 0.1, 3);
        assert_eq!(pooled_noise(&t, 8), None);
        let t = table(MIN_TRACKS, 10, 0.1, 3);
        assert!(pooled_noise(&t, 8).is_some());
    }

    #[test]
    fn a_few_turning_people_do_not_move_the_median() {
        // Seven exact straight walkers and two who step 1 m sideways mid-window.
        let t = table_with(9, 10, |i, k| {
            let s = 0.1 * k as f32;
            let side = if k >= 5 { 1.0 } else { 0.0 };
            match i {
                7 => (s, side),
                8 => (side, s),
                _ => (i as f32 + s, 0.5 * s),
            }
        });
        assert!(residual_variance(t.get(7).unwrap(), 8).unwrap() > 0.01);
        assert!(pooled_noise(&t, 8).unwrap() < 1e-3);
    }
}
