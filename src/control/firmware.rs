//! The firmware loop as a pure state machine over transports, time passed in: the caller
//! runs [`Firmware::tick`] at every [`Firmware::next_deadline`] (the 50 Hz I/O tick, or a
//! cycle's release instant between ticks) and whenever a datagram arrives. The binary wraps
//! it with the OS clock, SocketCAN, UDP (waking on arrival) and a planner thread; tests run
//! it on in-memory transports with simulated time.
//!
//! One call: drain CAN (bounded) → drain UDP (bounded per I/O period; authenticate, decode)
//! → collect a finished plan → release (planned command or fallback) when its instant has
//! come → start a cycle (on fresh tracks at once; without them, on a tick after the planning
//! period) → at a tick or a release: watchdog → encode → send; at a release, one telemetry
//! datagram.

use super::schedule::{Release, ReleaseGate, Scheduler, TickEvents, TimingConfig};
use super::transport::{CanBus, Datagrams};
use crate::drive::{ControlState, DeadReckoning, DriveConfig, Driver, FrameQueue};
use crate::planner::{Output, Planner, Status};
use crate::types::{Command, Instant, LocalMap, Millis, Observation, People, Pose2};
use crate::watchdog::{Inputs, ResumeOutcome, Watchdog, WatchdogConfig};
use crate::wire::auth::AllowList;
use crate::wire::packet::emit;
use crate::wire::telemetry::{status_code, Candidate as TelemetryCandidate};
use crate::wire::{
    Key, Kind, MarkStore, NoStore, Receiver, RxConfig, RxError, SeqMarks, TelemetryMsg,
    MAX_DATAGRAM,
};
use core::net::SocketAddr;

/// Everything the loop needs besides the planner.
#[derive(Debug, Clone)]
pub struct FirmwareParams {
    /// Loop timing.
    pub timing: TimingConfig,
    /// The Scout Mini driver's limits and start-up behaviour.
    pub drive: DriveConfig,
    /// The watchdog's timeouts and stop rates.
    pub watchdog: WatchdogConfig,
    /// Datagram freshness.
    pub rx: RxConfig,
    /// Tracks below this confidence are not planned around.
    pub min_confidence: f32,
    /// A local map older than this is not used, ms.
    pub map_timeout_ms: Millis,
    /// Most datagrams read per I/O period (over the tick and the arrival wake-ups between
    /// ticks): a flood costs a bounded amount of work per period.
    pub max_datagrams_per_tick: usize,
    /// Most CAN frames read per call.
    pub max_frames_per_tick: usize,
    /// Where telemetry goes, if anywhere.
    pub telemetry: Option<SocketAddr>,
    /// Log every released command at info level (`--dry-run`).
    pub log_commands: bool,
}

impl Default for FirmwareParams {
    fn default() -> Self {
        Self {
            timing: TimingConfig::default(),
            drive: DriveConfig::default(),
            watchdog: WatchdogConfig::default(),
            rx: RxConfig::default(),
            min_confidence: 0.0,
            map_timeout_ms: Millis::new(1000),
            max_datagrams_per_tick: 16,
            max_frames_per_tick: 64,
            telemetry: None,
            log_commands: false,
        }
    }
}

/// The inputs of one planning cycle, copied out of the loop (fixed size).
#[derive(Debug, Clone)]
pub struct PlanRequest {
    /// Cycle number.
    pub cycle: u64,
    /// When the cycle started (an I/O tick, or the arrival of its tracks).
    pub tick: Instant,
    /// Observation time (measurement time of the newest track message, local clock).
    pub time: Instant,
    /// Robot pose (dead-reckoned to the planning tick).
    pub robot: Pose2,
    /// Target id.
    pub target_id: Option<u32>,
    /// The people the planner is told about.
    pub people: People,
    /// The local map, when a fresh one is present.
    pub map: Option<LocalMap>,
}

impl PlanRequest {
    /// An empty request.
    pub const fn new() -> Self {
        Self {
            cycle: 0,
            tick: Instant::from_micros(0),
            time: Instant::from_micros(0),
            robot: Pose2::new(0.0, 0.0, 0.0),
            target_id: None,
            people: People::new(),
            map: None,
        }
    }

    /// The planner's view of it (borrowed, no allocation).
    pub fn observation(&self) -> Observation<'_> {
        Observation {
            time: self.time,
            robot: self.robot,
            target_id: self.target_id,
            people: &self.people,
            map: self.map.as_ref(),
        }
    }
}

impl Default for PlanRequest {
    fn default() -> Self {
        Self::new()
    }
}

/// A finished plan.
#[derive(Debug, Clone)]
pub struct PlanResult {
    /// Cycle number.
    pub cycle: u64,
    /// When planning finished (the executor's clock).
    pub finished: Instant,
    /// The planner output.
    pub output: Output,
    /// The planning part of the cycle's telemetry.
    pub telemetry: TelemetryMsg,
}

/// Runs the planner for the loop: in-line (tests), or on a thread (the binary).
pub trait PlanExec {
    /// Starts planning `req` (a previous unfinished request may be abandoned).
    fn start(&mut self, req: &PlanRequest);
    /// A finished result, if any.
    fn poll(&mut self) -> Option<PlanResult>;
}

/// Fills the planning fields of a telemetry message from the planner after `update`.
pub fn planning_telemetry(
    planner: &Planner,
    req: &PlanRequest,
    out: &Output,
    compute_us: u32,
    t: &mut TelemetryMsg,
) {
    let d = planner.diagnostics();
    t.cycle = req.cycle as u32;
    t.tick_us = req.tick.micros;
    t.status = status_code(out.status);
    t.planned = [out.command.v, out.command.omega];
    t.robot = req.robot;
    t.point = d.point.map(|p| [p.x, p.y]);
    t.critics = d.critics;
    t.total = d.total;
    t.rollout_critics = crate::wire::telemetry::Bf16::array(&d.mppi.optimal_critics);
    t.goals.clear();
    for g in &d.goals[..d.steps.min(d.goals.len())] {
        let _ = t.goals.push([g.x, g.y]);
    }
    t.optimal.clear();
    let m = planner.mppi();
    if d.mppi.steps > 0 {
        for p in m.optimal() {
            let _ = t.optimal.push(*p);
        }
    }
    t.target = None;
    t.people.clear();
    for p in &req.people {
        if Some(p.id) == req.target_id {
            t.target = Some([p.x, p.y]);
        } else {
            let _ = t.people.push([p.x, p.y]);
        }
    }
    t.candidates.clear();
    // The sampler's evaluated candidates belong to this cycle only if it sampled (the
    // sampler keeps the previous cycle's otherwise).
    if d.choice.is_some() {
        let s = planner.sampler();
        for c in s.candidates() {
            let q = TelemetryCandidate::quantise(c.pos.x, c.pos.y, c.total, c.feasible);
            let _ = t.candidates.push(q);
        }
    }
    t.compute_us = compute_us;
}

/// Plans synchronously inside `start`; the result is stamped `tick + delay_us`
/// (simulated compute time) so tests can exercise the release rule.
pub struct InlinePlanner {
    /// The planner.
    pub planner: Planner,
    /// Simulated compute time, µs.
    pub delay_us: i64,
    result: Option<PlanResult>,
}

impl InlinePlanner {
    /// An in-line executor.
    pub fn new(planner: Planner, delay_us: i64) -> Self {
        Self {
            planner,
            delay_us,
            result: None,
        }
    }
}

impl PlanExec for InlinePlanner {
    fn start(&mut self, req: &PlanRequest) {
        let out = self.planner.update(&req.observation());
        let r = self.result.get_or_insert_with(|| PlanResult {
            cycle: 0,
            finished: req.tick,
            output: out,
            telemetry: TelemetryMsg::default(),
        });
        r.cycle = req.cycle;
        r.finished = req.tick.add_micros(self.delay_us);
        r.output = out;
        planning_telemetry(
            &self.planner,
            req,
            &out,
            self.delay_us.max(0) as u32,
            &mut r.telemetry,
        );
    }

    fn poll(&mut self) -> Option<PlanResult> {
        self.result.take()
    }
}

/// Loop counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopCounters {
    /// I/O ticks run.
    pub ticks: u64,
    /// Planning cycles started.
    pub plans: u64,
    /// Commands released to the driver (planned ones and fallbacks).
    pub releases: u64,
    /// Releases that were planned commands.
    pub planned_releases: u64,
    /// CAN frames that could not be sent.
    pub can_send_failures: u32,
    /// I/O periods whose datagram budget ran out (more may have been waiting).
    pub udp_bound_hits: u32,
    /// Calls (ticks and wake-ups) whose CAN drain stopped at the bound.
    pub can_bound_hits: u32,
    /// Telemetry datagrams sent.
    pub telemetry_sent: u32,
    /// Telemetry datagrams that failed.
    pub telemetry_failures: u32,
    /// Worst wake-up lateness (after an I/O tick's deadline or a release instant), µs.
    pub max_wake_late_us: u32,
    /// Releases reached more than an I/O period after their instant (the fallback).
    pub late_releases: u32,
    /// Calls between ticks (datagram arrivals, releases).
    pub wakeups: u64,
}

/// The firmware loop state; `S` stores the replay high-water marks (a file on the robot).
pub struct Firmware<S: MarkStore = NoStore> {
    p: FirmwareParams,
    marks: S,
    key: Key,
    rx: Receiver,
    driver: Driver,
    dr: DeadReckoning,
    wd: Watchdog,
    sched: Scheduler,
    gate: ReleaseGate<Output>,
    result: Option<PlanResult>,
    last_track: Option<Instant>,
    /// Sender timestamp (µs since the epoch) of the newest accepted tracks datagram.
    last_track_ts: Option<i64>,
    /// The same for the cycle in flight (what its command is planned from).
    plan_input_ts: Option<i64>,
    /// The same for the cycle released last (a release and the next start can fall in
    /// one call: its telemetry must not report the new cycle's input).
    released_input_ts: Option<i64>,
    /// A tracks datagram came that no planning cycle has used yet.
    unplanned_tracks: bool,
    last_target: Option<Instant>,
    obs_time: Option<Instant>,
    map: LocalMap,
    map_time: Option<Instant>,
    active: Command,
    active_status: Option<Status>,
    overrun: bool,
    telem: TelemetryMsg,
    telem_seq: u64,
    wake_late_window: u32,
    /// Datagrams that may still be read in this I/O period.
    udp_budget: usize,
    /// One byte more than the largest datagram, so that an oversized one is seen as such
    /// (`recv_from` truncates to the buffer) and refused by length, not by its MAC.
    buf: [u8; MAX_DATAGRAM + 1],
    queue: FrameQueue,
    req: PlanRequest,
    log_budget: (i64, u32),
    /// What the loop did since start-up: ticks, plans, releases, telemetry.
    counters: LoopCounters,
}

impl Firmware<NoStore> {
    /// A loop whose first tick is due at `start`. Datagrams are accepted from `allow` under
    /// `key`; telemetry is signed with the same key. Replay marks live in memory only.
    pub fn new(p: FirmwareParams, key: Key, allow: AllowList, start: Instant) -> Self {
        Firmware::with_marks(p, key, allow, start, NoStore, None)
    }
}

impl<S: MarkStore> Firmware<S> {
    /// [`Firmware::new`] with replay high-water marks kept in `marks`, starting from the
    /// `restored` ones (read from the store at start-up).
    pub fn with_marks(
        p: FirmwareParams,
        key: Key,
        allow: AllowList,
        start: Instant,
        marks: S,
        restored: Option<SeqMarks>,
    ) -> Self {
        let mut rx = Receiver::new(key.clone(), allow, p.rx);
        if let Some(m) = restored {
            rx.restore_marks(&m);
        }
        Self {
            marks,
            rx,
            key,
            driver: Driver::new(p.drive),
            dr: DeadReckoning::new(),
            wd: Watchdog::new(p.watchdog),
            sched: Scheduler::new(start, &p.timing),
            gate: ReleaseGate::new(),
            result: None,
            last_track: None,
            last_track_ts: None,
            plan_input_ts: None,
            released_input_ts: None,
            unplanned_tracks: false,
            last_target: None,
            obs_time: None,
            map: LocalMap::empty(0.0, 0.0, 1.0),
            map_time: None,
            active: Command::ZERO,
            active_status: None,
            overrun: false,
            telem: TelemetryMsg::default(),
            telem_seq: 0,
            wake_late_window: 0,
            udp_budget: p.max_datagrams_per_tick,
            buf: [0; MAX_DATAGRAM + 1],
            queue: FrameQueue::new(),
            req: PlanRequest::new(),
            log_budget: (0, 0),
            counters: LoopCounters::default(),
            p,
        }
    }

    /// When the loop must run next: the next I/O tick, a release instant, or, when tracks
    /// came too soon after the last cycle to start one, the end of the minimum interval (the
    /// cycle then starts at that instant, not at the next tick). It also runs when a
    /// datagram arrives, while [`Firmware::wants_datagrams`].
    pub fn next_deadline(&self) -> Instant {
        let d = self.sched.next_deadline();
        match self.sched.next_fresh_start() {
            Some(t) if self.unplanned_tracks && t < d => t,
            _ => d,
        }
    }

    /// False once this I/O period's datagram budget is used up: until the next tick, the
    /// caller need not wake on arrivals (a flood cannot keep the loop busy).
    pub fn wants_datagrams(&self) -> bool {
        self.udp_budget > 0
    }

    /// What the loop did since start-up (ticks, cycles, releases, wake-ups, bounds hit).
    pub fn counters(&self) -> &LoopCounters {
        &self.counters
    }

    /// The driver.
    pub fn driver(&self) -> &Driver {
        &self.driver
    }

    /// The driver, mutable (e.g. to request a clear-error).
    pub fn driver_mut(&mut self) -> &mut Driver {
        &mut self.driver
    }

    /// The watchdog.
    pub fn watchdog(&self) -> &Watchdog {
        &self.wd
    }

    /// The datagram receiver (counters, last messages).
    pub fn receiver(&self) -> &Receiver {
        &self.rx
    }

    /// The replay mark store.
    pub fn mark_store(&mut self) -> &mut S {
        &mut self.marks
    }

    /// The scheduler.
    pub fn scheduler(&self) -> &Scheduler {
        &self.sched
    }

    /// The release gate (overrun counters).
    pub fn gate(&self) -> &ReleaseGate<Output> {
        &self.gate
    }

    /// The command released for the current planning period (before the watchdog).
    pub fn active(&self) -> Command {
        self.active
    }

    /// True while the systemd watchdog may be kicked.
    pub fn healthy(&self) -> bool {
        self.wd.healthy()
    }

    /// True when the robot runs refused v1 firmware (the binary exits).
    pub fn refused(&self) -> bool {
        self.driver.state() == ControlState::LegacyFirmware
    }

    fn log_drop(&mut self, now: Instant, src: SocketAddr, e: RxError) {
        // At most 10 drop messages a second: a flood cannot flood the log.
        let sec = now.micros / 1_000_000;
        if self.log_budget.0 != sec {
            self.log_budget = (sec, 0);
        }
        self.log_budget.1 += 1;
        if self.log_budget.1 <= 10 {
            log::warn!("udp: dropped datagram from {src}: {e}");
        }
    }

    /// One received datagram of `len` bytes in the buffer, from `src`.
    fn on_datagram(&mut self, now: Instant, wall_us: i64, len: usize, src: SocketAddr) {
        match self
            .rx
            .receive_with(src.ip(), &self.buf[..len], wall_us, &mut self.marks)
        {
            Ok(r) if r.kind == Kind::Tracks => {
                let meas = now.add_micros(-r.age_us.max(0));
                let meas = match self.obs_time {
                    Some(prev) if meas <= prev => prev.add_micros(1),
                    _ => meas,
                };
                self.obs_time = Some(meas);
                self.last_track = Some(now);
                self.last_track_ts = Some(r.timestamp_us);
                self.unplanned_tracks = true;
                let t = self.rx.tracks();
                if t.target().is_some() {
                    self.last_target = Some(now);
                }
                self.dr.anchor(t.robot, meas, self.driver.odometer());
            }
            Ok(r) if r.kind == Kind::Map => {
                if let Some(m) = self.rx.map() {
                    m.write_to(&mut self.map);
                    self.map_time = Some(now);
                }
            }
            Ok(_) => {
                let who = self.rx.take_resume().unwrap_or_default();
                match self.wd.resume() {
                    ResumeOutcome::Resumed(bits) => log::warn!(
                        "resume by {:?} from {src}: latched stop 0x{bits:04x} cleared",
                        who.operator.as_str()
                    ),
                    ResumeOutcome::StillActive(bits) => log::warn!(
                        "resume by {:?} from {src} refused: cause 0x{bits:04x} still active",
                        who.operator.as_str()
                    ),
                    ResumeOutcome::NothingLatched => log::info!(
                        "resume by {:?} from {src}: nothing latched",
                        who.operator.as_str()
                    ),
                }
            }
            Err(e) => self.log_drop(now, src, e),
        }
    }

    /// Runs what is due at `now`: reads the inputs, releases a cycle whose instant has come,
    /// starts a cycle, and at an I/O tick or a release sends the motion command. `wall_us` is
    /// the wall clock, µs since the Unix epoch, for datagram freshness. None when nothing but
    /// reading the inputs was due (an arrival that started no cycle, an early call).
    pub fn tick(
        &mut self,
        now: Instant,
        wall_us: i64,
        can: &mut impl CanBus,
        udp: &mut impl Datagrams,
        exec: &mut impl PlanExec,
    ) -> Option<TickEvents> {
        let mut ev = self.sched.poll(now);
        if ev.io_tick.is_some() || ev.release.is_some() {
            let late = now
                .micros
                .saturating_sub(ev.deadline.micros)
                .clamp(0, u32::MAX as i64) as u32;
            self.counters.max_wake_late_us = self.counters.max_wake_late_us.max(late);
            self.wake_late_window = self.wake_late_window.max(late);
        }
        if ev.io_tick.is_some() {
            self.counters.ticks += 1;
            self.udp_budget = self.p.max_datagrams_per_tick;
        } else {
            self.counters.wakeups += 1;
        }

        // CAN in.
        can.service(now);
        let mut n = 0;
        while n < self.p.max_frames_per_tick {
            let Some(f) = can.recv() else { break };
            let _ = self.driver.on_frame(now, &f);
            n += 1;
        }
        if n == self.p.max_frames_per_tick {
            self.counters.can_bound_hits += 1;
        }

        // UDP in, within this period's budget.
        let had_budget = self.udp_budget > 0;
        while self.udp_budget > 0 {
            let Some((len, src)) = udp.recv(&mut self.buf) else {
                break;
            };
            self.udp_budget -= 1;
            self.on_datagram(now, wall_us, len, src);
        }
        if had_budget && self.udp_budget == 0 {
            self.counters.udp_bound_hits += 1;
        }

        // Finished plans.
        while let Some(r) = exec.poll() {
            self.gate.complete(r.cycle, r.finished, r.output);
            self.result = Some(r);
        }

        // Release.
        if let Some(c) = ev.release {
            self.counters.releases += 1;
            self.released_input_ts = self.plan_input_ts;
            let verdict = if ev.release_late {
                // Reached more than a period late: the plan is old; release the fallback.
                self.counters.late_releases = self.counters.late_releases.saturating_add(1);
                log::warn!(
                    "loop: release of cycle {c} reached late (the loop woke late): fallback"
                );
                self.gate.abandon(c)
            } else {
                self.gate.release(c, now)
            };
            match verdict {
                Release::Planned(out) => {
                    self.active = out.command;
                    self.active_status = Some(out.status);
                    self.overrun = false;
                    self.counters.planned_releases += 1;
                }
                Release::Fallback => {
                    self.active = Command::ZERO;
                    self.overrun = true;
                    log::warn!("loop: cycle {c} not planned by its release: fallback released (overruns {})", self.gate.overruns());
                }
            }
            self.wd.on_release(self.overrun);
        }

        // Plan: on fresh tracks at once (bounded rate), or at a tick when the planning
        // period has passed without them.
        ev.plan = self
            .sched
            .plan_now(now, self.unplanned_tracks, ev.io_tick.is_some());
        if let Some(c) = ev.plan {
            self.unplanned_tracks = false;
            self.counters.plans += 1;
            self.fill_request(c, now, now);
            self.gate.start(c);
            exec.start(&self.req);
        }

        if ev.io_tick.is_none() && ev.release.is_none() {
            // An arrival between ticks: inputs read, perhaps a cycle started; nothing to send.
            return ev.plan.map(|_| ev);
        }

        // Watchdog, encode, send: at every tick, and at once at a release (the new command
        // goes out at its instant, not at the next tick).
        let inputs = Inputs {
            now,
            last_track: self.last_track,
            last_target: self.last_target,
            feedback_age_us: self.driver.feedback_age_us(now),
            control: self.driver.state(),
            robot_errors: self.driver.error_bits(),
            motor_faults: self.driver.motor_faults(),
            measured: self
                .driver
                .motion_age_us(now)
                .filter(|a| *a <= self.p.watchdog.feedback_timeout_ms.as_micros())
                .map(|_| self.driver.measured()),
            overrun: self.overrun,
            planner: self.active_status,
        };
        let cmd = self.wd.step(&inputs, self.active);
        let sent = self.driver.tick(now, cmd, &mut self.queue);
        for f in self.queue.iter() {
            if !can.send(f) {
                self.counters.can_send_failures = self.counters.can_send_failures.saturating_add(1);
            }
        }

        if let Some(c) = ev.release {
            let s = sent.to_command();
            if self.p.log_commands {
                log::info!(
                    "cycle {c}: planned v={:.3} w={:.3} ({}) -> sent v={:.3} w={:.3} [{}; {}]",
                    self.active.v,
                    self.active.omega,
                    if self.overrun { "fallback" } else { "plan" },
                    s.v,
                    s.omega,
                    self.wd.reaction().name(),
                    self.driver.state().name()
                );
            }
            if let Some(to) = self.p.telemetry {
                self.send_telemetry(c, s, to, wall_us, udp);
            }
        }
        // Replay marks are written ahead here, with no cycle between its start and its
        // release: a datagram then never waits for the store (an fsync of 1–8 ms on the
        // robot's disk) before the cycle it starts reaches the planner.
        if !self.sched.in_flight() && self.rx.marks_due() && !self.rx.refresh_marks(&mut self.marks)
        {
            log::warn!("replay marks: writing ahead failed; the next datagram above the stored mark writes it (or is refused)");
        }
        Some(ev)
    }

    fn fill_request(&mut self, c: u64, tick: Instant, now: Instant) {
        self.plan_input_ts = self.last_track_ts;
        let t = self.rx.tracks();
        let r = &mut self.req;
        r.cycle = c;
        r.tick = tick;
        match self.obs_time {
            Some(obs) => {
                r.time = obs;
                r.robot = self.dr.estimate(self.driver.odometer()).unwrap_or(t.robot);
                r.target_id = t.target_id;
                t.people(self.p.min_confidence, &mut r.people);
            }
            None => {
                r.time = now;
                r.robot = Pose2::default();
                r.target_id = None;
                r.people.clear();
            }
        }
        let fresh = self.map_time.is_some_and(|mt| {
            now.micros.saturating_sub(mt.micros) <= self.p.map_timeout_ms.as_micros()
        });
        r.map = fresh.then(|| self.map.clone());
    }

    fn send_telemetry(
        &mut self,
        c: u64,
        sent: Command,
        to: SocketAddr,
        wall_us: i64,
        udp: &mut impl Datagrams,
    ) {
        let t = &mut self.telem;
        match &self.result {
            Some(r) if r.cycle == c && !self.overrun => t.clone_from(&r.telemetry),
            _ => {
                t.status = 255;
                t.cycle = c as u32;
                t.planned = [0.0, 0.0];
                t.goals.clear();
                t.optimal.clear();
                t.people.clear();
                t.point = None;
                t.target = None;
            }
        }
        t.reaction = self.wd.reaction().code();
        t.faults = self.wd.faults();
        t.latched = self.wd.latched();
        t.latency_us = match self.released_input_ts {
            Some(ts) if !self.overrun => {
                wall_us.saturating_sub(ts).clamp(0, u32::MAX as i64) as u32
            }
            _ => 0,
        };
        t.control = self.driver.state().code();
        t.released = [sent.v, sent.omega];
        t.max_wake_late_us = self.wake_late_window;
        t.overruns = self.gate.overruns();
        t.rejected = self.rx.counters().rejected();
        self.wake_late_window = 0;
        self.telem_seq += 1;
        let n = emit(
            &mut self.buf,
            &self.key,
            Kind::Telemetry,
            self.telem_seq,
            wall_us,
            |b| t.emit(b),
        );
        match n {
            Ok(n) if udp.send_to(&self.buf[..n], to) => self.counters.telemetry_sent += 1,
            _ => self.counters.telemetry_failures += 1,
        }
    }
}
