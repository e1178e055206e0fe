//! The control-mode state machine and the motion-command output.
//!
//! The robot starts in standby and ignores 0x111 until it receives 0x421 = 0x01. The
//! [`Driver`] sends that enable (rate-limited) only while the robot reports *standby with a
//! normal vehicle state*; it never sends it in RC mode, serial mode, e-stop or exception
//! (never fight the RC transmitter or an e-stop). A drop from CAN mode back to standby is
//! a robot reboot: counted, logged, re-enabled. Errors are cleared (0x441) only when
//! [`Driver::request_clear_errors`] is called.
//!
//! The driver reports what the robot says, frame by frame; it latches nothing. Latching a
//! stop until an operator resumes is the watchdog's job ([`crate::watchdog`]), so no
//! sequence of frames can skip it.
//!
//! Protocol v1 is refused only on a consistent picture: at least [`V1_FRAMES`] 0x151 frames
//! within [`V1_WINDOW_MS`] and no v2 system or motion frame in that time. A single 0x151 (a
//! spoofed or stray frame) is counted and ignored; 0x131 is v2's brake command.

use super::faults::{self, Severity, MOTOR_DRIVER_BITS, SYSTEM_ERROR_BITS};
use super::frame::{
    clear_error_frame, control_mode_frame, CanFrame, ClearTarget, ControlMode, Feedback,
    FrameError, MotionCommand, MotorLow, SystemState, VehicleState, VelocityLimits,
};
use super::odometry::Odometer;
use crate::config::{positive_upto, within, ConfigError};
use crate::types::{Command, Instant, Millis};
use serde::{Deserialize, Serialize};

/// Frames produced by one tick (at most: enable, clear error, motion command).
pub type FrameQueue = heapless::Vec<CanFrame, 4>;

/// 0x151 frames needed (with no v2 frame among them) to refuse the robot as v1.
pub const V1_FRAMES: u32 = 5;
/// The window those frames must fall in, and how long no v2 frame may be seen, ms.
pub const V1_WINDOW_MS: i64 = 2000;

/// Driver parameters (TOML section `[drive]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriveConfig {
    /// Most negative linear velocity sent, m/s.
    pub v_min: f32,
    /// Largest linear velocity sent, m/s.
    pub v_max: f32,
    /// Largest |angular velocity| sent, rad/s.
    pub omega_max: f32,
    /// Distance between left and right wheels for odometry, m.
    pub track_width: f32,
    /// Re-send 0x421 = CAN mode at most this often while the robot reports standby, ms.
    pub enable_retry_ms: Millis,
    /// Send 0x441 (clear all errors) once per boot of the computer at start-up (not again
    /// after a restart of the firmware). An explicit operator decision.
    pub clear_errors_at_start: bool,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            v_min: -0.5,
            v_max: 1.5,
            omega_max: 1.0,
            track_width: 0.45,
            enable_retry_ms: Millis::new(100),
            clear_errors_at_start: false,
        }
    }
}

impl DriveConfig {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        within("drive.v_min", self.v_min, -3.0, 0.0)?;
        positive_upto("drive.v_max", self.v_max, 3.0)?;
        positive_upto("drive.omega_max", self.omega_max, 2.5)?;
        within("drive.track_width", self.track_width, 0.1, 2.0)?;
        within(
            "drive.enable_retry_ms",
            self.enable_retry_ms,
            Millis::new(10),
            Millis::new(1000),
        )?;
        Ok(())
    }

    /// The velocity limits.
    pub fn limits(&self) -> VelocityLimits {
        VelocityLimits {
            v_min: self.v_min,
            v_max: self.v_max,
            omega_max: self.omega_max,
        }
    }
}

/// Where the driver stands with the robot (codes are stable: telemetry).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlState {
    /// No system state received yet.
    WaitingForRobot = 0,
    /// Robot in standby: 0x421 = CAN mode is being sent.
    Enabling = 1,
    /// Robot in CAN command mode, vehicle normal: motion commands are obeyed.
    InControl = 2,
    /// The RC transmitter has control (mode 3).
    RcMode = 3,
    /// Another host has control over serial (mode 2).
    SerialMode = 4,
    /// Emergency stop.
    EStop = 5,
    /// Vehicle exception (see the error code).
    Exception = 6,
    /// A vehicle state or mode value this driver does not know.
    Unrecognised = 9,
    /// Legacy v1 firmware: refused.
    LegacyFirmware = 10,
}

impl ControlState {
    /// Telemetry code.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// Short name for logs.
    pub const fn name(self) -> &'static str {
        match self {
            ControlState::WaitingForRobot => "waiting for robot",
            ControlState::Enabling => "enabling CAN mode",
            ControlState::InControl => "in control",
            ControlState::RcMode => "RC transmitter has control",
            ControlState::SerialMode => "serial host has control",
            ControlState::EStop => "e-stop",
            ControlState::Exception => "exception",
            ControlState::Unrecognised => "unrecognised robot state",
            ControlState::LegacyFirmware => "legacy v1 firmware refused",
        }
    }
}

/// Driver counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DriverCounters {
    /// Frames decoded.
    pub frames: u32,
    /// Frames with an unknown id.
    pub unknown: u32,
    /// Frames too short for their id.
    pub short: u32,
    /// 0x421 enables sent.
    pub enables_sent: u32,
    /// Robot reboots (CAN mode → standby) seen.
    pub reboots: u32,
    /// Control-state transitions.
    pub transitions: u32,
    /// 0x441 frames sent.
    pub clears_sent: u32,
    /// Motion commands that had to be clamped.
    pub clamped: u32,
    /// 0x111 or 0x131 frames from another sender seen on the bus (SocketCAN does not
    /// return our own).
    pub foreign_commands: u32,
    /// 0x151 frames (v1 system state) seen.
    pub v1_frames: u32,
    /// Changes of the robot's warning bits (0x211 and motor drivers).
    pub warnings: u32,
}

/// The Scout Mini driver: feed it frames, tick it at 50 Hz.
#[derive(Debug, Clone)]
pub struct Driver {
    cfg: DriveConfig,
    state: ControlState,
    system: Option<SystemState>,
    last_system: Option<Instant>,
    last_motion: Option<Instant>,
    last_enable: Option<Instant>,
    /// First 0x151 of the current v1 window and how many since.
    v1_window: Option<(Instant, u32)>,
    pending_clear: Option<ClearTarget>,
    motors: [Option<MotorLow>; 4],
    warn_bits: (u16, u8),
    measured: Command,
    odometer: Odometer,
    counters: DriverCounters,
}

fn age_us(now: Instant, t: Option<Instant>) -> Option<i64> {
    t.map(|t| now.micros.saturating_sub(t.micros))
}

impl Driver {
    /// Wheel odometry from the robot's 0x311 frames.
    pub fn odometer(&self) -> &Odometer {
        &self.odometer
    }

    /// Frames seen and sent, robot reboots and control-state changes since start-up.
    pub fn counters(&self) -> &DriverCounters {
        &self.counters
    }

    /// A driver (robot assumed in standby until it reports otherwise).
    pub fn new(cfg: DriveConfig) -> Self {
        Self {
            cfg,
            state: ControlState::WaitingForRobot,
            system: None,
            last_system: None,
            last_motion: None,
            last_enable: None,
            v1_window: None,
            pending_clear: cfg.clear_errors_at_start.then_some(ClearTarget::All),
            motors: [None; 4],
            warn_bits: (0, 0),
            measured: Command::ZERO,
            odometer: Odometer::new(cfg.track_width),
            counters: DriverCounters::default(),
        }
    }

    /// The control state.
    pub fn state(&self) -> ControlState {
        self.state
    }

    /// True when motion commands are obeyed by the robot.
    pub fn in_control(&self) -> bool {
        self.state == ControlState::InControl
    }

    /// The last system state.
    pub fn system(&self) -> Option<&SystemState> {
        self.system.as_ref()
    }

    /// Time since the last system-state frame (0x211; None: never).
    pub fn system_age_us(&self, now: Instant) -> Option<i64> {
        age_us(now, self.last_system)
    }

    /// Time since the last motion-state frame (0x221; None: never).
    pub fn motion_age_us(&self, now: Instant) -> Option<i64> {
        age_us(now, self.last_motion)
    }

    /// Age of the staler of the two frames the robot's controller itself sends, 0x211
    /// (system state) and 0x221 (motion state); None when either never came. The motor
    /// drivers' frames do not count: they are other bus nodes, and keep coming when the
    /// main controller hangs.
    pub fn feedback_age_us(&self, now: Instant) -> Option<i64> {
        Some(self.system_age_us(now)?.max(self.motion_age_us(now)?))
    }

    /// The measured velocities (0x221).
    pub fn measured(&self) -> Command {
        self.measured
    }

    /// The 0x211 error bits in both disputed positions (0 before the first frame).
    pub fn error_bits(&self) -> u16 {
        self.system.map_or(0, |s| s.error_bits())
    }

    /// OR of the latching fault bits of the four motor drivers ([`faults::motor_latching`]).
    pub fn motor_faults(&self) -> u8 {
        self.motors
            .iter()
            .flatten()
            .fold(0, |a, m| a | faults::motor_latching(m.driver_state))
    }

    /// Queues one 0x441 for the next tick (an explicit decision, never automatic).
    pub fn request_clear_errors(&mut self, t: ClearTarget) {
        self.pending_clear = Some(t);
    }

    /// Drops a clear-error queued by `clear_errors_at_start` (already sent this boot).
    pub fn cancel_clear_errors(&mut self) {
        self.pending_clear = None;
    }

    fn set(&mut self, s: ControlState) {
        if s != self.state {
            if s == ControlState::LegacyFirmware {
                log::error!(
                    "drive: legacy protocol-v1 firmware detected ({V1_FRAMES} 0x151 frames in {V1_WINDOW_MS} ms, no v2 frame); this driver speaks protocol v2 only: update the Scout Mini firmware"
                );
            } else {
                log::warn!("drive: {} -> {}", self.state.name(), s.name());
            }
            self.state = s;
            self.counters.transitions = self.counters.transitions.saturating_add(1);
        }
    }

    /// Logs (on change only) the warning bits of 0x211 and the motor drivers.
    fn note_warnings(&mut self) {
        let sys = faults::select(&SYSTEM_ERROR_BITS, self.error_bits(), Severity::Warn);
        let mot = self.motors.iter().flatten().fold(0u8, |a, m| {
            a | faults::select(&MOTOR_DRIVER_BITS, m.driver_state as u16, Severity::Warn) as u8
        });
        if (sys, mot) != self.warn_bits {
            self.warn_bits = (sys, mot);
            self.counters.warnings = self.counters.warnings.saturating_add(1);
            if sys | mot as u16 != 0 {
                log::warn!("drive: robot warnings: system 0x{sys:04x}, motor drivers 0x{mot:02x}");
            }
        }
    }

    /// A 0x151 frame at `now`: refuses v1 only on a consistent picture.
    fn on_v1_frame(&mut self, now: Instant) {
        self.counters.v1_frames = self.counters.v1_frames.saturating_add(1);
        let recent_v2 = [self.last_system, self.last_motion]
            .iter()
            .flatten()
            .any(|t| now.micros.saturating_sub(t.micros) <= V1_WINDOW_MS * 1000);
        if recent_v2 {
            if self.counters.v1_frames == 1 {
                log::warn!("drive: a 0x151 (v1) frame among v2 traffic: ignored");
            }
            self.v1_window = None;
            return;
        }
        let (first, n) = match self.v1_window {
            Some((t, n)) if now.micros.saturating_sub(t.micros) <= V1_WINDOW_MS * 1000 => {
                (t, n + 1)
            }
            _ => (now, 1),
        };
        self.v1_window = Some((first, n));
        if n >= V1_FRAMES {
            self.set(ControlState::LegacyFirmware);
        }
    }

    /// Feeds one received frame.
    pub fn on_frame(&mut self, now: Instant, f: &CanFrame) -> Result<Feedback, FrameError> {
        let fb = match Feedback::parse(f) {
            Ok(fb) => fb,
            Err(e) => {
                match e {
                    FrameError::UnknownId => self.counters.unknown += 1,
                    FrameError::TooShort => self.counters.short += 1,
                }
                return Err(e);
            }
        };
        self.counters.frames = self.counters.frames.saturating_add(1);
        if self.state == ControlState::LegacyFirmware {
            return Ok(fb);
        }
        match fb {
            Feedback::LegacyV1System(_) => self.on_v1_frame(now),
            Feedback::MotionCommandEcho(_) | Feedback::BrakeCommandEcho(_) => {
                if self.counters.foreign_commands == 0 {
                    log::warn!(
                        "drive: another node sends motion or brake commands (0x{:03x}) on this bus",
                        f.id
                    );
                }
                self.counters.foreign_commands = self.counters.foreign_commands.saturating_add(1);
            }
            Feedback::System(s) => {
                self.last_system = Some(now);
                self.v1_window = None;
                self.system = Some(s);
                self.on_system(s);
                self.note_warnings();
            }
            Feedback::Motion(m) => {
                self.last_motion = Some(now);
                self.v1_window = None;
                self.measured = m.to_command();
            }
            Feedback::Odometry(o) => self.odometer.update(now, o.left_mm, o.right_mm),
            Feedback::MotorLow(m) => {
                if let Some(slot) = self.motors.get_mut((m.motor as usize).wrapping_sub(1)) {
                    *slot = Some(m);
                }
                self.note_warnings();
            }
            _ => {}
        }
        Ok(fb)
    }

    fn on_system(&mut self, s: SystemState) {
        use ControlState as C;
        match s.vehicle {
            VehicleState::EStop => return self.set(C::EStop),
            VehicleState::Exception => return self.set(C::Exception),
            VehicleState::Unknown(_) => return self.set(C::Unrecognised),
            VehicleState::Normal => {}
        }
        match s.mode {
            ControlMode::Standby => {
                if self.state == C::InControl {
                    self.counters.reboots += 1;
                    log::warn!("drive: robot fell back to standby (reboot?): re-enabling CAN mode");
                }
                self.set(C::Enabling);
            }
            ControlMode::Can => self.set(C::InControl),
            ControlMode::Rc => self.set(C::RcMode),
            ControlMode::Serial => self.set(C::SerialMode),
            ControlMode::Unknown(_) => self.set(C::Unrecognised),
        }
    }

    /// One 50 Hz tick: the frames to send now. `cmd` is what the watchdog allows; it is
    /// clamped to the configured limits, and replaced by zero unless in control.
    pub fn tick(&mut self, now: Instant, cmd: Command, out: &mut FrameQueue) -> MotionCommand {
        out.clear();
        if self.state == ControlState::LegacyFirmware {
            return MotionCommand::ZERO;
        }
        if self.state == ControlState::Enabling {
            let due = self.last_enable.is_none_or(|t| {
                now.micros.saturating_sub(t.micros) >= self.cfg.enable_retry_ms.as_micros()
                    || now < t
            });
            if due {
                let _ = out.push(control_mode_frame(ControlMode::Can));
                self.last_enable = Some(now);
                self.counters.enables_sent += 1;
            }
        }
        if let Some(t) = self.pending_clear.take() {
            if let Some(f) = clear_error_frame(t) {
                log::warn!("drive: sending clear-error {t:?} (explicit request)");
                let _ = out.push(f);
                self.counters.clears_sent += 1;
            }
        }
        let m = if self.in_control() {
            let lim = self.cfg.limits();
            let m = MotionCommand::from_command(cmd, &lim);
            let c = m.to_command();
            if (c.v - cmd.v).abs() > 0.0015 || (c.omega - cmd.omega).abs() > 0.0015 {
                self.counters.clamped = self.counters.clamped.saturating_add(1);
            }
            m
        } else {
            MotionCommand::ZERO
        };
        let _ = out.push(m.emit());
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::frame::id;

    fn sys(vehicle: u8, mode: u8) -> CanFrame {
        CanFrame::new(id::SYSTEM_STATE, [vehicle, mode, 1, 10, 0, 0, 0, 0])
    }

    fn t(ms: i64) -> Instant {
        Instant::from_millis(ms)
    }

    fn ids(q: &FrameQueue) -> heapless::Vec<u16, 4> {
        q.iter().map(|f| f.id).collect()
    }

    #[test]
    fn starts_waiting_and_sends_only_zero() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        assert_eq!(d.state(), ControlState::WaitingForRobot);
        let m = d.tick(t(0), Command::new(1.0, 0.0), &mut q);
        assert_eq!(m, MotionCommand::ZERO);
        assert_eq!(ids(&q).as_slice(), &[0x111]);
        assert_eq!(d.feedback_age_us(t(0)), None);
    }

    #[test]
    fn enables_from_standby_rate_limited_then_commands() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        d.on_frame(t(0), &sys(0, 0)).unwrap();
        assert_eq!(d.state(), ControlState::Enabling);
        d.tick(t(0), Command::new(1.0, 0.0), &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x421, 0x111]);
        assert_eq!(q[0].data[0], 1);
        assert_eq!(q[1].data, [0; 8]);
        d.tick(t(20), Command::ZERO, &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x111], "rate-limited");
        d.tick(t(100), Command::ZERO, &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x421, 0x111]);
        d.on_frame(t(110), &sys(0, 1)).unwrap();
        assert_eq!(d.state(), ControlState::InControl);
        let m = d.tick(t(120), Command::new(0.15, 0.0), &mut q);
        assert_eq!(m.linear_mm_s, 150);
        assert_eq!(ids(&q).as_slice(), &[0x111]);
        assert_eq!(d.counters.enables_sent, 2);
        assert_eq!(d.system_age_us(t(130)), Some(20_000));
    }

    #[test]
    fn reboot_is_counted_and_re_enabled() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        d.on_frame(t(0), &sys(0, 1)).unwrap();
        assert!(d.in_control());
        d.on_frame(t(100), &sys(0, 0)).unwrap();
        assert_eq!(d.state(), ControlState::Enabling);
        assert_eq!(d.counters.reboots, 1);
        d.tick(t(100), Command::new(0.5, 0.0), &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x421, 0x111]);
        assert_eq!(q[1].data, [0; 8]);
    }

    #[test]
    fn never_fights_rc_serial_or_estop() {
        for (v, m, s) in [
            (0, 3, ControlState::RcMode),
            (0, 2, ControlState::SerialMode),
            (1, 1, ControlState::EStop),
            (1, 0, ControlState::EStop),
            (2, 1, ControlState::Exception),
            (0, 9, ControlState::Unrecognised),
            (5, 1, ControlState::Unrecognised),
        ] {
            let mut d = Driver::new(DriveConfig::default());
            let mut q = FrameQueue::new();
            d.on_frame(t(0), &sys(v, m)).unwrap();
            assert_eq!(d.state(), s);
            for k in 0..20 {
                let c = d.tick(t(k * 20), Command::new(1.0, 1.0), &mut q);
                assert_eq!(c, MotionCommand::ZERO);
                assert_eq!(ids(&q).as_slice(), &[0x111], "{s:?}: no 0x421");
            }
            assert_eq!(d.counters.clears_sent, 0, "never clears errors by itself");
        }
    }

    #[test]
    fn reports_each_frame_and_latches_nothing() {
        // The latch is the watchdog's; the driver only tells what the robot says now.
        let mut d = Driver::new(DriveConfig::default());
        for (v, m, st) in [
            (0, 1, ControlState::InControl),
            (1, 1, ControlState::EStop),
            (7, 1, ControlState::Unrecognised),
            (0, 1, ControlState::InControl),
            (0, 3, ControlState::RcMode),
            (0, 0, ControlState::Enabling),
        ] {
            d.on_frame(t(0), &sys(v, m)).unwrap();
            assert_eq!(d.state(), st);
        }
    }

    fn motion_frame() -> CanFrame {
        CanFrame::new(id::MOTION_STATE, [0, 100, 0, 0, 0, 0, 0, 0])
    }

    #[test]
    fn feedback_freshness_needs_both_system_and_motion_frames() {
        let mut d = Driver::new(DriveConfig::default());
        let motor = CanFrame::new(0x261, [0, 240, 0, 30, 25, 0, 0, 0]);
        d.on_frame(t(0), &sys(0, 1)).unwrap();
        assert_eq!(d.feedback_age_us(t(0)), None, "no 0x221 yet");
        d.on_frame(t(0), &motion_frame()).unwrap();
        assert_eq!(d.feedback_age_us(t(10)), Some(10_000));
        assert!((d.measured().v - 0.1).abs() < 1e-6);
        // The main controller hangs: motor drivers (separate nodes) keep talking.
        for k in 1..50 {
            d.on_frame(t(k * 20), &motor).unwrap();
            d.on_frame(t(k * 20), &CanFrame::new(0x311, [0; 8]))
                .unwrap();
        }
        assert_eq!(d.feedback_age_us(t(1000)), Some(1_000_000));
        d.on_frame(t(1000), &sys(0, 1)).unwrap();
        assert_eq!(d.system_age_us(t(1000)), Some(0));
        assert_eq!(
            d.feedback_age_us(t(1000)),
            Some(1_000_000),
            "0x221 still stale"
        );
    }

    #[test]
    fn error_bits_and_motor_faults_are_reported() {
        let mut d = Driver::new(DriveConfig::default());
        assert_eq!(d.error_bits(), 0);
        d.on_frame(
            t(0),
            &CanFrame::new(0x211, [0, 1, 0, 250, 0x00, 0x02, 0, 0]),
        )
        .unwrap();
        assert_eq!(d.error_bits(), 0x0002);
        assert_eq!(d.counters.warnings, 1, "a warning bit appeared");
        d.on_frame(
            t(0),
            &CanFrame::new(0x211, [0, 1, 0, 250, 0x00, 0x02, 0, 0]),
        )
        .unwrap();
        assert_eq!(d.counters.warnings, 1, "logged on change only");
        d.on_frame(t(0), &CanFrame::new(0x263, [0, 0, 0, 0, 0, 0x41, 0, 0]))
            .unwrap();
        assert_eq!(
            d.motor_faults(),
            0,
            "supply-low and enabled flag are not faults"
        );
        d.on_frame(t(0), &CanFrame::new(0x263, [0, 0, 0, 0, 0, 0x04, 0, 0]))
            .unwrap();
        assert_eq!(d.motor_faults(), 0x04);
    }

    #[test]
    fn one_v1_frame_is_not_v1_and_0x131_is_a_brake_command() {
        let mut d = Driver::new(DriveConfig::default());
        d.on_frame(t(0), &sys(0, 1)).unwrap();
        d.on_frame(t(0), &motion_frame()).unwrap();
        for k in 0..20 {
            d.on_frame(t(10 + k * 20), &CanFrame::new(0x151, [0; 8]))
                .unwrap();
            d.on_frame(
                t(10 + k * 20),
                &CanFrame::new(0x131, [1, 0, 0, 0, 0, 0, 0, 0]),
            )
            .unwrap();
        }
        assert_eq!(d.state(), ControlState::InControl, "v2 frames were seen");
        assert_eq!(d.counters.v1_frames, 20);
        assert_eq!(d.counters.foreign_commands, 20);
        // Spaced-out 0x151 frames long after the last v2 frame never add up either.
        let mut d = Driver::new(DriveConfig::default());
        for k in 0..10 {
            d.on_frame(t(k * 600), &CanFrame::new(0x151, [0; 8]))
                .unwrap();
        }
        assert_ne!(d.state(), ControlState::LegacyFirmware);
    }

    #[test]
    fn a_consistent_v1_picture_is_refused_for_good() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        for k in 0..V1_FRAMES as i64 {
            assert_ne!(d.state(), ControlState::LegacyFirmware);
            d.on_frame(t(k * 100), &CanFrame::new(0x151, [0; 8]))
                .unwrap();
        }
        assert_eq!(d.state(), ControlState::LegacyFirmware);
        d.on_frame(t(1000), &sys(0, 1)).unwrap();
        assert_eq!(d.state(), ControlState::LegacyFirmware);
        d.tick(t(1020), Command::new(1.0, 0.0), &mut q);
        assert!(q.is_empty());
    }

    #[test]
    fn clears_errors_only_on_request() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        d.on_frame(t(0), &sys(2, 1)).unwrap();
        d.tick(t(0), Command::ZERO, &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x111]);
        d.request_clear_errors(ClearTarget::All);
        d.tick(t(20), Command::ZERO, &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x441, 0x111]);
        d.tick(t(40), Command::ZERO, &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x111], "once");
        let mut d = Driver::new(DriveConfig {
            clear_errors_at_start: true,
            ..Default::default()
        });
        d.tick(t(0), Command::ZERO, &mut q);
        assert_eq!(ids(&q).as_slice(), &[0x441, 0x111]);
    }

    #[test]
    fn commands_are_clamped_and_counted() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        d.on_frame(t(0), &sys(0, 1)).unwrap();
        let m = d.tick(t(0), Command::new(9.0, -9.0), &mut q);
        assert_eq!((m.linear_mm_s, m.angular_mrad_s), (1500, -1000));
        assert_eq!(d.counters.clamped, 1);
        let m = d.tick(t(20), Command::new(f32::NAN, 0.2), &mut q);
        assert_eq!((m.linear_mm_s, m.angular_mrad_s), (0, 200));
    }

    #[test]
    fn bad_frames_are_counted_not_fatal() {
        let mut d = Driver::new(DriveConfig::default());
        assert!(d.on_frame(t(0), &CanFrame::new(0x7FF, [0; 8])).is_err());
        assert!(d
            .on_frame(t(0), &CanFrame::from_parts(0x211, &[0]).unwrap())
            .is_err());
        assert_eq!((d.counters.unknown, d.counters.short), (1, 1));
        d.on_frame(t(0), &CanFrame::new(0x111, [0; 8])).unwrap();
        assert_eq!(d.counters.foreign_commands, 1);
        assert_eq!(
            d.feedback_age_us(t(0)),
            None,
            "a command is not robot feedback"
        );
        d.on_frame(t(0), &CanFrame::new(0x131, [0; 8])).unwrap();
        assert_eq!(
            d.counters.foreign_commands, 2,
            "0x131 is a v2 brake command"
        );
        assert_eq!(d.state(), ControlState::WaitingForRobot);
        d.on_frame(t(0), &CanFrame::new(0x264, [0, 0, 0, 0, 0, 0x25, 0, 0]))
            .unwrap();
        assert_eq!(d.motor_faults(), 0x24);
    }

    #[test]
    fn config_validation_names_the_field() {
        assert!(DriveConfig::default().validate().is_ok());
        let bad = DriveConfig {
            v_max: f32::NAN,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "drive.v_max");
        let bad = DriveConfig {
            enable_retry_ms: Millis::ZERO,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "drive.enable_retry_ms");
    }
}
