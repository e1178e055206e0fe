//! Following through partial observability: an occluded target is followed along its
//! prediction, then searched for, and re-acquired; unseen pedestrians are kept with a
//! growing keep-out and then dropped.

use adap_rpf::config::OcclusionConfig;
use adap_rpf::planner::{is_searching, uncertainty_margin};
use adap_rpf::{
    Command, Instant, Millis, Observation, PersonObs, Planner, PlannerConfig, Pose2, Status,
};

fn step(r: &mut Pose2, c: Command) {
    r.x += c.v * r.theta.cos() * 0.1;
    r.y += c.v * r.theta.sin() * 0.1;
    r.theta += c.omega * 0.1;
}

/// The target walks +x at 1 m/s; from 6 s to 8 s it is hidden behind a pedestrian who
/// walks beside it on the robot's side (so the pedestrian is seen, the target is not).
/// Returns the statuses, the robot's distance travelled while the target was hidden and
/// the robot–target distance 3 s after it re-emerged.
fn hidden_for_two_seconds(cfg: PlannerConfig) -> (Vec<Status>, f32, f32) {
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let mut robot = Pose2::new(0.0, 0.0, 0.0);
    let mut statuses = Vec::new();
    let mut moved = 0.0;
    let mut dist = f32::NAN;
    for k in 0..110i64 {
        let tx = 1.5 + 0.1 * k as f32;
        let hidden = (60..80).contains(&k);
        let mut people = vec![PersonObs::new(2, tx - 0.9, 0.9)];
        if !hidden {
            people.push(PersonObs::new(1, tx, 0.0));
        }
        let out = p.update(&Observation {
            time: Instant::from_millis(k * 100),
            robot,
            target_id: Some(1),
            people: &people,
            map: None,
        });
        statuses.push(out.status);
        let before = robot;
        step(&mut robot, out.command);
        if hidden {
            moved += ((robot.x - before.x).powi(2) + (robot.y - before.y).powi(2)).sqrt();
        }
        if k == 109 {
            dist = ((tx - robot.x).powi(2) + robot.y.powi(2)).sqrt();
        }
    }
    (statuses, moved, dist)
}

#[test]
fn a_target_hidden_for_two_seconds_is_followed_searched_for_and_reacquired() {
    let cfg = PlannerConfig::default();
    let (st, moved, dist) = hidden_for_two_seconds(cfg);
    // Following before; along the prediction for follow_prediction_ms; then searching.
    assert!(st[..60].iter().all(|s| *s == Status::Following), "{st:?}");
    let follow_steps = (cfg.occlusion.follow_prediction_ms.get() / 100) as usize;
    assert!(st[60..60 + follow_steps - 1]
        .iter()
        .all(|s| *s == Status::Following));
    assert!(st[60 + follow_steps + 1..80]
        .iter()
        .all(|s| *s == Status::Searching));
    assert!(!st.contains(&Status::TargetLost));
    // Re-acquired: following again as soon as it is seen, and close behind it again.
    assert!(st[80..].iter().all(|s| *s == Status::Following), "{st:?}");
    assert!((0.8..3.5).contains(&dist), "robot {dist} m from the target");
    // The robot kept going while the target was hidden (2 s at up to 2 m/s).
    assert!(moved > 1.0, "moved {moved} m while the target was hidden");
    println!("hidden 2 s: moved {moved:.2} m, distance after re-acquisition {dist:.2} m");
}

#[test]
fn without_a_search_the_hidden_target_is_lost() {
    let cfg = PlannerConfig {
        occlusion: OcclusionConfig {
            follow_prediction_ms: Millis::new(1000),
            ..OcclusionConfig::OFF
        },
        ..PlannerConfig::default()
    };
    let (st, _, _) = hidden_for_two_seconds(cfg);
    assert!(st[60..80].contains(&Status::TargetLost), "{st:?}");
    assert!(!st.contains(&Status::Searching));
}

#[test]
fn the_search_gives_up_after_its_time() {
    let cfg = PlannerConfig::default();
    let o = cfg.occlusion;
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let robot = Pose2::new(0.0, 0.0, 0.0);
    let seen = [PersonObs::new(1, 1.5, 0.0)];
    let mut last = Status::Following;
    let give_up = (o.target_max_unseen().get() / 100) as i64;
    let follow = o.follow_prediction_ms.as_secs_f32();
    for k in 0..give_up + 15 {
        let people: &[PersonObs] = if k < 10 { &seen } else { &[] };
        let out = p.update(&Observation {
            time: Instant::from_millis(k * 100),
            robot,
            target_id: Some(1),
            people,
            map: None,
        });
        let unseen = (k - 9) as f32 * 0.1;
        if k >= 10 && unseen < follow - 0.05 {
            assert_ne!(out.status, Status::Searching, "cycle {k}");
        }
        if k >= 10 && unseen > follow + 0.05 && unseen < give_up as f32 * 0.1 - 0.05 {
            assert_eq!(out.status, Status::Searching, "cycle {k}");
        }
        last = out.status;
    }
    assert_eq!(last, Status::TargetLost);
}

#[test]
fn unseen_pedestrians_get_a_growing_margin_and_are_dropped() {
    let mut cfg = PlannerConfig::default();
    cfg.occlusion.uncertainty_growth = 0.5;
    cfg.occlusion.uncertainty_max = 0.4;
    cfg.predict.max_unseen_ms = Millis::new(1500);
    let o = cfg.occlusion;
    assert_eq!(uncertainty_margin(&o, 0.0), 0.0);
    assert!((uncertainty_margin(&o, 0.4) - 0.2).abs() < 1e-6);
    assert_eq!(uncertainty_margin(&o, 5.0), 0.4, "capped");
    assert_eq!(uncertainty_margin(&o, f32::INFINITY), 0.4);
    assert_eq!(uncertainty_margin(&OcclusionConfig::OFF, 3.0), 0.0);
    assert!(!is_searching(&OcclusionConfig::OFF, 100.0));

    let mut p = Box::new(Planner::new(cfg).unwrap());
    let robot = Pose2::new(0.0, 0.0, 0.0);
    let mut ages = Vec::new();
    for k in 0..20i64 {
        let mut people = vec![PersonObs::new(1, 2.0 + 0.1 * k as f32, 0.0)];
        if k < 3 {
            people.push(PersonObs::new(5, 3.0, 2.0));
        }
        p.update(&Observation {
            time: Instant::from_millis(k * 100),
            robot,
            target_id: Some(1),
            people: &people,
            map: None,
        });
        let pr = p.predictions();
        ages.push(pr.iter().find(|q| q.id == 5).map(|q| q.unseen_s));
    }
    // Seen for 3 cycles (age 0), then the age grows by 0.1 s a cycle ...
    assert_eq!(ages[2], Some(0.0));
    assert!((ages[7].unwrap() - 0.5).abs() < 1e-4, "{ages:?}");
    // ... until the track is dropped after max_unseen_ms.
    assert!(ages[17].is_some() && ages[18].is_none(), "{ages:?}");
    assert!(p.tracks().get(5).is_none());
}
