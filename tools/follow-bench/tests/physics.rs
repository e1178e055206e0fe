//! Physics tests of the world simulator.

use follow_bench::geom::V2;
use follow_bench::scenario::{Human, Kind, Scenario};
use follow_bench::sim::{
    lidar, target_visible, waypoints, Raster, Robot, VisibilityRule, World, BEAMS, LIDAR_RANGE,
};

fn robot(x: f64, y: f64, theta: f64) -> Robot {
    Robot {
        x,
        y,
        theta,
        v: 0.0,
        omega: 0.0,
    }
}

#[test]
fn target_waypoints_of_the_default_scenario() {
    let w = waypoints(V2::new(8.0, 15.0), V2::new(28.0, 15.0));
    assert_eq!(w.len(), 21, "{w:?}");
    for (i, p) in w.iter().enumerate() {
        let x = 8.1 + i as f64;
        assert!(
            (p.x - x).abs() < 1e-9 && (p.y - 15.1).abs() < 1e-9,
            "waypoint {i}: {p:?}, expected ({x}, 15.1)"
        );
    }
}

#[test]
fn diagonal_waypoints_are_five_cells_apart_and_end_at_the_goal() {
    let w = waypoints(V2::new(10.0, 10.0), V2::new(14.0, 13.0));
    let last = w.last().unwrap();
    assert!((last.x - 14.1).abs() < 1e-9 && (last.y - 13.1).abs() < 1e-9);
    for p in &w[..w.len() - 1].windows(2).collect::<Vec<_>>() {
        let d = (p[1] - p[0]).norm();
        // Five 8-connected moves: between 1 m (straight) and 1.414 m (diagonal).
        assert!((0.99..=1.42).contains(&d), "{d}");
    }
}

fn pair_world(a: (V2, V2), b: (V2, V2)) -> World {
    let sc = Scenario {
        name: "pair".into(),
        kind: Kind::Crowd,
        // Robot parked far away in a corner.
        robot: (1.0, 1.0, 0.0),
        target_start: a.0,
        target_goal: a.1,
        humans: vec![Human {
            start: b.0,
            goal: b.1,
        }],
    };
    World::new(&sc)
}

#[test]
fn two_agents_head_on_avoid_each_other_reciprocally() {
    // Target (agent 0) and one pedestrian walk straight at each other along y = 15.1.
    // The slight offset breaks the symmetry the way a real crossing does.
    let mut w = pair_world(
        (V2::new(10.0, 15.05), V2::new(24.0, 15.0)),
        (V2::new(20.0, 15.15), V2::new(6.0, 15.0)),
    );
    let mut min_d = f64::INFINITY;
    let mut max_dev = [0.0f64; 2];
    for _ in 0..120 {
        w.step(0.0, 0.0);
        let (a, b) = (w.people[0].pos, w.people[1].pos);
        min_d = min_d.min(a.dist(b));
        max_dev[0] = max_dev[0].max((a.y - 15.1).abs());
        max_dev[1] = max_dev[1].max((b.y - 15.1).abs());
    }
    assert!(min_d > 0.6, "the discs touched: {min_d}");
    // Both deviate (reciprocal), by similar amounts (half responsibility each).
    assert!(max_dev[0] > 0.2 && max_dev[1] > 0.2, "{max_dev:?}");
    let ratio = max_dev[0] / max_dev[1];
    assert!((0.6..1.6).contains(&ratio), "not reciprocal: {max_dev:?}");
    // And they get past each other.
    assert!(w.people[0].pos.x > 18.0 && w.people[1].pos.x < 12.0);
}

#[test]
fn pedestrians_avoid_the_robot_but_the_target_does_not() {
    // A stationary robot at (15, 15) facing +x; an agent walks at it from the front.
    let mut sc = Scenario {
        name: "robot".into(),
        kind: Kind::Crowd,
        robot: (15.0, 15.0, 0.0),
        target_start: V2::new(20.0, 15.0),
        target_goal: V2::new(4.0, 15.0),
        humans: vec![Human {
            start: V2::new(20.0, 25.0),
            goal: V2::new(20.0, 28.0),
        }],
    };
    let mut w = World::new(&sc);
    let mut target_hit = false;
    for _ in 0..80 {
        w.step(0.0, 0.0);
        target_hit |= w.robot_collides();
    }
    assert!(target_hit, "the target ignores the robot and walks into it");
    // The same walk by a pedestrian: it goes around (ORCA with the robot as a neighbour).
    sc.humans = vec![Human {
        start: V2::new(20.0, 15.0),
        goal: V2::new(4.0, 15.0),
    }];
    sc.target_start = V2::new(20.0, 25.0);
    sc.target_goal = V2::new(20.0, 28.0);
    let mut w = World::new(&sc);
    let mut min_d = f64::INFINITY;
    for _ in 0..80 {
        w.step(0.0, 0.0);
        min_d = min_d.min(w.people[1].pos.dist(V2::new(15.0, 15.0)));
    }
    assert!(
        min_d > 0.8,
        "pedestrian came within {min_d} of the robot's origin"
    );
    assert!(
        w.people[1].pos.x < 13.0,
        "pedestrian got stuck at {:?}",
        w.people[1].pos
    );
}

#[test]
fn lidar_ranges_on_a_crafted_layout() {
    let r = robot(10.0, 10.0, 0.0);
    // Beam 0 and 199 point backwards (±π), beam ~99.5 forwards.
    let people = [
        V2::new(13.0, 10.0),
        V2::new(10.0, 12.0),
        V2::new(20.0, 20.0),
    ];
    let s = lidar(&r, &people);
    assert_eq!(s.ranges.len(), BEAMS);
    // Nearest beam to +x: angles are linspace(−π, π, 200): index 99 is −0.0158 rad.
    let fwd = (0..BEAMS)
        .min_by(|&a, &b| s.angles[a].abs().total_cmp(&s.angles[b].abs()))
        .unwrap();
    assert!((s.ranges[fwd] - 2.7).abs() < 5e-3, "{}", s.ranges[fwd]);
    assert_eq!(s.hits[fwd], Some(0));
    let left = (0..BEAMS)
        .min_by(|&a, &b| {
            (s.angles[a] - std::f64::consts::FRAC_PI_2)
                .abs()
                .total_cmp(&(s.angles[b] - std::f64::consts::FRAC_PI_2).abs())
        })
        .unwrap();
    assert!((s.ranges[left] - 1.7).abs() < 2e-3, "{}", s.ranges[left]);
    assert_eq!(s.hits[left], Some(1));
    // Backwards: nothing within 5 m.
    assert_eq!(s.ranges[0], LIDAR_RANGE);
    assert_eq!(s.hits[0], None);
    // Rotating the robot rotates the scan.
    let s2 = lidar(&robot(10.0, 10.0, std::f64::consts::FRAC_PI_2), &people);
    assert_eq!(s2.hits[fwd], Some(1));
}

#[test]
fn visibility_rule_on_crafted_layouts() {
    let r = robot(10.0, 10.0, 0.0);
    // 1. Free line of sight: visible under both rules.
    let t = V2::new(12.0, 10.0);
    let s = lidar(&r, &[t]);
    assert!(target_visible(VisibilityRule::Raster, &r, t, &s));
    assert!(target_visible(VisibilityRule::Beam, &r, t, &s));
    // 2. Fully hidden behind a pedestrian: invisible under both.
    let t = V2::new(14.0, 10.0);
    let s = lidar(&r, &[t, V2::new(11.0, 10.0)]);
    assert!(!target_visible(VisibilityRule::Raster, &r, t, &s));
    assert!(!target_visible(VisibilityRule::Beam, &r, t, &s));
    // 3. Partially occluded (pedestrian covers half of it): still visible.
    let t = V2::new(14.0, 10.0);
    let s = lidar(&r, &[t, V2::new(11.0, 10.35)]);
    assert!(s.hits.contains(&Some(1)));
    assert!(s.hits.contains(&Some(0)));
    assert!(target_visible(VisibilityRule::Raster, &r, t, &s));
    // 4. Beyond the 5 m range (near side at 5.2 m): no beam reaches it and its square lies
    //    outside the filled region: invisible under both rules.
    let t = V2::new(15.5, 10.0);
    let s = lidar(&r, &[t]);
    assert!(!target_visible(VisibilityRule::Beam, &r, t, &s));
    assert!(!target_visible(VisibilityRule::Raster, &r, t, &s));
    // ... while at 4.9 m both see it.
    let t = V2::new(14.9, 10.0);
    let s = lidar(&r, &[t]);
    assert!(target_visible(VisibilityRule::Beam, &r, t, &s));
    assert!(target_visible(VisibilityRule::Raster, &r, t, &s));
    // 5. Far away (8 m): outside the 12 m × 12 m grid: invisible.
    let t = V2::new(18.0, 10.0);
    let s = lidar(&r, &[t]);
    assert!(!target_visible(VisibilityRule::Raster, &r, t, &s));
    // 6. Inside the grid but beyond the free region (5.6 m): invisible.
    let t = V2::new(15.6, 10.0);
    let s = lidar(&r, &[t]);
    assert!(!target_visible(VisibilityRule::Raster, &r, t, &s));
}

#[test]
fn raster_fills_free_space_and_stops_at_the_scan() {
    let r = robot(0.0, 0.0, 0.0);
    let s = lidar(&r, &[V2::new(2.0, 0.0)]);
    let g = Raster::build(&s);
    use follow_bench::sim::Cell;
    let at =
        |x: f64, y: f64| g.cells[((y + 6.0) / 0.1) as usize * 120 + ((x + 6.0) / 0.1) as usize];
    assert_eq!(at(0.0, 0.0), Cell::Free);
    assert_eq!(at(-4.0, 0.0), Cell::Free);
    assert_eq!(at(1.0, 0.05), Cell::Free);
    assert_eq!(at(2.5, 0.05), Cell::Unknown, "behind the person");
    assert_eq!(at(5.8, 0.0), Cell::Unknown, "beyond the range");
    assert_eq!(at(1.72, 0.0), Cell::Occupied, "the hit point");
}

#[test]
fn robot_collision_uses_the_footprint() {
    let sc = Scenario {
        name: "c".into(),
        kind: Kind::Crowd,
        robot: (10.0, 10.0, 0.0),
        target_start: V2::new(10.85, 10.0),
        target_goal: V2::new(10.85, 10.0),
        humans: vec![],
    };
    // Front face at x = 10.6; the target's disc reaches 10.55: collision.
    assert!(World::new(&sc).robot_collides());
    let mut sc2 = sc.clone();
    sc2.target_start = V2::new(10.95, 10.0);
    assert!(!World::new(&sc2).robot_collides());
    // Behind: rear face at 9.9, so a disc at 9.55 (reaching 9.85) does not touch ...
    sc2.target_start = V2::new(9.55, 10.0);
    assert!(!World::new(&sc2).robot_collides());
    // ... and one at 9.65 does.
    sc2.target_start = V2::new(9.65, 10.0);
    assert!(World::new(&sc2).robot_collides());
}

#[test]
fn a_move_off_the_map_is_refused() {
    let sc = Scenario {
        name: "edge".into(),
        kind: Kind::Crowd,
        robot: (29.9, 15.0, 0.0),
        target_start: V2::new(5.0, 5.0),
        target_goal: V2::new(5.0, 5.0),
        humans: vec![],
    };
    let mut w = World::new(&sc);
    for _ in 0..10 {
        w.step(2.0, 0.0);
    }
    assert!(w.robot.x <= 30.0);
}

#[test]
fn a_collision_is_judged_at_fault_by_the_crowd_benchmarks_rule() {
    use follow_bench::episode::{run_with, Options};
    use follow_bench::methods::Constant;
    // The target (who ignores the robot) walks back through a robot that stands: a
    // collision (CVR 0), not the robot's fault.
    let walk_in = Scenario {
        name: "walk-in".into(),
        kind: Kind::Crowd,
        robot: (15.0, 15.0, 0.0),
        target_start: V2::new(18.0, 15.0),
        target_goal: V2::new(4.0, 15.0),
        humans: vec![],
    };
    let stand = || Box::new(Constant(adap_rpf::Command::new(0.0, 0.0)));
    let opt = Options::default();
    let m = run_with(&walk_in, stand(), &opt).metrics;
    assert_eq!(
        (m.hit, m.cv, m.cv_at_fault, m.cv_moving),
        (Some(0), 0.0, 1.0, 1.0),
        "{m:?}"
    );
    // The same while backing away slower than the target walks: still not at fault.
    let back = Box::new(Constant(adap_rpf::Command::new(-0.2, 0.0)));
    let m = run_with(&walk_in, back, &opt).metrics;
    assert_eq!((m.hit, m.cv, m.cv_at_fault), (Some(0), 0.0, 1.0), "{m:?}");
    // ... but moving (0.2 m/s > 0.1): a moving contact.
    assert_eq!(m.cv_moving, 0.0, "{m:?}");
    // A robot driving at 1 m/s into a target who stands at its goal: at fault.
    let standing = Scenario {
        target_start: V2::new(18.0, 15.0),
        target_goal: V2::new(18.0, 15.0),
        ..walk_in.clone()
    };
    let drive = Box::new(Constant(adap_rpf::Command::new(1.0, 0.0)));
    let m = run_with(&standing, drive, &opt).metrics;
    assert_eq!(
        (m.hit, m.cv, m.cv_at_fault, m.cv_moving),
        (Some(0), 0.0, 0.0, 0.0),
        "{m:?}"
    );
    // Creeping at 0.12 m/s past someone standing ahead and to the side: the corner
    // reaches them although the robot hardly drives toward them (0.09 m/s from its
    // centre); touching someone standing while moving is its fault.
    let beside = Scenario {
        target_start: V2::new(15.9, 15.56),
        target_goal: V2::new(15.9, 15.56),
        ..standing.clone()
    };
    let creep = Box::new(Constant(adap_rpf::Command::new(0.12, 0.0)));
    let m = run_with(&beside, creep, &opt).metrics;
    assert_eq!(
        (m.hit, m.cv, m.cv_at_fault, m.cv_moving),
        (Some(0), 0.0, 0.0, 0.0),
        "{m:?}"
    );
    // No collision: both 1.
    let m = run_with(&standing, stand(), &opt).metrics;
    assert_eq!(
        (m.hit, m.cv, m.cv_at_fault, m.cv_moving),
        (None, 1.0, 1.0, 1.0),
        "{m:?}"
    );
}
