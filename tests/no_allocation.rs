//! Proof that the planning cycle never touches the heap after start-up.
//!
//! A per-thread counting global allocator (`common::counting_alloc`: process-wide counters
//! would pick up the test harness's own allocations) is armed around ≥1000 real planning cycles of a moving crowd
//! at full people capacity.

mod common;

use adap_rpf::capacity::MAX_PEOPLE;
use adap_rpf::{Planner, PlannerConfig};
use common::counting_alloc::{counted, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn run_cycles(cfg: PlannerConfig, cycles: usize, seed: u64) -> (u64, u64, usize) {
    let mut planner = Box::new(Planner::new(cfg).expect("valid config"));
    let mut crowd = common::Crowd::new(MAX_PEOPLE - 1, seed); // + the target = full capacity
    assert_eq!(crowd.obs.len(), MAX_PEOPLE);
    // Warm-up outside the counted region is not needed: the planner allocates nothing.
    let (following, a, f) = counted(|| {
        let mut following = 0;
        for _ in 0..cycles {
            let out = planner.update(&crowd.observation());
            if out.status == adap_rpf::Status::Following {
                following += 1;
            }
            crowd.advance(out.command);
        }
        following
    });
    (a, f, following)
}

#[test]
fn counter_detects_allocations() {
    let (_, a, f) = counted(|| drop(std::hint::black_box(vec![1u8; 64])));
    assert!(
        a >= 1 && f >= 1,
        "the counting allocator must see a Vec: {a} {f}"
    );
}

#[test]
fn no_allocation_in_control_loop() {
    let (a, f, following) = run_cycles(PlannerConfig::default(), 1000, 3);
    println!(
        "1000 cycles, {} people: {a} allocations, {f} deallocations, {following} following",
        MAX_PEOPLE
    );
    assert_eq!(a, 0, "allocations during the control loop");
    assert_eq!(f, 0, "deallocations during the control loop");
    assert!(
        following > 500,
        "the scene must exercise the full pipeline ({following} following cycles)"
    );
}

/// The same crowd, but the sensor misses people: the target is hidden for 2.5 s in every
/// 5 s (follow the prediction, then search), every third pedestrian is unseen in alternate
/// 3 s windows (growing keep-outs, dropped tracks, new tracks); smoothing and the
/// interaction-aware correction on, the young tracks' velocity shrinkage and MPPI's detour
/// restart seeds too; once with the default velocity estimator, once with the
/// Kalman filter (`predict.velocity = "kalman"`, which then also gives the start positions),
/// once with noisy detections (±0.15 m) and `predict.auto_smooth`, which then estimates the
/// noise and switches to the smoothing filter; every other pedestrian comes with a reported
/// velocity (`predict.reported_velocity`, on by default).
#[test]
fn no_allocation_with_occlusions_and_search() {
    use adap_rpf::config::{KalmanNoise, VelocityEstimator};
    for (velocity, jitter) in [
        (PlannerConfig::default().predict.velocity, 0.0),
        (VelocityEstimator::Kalman(KalmanNoise::DEFAULT), 0.0),
        (PlannerConfig::default().predict.velocity, 0.15),
    ] {
        // Every optional switch on, too.
        let mut cfg = PlannerConfig::default();
        cfg.predict.velocity = velocity;
        cfg.predict.smooth_position = true;
        cfg.predict.interaction = 2.0;
        cfg.predict.position_noise = 0.1;
        cfg.mppi.restart_seed = adap_rpf::config::RestartSeed::Detour;
        cfg.mppi.restart_samples = 32;
        cfg.predict.auto_smooth = 0.05;
        cfg.mppi.sight_radius = 0.8;
        cfg.sample.camera_follows_target = true;
        occlusions_and_search(cfg, jitter);
    }
}

fn occlusions_and_search(cfg: PlannerConfig, jitter: f32) {
    let mut planner = Box::new(Planner::new(cfg).expect("valid config"));
    let mut crowd = common::Crowd::new(MAX_PEOPLE - 1, 7);
    let mut seen = [adap_rpf::PersonObs::new(0, 0.0, 0.0); MAX_PEOPLE];
    let (statuses, a, f) = counted(|| {
        let mut statuses = [0u32; 3]; // following, searching, other
        let mut smoothed = 0u32;
        for k in 0..1000usize {
            let full = crowd.observation();
            let mut n = 0;
            for (i, p) in full.people.iter().enumerate() {
                let hide = if p.id == common::TARGET {
                    k % 50 >= 25
                } else {
                    i % 3 == 0 && (k / 30) % 2 == 1
                };
                if !hide {
                    seen[n] = *p;
                    // A fixed pseudo-random pattern of detector errors, ±`jitter` m.
                    let h = (k * 31 + i * 17) % 13;
                    seen[n].x += jitter * (h as f32 / 6.0 - 1.0);
                    seen[n].y += jitter * (((h * 7) % 13) as f32 / 6.0 - 1.0);
                    // Every other pedestrian comes with its velocity
                    // (`predict.reported_velocity`), the rest without.
                    if i % 2 == 1 {
                        let v = crowd.peds[i - 1].1;
                        seen[n] = seen[n].with_velocity(v[0], v[1]);
                    }
                    n += 1;
                }
            }
            let out = planner.update(&adap_rpf::Observation {
                people: &seen[..n],
                ..full
            });
            smoothed += u32::from(planner.diagnostics().smoothed);
            statuses[match out.status {
                adap_rpf::Status::Following => 0,
                adap_rpf::Status::Searching => 1,
                _ => 2,
            }] += 1;
            crowd.advance(out.command);
        }
        (statuses, smoothed)
    });
    let (statuses, smoothed) = statuses;
    println!(
        "1000 cycles with occlusions, jitter {jitter} m: {a} allocations, {f} deallocations, \
         {statuses:?}, {smoothed} cycles smoothed"
    );
    assert_eq!(
        smoothed > 500,
        jitter > 0.0,
        "auto_smooth must switch on the noisy detections only ({smoothed} cycles)"
    );
    assert_eq!((a, f), (0, 0), "allocations during the control loop");
    assert!(
        statuses[0] > 300 && statuses[1] > 100,
        "the scene must exercise following and search: {statuses:?}"
    );
}

#[test]
fn no_allocation_in_ablation_variants() {
    for (adaptive, ps, pm) in [
        (false, true, true),
        (true, false, false),
        (true, true, false),
        (true, false, true),
    ] {
        let mut cfg = PlannerConfig::default();
        cfg.ablation.adaptive_sampling = adaptive;
        cfg.ablation.predict_in_sampling = ps;
        cfg.ablation.predict_in_mppi = pm;
        let (a, f, _) = run_cycles(cfg, 200, 5);
        assert_eq!((a, f), (0, 0), "ablation {adaptive} {ps} {pm}");
    }
}

/// The same closed loop with a local map full of obstacles around the robot (rebuilt by
/// the caller each cycle): the map keep-out in MPPI allocates nothing either.
#[test]
fn no_allocation_with_a_map() {
    let mut planner = Box::new(Planner::new(PlannerConfig::default()).expect("valid config"));
    let mut crowd = common::Crowd::new(MAX_PEOPLE - 1, 3);
    let mut maps = Box::new(common::pillar_map(crowd.robot));
    let ((cells, steps), a, f) = counted(|| {
        let (mut cells, mut steps) = (0u64, 0u64);
        for _ in 0..300 {
            *maps = common::pillar_map(crowd.robot);
            let obs = adap_rpf::Observation {
                map: Some(&*maps),
                ..crowd.observation()
            };
            let out = planner.update(&obs);
            cells += u64::from(planner.diagnostics().mppi.map_cells);
            steps += u64::from(planner.diagnostics().mppi.map_steps);
            crowd.advance(out.command);
        }
        (cells, steps)
    });
    println!("300 cycles with a map: {a} allocations, {f} deallocations, {cells} cells, {steps} map steps");
    assert_eq!(
        (a, f),
        (0, 0),
        "allocations during the control loop with a map"
    );
    assert!(
        cells > 0 && steps > 0,
        "the map term must have run ({cells}, {steps})"
    );
}

/// The guard's turn check (`guard::limit_turn`) in the loop: the scene of
/// `tests/guard.rs` (MPPI blind to pedestrians turns toward a target on its left, someone
/// stands off the front-left corner), so the guard stops the travel and limits the turn in
/// the counted cycles; and the function itself at full capacity (a ring of 32 people
/// 0.75 m around the pose origin, all within reach, limiting the turn).
#[test]
fn no_allocation_in_the_guards_turn_check() {
    use adap_rpf::guard::limit_turn;
    use adap_rpf::{Command, Pose2, Vec2};
    let c = common::turn_scene_config();
    let mut p = Box::new(Planner::new(c).unwrap());
    let ring: Vec<(Vec2, Vec2)> = (0..MAX_PEOPLE)
        .map(|i| {
            let a = i as f32 * std::f32::consts::TAU / MAX_PEOPLE as f32;
            (Vec2::new(0.75 * a.cos(), 0.75 * a.sin()), Vec2::zeros())
        })
        .collect();
    let g = c.guard;
    let ((limited, turn), a, f) = counted(|| {
        let mut limited = 0;
        let mut out = Command::ZERO;
        for k in 0..6 {
            out = common::turn_scene_step(&mut p, k, 0.66);
            if out.v == 0.0 {
                limited += 1;
            }
        }
        let robot = Pose2::new(0.0, 0.0, 0.0);
        let turn = limit_turn(&g, &robot, 0.0, Command::ZERO, 1.5, ring.iter().copied());
        (limited, (turn, out))
    });
    println!(
        "turn check: {limited} cycles standing, last {:?}, ring turn {:.3}",
        turn.1, turn.0
    );
    assert_eq!((a, f), (0, 0), "allocations in the guard's turn check");
    assert!(
        limited > 0 && turn.1.omega.abs() < 0.75,
        "the turn check acted: {turn:?}"
    );
    assert!(turn.0 < 1.5, "the ring of 32 limits the turn: {}", turn.0);
}
