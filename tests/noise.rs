//! `predict.auto_smooth` (default 0.05 m): the planner estimates the detector's noise from its own tracks
//! and switches its predictions to the smoothing Kalman filter only when the detections
//! are noisy.

use adap_rpf::mppi::noise::SplitMix64;
use adap_rpf::{Instant, Observation, PersonObs, Planner, PlannerConfig, Pose2};

/// What one run saw, cycle by cycle.
struct Run {
    noise: Vec<Option<f32>>,
    /// The guard's standstill clearance, m (0 when it did not run).
    guard_margin: Vec<f32>,
    smoothed: Vec<bool>,
    /// The target's predicted velocity error, m/s (it walks +x at 1 m/s).
    target_velocity_error: Vec<f32>,
}

/// 80 cycles of [`scene`] with detection noise `sigma`.
fn run(cfg: PlannerConfig, sigma: f32, seed: u64) -> Run {
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let mut rng = SplitMix64::new(seed);
    let mut r = Run {
        noise: Vec::new(),
        guard_margin: Vec::new(),
        smoothed: Vec::new(),
        target_velocity_error: Vec::new(),
    };
    for k in 0..80i64 {
        observe(&mut p, k * 100, &scene(k * 100, sigma, &mut rng));
        let d = p.diagnostics();
        r.noise.push(d.noise);
        r.guard_margin.push(d.guard_margin);
        r.smoothed.push(d.smoothed);
        let preds = p.predictions();
        let t = preds.target().map(|i| preds[i].velocity);
        r.target_velocity_error
            .push(t.map_or(f32::NAN, |v| ((v.x - 1.0).powi(2) + v.y.powi(2)).sqrt()));
    }
    r
}

/// The default: `auto_smooth` 0.05 m.
fn auto() -> PlannerConfig {
    let c = PlannerConfig::default();
    assert_eq!(c.predict.auto_smooth, 0.05);
    c
}

/// The switch off.
fn off() -> PlannerConfig {
    let mut c = PlannerConfig::default();
    c.predict.auto_smooth = 0.0;
    c
}

fn rms(v: &[f32]) -> f32 {
    (v.iter().map(|e| e * e).sum::<f32>() / v.len() as f32).sqrt()
}

#[test]
fn exact_detections_keep_the_configured_estimator() {
    let r = run(auto(), 0.0, 1);
    assert!(
        r.smoothed.iter().all(|s| !s),
        "switched on exact detections"
    );
    // Known once three tracks hold six observations (cycle 5 on).
    assert!(
        r.noise[..5].iter().all(Option::is_none),
        "{:?}",
        &r.noise[..5]
    );
    assert!(
        r.noise[5..].iter().all(|n| n.is_some_and(|n| n < 1e-3)),
        "{:?}",
        r.noise
    );
}

#[test]
fn a_noisy_detector_is_recognised_and_smoothed() {
    let r = run(auto(), 0.1, 7);
    let later = &r.noise[10..];
    assert!(
        later
            .iter()
            .all(|n| n.is_some_and(|n| (0.06..0.14).contains(&n))),
        "estimated noise {later:?}"
    );
    let on = r.smoothed[10..].iter().filter(|s| **s).count();
    assert!(on >= 65, "smoothed in {on} of 70 cycles");
}

#[test]
fn with_the_switch_off_nothing_is_estimated() {
    let r = run(off(), 0.1, 7);
    assert!(r.noise.iter().all(Option::is_none));
    assert!(r.smoothed.iter().all(|s| !s));
}

#[test]
fn smoothing_lowers_the_velocity_error_under_noise() {
    // Same detections (same seed), the switch off and on: the target's velocity error
    // over the last 60 cycles.
    let mut off = Vec::new();
    let mut on = Vec::new();
    for seed in 1..=5 {
        off.extend(run(self::off(), 0.1, seed).target_velocity_error[20..].to_vec());
        on.extend(run(auto(), 0.1, seed).target_velocity_error[20..].to_vec());
    }
    let (off, on) = (rms(&off), rms(&on));
    println!("target velocity RMS error: end points {off:.3} m/s, auto-smoothed {on:.3} m/s");
    assert!(on < 0.9 * off, "end points {off}, smoothed {on}");
}

#[test]
fn the_guard_keeps_more_clearance_from_noisy_detections() {
    // `guard.noise_sigmas` 2: the clearance is the margin plus twice the estimated noise.
    let mut grown = auto();
    grown.guard.noise_sigmas = 2.0;
    let base = grown.guard.margin;
    let r = run(grown, 0.1, 3);
    for (k, (m, n)) in r.guard_margin.iter().zip(&r.noise).enumerate().skip(10) {
        let n = n.expect("noise known after cycle 5");
        if *m > 0.0 {
            assert!(
                (m - (base + 2.0 * n)).abs() < 1e-5,
                "cycle {k}: {m} vs σ̂ {n}"
            );
            assert!((0.22..0.38).contains(m), "cycle {k}: {m}");
        }
    }
    assert!(r.guard_margin.iter().filter(|m| **m > 0.0).count() > 40);
    // Exact detections add (nearly) nothing; the switch off adds nothing at all.
    let mut exact = PlannerConfig::default();
    exact.guard.noise_sigmas = 2.0;
    let r = run(exact, 0.0, 3);
    assert!(r
        .guard_margin
        .iter()
        .all(|m| *m == 0.0 || (*m - base).abs() < 2e-3));
    let r = run(PlannerConfig::default(), 0.1, 3);
    assert!(r.guard_margin.iter().all(|m| *m == 0.0 || *m == base));
}

/// The scene at `ms`: the target (id 1) walks +x at 1 m/s from 2 m ahead of the robot,
/// six people walk straight lines around it, one stands 1.2 m ahead on its left; every
/// detection has per-axis noise `sigma`.
fn scene(ms: i64, sigma: f32, rng: &mut SplitMix64) -> Vec<PersonObs> {
    let s = 0.001 * ms as f32;
    let mut people = vec![PersonObs::new(1, 2.0 + s, 0.0)];
    for i in 0..6u32 {
        let a = i as f32;
        people.push(PersonObs::new(
            10 + i,
            -3.0 + a + a.cos() * 0.8 * s,
            3.0 - a + a.sin() * 0.8 * s,
        ));
    }
    people.push(PersonObs::new(30, 1.2, 0.45));
    for o in &mut people {
        o.x += sigma * rng.next_normal();
        o.y += sigma * rng.next_normal();
    }
    people
}

/// One planning cycle at `ms` from a standing robot at the origin, following id 1; the
/// cycle's noise estimate.
fn observe(p: &mut Planner, ms: i64, people: &[PersonObs]) -> Option<f32> {
    p.update(&Observation {
        time: Instant::from_millis(ms),
        robot: Pose2::new(0.0, 0.0, 0.0),
        target_id: Some(1),
        people,
        map: None,
    });
    p.diagnostics().noise
}

#[test]
fn the_estimate_is_forgotten_on_reset_and_kept_through_repeated_cycles() {
    let mut rng = SplitMix64::new(11);
    let mut p = Box::new(Planner::new(auto()).unwrap());
    let mut last = None;
    for k in 0..30 {
        last = observe(&mut p, k * 100, &scene(k * 100, 0.1, &mut rng));
    }
    let known = last.expect("estimated after 3 s");
    // The same time again (the firmware's fallback cycle): the estimate does not move.
    let again = observe(&mut p, 2900, &scene(2900, 0.5, &mut rng));
    assert_eq!(again, Some(known));
    // The clock runs backwards: the planner resets and the estimate is gone.
    assert_eq!(observe(&mut p, 1000, &scene(1000, 0.1, &mut rng)), None);
    // An explicit reset too.
    for k in 11..30 {
        observe(&mut p, k * 100, &scene(k * 100, 0.1, &mut rng));
    }
    assert!(p.diagnostics().noise.is_some());
    p.reset();
    assert_eq!(observe(&mut p, 3000, &scene(3000, 0.1, &mut rng)), None);
}

#[test]
fn one_person_alone_gives_no_estimate() {
    let mut rng = SplitMix64::new(5);
    let mut p = Box::new(Planner::new(auto()).unwrap());
    for k in 0..40i64 {
        let s = 0.1 * k as f32;
        let o = [PersonObs::new(
            1,
            2.0 + s + 0.1 * rng.next_normal(),
            0.1 * rng.next_normal(),
        )];
        assert_eq!(observe(&mut p, k * 100, &o), None);
        assert!(!p.diagnostics().smoothed);
    }
}

/// `predict.reported_velocity_check` (default 0.4 m/s): the same scene, exact positions,
/// every person reporting their velocity with per-axis noise `vsigma`; whether the planner
/// ignored the reported velocities at the end, and its running disagreement.
fn checked(vsigma: f32, seed: u64) -> (bool, Option<f32>, f32) {
    let mut p = Box::new(Planner::new(PlannerConfig::default()).unwrap());
    let mut rng = SplitMix64::new(seed);
    for k in 0..50i64 {
        let ms = k * 100;
        let mut people = scene(ms, 0.0, &mut rng);
        for o in &mut people {
            // The scene's true velocities: the target 1 m/s along +x, walkers 0.8 m/s.
            let (vx, vy) = match o.id {
                1 => (1.0, 0.0),
                30 => (0.0, 0.0),
                id => {
                    let a = (id - 10) as f32;
                    (a.cos() * 0.8, a.sin() * 0.8)
                }
            };
            *o = o.with_velocity(
                vx + vsigma * rng.next_normal(),
                vy + vsigma * rng.next_normal(),
            );
        }
        observe(&mut p, ms, &people);
    }
    let d = p.diagnostics();
    let preds = p.predictions();
    let t = preds.target().map(|i| preds[i].velocity).unwrap();
    (
        d.reported_ignored,
        d.velocity_disagreement,
        (t.x - 1.0).hypot(t.y),
    )
}

#[test]
fn reported_velocities_are_ignored_while_they_disagree_with_the_positions() {
    assert_eq!(
        PlannerConfig::default().predict.reported_velocity_check,
        0.4
    );
    // Exact: used (the target's predicted velocity is its reported one).
    let (ignored, d, err) = checked(0.0, 1);
    assert!(!ignored && d.unwrap() < 0.05 && err < 1e-4, "{d:?} {err}");
    // A poor tracker (σ 1 m/s): ignored, the velocity from the exact positions instead.
    let (ignored, d, err) = checked(1.0, 2);
    assert!(ignored && d.unwrap() >= 0.4 && err < 0.05, "{d:?} {err}");
    // The check off: used, however poor.
    let mut cfg = PlannerConfig::default();
    cfg.predict.reported_velocity_check = 0.0;
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let people = [PersonObs::new(1, 2.0, 0.0).with_velocity(3.0, 0.0)];
    observe(&mut p, 0, &people);
    assert!(!p.diagnostics().reported_ignored);
    assert_eq!(p.diagnostics().velocity_disagreement, None);
}
