//! Closed-loop behaviour of the planner on simple scenes: it follows, it keeps clear.

mod common;

use adap_rpf::{Command, Instant, Observation, PersonObs, Planner, PlannerConfig, Pose2, Status};

fn step(r: &mut Pose2, c: Command) {
    r.x += c.v * r.theta.cos() * 0.1;
    r.y += c.v * r.theta.sin() * 0.1;
    r.theta += c.omega * 0.1;
}

/// A target walking straight at 1 m/s on an empty floor: the robot ends up behind it, in
/// the social following band, pointing the same way.
#[test]
fn follows_a_walking_target_on_an_empty_floor() {
    let mut p = Box::new(Planner::new(PlannerConfig::default()).unwrap());
    let mut robot = Pose2::new(0.0, 0.0, 0.0);
    let mut dists = Vec::new();
    for k in 0..200i64 {
        let tx = 1.5 + 0.1 * k as f32;
        let people = [PersonObs::new(1, tx, 0.0)];
        let obs = Observation {
            time: Instant::from_millis(k * 100),
            robot,
            target_id: Some(1),
            people: &people,
            map: None,
        };
        let out = p.update(&obs);
        assert!(matches!(out.status, Status::Following), "{:?}", out.status);
        step(&mut robot, out.command);
        if k >= 50 {
            dists.push(((tx - robot.x).powi(2) + robot.y.powi(2)).sqrt());
            assert!(robot.x < tx, "the robot stays behind the target");
        }
    }
    let mean = dists.iter().sum::<f32>() / dists.len() as f32;
    let max = dists.iter().cloned().fold(0.0, f32::max);
    let min = dists.iter().cloned().fold(f32::MAX, f32::min);
    println!("distance to target: mean {mean:.2} min {min:.2} max {max:.2}");
    assert!(
        min > 0.6 && max < 3.0 && (1.0..2.5).contains(&mean),
        "mean {mean} min {min} max {max}"
    );
}

/// The moving crowd: over 600 cycles the robot stays in the following band most of the time
/// and close passes (centre distance < 0.3 m person + 0.45 m robot) stay rare.
#[test]
fn follows_through_a_moving_crowd_with_few_close_passes() {
    let mut p = Box::new(Planner::new(PlannerConfig::default()).unwrap());
    let mut crowd = common::Crowd::new(12, 21);
    let (mut in_band, mut contacts, mut min_clear) = (0, 0, f32::MAX);
    let cycles = 600;
    for _ in 0..cycles {
        let out = p.update(&crowd.observation());
        crowd.advance(out.command);
        let r = crowd.robot;
        let d = ((crowd.target[0] - r.x).powi(2) + (crowd.target[1] - r.y).powi(2)).sqrt();
        if (0.45..=3.0).contains(&d) {
            in_band += 1;
        }
        for (q, _) in &crowd.peds {
            let c = ((q[0] - r.x).powi(2) + (q[1] - r.y).powi(2)).sqrt();
            min_clear = min_clear.min(c);
            if c < 0.75 {
                contacts += 1;
            }
        }
    }
    println!("in band {in_band}/{cycles}, contacts {contacts}, min clearance {min_clear:.2} m");
    assert!(
        in_band * 10 >= cycles * 7,
        "in band only {in_band}/{cycles}"
    );
    // The pedestrians of this scene walk straight and do not react to the robot, so a few
    // close passes are unavoidable; the benchmark (tools/follow-bench) measures collisions
    // against a reactive ORCA crowd.
    assert!(contacts <= cycles / 20, "{contacts} contact steps");
}
