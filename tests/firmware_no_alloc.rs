//! The whole firmware loop iteration (authenticate + decode tracks → plan → watchdog →
//! encode CAN → send; telemetry encode + send; logging) performs no heap allocation after
//! start-up. A per-thread counting global allocator (the test harness's own threads do not
//! count) over 5000 I/O ticks = 1000 planning cycles.

use adap_rpf::io::{Firmware, FirmwareParams, InlinePlanner, MemUdp, SimRobot};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Sender, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Instant, Planner, PlannerConfig, Pose2};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ARMED.try_with(|a| {
            if a.get() {
                let _ = COUNT.try_with(|c| c.set(c.get() + 1));
            }
        });
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ARMED.try_with(|a| {
            if a.get() {
                let _ = COUNT.try_with(|c| c.set(c.get() + 1));
            }
        });
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn counted<R>(f: impl FnOnce() -> R) -> (R, u64) {
    COUNT.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (r, COUNT.with(|c| c.get()))
}

#[test]
fn the_counter_sees_allocations() {
    let (_, n) = counted(|| std::hint::black_box(vec![1u8; 10]));
    assert!(n >= 1, "the counting allocator must count");
}

#[test]
fn no_allocation_in_firmware_loop() {
    adap_rpf::io::logger::init(log::LevelFilter::Info);
    let key = Key::new(&[0x42; 32]).unwrap();
    let mut allow = AllowList::new();
    allow.push("127.0.0.1".parse().unwrap()).unwrap();
    let params = FirmwareParams {
        telemetry: Some("127.0.0.1:9".parse().unwrap()),
        log_commands: true, // one log line per release: the logger is exercised too
        ..Default::default()
    };
    let mut cfg = PlannerConfig::default();
    if cfg!(debug_assertions) {
        cfg.mppi.samples = 64; // debug builds are ~90x slower; release runs the default
    }
    let mut fw = Firmware::new(params, key.clone(), allow, Instant::from_millis(0));
    let mut exec = InlinePlanner::new(Planner::new(cfg).unwrap(), 2_000);
    let mut robot = SimRobot::default();
    let mut udp = MemUdp::default();
    let mut sender = Sender::new(key, 1);
    let src = "127.0.0.1:4000".parse().unwrap();
    let mut buf = [0u8; MAX_DATAGRAM];
    let wall0 = 1_800_000_000_000_000i64;
    let mut msg = TrackMsg::new(Pose2::default(), Some(7));
    let mut run = |from: i64, ticks: i64| {
        for k in from..from + ticks {
            let ms = k * 20;
            if k % 5 == 0 {
                // The target walks ahead, two bystanders: fresh message every 100 ms.
                let t = ms as f32 * 1e-3;
                msg.tracks.clear();
                let _ = msg.tracks.push(WireTrack::new(7, 1.5 + 0.8 * t, 0.2 * (t * 0.5).sin()));
                let _ = msg.tracks.push(WireTrack::new(8, 3.0, 1.0));
                let _ = msg.tracks.push(WireTrack {
                    id: 9,
                    x: 2.0 + 0.8 * t,
                    y: -1.0,
                    velocity: Some([0.8, 0.0]),
                    confidence: Some(0.9),
                });
                let n = sender.tracks(&msg, wall0 + ms * 1000 - 3000, &mut buf).unwrap();
                assert!(udp.inject(&buf[..n], src));
                if k % 50 == 0 {
                    udp.inject(&buf[..n], src); // a replay: rejected and logged
                }
            }
            fw.tick(
                Instant::from_millis(ms),
                wall0 + ms * 1000,
                &mut robot,
                &mut udp,
                &mut exec,
            )
            .unwrap();
        }
    };
    run(0, 100); // warm-up: start-up may allocate (logger, first-time paths)
    let ((), allocs) = counted(|| run(100, 5000));
    assert_eq!(allocs, 0, "heap allocations in 5000 loop ticks");
    assert!(fw.counters.planned_releases >= 1000, "{:?}", fw.counters);
    assert!(fw.counters.telemetry_sent >= 1000);
    assert!(fw.receiver().counters.replayed >= 100);
    assert!(fw.driver().in_control());
    assert!(robot.velocity.0 > 0.1, "the robot follows: {:?}", robot.velocity);
}
