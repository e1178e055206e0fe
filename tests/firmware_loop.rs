//! The firmware loop on in-memory transports with simulated time: the release-offset rule,
//! overrun fallback, watchdog reactions, authentication, v1 refusal and telemetry.

use adap_rpf::capacity::{MAX_PEOPLE, NUM_CANDIDATES};
use adap_rpf::control::firmware::planning_telemetry;
use adap_rpf::control::{
    Firmware, FirmwareParams, InlinePlanner, MemUdp, PlanExec, PlanRequest, PlanResult, SimRobot,
};
use adap_rpf::drive::sim::Protocol;
use adap_rpf::drive::ControlState;
use adap_rpf::watchdog::{Fault, Reaction, WatchdogConfig};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Packet, Sender, TelemetryMsg, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Command, Instant, Output, Planner, PlannerConfig, Pose2, Status};
use std::net::SocketAddr;

const WALL0: i64 = 1_800_000_000_000_000;
const SRC: &str = "10.1.1.1:5000";
const TELEM: &str = "10.1.1.9:6000";

fn key() -> Key {
    Key::new(b"an example key of 32 bytes......").unwrap()
}

fn allow() -> AllowList {
    let mut a = AllowList::new();
    a.push("10.1.1.1".parse().unwrap()).unwrap();
    a
}

/// Returns `v = 0.1·(cycle + 1)` after a fixed simulated compute time.
struct Scripted {
    delay_us: i64,
    result: Option<PlanResult>,
}

impl PlanExec for Scripted {
    fn start(&mut self, req: &PlanRequest) {
        self.result = Some(PlanResult {
            cycle: req.cycle,
            finished: req.tick.add_micros(self.delay_us),
            output: Output {
                command: Command::new(0.1 * (req.cycle as f32 + 1.0), 0.0),
                status: Status::Following,
            },
            telemetry: TelemetryMsg::default(),
        });
    }
    fn poll(&mut self) -> Option<PlanResult> {
        self.result.take()
    }
}

struct Rig {
    fw: Firmware,
    robot: SimRobot,
    udp: MemUdp,
    sender: Sender,
    ms: i64,
    buf: [u8; MAX_DATAGRAM],
}

impl Rig {
    fn new(mut p: FirmwareParams) -> Self {
        p.telemetry = Some(TELEM.parse().unwrap());
        Self {
            fw: Firmware::new(p, key(), allow(), Instant::from_millis(0)),
            robot: SimRobot::default(),
            udp: MemUdp::default(),
            sender: Sender::new(key(), 1),
            ms: 0,
            buf: [0; MAX_DATAGRAM],
        }
    }

    fn send_tracks(&mut self, with_target: bool) {
        let mut m = TrackMsg::new(Pose2::new(0.0, 0.0, 0.0), Some(1));
        if with_target {
            m.tracks.push(WireTrack::new(1, 2.0, 0.0)).unwrap();
        }
        let wall = WALL0 + self.ms * 1000;
        let n = self.sender.tracks(&m, wall - 5000, &mut self.buf).unwrap();
        assert!(self.udp.inject(&self.buf[..n], SRC.parse().unwrap()));
    }

    fn send_resume(&mut self, who: &str) {
        let m = adap_rpf::wire::ResumeMsg::new(who).unwrap();
        let wall = WALL0 + self.ms * 1000;
        let n = self.sender.resume(&m, wall - 5000, &mut self.buf).unwrap();
        assert!(self.udp.inject(&self.buf[..n], SRC.parse().unwrap()));
    }

    /// Runs one 20 ms tick (sending tracks every 100 ms when `tracks`).
    fn tick(&mut self, exec: &mut impl PlanExec, tracks: bool) -> adap_rpf::control::TickEvents {
        if tracks && self.ms % 100 == 0 {
            self.send_tracks(true);
        }
        let ev = self
            .fw
            .tick(
                Instant::from_millis(self.ms),
                WALL0 + self.ms * 1000,
                &mut self.robot,
                &mut self.udp,
                exec,
            )
            .expect("a tick is due every 20 ms");
        self.ms += 20;
        ev
    }
}

/// Fast ramps, and a 60 ms release offset so that compute times around it can be tested.
fn fast() -> FirmwareParams {
    FirmwareParams {
        watchdog: WatchdogConfig {
            accel_v: 20.0,
            stop_decel_v: 20.0,
            ..Default::default()
        },
        timing: adap_rpf::control::TimingConfig {
            release_offset_ms: adap_rpf::Millis::new(60),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Default timing (20 ms ticks, release 5 ms after a cycle's start), a 1 ms plan, and 1 s of
/// ticks with tracks: the robot is in control.
fn in_control_with_default_timing() -> (Rig, Scripted) {
    let mut p = fast();
    p.timing = adap_rpf::control::TimingConfig::default();
    let mut rig = Rig::new(p);
    let mut exec = Scripted {
        delay_us: 1_000,
        result: None,
    };
    for _ in 0..50 {
        rig.tick(&mut exec, true);
    }
    (rig, exec)
}

#[test]
fn planned_command_is_released_exactly_at_the_offset() {
    let mut rig = Rig::new(fast());
    let mut exec = Scripted {
        delay_us: 35_000,
        result: None,
    };
    for _ in 0..50 {
        rig.tick(&mut exec, true);
    }
    assert!(rig.fw.driver().in_control());
    // From now on, watch when the active command changes.
    let mut changes = 0;
    let mut due = None;
    for _ in 0..100 {
        let before = rig.fw.active();
        let ev = rig.tick(&mut exec, true);
        if let Some(c) = ev.plan {
            due = rig.fw.scheduler().release_deadline(c).map(|d| (c, d));
        }
        let after = rig.fw.active();
        if before != after {
            changes += 1;
            let c = ev.release.expect("commands change only at release ticks");
            assert_eq!(
                ev.io_tick.unwrap() % 5,
                3,
                "release 60 ms after the planning tick"
            );
            assert!(
                (after.v - 0.1 * (c as f32 + 1.0)).abs() < 1e-6,
                "cycle {c}'s own plan"
            );
        }
        if let Some(c) = ev.release {
            assert_eq!(due.map(|d| d.0), Some(c));
            assert_eq!(
                Some(ev.deadline),
                due.map(|d| d.1),
                "at its announced instant"
            );
        }
    }
    assert_eq!(changes, 20);
    assert_eq!(rig.fw.gate().overruns(), 0);
    assert_eq!(rig.fw.watchdog().reaction(), Reaction::None);
    assert!(rig.fw.healthy());
}

#[test]
fn a_cycle_starts_when_tracks_arrive_and_its_command_goes_out_at_the_offset() {
    // Default timing: 20 ms ticks, release 5 ms after the start of a cycle.
    let (mut rig, mut exec) = in_control_with_default_timing();
    assert!(rig.fw.driver().in_control());
    // From 1 s on, tracks arrive 7 ms after every 100 ms (off the 20 ms grid); the loop
    // runs at each deadline and at each arrival, as the binary does.
    let mut next_arrival = 1_007i64;
    let mut started = None;
    let mut latencies = Vec::new();
    let mut now;
    loop {
        let due = rig.fw.next_deadline().micros;
        now = due.min(next_arrival * 1000);
        if now >= 2_000_000 {
            break;
        }
        if now == next_arrival * 1000 {
            rig.ms = next_arrival;
            rig.send_tracks(true);
            next_arrival += 100;
        }
        let sent_before = rig.robot.commands;
        let ev = rig.fw.tick(
            Instant::from_micros(now),
            WALL0 + now,
            &mut rig.robot,
            &mut rig.udp,
            &mut exec,
        );
        let Some(ev) = ev else { continue };
        if let Some(c) = ev.release {
            let (sc, at) = started.take().expect("a release follows a start");
            assert_eq!(c, sc);
            assert!(!ev.release_late);
            assert!(
                rig.robot.commands > sent_before,
                "the released command goes out at once"
            );
            assert!((rig.fw.active().v - 0.1 * (c as f32 + 1.0)).abs() < 1e-6);
            latencies.push(now - at);
        }
        if let Some(c) = ev.plan {
            assert_eq!(
                now % 100_000,
                7_000,
                "cycles start on arrival, not on a tick"
            );
            started = Some((c, now));
        }
    }
    assert_eq!(latencies.len(), 10, "{latencies:?}");
    assert!(latencies.iter().all(|l| *l == 5_000), "{latencies:?}");
    assert_eq!(rig.fw.gate().overruns(), 0);
    assert!(rig.fw.counters().wakeups >= 20);
}

#[test]
fn late_plan_releases_fallback_and_counts_overruns() {
    let mut rig = Rig::new(fast());
    let mut ok = Scripted {
        delay_us: 10_000,
        result: None,
    };
    for _ in 0..100 {
        rig.tick(&mut ok, true);
    }
    let cruising = rig.robot.velocity.0;
    assert!(cruising > 1.0, "{cruising}");
    // Planning now takes 70 ms > 60 ms offset: every release is a fallback.
    let mut slow = Scripted {
        delay_us: 70_000,
        result: None,
    };
    let releases_before = rig.fw.counters().planned_releases;
    for _ in 0..10 {
        rig.tick(&mut slow, true);
    }
    assert_eq!(rig.fw.counters().planned_releases, releases_before);
    assert_eq!(rig.fw.gate().overruns(), 2);
    assert!(rig.fw.watchdog().has(Fault::PlannerOverrun));
    assert_eq!(rig.fw.watchdog().reaction(), Reaction::Fallback);
    assert!(rig.robot.velocity.0 < cruising, "fallback decelerates");
    for _ in 0..20 {
        rig.tick(&mut slow, true);
    }
    assert!(!rig.fw.healthy(), "5 consecutive overruns: no systemd kick");
    assert_eq!(rig.robot.velocity.0, 0.0);
    // Planning in time again: recovers.
    for _ in 0..10 {
        rig.tick(&mut ok, true);
    }
    assert!(rig.fw.healthy());
    assert!(!rig.fw.watchdog().has(Fault::PlannerOverrun));
}

#[test]
fn a_release_reached_late_releases_the_fallback_and_counts_it() {
    let mut rig = Rig::new(fast());
    let mut ok = Scripted {
        delay_us: 1000,
        result: None,
    };
    for _ in 0..51 {
        rig.tick(&mut ok, true);
    }
    // Cycle 10 started at 1000 ms (tick 50), its release is due at 1060 ms. Wake next at
    // 1100 ms instead of 1020: ticks 51..54 are skipped, the release is 40 ms late (more
    // than an I/O period).
    let planned = rig.fw.counters().planned_releases;
    rig.ms += 80;
    let ev = rig.tick(&mut ok, true);
    assert_eq!(
        (ev.skipped, ev.release, ev.release_late),
        (4, Some(10), true)
    );
    assert_eq!(rig.fw.counters().late_releases, 1);
    assert_eq!(
        rig.fw.counters().planned_releases,
        planned,
        "the fallback, not the old plan"
    );
    assert_eq!(rig.fw.gate().overruns(), 1);
    assert!(rig.fw.watchdog().has(Fault::PlannerOverrun));
}

#[test]
fn real_planner_follows_and_track_silence_stops_the_robot() {
    let mut p = FirmwareParams::default();
    p.watchdog.accel_v = 1.0;
    let mut rig = Rig::new(p);
    let mut cfg = PlannerConfig::default();
    cfg.mppi.samples = 64;
    let mut exec = InlinePlanner::new(Planner::new(cfg).unwrap(), 5_000);
    // Candidates: a re-selecting cycle sends all it sampled, the chosen point among them
    // with the lowest cost of the feasible ones; a keeping cycle sends the kept point.
    let mut resampled = 0;
    let mut sent = rig.udp.sent;
    for _ in 0..100 {
        rig.tick(&mut exec, true);
        if rig.udp.sent == sent {
            continue;
        }
        sent = rig.udp.sent;
        let pkt = Packet::new_checked(&rig.udp.outbox.back().unwrap().0[..]).unwrap();
        let t = TelemetryMsg::parse(pkt.body()).unwrap();
        if t.status != 0 {
            continue;
        }
        let p = t.point.unwrap();
        let cm = |v: f32| (v * 100.0).round() as i16;
        let chosen = t
            .candidates
            .iter()
            .find(|c| (c.x_cm, c.y_cm) == (cm(p[0]), cm(p[1])))
            .unwrap_or_else(|| panic!("chosen point {p:?} not in {:?}", t.candidates));
        assert!(chosen.feasible);
        if t.candidates.len() == 1 {
            continue;
        }
        assert_eq!(t.candidates.len(), NUM_CANDIDATES);
        resampled += 1;
        let best = t
            .candidates
            .iter()
            .filter_map(|c| c.cost())
            .fold(f32::INFINITY, f32::min);
        assert_eq!(chosen.cost(), Some(best));
    }
    assert!(resampled >= 3, "{resampled} re-selecting cycles");
    assert_eq!(rig.fw.driver().state(), ControlState::InControl);
    assert!(rig.fw.counters().planned_releases >= 19);
    assert!(rig.robot.commands >= 100);
    // Telemetry went out at each release and decodes under the key.
    assert!(rig.udp.sent >= 19);
    let (bytes, to) = rig.udp.outbox.back().unwrap();
    assert_eq!(*to, TELEM.parse::<SocketAddr>().unwrap());
    let pkt = Packet::new_checked(&bytes[..]).unwrap();
    assert!(pkt.verify(&key()));
    let t = TelemetryMsg::parse(pkt.body()).unwrap();
    assert_eq!(t.status, 0, "following");
    assert_eq!(t.target, Some([2.0, 0.0]));
    assert!(!t.goals.is_empty() && !t.optimal.is_empty());
    // Tracks stop: after 300 ms the watchdog decelerates to standstill within 1 m/s².
    let v0 = rig.robot.velocity.0;
    let mut prev = v0;
    for _ in 0..150 {
        rig.tick(&mut exec, false);
        let v = rig.robot.velocity.0;
        assert!(
            prev - v <= 0.02 + 0.002,
            "decel within limits: {prev} -> {v}"
        );
        prev = v;
    }
    assert!(rig.fw.watchdog().has(Fault::TrackTimeout));
    assert_eq!(rig.robot.velocity, (0.0, 0.0));
}

#[test]
fn forged_replayed_and_foreign_datagrams_are_dropped() {
    let mut rig = Rig::new(fast());
    let mut exec = Scripted {
        delay_us: 1000,
        result: None,
    };
    rig.tick(&mut exec, true);
    let mut forger = Sender::new(Key::new(&[9u8; 32]).unwrap(), 100);
    let m = TrackMsg::new(Pose2::default(), Some(1));
    let n = forger.tracks(&m, WALL0, &mut rig.buf).unwrap();
    rig.udp.inject(&rig.buf[..n], SRC.parse().unwrap());
    let mut honest = Sender::new(key(), 50);
    let n = honest.tracks(&m, WALL0 + 10_000, &mut rig.buf).unwrap();
    rig.udp.inject(&rig.buf[..n], SRC.parse().unwrap());
    rig.udp.inject(&rig.buf[..n], SRC.parse().unwrap()); // replay
    rig.udp
        .inject(&rig.buf[..n], "10.6.6.6:5000".parse().unwrap()); // foreign source
    rig.udp.inject(&[0xff; 7], SRC.parse().unwrap()); // garbage
    rig.tick(&mut exec, false);
    let c = *rig.fw.receiver().counters();
    assert_eq!((c.bad_mac, c.replayed, c.source, c.malformed), (1, 1, 1, 1));
    assert_eq!(c.tracks, 2);
}

#[test]
fn udp_drain_is_bounded_per_tick() {
    let mut p = fast();
    p.max_datagrams_per_tick = 4;
    let mut rig = Rig::new(p);
    let mut exec = Scripted {
        delay_us: 1000,
        result: None,
    };
    for _ in 0..10 {
        rig.udp.inject(&[0u8; 3], SRC.parse().unwrap());
    }
    rig.tick(&mut exec, false);
    assert_eq!(rig.udp.inbox.len(), 6);
    assert_eq!(rig.fw.counters().udp_bound_hits, 1);
}

#[test]
fn robot_faults_zero_the_command() {
    let mut rig = Rig::new(fast());
    let mut exec = Scripted {
        delay_us: 1000,
        result: None,
    };
    for _ in 0..60 {
        rig.tick(&mut exec, true);
    }
    assert!(rig.robot.velocity.0 > 0.5);
    rig.robot.scout_mut().set_rc(true); // RC takes over
    for _ in 0..6 {
        rig.tick(&mut exec, true);
    }
    assert_eq!(rig.fw.driver().state(), ControlState::RcMode);
    assert!(rig.fw.watchdog().has(Fault::RcMode));
    let sent = rig.robot.commands;
    rig.robot.scout_mut().set_rc(false); // the transmitter back to command mode
    rig.robot.scout_mut().set_estop(true); // e-stop
    for _ in 0..6 {
        rig.tick(&mut exec, true);
    }
    assert_eq!(rig.fw.driver().state(), ControlState::EStop);
    assert!(rig.robot.commands > sent, "0x111 keeps flowing (zero)");
    // Released and rebooted: back to standby, re-enabled automatically, but the e-stop and
    // the RC take-over stay latched: zero until an operator resumes.
    rig.robot.scout_mut().set_estop(false);
    rig.robot.reboot();
    for _ in 0..150 {
        rig.tick(&mut exec, true);
    }
    assert_eq!(rig.fw.driver().state(), ControlState::InControl);
    assert!(rig.fw.watchdog().awaiting_resume());
    assert_eq!(rig.robot.velocity.0, 0.0, "latched");
    rig.send_resume("test operator");
    for _ in 0..60 {
        rig.tick(&mut exec, true);
    }
    assert_eq!(rig.fw.receiver().counters().resumes, 1);
    assert_eq!(rig.fw.watchdog().latched(), 0);
    assert!(rig.robot.velocity.0 > 0.5);
    // Dead bus: no feedback for 200 ms → stop.
    rig.robot.alive = false;
    for _ in 0..30 {
        rig.tick(&mut exec, true);
    }
    assert!(rig.fw.watchdog().has(Fault::FeedbackTimeout));
    assert_eq!(rig.fw.watchdog().last_command(), Command::ZERO);
}

#[test]
fn v1_firmware_is_refused() {
    let mut rig = Rig::new(fast());
    rig.robot.scout_mut().set_protocol(Protocol::V1);
    let mut exec = Scripted {
        delay_us: 1000,
        result: None,
    };
    // One 0x151 every 100 ms: refused at the fifth, half a second in.
    for _ in 0..20 {
        rig.tick(&mut exec, true);
    }
    assert!(!rig.fw.refused());
    for _ in 0..10 {
        rig.tick(&mut exec, true);
    }
    assert!(rig.fw.refused());
    assert!(rig.fw.watchdog().has(Fault::LegacyFirmware));
    assert!(!rig.fw.healthy());
}

#[test]
fn telemetry_of_a_real_plan_fits_and_round_trips() {
    let mut planner = Planner::new(PlannerConfig::default()).unwrap();
    let mut req = PlanRequest::new();
    req.target_id = Some(1);
    for i in 0..MAX_PEOPLE {
        let p = adap_rpf::PersonObs::new(i as u32, 1.0 + i as f32 * 0.3, (i % 5) as f32 - 2.0);
        req.people.push(p).unwrap();
    }
    let out = planner.update(&req.observation());
    let mut t = TelemetryMsg::default();
    planning_telemetry(&planner, &req, &out, 1234, &mut t);
    assert_eq!(t.people.len(), MAX_PEOPLE - 1);
    // The first cycle samples: every candidate, as the sampler evaluated it.
    let s = planner.sampler();
    assert_eq!(t.candidates.len(), NUM_CANDIDATES);
    for (c, e) in t.candidates.iter().zip(s.candidates()) {
        assert_eq!(c.feasible, e.feasible);
        assert!(
            (c.position()[0] - e.pos.x).abs() <= 0.005 + 1e-6,
            "{c:?} {e:?}"
        );
        assert!(
            (c.position()[1] - e.pos.y).abs() <= 0.005 + 1e-6,
            "{c:?} {e:?}"
        );
        if let Some(cost) = c.cost() {
            assert!((cost - e.total).abs() <= 0.005 + 1e-4, "{c:?} {e:?}");
        }
    }
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = adap_rpf::wire::packet::emit(
        &mut buf,
        &key(),
        adap_rpf::wire::Kind::Telemetry,
        1,
        0,
        |b| t.emit(b),
    )
    .unwrap();
    let p = Packet::new_checked(&buf[..n]).unwrap();
    assert_eq!(TelemetryMsg::parse(p.body()).unwrap(), t);
}

/// A mark store that counts its writes.
#[derive(Default)]
struct CountingStore {
    writes: u32,
}

impl adap_rpf::wire::MarkStore for CountingStore {
    fn save(&mut self, _: &adap_rpf::wire::SeqMarks) -> bool {
        self.writes += 1;
        true
    }
}

#[test]
fn replay_marks_are_written_between_cycles_never_between_an_arrival_and_its_cycle() {
    // Default timing; tracks every 100 ms, 7 ms off the tick grid, for 10 s; the loop runs
    // at each deadline and each arrival, as the binary does.
    let p = FirmwareParams {
        telemetry: Some(TELEM.parse().unwrap()),
        ..Default::default()
    };
    let mut fw = Firmware::with_marks(
        p,
        key(),
        allow(),
        Instant::from_millis(0),
        CountingStore::default(),
        None,
    );
    let (mut robot, mut udp) = (SimRobot::default(), MemUdp::default());
    let mut sender = Sender::new(key(), 1);
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut exec = Scripted {
        delay_us: 1_000,
        result: None,
    };
    let mut next_arrival = 7i64;
    let (mut arrivals, mut cycles_on_arrival) = (0, 0);
    loop {
        let now = fw.next_deadline().micros.min(next_arrival * 1000);
        if now >= 10_000_000 {
            break;
        }
        let arrival = now == next_arrival * 1000;
        if arrival {
            let mut m = TrackMsg::new(Pose2::new(0.0, 0.0, 0.0), Some(1));
            m.tracks.push(WireTrack::new(1, 2.0, 0.0)).unwrap();
            let n = sender.tracks(&m, WALL0 + now - 2000, &mut buf).unwrap();
            assert!(udp.inject(&buf[..n], SRC.parse().unwrap()));
            next_arrival += 100;
            arrivals += 1;
        }
        let before = fw.mark_store().writes;
        let ev = fw.tick(
            Instant::from_micros(now),
            WALL0 + now,
            &mut robot,
            &mut udp,
            &mut exec,
        );
        let wrote = fw.mark_store().writes - before;
        if arrival && arrivals > 1 {
            assert_eq!(wrote, 0, "arrival {arrivals} waited for a mark write");
        }
        if ev.is_some_and(|e| e.plan.is_some()) && arrival {
            cycles_on_arrival += 1;
        }
        if wrote > 0 && arrivals > 1 {
            assert!(
                !fw.scheduler().in_flight(),
                "a write while a cycle is in flight"
            );
        }
        // The stored mark is never below an accepted sequence number.
        let (top, stored) = (
            fw.receiver().marks().0[0],
            fw.receiver().stored_marks().0[0],
        );
        if let Some(t) = top {
            assert!(stored.unwrap().seq >= t.seq);
        }
    }
    let c = *fw.receiver().counters();
    println!(
        "{arrivals} datagrams, {cycles_on_arrival} cycles started on arrival, {} mark writes ({} ahead, off the datagram path)",
        c.mark_writes, c.mark_refreshes
    );
    assert_eq!(c.tracks, arrivals);
    assert!(cycles_on_arrival >= arrivals - 1);
    // Margin 20, refreshed with fewer than 5 left: one write per 16 datagrams.
    assert_eq!(c.mark_writes, 1 + (arrivals - 4) / 16);
    assert_eq!(c.mark_refreshes, c.mark_writes - 1);
}

#[test]
fn tracks_too_soon_after_a_cycle_start_the_next_one_when_the_minimum_interval_ends() {
    // A 20 Hz sender, 3 ms off the tick grid: every other datagram comes before the 80 ms
    // minimum interval has passed. The loop wakes when it ends (not at the next tick), so
    // cycles start exactly 80 ms apart.
    let (mut rig, mut exec) = in_control_with_default_timing();
    let mut next_arrival = 1_003i64;
    let mut starts = Vec::new();
    loop {
        let now = rig.fw.next_deadline().micros.min(next_arrival * 1000);
        if now >= 3_000_000 {
            break;
        }
        if now == next_arrival * 1000 {
            rig.ms = next_arrival;
            rig.send_tracks(true);
            next_arrival += 50;
        }
        let ev = rig.fw.tick(
            Instant::from_micros(now),
            WALL0 + now,
            &mut rig.robot,
            &mut rig.udp,
            &mut exec,
        );
        if ev.is_some_and(|e| e.plan.is_some()) {
            starts.push(now / 1000);
        }
    }
    let gaps: Vec<i64> = starts.windows(2).map(|w| w[1] - w[0]).collect();
    assert_eq!(starts[0], 1_003, "{starts:?}");
    assert!(gaps.iter().all(|g| *g == 80), "{starts:?}");
    assert_eq!(starts.len(), 25, "{starts:?}");
    assert_eq!(rig.fw.gate().overruns(), 0);
}
