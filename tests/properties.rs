//! Property tests of the planning core.

mod common;

use adap_rpf::sample::cost::{iou, project_cylinder};
use adap_rpf::{Instant, Observation, PersonObs, Planner, PlannerConfig, Pose2, Status, Vec2};
use proptest::prelude::*;

/// Feeds a target walking with velocity (vx, vy) from `p0` for `n` cycles; returns the planner.
fn walk(
    cfg: PlannerConfig,
    p0: (f32, f32),
    v: (f32, f32),
    robot: Pose2,
    extra: &[PersonObs],
    n: i64,
) -> Box<Planner> {
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let mut people = vec![PersonObs::new(1, 0.0, 0.0)];
    people.extend_from_slice(extra);
    for k in 0..n {
        let t = 0.1 * k as f32;
        people[0] = PersonObs::new(1, p0.0 + v.0 * t, p0.1 + v.1 * t);
        let obs = Observation {
            time: Instant::from_millis(k * 100),
            robot,
            target_id: Some(1),
            people: &people,
            map: None,
        };
        p.update(&obs);
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn candidates_lie_in_the_rear_semi_annulus(
        x in -20.0f32..20.0, y in -20.0f32..20.0,
        heading in -3.1f32..3.1, speed in 0.3f32..1.8,
        rx in -5.0f32..5.0, ry in -5.0f32..5.0,
    ) {
        let cfg = PlannerConfig::default();
        let v = (speed * heading.cos(), speed * heading.sin());
        let p = walk(cfg, (x, y), v, Pose2::new(x + rx, y + ry, 0.0), &[], 3);
        let s = p.sampler();
        prop_assert!(!s.candidates().is_empty());
        let target = p.predictions()[p.predictions().target().unwrap()].path[0];
        let dir = Vec2::new(heading.cos(), heading.sin());
        for c in s.candidates() {
            let off = c.pos - target;
            let r = off.norm();
            prop_assert!(r >= cfg.sample.r_min - 1e-3 && r <= cfg.sample.r_max + 1e-3, "r = {}", r);
            prop_assert!(off.dot(&dir) <= 1e-3 * r.max(1.0), "candidate ahead of the target: {:?}", off);
        }
    }

    #[test]
    fn iou_is_symmetric_and_bounded(
        cx in -5.0f32..5.0, cy in -5.0f32..5.0,
        ax in -8.0f32..8.0, ay in -8.0f32..8.0,
        bx in -8.0f32..8.0, by in -8.0f32..8.0,
        r in 0.1f32..0.8, h in 0.5f32..2.2, cam in 0.0f32..2.0,
    ) {
        let c = Vec2::new(cx, cy);
        let a = project_cylinder(c, cam, Vec2::new(ax, ay), r, h);
        let b = project_cylinder(c, cam, Vec2::new(bx, by), r, h);
        let ab = iou(&a, &b);
        let ba = iou(&b, &a);
        prop_assert!((0.0..=1.0).contains(&ab));
        prop_assert!((ab - ba).abs() < 1e-5, "{} vs {}", ab, ba);
        prop_assert!((iou(&a, &a) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn commands_are_always_finite_and_within_bounds(
        seed in 0u64..1000,
        people in proptest::collection::vec((0u32..40, -1e6f32..1e6, -30.0f32..30.0), 0..60),
        rx in -1e3f32..1e3, rth in -100.0f32..100.0,
        dt_ms in -200i64..400, target in proptest::option::of(0u32..40),
    ) {
        let mut cfg = PlannerConfig::default();
        cfg.mppi.seed = seed;
        cfg.mppi.samples = 128;
        let l = cfg.limits;
        let mut p = Box::new(Planner::new(cfg).unwrap());
        let mut obs_people: Vec<PersonObs> = people.iter().map(|&(id, x, y)| PersonObs::new(id, x * 1e-6 * rx.abs().max(1.0), y)).collect();
        let mut t = 0i64;
        for k in 0..6 {
            for o in obs_people.iter_mut() {
                o.y += 0.1;
            }
            let obs = Observation {
                time: Instant::from_millis(t),
                robot: Pose2::new(rx, 0.5 * k as f32, rth),
                target_id: target,
                people: &obs_people,
                map: None,
            };
            let out = p.update(&obs);
            prop_assert!(out.command.v.is_finite() && out.command.omega.is_finite());
            prop_assert!(out.command.v >= l.v_min && out.command.v <= l.v_max);
            prop_assert!(out.command.omega >= l.omega_min && out.command.omega <= l.omega_max);
            t += dt_ms;
        }
    }
}

/// A pedestrian standing on the goal trajectory: the optimal rollout keeps clear of them,
/// while without the pedestrian the same rollout runs through that spot.
#[test]
fn pedestrian_on_the_goal_trajectory_is_avoided() {
    let cfg = PlannerConfig::default();
    let clearance = |p: &Planner, q: Vec2| {
        p.mppi()
            .optimal()
            .iter()
            .map(|s| (Vec2::new(s.x, s.y) - q).norm())
            .fold(f32::MAX, f32::min)
    };
    // Target walks +x at 1 m/s from (3, 0); the robot is at the origin facing +x.
    let start = Pose2::new(0.0, 0.0, 0.0);
    let free = walk(cfg, (3.0, 0.0), (1.0, 0.0), start, &[], 10);
    // The goal point the free optimal rollout passes closest to.
    let d = free.diagnostics();
    let q = d.goals[..d.steps]
        .iter()
        .copied()
        .min_by(|a, b| clearance(&free, *a).total_cmp(&clearance(&free, *b)))
        .unwrap();
    let without = clearance(&free, q);
    let ped = [PersonObs::new(2, q.x, q.y)];
    let blocked = walk(cfg, (3.0, 0.0), (1.0, 0.0), start, &ped, 10);
    let with = clearance(&blocked, q);
    println!("optimal rollout's closest approach to the spot: {without:.2} m free, {with:.2} m with a pedestrian there");
    assert!(
        without < 0.6,
        "the free rollout should pass the spot ({without})"
    );
    assert!(
        with > without + 0.3,
        "the rollout must keep clear ({with} vs {without})"
    );
    assert!(with > 0.75, "no contact: centre distance {with} m");
}

/// Same inputs and seed → bit-identical output, cycle after cycle.
#[test]
fn same_inputs_and_seed_give_bit_identical_output() {
    let run = || {
        let mut p = Box::new(Planner::new(PlannerConfig::default()).unwrap());
        let mut out = Vec::new();
        for k in 0..60i64 {
            let t = 0.1 * k as f32;
            let people = [
                PersonObs::new(1, 2.0 + t, 0.3 * t),
                PersonObs::new(2, 5.0 - 0.5 * t, 1.0),
                PersonObs::new(3, 4.0, -2.0 + 0.4 * t),
            ];
            let obs = Observation {
                time: Instant::from_millis(k * 100),
                robot: Pose2::new(0.8 * t, 0.2 * t, 0.1),
                target_id: Some(1),
                people: &people,
                map: None,
            };
            let o = p.update(&obs);
            out.push((o.command.v.to_bits(), o.command.omega.to_bits(), o.status));
        }
        out
    };
    let a = run();
    assert_eq!(a, run());
    assert!(a.iter().any(|&(v, _, s)| v != 0 && s == Status::Following));
}

/// A different seed gives different (but still valid) commands: the noise is really used.
#[test]
fn seed_changes_the_noise() {
    let mut c1 = PlannerConfig::default();
    let mut c2 = c1;
    c1.mppi.seed = 1;
    c2.mppi.seed = 2;
    let a = walk(c1, (3.0, 0.0), (1.0, 0.0), Pose2::default(), &[], 5);
    let b = walk(c2, (3.0, 0.0), (1.0, 0.0), Pose2::default(), &[], 5);
    assert_ne!(a.mppi().nominal_v(), b.mppi().nominal_v());
}

/// With an acceleration bound configured, consecutive MPPI outputs never change by more
/// than accel·dt (the rollouts model the bound, and the output is a convex combination of
/// bounded first controls).
#[test]
fn acceleration_bound_holds_between_cycles() {
    let mut cfg = PlannerConfig::default();
    cfg.limits.accel_v = 2.0;
    cfg.limits.accel_omega = std::f32::consts::PI;
    cfg.limits.omega_max = 1.5;
    cfg.limits.omega_min = -1.5;
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let mut crowd = common::Crowd::new(10, 4);
    let mut prev: Option<adap_rpf::Command> = None;
    let (mut checked, mut max_dv, mut max_dw) = (0, 0.0f32, 0.0f32);
    for _ in 0..300 {
        let out = p.update(&crowd.observation());
        if out.status == Status::Following {
            if let Some(q) = prev {
                max_dv = max_dv.max((out.command.v - q.v).abs());
                max_dw = max_dw.max((out.command.omega - q.omega).abs());
                checked += 1;
            }
            prev = Some(out.command);
        } else {
            prev = None;
        }
        crowd.advance(out.command);
    }
    println!(
        "{checked} transitions: max |dv| {max_dv:.3} m/s, max |dw| {max_dw:.3} rad/s per step"
    );
    assert!(checked > 200);
    assert!(max_dv <= 0.2 + 1e-4, "{max_dv}");
    assert!(max_dw <= std::f32::consts::PI * 0.1 + 1e-4, "{max_dw}");
}

/// The collision keep-out and the footprint offset push the optimal rollout farther from a
/// pedestrian standing on the path than the encroachment term alone.
#[test]
fn collision_keepout_adds_clearance() {
    let mut base = PlannerConfig::paper();
    base.mppi.collision_radius = 0.0;
    let mut strong = base;
    strong.mppi.collision_radius = 0.9;
    strong.mppi.w_collision = 1000.0;
    strong.mppi.body_offset = 0.25;
    let spot = Vec2::new(4.0, 0.0);
    let run = |cfg: PlannerConfig| {
        let p = walk(
            cfg,
            (3.0, 0.0),
            (1.0, 0.0),
            Pose2::default(),
            &[PersonObs::new(2, spot.x, spot.y)],
            10,
        );
        p.mppi()
            .optimal()
            .iter()
            .map(|s| (Vec2::new(s.x, s.y) - spot).norm())
            .fold(f32::MAX, f32::min)
    };
    let (a, b) = (run(base), run(strong));
    println!("closest approach: {a:.2} m encroachment only, {b:.2} m with the collision keep-out");
    assert!(b >= a, "{b} < {a}");
    assert!(b > 0.9, "{b}");
}
