//! A constant-velocity Kalman filter, run over a track's timestamped history
//! (`predict.velocity = "kalman"`).
//!
//! State per axis: position p and velocity v, x = [p, v]ᵀ; the two axes share the same
//! timestamps and noise, so they share one 2 × 2 covariance P and only the means differ.
//! Model (white acceleration, piecewise constant over each interval Δt between observations,
//! standard deviation σ_a = `accel_noise`; measured position with standard deviation
//! σ_z = `position_noise`):
//!
//! - prediction: x⁻ = F x, P⁻ = F P Fᵀ + Q, with F = [[1, Δt], [0, 1]] and
//!   Q = σ_a² [[Δt⁴/4, Δt³/2], [Δt³/2, Δt²]] (`predict_state`, `predict_covariance`);
//! - update with a position z (H = [1, 0]): innovation y = z − H x⁻, its variance
//!   S = H P⁻ Hᵀ + σ_z², gain K = P⁻ Hᵀ / S, x = x⁻ + K y, and P = (I − K H) P⁻ (I − K H)ᵀ +
//!   K σ_z² Kᵀ (Joseph form: stays symmetric positive) (`innovation`,
//!   `innovation_variance`, `gain`, `update_state`, `update_covariance`).
//!
//! The filter is stateless across cycles: each cycle runs it over the newest `window`
//! observations (≤ [`crate::capacity::HISTORY`]), starting from the oldest one with velocity
//! 0 ± `initial_speed`, so it needs no per-track storage and a re-used id or a cleared table
//! cannot leave stale state behind. A position whose Mahalanobis distance from the prediction
//! exceeds `gate` is taken as another person under the same id (or a tracker jump) and
//! restarts the filter there. Fixed size, no heap, no panics: a non-finite observation or
//! interval is skipped, a non-finite result falls back to the caller's estimate.

use super::tracks::TrackSample;
use super::Track;
use crate::config::KalmanNoise;
use crate::types::Vec2;

/// Longest interval between two observations that is propagated, s: a longer gap is
/// treated as this long (its process noise already makes the velocity uncertain) so that
/// Δt⁴ stays far from overflow.
pub const MAX_GAP_S: f32 = 10.0;

/// A 2 × 2 covariance, row-major: `[[p00, p01], [p10, p11]]`, symmetric.
pub type Cov = [[f32; 2]; 2];

/// The filter's estimate at the newest observation it used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Filtered position, m.
    pub pos: Vec2,
    /// Filtered velocity, m/s.
    pub vel: Vec2,
    /// The covariance of (position, velocity) of each axis.
    pub cov: Cov,
    /// Observations the estimate rests on since the last (re)start.
    pub used: usize,
    /// Times the gate restarted the filter.
    pub restarts: usize,
}

/// One axis's state [p, v].
type State = [f32; 2];

/// The initial covariance: the first position as measured (σ_z²), the velocity unknown
/// (`initial_speed`²), uncorrelated.
fn initial_covariance(n: &KalmanNoise) -> Cov {
    [
        [n.position_noise * n.position_noise, 0.0],
        [0.0, n.initial_speed * n.initial_speed],
    ]
}

/// State prediction x⁻ = F x over `dt`: p + v·Δt, v.
fn predict_state(x: State, dt: f32) -> State {
    [x[0] + x[1] * dt, x[1]]
}

/// Covariance prediction P⁻ = F P Fᵀ + Q over `dt`, Q the white-acceleration process noise
/// σ_a² [[Δt⁴/4, Δt³/2], [Δt³/2, Δt²]].
fn predict_covariance(p: &Cov, dt: f32, accel_noise: f32) -> Cov {
    let q = accel_noise * accel_noise;
    let (dt2, dt3, dt4) = (dt * dt, dt * dt * dt, dt * dt * dt * dt);
    let p00 = p[0][0] + dt * (p[1][0] + p[0][1]) + dt2 * p[1][1] + q * dt4 / 4.0;
    let p01 = p[0][1] + dt * p[1][1] + q * dt3 / 2.0;
    let p11 = p[1][1] + q * dt2;
    [[p00, p01], [p01, p11]]
}

/// Innovation y = z − H x⁻ (the measured position minus the predicted one).
fn innovation(z: f32, x: State) -> f32 {
    z - x[0]
}

/// Innovation variance S = H P⁻ Hᵀ + σ_z².
fn innovation_variance(p: &Cov, position_noise: f32) -> f32 {
    p[0][0] + position_noise * position_noise
}

/// Kalman gain K = P⁻ Hᵀ / S (for position and velocity).
fn gain(p: &Cov, s: f32) -> [f32; 2] {
    [p[0][0] / s, p[1][0] / s]
}

/// State update x = x⁻ + K y.
fn update_state(x: State, k: [f32; 2], y: f32) -> State {
    [x[0] + k[0] * y, x[1] + k[1] * y]
}

/// Covariance update in Joseph form, P = (I − K H) P⁻ (I − K H)ᵀ + K σ_z² Kᵀ.
fn update_covariance(p: &Cov, k: [f32; 2], position_noise: f32) -> Cov {
    let r = position_noise * position_noise;
    // A = I − K H = [[1 − k0, 0], [−k1, 1]].
    let a = [[1.0 - k[0], 0.0], [-k[1], 1.0]];
    // A P
    let mut ap = [[0.0f32; 2]; 2];
    for (i, row) in ap.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * p[0][j] + a[i][1] * p[1][j];
        }
    }
    // (A P) Aᵀ + K R Kᵀ
    let mut out = [[0.0f32; 2]; 2];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = ap[i][0] * a[j][0] + ap[i][1] * a[j][1] + k[i] * r * k[j];
        }
    }
    // Symmetric by construction up to rounding; make it exact.
    let off = 0.5 * (out[0][1] + out[1][0]);
    out[0][1] = off;
    out[1][0] = off;
    out
}

/// Squared Mahalanobis distance of the 2-D innovation (both axes share S).
fn mahalanobis2(yx: f32, yy: f32, s: f32) -> f32 {
    (yx * yx + yy * yy) / s
}

fn cov_ok(p: &Cov) -> bool {
    p.iter().flatten().all(|v| v.is_finite()) && p[0][0] > 0.0 && p[1][1] > 0.0
}

/// Runs the filter over the newest `window` observations of `track` (at least 1).
///
/// `None` when the track holds no finite observation or the arithmetic did not stay finite
/// (absurd noise parameters): the caller keeps its own estimate.
pub fn filter(track: &Track, window: usize, n: &KalmanNoise) -> Option<Estimate> {
    let len = track.len();
    let first = len - len.min(window.max(1));
    let mut est: Option<(State, State, Cov, crate::types::Instant)> = None;
    let mut used = 0usize;
    let mut restarts = 0usize;
    // A filter started at one observation: its position, zero velocity, the prior covariance.
    let start_at = |s: TrackSample| {
        (
            [s.pos.x, 0.0],
            [s.pos.y, 0.0],
            initial_covariance(n),
            s.time,
        )
    };
    for i in first..len {
        let s = track.sample(i);
        if !(s.pos.x.is_finite() && s.pos.y.is_finite()) {
            continue;
        }
        let Some((x, y, p, t)) = est else {
            est = Some(start_at(s));
            used = 1;
            continue;
        };
        let dt = s.time.secs_since(t);
        if !(dt.is_finite() && dt > 0.0) {
            continue;
        }
        let dt = dt.min(MAX_GAP_S);
        let (xp, yp) = (predict_state(x, dt), predict_state(y, dt));
        let pp = predict_covariance(&p, dt, n.accel_noise);
        let sv = innovation_variance(&pp, n.position_noise);
        let (ix, iy) = (innovation(s.pos.x, xp), innovation(s.pos.y, yp));
        let d2 = mahalanobis2(ix, iy, sv);
        if !(sv.is_finite() && sv > 0.0 && d2.is_finite()) || d2 > n.gate * n.gate {
            // Another person under this id, a jump, or broken arithmetic: restart here.
            est = Some(start_at(s));
            used = 1;
            restarts += 1;
            continue;
        }
        let k = gain(&pp, sv);
        est = Some((
            update_state(xp, k, ix),
            update_state(yp, k, iy),
            update_covariance(&pp, k, n.position_noise),
            s.time,
        ));
        used += 1;
    }
    let (x, y, p, _) = est?;
    let e = Estimate {
        pos: Vec2::new(x[0], y[0]),
        vel: Vec2::new(x[1], y[1]),
        cov: p,
        used,
        restarts,
    };
    let finite = e.pos.x.is_finite()
        && e.pos.y.is_finite()
        && e.vel.x.is_finite()
        && e.vel.y.is_finite()
        && cov_ok(&e.cov);
    finite.then_some(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capacity::HISTORY;
    use crate::predict::TrackTable;
    use crate::types::{Instant, PersonObs};

    /// A small deterministic Gaussian source (xorshift + Box–Muller), seeded.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f32 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            ((self.0 >> 40) as f32 + 0.5) / (1u64 << 24) as f32
        }
        fn gauss(&mut self) -> f32 {
            let (a, b) = (self.uniform(), self.uniform());
            libm::sqrtf(-2.0 * libm::logf(a)) * libm::cosf(core::f32::consts::TAU * b)
        }
    }

    const N: KalmanNoise = KalmanNoise::DEFAULT;

    #[test]
    fn one_equation_each_hand_computed() {
        assert_eq!(predict_state([1.0, 2.0], 0.5), [2.0, 2.0]);
        let p = [[1.0, 0.0], [0.0, 4.0]];
        // F P Fᵀ = [[1 + 4·0.25, 2], [2, 4]], Q(σ_a = 2, Δt = 0.5) = 4·[[1/64, 1/16], [1/16, 1/4]].
        let pp = predict_covariance(&p, 0.5, 2.0);
        assert!((pp[0][0] - (2.0 + 0.0625)).abs() < 1e-6, "{pp:?}");
        assert!((pp[0][1] - 2.25).abs() < 1e-6 && (pp[1][0] - 2.25).abs() < 1e-6);
        assert!((pp[1][1] - 5.0).abs() < 1e-6);
        assert_eq!(innovation(3.0, [2.5, 0.0]), 0.5);
        assert!((innovation_variance(&pp, 0.5) - 2.3125).abs() < 1e-6);
        let k = gain(&[[3.0, 1.0], [1.0, 2.0]], 4.0);
        assert_eq!(k, [0.75, 0.25]);
        assert_eq!(update_state([1.0, 0.0], k, 2.0), [2.5, 0.5]);
        // Scalar check of the Joseph form: (1 − k)² p + k² r = p r / (p + r) at the optimal k.
        let pu = update_covariance(&[[3.0, 1.0], [1.0, 2.0]], [0.75, 0.25], 1.0);
        assert!((pu[0][0] - 0.75).abs() < 1e-6, "{pu:?}");
        // Velocity variance shrinks: 2 − k1·p10 = 1.75 (Joseph = standard form at optimal K).
        assert!((pu[1][1] - 1.75).abs() < 1e-6, "{pu:?}");
        assert_eq!(pu[0][1], pu[1][0]);
    }

    fn feed(table: &mut TrackTable, id: u32, t_ms: i64, p: Vec2) {
        table.update(
            Instant::from_millis(t_ms),
            &[PersonObs::new(id, p.x, p.y)],
            Vec2::zeros(),
            None,
        );
    }

    #[test]
    fn converges_to_a_constant_velocity_from_noisy_positions() {
        // 200 seeded walks at (0.9, −0.4) m/s with σ 0.1 m noise, 10 Hz, a full window: the
        // filter's error must be small on average and well below the end-point estimate's.
        let v = Vec2::new(0.9, -0.4);
        let mut rng = Rng(0x5eed_1234_abcd_0001);
        let (mut err_kf, mut err_ep) = (0.0f32, 0.0f32);
        let runs = 200;
        for _ in 0..runs {
            let mut table = TrackTable::new();
            for k in 0..HISTORY as i64 {
                let truth = Vec2::new(1.0, 2.0) + v * (0.1 * k as f32);
                let z = truth + Vec2::new(0.1 * rng.gauss(), 0.1 * rng.gauss());
                feed(&mut table, 1, k * 100, z);
            }
            let tr = table.get(1).unwrap();
            let e = filter(tr, HISTORY, &N).unwrap();
            assert_eq!((e.used, e.restarts), (HISTORY, 0));
            err_kf += (e.vel - v).norm();
            let a = tr.sample(0);
            let b = tr.newest();
            err_ep += ((b.pos - a.pos) / b.time.secs_since(a.time) - v).norm();
        }
        let (err_kf, err_ep) = (err_kf / runs as f32, err_ep / runs as f32);
        assert!(err_kf < 0.25, "mean velocity error {err_kf}");
        assert!(
            err_kf < 0.9 * err_ep,
            "kalman {err_kf} vs end points {err_ep}"
        );
    }

    #[test]
    fn exact_positions_give_the_exact_velocity() {
        let mut table = TrackTable::new();
        for k in 0..HISTORY as i64 {
            feed(&mut table, 1, k * 100, Vec2::new(0.1 * k as f32, 0.0));
        }
        let e = filter(table.get(1).unwrap(), HISTORY, &N).unwrap();
        // The zero-velocity prior pulls a little; after 8 exact samples the bias is small.
        assert!((e.vel.x - 1.0).abs() < 0.05, "{e:?}");
        assert!((e.pos.x - 0.7).abs() < 0.01, "{e:?}");
    }

    #[test]
    fn gaps_are_propagated_with_their_real_interval() {
        // Seen at 0, 0.1, 0.2, then missed until 0.6, 0.7 (missed detections): the uneven
        // timestamps still give the walking speed, and the gap widens the uncertainty.
        let mut table = TrackTable::new();
        for &t in &[0i64, 100, 200, 600, 700] {
            feed(&mut table, 1, t, Vec2::new(0.001 * t as f32, 0.0));
        }
        let e = filter(table.get(1).unwrap(), HISTORY, &N).unwrap();
        assert!((e.vel.x - 1.0).abs() < 0.1, "{e:?}");
        assert_eq!(e.used, 5);
        // A long gap (30 s) is capped, not overflowed.
        feed(&mut table, 1, 30_700, Vec2::new(0.8, 0.0));
        let e = filter(table.get(1).unwrap(), HISTORY, &N).unwrap();
        assert!(e.vel.x.is_finite() && cov_ok(&e.cov), "{e:?}");
    }

    #[test]
    fn a_reused_id_restarts_the_filter() {
        // Id 4 walks +x at 1 m/s, then the tracker gives id 4 to someone 6 m away standing
        // still: the gate restarts the filter there and the old walk does not leak in.
        let mut table = TrackTable::new();
        for k in 0..5i64 {
            feed(&mut table, 4, k * 100, Vec2::new(0.1 * k as f32, 0.0));
        }
        for k in 5..8i64 {
            feed(&mut table, 4, k * 100, Vec2::new(6.0, 3.0));
        }
        let e = filter(table.get(4).unwrap(), HISTORY, &N).unwrap();
        assert_eq!((e.restarts, e.used), (1, 3), "{e:?}");
        assert!(e.vel.norm() < 1e-3 && (e.pos - Vec2::new(6.0, 3.0)).norm() < 1e-3);
    }

    #[test]
    fn absurd_inputs_do_not_panic_or_poison() {
        // A huge jump (1e30 m) restarts the filter instead of blowing it up.
        let mut table = TrackTable::new();
        for k in 0..4i64 {
            feed(&mut table, 1, k * 100, Vec2::new(0.1 * k as f32, 0.0));
        }
        feed(&mut table, 1, 400, Vec2::new(1e30, -1e30));
        feed(&mut table, 1, 500, Vec2::new(1e30, -1e30));
        let e = filter(table.get(1).unwrap(), HISTORY, &N).unwrap();
        assert!(e.vel.x.is_finite() && e.pos.x.is_finite(), "{e:?}");
        // ... and the walk resumes cleanly once it is out of the window.
        for k in 6..6 + HISTORY as i64 {
            feed(&mut table, 1, k * 100, Vec2::new(0.1 * k as f32, 0.0));
        }
        let e = filter(table.get(1).unwrap(), HISTORY, &N).unwrap();
        assert!((e.vel.x - 1.0).abs() < 0.05 && e.restarts == 0, "{e:?}");
        // NaN never reaches the table; absurd noise parameters give None or a finite estimate.
        let bad = KalmanNoise {
            accel_noise: f32::INFINITY,
            ..N
        };
        let finite = |e: Option<Estimate>| {
            e.is_none_or(|e| e.vel.x.is_finite() && e.pos.y.is_finite() && cov_ok(&e.cov))
        };
        assert!(finite(filter(table.get(1).unwrap(), HISTORY, &bad)));
        let nan = KalmanNoise {
            position_noise: f32::NAN,
            ..N
        };
        assert!(filter(table.get(1).unwrap(), HISTORY, &nan).is_none());
        let zero = KalmanNoise {
            accel_noise: 0.0,
            position_noise: 0.0,
            initial_speed: 0.0,
            gate: 0.0,
        };
        assert!(finite(filter(table.get(1).unwrap(), HISTORY, &zero)));
        // A window of 0 or beyond the history is clamped.
        assert!(filter(table.get(1).unwrap(), 0, &N).is_some());
        assert!(filter(table.get(1).unwrap(), usize::MAX, &N).is_some());
    }
}

#[cfg(test)]
mod config_tests {
    use crate::config::{KalmanNoise, PredictConfig, VelocityEstimator};
    use crate::PlannerConfig;

    #[test]
    fn velocity_kalman_in_a_file() {
        let p: PredictConfig = serde_json::from_str(r#"{"velocity": "kalman"}"#).unwrap();
        assert_eq!(p.velocity, VelocityEstimator::Kalman(KalmanNoise::DEFAULT));
        let p: PredictConfig =
            serde_json::from_str(r#"{"velocity": {"kalman": {"accel_noise": 0.5}}}"#).unwrap();
        let VelocityEstimator::Kalman(k) = p.velocity else {
            panic!("{p:?}")
        };
        assert_eq!((k.accel_noise, k.position_noise), (0.5, 0.1));
        // The other names still parse; unknown names and fields are refused.
        let p: PredictConfig = serde_json::from_str(r#"{"velocity": "least_squares"}"#).unwrap();
        assert_eq!(p.velocity, VelocityEstimator::LeastSquares);
        assert!(serde_json::from_str::<PredictConfig>(r#"{"velocity": "kalmann"}"#).is_err());
        assert!(
            serde_json::from_str::<PredictConfig>(r#"{"velocity": {"kalman": {"q": 1.0}}}"#)
                .is_err()
        );
        // A serialised configuration reads back the same.
        let s = serde_json::to_string(&p).unwrap();
        assert_eq!(serde_json::from_str::<PredictConfig>(&s).unwrap(), p);
        let mut c = PlannerConfig::default();
        c.predict.velocity = VelocityEstimator::Kalman(KalmanNoise {
            accel_noise: 0.7,
            ..KalmanNoise::DEFAULT
        });
        let s = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<PlannerConfig>(&s).unwrap(), c);
        // The same in TOML, as the firmware's configuration file spells it.
        #[cfg(feature = "std")]
        {
            let p: PredictConfig = toml::from_str("velocity = \"kalman\"").unwrap();
            assert_eq!(p.velocity, VelocityEstimator::Kalman(KalmanNoise::DEFAULT));
            let p: PredictConfig =
                toml::from_str("velocity = { kalman = { position_noise = 0.05 } }").unwrap();
            let VelocityEstimator::Kalman(k) = p.velocity else {
                panic!("{p:?}")
            };
            assert_eq!((k.accel_noise, k.position_noise), (0.5, 0.05));
        }
        // Validation names the field.
        c.predict.velocity = VelocityEstimator::Kalman(KalmanNoise {
            position_noise: -1.0,
            ..KalmanNoise::DEFAULT
        });
        assert_eq!(
            c.validate().unwrap_err().field,
            "planner.predict.velocity.kalman.position_noise"
        );
    }
}
