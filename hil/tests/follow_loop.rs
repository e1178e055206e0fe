//! The HIL suite's `follow` scenarios without the VM: the firmware loop on in-memory
//! transports (the same `Firmware` the binary runs, configured from `hil/config/hil.toml`),
//! the Scout Mini model, and the crowd world with its noisy detector, in simulated time.
//! The VM's timing is not repeatable, so each scenario is run under several seeded timing
//! perturbations like the VM's: the world's ticks jitter by ±15 ms, the plan's compute
//! time is mostly short with a tail past the release offset (the fallback command then goes
//! out). Every run must meet the HIL case's own criteria. Deterministic: a failure here
//! repeats, with the seed that shows it.

use adap_rpf::control::{Firmware, InlinePlanner, MemUdp, SimRobot};
use adap_rpf::drive::sim::{Params, ScoutMini};
use adap_rpf::io::config::FileConfig;
use adap_rpf::wire::{Key, Sender, MAX_DATAGRAM};
use adap_rpf::{Instant, Planner};
use follow_bench::observe::ObservationMode;
use hil::world::{scenario, Rng, Sensor};

const WALL0: i64 = 1_800_000_000_000_000;
/// The in-range band and the collision distance of `crowd-world`.
const IN_RANGE: (f64, f64) = (0.45, 3.0);
const COLLISION: f64 = 0.40;

/// What `crowd-world` reports of one run.
#[derive(Debug)]
struct Run {
    in_range: f64,
    visible: f64,
    collisions: u32,
    path: f64,
    d_max: f64,
    overruns: u32,
    restarts: u32,
}

/// One `seconds` run of scenario `name`/`seed` under timing perturbation `timing` (0: no
/// jitter, 5 ms plans).
fn run(name: &str, seed: u64, timing: u64, seconds: f64) -> Run {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/config/hil.toml");
    let file = FileConfig::load(path).expect("hil.toml loads");
    let v = file.validate().expect("hil.toml validates");
    let key = Key::new(b"the follow-loop test key, 32 B..").unwrap();
    let mut fw = Firmware::new(v.params, key.clone(), v.allow, Instant::from_micros(0));
    let mut robot = SimRobot::new(ScoutMini::new(Params::SCOUT_MINI, Instant::from_micros(0)));
    let mut udp = MemUdp::default();
    let mut exec = InlinePlanner::new(Planner::new(file.planner).unwrap(), 5_000);
    let mut sender = Sender::new(key, 1);
    let sc = scenario(name, seed).unwrap();
    let mut sensor = Sensor::new(ObservationMode::Noisy, seed, 0.1);
    let mut rng = Rng::new(timing);
    let src = "127.0.0.1:5000".parse().unwrap();
    let mut buf = [0u8; MAX_DATAGRAM];
    // The world starts once the firmware runs, as `hil::rig::following` starts it.
    let t0 = 200_000i64;
    let end = t0 + (seconds * 1e6) as i64;
    let mut next_world = t0;
    let mut now = 0i64;
    let (mut ticks, mut inr, mut vis, mut collisions) = (0u32, 0u32, 0u32, 0u32);
    let (mut d_max, mut walked, mut in_collision) = (0f64, 0f64, false);
    let mut last = robot.scout().pose();
    let mut restarts = 0;
    let mut planned = fw.counters().planned_releases;
    while now < end {
        let deadline = fw.next_deadline().micros;
        let world_tick = next_world <= deadline;
        now = if world_tick { next_world } else { deadline }.max(now);
        if world_tick {
            let pose = robot.scout().pose();
            walked += ((pose.0 - last.0).powi(2) + (pose.1 - last.1).powi(2)).sqrt();
            last = pose;
            let t = (now - t0) as f64 * 1e-6;
            let mut clear = f64::INFINITY;
            for p in &sc.people {
                let (q, _) = p.at(t);
                let d = ((q.0 - pose.0).powi(2) + (q.1 - pose.1).powi(2)).sqrt();
                clear = clear.min(d);
                if p.id == sc.target_id {
                    inr += u32::from((IN_RANGE.0..=IN_RANGE.1).contains(&d));
                    d_max = d_max.max(d);
                }
            }
            if clear < COLLISION && !in_collision {
                collisions += 1;
            }
            in_collision = clear < COLLISION;
            vis += u32::from(sensor.observe(&sc, t, pose));
            let msg = sensor.message(pose, sc.target_id);
            let n = sender.tracks(&msg, WALL0 + now, &mut buf).unwrap();
            assert!(udp.inject(&buf[..n], src));
            ticks += 1;
            let jitter = if timing > 0 {
                rng.uni(-15e3, 15e3)
            } else {
                0.0
            };
            next_world += 100_000 + jitter as i64;
        } else if timing > 0 {
            // The next plan's compute time: the VM's spread, 3 % past the release offset.
            let u = rng.uni(0.0, 1.0);
            exec.delay_us = if u < 0.9 {
                rng.uni(2e3, 12e3)
            } else if u < 0.97 {
                rng.uni(12e3, 19e3)
            } else {
                rng.uni(21e3, 60e3)
            } as i64;
        }
        let _ = fw.tick(
            Instant::from_micros(now),
            WALL0 + now,
            &mut robot,
            &mut udp,
            &mut exec,
        );
        let p = fw.counters().planned_releases;
        if p != planned {
            planned = p;
            restarts += u32::from(exec.planner.mppi().stats().restarted);
        }
    }
    Run {
        in_range: f64::from(inr) / f64::from(ticks),
        visible: f64::from(vis) / f64::from(ticks),
        collisions,
        path: walked,
        d_max,
        overruns: fw.gate().overruns(),
        restarts,
    }
}

/// The HIL case's criteria (`hil/src/cases/follow.rs`), over the same 16 s, for every
/// scenario under 12 timing perturbations each. Without MPPI's restart group
/// (`mppi.restart_samples = 0`) crowd#13 fails 3 of these 12 (8 of 24 perturbations when
/// it was found: the robot went the long way round an oncoming person whose first, noisy
/// velocity estimate pointed at its path, and fell ~2 m behind: in range 0.71–0.84,
/// farthest 3.6–3.8 m), as the VM did now and then.
#[test]
fn the_hil_follow_scenarios_pass_under_timing_jitter() {
    let mut fails = Vec::new();
    for (name, seed) in [
        ("straight", 11u64),
        ("turns", 12),
        ("crowd", 13),
        ("stop-go", 14),
    ] {
        let mut line = format!("{name}#{seed}:");
        let mut restarts = 0;
        for timing in 1..=12u64 {
            let r = run(name, seed, timing, 16.0);
            line += &format!(" {:.2}/{:.1}", r.in_range, r.d_max);
            restarts += r.restarts;
            let ok = r.in_range >= 0.8 && r.visible >= 0.95 && r.collisions == 0 && r.path >= 3.0;
            if !ok {
                fails.push(format!("{name}#{seed} timing {timing}: {r:?}"));
            }
        }
        println!("{line}  (in range / farthest m per timing seed; {restarts} restarts)");
    }
    assert!(fails.is_empty(), "{fails:#?}");
}

/// The loop is exactly repeatable under a timing perturbation: two runs of the same one
/// agree to the bit (within this process), and the perturbation does overrun plans.
#[test]
fn the_follow_loop_is_deterministic() {
    let a = run("crowd", 13, 3, 6.0);
    let b = run("crowd", 13, 3, 6.0);
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert!(
        a.overruns > 0,
        "the timing perturbation overran no plan: {a:?}"
    );
}
