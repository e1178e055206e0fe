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
//! change between cycles, the estimate used is a running mean of the cycles'
//! ([`NoiseEstimate`]).
//!
//! Limits: with fewer than [`MIN_TRACKS`] long tracks there is no estimate (a robot
//! following one person alone cannot tell, and keeps whatever it last estimated); noise
//! that a tracker upstream has already smoothed (errors correlated from one detection to
//! the next) is estimated low; positions are `f32`, so far from the frame's origin their
//! rounding counts as noise (exact straight walks 100 km out read 0.002 m): report people
//! in a local frame. One cycle's value is capped at [`MAX_CYCLE_NOISE`], so that a
//! localisation jump that moves every track at once raises the estimate only boundedly.
//!
//! Allocation-free: at most [`crate::capacity::MAX_PEOPLE`] values on the stack, sorted in
//! place. Non-finite positions or times make a track not count.

use super::{ConstantVelocity, Track, TrackTable};
use crate::capacity::MAX_PEOPLE;
use crate::types::{Instant, Vec2};

/// Fewest observations a track's window must hold to count (the line then has at least
/// four degrees of freedom left for the noise).
pub const MIN_SAMPLES: usize = 6;

/// Fewest counting tracks for a pooled estimate: with fewer the noise is unknown.
pub const MIN_TRACKS: usize = 3;

/// Largest value one cycle contributes, m: three times a poor people tracker's noise
/// (0.05–0.15 m); more is not noise but a jump of every track at once (localisation).
pub const MAX_CYCLE_NOISE: f32 = 0.3;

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

/// The median of χ²_k / k, k = 2(n − 2) the residual's degrees of freedom with `n`
/// observations (Wilson–Hilferty: (1 − 2/(9k))³; 0.945 for n = 8): a track's
/// [`residual_variance`] divided by it has the noise's variance as its median, so the
/// median over tracks is not biased low.
fn median_factor(n: usize) -> f32 {
    let k = 2.0 * (n as f32 - 2.0);
    let c = 1.0 - 2.0 / (9.0 * k);
    c * c * c
}

/// The detector's position noise per axis, m: the square root of the median of
/// [`residual_variance`] (each divided by its median factor) over every track of `table`
/// that counts, at most [`MAX_CYCLE_NOISE`]; `None` with fewer than [`MIN_TRACKS`] of
/// them.
pub fn pooled_noise(table: &TrackTable, window: usize) -> Option<f32> {
    pooled_root_median(table, MAX_CYCLE_NOISE, |track| {
        residual_variance(track, window).map(|r| r / median_factor(track.len().min(window)))
    })
}

/// The square root of the median over the tracks of `table` of the mean square `each`
/// gives (tracks it gives `None` or a non-finite value for do not count), at most `cap`;
/// `None` with fewer than [`MIN_TRACKS`] that count. At most [`MAX_PEOPLE`] tracks, on the
/// stack.
fn pooled_root_median(
    table: &TrackTable,
    cap: f32,
    each: impl Fn(&Track) -> Option<f32>,
) -> Option<f32> {
    let mut v = [0.0f32; MAX_PEOPLE];
    let mut n = 0;
    for track in table.tracks() {
        if n == v.len() {
            break;
        }
        if let Some(x) = each(track).filter(|x| x.is_finite()) {
            v[n] = x;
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
    Some(libm::sqrtf(median.max(0.0)).min(cap))
}

/// Time constant of the running estimate ([`NoiseEstimate`]), s: the sensor's noise does
/// not change from cycle to cycle, a crowd's turning people do, so a few cycles' spike of
/// the pooled estimate (many people turning at once) is averaged away.
pub const TIME_CONSTANT_S: f32 = 2.0;

/// The running estimate of the detector's noise: the cycles' [`pooled_noise`] values,
/// averaged with weight max(Δt / [`TIME_CONSTANT_S`], 1/count) on each new one, Δt the
/// time since the previous one (so a repeated cycle with an unchanged time adds nothing,
/// and the first values are a plain mean rather than the first taken whole). Kept through
/// cycles without a value: a crowd that leaves does not reset it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseEstimate {
    value: Option<f32>,
    at: Instant,
    count: u16,
}

impl NoiseEstimate {
    /// No estimate yet.
    pub const fn new() -> Self {
        Self {
            value: None,
            at: Instant::from_micros(0),
            count: 0,
        }
    }

    /// The estimate, m (None before the first value).
    pub fn get(&self) -> Option<f32> {
        self.value
    }

    /// Takes this cycle's pooled value `now` (None: nothing to learn) at `time`; returns
    /// the estimate. A non-finite value, or a time not after the previous value's (a
    /// repeated cycle), changes nothing.
    pub fn update(&mut self, now: Option<f32>, time: Instant) -> Option<f32> {
        let Some(n) = now.filter(|n| n.is_finite()) else {
            return self.value;
        };
        match self.value {
            None => {
                self.value = Some(n);
                self.count = 1;
            }
            Some(e) => {
                if time <= self.at {
                    return self.value;
                }
                self.count = self.count.saturating_add(1);
                let w = (time.secs_since(self.at) / TIME_CONSTANT_S)
                    .max(1.0 / f32::from(self.count))
                    .min(1.0);
                self.value = Some(e + w * (n - e));
            }
        }
        self.at = time;
        self.value
    }
}

impl NoiseEstimate {
    /// This cycle's [`pooled_noise`] of `table` over `window` observations, taken at `time`
    /// ([`NoiseEstimate::update`]); returns the estimate.
    pub fn observe(&mut self, table: &TrackTable, window: usize, time: Instant) -> Option<f32> {
        self.update(pooled_noise(table, window), time)
    }
}

/// Largest value one cycle gives [`pooled_velocity_disagreement`], m/s (so that one cycle
/// of glitches moves the running mean by a bounded amount).
pub const MAX_CYCLE_DISAGREEMENT: f32 = 2.0;

/// How far the velocities the perception stack reports are from the tracks' own estimates
/// (not in the paper): for each track with a reported velocity and at least
/// [`MIN_SAMPLES`] observations in `window`, the per-axis mean square of the reported
/// velocity minus `estimate(track)` (the velocity the track's history gives); the median
/// over those tracks (at least [`MIN_TRACKS`], else `None`), square-rooted and capped at
/// [`MAX_CYCLE_DISAGREEMENT`], m/s. Exact reports differ from a good estimate by its lag
/// only; a tracker's noisy ones by their noise too.
pub fn pooled_velocity_disagreement(
    table: &TrackTable,
    window: usize,
    estimate: impl Fn(&Track) -> Vec2,
) -> Option<f32> {
    pooled_root_median(table, MAX_CYCLE_DISAGREEMENT, |track| {
        let r = track.reported_velocity()?;
        (track.len().min(window) >= MIN_SAMPLES).then(|| (r - estimate(track)).norm_squared() * 0.5)
    })
}

/// `cvm` for this cycle with its reported velocities checked
/// (`PredictConfig::reported_velocity_check`): `check` (the running mean of
/// [`pooled_velocity_disagreement`] against the least-squares velocity over the window, as
/// [`NoiseEstimate`] averages) is updated with this cycle's tracks, and when it is at least
/// `limit` (> 0) the model ignores reported velocities and estimates every one from the
/// history with its own estimator. Returns the
/// model and the running disagreement. With `cvm` not using reported velocities, or `limit`
/// 0, `cvm` unchanged and `None`.
pub fn check_reported(
    cvm: ConstantVelocity,
    check: &mut NoiseEstimate,
    limit: f32,
    table: &TrackTable,
    window: usize,
    time: Instant,
) -> (ConstantVelocity, Option<f32>) {
    if !cvm.reported_velocity || !(limit > 0.0) {
        return (cvm, None);
    }
    // The yardstick is the least-squares slope over the window, whatever the model's own
    // estimator (a slow Kalman filter's lag would read as disagreement).
    let reference = ConstantVelocity::new(crate::config::VelocityEstimator::LeastSquares, window);
    let d = check.update(
        pooled_velocity_disagreement(table, window, |t| reference.velocity(t)),
        time,
    );
    let own = cvm.with_reported_velocity(false);
    match d {
        Some(d) if d >= limit => (own, Some(d)),
        _ => (cvm, d),
    }
}

/// A cycle's prediction model, as [`ModelSelector::select`] chose it, and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleModel {
    /// The model to predict with.
    pub cvm: ConstantVelocity,
    /// The running detector-noise estimate, m (None when neither `predict.auto_smooth`
    /// nor `guard.noise_sigmas` asks for it, or before the first estimate).
    pub noise: Option<f32>,
    /// The noise switched the model to the smoothing Kalman filter (`predict.auto_smooth`).
    pub smoothed: bool,
    /// The reported velocities' running disagreement, m/s ([`check_reported`]).
    pub velocity_disagreement: Option<f32>,
    /// The reported velocities are ignored this cycle.
    pub reported_ignored: bool,
}

/// The running estimates the planner chooses each cycle's model from: the detector's noise
/// (`predict.auto_smooth`, `guard.noise_sigmas`) and the reported velocities' disagreement
/// (`predict.reported_velocity_check`). The planner owns one; the benchmark's baselines
/// and prediction probe own one each, so that they predict exactly as the planner does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelSelector {
    noise: NoiseEstimate,
    velocity_check: NoiseEstimate,
}

impl ModelSelector {
    /// No estimates yet.
    pub const fn new() -> Self {
        Self {
            noise: NoiseEstimate::new(),
            velocity_check: NoiseEstimate::new(),
        }
    }

    /// The running detector-noise estimate, m (as of the last [`ModelSelector::select`]).
    pub fn noise(&self) -> Option<f32> {
        self.noise.get()
    }

    /// This cycle's model: `cfg`'s constant-velocity model ([`ConstantVelocity::from_config`]),
    /// adapted to the estimated noise ([`ConstantVelocity::adapted`]), its reported
    /// velocities checked ([`check_reported`]); both estimates take this cycle's `table` at
    /// `time`.
    pub fn select(
        &mut self,
        cfg: &crate::config::PlannerConfig,
        table: &TrackTable,
        time: Instant,
    ) -> CycleModel {
        let p = &cfg.predict;
        let noise = if p.auto_smooth > 0.0 || cfg.guard.noise_sigmas > 0.0 {
            self.noise.observe(table, p.history, time)
        } else {
            None
        };
        let base = ConstantVelocity::from_config(cfg);
        let adapted = base.adapted(noise, p.auto_smooth);
        let (cvm, velocity_disagreement) = check_reported(
            adapted,
            &mut self.velocity_check,
            p.reported_velocity_check,
            table,
            p.history,
            time,
        );
        CycleModel {
            cvm,
            noise,
            smoothed: adapted != base,
            velocity_disagreement,
            reported_ignored: cvm != adapted,
        }
    }
}

impl Default for ModelSelector {
    fn default() -> Self {
        Self::new()
    }
}

impl Default for NoiseEstimate {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mppi::noise::SplitMix64;
    use crate::types::{Instant, PersonObs, Vec2};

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
        let rng = core::cell::RefCell::new(SplitMix64::new(seed));
        table_with(people, steps, |i, k| {
            let (a, s) = (i as f32, 0.1 * k as f32);
            let mut r = rng.borrow_mut();
            (
                3.0 + a + libm::cosf(a) * s + sigma * r.next_normal(),
                -2.0 + libm::sinf(a) * s + sigma * r.next_normal(),
            )
        })
    }

    /// Walkers as [`table`] (exact positions) reporting their velocity plus per-axis noise
    /// `vsigma` with every observation (people from `reported` on).
    fn reporting(people: usize, reported: usize, vsigma: f32, seed: u64) -> TrackTable {
        let mut rng = SplitMix64::new(seed);
        let mut t = TrackTable::new();
        let mut obs = [PersonObs::new(0, 0.0, 0.0); 16];
        for k in 0..20i64 {
            for (i, o) in obs.iter_mut().enumerate().take(people) {
                let (a, s) = (i as f32, 0.1 * k as f32);
                let (vx, vy) = (libm::cosf(a), libm::sinf(a));
                *o = PersonObs::new(i as u32, 3.0 + a + vx * s, -2.0 + vy * s);
                if i >= reported {
                    let (nx, ny) = (rng.next_normal(), rng.next_normal());
                    *o = o.with_velocity(vx + vsigma * nx, vy + vsigma * ny);
                }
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

    #[test]
    fn reported_velocities_are_checked_against_the_tracks_own_estimates() {
        use crate::config::VelocityEstimator;
        let cvm =
            ConstantVelocity::new(VelocityEstimator::EndPoints, 8).with_reported_velocity(true);
        let own = |t: &Track| cvm.with_reported_velocity(false).velocity(t);
        // Exact reports agree with the exact positions' estimate.
        let d = pooled_velocity_disagreement(&reporting(8, 0, 0.0, 1), 8, own).unwrap();
        assert!(d < 1e-3, "{d}");
        // Noisy ones by about their noise (σ per axis), the median over the tracks.
        for sigma in [0.2f32, 0.5] {
            let d = pooled_velocity_disagreement(&reporting(16, 0, sigma, 2), 8, own).unwrap();
            assert!((0.5 * sigma..1.5 * sigma).contains(&d), "σ {sigma}: {d}");
        }
        // Fewer than three tracks reporting: no value; a glitch is capped.
        assert_eq!(
            pooled_velocity_disagreement(&reporting(8, 6, 0.5, 3), 8, own),
            None
        );
        let d = pooled_velocity_disagreement(&reporting(8, 0, 1e6, 4), 8, own).unwrap();
        assert_eq!(d, MAX_CYCLE_DISAGREEMENT);
        // check_reported: kept below the limit, switched off at or above it, untouched
        // when the model does not use reported velocities or the limit is 0.
        let at = Instant::from_millis(1900);
        let mut e = NoiseEstimate::new();
        let (m, d) = check_reported(cvm, &mut e, 0.4, &reporting(16, 0, 0.2, 5), 8, at);
        assert!(m.reported_velocity && d.unwrap() < 0.4, "{d:?}");
        let mut e = NoiseEstimate::new();
        let (m, d) = check_reported(cvm, &mut e, 0.4, &reporting(16, 0, 0.8, 6), 8, at);
        assert!(!m.reported_velocity && d.unwrap() >= 0.4, "{d:?}");
        assert_eq!(m, cvm.with_reported_velocity(false));
        let noisy = reporting(16, 0, 0.8, 7);
        let mut e = NoiseEstimate::new();
        assert_eq!(check_reported(cvm, &mut e, 0.0, &noisy, 8, at), (cvm, None));
        let off = cvm.with_reported_velocity(false);
        assert_eq!(check_reported(off, &mut e, 0.4, &noisy, 8, at), (off, None));
    }

    #[test]
    fn the_running_estimate_averages_spikes_and_keeps_through_gaps() {
        let ms = Instant::from_millis;
        let mut e = NoiseEstimate::new();
        assert_eq!(e.update(None, ms(0)), None);
        assert_eq!(e.update(Some(0.1), ms(100)), Some(0.1));
        assert_eq!(e.update(None, ms(200)), Some(0.1));
        // The second value weighs 1/2 (the mean so far), not 0.1 s / 2 s.
        let v = e.update(Some(0.2), ms(300)).unwrap();
        assert!((v - 0.15).abs() < 1e-6, "{v}");
        // A repeated cycle at the same time adds nothing; an earlier time neither.
        assert_eq!(e.update(Some(0.9), ms(300)), Some(v));
        assert_eq!(e.update(Some(0.9), ms(100)), Some(v));
        for bad in [f32::NAN, f32::INFINITY] {
            assert_eq!(e.update(Some(bad), ms(400)), Some(v));
        }
        // Once many values are in, a 0.1 s cycle weighs dt / τ = 0.05.
        let mut e = NoiseEstimate::new();
        for k in 0..40 {
            e.update(Some(0.0), ms(k * 100));
        }
        let v = e.update(Some(0.2), ms(4000)).unwrap();
        assert!((v - 0.01).abs() < 1e-6, "{v}");
        // Three cycles of a spike over exact detections stay far below 0.05 m; a long
        // cycle takes the new value whole.
        e.update(Some(0.2), ms(4100));
        let v = e.update(Some(0.2), ms(4200)).unwrap();
        assert!(v < 0.03, "{v}");
        assert_eq!(e.update(Some(0.2), ms(9000)), Some(0.2));
    }

    #[test]
    fn one_cycle_is_capped_so_a_jump_of_every_track_stays_bounded() {
        // Everyone jumps 100 m sideways for one frame mid-window.
        let t = table_with(7, 10, |i, k| {
            let jump = if k == 6 { 100.0 } else { 0.0 };
            (i as f32 + 0.1 * k as f32 + jump, 0.5 * i as f32)
        });
        assert_eq!(pooled_noise(&t, 8), Some(MAX_CYCLE_NOISE));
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
