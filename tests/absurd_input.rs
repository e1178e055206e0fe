//! The planner under absurd input: each test asserts what the planner does with it (the
//! status, the chosen point, the goal trajectory, the people kept, dropped and counted).
//! That the command is finite and within the limits whatever the input is the planner's
//! contract (`Planner::finish` clamps every command); tests/properties.rs checks it on
//! random input.

use adap_rpf::capacity::{MAP_SIDE, MAX_PEOPLE};
use adap_rpf::sample::Choice;
use adap_rpf::{
    Command, Instant, LocalMap, Observation, PersonObs, Planner, PlannerConfig, Pose2, Status, Vec2,
};

fn planner() -> Box<Planner> {
    Box::new(Planner::new(PlannerConfig::default()).unwrap())
}

fn obs<'a>(
    ms: i64,
    robot: Pose2,
    target: Option<u32>,
    people: &'a [PersonObs],
    map: Option<&'a LocalMap>,
) -> Observation<'a> {
    Observation {
        time: Instant::from_millis(ms),
        robot,
        target_id: target,
        people,
        map,
    }
}

/// The target's predicted position now (panics when the target is not tracked).
fn target_position(p: &Planner) -> Vec2 {
    let pr = p.predictions();
    pr[pr.target().expect("the target is tracked")].path[0]
}

/// No feasible candidate and no earlier point: the goal trajectory is the robot's own
/// position at every step (it holds its position).
fn assert_holds_position(p: &Planner, robot: Pose2) {
    let d = p.diagnostics();
    assert_eq!(d.point, None, "no point without a feasible candidate");
    assert!(d.steps > 0);
    for g in &d.goals[..d.steps] {
        assert_eq!(*g, robot.position(), "the goals hold the robot's position");
    }
}

#[test]
fn no_people_at_all() {
    let mut p = planner();
    for k in 0..5 {
        let out = p.update(&obs(k * 100, Pose2::default(), Some(1), &[], None));
        assert_eq!(out.status, Status::TargetLost);
        assert_eq!(out.command, Command::ZERO);
    }
}

#[test]
fn no_target_id() {
    let mut p = planner();
    let people = [PersonObs::new(1, 2.0, 0.0)];
    let out = p.update(&obs(0, Pose2::default(), None, &people, None));
    assert_eq!(out.status, Status::TargetLost);
    assert_eq!(out.command, Command::ZERO);
}

#[test]
fn capacity_exceeded_keeps_the_nearest_and_counts_the_rest() {
    let mut p = planner();
    let mut people: Vec<PersonObs> = (0..200)
        .map(|i| PersonObs::new(i + 10, 3.0 + (i % 20) as f32, (i / 20) as f32 - 5.0))
        .collect();
    people.push(PersonObs::new(1, 2.0, 0.0));
    for k in 0..5 {
        for q in people.iter_mut() {
            q.x += 0.1;
        }
        let out = p.update(&obs(k * 100, Pose2::default(), Some(1), &people, None));
        assert_ne!(out.status, Status::TargetLost, "the target is always kept");
        let d = p.diagnostics();
        assert_eq!(d.tracks.dropped_capacity, (201 - MAX_PEOPLE) as u32);
        assert_eq!(d.people, MAX_PEOPLE);
        // The kept are the nearest to the robot (at the origin): none dropped is nearer
        // than any kept (ties at the cut may go either way).
        let pr = p.predictions();
        let kept: Vec<u32> = pr.iter().map(|q| q.id).collect();
        assert!(kept.contains(&1), "the target is kept");
        let dist = |q: &PersonObs| (q.x * q.x + q.y * q.y).sqrt();
        let farthest_kept = people
            .iter()
            .filter(|q| kept.contains(&q.id))
            .map(dist)
            .fold(0.0, f32::max);
        let nearest_dropped = people
            .iter()
            .filter(|q| !kept.contains(&q.id))
            .map(dist)
            .fold(f32::INFINITY, f32::min);
        assert!(
            farthest_kept <= nearest_dropped,
            "kept up to {farthest_kept} m, dropped from {nearest_dropped} m"
        );
    }
}

#[test]
fn duplicated_ids_are_dropped_and_counted() {
    let mut p = planner();
    let people = [
        PersonObs::new(1, 2.0, 0.0),
        PersonObs::new(1, 9.0, 9.0),
        PersonObs::new(2, 3.0, 1.0),
        PersonObs::new(2, 3.0, 1.0),
    ];
    let out = p.update(&obs(0, Pose2::default(), Some(1), &people, None));
    assert_eq!(p.diagnostics().tracks.dropped_duplicate, 2);
    assert_eq!(p.diagnostics().people, 2);
    // The first of each id is kept: the target is the one at (2, 0), not (9, 9), and is
    // followed.
    assert_eq!(target_position(&p), Vec2::new(2.0, 0.0));
    assert_eq!(out.status, Status::Following);
}

#[test]
fn target_disappears_then_is_lost_after_the_age_limit() {
    let mut p = planner();
    for k in 0..10 {
        let people = [PersonObs::new(1, 2.0 + 0.1 * k as f32, 0.0)];
        p.update(&obs(k * 100, Pose2::default(), Some(1), &people, None));
    }
    // Unseen: followed along its prediction, then searched for until the search gives up
    // (occlusion.follow_prediction_ms + occlusion.search_ms), then lost.
    let o = p.config().occlusion;
    let give_up_ms = 900 + o.target_max_unseen().get() as i64;
    let out = p.update(&obs(1200, Pose2::default(), Some(1), &[], None));
    assert!(p.diagnostics().target_extrapolated);
    assert_ne!(out.status, Status::TargetLost);
    let out = p.update(&obs(give_up_ms - 100, Pose2::default(), Some(1), &[], None));
    assert_eq!(out.status, Status::Searching);
    let out = p.update(&obs(give_up_ms + 100, Pose2::default(), Some(1), &[], None));
    assert_eq!(out.status, Status::TargetLost);
    assert_eq!(out.command, Command::ZERO);
}

#[test]
fn target_standing_on_the_robot() {
    let mut p = planner();
    for k in 0..5 {
        let people = [PersonObs::new(1, 0.0, 0.0), PersonObs::new(2, 0.5, 0.5)];
        let out = p.update(&obs(k * 100, Pose2::default(), Some(1), &people, None));
        assert_eq!(
            out.status,
            Status::Holding,
            "a still target within reach: hold"
        );
        assert_eq!(out.command, Command::ZERO);
    }
}

/// The target walks at 1 m/s along +x from 0.5 m behind the robot, through it, to 0.4 m
/// ahead. Seen once (no speed yet) within reach: hold. Then it is followed: the point is in
/// the semi-annulus behind it, so behind the robot; while the target is still behind the
/// robot's centre (as the guard has it: moved on by the observation's age) MPPI would back
/// into them and the guard holds the robot (turning only); once it is level or ahead, the
/// robot backs away (out of the target's way) rather than
/// driving into the target.
#[test]
fn target_walking_through_the_robot() {
    let mut p = planner();
    let s = p.config().sample;
    for k in 0..10 {
        let people = [PersonObs::new(1, -0.5 + 0.1 * k as f32, 0.0)];
        let out = p.update(&obs(k * 100, Pose2::default(), Some(1), &people, None));
        if k == 0 {
            assert_eq!(out.status, Status::Holding, "first sighting, within reach");
            continue;
        }
        assert_eq!(out.status, Status::Following, "cycle {k}");
        let point = p.diagnostics().point.expect("a following point");
        let off = point - target_position(&p);
        assert!(
            off.norm() >= s.r_min - 1e-3 && off.norm() <= s.r_max + 1e-3 && off.x < 0.0,
            "cycle {k}: point {point:?} not behind the target in the semi-annulus"
        );
        assert!(point.x < 0.0, "cycle {k}: the point is behind the robot");
        // Where the guard has the target when the command acts: moved on at its 1 m/s by
        // the age of the observation (`guard.sensing_ms`).
        let tx = -0.5 + 0.1 * k as f32 + p.config().guard.sensing_ms.as_secs_f32();
        let x = -0.5 + 0.1 * k as f32;
        let r = p.config().guard.blind_radius;
        if x * x < r * r {
            // Over the sensor (the pose origin): the scan is blind, the guard holds the
            // robot.
            assert!(p.diagnostics().sensor_covered, "cycle {k}");
            assert_eq!(out.command, Command::ZERO, "cycle {k}: blind: {out:?}");
        } else if tx < -1e-3 {
            // Backing towards a target still behind the robot's centre, overlapping its
            // rear, would drive into them: the speed-and-separation guard refuses.
            assert_eq!(
                out.command.v, 0.0,
                "cycle {k}: no reversing into the target: {out:?}"
            );
        } else {
            assert!(out.command.v < 0.0, "cycle {k}: backs away: {out:?}");
        }
    }
}

/// A target 1.4·10⁶ m from the robot (the robot near the origin with the target far off,
/// then the robot far off with the target near the origin) is tracked where it is, not
/// dropped; every candidate's distance cost is beyond M, so none is feasible, and with no
/// earlier point the robot holds its position.
#[test]
fn people_a_million_metres_away() {
    let mut p = planner();
    let n = p.config().sample.candidates as u32;
    let check = |p: &Planner, status: Status, robot: Pose2, target: Vec2| {
        assert_eq!(status, Status::NoFeasibleCandidate);
        let d = p.diagnostics();
        assert_eq!(d.choice, Some(Choice::NoFeasible));
        assert_eq!(d.candidates_evaluated, n, "every candidate was evaluated");
        assert_eq!(d.tracks.dropped_invalid, 0, "far is not invalid");
        assert!((target_position(p) - target).norm() < 1.0);
        assert_holds_position(p, robot);
    };
    for k in 0..5 {
        let t = 0.1 * k as f32;
        let people = [
            PersonObs::new(1, 1e6 + t, -1e6),
            PersonObs::new(2, -1e6, 1e6 - t),
            PersonObs::new(3, 3.0, 0.0),
        ];
        let robot = Pose2::new(0.0, 0.0, 0.0);
        let out = p.update(&obs(k * 100, robot, Some(1), &people, None));
        check(&p, out.status, robot, Vec2::new(1e6 + t, -1e6));
        let people = [PersonObs::new(1, 2.0 + t, 0.0), PersonObs::new(2, 1e6, 1e6)];
        let robot = Pose2::new(1e6, -1e6, 1e3);
        let out = p.update(&obs(1000 + k * 100, robot, Some(1), &people, None));
        check(&p, out.status, robot, Vec2::new(2.0 + t, 0.0));
    }
}

#[test]
fn non_finite_values() {
    let mut p = planner();
    let people = [
        PersonObs::new(1, f32::NAN, 0.0),
        PersonObs::new(2, f32::INFINITY, 1.0),
    ];
    let out = p.update(&obs(0, Pose2::default(), Some(1), &people, None));
    assert_eq!(out.status, Status::TargetLost);
    assert_eq!(p.diagnostics().tracks.dropped_invalid, 2);
    let people = [PersonObs::new(1, 2.0, 0.0)];
    let out = p.update(&obs(
        100,
        Pose2::new(f32::NAN, 0.0, 0.0),
        Some(1),
        &people,
        None,
    ));
    assert_eq!(out.status, Status::InvalidInput);
    assert_eq!(out.command, Command::ZERO);
    let out = p.update(&obs(
        200,
        Pose2::new(0.0, 0.0, f32::INFINITY),
        Some(1),
        &people,
        None,
    ));
    assert_eq!(out.status, Status::InvalidInput);
}

/// Reported velocities that are not finite or absurdly fast (`predict.reported_velocity`
/// on): a NaN or infinite one is ignored and counted, the position kept and the velocity
/// estimated from the history instead; a 1000 m/s one, and one of 3e38 m/s per axis whose
/// square overflows, are clamped to the model's speed limit. The target is followed
/// throughout.
#[test]
fn non_finite_and_absurd_reported_velocities() {
    let mut p = planner();
    assert!(PlannerConfig::default().predict.reported_velocity);
    for k in 0..10 {
        let t = 0.1 * k as f32;
        let people = [
            PersonObs::new(1, 2.0 + t, 0.0).with_velocity(f32::NAN, 0.0),
            PersonObs::new(2, 4.0, 2.0 - t).with_velocity(0.0, f32::NEG_INFINITY),
            PersonObs::new(3, 5.0, -2.0).with_velocity(1000.0, 0.0),
            PersonObs::new(4, 5.0, 2.0).with_velocity(-3e38, 3e38),
        ];
        let out = p.update(&obs(
            k as i64 * 100,
            Pose2::default(),
            Some(1),
            &people,
            None,
        ));
        assert!(matches!(out.status, Status::Following), "{:?}", out.status);
    }
    assert_eq!(p.diagnostics().tracks.velocity_ignored, 2, "two a cycle");
    let total = p.tracks().stats();
    assert_eq!(total.velocity_ignored, 20);
    assert_eq!(total.dropped_invalid, 0, "their positions are kept");
    let pr = p.predictions();
    let v = |id: u32| pr.iter().find(|q| q.id == id).unwrap().velocity;
    assert!((v(1) - Vec2::new(1.0, 0.0)).norm() < 1e-3, "{:?}", v(1));
    assert!((v(2) - Vec2::new(0.0, -1.0)).norm() < 1e-3, "{:?}", v(2));
    assert!(v(3).norm() <= 5.0 + 1e-3 && v(3).x > 4.9, "{:?}", v(3));
    // A finite velocity whose square overflows is clamped too, in its direction.
    let w = v(4);
    assert!(
        (w.norm() - 5.0).abs() < 1e-3 && w.x < 0.0 && (w.x + w.y).abs() < 1e-3,
        "{w:?}"
    );
}

/// Time steps of 0, +100, −50, 0, +100 and −1000 ms: every step back is counted and resets
/// the track table (so the observation after it is accepted), an observation at the same
/// time as the last adds nothing (both people dropped as stale), and the target stays
/// followed throughout.
#[test]
fn zero_and_negative_time_steps() {
    let mut p = planner();
    let mut t = 1000;
    let (mut back, mut same) = (0u32, 0u32);
    let mut last: Option<i64> = None;
    for k in 0..30 {
        let people = [
            PersonObs::new(1, 2.0 + 0.1 * k as f32, 0.0),
            PersonObs::new(2, 4.0, 1.0),
        ];
        let out = p.update(&obs(t, Pose2::default(), Some(1), &people, None));
        let d = p.diagnostics();
        assert_eq!(out.status, Status::Following, "cycle {k} at {t} ms");
        if last == Some(t) {
            same += 1;
            assert_eq!((d.tracks.accepted, d.tracks.dropped_stale), (0, 2), "{k}");
        } else {
            back += u32::from(last.is_some_and(|l| t < l));
            assert_eq!((d.tracks.accepted, d.tracks.dropped_stale), (2, 0), "{k}");
        }
        assert_eq!(d.time_reversals, back, "every step back is counted");
        last = Some(t);
        t += [0, 100, -50, 0, 100, -1000][k % 6];
    }
    assert_eq!((back, same), (9, 10), "the schedule has both kinds of step");
    assert_eq!(p.tracks().stats().dropped_stale, 2 * same);
}

#[test]
fn every_candidate_infeasible() {
    // A fully occupied local map: no candidate survives the filter.
    let mut map = LocalMap::empty(-3.2, -3.2, 0.1);
    for r in 0..MAP_SIDE {
        for c in 0..MAP_SIDE {
            map.set(c, r, true);
        }
    }
    let mut p = planner();
    for k in 0..5 {
        let people = [PersonObs::new(1, 2.0 + 0.1 * k as f32, 0.0)];
        let out = p.update(&obs(
            k * 100,
            Pose2::default(),
            Some(1),
            &people,
            Some(&map),
        ));
        assert_eq!(out.status, Status::NoFeasibleCandidate);
        assert_eq!(p.diagnostics().choice, Some(Choice::NoFeasible));
        assert_holds_position(&p, Pose2::default());
    }
}

/// The target inside a dense ring of pedestrians 1.5 m around it, as many as the table
/// holds (MAX_PEOPLE in all): every one is kept, the target is followed to a feasible
/// point, and the optimal rollout keeps the collision radius from every pedestrian.
#[test]
fn surrounded_by_pedestrians_on_every_candidate() {
    let mut p = planner();
    let cfg = *p.config();
    for k in 0..5 {
        let mut people = vec![PersonObs::new(1, 3.0, 0.0)];
        for i in 0..(MAX_PEOPLE as u32 - 1) {
            let a = i as f32 * 0.2;
            people.push(PersonObs::new(10 + i, 3.0 + 1.5 * a.cos(), 1.5 * a.sin()));
        }
        let out = p.update(&obs(k * 100, Pose2::default(), Some(1), &people, None));
        assert_eq!(out.status, Status::Following, "cycle {k}");
        let d = p.diagnostics();
        assert_eq!((d.people, d.tracks.dropped_capacity), (MAX_PEOPLE, 0));
        assert!(
            d.point.is_some() && d.total < cfg.sample.big_m,
            "{:?}",
            d.choice
        );
        let rollout = p.mppi().optimal();
        let clearance = people[1..]
            .iter()
            .flat_map(|q| {
                rollout
                    .iter()
                    .map(move |s| (s.position() - q.position()).norm())
            })
            .fold(f32::INFINITY, f32::min);
        assert!(
            clearance > cfg.mppi.collision_radius,
            "cycle {k}: the optimal rollout comes {clearance} m from a pedestrian"
        );
    }
}
