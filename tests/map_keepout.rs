//! The local map's occupied cells as a keep-out cost in the MPPI rollouts: a wall is not
//! crossed (and is without the term), an empty map changes nothing, every occupied cell is
//! counted, and absurd maps never break the planner.

mod common;

use adap_rpf::capacity::{MAP_BYTES, MAP_SIDE, MAX_HORIZON};
use adap_rpf::sample::Choice;
use adap_rpf::wire::map::MapMsg;
use adap_rpf::{
    Instant, LocalMap, Observation, PersonObs, Planner, PlannerConfig, Pose2, Status, Vec2,
};

/// A 3 m wall one cell thick across the straight line from the robot (origin, facing +x)
/// to the target walking +x from (4, 0): cells x ∈ [1.5, 1.6), y ∈ [−1.5, 1.5).
fn wall() -> LocalMap {
    let mut m = LocalMap::empty(-3.2, -3.2, 0.1);
    for r in 17..47 {
        m.set(47, r, true);
    }
    m
}

/// True when the polyline through `poses` enters an occupied cell (checked every 1 cm).
fn crosses(map: &LocalMap, poses: &[Pose2]) -> bool {
    poses.windows(2).any(|w| {
        (0..=20).any(|i| {
            let a = i as f32 / 20.0;
            let p = Vec2::new(
                w[0].x + a * (w[1].x - w[0].x),
                w[0].y + a * (w[1].y - w[0].y),
            );
            map.is_occupied(p)
        })
    })
}

/// Closed loop toward the target behind the wall: (cycles whose optimal rollout crosses an
/// occupied cell, whether the robot's own path did, largest optimal map cost).
fn wall_run(cfg: PlannerConfig) -> (usize, bool, f32) {
    let map = wall();
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let mut robot = Pose2::new(0.0, 0.0, 0.0);
    let mut path = vec![robot];
    let (mut crossing, mut worst) = (0, 0.0f32);
    for k in 0..20i64 {
        let t = 0.1 * k as f32;
        let people = [PersonObs::new(1, 4.0 + t, 0.0)];
        let out = p.update(&Observation {
            time: Instant::from_millis(k * 100),
            robot,
            target_id: Some(1),
            people: &people,
            map: Some(&map),
        });
        let n = cfg.horizon.min(MAX_HORIZON);
        assert_eq!(
            p.mppi().optimal().len(),
            n + 1,
            "the whole horizon's rollout"
        );
        if crosses(&map, p.mppi().optimal()) {
            crossing += 1;
        }
        worst = worst.max(p.diagnostics().mppi.optimal_map_cost());
        robot.x += out.command.v * robot.theta.cos() * 0.1;
        robot.y += out.command.v * robot.theta.sin() * 0.1;
        robot.theta += out.command.omega * 0.1;
        path.push(robot);
    }
    (crossing, crosses(&map, &path), worst)
}

/// A wall between robot and goal: with the map term no optimal rollout (and not the robot)
/// crosses an occupied cell; without it the optimal rollouts run straight through.
#[test]
fn wall_between_robot_and_goal_is_not_crossed() {
    let on = PlannerConfig::default();
    assert!(on.mppi.map_keepout, "the map term is on by default");
    let mut off = on;
    off.mppi.map_keepout = false;
    let (with, robot_with, cost_with) = wall_run(on);
    let (without, robot_without, _) = wall_run(off);
    println!(
        "cycles whose optimal rollout crosses the wall: {with} of 20 with the map term \
         (robot crossed: {robot_with}, largest map cost {cost_with:.1}), {without} of 20 \
         without (robot crossed: {robot_without})"
    );
    assert!(
        without >= 5,
        "without the map term the rollouts should cross ({without})"
    );
    assert_eq!(with, 0, "with the map term no optimal rollout may cross");
    assert!(!robot_with, "the robot crossed the wall");
}

/// A map without occupied cells, or with its occupied cells out of every rollout's reach,
/// gives bit-identical commands to no map at all.
#[test]
fn map_without_reachable_occupied_cells_changes_nothing() {
    let empty = LocalMap::empty(5.0, 10.0, 0.1);
    let mut far = LocalMap::empty(500.0, 500.0, 0.1);
    far.bits = [0xff; MAP_BYTES];
    let run = |map: Option<&LocalMap>| {
        let mut p = Box::new(Planner::new(PlannerConfig::default()).unwrap());
        let mut crowd = common::Crowd::new(20, 9);
        let mut out = Vec::new();
        let (mut cells, mut steps) = (0u32, 0u32);
        for _ in 0..150 {
            let o = p.update(&Observation {
                map,
                ..crowd.observation()
            });
            out.push((o.command.v.to_bits(), o.command.omega.to_bits(), o.status));
            cells = cells.max(p.diagnostics().mppi.map_cells);
            steps += p.diagnostics().mppi.map_steps;
            crowd.advance(o.command);
        }
        (out, cells, steps)
    };
    let (none, _, _) = run(None);
    let (with_empty, cells, steps) = run(Some(&empty));
    assert_eq!((cells, steps), (0, 0));
    assert_eq!(none, with_empty, "an empty map changed the commands");
    let (with_far, cells, steps) = run(Some(&far));
    assert_eq!(
        cells,
        (MAP_SIDE * MAP_SIDE) as u32,
        "the far map is in the field"
    );
    assert_eq!(steps, 0, "out of reach: every map step pruned");
    assert_eq!(none, with_far, "an unreachable map changed the commands");
    assert!(none.iter().filter(|o| o.2 == Status::Following).count() > 100);
}

/// The map term's capacity is the map's: every occupied cell near the robot is counted in
/// the rollouts (`mppi.map_cells`), up to a completely occupied map, and looked up.
#[test]
fn every_occupied_cell_is_counted() {
    let cfg = PlannerConfig::default();
    let mut s = 7u64;
    for density in [1u64, 10, 50, 90, 100] {
        let mut m = LocalMap::empty(-3.2, -3.2, 0.1);
        let mut n = 0;
        for r in 0..MAP_SIDE {
            for c in 0..MAP_SIDE {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                if (s >> 33) % 100 < density {
                    m.set(c, r, true);
                    n += 1;
                }
            }
        }
        let mut p = Box::new(Planner::new(cfg).unwrap());
        let people = [PersonObs::new(1, 2.5, 0.0)];
        p.update(&Observation {
            time: Instant::from_millis(0),
            robot: Pose2::default(),
            target_id: Some(1),
            people: &people,
            map: Some(&m),
        });
        let d = p.diagnostics().mppi;
        println!(
            "density {density} %: {n} occupied, {} counted, {} steps",
            d.map_cells, d.map_steps
        );
        assert_eq!(d.map_cells, n, "every occupied cell is in the field");
        assert!(d.map_steps > 0, "near cells are looked up");
    }
}

/// Absurd maps: all occupied under the robot, no candidate is feasible and the planner says
/// so; a map it cannot place (non-finite origin, resolution not finite and positive: the
/// wire layer refuses these too) is ignored, the map term off and the target followed; a
/// placeable one of any scale or place, also with the largest clearance and weight, is
/// taken whole (every cell in the field), and pruned when the robot is far off its grid.
#[test]
fn absurd_maps_are_ignored_or_taken_whole() {
    let cfg = PlannerConfig::default();
    let mut full = LocalMap::empty(-3.2, -3.2, 0.1);
    full.bits = [0xff; MAP_BYTES];
    let mut p = Box::new(Planner::new(cfg).unwrap());
    for k in 0..10i64 {
        let people = [PersonObs::new(1, 2.0 + 0.1 * k as f32, 0.0)];
        let out = p.update(&Observation {
            time: Instant::from_millis(k * 100),
            robot: Pose2::default(),
            target_id: Some(1),
            people: &people,
            map: Some(&full),
        });
        assert_eq!(out.status, Status::NoFeasibleCandidate);
        assert_eq!(p.diagnostics().choice, Some(Choice::NoFeasible));
        assert_eq!(p.diagnostics().mppi.map_cells, (MAP_SIDE * MAP_SIDE) as u32);
        assert!(p.diagnostics().mppi.optimal_cost.is_finite());
    }

    let weird = [
        (0.0, 0.0, 0.0),
        (f32::NAN, 0.0, 0.1),
        (0.0, f32::INFINITY, 0.1),
        (0.0, 0.0, f32::NAN),
        (0.0, 0.0, -0.1),
        (0.0, 0.0, f32::INFINITY),
        (0.0, 0.0, 1e-30),
        (0.0, 0.0, 1e30),
        (-1e30, 1e30, 1e30),
        (3e38, -3e38, 1e37),
        (-0.05, -0.05, 0.1),
    ];
    let mut cfg_max = cfg;
    cfg_max.mppi.map_clearance = 5.0;
    cfg_max.mppi.w_map = 1e30;
    cfg_max.validate().unwrap();
    for c in [cfg, cfg_max] {
        let mut p = Box::new(Planner::new(c).unwrap());
        for (k, &(ox, oy, res)) in weird.iter().enumerate() {
            let mut m = full.clone();
            (m.origin_x, m.origin_y, m.resolution) = (ox, oy, res);
            for robot in [Pose2::default(), Pose2::new(1e6, -1e6, 1.0)] {
                let people = [PersonObs::new(1, robot.x + 2.0, robot.y)];
                let out = p.update(&Observation {
                    time: Instant::from_millis(k as i64 * 100),
                    robot,
                    target_id: Some(1),
                    people: &people,
                    map: Some(&m),
                });
                let d = p.diagnostics().mppi;
                let case = format!("map ({ox}, {oy}, {res}), robot {robot:?}");
                assert_eq!(out.status, Status::Following, "{case}");
                if k < 6 {
                    assert_eq!((d.map_cells, d.map_steps), (0, 0), "ignored: {case}");
                } else {
                    assert_eq!(d.map_cells, (MAP_SIDE * MAP_SIDE) as u32, "{case}");
                }
                if robot.x > 1e5 {
                    assert_eq!(d.map_steps, 0, "out of reach, pruned: {case}");
                }
                p.reset();
            }
        }
    }

    // The wire layer refuses non-finite and non-positive origins and resolutions before a
    // map reaches the planner.
    for &(ox, oy, res) in &weird[..6] {
        let mut m = full.clone();
        (m.origin_x, m.origin_y, m.resolution) = (ox, oy, res);
        assert!(MapMsg::from_map(&m).check().is_err(), "{ox} {oy} {res}");
    }
}
