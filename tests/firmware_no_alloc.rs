//! The whole firmware loop iteration (authenticate + decode tracks → plan → watchdog →
//! encode CAN → send; telemetry encode + send; logging) performs no heap allocation after
//! start-up. A per-thread counting global allocator (`common::counting_alloc`: the test
//! harness's own threads do not count) over 5000 I/O ticks = 1000 planning cycles.

use adap_rpf::control::{Firmware, FirmwareParams, InlinePlanner, MemUdp, SimRobot};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Sender, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Instant, Millis, Planner, PlannerConfig, Pose2};

mod common;

use common::counting_alloc::{counted, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_counter_sees_allocations() {
    let (_, n, _) = counted(|| std::hint::black_box(vec![1u8; 10]));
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
                let _ = msg
                    .tracks
                    .push(WireTrack::new(7, 1.5 + 0.8 * t, 0.2 * (t * 0.5).sin()));
                let _ = msg.tracks.push(WireTrack::new(8, 3.0, 1.0));
                let _ = msg.tracks.push(WireTrack {
                    id: 9,
                    x: 2.0 + 0.8 * t,
                    y: -1.0,
                    velocity: Some([0.8, 0.0]),
                    confidence: Some(0.9),
                });
                let n = sender
                    .tracks(&msg, wall0 + ms * 1000 - 3000, &mut buf)
                    .unwrap();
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
    let ((), allocs, _) = counted(|| run(100, 5000));
    assert_eq!(allocs, 0, "heap allocations in 5000 loop ticks");
    assert!(
        fw.counters().planned_releases >= 1000,
        "{:?}",
        fw.counters()
    );
    assert!(fw.counters().telemetry_sent >= 1000);
    assert!(fw.receiver().counters().replayed >= 100);
    assert!(fw.driver().in_control());
    assert!(
        robot.velocity.0 > 0.1,
        "the robot follows: {:?}",
        robot.velocity
    );
}

/// The binary's own loop: OS monotonic clock with absolute sleeps, a real UDP socket over
/// loopback (tracks in, telemetry out), the planner on its thread, the allocation-free
/// logger. Only this thread is counted (the planner thread runs `Planner::update`, whose own
/// zero-allocation test is the planner's).
#[test]
fn no_allocation_in_the_os_loop_with_udp_and_planner_thread() {
    use adap_rpf::control::TimingConfig;
    use adap_rpf::io::clock::{wall_us, MonoClock};
    use adap_rpf::io::plan_thread::ThreadPlanner;
    use adap_rpf::io::udp::UdpTransport;
    adap_rpf::io::logger::init(log::LevelFilter::Warn);
    let key = Key::new(&[0x24; 32]).unwrap();
    let mut allow = AllowList::new();
    allow.push("127.0.0.1".parse().unwrap()).unwrap();
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_nonblocking(true).unwrap();
    let params = FirmwareParams {
        // Faster than on the robot so that 1000 ticks take 5 s.
        timing: TimingConfig {
            io_period_ms: Millis::new(5),
            plan_period_ms: Millis::new(25),
            min_plan_interval_ms: Millis::new(20),
            release_offset_ms: Millis::new(15),
        },
        telemetry: Some(sink.local_addr().unwrap()),
        ..Default::default()
    };
    let mut cfg = PlannerConfig::default();
    cfg.mppi.samples = 100;
    let clock = MonoClock::new();
    let mut exec = ThreadPlanner::spawn(Planner::new(cfg).unwrap(), clock, || {}).unwrap();
    let mut udp = UdpTransport::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let to = udp.local_addr().unwrap();
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut fw = Firmware::new(params, key.clone(), allow, clock.now().add_micros(5000));
    let mut robot = SimRobot::default();
    let mut sender = Sender::new(key, 1);
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut sinkbuf = [0u8; 2048];
    let mut msg = TrackMsg::new(Pose2::default(), Some(7));
    let mut run = |ticks: u32| {
        let mut done = 0;
        let mut sent_this_tick = false;
        while done < ticks {
            // As the binary: sleep to the next deadline, waking early on a datagram.
            udp.wait_readable(&clock, fw.next_deadline());
            if done % 5 == 0 && !sent_this_tick {
                sent_this_tick = true;
                msg.tracks.clear();
                let _ = msg.tracks.push(WireTrack::new(7, 2.0, 0.3));
                let _ = msg.tracks.push(WireTrack::new(8, 3.0, -1.0));
                let n = sender.tracks(&msg, wall_us(), &mut buf).unwrap();
                tx.send_to(&buf[..n], to).unwrap();
            }
            if fw
                .tick(clock.now(), wall_us(), &mut robot, &mut udp, &mut exec)
                .is_some_and(|e| e.io_tick.is_some())
            {
                done += 1;
                sent_this_tick = false;
            }
            while sink.recv_from(&mut sinkbuf).is_ok() {}
        }
    };
    run(40);
    let ((), allocs, _) = counted(|| run(1000));
    assert_eq!(allocs, 0, "heap allocations in 1000 OS-loop ticks");
    // 1040 ticks of 5 ms: about 208 planning cycles and 208 tracks datagrams. The bounds
    // leave a quarter for a loaded machine (late ticks, overrun cycles); the figures:
    println!(
        "OS loop: telemetry {} planned releases {} tracks {} ({:?})",
        fw.counters().telemetry_sent,
        fw.counters().planned_releases,
        fw.receiver().counters().tracks,
        fw.counters()
    );
    assert!(fw.counters().telemetry_sent >= 150, "{:?}", fw.counters());
    assert!(fw.counters().planned_releases >= 50, "{:?}", fw.counters());
    assert!(fw.receiver().counters().tracks >= 150);
}
