//! CAN faults, through the real firmware loop (`Firmware::tick`) on in-memory transports
//! with simulated time. This kernel has no SocketCAN, so the bus is a [`FaultBus`] wrapped around the simulated Scout Mini; it
//! injects what SocketCAN would deliver or fail: error-frame storms (consumed by the
//! transport, nothing reaches the loop), bus-off (every send fails, no feedback), frames
//! with a wrong length, unknown ids, and feedback storms far above the per-tick bound.
//!
//! Every test checks the same safety rule after each tick, through [`Rig::tick`]: exactly
//! one 0x111 per tick, zero unless the driver is in control, within the velocity limits,
//! and never a step larger than the stop deceleration allows.

use adap_rpf::control::{
    CanBus, Firmware, FirmwareParams, MemUdp, PlanExec, PlanRequest, PlanResult, SimRobot,
};
use adap_rpf::drive::frame::{id, CanFrame};
use adap_rpf::drive::ControlState;
use adap_rpf::watchdog::{Fault, Reaction};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Sender, TelemetryMsg, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Command, Instant, Output, Pose2, Status};
use std::collections::VecDeque;

const WALL0: i64 = 1_800_000_000_000_000;
const SRC: &str = "10.1.1.1:5000";

fn key() -> Key {
    Key::new(b"fault-injection key of 32 bytes.").unwrap()
}

/// The simulated robot behind a bus that can fail.
#[derive(Default)]
struct FaultBus {
    robot: SimRobot,
    /// Frames delivered before the robot's own (storms, bad frames).
    extra: VecDeque<CanFrame>,
    /// Bus-off: sends fail, nothing is received.
    bus_off: bool,
    /// Error frames waiting: the transport consumes and counts them, the loop sees none.
    error_frames: u64,
    /// Error frames consumed.
    error_frames_seen: u64,
    /// The errors destroy the data frames (nothing from the robot gets through).
    destructive: bool,
    /// Frames handed to the loop.
    delivered: u64,
    /// 0x111 frames the loop tried to send this tick (sent or not).
    motion: Vec<CanFrame>,
    /// Sends that failed.
    failed: u64,
}

impl CanBus for FaultBus {
    fn recv(&mut self) -> Option<CanFrame> {
        // SocketCanBus reads error frames in its receive loop, counts them and goes on.
        while self.error_frames > 0 {
            self.error_frames -= 1;
            self.error_frames_seen += 1;
        }
        if self.bus_off {
            // Nothing crosses a bus-off bus: the robot's frames are lost.
            while self.robot.recv().is_some() {}
            return None;
        }
        if self.destructive {
            while self.robot.recv().is_some() {}
        }
        let f = self.extra.pop_front().or_else(|| self.robot.recv())?;
        self.delivered += 1;
        Some(f)
    }

    fn service(&mut self, now: Instant) {
        self.robot.service(now);
    }

    fn send(&mut self, f: &CanFrame) -> bool {
        if f.id == id::MOTION_COMMAND {
            self.motion.push(*f);
        }
        if self.bus_off {
            self.failed += 1;
            return false;
        }
        self.robot.send(f)
    }
}

/// A planner that always wants to drive fast and turn.
struct Eager(Option<PlanResult>);

impl PlanExec for Eager {
    fn start(&mut self, req: &PlanRequest) {
        self.0 = Some(PlanResult {
            cycle: req.cycle,
            finished: req.tick.add_micros(2000),
            output: Output {
                command: Command::new(1.2, 0.6),
                status: Status::Following,
            },
            telemetry: TelemetryMsg::default(),
        });
    }
    fn poll(&mut self) -> Option<PlanResult> {
        self.0.take()
    }
}

struct Rig {
    fw: Firmware,
    bus: FaultBus,
    udp: MemUdp,
    exec: Eager,
    sender: Sender,
    ms: i64,
    last: (i16, i16),
    p: FirmwareParams,
}

impl Rig {
    fn new() -> Rig {
        let mut allow = AllowList::new();
        allow.push("10.1.1.1".parse().unwrap()).unwrap();
        let p = FirmwareParams::default();
        Rig {
            fw: Firmware::new(p.clone(), key(), allow, Instant::from_millis(0)),
            bus: FaultBus::default(),
            udp: MemUdp::default(),
            exec: Eager(None),
            sender: Sender::new(key(), 1),
            ms: 0,
            last: (0, 0),
            p,
        }
    }

    /// One 20 ms tick with tracks every 100 ms, then the safety rule.
    fn tick(&mut self) {
        if self.ms % 100 == 0 {
            let mut m = TrackMsg::new(Pose2::default(), Some(1));
            m.tracks.push(WireTrack::new(1, 2.0, 0.0)).unwrap();
            let mut buf = [0u8; MAX_DATAGRAM];
            let n = self
                .sender
                .tracks(&m, WALL0 + self.ms * 1000 - 5000, &mut buf)
                .unwrap();
            assert!(self.udp.inject(&buf[..n], SRC.parse().unwrap()));
        }
        self.bus.motion.clear();
        self.fw
            .tick(
                Instant::from_millis(self.ms),
                WALL0 + self.ms * 1000,
                &mut self.bus,
                &mut self.udp,
                &mut self.exec,
            )
            .expect("a tick is due every 20 ms");
        self.ms += 20;
        // The safety rule.
        assert_eq!(
            self.bus.motion.len(),
            1,
            "one 0x111 per tick at {} ms",
            self.ms
        );
        let f = self.bus.motion[0];
        let v = i16::from_be_bytes([f.data[0], f.data[1]]);
        let w = i16::from_be_bytes([f.data[2], f.data[3]]);
        if !self.fw.driver().in_control() {
            assert_eq!(
                (v, w),
                (0, 0),
                "zero unless in control ({:?})",
                self.fw.driver().state()
            );
        }
        let d = &self.p.drive;
        assert!(v as f32 <= d.v_max * 1000.0 + 1.0 && v as f32 >= d.v_min * 1000.0 - 1.0);
        assert!((w as f32).abs() <= d.omega_max * 1000.0 + 1.0);
        let wd = &self.p.watchdog;
        let dv = (v as i32 - self.last.0 as i32).abs() as f32;
        let dw = (w as i32 - self.last.1 as i32).abs() as f32;
        if v != 0 {
            assert!(
                dv <= wd.stop_decel_v * 20.0 + 2.0,
                "v step {} -> {v}",
                self.last.0
            );
        }
        if w != 0 {
            assert!(
                dw <= wd.stop_decel_omega * 20.0 + 2.0,
                "w step {} -> {w}",
                self.last.1
            );
        }
        self.last = (v, w);
    }

    fn run(&mut self, ms: i64) {
        for _ in 0..ms / 20 {
            self.tick();
        }
    }

    /// Runs until the robot is in control and moving.
    fn cruising() -> Rig {
        let mut r = Rig::new();
        r.run(2000);
        assert_eq!(r.fw.driver().state(), ControlState::InControl);
        assert!(r.bus.robot.velocity.0 > 1.0, "{:?}", r.bus.robot.velocity);
        assert_eq!(r.fw.watchdog().reaction(), Reaction::None);
        r
    }

    fn sent_v(&self) -> f32 {
        let f = self.bus.motion[0];
        i16::from_be_bytes([f.data[0], f.data[1]]) as f32 * 1e-3
    }
}

#[test]
fn error_frame_storm_is_counted_and_a_destructive_one_stops_the_robot() {
    let mut r = Rig::cruising();
    // 10 000 error frames per tick for 1 s between intact data frames: counted by the
    // transport, the loop goes on following.
    for _ in 0..50 {
        r.bus.error_frames = 10_000;
        r.tick();
    }
    println!(
        "error-frame storm (data intact): {} error frames, reaction {:?}, sent v {:.3}",
        r.bus.error_frames_seen,
        r.fw.watchdog().reaction(),
        r.sent_v()
    );
    assert_eq!(r.bus.error_frames_seen, 500_000);
    assert_eq!(r.fw.watchdog().reaction(), Reaction::None);
    assert!(r.sent_v() > 1.0);
    // The same storm destroying every data frame: no feedback, the robot is stopped.
    r.bus.destructive = true;
    let mut zero_after_ms = None;
    for k in 0..50 {
        r.bus.error_frames = 10_000;
        r.tick();
        if zero_after_ms.is_none() && r.sent_v() == 0.0 {
            zero_after_ms = Some((k + 1) * 20);
        }
    }
    println!(
        "error-frame storm (data destroyed): reaction {:?}, zero command after {zero_after_ms:?} ms, robot v {:.3}",
        r.fw.watchdog().reaction(),
        r.bus.robot.velocity.0
    );
    assert!(r.fw.watchdog().has(Fault::FeedbackTimeout));
    assert_eq!(
        r.fw.watchdog().reaction(),
        Reaction::Zero,
        "stale beyond the robot's 500 ms protection"
    );
    assert!(
        zero_after_ms.is_some_and(|ms| ms <= 900),
        "{zero_after_ms:?}"
    );
    assert_eq!(r.bus.robot.velocity.0, 0.0, "the robot obeyed the stop");
    assert_eq!(r.fw.counters().ticks, 200, "the loop kept its ticks");
    // The storm ends: feedback returns, the robot drives again (ramping from zero).
    r.bus.destructive = false;
    r.run(1000);
    assert!(!r.fw.watchdog().has(Fault::FeedbackTimeout));
    assert!(r.sent_v() > 0.5);
}

#[test]
fn bus_off_is_counted_and_the_robot_is_stopped() {
    let mut r = Rig::cruising();
    r.bus.bus_off = true;
    let mut zero_after_ms = None;
    for k in 0..50 {
        r.tick();
        if zero_after_ms.is_none() && r.sent_v() == 0.0 {
            zero_after_ms = Some((k + 1) * 20);
        }
    }
    println!(
        "bus-off: {} sends failed, counted {}, zero command after {:?} ms",
        r.bus.failed,
        r.fw.counters().can_send_failures,
        zero_after_ms
    );
    assert_eq!(r.fw.counters().can_send_failures as u64, r.bus.failed);
    assert!(r.bus.failed >= 50);
    assert!(r.fw.watchdog().has(Fault::FeedbackTimeout));
    // Feedback timeout 200 ms, then the stop deceleration 2 m/s² from ~1.2 m/s: ≤ 0.9 s.
    assert!(
        zero_after_ms.is_some_and(|ms| ms <= 900),
        "{zero_after_ms:?}"
    );
    r.bus.bus_off = false;
    r.run(1500);
    assert_eq!(r.fw.driver().state(), ControlState::InControl);
    assert!(r.sent_v() > 0.5, "resumes after the bus returns");
    // A shorter outage (600 ms: the robot's own 500 ms command timeout has stopped it):
    // feedback was stale longer than the robot's own protection, so the watchdog went to
    // zero, and the first command after the bus returns ramps from standstill.
    r.bus.bus_off = true;
    r.run(600);
    let during = r.sent_v();
    r.bus.bus_off = false;
    let mut first = None;
    for _ in 0..10 {
        r.tick();
        if first.is_none() && r.sent_v() > 0.0 {
            first = Some(r.sent_v());
        }
    }
    println!(
        "bus-off 600 ms: last command during the outage v {during:.3}, first non-zero one after it v {:.3}",
        first.unwrap_or(f32::NAN)
    );
    assert_eq!(during, 0.0, "zero once feedback is stale beyond 500 ms");
    assert!(
        first.is_some_and(|v| v > 0.0 && v <= 0.02 + 1e-6),
        "{first:?}"
    );
}

#[test]
fn frames_with_a_wrong_length_are_counted_and_change_nothing() {
    let mut r = Rig::cruising();
    let short_before = r.fw.driver().counters().short;
    // Every known id with every length shorter than its layout, carrying the worst values
    // (e-stop, RC mode, huge velocities, odometry jumps) in the bytes that are present.
    let layouts: [(u16, usize); 8] = [
        (id::SYSTEM_STATE, 8),
        (id::MOTION_STATE, 4),
        (id::LIGHT_STATE, 8),
        (id::RC_STATE, 8),
        (0x251, 8),
        (0x261, 6),
        (id::ODOMETRY, 8),
        (id::BMS, 8),
    ];
    let mut injected = 0;
    for _ in 0..10 {
        for (fid, need) in layouts {
            for len in 0..need {
                let f =
                    CanFrame::from_parts(fid as u32, &[1, 3, 0x7F, 0xFF, 0x7F, 0xFF, 0, 0][..len])
                        .unwrap();
                r.bus.extra.push_back(f);
                injected += 1;
            }
        }
        r.tick();
        r.run(100);
    }
    let short = r.fw.driver().counters().short - short_before;
    println!("wrong length: {injected} injected, {short} counted as too short");
    assert_eq!(short as u64, injected);
    assert_eq!(r.fw.driver().state(), ControlState::InControl);
    assert_eq!(r.fw.watchdog().reaction(), Reaction::None);
    assert!(r.bus.robot.velocity.0 > 1.0, "still following");
}

#[test]
fn unknown_ids_are_counted_and_change_nothing() {
    let mut r = Rig::cruising();
    let known = |i: u16| {
        matches!(
            i,
            0x111 | 0x131 | 0x151 | 0x211 | 0x221 | 0x231 | 0x241 | 0x251..=0x254
                | 0x261..=0x264 | 0x311 | 0x361 | 0x362
        )
    };
    let before = r.fw.driver().counters().unknown;
    let mut injected = 0u64;
    let mut id = 0u16;
    while id < 0x800 {
        // 32 unknown ids per tick (below the bound, so the robot's own frames still pass).
        for _ in 0..32 {
            while id < 0x800 && known(id) {
                id += 1;
            }
            if id < 0x800 {
                r.bus.extra.push_back(CanFrame::new(id, [0xFF; 8]));
                injected += 1;
                id += 1;
            }
        }
        r.tick();
    }
    let unknown = r.fw.driver().counters().unknown - before;
    println!("unknown ids: {injected} injected, {unknown} counted");
    assert_eq!(unknown as u64, injected);
    assert_eq!(r.fw.driver().state(), ControlState::InControl);
    assert_eq!(r.fw.watchdog().reaction(), Reaction::None);
}

#[test]
fn feedback_storm_is_drained_within_the_bound_and_stays_safe() {
    let mut r = Rig::cruising();
    let bound = r.p.max_frames_per_tick as u64;
    let hits_before = r.fw.counters().can_bound_hits;
    // 1 s of 2000 feedback frames per tick (a babbling node at ~100 000 frames/s).
    let storm = [
        CanFrame::new(id::MOTION_STATE, [0x7F, 0xFF, 0x80, 0x00, 0, 0, 0, 0]),
        CanFrame::new(id::ODOMETRY, [0x7F, 0xFF, 0xFF, 0xFF, 0x80, 0, 0, 0]),
        CanFrame::new(0x253, [0xFF; 8]),
        CanFrame::new(0x7FF, [0; 8]),
    ];
    let mut max_per_tick = 0;
    for _ in 0..50 {
        for k in 0..2000 {
            r.bus.extra.push_back(storm[k % storm.len()]);
        }
        let before = r.bus.delivered;
        r.tick();
        max_per_tick = max_per_tick.max(r.bus.delivered - before);
        // The storm never drains: the queue is cleared as a SocketCAN receive queue would
        // overflow (the robot's own frames are lost in it too).
        r.bus.extra.clear();
    }
    let hits = r.fw.counters().can_bound_hits - hits_before;
    println!(
        "feedback storm: 100000 frames offered, at most {max_per_tick} read per tick (bound {bound}), bound hit on {hits} ticks, state {:?}, reaction {:?}",
        r.fw.driver().state(),
        r.fw.watchdog().reaction()
    );
    assert_eq!(max_per_tick, bound);
    assert_eq!(hits, 50);
    assert_eq!(r.fw.counters().ticks, 150);
    // An e-stop storm: every frame says e-stop; zero at once.
    for _ in 0..5 {
        for _ in 0..500 {
            r.bus
                .extra
                .push_back(CanFrame::new(id::SYSTEM_STATE, [1, 1, 1, 10, 0, 0, 0, 0]));
        }
        r.tick();
        r.bus.extra.clear();
    }
    assert_eq!(r.fw.driver().state(), ControlState::EStop);
    assert_eq!(r.fw.watchdog().reaction(), Reaction::Zero);
    assert_eq!(r.sent_v(), 0.0);
}
