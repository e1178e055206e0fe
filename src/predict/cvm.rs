//! The constant-velocity model (CVM).

use super::{kalman, Predictor, Track};
use crate::config::{KalmanNoise, VelocityEstimator};
use crate::types::{Instant, Vec2};

/// Constant-velocity prediction: p(t + k·dt) = p(t) + k·dt·v (paper Sec. III-A), with v
/// estimated from the track's timestamped history.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantVelocity {
    /// How v is estimated.
    pub estimator: VelocityEstimator,
    /// Observations of the history used (≥ 2).
    pub window: usize,
    /// Speeds above this are treated as a tracking glitch and clamped, m/s.
    pub max_speed: f32,
    /// An unseen track's position is extrapolated from its last observation for at most
    /// this long, s (its predicted path then starts there).
    pub max_extrapolation_s: f32,
    /// Start the prediction from the least-squares line through the window at the newest
    /// observation's time instead of the raw newest position (for noisy detections).
    pub smooth_position: bool,
    /// Standard deviation of a detected position, m: the end-point and least-squares
    /// estimates are shrunk toward standing still by [`shrink`] (0 = off, the paper).
    pub position_noise: f32,
    /// Use the velocity reported with a track's newest observation, when there is one,
    /// instead of estimating it from the history (the benchmark's reference planner does:
    /// it is told exact velocities).
    pub reported_velocity: bool,
}

/// The prior spread of a person's velocity per axis, m/s: someone walking at about
/// 1.3 m/s in any direction has a per-axis standard deviation near 1.
pub const PRIOR_SPEED: f32 = 1.0;

/// Shrinkage of a velocity estimate toward zero (not in the paper): with a zero-mean prior
/// of standard deviation σ_v = [`PRIOR_SPEED`] per axis and an estimate of variance σ_e²,
/// the posterior mean is w·v with w = σ_v² / (σ_v² + σ_e²). A new track's two detections
/// 0.1 s apart with σ_z = 0.1 m have σ_e² = 2σ_z²/Δt² = 2 (m/s)², w = 1/3; after 0.7 s,
/// w = 0.96. An infinite variance gives 0; NaN or a variance ≤ 0 (exact detections): 1.
pub fn shrink(estimate_variance: f32) -> f32 {
    let prior = PRIOR_SPEED * PRIOR_SPEED;
    if estimate_variance.is_finite() && estimate_variance > 0.0 {
        prior / (prior + estimate_variance)
    } else if estimate_variance.is_infinite() {
        0.0
    } else {
        1.0
    }
}

/// Whether detections whose noise is estimated at `noise` m count as noisy for a
/// switching threshold `threshold` (`PredictConfig::auto_smooth`): a finite estimate of at
/// least a positive threshold.
fn noisy(noise: Option<f32>, threshold: f32) -> bool {
    noise.is_some_and(|s| threshold > 0.0 && s.is_finite() && s >= threshold)
}

impl ConstantVelocity {
    /// A CVM over the last `window` observations.
    pub const fn new(estimator: VelocityEstimator, window: usize) -> Self {
        Self {
            estimator,
            window,
            max_speed: 5.0,
            max_extrapolation_s: f32::INFINITY,
            smooth_position: false,
            position_noise: 0.0,
            reported_velocity: false,
        }
    }

    /// The same model, using reported velocities when `on` (see
    /// [`ConstantVelocity::reported_velocity`]).
    pub const fn with_reported_velocity(mut self, on: bool) -> Self {
        self.reported_velocity = on;
        self
    }

    /// The same model, shrinking young tracks' velocities for detections of standard
    /// deviation `sigma` m (see [`shrink`]; 0 = off).
    pub const fn with_position_noise(mut self, sigma: f32) -> Self {
        self.position_noise = sigma;
        self
    }

    /// The planner's model as `cfg` configures it: estimator, history, extrapolation cap,
    /// smoothing and position noise.
    pub fn from_config(cfg: &crate::config::PlannerConfig) -> Self {
        Self::new(cfg.predict.velocity, cfg.predict.history)
            .with_max_extrapolation(cfg.occlusion.max_extrapolation_ms.as_secs_f32())
            .with_smoothing(cfg.predict.smooth_position)
            .with_position_noise(cfg.predict.position_noise)
            .with_reported_velocity(cfg.predict.reported_velocity)
    }

    /// The model for detections whose noise is estimated at `noise` m (see
    /// `PredictConfig::auto_smooth`): with `noise` at least `threshold` (> 0), the Kalman
    /// filter with that position noise (its other parameters this model's, when it is a
    /// Kalman model, else [`KalmanNoise::DEFAULT`]) and smoothing; otherwise unchanged.
    pub fn adapted(self, noise: Option<f32>, threshold: f32) -> Self {
        let Some(sigma) = noise.filter(|_| noisy(noise, threshold)) else {
            return self;
        };
        let base = match self.estimator {
            VelocityEstimator::Kalman(k) => k,
            _ => KalmanNoise::DEFAULT,
        };
        let mut m = self;
        m.estimator = VelocityEstimator::Kalman(KalmanNoise {
            position_noise: sigma,
            ..base
        });
        m.smooth_position = true;
        m
    }

    /// The same model, starting its predictions from the smoothed position when `on`.
    pub const fn with_smoothing(mut self, on: bool) -> Self {
        self.smooth_position = on;
        self
    }

    /// The newest position of `track`: raw, or with smoothing on (and at least three
    /// observations in the window) the least-squares line's value at the newest time.
    /// With the Kalman estimator and smoothing on, the filter's position estimate (raw
    /// when the filter gives none).
    pub fn position(&self, track: &Track) -> Vec2 {
        let last = track.newest();
        let n = track.len().min(self.window.max(2));
        if !self.smooth_position || n < 3 {
            return last.pos;
        }
        if let VelocityEstimator::Kalman(noise) = self.estimator {
            return kalman::filter(track, self.window.max(2), &noise).map_or(last.pos, |e| e.pos);
        }
        let first = track.len() - n;
        let t0 = track.sample(first).time;
        let (mut st, mut sp) = (0.0f32, Vec2::zeros());
        for i in first..track.len() {
            let s = track.sample(i);
            st += s.time.secs_since(t0);
            sp += s.pos;
        }
        let (mt, mp) = (st / n as f32, sp / n as f32);
        let p = mp + least_squares(track, first) * (last.time.secs_since(t0) - mt);
        if p.x.is_finite() && p.y.is_finite() {
            p
        } else {
            last.pos
        }
    }

    /// The same model with the extrapolation of unseen tracks capped at `secs`.
    pub const fn with_max_extrapolation(mut self, secs: f32) -> Self {
        self.max_extrapolation_s = secs;
        self
    }

    /// The velocity of `track`, m/s: the reported one (with
    /// [`ConstantVelocity::reported_velocity`] on and one reported with the newest
    /// observation), else the estimate from the history; zero with fewer than two usable
    /// observations. Clamped to [`ConstantVelocity::max_speed`] either way.
    pub fn velocity(&self, track: &Track) -> Vec2 {
        if let Some(v) = track.reported_velocity().filter(|_| self.reported_velocity) {
            return clamp_speed(v, self.max_speed);
        }
        let n = track.len().min(self.window.max(2));
        if n < 2 {
            return Vec2::zeros();
        }
        let first = track.len() - n;
        let r = self.position_noise * self.position_noise;
        let v = match self.estimator {
            VelocityEstimator::EndPoints => {
                let a = track.sample(first);
                let b = track.sample(track.len() - 1);
                let dt = b.time.secs_since(a.time);
                if dt > 1e-3 {
                    (b.pos - a.pos) / dt * shrink(2.0 * r / (dt * dt))
                } else {
                    Vec2::zeros()
                }
            }
            VelocityEstimator::LeastSquares => {
                let (v, spread) = least_squares_spread(track, first);
                v * shrink(r / spread)
            }
            VelocityEstimator::Kalman(noise) => {
                kalman::filter(track, self.window.max(2), &noise).map_or(Vec2::zeros(), |e| e.vel)
            }
        };
        clamp_speed(v, self.max_speed)
    }
}

/// `v` with its speed limited to `max_speed` (zero when a component is not finite). The
/// norm is taken of `v` scaled by its largest component, so that a finite velocity whose
/// square overflows (components above about 1.8e19) is clamped too, not zeroed.
fn clamp_speed(v: Vec2, max_speed: f32) -> Vec2 {
    if !(v.x.is_finite() && v.y.is_finite()) {
        return Vec2::zeros();
    }
    let speed = v.norm();
    if !speed.is_finite() {
        // The square overflowed: scale first (the direction is all that is left to keep).
        let unit = v / v.x.abs().max(v.y.abs());
        return unit * (max_speed / unit.norm());
    }
    if speed > max_speed {
        v * (max_speed / speed)
    } else {
        v
    }
}

/// Slope of the least-squares line through (t, x) and (t, y) from sample `first` on.
fn least_squares(track: &Track, first: usize) -> Vec2 {
    least_squares_spread(track, first).0
}

/// That slope and the spread of the times, Σ(t − t̄)² (s²): the slope's variance is
/// σ_z² / Σ(t − t̄)². Slope 0 and spread 0 when the times do not spread.
fn least_squares_spread(track: &Track, first: usize) -> (Vec2, f32) {
    let t0 = track.sample(first).time;
    let n = (track.len() - first) as f32;
    let (mut st, mut stt) = (0.0f32, 0.0f32);
    let mut sp = Vec2::zeros();
    let mut stp = Vec2::zeros();
    for i in first..track.len() {
        let s = track.sample(i);
        let t = s.time.secs_since(t0);
        st += t;
        stt += t * t;
        sp += s.pos;
        stp += s.pos * t;
    }
    let den = n * stt - st * st;
    if den.abs() < 1e-9 {
        return (Vec2::zeros(), 0.0);
    }
    ((stp * n - sp * st) / den, den / n)
}

impl Predictor for ConstantVelocity {
    fn velocity_known(&self, track: &Track) -> bool {
        track.len() >= 2 || (self.reported_velocity && track.reported_velocity().is_some())
    }

    fn predict(
        &self,
        track: &Track,
        now: Instant,
        dt: f32,
        steps: usize,
        out: &mut [Vec2],
    ) -> Vec2 {
        let v = self.velocity(track);
        let last = track.newest();
        let start = self.position(track);
        // An unseen track is extrapolated from its last observation up to `now` (at most
        // `max_extrapolation_s`).
        let lag = now
            .secs_since(last.time)
            .max(0.0)
            .min(self.max_extrapolation_s.max(0.0));
        let p0 = start + v * lag;
        for (k, o) in out.iter_mut().take(steps + 1).enumerate() {
            *o = p0 + v * (k as f32 * dt);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predict::TrackTable;
    use crate::types::{PersonObs, Vec2};

    fn walk(table: &mut TrackTable, n: i64, vx: f32, vy: f32) {
        for k in 0..n {
            let t = Instant::from_millis(k * 100);
            let p = [PersonObs::new(
                7,
                1.0 + vx * 0.1 * k as f32,
                2.0 + vy * 0.1 * k as f32,
            )];
            table.update(t, &p, Vec2::zeros(), None);
        }
    }

    #[test]
    fn adapted_switches_to_the_smoothing_kalman_filter_above_the_threshold_only() {
        let base = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        for (noise, threshold) in [
            (None, 0.05),
            (Some(0.04), 0.05),
            (Some(0.2), 0.0),
            (Some(f32::NAN), 0.05),
            (Some(f32::INFINITY), 0.05),
        ] {
            let m = base.adapted(noise, threshold);
            assert_eq!(
                m.estimator,
                VelocityEstimator::EndPoints,
                "{noise:?} {threshold}"
            );
            assert!(!m.smooth_position);
        }
        let m = base.adapted(Some(0.1), 0.05);
        assert!(m.smooth_position);
        let VelocityEstimator::Kalman(k) = m.estimator else {
            panic!("{:?}", m.estimator)
        };
        assert_eq!(
            k,
            KalmanNoise {
                position_noise: 0.1,
                ..KalmanNoise::DEFAULT
            }
        );
        // A Kalman model keeps its own process noise, gate and prior.
        let own = KalmanNoise {
            accel_noise: 2.0,
            position_noise: 0.3,
            initial_speed: 1.0,
            gate: 4.0,
        };
        let m = ConstantVelocity::new(VelocityEstimator::Kalman(own), 8).adapted(Some(0.12), 0.05);
        assert_eq!(
            m.estimator,
            VelocityEstimator::Kalman(KalmanNoise {
                position_noise: 0.12,
                ..own
            })
        );
    }

    #[test]
    fn a_reported_velocity_is_used_when_switched_on_only() {
        let mut table = TrackTable::new();
        walk(&mut table, 8, 1.0, 0.0); // estimated 1 m/s along +x
        let now = Instant::from_millis(800);
        let seen = [
            PersonObs::new(7, 1.8, 2.0).with_velocity(0.0, 0.5),
            PersonObs::new(8, 4.0, 4.0).with_velocity(-9.0, 0.0),
        ];
        table.update(now, &seen, Vec2::zeros(), None);
        let off = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        let on = off.with_reported_velocity(true);
        let walker = table.get(7).unwrap();
        assert!((off.velocity(walker) - Vec2::new(1.0, 0.0)).norm() < 1e-4);
        assert_eq!(on.velocity(walker), Vec2::new(0.0, 0.5));
        let mut out = [Vec2::zeros(); 3];
        let v = on.predict(walker, now, 0.1, 2, &mut out);
        assert_eq!(v, Vec2::new(0.0, 0.5));
        assert!((out[2] - Vec2::new(1.8, 2.1)).norm() < 1e-5, "{:?}", out[2]);
        // A new track: one observation, so no estimate, but its reported velocity (clamped
        // to max_speed) is known at once.
        let new = table.get(8).unwrap();
        assert!(!off.velocity_known(new) && off.velocity(new) == Vec2::zeros());
        assert!(on.velocity_known(new));
        assert_eq!(on.velocity(new), Vec2::new(-on.max_speed, 0.0));
        // The next observation comes without one: the history's estimate again.
        table.update(
            Instant::from_millis(900),
            &[PersonObs::new(7, 1.9, 2.0)],
            Vec2::zeros(),
            None,
        );
        let walker = table.get(7).unwrap();
        assert!((on.velocity(walker) - Vec2::new(1.0, 0.0)).norm() < 1e-3);
        // The planner's model takes the switch from the configuration.
        let mut cfg = crate::config::PlannerConfig::default();
        assert!(ConstantVelocity::from_config(&cfg).reported_velocity);
        cfg.predict.reported_velocity = false;
        assert!(!ConstantVelocity::from_config(&cfg).reported_velocity);
    }

    #[test]
    fn cvm_prediction_hand_computed() {
        // Walking +x at 1 m/s from (1, 2): at t = 0.7 s it is at (1.7, 2).
        let mut table = TrackTable::new();
        walk(&mut table, 8, 1.0, 0.0);
        let cvm = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        let track = table.get(7).unwrap();
        let mut out = [Vec2::zeros(); 4];
        let v = cvm.predict(track, Instant::from_millis(700), 0.1, 3, &mut out);
        assert!((v - Vec2::new(1.0, 0.0)).norm() < 1e-4, "{v:?}");
        assert!((out[0] - Vec2::new(1.7, 2.0)).norm() < 1e-4);
        assert!((out[3] - Vec2::new(2.0, 2.0)).norm() < 1e-4, "{:?}", out[3]);
    }

    #[test]
    fn least_squares_matches_on_a_line() {
        let mut table = TrackTable::new();
        walk(&mut table, 8, 0.5, -0.25);
        let cvm = ConstantVelocity::new(VelocityEstimator::LeastSquares, 8);
        let v = cvm.velocity(table.get(7).unwrap());
        assert!((v - Vec2::new(0.5, -0.25)).norm() < 1e-3, "{v:?}");
    }

    #[test]
    fn uses_timestamps_not_an_assumed_dt() {
        // Observations 50 ms apart at 1 m/s: the velocity is still 1 m/s.
        let mut table = TrackTable::new();
        for k in 0..5 {
            let t = Instant::from_millis(k * 50);
            table.update(
                t,
                &[PersonObs::new(1, 0.05 * k as f32, 0.0)],
                Vec2::zeros(),
                None,
            );
        }
        let cvm = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        let v = cvm.velocity(table.get(1).unwrap());
        assert!((v.x - 1.0).abs() < 1e-3, "{v:?}");
    }

    #[test]
    fn unseen_track_is_extrapolated_from_its_last_observation() {
        let mut table = TrackTable::new();
        walk(&mut table, 5, 1.0, 0.0); // last seen at t = 0.4 s, x = 1.4
        let cvm = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        let mut out = [Vec2::zeros(); 2];
        cvm.predict(
            table.get(7).unwrap(),
            Instant::from_millis(600),
            0.1,
            1,
            &mut out,
        );
        assert!((out[0].x - 1.6).abs() < 1e-4 && (out[1].x - 1.7).abs() < 1e-4);
    }

    #[test]
    fn extrapolation_of_an_unseen_track_is_capped() {
        let mut table = TrackTable::new();
        walk(&mut table, 5, 1.0, 0.0); // last seen at t = 0.4 s, x = 1.4
        let cvm =
            ConstantVelocity::new(VelocityEstimator::EndPoints, 8).with_max_extrapolation(0.5);
        let mut out = [Vec2::zeros(); 2];
        cvm.predict(
            table.get(7).unwrap(),
            Instant::from_millis(2400),
            0.1,
            1,
            &mut out,
        );
        assert!((out[0].x - 1.9).abs() < 1e-4 && (out[1].x - 2.0).abs() < 1e-4);
    }

    #[test]
    fn smoothing_starts_from_the_fitted_line() {
        // On a straight walk the fit is exact; a noisy last sample is pulled back toward it.
        let mut table = TrackTable::new();
        walk(&mut table, 8, 1.0, 0.0);
        let cvm = ConstantVelocity::new(VelocityEstimator::LeastSquares, 8).with_smoothing(true);
        let tr = table.get(7).unwrap();
        assert!((cvm.position(tr) - Vec2::new(1.7, 2.0)).norm() < 1e-4);
        table.update(
            Instant::from_millis(800),
            &[PersonObs::new(7, 1.8, 2.4)],
            Vec2::zeros(),
            None,
        );
        let tr = table.get(7).unwrap();
        let p = cvm.position(tr);
        assert!(p.y > 2.0 && p.y < 2.2, "{p:?}");
        let raw = ConstantVelocity::new(VelocityEstimator::LeastSquares, 8);
        assert_eq!(raw.position(tr), Vec2::new(1.8, 2.4));
    }

    #[test]
    fn kalman_predicts_a_straight_walk() {
        use crate::config::KalmanNoise;
        let mut table = TrackTable::new();
        walk(&mut table, 8, 1.0, 0.0);
        let est = VelocityEstimator::Kalman(KalmanNoise::DEFAULT);
        let cvm = ConstantVelocity::new(est, 8).with_smoothing(true);
        let mut out = [Vec2::zeros(); 4];
        let v = cvm.predict(
            table.get(7).unwrap(),
            Instant::from_millis(700),
            0.1,
            3,
            &mut out,
        );
        assert!((v - Vec2::new(1.0, 0.0)).norm() < 0.05, "{v:?}");
        assert!((out[0] - Vec2::new(1.7, 2.0)).norm() < 0.01, "{:?}", out[0]);
        assert!((out[3] - Vec2::new(2.0, 2.0)).norm() < 0.03, "{:?}", out[3]);
    }

    #[test]
    fn shrink_hand_values() {
        assert_eq!(shrink(0.0), 1.0);
        assert!((shrink(2.0) - 1.0 / 3.0).abs() < 1e-6);
        assert!((shrink(1.0) - 0.5).abs() < 1e-6);
        assert_eq!(shrink(f32::INFINITY), 0.0);
        assert_eq!(shrink(f32::NAN), 1.0);
        assert_eq!(shrink(-1.0), 1.0);
    }

    #[test]
    fn position_noise_shrinks_a_young_track_more_than_an_old_one() {
        // 1 m/s along x, σ_z = 0.1 m. Two detections 0.1 s apart: σ_e² = 2 (m/s)², w = 1/3.
        let mut table = TrackTable::new();
        walk(&mut table, 2, 1.0, 0.0);
        let ends = ConstantVelocity::new(VelocityEstimator::EndPoints, 8).with_position_noise(0.1);
        let v = ends.velocity(table.get(7).unwrap());
        assert!((v.x - 1.0 / 3.0).abs() < 1e-4, "{v:?}");
        // Eight over 0.7 s: σ_e² = 2·0.01/0.49, w = 0.9608.
        let mut table = TrackTable::new();
        walk(&mut table, 8, 1.0, 0.0);
        let v = ends.velocity(table.get(7).unwrap());
        assert!((v.x - 0.49 / 0.51).abs() < 1e-4, "{v:?}");
        // Least squares over the same eight: Σ(t − t̄)² = 0.42 s², σ_e² = 0.01/0.42.
        let ls = ConstantVelocity::new(VelocityEstimator::LeastSquares, 8).with_position_noise(0.1);
        let v = ls.velocity(table.get(7).unwrap());
        assert!((v.x - 0.42 / 0.43).abs() < 1e-4, "{v:?}");
        // Off: exact.
        let off = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        assert!((off.velocity(table.get(7).unwrap()).x - 1.0).abs() < 1e-4);
    }

    #[test]
    fn shrinking_lowers_the_error_of_new_noisy_tracks() {
        // 400 people first seen twice 0.1 s apart, walking at up to 1.5 m/s in any direction,
        // detected with σ 0.1 m (seeded): the shrunk velocity's mean squared error is below
        // the raw one's (a raw two-point velocity has σ ≈ 1.4 m/s per axis).
        let mut seed = 0x2545_f491_u32;
        let mut uniform = move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32
        };
        let mut normal = || {
            let (u1, u2) = (uniform().max(1e-7), uniform());
            libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(core::f32::consts::TAU * u2)
        };
        let raw = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        let shrunk = raw.with_position_noise(0.1);
        let (mut e_raw, mut e_shrunk) = (0.0f32, 0.0f32);
        for id in 0..400u32 {
            let speed = 1.5 * (normal().abs().min(1.0));
            let heading = core::f32::consts::PI * normal();
            let v = Vec2::new(speed * libm::cosf(heading), speed * libm::sinf(heading));
            let mut table = TrackTable::new();
            for k in 0..2 {
                let p = v * (0.1 * k as f32) + Vec2::new(0.1 * normal(), 0.1 * normal());
                table.update(
                    Instant::from_millis(100 * k as i64),
                    &[PersonObs::new(id, p.x, p.y)],
                    Vec2::zeros(),
                    None,
                );
            }
            let tr = table.get(id).unwrap();
            e_raw += (raw.velocity(tr) - v).norm_squared();
            e_shrunk += (shrunk.velocity(tr) - v).norm_squared();
        }
        let (e_raw, e_shrunk) = (e_raw / 400.0, e_shrunk / 400.0);
        assert!(e_raw > 2.0, "raw two-point error {e_raw}");
        assert!(e_shrunk < 0.6 * e_raw, "shrunk {e_shrunk} raw {e_raw}");
    }

    #[test]
    fn single_observation_predicts_standing_still() {
        let mut table = TrackTable::new();
        walk(&mut table, 1, 1.0, 0.0);
        let cvm = ConstantVelocity::new(VelocityEstimator::EndPoints, 8);
        let mut out = [Vec2::zeros(); 3];
        let v = cvm.predict(
            table.get(7).unwrap(),
            Instant::from_millis(0),
            0.1,
            2,
            &mut out,
        );
        assert_eq!(v, Vec2::zeros());
        assert_eq!(out[2], Vec2::new(1.0, 2.0));
    }
}
