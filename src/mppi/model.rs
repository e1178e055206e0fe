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

/// One pedestrian's line-of-sight term (not in the paper): with `a` = target − robot and
/// `b` = pedestrian − robot (the robot at its pose origin, where the sensor is), the
/// pedestrian stands between the two when the projection s = a·b / |a|² lies in (0, 1),
/// and then costs max(0, r² − d⊥²) with d⊥² = |b|² − s·(a·b) their squared distance from
/// the sight line; `r2` = r². Zero otherwise, for a target within 1 mm of the robot, and
/// for non-finite input.
#[inline(always)]
pub fn sight_cost(a: (f32, f32), b: (f32, f32), r2: f32) -> f32 {
    let aa = a.0 * a.0 + a.1 * a.1;
    let ab = a.0 * b.0 + a.1 * b.1;
    // Branch-free in the kernel's lanes: s outside (0, 1) selects zero; a target within
    // 1 mm of the robot gives s = 2 (a select, not a branch).
    let s = if aa > 1e-6 { ab / aa } else { 2.0 };
    let d2 = b.0 * b.0 + b.1 * b.1 - s * ab;
    let between = if s > 0.0 && s < 1.0 { 1.0 } else { 0.0 };
    between * fast_max(r2 - d2, 0.0)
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
    // With nobody to steer round, the detour seed is exactly this rule.
    detour_seed(cfg, start, goals, current, &[], 0.0, u_v, u_w);
}

/// How far ahead [`detour_seed`] probes a heading, m (about half a second at walking pace).
pub const DETOUR_LOOK_M: f32 = 0.6;

/// How many steps later than the next the people are taken for the far probe of
/// [`detour_seed`] (0.3 s at 0.1 s steps: where they are when the robot gets there).
pub const DETOUR_AHEAD_STEPS: usize = 3;

/// [`detour_seed`] turns its aim in steps of π / this, up to π (straight back).
pub const DETOUR_TURNS: usize = 8;

/// How many times [`detour_seed`] halves a step's speed that would enter a keep-out before
/// it takes the slowest speed the bounds allow.
pub const DETOUR_SLOWDOWNS: usize = 3;

/// The seeds of MPPI's restart group with `mppi.restart_seed = "detour"` (not in the paper;
/// the idea of sampling around a simple controller's plan as in biased MPPI, Trevisan and
/// Alonso-Mora 2024): [`pursuit_seed`]'s rule, but each step aims at g_k turned toward `side`
/// (+1 left, −1 right) by the smallest multiple of π/[`DETOUR_TURNS`] whose heading is clear:
/// the footprint centre ([`crate::config::MppiConfig::body_offset`] ahead of the pose, the
/// robot facing that way) [`DETOUR_LOOK_M`] ahead (also past a nearer g_k) is outside every
/// keep-out's radius around its centre [`DETOUR_AHEAD_STEPS`] steps later, and half that far
/// ahead outside it at the next step. Where no heading up to π is clear it brakes (v toward
/// 0) and turns toward g_k. A step that would itself bring the footprint centre into a
/// keep-out, closer than it is, is slowed ([`DETOUR_SLOWDOWNS`] halvings, then the slowest
/// the bounds allow). Where no keep-out is within reach of the probes it is the pursuit
/// seed, bit for bit (with no keep-outs it is how [`pursuit_seed`] is computed); round a
/// person it passes on its side, so the restart need not refine the way round the warm start
/// once took (docs/benchmark.md). In close following the target's own keep-clear zone, within
/// [`DETOUR_LOOK_M`] of a goal 1.5 m behind the target, turns it aside by 22.5° or more.
/// Keep-outs of zero weight are ignored. Never panics (NaN goals or poses give the values
/// nearest 0 the bounds allow).
#[allow(clippy::too_many_arguments)]
pub fn detour_seed(
    cfg: &crate::config::PlannerConfig,
    start: crate::types::Pose2,
    goals: &[crate::types::Vec2; crate::capacity::MAX_HORIZON],
    current: crate::types::Command,
    keepouts: &[super::KeepOut<'_>],
    side: f32,
    u_v: &mut [f32; crate::capacity::MAX_HORIZON],
    u_w: &mut [f32; crate::capacity::MAX_HORIZON],
) {
    use crate::math::clamp_finite;
    let l = &cfg.limits;
    let dt = cfg.dt();
    let steps = cfg.horizon.min(crate::capacity::MAX_HORIZON);
    let b = cfg.mppi.body_offset;
    let (dv, dw) = (
        super::kernel::step_change(l.accel_v, dt),
        super::kernel::step_change(l.accel_omega, dt),
    );
    let turn = core::f32::consts::PI / DETOUR_TURNS as f32;
    let (mut x, mut y, mut th) = (start.x, start.y, start.theta);
    let (mut pv, mut pw) = (current.v, current.omega);
    for t in 0..steps {
        let g = goals[t];
        let (ex, ey) = (g.x - x, g.y - y);
        let toward = libm::atan2f(ey, ex);
        let d = libm::sqrtf(ex * ex + ey * ey);
        let far = (t + 1 + DETOUR_AHEAD_STEPS).min(steps);
        // The full reach even past a near goal (capping it at the goal was measured and
        // was worse, docs/benchmark.md).
        let look = DETOUR_LOOK_M;
        let clear = |a: f32| {
            let (c, s) = (libm::cosf(a), libm::sinf(a));
            let probe = |reach: f32| crate::types::Vec2::new(x + reach * c, y + reach * s);
            let (p_far, p_near) = (probe(look + b), probe(0.5 * look + b));
            keepouts.iter().filter(|k| k.weight > 0.0).all(|k| {
                let r2 = k.radius * k.radius;
                (p_far - k.path[far]).norm_squared() >= r2
                    && (p_near - k.path[t + 1]).norm_squared() >= r2
            })
        };
        let aim = core::iter::once(toward)
            .chain((1..=DETOUR_TURNS).map(|i| toward + side * i as f32 * turn))
            .find(|&a| clear(a));
        let e = crate::math::wrap_angle(aim.unwrap_or(toward) - th);
        let w = clamp_finite(2.0 * e, pw - dw, pw + dw);
        let w = clamp_finite(w, l.omega_min, l.omega_max);
        let want = match aim {
            Some(_) => d * libm::cosf(e) / dt,
            None => 0.0,
        };
        // Within the acceleration bound, then the velocity limits.
        let bound = |v: f32| clamp_finite(clamp_finite(v, pv - dv, pv + dv), l.v_min, l.v_max);
        let mut v = bound(want);
        // The heading lags the aim: slow down while the step itself would enter someone's
        // keep-out (halving, then the slowest the bounds allow).
        let (c, s) = (libm::cosf(th), libm::sinf(th));
        let centre = |v: f32| crate::types::Vec2::new(x + (v * dt + b) * c, y + (v * dt + b) * s);
        let here = centre(0.0);
        let enters = |v: f32| {
            let p = centre(v);
            keepouts.iter().filter(|k| k.weight > 0.0).any(|k| {
                let (q, r2) = (k.path[t + 1], k.radius * k.radius);
                (p - q).norm_squared() < r2 && (p - q).norm_squared() < (here - q).norm_squared()
            })
        };
        for _ in 0..DETOUR_SLOWDOWNS {
            if !enters(v) {
                break;
            }
            v = bound(0.5 * v);
        }
        if enters(v) {
            v = bound(0.0);
        }
        u_v[t] = v;
        u_w[t] = w;
        x += v * c * dt;
        y += v * s * dt;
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
    fn sight_cost_hand_values() {
        // Target 4 m ahead; a person 1 m ahead, 0.3 m off the line: 0.64 − 0.09.
        let c = sight_cost((4.0, 0.0), (1.0, 0.3), 0.64);
        assert!((c - 0.55).abs() < 1e-6, "{c}");
        // On the line: the full r².
        assert!((sight_cost((4.0, 0.0), (2.0, 0.0), 0.64) - 0.64).abs() < 1e-6);
        // Beyond the target, behind the robot, or farther than r from the line: nothing.
        assert_eq!(sight_cost((4.0, 0.0), (4.5, 0.1), 0.64), 0.0);
        assert_eq!(sight_cost((4.0, 0.0), (-0.5, 0.1), 0.64), 0.0);
        assert_eq!(sight_cost((4.0, 0.0), (2.0, 0.9), 0.64), 0.0);
        // Rotated: the same as the first.
        let (c2, s2) = (0.6f32, 0.8f32);
        let rot = |x: f32, y: f32| (c2 * x - s2 * y, s2 * x + c2 * y);
        let r = sight_cost(rot(4.0, 0.0), rot(1.0, 0.3), 0.64);
        assert!((r - 0.55).abs() < 1e-5, "{r}");
        // A target on the robot or within 1 mm of it, or non-finite input: zero.
        assert_eq!(sight_cost((0.0, 0.0), (1.0, 0.0), 0.64), 0.0);
        assert_eq!(sight_cost((0.0005, 0.0), (0.0001, 0.0), 0.64), 0.0);
        assert_eq!(sight_cost((f32::NAN, 0.0), (1.0, 0.0), 0.64), 0.0);
        assert_eq!(sight_cost((4.0, 0.0), (f32::INFINITY, 0.0), 0.64), 0.0);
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

    /// A standing person's two keep-outs (the planner's radii and weights) and a zero-weight
    /// one that must be ignored, along `path`.
    fn standing<'a>(
        cfg: &crate::config::PlannerConfig,
        path: &'a [crate::types::Vec2; crate::capacity::MAX_HORIZON + 1],
    ) -> [super::super::KeepOut<'a>; 3] {
        use crate::critic::MppiCritic;
        let ko = |radius, weight, critic| super::super::KeepOut {
            path,
            radius,
            weight,
            critic,
        };
        [
            ko(cfg.mppi.d_safe, cfg.mppi.w_enc, MppiCritic::Encroachment),
            ko(
                cfg.mppi.collision_radius,
                cfg.mppi.w_collision,
                MppiCritic::Collision,
            ),
            ko(5.0, 0.0, MppiCritic::Encroachment),
        ]
    }

    /// The seed's controls rolled out from `start` (the model of [`detour_seed`]).
    fn roll(
        start: crate::types::Pose2,
        v: &[f32; crate::capacity::MAX_HORIZON],
        w: &[f32; crate::capacity::MAX_HORIZON],
        steps: usize,
    ) -> [crate::types::Vec2; crate::capacity::MAX_HORIZON] {
        let mut out = [crate::types::Vec2::new(0.0, 0.0); crate::capacity::MAX_HORIZON];
        let (mut x, mut y, mut th) = (start.x, start.y, start.theta);
        for t in 0..steps {
            x += v[t] * libm::cosf(th) * 0.1;
            y += v[t] * libm::sinf(th) * 0.1;
            th += w[t] * 0.1;
            out[t] = crate::types::Vec2::new(x, y);
        }
        out
    }

    /// Where nobody is in the way (nobody, someone far off, or a keep-out of weight zero on
    /// the line) both detour seeds are the pursuit seed, bit for bit.
    #[test]
    fn detour_seeds_are_the_pursuit_seed_where_the_way_is_clear() {
        let cfg = crate::config::PlannerConfig::default();
        let goals = core::array::from_fn(|k| crate::types::Vec2::new(0.5 + 0.12 * k as f32, 0.2));
        let start = crate::types::Pose2::new(0.0, 0.0, 0.3);
        let now = crate::types::Command::new(0.8, 0.1);
        let (mut pv, mut pw) = (
            [9.0; crate::capacity::MAX_HORIZON],
            [9.0; crate::capacity::MAX_HORIZON],
        );
        pursuit_seed(&cfg, start, &goals, now, &mut pv, &mut pw);
        let far = [crate::types::Vec2::new(-20.0, 30.0); crate::capacity::MAX_HORIZON + 1];
        let near = [crate::types::Vec2::new(1.0, 0.2); crate::capacity::MAX_HORIZON + 1];
        let far_ko = standing(&cfg, &far);
        let near_ko = standing(&cfg, &near);
        for keepouts in [&[][..], &far_ko[..], &near_ko[2..]] {
            for side in [1.0, -1.0] {
                let (mut v, mut w) = (
                    [9.0; crate::capacity::MAX_HORIZON],
                    [9.0; crate::capacity::MAX_HORIZON],
                );
                detour_seed(&cfg, start, &goals, now, keepouts, side, &mut v, &mut w);
                assert_eq!(
                    (v, w),
                    (pv, pw),
                    "side {side}, {} keep-outs",
                    keepouts.len()
                );
            }
        }
    }

    /// Someone standing on the line to a goal 3 m ahead: the left seed passes them on the
    /// left, the right seed on the right, both outside the collision keep-out, and both
    /// end nearer the goal (the pursuit seed runs into them).
    #[test]
    fn detour_seeds_pass_a_standing_person_on_their_side() {
        let cfg = crate::config::PlannerConfig::default();
        let goals = [crate::types::Vec2::new(3.0, 0.0); crate::capacity::MAX_HORIZON];
        let start = crate::types::Pose2::new(0.0, 0.0, 0.0);
        let now = crate::types::Command::new(0.5, 0.0);
        let person = crate::types::Vec2::new(1.2, 0.0);
        let path = [person; crate::capacity::MAX_HORIZON + 1];
        let keepouts = standing(&cfg, &path);
        let (mut v, mut w) = (
            [0.0; crate::capacity::MAX_HORIZON],
            [0.0; crate::capacity::MAX_HORIZON],
        );
        pursuit_seed(&cfg, start, &goals, now, &mut v, &mut w);
        let straight = roll(start, &v, &w, cfg.horizon);
        let closest = |p: &[crate::types::Vec2]| {
            p.iter()
                .map(|q| (q - person).norm())
                .fold(f32::INFINITY, f32::min)
        };
        assert!(
            closest(&straight[..cfg.horizon]) < 0.1,
            "the pursuit seed runs into them"
        );
        for side in [1.0f32, -1.0] {
            detour_seed(&cfg, start, &goals, now, &keepouts, side, &mut v, &mut w);
            let p = roll(start, &v, &w, cfg.horizon);
            let p = &p[..cfg.horizon];
            let passing = p.iter().filter(|q| (q.x - person.x).abs() < 0.3);
            assert!(
                passing.clone().count() > 0,
                "side {side}: never level with them"
            );
            assert!(
                passing.clone().all(|q| q.y * side > 0.5),
                "side {side}: {p:?}"
            );
            let c = closest(p);
            println!("side {side}: closest {c:.2} m, end {:?}", p[p.len() - 1]);
            assert!(c > cfg.mppi.d_safe - 0.05, "side {side}: {c}");
            let end = p[p.len() - 1];
            assert!(
                (goals[0] - end).norm() < (goals[0] - start.position()).norm() - 0.5,
                "side {side}: no nearer the goal"
            );
        }
    }

    /// Boxed in (people all round, 0.5 m away): no heading is clear, so the seed brakes and
    /// turns toward the goal; NaN goals or poses give finite controls.
    #[test]
    fn a_boxed_in_detour_seed_brakes_and_bad_input_gives_finite_controls() {
        let mut cfg = crate::config::PlannerConfig::default();
        let goals = [crate::types::Vec2::new(3.0, 1.0); crate::capacity::MAX_HORIZON];
        let start = crate::types::Pose2::new(0.0, 0.0, 0.0);
        let now = crate::types::Command::new(0.4, 0.0);
        let ring: [[crate::types::Vec2; crate::capacity::MAX_HORIZON + 1]; 12] =
            core::array::from_fn(|i| {
                let a = i as f32 * core::f32::consts::PI / 6.0;
                [crate::types::Vec2::new(0.5 * libm::cosf(a), 0.5 * libm::sinf(a));
                    crate::capacity::MAX_HORIZON + 1]
            });
        let keepouts: std::vec::Vec<_> = ring.iter().flat_map(|p| standing(&cfg, p)).collect();
        let (mut v, mut w) = (
            [9.0; crate::capacity::MAX_HORIZON],
            [9.0; crate::capacity::MAX_HORIZON],
        );
        for side in [1.0, -1.0] {
            detour_seed(&cfg, start, &goals, now, &keepouts, side, &mut v, &mut w);
            assert!(v[..cfg.horizon].iter().all(|&x| x == 0.0), "{v:?}");
            assert!(w[0] > 0.0, "turns toward the goal: {}", w[0]);
        }
        cfg.limits.accel_v = 1.0;
        detour_seed(&cfg, start, &goals, now, &keepouts, 1.0, &mut v, &mut w);
        assert!(
            (v[0] - 0.3).abs() < 1e-5,
            "braking within the bound: {}",
            v[0]
        );
        let nan_goals = [crate::types::Vec2::new(f32::NAN, 0.0); crate::capacity::MAX_HORIZON];
        let bad = crate::types::Pose2::new(f32::NAN, 0.0, f32::INFINITY);
        for (pose, g) in [(start, &nan_goals), (bad, &goals), (bad, &nan_goals)] {
            detour_seed(&cfg, pose, g, now, &keepouts, -1.0, &mut v, &mut w);
            assert!(v.iter().chain(w.iter()).all(|x| x.is_finite()));
        }
    }
}
