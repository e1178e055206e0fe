//! The control-mode state machine and the motion-command output.
//!
//! The robot starts in standby and ignores 0x111 until it receives 0x421 = 0x01. The
//! [`Driver`] sends that enable (rate-limited) only while the robot reports *standby with a
//! normal vehicle state*; it never sends it in RC mode, serial mode, e-stop or exception
//! (never fight the RC transmitter or an e-stop). A drop from CAN mode back to standby is
//! a robot reboot: counted, logged, re-enabled. Errors are cleared (0x441) only when
//! [`Driver::request_clear_errors`] is called. A legacy v1 frame latches
//! [`ControlState::LegacyFirmware`] for good.

use super::frame::{
    clear_error_frame, control_mode_frame, driver_bits, CanFrame, ClearTarget, ControlMode,
    Feedback, FrameError, MotionCommand, MotorLow, SystemState, VehicleState, VelocityLimits,
};
use super::odometry::Odometer;
use crate::types::{Command, Instant};
use serde::{Deserialize, Serialize};

/// Frames produced by one tick (at most: enable, clear error, motion command).
pub type FrameQueue = heapless::Vec<CanFrame, 4>;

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
    pub enable_retry_ms: u32,
    /// After an e-stop or exception, the vehicle state must read normal this long before
    /// commands resume, ms.
    pub resume_hold_ms: u32,
    /// When false, an e-stop or exception latches the driver until restart.
    pub resume_after_fault: bool,
    /// Send 0x441 (clear all errors) once at start-up. An explicit operator decision.
    pub clear_errors_at_start: bool,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            v_min: -0.5,
            v_max: 1.5,
            omega_max: 1.0,
            track_width: 0.45,
            enable_retry_ms: 100,
            resume_hold_ms: 2000,
            resume_after_fault: true,
            clear_errors_at_start: false,
        }
    }
}

impl DriveConfig {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), &'static str> {
        let fin = |x: f32| x.is_finite();
        if !fin(self.v_min) || self.v_min > 0.0 || self.v_min < -3.0 {
            return Err("drive.v_min must be in [-3, 0] m/s");
        }
        if !fin(self.v_max) || self.v_max <= 0.0 || self.v_max > 3.0 {
            return Err("drive.v_max must be in (0, 3] m/s");
        }
        if !fin(self.omega_max) || self.omega_max <= 0.0 || self.omega_max > 2.5 {
            return Err("drive.omega_max must be in (0, 2.5] rad/s");
        }
        if !fin(self.track_width) || !(0.1..=2.0).contains(&self.track_width) {
            return Err("drive.track_width must be in [0.1, 2] m");
        }
        if !(10..=1000).contains(&self.enable_retry_ms) {
            return Err("drive.enable_retry_ms must be in [10, 1000]");
        }
        if self.resume_hold_ms > 60_000 {
            return Err("drive.resume_hold_ms must be at most 60000");
        }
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

/// Where the driver stands with the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlState {
    /// No system state received yet.
    WaitingForRobot,
    /// Robot in standby: 0x421 = CAN mode is being sent.
    Enabling,
    /// Robot in CAN command mode, vehicle normal: motion commands are obeyed.
    InControl,
    /// The RC transmitter has control (mode 3).
    RcMode,
    /// Another host has control over serial (mode 2).
    SerialMode,
    /// Emergency stop.
    EStop,
    /// Vehicle exception (see the error code).
    Exception,
    /// Vehicle normal again after an e-stop / exception, waiting `resume_hold_ms`.
    Resuming,
    /// After a fault with `resume_after_fault = false`: zero until restart.
    Latched,
    /// A vehicle state or mode value this driver does not know.
    Unrecognised,
    /// Legacy v1 firmware: refused.
    LegacyFirmware,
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
            ControlState::Resuming => "resuming after fault",
            ControlState::Latched => "latched after fault",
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
    /// 0x111 frames from another sender seen on the bus (SocketCAN does not return our own).
    pub foreign_commands: u32,
}

/// The Scout Mini driver: feed it frames, tick it at 50 Hz.
#[derive(Debug, Clone)]
pub struct Driver {
    cfg: DriveConfig,
    state: ControlState,
    system: Option<SystemState>,
    last_feedback: Option<Instant>,
    last_enable: Option<Instant>,
    normal_since: Option<Instant>,
    pending_clear: Option<ClearTarget>,
    motors: [Option<MotorLow>; 4],
    measured: Command,
    /// Wheel odometry.
    pub odometer: Odometer,
    /// Counters.
    pub counters: DriverCounters,
}

impl Driver {
    /// A driver (robot assumed in standby until it reports otherwise).
    pub fn new(cfg: DriveConfig) -> Self {
        Self {
            cfg,
            state: ControlState::WaitingForRobot,
            system: None,
            last_feedback: None,
            last_enable: None,
            normal_since: None,
            pending_clear: cfg.clear_errors_at_start.then_some(ClearTarget::All),
            motors: [None; 4],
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

    /// Time since the last decoded robot frame (None: never).
    pub fn feedback_age_us(&self, now: Instant) -> Option<i64> {
        self.last_feedback
            .map(|t| now.micros.saturating_sub(t.micros))
    }

    /// The measured velocities (0x221).
    pub fn measured(&self) -> Command {
        self.measured
    }

    /// OR of the fault bits of the four motor drivers.
    pub fn motor_faults(&self) -> u8 {
        self.motors
            .iter()
            .flatten()
            .fold(0, |a, m| a | (m.driver_state & driver_bits::FAULTS))
    }

    /// Queues one 0x441 for the next tick (an explicit decision, never automatic).
    pub fn request_clear_errors(&mut self, t: ClearTarget) {
        self.pending_clear = Some(t);
    }

    fn set(&mut self, s: ControlState) {
        if s != self.state {
            if s == ControlState::LegacyFirmware {
                log::error!(
                    "drive: legacy protocol-v1 firmware detected (0x151/0x131 frames); this driver speaks protocol v2 only: update the Scout Mini firmware"
                );
            } else {
                log::warn!("drive: {} -> {}", self.state.name(), s.name());
            }
            self.state = s;
            self.counters.transitions = self.counters.transitions.saturating_add(1);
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
            Feedback::LegacyV1(_) => self.set(ControlState::LegacyFirmware),
            Feedback::MotionCommandEcho(_) => {
                if self.counters.foreign_commands == 0 {
                    log::warn!("drive: another node sends motion commands (0x111) on this bus");
                }
                self.counters.foreign_commands = self.counters.foreign_commands.saturating_add(1);
                return Ok(fb);
            }
            Feedback::System(s) => {
                self.last_feedback = Some(now);
                self.system = Some(s);
                self.on_system(now, s);
            }
            Feedback::Motion(m) => {
                self.last_feedback = Some(now);
                self.measured = m.to_command();
            }
            Feedback::Odometry(o) => {
                self.last_feedback = Some(now);
                self.odometer.update(now, o.left_mm, o.right_mm);
            }
            Feedback::MotorLow(m) => {
                self.last_feedback = Some(now);
                if let Some(slot) = self.motors.get_mut(m.motor as usize - 1) {
                    *slot = Some(m);
                }
            }
            _ => self.last_feedback = Some(now),
        }
        Ok(fb)
    }

    fn on_system(&mut self, now: Instant, s: SystemState) {
        use ControlState as C;
        let faulted = matches!(
            self.state,
            C::EStop | C::Exception | C::Resuming | C::Latched
        );
        match s.vehicle {
            VehicleState::EStop => {
                self.normal_since = None;
                return self.set(C::EStop);
            }
            VehicleState::Exception => {
                self.normal_since = None;
                return self.set(C::Exception);
            }
            VehicleState::Unknown(_) => return self.set(C::Unrecognised),
            VehicleState::Normal => {}
        }
        if faulted {
            if !self.cfg.resume_after_fault {
                return self.set(C::Latched);
            }
            let since = *self.normal_since.get_or_insert(now);
            if now.micros.saturating_sub(since.micros) < self.cfg.resume_hold_ms as i64 * 1000 {
                return self.set(C::Resuming);
            }
            self.normal_since = None;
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
                now.micros.saturating_sub(t.micros) >= self.cfg.enable_retry_ms as i64 * 1000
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
        assert_eq!(d.feedback_age_us(t(130)), Some(20_000));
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
    fn resumes_only_after_the_hold_time() {
        let mut d = Driver::new(DriveConfig::default());
        d.on_frame(t(0), &sys(0, 1)).unwrap();
        d.on_frame(t(100), &sys(1, 1)).unwrap();
        assert_eq!(d.state(), ControlState::EStop);
        d.on_frame(t(200), &sys(0, 1)).unwrap();
        assert_eq!(d.state(), ControlState::Resuming);
        d.on_frame(t(2100), &sys(0, 1)).unwrap();
        assert_eq!(d.state(), ControlState::Resuming);
        d.on_frame(t(2200), &sys(0, 1)).unwrap();
        assert_eq!(d.state(), ControlState::InControl);
        // An e-stop during the hold restarts it.
        d.on_frame(t(2300), &sys(2, 1)).unwrap();
        d.on_frame(t(2400), &sys(0, 0)).unwrap();
        d.on_frame(t(3000), &sys(1, 0)).unwrap();
        d.on_frame(t(4500), &sys(0, 0)).unwrap();
        assert_eq!(d.state(), ControlState::Resuming);
        d.on_frame(t(6500), &sys(0, 0)).unwrap();
        assert_eq!(d.state(), ControlState::Enabling);
    }

    #[test]
    fn latches_when_configured() {
        let mut d = Driver::new(DriveConfig {
            resume_after_fault: false,
            ..Default::default()
        });
        d.on_frame(t(0), &sys(1, 1)).unwrap();
        for k in 1..100 {
            d.on_frame(t(k * 100), &sys(0, 1)).unwrap();
            assert_eq!(d.state(), ControlState::Latched);
        }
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
    fn v1_firmware_is_refused_for_good() {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = FrameQueue::new();
        d.on_frame(t(0), &CanFrame::new(0x151, [0; 8])).unwrap();
        assert_eq!(d.state(), ControlState::LegacyFirmware);
        d.on_frame(t(10), &sys(0, 1)).unwrap();
        assert_eq!(d.state(), ControlState::LegacyFirmware);
        d.tick(t(20), Command::new(1.0, 0.0), &mut q);
        assert!(q.is_empty());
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
        assert_eq!(d.state(), ControlState::WaitingForRobot);
        d.on_frame(t(0), &CanFrame::new(0x264, [0, 0, 0, 0, 0, 0x24, 0, 0]))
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
        assert!(bad.validate().unwrap_err().contains("drive.v_max"));
        let bad = DriveConfig {
            enable_retry_ms: 0,
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .contains("drive.enable_retry_ms"));
    }
}
