//! The speed-and-separation guard (`src/guard.rs`) in the planner's loop: it acts on the
//! command MPPI produced, and only when the stop would not fit.

mod common;

use adap_rpf::guard::stop_fits;
use adap_rpf::{Command, Instant, Observation, PersonObs, Planner, PlannerConfig, Pose2, Vec2};

fn planner(guard: bool, blind: bool) -> Box<Planner> {
    let mut c = PlannerConfig::default();
    c.guard.enabled = guard;
    // Nearly straight motion, so that the scenes below stay head-on.
    c.limits.omega_min = -0.05;
    c.limits.omega_max = 0.05;
    // Reversing at up to 0.5 m/s (the default allows 0.2), so that backing away from the
    // target below is MPPI's clear choice.
    c.limits.v_min = -0.5;
    if blind {
        // MPPI ignores pedestrians: the guard is all that keeps the robot from them.
        c.mppi.w_enc = 0.0;
        c.mppi.w_collision = 0.0;
    }
    Box::new(Planner::new(c).unwrap())
}

/// Runs `cycles` cycles of a static robot at the origin facing +x among people given as
/// (id, position at t = 0, velocity); returns the last output, the one before it (the
/// velocity the last cycle's guard modelled the stop from) and the planner.
fn run(
    guard: bool,
    blind: bool,
    people: &[(u32, [f32; 2], [f32; 2])],
    cycles: i64,
) -> (adap_rpf::Output, Command, Box<Planner>) {
    let mut p = planner(guard, blind);
    let mut out: Option<adap_rpf::Output> = None;
    let mut before = Command::ZERO;
    for k in 0..cycles {
        if let Some(o) = out {
            before = o.command;
        }
        let t = 0.1 * k as f32;
        let obs: Vec<PersonObs> = people
            .iter()
            .map(|&(id, x, v)| PersonObs::new(id, x[0] + v[0] * t, x[1] + v[1] * t))
            .collect();
        out = Some(cycle(&mut p, k, &obs));
    }
    (out.unwrap(), before, p)
}

/// One planning cycle `k` (at k·100 ms) of a robot standing at the origin facing +x, with
/// `people` observed and person 1 the target.
fn cycle(p: &mut Planner, k: i64, people: &[PersonObs]) -> adap_rpf::Output {
    p.update(&Observation {
        time: Instant::from_millis(k * 100),
        robot: Pose2::new(0.0, 0.0, 0.0),
        target_id: Some(1),
        people,
        map: None,
    })
}

/// A target walking away 5 m ahead and a pedestrian walking head-on at the robot between
/// them, MPPI blind to pedestrians: it wants to close the gap, the guard caps the speed so
/// that the stop fits, and without it the command is faster.
#[test]
fn head_on_pedestrian_between_robot_and_target_caps_the_speed() {
    let people = [(1, [5.0, 0.0], [1.2, 0.0]), (2, [2.8, 0.05], [-0.5, 0.0])];
    let (on, start, p) = run(true, true, &people, 8);
    let (off, _, _) = run(false, true, &people, 8);
    let d = p.diagnostics();
    println!(
        "guard on v {:.2} (MPPI {:.2}, limit {:.2}); off v {:.2}",
        on.command.v, d.unguarded_v, d.guard_limit, off.command.v
    );
    assert!(on.command.v < d.unguarded_v, "the guard acted");
    assert!(
        on.command.v < off.command.v,
        "slower than without the guard"
    );
    let preds = p.predictions();
    let near: Vec<(Vec2, Vec2)> = preds.iter().map(|q| (q.path[0], q.velocity)).collect();
    let g = &p.config().guard;
    let robot = Pose2::new(0.0, 0.0, 0.0);
    assert!(stop_fits(
        g,
        &robot,
        0.0,
        start,
        on.command.v,
        on.command.omega,
        &near
    ));
    assert!(!stop_fits(
        g,
        &robot,
        0.0,
        start,
        d.unguarded_v,
        on.command.omega,
        &near
    ));
}

/// The target walks slowly toward the robot from 1 m ahead (inside its keep-clear zone), so
/// MPPI (blind to pedestrians) backs away; with someone standing right behind the robot the
/// guard refuses to reverse (0.09 m from its rear, less than the stop margin).
#[test]
fn backing_away_from_the_target_into_someone_behind_is_refused() {
    let people = [(1, [1.0, 0.0], [-0.3, 0.0]), (2, [-0.7, 0.0], [0.0, 0.0])];
    let (off, _, _) = run(false, true, &people, 6);
    assert!(
        off.command.v < -0.05,
        "without the guard MPPI reverses: {:?}",
        off.command
    );
    let (on, _, _) = run(true, true, &people, 6);
    assert!(on.command.v >= 0.0, "reversing refused: {:?}", on.command);
    // With the space behind clear, the guard lets it back away.
    let clear = [(1, [1.0, 0.0], [-0.3, 0.0]), (2, [-4.0, 2.0], [0.0, 0.0])];
    let (on, _, _) = run(true, true, &clear, 6);
    assert!(
        on.command.v < -0.05,
        "backs away when clear: {:?}",
        on.command
    );
}

/// The target walks away on the robot's left and MPPI (blind to pedestrians, forward
/// only) turns toward it; someone stands just off the left side of the front, inside the
/// stop margin, so the guard stops the travel. Turning in place sweeps the front
/// corner into them: the guard limits the turn rate too (before, it limited only the
/// speed, and a turn on the spot always passed).
#[test]
fn a_turn_on_the_spot_into_someone_is_limited() {
    fn last(guard: bool) -> Command {
        let mut c = common::turn_scene_config();
        c.guard.enabled = guard;
        let mut p = Box::new(Planner::new(c).unwrap());
        let mut out = Command::ZERO;
        for k in 0..6 {
            out = common::turn_scene_step(&mut p, k, 0.66);
        }
        out
    }
    let off = last(false);
    let on = last(true);
    println!("guard off {off:?}, on {on:?}");
    assert!(
        off.omega > 0.15,
        "MPPI turns left toward the target: {off:?}"
    );
    assert!(on.v.abs() < 1e-6, "the guard stops the travel: {on:?}");
    assert!(
        on.omega < 0.5 * off.omega,
        "and limits the turn: {on:?} vs {off:?}"
    );
}

/// The same scene under the deployed acceleration bounds (1 m/s², 2 rad/s²): the guard's
/// cut of the turn is braked at most at the bound, so consecutive outputs never change the
/// turn rate by more than 0.2 rad/s, and the turn still comes down.
#[test]
fn a_limited_turn_keeps_the_acceleration_bound() {
    let mut c = common::turn_scene_config();
    c.limits.accel_v = 1.0;
    c.limits.accel_omega = 2.0;
    let mut p = Box::new(Planner::new(c).unwrap());
    let (mut prev, mut max_dw, mut peak, mut last) = (Command::ZERO, 0.0f32, 0.0f32, 0.0f32);
    for k in 0..30 {
        // The person comes in from the left after 1 s: the base is turning by then.
        let side_y = if k < 10 { 3.0 } else { 0.66 };
        let out = common::turn_scene_step(&mut p, k, side_y);
        max_dw = max_dw.max((out.omega - prev.omega).abs());
        peak = peak.max(out.omega);
        last = out.omega;
        prev = out;
    }
    println!("peak turn {peak:.2} rad/s, last {last:.2}, max change {max_dw:.3} rad/s per cycle");
    assert!(max_dw <= 0.2 + 1e-4, "{max_dw}");
    assert!(peak > 0.5, "MPPI turned toward the target first: {peak}");
    assert!(last < 0.05, "and the guard brought the turn down: {last}");
}

/// Someone standing over the sensor (the pose origin) blinds the scan: the guard stops the
/// robot while it lasts, braking within the acceleration bound, even though MPPI wants to
/// follow the target walking away ahead; the same person 0.35 m away (beyond
/// `guard.blind_radius`, 0.3 m) does not, nor with the rule off (`blind_radius` 0).
/// 30 cycles following a target walking away: ten, then someone stands over the sensor
/// for ten (behind the footprint centre, the pose origin here, so that the braking check
/// alone would not hold a forward command), then they stand aside behind the robot on its
/// left. Returns each cycle's speed, `sensor_covered` and `blind_hold`.
fn covered_for_ten_cycles(c: PlannerConfig) -> (Vec<f32>, Vec<bool>, Vec<bool>) {
    let mut p = Planner::new(c).unwrap();
    let (mut v, mut covered, mut held) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..30i64 {
        let t = 0.1 * k as f32;
        let mut obs = vec![PersonObs::new(1, 2.5 + t, 0.0)];
        if (10..20).contains(&k) {
            obs.push(PersonObs::new(2, -0.1, 0.1));
        } else if k >= 20 {
            obs.push(PersonObs::new(2, -1.5, 1.5));
        }
        let out = cycle(&mut p, k, &obs);
        v.push(out.command.v);
        covered.push(p.diagnostics().sensor_covered);
        held.push(p.diagnostics().blind_hold);
    }
    (v, covered, held)
}

#[test]
fn someone_over_the_sensor_stops_the_robot_while_it_lasts() {
    let target = (1, [2.5, 0.0], [1.0, 0.0]);
    let (moving, _, p) = run(true, false, &[target], 10);
    assert!(moving.command.v > 0.3, "follows: {:?}", moving.command);
    assert!(!p.diagnostics().sensor_covered);

    // Ten cycles following, then someone stands over the sensor for ten cycles; with the
    // Scout Mini's acceleration bound (the deploy file's 1 m/s²), so that braking is gradual.
    let mut c = *p.config();
    c.limits.accel_v = 1.0;
    let (v, covered, _) = covered_for_ten_cycles(c);
    println!("v by cycle: {v:.2?}");
    assert!(v[9] > 0.3, "following before: {v:?}");
    assert!(covered[10..20].iter().all(|&c| c) && !covered[..10].iter().any(|&c| c));
    // Braking at most limits.accel_v (1 m/s², set by `planner`) per cycle, then standing
    // until the sensor is clear.
    let step = c.limits.accel_v * 0.1 + 1e-4;
    assert!(step < 0.2);
    for k in 10..20 {
        assert!(v[k] <= v[k - 1] + 1e-6, "slowing at {k}: {v:?}");
        assert!(v[k - 1] - v[k] <= step, "within the bound at {k}: {v:?}");
    }
    assert!(v[19].abs() < 1e-6, "standing while covered: {v:?}");
    assert!(v[29] > 0.1, "moves again once clear: {v:?}");
    assert!(
        v[20] > 0.0,
        "no hold by default: moving the cycle the sensor clears: {v:?}"
    );

    // With `blind_hold_ms` 300 the robot stands until 300 ms after the last blind cycle
    // (19): cycles 20 and 21 are held, 22 moves.
    c.guard.blind_hold_ms = adap_rpf::Millis::new(300);
    let (held_v, _, held) = covered_for_ten_cycles(c);
    println!("v by cycle with a 300 ms hold: {held_v:.2?}");
    assert_eq!(held_v[..20], v[..20], "identical until the sensor clears");
    assert!(
        held_v[20..22].iter().all(|v| v.abs() < 1e-6),
        "held: {held_v:?}"
    );
    assert!(held[20..22].iter().all(|&h| h) && !held[..20].iter().any(|&h| h) && !held[22]);
    assert!(
        held_v[22] > 0.0 && held_v[29] > 0.1,
        "moves after the hold: {held_v:?}"
    );

    // Not observed any more: their track is extrapolated (a guess), which covers nothing.
    let mut p = planner(true, false);
    for k in 0..6i64 {
        let mut obs = vec![PersonObs::new(1, 2.5 + 0.1 * k as f32, 0.0)];
        if k < 5 {
            obs.push(PersonObs::new(2, 0.1, -0.1));
        }
        cycle(&mut p, k, &obs);
        assert_eq!(p.diagnostics().sensor_covered, k < 5, "cycle {k}");
    }

    // 0.35 m from the sensor: not covered, the guard's other checks apply.
    let (near, _, p) = run(true, false, &[target, (2, [-0.35, 0.0], [0.0, 0.0])], 10);
    assert!(!p.diagnostics().sensor_covered);
    assert!(near.command.v > 0.3, "{:?}", near.command);
    // With the rule off the robot keeps going (the person over the sensor is behind the
    // footprint centre, so the braking check does not hold it).
    let mut c = PlannerConfig::default();
    c.guard.blind_radius = 0.0;
    c.limits.omega_min = -0.05;
    c.limits.omega_max = 0.05;
    let mut p = Planner::new(c).unwrap();
    let mut last = Command::ZERO;
    for k in 0..10i64 {
        let t = 0.1 * k as f32;
        let obs = [
            PersonObs::new(1, 2.5 + t, 0.0),
            PersonObs::new(2, -0.1, 0.0),
        ];
        last = cycle(&mut p, k, &obs).command;
    }
    assert!(!p.diagnostics().sensor_covered);
    assert!(last.v > 0.1, "rule off: {last:?}");
}

/// Someone first seen this cycle has no velocity yet; with `guard.unknown_speed` 1.5 m/s
/// (off by default) the guard also counts them where walking straight at the robot would bring
/// them by their next observation (0.3 m nearer), not only standing where seen. MPPI (blind
/// to pedestrians) backs away from the target walking toward the robot; a person appears
/// 0.34 m behind the rear edge: reversing toward them is refused in the cycle they appear,
/// allowed with `unknown_speed` 0 (a standing person that far fits the stop), and allowed
/// again once two observations show them standing.
#[test]
fn someone_first_seen_is_counted_nearer_the_robot() {
    fn run(unknown_speed: f32, cycles_seen: i64) -> (Command, bool) {
        let mut c = *planner(true, true).config();
        c.guard.unknown_speed = unknown_speed;
        let mut p = Planner::new(c).unwrap();
        let mut last = Command::ZERO;
        let cycles = 6;
        for k in 0..cycles {
            let t = 0.1 * k as f32;
            let mut obs = vec![PersonObs::new(1, 1.0 - 0.3 * t, 0.0)];
            if k >= cycles - cycles_seen {
                obs.push(PersonObs::new(2, -0.95, 0.0));
            }
            last = cycle(&mut p, k, &obs).command;
        }
        let known = p
            .predictions()
            .iter()
            .any(|q| q.id == 2 && q.velocity_known);
        (last, known)
    }
    let (unseen, _) = run(1.5, 0);
    assert!(unseen.v < -0.05, "MPPI reverses: {unseen:?}");
    let (first, known) = run(1.5, 1);
    assert!(!known);
    assert!(
        first.v >= 0.0,
        "refused toward someone just seen: {first:?}"
    );
    let (standing, _) = run(0.0, 1);
    assert!(
        standing.v < -0.05,
        "taken as standing it fits: {standing:?}"
    );
    let (measured, known) = run(1.5, 2);
    assert!(known);
    assert!(
        measured.v < -0.05,
        "measured standing, it fits: {measured:?}"
    );
}
