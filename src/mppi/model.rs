//! The differential-drive model and the stage-cost terms of prediction-aware MPPI.
//!
//! Each function is one paper equation (numbers as in the paper's PDF); the fused rollout
//! kernel in [`super::kernel`] calls exactly these, inlined, so there is one definition.

use crate::math::{fast_max, small_sin_cos, sqrt_fast};

/// One forward-Euler step of the differential-drive model (paper Eq. 11):
/// x += v·cos θ·dt, y += v·sin θ·dt, θ += ω·dt. The heading is carried as (cos θ, sin θ)
/// and rotated by ω·dt with a series sin/cos, so that the step vectorises across samples.
/// Returns the new (x, y, cos θ, sin θ).
#[inline(always)]
pub fn unicycle_step(
    x: f32,
    y: f32,
    c: f32,
    s: f32,
    v: f32,
    omega: f32,
    dt: f32,
) -> (f32, f32, f32, f32) {
    let nx = x + v * c * dt;
    let ny = y + v * s * dt;
    let (sa, ca) = small_sin_cos(omega * dt);
    (nx, ny, c * ca - s * sa, s * ca + c * sa)
}

/// Goal-tracking cost (paper Eq. 13): |p_k − g_k|², given the offset (dx, dy) = p_k − g_k.
#[inline(always)]
pub fn goal_cost(dx: f32, dy: f32) -> f32 {
    dx * dx + dy * dy
}

/// One pedestrian's encroachment term (paper Eq. 14): max(0, d_safe² − |p_k − p_j,k|²),
/// given the squared distance `d2` and `d_safe2` = d_safe².
#[inline(always)]
pub fn encroachment(d2: f32, d_safe2: f32) -> f32 {
    fast_max(d_safe2 - d2, 0.0)
}

/// Per-step ratio of the keep-outs' weight along the horizon (not in the paper, whose
/// Eq. 14 weighs every step alike): a keep-out at step k weighs its weight times
/// `ratio`^k, `ratio` = exp(−dt/τ), so a prediction k·dt ahead counts exp(−k·dt/τ) (the
/// further ahead, the less certain, and the plan is redone every cycle). τ = `decay_s`;
/// 0 (or not finite) gives 1: no decay.
pub fn keepout_decay_ratio(dt: f32, decay_s: f32) -> f32 {
    if decay_s > 0.0 && decay_s.is_finite() {
        libm::expf(-dt / decay_s)
    } else {
        1.0
    }
}

/// Control-effort cost (paper Eq. 15): |u_k|₂ = √(v² + ω²) (a norm, not squared; the
/// square root is `math::sqrt_fast`, which vectorises).
#[inline(always)]
pub fn effort(v: f32, omega: f32) -> f32 {
    sqrt_fast(v * v + omega * omega)
}

/// The MPPI importance-sampling control cost of one step (Williams et al. 2017):
/// γ·Uᵀ Σ⁻¹ ε with Σ = diag(σ_v², σ_ω²), given `inv_var` = (1/σ_v², 1/σ_ω²).
#[inline(always)]
pub fn control_cost(gamma: f32, u: (f32, f32), eps: (f32, f32), inv_var: (f32, f32)) -> f32 {
    gamma * (u.0 * eps.0 * inv_var.0 + u.1 * eps.1 * inv_var.1)
}

/// The seed of MPPI's restart group (not in the paper): a control sequence that drives the
/// model toward each goal g_k in turn, people ignored, from `start` and the velocity
/// `current`. Per step: ω = 2·e turns toward g_k (heading error e), v = |g_k − p|·cos e / dt
/// covers the distance to it in one step when facing it; both within the acceleration bound
/// (when set) and the velocity limits. Over `cfg.horizon` steps. A step whose v or ω is NaN
/// (a NaN goal or pose) gets the value nearest 0 that the bounds allow; an infinitely far
/// goal gets the limit. Never panics.
pub fn pursuit_seed(
    cfg: &crate::config::PlannerConfig,
    start: crate::types::Pose2,
    goals: &[crate::types::Vec2; crate::capacity::MAX_HORIZON],
    current: crate::types::Command,
    u_v: &mut [f32; crate::capacity::MAX_HORIZON],
    u_w: &mut [f32; crate::capacity::MAX_HORIZON],
) {
    use crate::math::clamp_finite;
    let l = &cfg.limits;
    let dt = cfg.dt();
    let (dv, dw) = (
        super::kernel::step_change(l.accel_v, dt),
        super::kernel::step_change(l.accel_omega, dt),
    );
    let (mut x, mut y, mut th) = (start.x, start.y, start.theta);
    let (mut pv, mut pw) = (current.v, current.omega);
    for t in 0..cfg.horizon.min(crate::capacity::MAX_HORIZON) {
        let g = goals[t];
        let (ex, ey) = (g.x - x, g.y - y);
        let e = crate::math::wrap_angle(libm::atan2f(ey, ex) - th);
        let d = libm::sqrtf(ex * ex + ey * ey);
        let w = clamp_finite(2.0 * e, pw - dw, pw + dw);
        let w = clamp_finite(w, l.omega_min, l.omega_max);
        let v = clamp_finite(d * libm::cosf(e) / dt, pv - dv, pv + dv);
        let v = clamp_finite(v, l.v_min, l.v_max);
        u_v[t] = v;
        u_w[t] = w;
        x += v * libm::cosf(th) * dt;
        y += v * libm::sinf(th) * dt;
        th = crate::math::wrap_angle(th + w * dt);
        pv = v;
        pw = w;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// τ 1 s at dt 0.1 s: each step weighs e^−0.1 of the one before, so ten steps (1 s
    /// ahead) weigh 1/e; τ 0, negative or not finite: no decay.
    #[test]
    fn keepout_decay_hand_values() {
        let r = keepout_decay_ratio(0.1, 1.0);
        assert!((r - 0.904_837_4).abs() < 1e-6, "{r}");
        let ten = (0..10).fold(1.0f32, |f, _| f * r);
        assert!((ten - core::f32::consts::E.recip()).abs() < 1e-5, "{ten}");
        assert!((keepout_decay_ratio(0.1, 2.0) - 0.951_229_4).abs() < 1e-6);
        for off in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(keepout_decay_ratio(0.1, off), 1.0, "{off}");
        }
    }

    /// Goals straight ahead 0.1 m apart: no turn, 1 m/s (0.1 m per 0.1 s step). A goal to
    /// the left: a left turn at 2·e. Far goals: v at its limit; an acceleration bound limits
    /// the first step's change from the current velocity.
    #[test]
    fn pursuit_seed_hand_values() {
        let mut cfg = crate::config::PlannerConfig::default();
        let mut goals = [crate::types::Vec2::new(0.0, 0.0); crate::capacity::MAX_HORIZON];
        for (k, g) in goals.iter_mut().enumerate() {
            *g = crate::types::Vec2::new(0.1 * (k + 1) as f32, 0.0);
        }
        let (mut v, mut w) = (
            [9.0; crate::capacity::MAX_HORIZON],
            [9.0; crate::capacity::MAX_HORIZON],
        );
        let start = crate::types::Pose2::new(0.0, 0.0, 0.0);
        let now = crate::types::Command::new(1.0, 0.0);
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        for t in 0..cfg.horizon {
            assert!(
                (v[t] - 1.0).abs() < 1e-4 && w[t].abs() < 1e-4,
                "{t}: {} {}",
                v[t],
                w[t]
            );
        }
        assert_eq!(v[cfg.horizon], 9.0, "beyond the horizon untouched");
        goals[0] = crate::types::Vec2::new(0.1, 0.1);
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        assert!(
            (w[0] - 2.0 * core::f32::consts::FRAC_PI_4).abs() < 1e-4,
            "{}",
            w[0]
        );
        // |g − p|·cos e / dt = √0.02 · cos(π/4) / 0.1 = 1 m/s
        assert!((v[0] - 1.0).abs() < 1e-4, "{}", v[0]);
        for g in goals.iter_mut() {
            *g = crate::types::Vec2::new(50.0, 0.0);
        }
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        assert_eq!(v[0], cfg.limits.v_max);
        cfg.limits.accel_v = 1.0;
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        assert!(
            (v[0] - 1.1).abs() < 1e-5 && (v[1] - 1.2).abs() < 1e-5,
            "{} {}",
            v[0],
            v[1]
        );
        // Nothing finite to aim at: as near zero as the bounds allow, not NaN.
        goals[0] = crate::types::Vec2::new(f32::NAN, 0.0);
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        assert_eq!((v[0], w[0]), (0.9, 0.0));
        cfg.limits.accel_v = 0.0;
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        assert_eq!((v[0], w[0]), (0.0, 0.0));
        let bad = crate::types::Pose2::new(f32::NAN, 0.0, f32::INFINITY);
        pursuit_seed(&cfg, bad, &goals, now, &mut v, &mut w);
        assert!(v.iter().chain(w.iter()).all(|x| x.is_finite()));
    }

    #[test]
    fn eq11_step_hand_values() {
        // Facing +y (c = 0, s = 1), 1 m/s for 0.1 s: y += 0.1; turning π/2 rad/s.
        let (x, y, c, s) =
            unicycle_step(1.0, 2.0, 0.0, 1.0, 1.0, core::f32::consts::FRAC_PI_2, 0.1);
        assert!((x - 1.0).abs() < 1e-6 && (y - 2.1).abs() < 1e-6);
        let th = libm::atan2f(s, c);
        assert!((th - (core::f32::consts::FRAC_PI_2 + 0.157_079_64)).abs() < 1e-5);
        assert!((c * c + s * s - 1.0).abs() < 1e-6);
    }

    #[test]
    fn eq13_to_15_hand_values() {
        assert_eq!(goal_cost(3.0, 4.0), 25.0);
        assert_eq!(encroachment(2.0, 1.44), 0.0);
        assert!((encroachment(0.44, 1.44) - 1.0).abs() < 1e-6);
        assert!((effort(3.0, 4.0) - 5.0).abs() < 1e-6);
        assert!(
            (control_cost(1.0, (1.0, 2.0), (0.5, 0.25), (0.5, 2.0)) - (0.25 + 1.0)).abs() < 1e-6
        );
    }
}
