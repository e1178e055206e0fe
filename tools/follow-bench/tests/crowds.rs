//! Tests of the crowd benchmark: the recording loader, interpolation, the episode rule,
//! the at-fault contact rule and determinism.

use adap_rpf::{Command, PlannerConfig};
use follow_bench::crowd::{self, eligibility, Eligibility};
use follow_bench::crowd_predict;
use follow_bench::crowds::{
    contact_at_fault, episode_of, episodes, run_episode, run_method, CrowdEpisode, CrowdOptions,
};
use follow_bench::geom::V2;
use follow_bench::methods::{Constant, Method};
use follow_bench::observe::ObservationMode;
use std::path::PathBuf;

/// The recordings: `CROWDS_DATA`, else `../../../shared/crowds` from the crate, else
/// `shared/crowds` found upward.
fn data_dir() -> Option<PathBuf> {
    if let Ok(d) = std::env::var("CROWDS_DATA") {
        return Some(PathBuf::from(d));
    }
    let mut d = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let c = d.join("../../../shared/crowds");
    if c.is_dir() {
        return Some(c);
    }
    loop {
        let c = d.join("shared/crowds");
        if c.is_dir() {
            return Some(c);
        }
        if !d.pop() {
            return None;
        }
    }
}

/// A straight walker: pedestrian `id` from frame `f0`, `n` samples, from `from` at `v` m/s
/// along x, as file rows.
fn walker(id: u32, f0: i64, n: usize, from: (f64, f64), v: f64) -> Vec<(i64, u32, f64, f64)> {
    (0..n)
        .map(|i| (f0 + 10 * i as i64, id, from.0 + v * 0.4 * i as f64, from.1))
        .collect()
}

fn text(mut rows: Vec<(i64, u32, f64, f64)>) -> String {
    rows.sort_by_key(|r| (r.0, r.1));
    rows.iter()
        .map(|r| format!("{}\t{}.0\t{:.4}\t{:.4}\n", r.0, r.1, r.2, r.3))
        .collect()
}

#[test]
fn a_good_file_loads_in_both_number_styles() {
    let t = "780\t1.0\t8.46\t3.59\n780\t2.0\t9.57\t3.79\n790\t1.0\t8.99\t3.99\n\
             790.0 2.0 10.0 3.8\n\n800.0\t1.0\t9.5\t4.1\n";
    let r = crowd::parse(t, "mini.txt").unwrap();
    assert_eq!(r.tracks.len(), 2);
    let a = &r.tracks[0];
    assert_eq!((a.id, a.first_frame, a.samples.len()), (1, 780, 3));
    assert_eq!(a.samples[2], V2::new(9.5, 4.1));
    assert!((a.t_start() - 31.2).abs() < 1e-9);
    assert!((a.duration() - 0.8).abs() < 1e-9);
    assert_eq!(r.tracks[1].samples.len(), 2);
    assert_eq!(r.max_simultaneous(), 2);
}

#[test]
fn each_kind_of_bad_file_is_refused_naming_file_and_line() {
    let good = "0\t1\t0.0\t0.0\n";
    let cases: [(&str, usize, &str); 9] = [
        ("0\t1\t0.0\n", 1, "expected 4 columns"),
        ("0\t1\t0.0\t0.0\t5\n", 1, "expected 4 columns"),
        ("0\t1\tabc\t0.0\n", 1, "column 3 (x): `abc` is not a number"),
        ("0\t1\t0.0\tNaN\n", 1, "column 4 (y)"),
        (
            "10\t1\t0.0\t0.0\n0\t2\t1.0\t0.0\n",
            2,
            "frames must not decrease",
        ),
        ("0\t1.5\t0.0\t0.0\n", 1, "column 2 (pedestrian id)"),
        ("0\t5\t0.0\t0.0\n0\t5\t1.0\t0.0\n", 2, "appears twice"),
        ("0\t5\t0.0\t0.0\n30\t5\t1.0\t0.0\n", 2, "no gaps"),
        ("0\t1\t1e9\t0.0\n", 1, "beyond"),
    ];
    for (t, line, msg) in cases {
        let e = crowd::parse(&format!("{good}{t}"), "bad.txt").unwrap_err();
        assert_eq!(e.line, Some(line + 1), "{t:?}: {e}");
        assert!(e.message.contains(msg), "{t:?}: {e}");
        let shown = e.to_string();
        assert!(
            shown.starts_with(&format!("bad.txt:{}: ", line + 1)),
            "{shown}"
        );
    }
    let e = crowd::parse("\n\n", "empty.txt").unwrap_err();
    assert_eq!((e.line, e.message.as_str()), (None, "no rows"));
    // Through the file loader: the path is named; not UTF-8 is refused.
    let dir = std::env::temp_dir().join(format!("crowds-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("x.txt");
    std::fs::write(&p, b"0\t1\t0.0\t0.0\n0\t1\t\xff\t0\n").unwrap();
    let e = crowd::load_file(&p).unwrap_err();
    assert!(e.to_string().contains("x.txt"), "{e}");
    std::fs::write(&p, "0\t1\t0.0\t0.0\n10\t1\t0.4\n").unwrap();
    let e = crowd::load_file(&p).unwrap_err();
    assert!(
        e.to_string()
            .ends_with("x.txt:2: expected 4 columns (frame, pedestrian id, x, y), found 3"),
        "{e}"
    );
    assert!(crowd::load_dir(&dir).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_time_base_is_per_file_and_eth_is_6_frame_ids_per_0_4_s() {
    // A given time base scales every time of the file: samples 10 frame ids apart are
    // 10·frame_s apart.
    let rows = text(walker(7, 780, 3, (1.0, 2.0), 1.0));
    let r = crowd::parse_with_time_base(&rows, "w", crowd::ETH_SECONDS_PER_FRAME_ID).unwrap();
    let t = &r.tracks[0];
    assert!((t.t_start() - 52.0).abs() < 1e-9, "{}", t.t_start());
    assert!((t.sample_dt() - 0.4 * 10.0 / 6.0).abs() < 1e-12);
    assert!((t.duration() - 0.8 * 10.0 / 6.0).abs() < 1e-9);
    let mid = t.at(t.t_start() + t.sample_dt() / 2.0).unwrap();
    assert!((mid.x - 1.2).abs() < 1e-9, "{mid:?}");
    assert!(crowd::parse_with_time_base(&rows, "w", 0.0).is_err());
    assert!((crowd::parse(&rows, "w").unwrap().frame_s - 0.04).abs() < 1e-15);
    // The shared files: ETH (Social-GAN's biwi_eth.txt, recognised by its SHA-256) has the
    // original annotation's 0.4 s per 6 frame ids, the others 0.4 s per 10; with that, people
    // walk at walking speed in every scene (with 0.4 s per 10 frame ids ETH's median was
    // 2.49 m/s).
    if let Some(d) = data_dir() {
        for (scene, frame_s) in [
            ("eth", crowd::ETH_SECONDS_PER_FRAME_ID),
            ("hotel", 0.04),
            ("univ", 0.04),
            ("zara1", 0.04),
        ] {
            let r = crowd::load_file(&d.join(format!("{scene}.txt"))).unwrap();
            assert!(
                (r.frame_s - frame_s).abs() < 1e-12,
                "{scene}: {}",
                r.frame_s
            );
            let v = r.median_walking_speed();
            assert!(
                (0.7..=1.6).contains(&v),
                "{scene}: median walking speed {v} m/s"
            );
            // Read at the default time base, ETH is the one the plausibility warning flags.
            let text = std::fs::read_to_string(d.join(format!("{scene}.txt"))).unwrap();
            let v = crowd::parse(&text, scene).unwrap().median_walking_speed();
            assert_eq!(
                v > crowd::MAX_PLAUSIBLE_WALKING_SPEED,
                scene == "eth",
                "{scene}: {v} m/s at 0.4 s per 10 frame ids"
            );
        }
    }
}

#[test]
fn interpolation_to_10_hz() {
    let r = crowd::parse(&text(walker(7, 100, 3, (1.0, 2.0), 1.0)), "w").unwrap();
    let t = &r.tracks[0];
    let t0 = 100.0 * 0.04;
    // On samples, between them (linear), at the ends, outside.
    assert_eq!(t.at(t0), Some(V2::new(1.0, 2.0)));
    let p = t.at(t0 + 0.1).unwrap();
    assert!(
        (p.x - 1.1).abs() < 1e-9 && (p.y - 2.0).abs() < 1e-12,
        "{p:?}"
    );
    let p = t.at(t0 + 0.7).unwrap();
    assert!((p.x - 1.7).abs() < 1e-9, "{p:?}");
    assert!((t.at(t0 + 0.8).unwrap().x - 1.8).abs() < 1e-9);
    assert_eq!(t.at(t0 - 0.1), None);
    assert_eq!(t.at(t0 + 0.9), None);
    assert_eq!(t.at(f64::NAN), None);
    // Entry/exit extrapolation at the first / last velocity, only within the pad.
    let p = t.at_padded(t0 - 1.0, 2.0).unwrap();
    assert!((p.x - 0.0).abs() < 1e-9, "{p:?}");
    let p = t.at_padded(t0 + 1.8, 2.0).unwrap();
    assert!((p.x - 2.8).abs() < 1e-9, "{p:?}");
    assert_eq!(t.at_padded(t0 - 2.5, 2.0), None);
    assert_eq!(t.at_padded(t0 - 0.5, 0.0), None);
    // A real file interpolates within its samples.
    if let Some(d) = data_dir() {
        let r = crowd::load_file(&d.join("zara1.txt")).unwrap();
        for tr in r.tracks.iter().take(20) {
            for w in tr.samples.windows(2).take(5) {
                let k = tr.samples.iter().position(|s| *s == w[0]).unwrap();
                let tm = tr.t_start() + 0.4 * k as f64 + 0.2;
                let m = tr.at(tm).unwrap();
                let mid = (w[0] + w[1]) / 2.0;
                assert!(m.dist(mid) < 1e-9);
            }
        }
    }
}

#[test]
fn the_episode_rule() {
    let mut rows = walker(1, 0, 21, (0.0, 0.0), 1.0); // 8 s, 8 m: a target
    rows.extend(walker(2, 0, 20, (0.0, 5.0), 1.0)); // 7.6 s: too short
    rows.extend(walker(3, 0, 40, (0.0, 10.0), 0.25)); // 15.6 s but 3.9 m: too close
                                                      // Stands for 1.2 s, then walks 10 m: still at the start.
    let mut still: Vec<_> = (0..4).map(|i| (10 * i, 4, 0.0, 15.0)).collect();
    still.extend(walker(4, 40, 25, (0.0, 15.0), 1.0));
    rows.extend(still);
    let r = crowd::parse(&text(rows), "rule").unwrap();
    let e: Vec<Eligibility> = r.tracks.iter().map(eligibility).collect();
    assert_eq!(
        e,
        [
            Eligibility::Target,
            Eligibility::TooShort,
            Eligibility::TooClose,
            Eligibility::StillAtStart
        ]
    );
    let (eps, skipped) = episodes(&r, 0.0);
    assert_eq!(eps.len(), 1);
    assert!(skipped.is_empty());
    let ep = &eps[0];
    assert_eq!((ep.target, ep.steps), (1, 80));
    // The robot starts 1.5 m behind, on the target's heading.
    assert!((ep.robot.0 + 1.5).abs() < 1e-9 && ep.robot.1.abs() < 1e-9);
    assert!(ep.robot.2.abs() < 1e-9);
    // Someone standing at the robot's start: skipped and counted, naming them.
    let mut rows = walker(1, 0, 21, (0.0, 0.0), 1.0);
    rows.extend((0..5).map(|i| (10 * i, 9, -1.3, 0.1)));
    let r = crowd::parse(&text(rows), "overlap").unwrap();
    let (eps, skipped) = episodes(&r, 0.0);
    assert!(eps.is_empty());
    assert_eq!((skipped[0].target, skipped[0].overlaps), (1, 9));
    // Every real episode satisfies the rule and starts clear of everyone.
    if let Some(d) = data_dir() {
        for r in crowd::load_dir(&d).unwrap() {
            let (eps, skipped) = episodes(&r, 2.0);
            assert_eq!(eps.len() + skipped.len(), crowd::targets(&r).len());
            for ep in &eps {
                let t = &r.tracks[ep.target_index];
                assert!(t.duration() >= 8.0 && t.displacement() >= 5.0);
            }
        }
    }
}

fn oracle() -> CrowdOptions {
    CrowdOptions {
        observation: ObservationMode::Oracle,
        edge_pad_s: 0.0,
        ..CrowdOptions::default()
    }
}

#[test]
fn the_at_fault_rule() {
    let cfg = PlannerConfig::default();
    // The target walks away along +x; a pedestrian runs up from behind along the robot's
    // line into it. A robot standing still is hit, not at fault; the replay goes on.
    let mut rows = walker(1, 0, 25, (0.0, 0.0), 1.0);
    rows.extend(walker(2, 0, 25, (-6.0, 0.0), 1.6));
    let r = crowd::parse(&text(rows), "hit").unwrap();
    let ep = episode_of(&r, 0, 0.0).unwrap();
    let still = run_episode(&r, &ep, Box::new(Constant(Command::ZERO)), &cfg, &oracle());
    let m = still.metrics;
    assert!(m.contact_steps > 0, "{m:?}");
    assert!(!m.at_fault);
    assert_eq!(
        m.bench.steps, ep.steps,
        "a not-at-fault contact does not end the replay"
    );
    assert_eq!(m.bench.cv, 0.0, "CVR counts every contact");
    assert!(m.min_clearance_m <= 0.0);
    // A robot driving at 1 m/s into a standing person: at fault, toward them, and the
    // episode ends there.
    let mut rows = walker(1, 0, 25, (0.0, 3.0), 1.0);
    rows.extend((0..25).map(|i| (10 * i, 2, 2.0, 0.0)));
    let r = crowd::parse(&text(rows), "drive").unwrap();
    let ep = CrowdEpisode {
        scene: "drive".into(),
        target: 1,
        target_index: 0,
        t0: 0.0,
        steps: 80,
        robot: (0.0, 0.0, 0.0),
    };
    let o = run_episode(
        &r,
        &ep,
        Box::new(Constant(Command { v: 1.0, omega: 0.0 })),
        &cfg,
        &oracle(),
    );
    let m = o.metrics;
    assert!(m.at_fault && m.at_fault_toward, "{m:?}");
    assert_eq!(m.at_fault_with, Some(2));
    assert!(m.at_fault_speed > 0.1);
    assert!(m.bench.steps < ep.steps);
    assert_eq!(m.ts, 0.0);
    // Slower than 0.1 m/s into a person standing closer: a contact, not at fault.
    let mut rows = walker(1, 0, 25, (0.0, 3.0), 1.0);
    rows.extend((0..25).map(|i| (10 * i, 2, 1.3, 0.0)));
    let r = crowd::parse(&text(rows), "creep").unwrap();
    let o = run_episode(
        &r,
        &ep,
        Box::new(Constant(Command {
            v: 0.09,
            omega: 0.0,
        })),
        &cfg,
        &oracle(),
    );
    assert!(
        o.metrics.contact_steps > 0 && !o.metrics.at_fault,
        "{:?}",
        o.metrics
    );
}

#[test]
fn a_person_walking_into_a_moving_robot_is_not_its_fault() {
    let cfg = PlannerConfig::default();
    let ep = CrowdEpisode {
        scene: "rule".into(),
        target: 1,
        target_index: 0,
        t0: 0.0,
        steps: 80,
        robot: (0.0, 0.0, 0.0),
    };
    let drive = |v: f64| {
        Box::new(Constant(Command {
            v: v as f32,
            omega: 0.0,
        }))
    };
    // Overtaken from behind: the robot drives at 0.5 m/s, a runner at 2 m/s comes up behind
    // along its line and through it. A moving contact (the speed-only rule), not at fault;
    // the replay goes on to the end.
    let mut rows = walker(1, 0, 25, (1.5, 3.0), 1.0);
    rows.extend(walker(2, 0, 25, (-4.0, 0.0), 2.0));
    let r = crowd::parse(&text(rows), "overtaken").unwrap();
    let m = run_episode(&r, &ep, drive(0.5), &cfg, &oracle()).metrics;
    assert!(m.moving_contact && m.contact_steps > 0, "{m:?}");
    assert!(!m.at_fault, "{m:?}");
    assert_eq!(m.bench.steps, ep.steps);
    assert_eq!(m.ts_no_moving_contact, 0.0);
    // Head-on: the robot drives at 1 m/s into someone walking toward it: at fault, toward.
    let mut rows = walker(1, 0, 25, (1.5, 3.0), 1.0);
    rows.extend(walker(2, 0, 25, (4.0, 0.0), -1.0));
    let r = crowd::parse(&text(rows), "head-on").unwrap();
    let m = run_episode(&r, &ep, drive(1.0), &cfg, &oracle()).metrics;
    assert!(m.at_fault && m.at_fault_toward && m.moving_contact, "{m:?}");
    assert_eq!(m.at_fault_with, Some(2));
    assert!(m.bench.steps < ep.steps);
    // The same person walking beside the robot's line, 1 m aside: no contact at all.
    let mut rows = walker(1, 0, 25, (1.5, 3.0), 1.0);
    rows.extend(walker(2, 0, 25, (4.0, 1.0), -1.0));
    let r = crowd::parse(&text(rows), "beside").unwrap();
    let m = run_episode(&r, &ep, drive(1.0), &cfg, &oracle()).metrics;
    assert!(!m.moving_contact && m.contact_steps == 0, "{m:?}");
    // Someone who appears (first sample, no entry extrapolation) right in front of the
    // moving robot 0.1 s before the contact: the planner could not have seen them, not at
    // fault. The same person there from the start, standing: at fault.
    let mut rows = walker(1, 0, 25, (1.5, 3.0), 1.0);
    rows.extend((3..25).map(|i| (10 * i, 2, 2.0, 0.0)));
    let r = crowd::parse(&text(rows), "appears").unwrap();
    let m = run_episode(&r, &ep, drive(1.0), &cfg, &oracle()).metrics;
    assert!(m.moving_contact && !m.at_fault, "{m:?}");
    let mut rows = walker(1, 0, 25, (1.5, 3.0), 1.0);
    rows.extend((0..25).map(|i| (10 * i, 2, 2.0, 0.0)));
    let r = crowd::parse(&text(rows), "stands").unwrap();
    let m = run_episode(&r, &ep, drive(1.0), &cfg, &oracle()).metrics;
    assert!(m.at_fault && m.at_fault_toward, "{m:?}");
    // The rule itself: a stopped robot is never at fault; a moving one is when it closes
    // on the person or the person stands.
    let mut robot = follow_bench::sim::Robot {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
        v: 0.05,
        omega: 0.0,
    };
    let walking = V2::new(-1.0, 0.0);
    assert_eq!(
        contact_at_fault(&robot, V2::new(0.8, 0.0), walking),
        (false, false)
    );
    robot.v = 1.0;
    assert_eq!(
        contact_at_fault(&robot, V2::new(0.8, 0.0), walking),
        (true, true)
    );
    assert_eq!(
        contact_at_fault(&robot, V2::new(-0.3, 0.0), walking),
        (false, false)
    );
    assert_eq!(
        contact_at_fault(&robot, V2::new(-0.3, 0.0), V2::ZERO),
        (true, false)
    );
    assert_eq!(
        contact_at_fault(&robot, V2::new(0.25, 0.5), walking),
        (false, false)
    );
    robot.v = -0.5;
    assert_eq!(
        contact_at_fault(&robot, V2::new(-0.3, 0.0), walking),
        (true, true)
    );
}

/// Adap-RPF on `ep` twice, from scratch each time (determinism checks).
fn adap_twice(
    r: &crowd::Recording,
    ep: &follow_bench::crowds::CrowdEpisode,
    cfg: &PlannerConfig,
    opt: &CrowdOptions,
) -> (
    follow_bench::crowds::CrowdMetrics,
    follow_bench::crowds::CrowdMetrics,
) {
    let run = || {
        run_method(r, ep, Method::AdapRpf, cfg, opt)
            .unwrap()
            .metrics
    };
    (run(), run())
}

#[test]
fn episodes_are_deterministic() {
    let d = data_dir().expect("the ETH/UCY recordings: ../shared/crowds, or set CROWDS_DATA (a missing data set is a failure, not a skip)");
    let r = crowd::load_file(&d.join("hotel.txt")).unwrap();
    let (eps, _) = episodes(&r, 2.0);
    let cfg = PlannerConfig::default();
    for mode in [ObservationMode::Benchmark, ObservationMode::Noisy] {
        let opt = CrowdOptions {
            observation: mode,
            ..CrowdOptions::default()
        };
        for ep in eps.iter().take(3) {
            let (a, b) = adap_twice(&r, ep, &cfg, &opt);
            let strip = |mut m: follow_bench::crowds::CrowdMetrics| {
                m.bench.apt_ms = 0.0;
                m
            };
            assert_eq!(strip(a), strip(b), "{mode:?} {}", ep.target);
        }
    }
}

#[test]
fn cvm_error_on_the_literature_protocol_is_in_the_published_range() {
    let d = data_dir().expect("the ETH/UCY recordings: ../shared/crowds, or set CROWDS_DATA (a missing data set is a failure, not a skip)");
    let cfg = PlannerConfig::default();
    let cvm = adap_rpf::predict::ConstantVelocity::new(cfg.predict.velocity, 2);
    // Social GAN's "Linear" baseline (ETH 1.33/2.94, HOTEL 0.39/0.72, UNIV 0.82/1.59,
    // ZARA1 0.62/1.21 m);
    // a constant-velocity model should land at or below it.
    for (scene, ade, fde) in follow_bench::crowd_cli::PUBLISHED_LINEAR {
        let r = crowd::load_file(&d.join(format!("{scene}.txt"))).unwrap();
        let e = crowd_predict::literature(&r, &cvm);
        assert!(e.windows > 100, "{scene}: {e:?}");
        assert!(
            e.ade_m <= ade * 1.1 && e.ade_m >= ade * 0.4,
            "{scene}: ADE {}",
            e.ade_m
        );
        assert!(
            e.fde_m <= fde * 1.1 && e.fde_m >= fde * 0.4,
            "{scene}: FDE {}",
            e.fde_m
        );
    }
}

#[test]
fn a_generated_crowd_scene_runs_through_the_replay() {
    use follow_bench::synth_crowd::{generate, SynthParams};
    let p = SynthParams {
        duration_s: 60.0,
        ..SynthParams::new(3, 8)
    };
    let r = crowd::parse(&generate(&p), "synth").expect("the generated scene loads");
    let (eps, _) = episodes(&r, 2.0);
    assert!(eps.len() >= 5, "{} episodes", eps.len());
    let cfg = PlannerConfig::default();
    let opt = CrowdOptions::default();
    let mut succeeded = 0;
    for ep in eps.iter().take(5) {
        let (a, b) = adap_twice(&r, ep, &cfg, &opt);
        assert_eq!(a.ts, b.ts, "target {}", ep.target);
        assert_eq!(a.min_clearance_m, b.min_clearance_m, "target {}", ep.target);
        assert!(
            !a.at_fault,
            "target {}: at-fault contact in a sparse scene",
            ep.target
        );
        succeeded += a.ts as u32;
    }
    // Eight people on a 16 × 14 m plaza: the planner keeps most targets in view.
    assert!(succeeded >= 4, "{succeeded} of 5 followed to the end");
}
