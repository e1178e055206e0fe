//! End-to-end latency of the binary's own loop, in process: the OS monotonic clock, a real
//! UDP socket over loopback, the planner on its thread, the default timing (20 ms I/O tick,
//! cycles started on the arrival of fresh tracks, release 5 ms after the start). Tracks come
//! at 10 Hz at a phase unrelated to the tick grid; the latency is the sender's timestamp of
//! the tracks → the release of the command planned from them (telemetry `latency_us`, taken
//! by the loop at the release, when the motion frame goes out).
//!
//! The safety case's target is p99 ≤ 15 ms on the host; the figures are printed with
//! "met" or "NOT met". The assertions are bounds that a loaded machine without real-time
//! priority cannot fail (about the release offset at least; the typical cycle within 25 ms
//! of it), so that the test never flakes; `HIL latency` measures the same in the VM.

mod common;

use adap_rpf::control::{Firmware, FirmwareParams, SimRobot};
use adap_rpf::io::clock::{wall_us, MonoClock};
use adap_rpf::io::plan_thread::ThreadPlanner;
use adap_rpf::io::udp::UdpTransport;
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Kind, Packet, Sender, TelemetryMsg, MAX_DATAGRAM};
use adap_rpf::{Planner, PlannerConfig};
use std::time::Duration;

#[test]
fn tracks_to_release_latency_of_the_in_process_loop() {
    let key = Key::new(&[0x31; 32]).unwrap();
    let mut allow = AllowList::new();
    allow.push("127.0.0.1".parse().unwrap()).unwrap();
    let sink = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    sink.set_nonblocking(true).unwrap();
    let params = FirmwareParams {
        telemetry: Some(sink.local_addr().unwrap()),
        ..Default::default()
    };
    let offset_ms = params.timing.release_offset_ms.get() as f64;
    let clock = MonoClock::new();
    let planner = Planner::new(PlannerConfig::default()).unwrap();
    let mut exec = ThreadPlanner::spawn(planner, clock, || {}).unwrap();
    let mut udp = UdpTransport::bind("127.0.0.1:0".parse().unwrap()).unwrap();
    let to = udp.local_addr().unwrap();
    let mut fw = Firmware::new(params, key.clone(), allow, clock.now().add_micros(3_000));
    let mut robot = SimRobot::default();

    // The track source: its own thread, 10 Hz, 7.3 ms off the loop's grid.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let source = {
        let stop = stop.clone();
        let key = key.clone();
        std::thread::spawn(move || {
            let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
            let mut sender = Sender::new(key, 1);
            let mut buf = [0u8; MAX_DATAGRAM];
            std::thread::sleep(Duration::from_micros(7_300));
            let t0 = std::time::Instant::now();
            let mut k = 0u32;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let m = common::firmware::walking_target(k);
                let n = sender.tracks(&m, wall_us(), &mut buf).unwrap();
                tx.send_to(&buf[..n], to).unwrap();
                k += 1;
                let next = t0 + Duration::from_millis(100) * k;
                std::thread::sleep(next.saturating_duration_since(std::time::Instant::now()));
            }
        })
    };

    let mut lat = Vec::new();
    let mut sinkbuf = [0u8; 2048];
    let end = clock.now().add_micros(4_000_000);
    while clock.now() < end {
        udp.wait_readable(&clock, fw.next_deadline());
        fw.tick(clock.now(), wall_us(), &mut robot, &mut udp, &mut exec);
        while let Ok((n, _)) = sink.recv_from(&mut sinkbuf) {
            let p = Packet::new_checked(&sinkbuf[..n]).unwrap();
            assert_eq!(p.kind(), Kind::Telemetry);
            let m = TelemetryMsg::parse(p.body()).unwrap();
            if m.status == 0 && m.latency_us > 0 {
                lat.push(m.latency_us as f64 / 1000.0);
            }
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    source.join().unwrap();
    lat.sort_by(|a, b| a.total_cmp(b));
    assert!(
        lat.len() >= 25,
        "{} planned cycles with tracks: {lat:?}",
        lat.len()
    );
    let q = |f: f64| lat[((lat.len() - 1) as f64 * f).round() as usize];
    println!(
        "LATENCY in-process loop, tracks -> release: p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms ({} cycles; release offset {offset_ms} ms; wake-ups between ticks {}, overruns {}); target p99 <= 15 ms {}",
        q(0.5),
        q(0.99),
        q(1.0),
        lat.len(),
        fw.counters().wakeups,
        fw.gate().overruns(),
        if q(0.99) <= 15.0 { "met" } else { "NOT met" }
    );
    // The start of a cycle is the instant the loop woke, which can precede the datagram's
    // arrival by the time the loop takes to reach its socket after waking for a tick: a
    // little under the offset is possible, far less means a wrong measurement.
    assert!(q(0.0) >= offset_ms - 3.0, "{lat:?}");
    assert!(q(0.5) <= offset_ms + 25.0, "{lat:?}");
    assert!(q(1.0) <= 500.0, "{lat:?}");
    assert!(
        fw.counters().wakeups >= 30,
        "the loop woke on arrivals: {:?}",
        fw.counters()
    );
    assert!(robot.velocity.0 > 0.05, "following: {:?}", robot.velocity);
}
