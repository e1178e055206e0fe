//! The safety state machine: decides what may be sent, time passed in.
//!
//! Once per 50 Hz I/O tick the firmware calls [`Watchdog::step`] with what it knows (when
//! the last valid track frame came, whether the target is seen, CAN feedback age, the
//! driver's control state, the robot's fault bits, the measured speed, whether this planning
//! period's command is an overrun fallback, the planner status) and the command it would
//! like to send. The watchdog raises and clears [`Fault`]s (each transition logged and
//! counted), takes the most severe [`Reaction`], and returns the command to send, always
//! within the acceleration limits except for [`Reaction::Zero`] (the robot is not listening
//! then, or must not move: e-stop, exception, RC, standby, robot fault).
//!
//! **Latching.** A stop that the robot or an operator declared ([`Fault::latches`]: e-stop,
//! exception, RC take-over, robot error, motor-driver fault) stays active after its cause is
//! gone, through any sequence of frames, until [`Watchdog::resume`] is called (the
//! authenticated operator resume message) while no cause is active. With
//! [`WatchdogConfig::resume_after_fault`] it instead ends by itself once no cause has been
//! active for `resume_hold_ms`. Stops the controller derives from its own inputs (no
//! tracks, target lost, no feedback, overrun, planner trouble) end with their cause: they are
//! conditions of the following function, not safety stops (docs/safety.md).
//!
//! The ramp starts from the robot's measured speed (0x221) whenever the chain of commands
//! was broken (a gap of more than [`RESEED_GAP_US`] between steps, stale feedback, a zero
//! reaction), not from the last command, which the robot may not have followed.
//!
//! | fault | reaction | latches |
//! |---|---|---|
//! | no valid track frame for `track_timeout_ms` | decelerate to standstill (`accel_v`, `accel_omega`) | no |
//! | target lost (planner) or absent for `target_missing_ms` (not while the planner searches) | stop (`stop_decel_v`, `stop_decel_omega`) | no |
//! | no 0x211 or no 0x221 for `feedback_timeout_ms` | stop; zero once stale for [`ROBOT_PROTECTION_US`] | no |
//! | planner returned invalid input | stop | no |
//! | no feasible following point for `no_feasible_ms` | stop | no |
//! | e-stop, exception, RC mode | zero at once | yes |
//! | robot error bit / motor-driver fault bit ([`crate::drive::faults`]) | zero at once | yes |
//! | robot not in CAN mode, v1 firmware | zero at once | no |
//! | planner overrun | fallback: decelerate for this planning period | no |

use crate::config::{duration, positive_upto, ConfigError, Problem};
use crate::drive::ControlState;
use crate::planner::Status;
use crate::types::{Command, Instant, Millis};
use serde::{Deserialize, Serialize};

/// The robot sets its own speed to zero after this long without a 0x111 (communication
/// protection). Feedback stale this long: the robot has either stopped itself or cannot be
/// seen; the watchdog then sends zero instead of ramping down a speed nobody confirms.
pub const ROBOT_PROTECTION_US: i64 = 500_000;

/// A gap between two steps longer than this breaks the command chain: the ramp restarts
/// from the measured speed (the I/O tick is 20 ms; two missed ticks).
pub const RESEED_GAP_US: i64 = 50_000;

/// Watchdog limits (TOML section `[watchdog]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogConfig {
    /// No valid track frame for this long → decelerate, ms.
    pub track_timeout_ms: Millis,
    /// Target absent from the track frames for this long → stop, ms.
    pub target_missing_ms: Millis,
    /// No 0x211 or no 0x221 from the robot for this long → stop, ms.
    pub feedback_timeout_ms: Millis,
    /// The planner finds no feasible following point for this long → stop, ms.
    pub no_feasible_ms: Millis,
    /// Linear acceleration limit (normal driving and deceleration), m/s².
    pub accel_v: f32,
    /// Angular acceleration limit, rad/s².
    pub accel_omega: f32,
    /// Linear deceleration for a stop, m/s².
    pub stop_decel_v: f32,
    /// Angular deceleration for a stop, rad/s².
    pub stop_decel_omega: f32,
    /// Consecutive planner overruns after which the loop is unhealthy (no systemd kick).
    pub overrun_limit: u32,
    /// When true, a latched stop ends by itself once its cause has been gone for
    /// `resume_hold_ms`; when false (default) only an operator resume message ends it.
    pub resume_after_fault: bool,
    /// With `resume_after_fault`: how long no cause may be active before motion resumes, ms.
    pub resume_hold_ms: Millis,
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self {
            track_timeout_ms: Millis::new(300),
            target_missing_ms: Millis::new(1000),
            feedback_timeout_ms: Millis::new(200),
            no_feasible_ms: Millis::new(500),
            accel_v: 1.0,
            accel_omega: 2.0,
            stop_decel_v: 2.0,
            stop_decel_omega: 4.0,
            overrun_limit: 5,
            resume_after_fault: false,
            resume_hold_ms: Millis::new(2000),
        }
    }
}

impl WatchdogConfig {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        duration(
            "watchdog.track_timeout_ms",
            self.track_timeout_ms,
            20,
            10_000,
        )?;
        duration(
            "watchdog.target_missing_ms",
            self.target_missing_ms,
            0,
            10_000,
        )?;
        // The robot stops by itself 500 ms after its last command.
        duration(
            "watchdog.feedback_timeout_ms",
            self.feedback_timeout_ms,
            20,
            450,
        )?;
        duration("watchdog.no_feasible_ms", self.no_feasible_ms, 0, 10_000)?;
        positive_upto("watchdog.accel_v", self.accel_v, 20.0)?;
        positive_upto("watchdog.accel_omega", self.accel_omega, 20.0)?;
        positive_upto("watchdog.stop_decel_v", self.stop_decel_v, 20.0)?;
        if self.stop_decel_v < self.accel_v {
            return Err(ConfigError::new(
                "watchdog.stop_decel_v",
                Problem::OutOfRange,
            ));
        }
        positive_upto("watchdog.stop_decel_omega", self.stop_decel_omega, 20.0)?;
        if self.stop_decel_omega < self.accel_omega {
            return Err(ConfigError::new(
                "watchdog.stop_decel_omega",
                Problem::OutOfRange,
            ));
        }
        if self.overrun_limit == 0 {
            return Err(ConfigError::new(
                "watchdog.overrun_limit",
                Problem::NotPositive,
            ));
        }
        duration("watchdog.resume_hold_ms", self.resume_hold_ms, 0, 60_000)?;
        Ok(())
    }
}

/// A fault the watchdog watches for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// No valid track frame within `track_timeout_ms`.
    TrackTimeout,
    /// Target lost.
    TargetLost,
    /// No 0x211 or no 0x221 within `feedback_timeout_ms`.
    FeedbackTimeout,
    /// Robot e-stop.
    EStop,
    /// Robot exception.
    Exception,
    /// The RC transmitter has control.
    RcMode,
    /// The robot is not in CAN command mode (waiting, standby, serial, unrecognised).
    NotInControl,
    /// The planner did not finish before the release instant.
    PlannerOverrun,
    /// The planner reported invalid input.
    PlannerInvalid,
    /// Legacy v1 firmware.
    LegacyFirmware,
    /// A latching error bit in the robot's 0x211 error code.
    RobotError,
    /// A latching fault bit of a motor driver (0x261..=0x264).
    MotorFault,
    /// No feasible following point for `no_feasible_ms`.
    NoFeasiblePoint,
}

/// Number of [`Fault`] kinds.
pub const FAULTS: usize = 13;

impl Fault {
    /// Every fault (index = `Fault as usize` = bit number).
    pub const ALL: [Fault; FAULTS] = [
        Fault::TrackTimeout,
        Fault::TargetLost,
        Fault::FeedbackTimeout,
        Fault::EStop,
        Fault::Exception,
        Fault::RcMode,
        Fault::NotInControl,
        Fault::PlannerOverrun,
        Fault::PlannerInvalid,
        Fault::LegacyFirmware,
        Fault::RobotError,
        Fault::MotorFault,
        Fault::NoFeasiblePoint,
    ];

    /// Its bit in [`Watchdog::faults`].
    pub const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// Its reaction.
    pub const fn reaction(self) -> Reaction {
        match self {
            Fault::PlannerOverrun => Reaction::Fallback,
            Fault::TrackTimeout => Reaction::Decelerate,
            Fault::TargetLost
            | Fault::FeedbackTimeout
            | Fault::PlannerInvalid
            | Fault::NoFeasiblePoint => Reaction::Stop,
            Fault::EStop
            | Fault::Exception
            | Fault::RcMode
            | Fault::NotInControl
            | Fault::LegacyFirmware
            | Fault::RobotError
            | Fault::MotorFault => Reaction::Zero,
        }
    }

    /// True for the stops the robot or an operator declared: they stay active until an
    /// operator resumes (or, with `resume_after_fault`, the hold time passes).
    pub const fn latches(self) -> bool {
        matches!(
            self,
            Fault::EStop | Fault::Exception | Fault::RcMode | Fault::RobotError | Fault::MotorFault
        )
    }

    /// Name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Fault::TrackTimeout => "no valid track frame",
            Fault::TargetLost => "target lost",
            Fault::FeedbackTimeout => "no CAN feedback",
            Fault::EStop => "e-stop",
            Fault::Exception => "robot exception",
            Fault::RcMode => "RC transmitter in control",
            Fault::NotInControl => "robot not in CAN command mode",
            Fault::PlannerOverrun => "planner overrun",
            Fault::PlannerInvalid => "planner invalid input",
            Fault::LegacyFirmware => "legacy v1 firmware",
            Fault::RobotError => "robot error",
            Fault::MotorFault => "motor driver fault",
            Fault::NoFeasiblePoint => "no feasible following point",
        }
    }
}

/// The bits of every latching fault.
pub const LATCHING: u16 = {
    let mut m = 0;
    let mut k = 0;
    while k < FAULTS {
        if Fault::ALL[k].latches() {
            m |= Fault::ALL[k].bit();
        }
        k += 1;
    }
    m
};

/// What the watchdog does, least to most severe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Reaction {
    /// Pass the command (acceleration-limited).
    None,
    /// Overrun fallback: decelerate at the acceleration limits for this period.
    Fallback,
    /// Decelerate to standstill at the acceleration limits.
    Decelerate,
    /// Stop at the stop deceleration.
    Stop,
    /// Send zero at once.
    Zero,
}

impl Reaction {
    /// Telemetry code.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// Name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            Reaction::None => "pass",
            Reaction::Fallback => "fallback",
            Reaction::Decelerate => "decelerate",
            Reaction::Stop => "stop",
            Reaction::Zero => "zero",
        }
    }
}

/// What an operator resume did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResumeOutcome {
    /// The latched stops were cleared (their bits).
    Resumed(u16),
    /// Refused: these latching causes are still active (e.g. the e-stop is still pressed).
    StillActive(u16),
    /// Nothing was latched.
    NothingLatched,
}

/// What the firmware knows at one tick.
#[derive(Debug, Clone, Copy)]
pub struct Inputs {
    /// The tick's time.
    pub now: Instant,
    /// When the last valid track frame was accepted.
    pub last_track: Option<Instant>,
    /// When the target was last present in a track frame.
    pub last_target: Option<Instant>,
    /// Age of the staler of 0x211 and 0x221, µs (None: one of them never came).
    pub feedback_age_us: Option<i64>,
    /// The driver's state.
    pub control: ControlState,
    /// The robot's 0x211 error bits (both positions, [`crate::drive::faults`]).
    pub robot_errors: u16,
    /// OR of the motor drivers' latching fault bits.
    pub motor_faults: u8,
    /// The measured velocities (0x221), when fresh.
    pub measured: Option<Command>,
    /// This planning period's released command is an overrun fallback.
    pub overrun: bool,
    /// Status of the released plan (None: no plan yet).
    pub planner: Option<Status>,
}

/// The watchdog.
#[derive(Debug, Clone)]
pub struct Watchdog {
    cfg: WatchdogConfig,
    faults: u16,
    /// Faults whose cause was active at the last step.
    causes: u16,
    latched: u16,
    reaction: Reaction,
    last: Command,
    last_time: Option<Instant>,
    clear_since: Option<Instant>,
    no_feasible_since: Option<Instant>,
    consecutive_overruns: u32,
    raised: [u32; FAULTS],
    cleared: [u32; FAULTS],
    overruns: u32,
    resumes: u32,
    resumes_refused: u32,
}

fn ramp(from: f32, to: f32, rate: f32, dt: f32) -> f32 {
    let step = rate * dt;
    from + (to - from).clamp(-step, step)
}

/// The ramp's new start after a broken command chain: the measured value, but only between
/// zero and the last command. A reseed may lower the speed to what the robot really does
/// (it zeroed itself during an outage), never raise it (a stale or forged 0x221 must not
/// speed the robot up). NaN keeps the last command.
fn toward_zero(last: f32, measured: f32) -> f32 {
    let (lo, hi) = if last < 0.0 { (last, 0.0) } else { (0.0, last) };
    if measured.is_nan() {
        last
    } else {
        measured.clamp(lo, hi)
    }
}

fn older_than(now: Instant, t: Option<Instant>, limit: Millis) -> bool {
    t.is_none_or(|t| now.micros.saturating_sub(t.micros) > limit.as_micros())
}

impl Watchdog {
    /// A watchdog; no fault raised yet (the first step raises what applies).
    pub const fn new(cfg: WatchdogConfig) -> Self {
        Self {
            cfg,
            faults: 0,
            causes: 0,
            latched: 0,
            reaction: Reaction::None,
            last: Command::ZERO,
            last_time: None,
            clear_since: None,
            no_feasible_since: None,
            consecutive_overruns: 0,
            raised: [0; FAULTS],
            cleared: [0; FAULTS],
            overruns: 0,
            resumes: 0,
            resumes_refused: 0,
        }
    }

    /// Active fault bits (causes now, and latched stops awaiting resume).
    pub fn faults(&self) -> u16 {
        self.faults
    }

    /// Latched stop bits: raised once, held until resumed.
    pub fn latched(&self) -> u16 {
        self.latched
    }

    /// True when a latched stop's causes are gone and only a resume is missing.
    pub fn awaiting_resume(&self) -> bool {
        self.latched != 0 && self.causes & LATCHING == 0
    }

    /// True when `f` is active.
    pub fn has(&self, f: Fault) -> bool {
        self.faults & f.bit() != 0
    }

    /// The current reaction.
    pub fn reaction(&self) -> Reaction {
        self.reaction
    }

    /// The last command returned.
    pub fn last_command(&self) -> Command {
        self.last
    }

    /// Times `f` was raised.
    pub fn raised(&self, f: Fault) -> u32 {
        self.raised[f as usize]
    }

    /// Times `f` was cleared.
    pub fn cleared(&self, f: Fault) -> u32 {
        self.cleared[f as usize]
    }

    /// Overruns seen (planning periods).
    pub fn overruns(&self) -> u32 {
        self.overruns
    }

    /// Operator resumes that cleared a latch, and those refused.
    pub fn resumes(&self) -> (u32, u32) {
        (self.resumes, self.resumes_refused)
    }

    /// True while the loop is healthy enough to kick the systemd watchdog: fewer than
    /// `overrun_limit` consecutive overruns and no refused firmware.
    pub fn healthy(&self) -> bool {
        self.consecutive_overruns < self.cfg.overrun_limit && !self.has(Fault::LegacyFirmware)
    }

    /// Records the outcome of one planning period's release (call once per release).
    pub fn on_release(&mut self, overrun: bool) {
        if overrun {
            self.overruns = self.overruns.saturating_add(1);
            self.consecutive_overruns = self.consecutive_overruns.saturating_add(1);
        } else {
            self.consecutive_overruns = 0;
        }
    }

    /// The operator's decision to go on after a latched stop (an authenticated resume
    /// message). Refused while any latching cause is still active (as of the last step).
    pub fn resume(&mut self) -> ResumeOutcome {
        if self.latched == 0 {
            return ResumeOutcome::NothingLatched;
        }
        let active = self.causes & LATCHING;
        if active != 0 {
            self.resumes_refused = self.resumes_refused.saturating_add(1);
            return ResumeOutcome::StillActive(active);
        }
        let was = self.latched;
        self.latched = 0;
        self.clear_since = None;
        self.resumes = self.resumes.saturating_add(1);
        ResumeOutcome::Resumed(was)
    }

    fn detect(&mut self, i: &Inputs) -> u16 {
        let c = &self.cfg;
        let mut f = 0;
        let mut set = |fault: Fault, on: bool| {
            if on {
                f |= fault.bit();
            }
        };
        set(
            Fault::TrackTimeout,
            older_than(i.now, i.last_track, c.track_timeout_ms),
        );
        set(
            Fault::TargetLost,
            // While the planner searches (bounded by its `occlusion.search_ms`, then it
            // reports TargetLost) an absent target is expected; every other fault still acts.
            i.planner == Some(Status::TargetLost)
                || (i.planner != Some(Status::Searching)
                    && older_than(i.now, i.last_target, c.target_missing_ms)),
        );
        set(
            Fault::FeedbackTimeout,
            i.feedback_age_us
                .is_none_or(|a| a > c.feedback_timeout_ms.as_micros()),
        );
        set(Fault::EStop, i.control == ControlState::EStop);
        set(Fault::Exception, i.control == ControlState::Exception);
        set(Fault::RcMode, i.control == ControlState::RcMode);
        set(
            Fault::LegacyFirmware,
            i.control == ControlState::LegacyFirmware,
        );
        set(
            Fault::NotInControl,
            !matches!(
                i.control,
                ControlState::InControl
                    | ControlState::EStop
                    | ControlState::Exception
                    | ControlState::RcMode
                    | ControlState::LegacyFirmware
            ),
        );
        set(Fault::PlannerOverrun, i.overrun);
        set(
            Fault::PlannerInvalid,
            i.planner == Some(Status::InvalidInput),
        );
        set(
            Fault::RobotError,
            crate::drive::faults::system_latching(i.robot_errors) != 0,
        );
        set(Fault::MotorFault, i.motor_faults != 0);
        if i.planner == Some(Status::NoFeasibleCandidate) {
            let since = *self.no_feasible_since.get_or_insert(i.now);
            set(
                Fault::NoFeasiblePoint,
                i.now.micros.saturating_sub(since.micros) > c.no_feasible_ms.as_micros(),
            );
        } else {
            self.no_feasible_since = None;
        }
        f
    }

    /// Latches new latching causes; ends the latch after the hold time when configured.
    fn update_latch(&mut self, now: Instant) {
        self.latched |= self.causes & LATCHING;
        if self.latched == 0 || self.causes & LATCHING != 0 {
            self.clear_since = None;
            return;
        }
        if !self.cfg.resume_after_fault {
            return;
        }
        let since = *self.clear_since.get_or_insert(now);
        if now.micros.saturating_sub(since.micros) >= self.cfg.resume_hold_ms.as_micros() {
            log::warn!(
                "watchdog: latched stop 0x{:04x} ended after the {} hold (resume_after_fault)",
                self.latched,
                self.cfg.resume_hold_ms
            );
            self.latched = 0;
            self.clear_since = None;
        }
    }

    /// One tick: update the faults from `i`, return the command that may be sent instead
    /// of `wanted`.
    pub fn step(&mut self, i: &Inputs, wanted: Command) -> Command {
        self.causes = self.detect(i);
        self.update_latch(i.now);
        let now_faults = self.causes | self.latched;
        let changed = now_faults ^ self.faults;
        for f in Fault::ALL {
            if changed & f.bit() != 0 {
                let k = f as usize;
                if now_faults & f.bit() != 0 {
                    self.raised[k] = self.raised[k].saturating_add(1);
                    log::warn!(
                        "watchdog: fault raised: {} -> {}{}",
                        f.name(),
                        f.reaction().name(),
                        if f.latches() {
                            " (latched until resumed)"
                        } else {
                            ""
                        }
                    );
                } else {
                    self.cleared[k] = self.cleared[k].saturating_add(1);
                    log::info!("watchdog: fault cleared: {}", f.name());
                }
            }
        }
        let was_stale = self.has(Fault::FeedbackTimeout);
        self.faults = now_faults;
        let mut reaction = Fault::ALL
            .iter()
            .filter(|f| now_faults & f.bit() != 0)
            .map(|f| f.reaction())
            .max()
            .unwrap_or(Reaction::None);
        if i.feedback_age_us.is_none_or(|a| a > ROBOT_PROTECTION_US) {
            reaction = Reaction::Zero;
        }
        let broken = self.reaction == Reaction::Zero
            || was_stale
            || self
                .last_time
                .is_none_or(|t| i.now.micros.saturating_sub(t.micros) > RESEED_GAP_US);
        if reaction != self.reaction {
            log::info!(
                "watchdog: reaction {} -> {}",
                self.reaction.name(),
                reaction.name()
            );
            self.reaction = reaction;
        }
        if broken {
            if let Some(m) = i.measured {
                self.last = Command::new(
                    toward_zero(self.last.v, m.v),
                    toward_zero(self.last.omega, m.omega),
                );
            }
        }
        let dt = match self.last_time {
            Some(t) => (i.now.secs_since(t)).clamp(0.0, 0.1),
            None => 0.0,
        };
        self.last_time = Some(i.now);
        let c = &self.cfg;
        let wanted = Command::new(
            if wanted.v.is_finite() { wanted.v } else { 0.0 },
            if wanted.omega.is_finite() {
                wanted.omega
            } else {
                0.0
            },
        );
        let (target, av, aw) = match reaction {
            Reaction::None => (wanted, c.accel_v, c.accel_omega),
            Reaction::Fallback | Reaction::Decelerate => (Command::ZERO, c.accel_v, c.accel_omega),
            Reaction::Stop => (Command::ZERO, c.stop_decel_v, c.stop_decel_omega),
            Reaction::Zero => (Command::ZERO, f32::INFINITY, f32::INFINITY),
        };
        let out = if reaction == Reaction::Zero {
            Command::ZERO
        } else {
            Command::new(
                ramp(self.last.v, target.v, av, dt),
                ramp(self.last.omega, target.omega, aw, dt),
            )
        };
        self.last = out;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ms: i64) -> Instant {
        Instant::from_millis(ms)
    }

    /// Everything fine at `now`.
    fn ok(now: i64) -> Inputs {
        Inputs {
            now: t(now),
            last_track: Some(t(now)),
            last_target: Some(t(now)),
            feedback_age_us: Some(0),
            control: ControlState::InControl,
            robot_errors: 0,
            motor_faults: 0,
            measured: None,
            overrun: false,
            planner: Some(Status::Following),
        }
    }

    /// Runs 50 Hz ticks from `from` ms to `to` ms with `inputs(ms)`, wanting `cmd`.
    fn run(
        w: &mut Watchdog,
        from: i64,
        to: i64,
        cmd: Command,
        inputs: impl Fn(i64) -> Inputs,
    ) -> Command {
        let mut out = Command::ZERO;
        let mut k = from;
        while k <= to {
            out = w.step(&inputs(k), cmd);
            k += 20;
        }
        out
    }

    fn cruising() -> Watchdog {
        let mut w = Watchdog::new(WatchdogConfig::default());
        let c = run(&mut w, 0, 2000, Command::new(1.0, 0.5), ok);
        assert_eq!(c, Command::new(1.0, 0.5));
        assert_eq!(w.faults(), 0);
        w
    }

    #[test]
    fn passes_commands_within_acceleration_limits() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        w.step(&ok(0), Command::new(1.0, 0.0));
        let c = w.step(&ok(20), Command::new(1.0, 0.0));
        assert!((c.v - 0.02).abs() < 1e-6, "1 m/s² × 20 ms");
        let c = run(&mut w, 40, 1100, Command::new(1.0, 0.0), ok);
        assert_eq!(c.v, 1.0);
        assert_eq!(w.reaction(), Reaction::None);
        assert!(w.healthy());
    }

    #[test]
    fn track_timeout_decelerates_within_limits_then_recovers() {
        let mut w = cruising();
        let stale = |k: i64| Inputs {
            last_track: Some(t(2000)),
            ..ok(k)
        };
        // 300 ms of silence is tolerated.
        run(&mut w, 2020, 2300, Command::new(1.0, 0.5), stale);
        assert!(!w.has(Fault::TrackTimeout));
        let mut prev = w.last_command();
        let mut k = 2320;
        while k <= 3400 {
            let c = w.step(&stale(k), Command::new(1.0, 0.5));
            assert!(prev.v - c.v <= 0.02 + 1e-6, "within accel_v");
            assert!(c.v <= prev.v);
            prev = c;
            k += 20;
        }
        assert!(w.has(Fault::TrackTimeout));
        assert_eq!(w.reaction(), Reaction::Decelerate);
        assert_eq!(prev, Command::ZERO, "standstill after 1 s at 1 m/s²");
        assert_eq!(w.raised(Fault::TrackTimeout), 1);
        run(&mut w, 3420, 3420, Command::new(1.0, 0.5), ok);
        assert!(!w.has(Fault::TrackTimeout));
        assert_eq!(w.cleared(Fault::TrackTimeout), 1);
    }

    #[test]
    fn target_lost_stops() {
        let mut w = cruising();
        let lost = |k: i64| Inputs {
            planner: Some(Status::TargetLost),
            ..ok(k)
        };
        let c = w.step(&lost(2020), Command::new(1.0, 0.5));
        assert_eq!(w.reaction(), Reaction::Stop);
        assert!((c.v - 0.96).abs() < 1e-5, "2 m/s² × 20 ms");
        let c = run(&mut w, 2040, 2500, Command::new(1.0, 0.5), lost);
        assert_eq!(c, Command::ZERO);
        // Target absent from frames for more than target_missing_ms, planner still extrapolating.
        let mut w = cruising();
        let absent = |k: i64| Inputs {
            last_target: Some(t(2000)),
            ..ok(k)
        };
        run(&mut w, 2020, 3000, Command::new(1.0, 0.5), absent);
        assert!(!w.has(Fault::TargetLost));
        run(&mut w, 3020, 3020, Command::new(1.0, 0.5), absent);
        assert!(w.has(Fault::TargetLost));
        // Absent while the planner searches: no stop until the search gives up.
        let mut w = cruising();
        let search = |k: i64| Inputs {
            planner: Some(Status::Searching),
            ..absent(k)
        };
        run(&mut w, 2020, 6000, Command::new(1.0, 0.5), search);
        assert!(!w.has(Fault::TargetLost));
        run(&mut w, 6020, 6020, Command::new(1.0, 0.5), lost);
        assert!(w.has(Fault::TargetLost));
    }

    #[test]
    fn feedback_timeout_stops() {
        let mut w = cruising();
        let f = |age_ms: i64| {
            move |k: i64| Inputs {
                feedback_age_us: Some(age_ms * 1000),
                ..ok(k)
            }
        };
        w.step(&f(200)(2020), Command::new(1.0, 0.5));
        assert!(!w.has(Fault::FeedbackTimeout));
        w.step(&f(201)(2040), Command::new(1.0, 0.5));
        assert!(w.has(Fault::FeedbackTimeout));
        assert_eq!(w.reaction(), Reaction::Stop);
        let c = run(&mut w, 2060, 2600, Command::new(1.0, 0.5), f(500));
        assert_eq!(c, Command::ZERO);
        let never = |k: i64| Inputs {
            feedback_age_us: None,
            ..ok(k)
        };
        let mut w = Watchdog::new(WatchdogConfig::default());
        w.step(&never(0), Command::new(1.0, 0.0));
        assert!(w.has(Fault::FeedbackTimeout));
    }

    #[test]
    fn robot_states_send_zero_at_once() {
        for (state, fault) in [
            (ControlState::EStop, Fault::EStop),
            (ControlState::Exception, Fault::Exception),
            (ControlState::RcMode, Fault::RcMode),
            (ControlState::Enabling, Fault::NotInControl),
            (ControlState::SerialMode, Fault::NotInControl),
            (ControlState::Unrecognised, Fault::NotInControl),
            (ControlState::LegacyFirmware, Fault::LegacyFirmware),
        ] {
            let mut w = cruising();
            let c = w.step(
                &Inputs {
                    control: state,
                    ..ok(2020)
                },
                Command::new(1.0, 0.5),
            );
            assert_eq!(c, Command::ZERO, "{state:?}");
            assert!(w.has(fault));
            assert_eq!(w.reaction(), Reaction::Zero);
            assert_eq!(w.raised(fault), 1);
            let mut c = w.step(&ok(2040), Command::new(1.0, 0.5));
            if fault.latches() {
                // Back to normal: still zero, latched until an operator resumes.
                assert_eq!(c, Command::ZERO, "{state:?} latched");
                assert!(w.awaiting_resume());
                assert_eq!(w.resume(), ResumeOutcome::Resumed(fault.bit()));
                c = w.step(&ok(2060), Command::new(1.0, 0.5));
            }
            // Back in control: accelerates again from zero, within limits.
            assert!((c.v - 0.02).abs() < 1e-6, "{state:?}: {c:?}");
            assert_eq!(w.cleared(fault), 1);
        }
    }

    /// Runs `frames` control states (one per 20 ms tick) and returns the commands.
    fn through(w: &mut Watchdog, from: i64, states: &[ControlState]) -> Vec<Command> {
        states
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                w.step(
                    &Inputs {
                        control: c,
                        ..ok(from + 20 * k as i64)
                    },
                    Command::new(1.0, 0.5),
                )
            })
            .collect()
    }

    #[test]
    fn an_estop_stays_latched_through_any_sequence_of_frames() {
        use ControlState as C;
        let mut w = cruising();
        // E-stop, an unknown vehicle state, then normal frames for a minute.
        let mut seq = vec![C::EStop, C::Unrecognised, C::Enabling];
        seq.extend(std::iter::repeat_n(C::InControl, 3000));
        let out = through(&mut w, 2020, &seq);
        assert!(out.iter().all(|c| *c == Command::ZERO));
        assert!(w.has(Fault::EStop) && w.awaiting_resume());
        // A resume while the e-stop is still pressed is refused.
        through(&mut w, 70_000, &[C::EStop]);
        assert_eq!(w.resume(), ResumeOutcome::StillActive(Fault::EStop.bit()));
        through(&mut w, 70_020, &[C::InControl]);
        assert_eq!(w.resumes(), (0, 1));
        assert_eq!(w.resume(), ResumeOutcome::Resumed(Fault::EStop.bit()));
        assert_eq!(w.resume(), ResumeOutcome::NothingLatched);
        let out = through(&mut w, 70_040, &[C::InControl; 50]);
        assert!(out[49].v > 0.9, "following again: {:?}", out[49]);
        assert_eq!(w.latched(), 0);
    }

    #[test]
    fn leaving_rc_mode_is_latched_like_an_estop() {
        use ControlState as C;
        let mut w = cruising();
        let out = through(&mut w, 2020, &[C::RcMode, C::InControl, C::InControl]);
        assert_eq!(out, vec![Command::ZERO; 3]);
        assert!(w.awaiting_resume());
    }

    #[test]
    fn resume_after_fault_ends_the_latch_after_the_hold() {
        use ControlState as C;
        let mut w = Watchdog::new(WatchdogConfig {
            resume_after_fault: true,
            ..Default::default()
        });
        run(&mut w, 0, 1000, Command::new(1.0, 0.0), ok);
        through(&mut w, 1020, &[C::Exception, C::Unrecognised]);
        // Normal for just under the hold: still zero; an e-stop restarts the hold.
        let out = through(&mut w, 1060, &[C::InControl; 99]);
        assert!(out.iter().all(|c| *c == Command::ZERO));
        through(&mut w, 3040, &[C::EStop]);
        let out = through(&mut w, 3060, &[C::InControl; 100]);
        assert!(out.iter().all(|c| *c == Command::ZERO));
        let out = through(&mut w, 5060, &[C::InControl; 2]);
        assert!(out[1].v > 0.0, "hold over: {out:?}");
    }

    #[test]
    fn robot_error_and_motor_fault_bits_latch_warnings_do_not() {
        for (errors, motor, latch) in [
            (0x0001, 0, Some(Fault::RobotError)),
            (0x0100, 0, Some(Fault::RobotError)),
            (0x0080, 0, Some(Fault::RobotError)),
            (0x0002, 0, None),
            (0x0200, 0, None),
            (0, 0x04, Some(Fault::MotorFault)),
        ] {
            let mut w = cruising();
            let bad = Inputs {
                robot_errors: errors,
                motor_faults: motor,
                ..ok(2020)
            };
            let c = w.step(&bad, Command::new(1.0, 0.5));
            match latch {
                Some(f) => {
                    assert_eq!(c, Command::ZERO, "0x{errors:04x}/0x{motor:02x}");
                    assert!(w.has(f));
                    let c = w.step(&ok(2040), Command::new(1.0, 0.5));
                    assert_eq!(c, Command::ZERO, "latched");
                    assert_eq!(w.latched(), f.bit());
                }
                None => assert!(c.v > 0.9, "0x{errors:04x} only warns"),
            }
        }
    }

    #[test]
    fn the_ramp_restarts_from_the_measured_speed_after_a_gap() {
        let mut w = cruising();
        // 600 ms without a step (I/O stall); the robot zeroed itself after 500 ms.
        let back = Inputs {
            measured: Some(Command::ZERO),
            ..ok(2600)
        };
        let c = w.step(&back, Command::new(1.0, 0.5));
        assert!(
            c.v <= 0.1 + 1e-6,
            "ramps from the measured 0, not from 1.0: {c:?}"
        );
        // Without a gap, the own command chain is kept (the measured speed lags).
        let mut w = cruising();
        let lagging = Inputs {
            measured: Some(Command::new(0.5, 0.0)),
            ..ok(2020)
        };
        let c = w.step(&lagging, Command::new(1.0, 0.5));
        assert_eq!(c, Command::new(1.0, 0.5));
        // A measured speed above the last command (stale or forged) never raises the ramp.
        let mut w = cruising();
        let fast = Inputs {
            measured: Some(Command::new(32.0, -9.0)),
            ..ok(2600)
        };
        let c = w.step(&fast, Command::new(1.0, 0.5));
        assert!(c.v <= 1.0 && c.omega <= 0.5 && c.omega >= 0.0, "{c:?}");
        assert_eq!(toward_zero(-0.4, -0.1), -0.1);
        assert_eq!(toward_zero(-0.4, 0.3), 0.0);
        assert_eq!(toward_zero(0.4, f32::NAN), 0.4);
    }

    #[test]
    fn persistent_no_feasible_point_stops() {
        let mut w = cruising();
        let nf = |k: i64| Inputs {
            planner: Some(Status::NoFeasibleCandidate),
            ..ok(k)
        };
        run(&mut w, 2020, 2500, Command::new(1.0, 0.5), nf);
        assert!(!w.has(Fault::NoFeasiblePoint), "500 ms tolerated");
        run(&mut w, 2520, 2540, Command::new(1.0, 0.5), nf);
        assert!(w.has(Fault::NoFeasiblePoint));
        assert_eq!(w.reaction(), Reaction::Stop);
        let c = run(&mut w, 2560, 3200, Command::new(1.0, 0.5), nf);
        assert_eq!(c, Command::ZERO);
        w.step(&ok(3220), Command::new(1.0, 0.5));
        assert!(!w.has(Fault::NoFeasiblePoint), "not latched");
    }

    #[test]
    fn overrun_falls_back_and_repeated_overruns_are_unhealthy() {
        let mut w = cruising();
        let over = |k: i64| Inputs {
            overrun: true,
            ..ok(k)
        };
        let c = w.step(&over(2020), Command::new(1.0, 0.5));
        assert_eq!(w.reaction(), Reaction::Fallback);
        assert!((c.v - 0.98).abs() < 1e-5);
        for _ in 0..4 {
            w.on_release(true);
        }
        assert!(w.healthy());
        w.on_release(true);
        assert!(!w.healthy());
        assert_eq!(w.overruns(), 5);
        w.on_release(false);
        assert!(w.healthy());
        let inv = |k: i64| Inputs {
            planner: Some(Status::InvalidInput),
            ..ok(k)
        };
        w.step(&inv(2040), Command::ZERO);
        assert!(w.has(Fault::PlannerInvalid));
        assert_eq!(w.reaction(), Reaction::Stop, "most severe wins");
    }

    #[test]
    fn non_finite_wishes_are_zeroed() {
        let mut w = cruising();
        let c = run(
            &mut w,
            2020,
            4000,
            Command::new(f32::NAN, f32::INFINITY),
            ok,
        );
        assert_eq!(c, Command::ZERO);
    }

    #[test]
    fn config_validation() {
        assert!(WatchdogConfig::default().validate().is_ok());
        let e = WatchdogConfig {
            feedback_timeout_ms: Millis::new(600),
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "watchdog.feedback_timeout_ms");
        let e = WatchdogConfig {
            stop_decel_v: 0.1,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "watchdog.stop_decel_v");
    }
}
