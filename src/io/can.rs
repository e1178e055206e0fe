//! The SocketCAN transport (`socketcan` 4). A missing, downed or unsupported interface,
//! write errors and bus-off are logged (once per change), counted and retried: the loop
//! keeps running (the watchdog stops the robot on missing feedback), never a panic.
//! Reopening allocates (interface-name lookup); that only happens on the fault path.

use crate::control::transport::CanBus;
use crate::drive::CanFrame;
use crate::types::{Instant, Millis};
use socketcan::{
    CanDataFrame, CanFrame as ScFrame, CanSocket, EmbeddedFrame, Id, Socket, SocketOptions,
    StandardId,
};
use std::io::ErrorKind;

/// SocketCAN counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CanCounters {
    /// Successful opens.
    pub opens: u32,
    /// Failed opens.
    pub open_failures: u32,
    /// Frames received.
    pub rx: u32,
    /// Frames sent.
    pub tx: u32,
    /// Frames not sent (queue full, bus-off, interface down).
    pub tx_failures: u32,
    /// Receive errors.
    pub rx_errors: u32,
    /// Error frames received.
    pub error_frames: u32,
    /// Bus-off error frames.
    pub bus_off: u32,
    /// Extended-id or remote frames ignored.
    pub ignored: u32,
}

/// A SocketCAN interface that reopens itself.
pub struct SocketCanBus {
    iface: String,
    sock: Option<CanSocket>,
    retry_us: i64,
    next_open: Instant,
    now: Instant,
    last_problem: Option<ErrorKind>,
    counters: CanCounters,
}

/// A hint for an open/IO error, for the log.
pub fn hint(e: &std::io::Error) -> &'static str {
    match e.raw_os_error() {
        Some(libc::EAFNOSUPPORT) => " (this kernel has no SocketCAN support: load the `can`/`can_raw` modules, or use --dry-run)",
        Some(libc::ENODEV) => " (no such interface: check `ip link`, or --can-iface)",
        Some(libc::ENETDOWN) => " (interface is down: `ip link set can0 up type can bitrate 500000`)",
        Some(libc::EPERM) | Some(libc::EACCES) => " (permission denied)",
        Some(libc::ENOBUFS) => " (transmit queue full: bus-off or no other node acknowledging)",
        _ => "",
    }
}

impl SocketCanBus {
    /// Opens, frames sent and received, and errors since start-up.
    pub fn counters(&self) -> &CanCounters {
        &self.counters
    }

    /// A bus on `iface`, (re)opened at most every `retry` (at least 10 ms). Nothing is
    /// opened until the first [`CanBus::service`] call (or [`SocketCanBus::try_open`]).
    pub fn new(iface: &str, retry: Millis) -> Self {
        Self {
            iface: iface.to_string(),
            sock: None,
            retry_us: retry.as_micros().max(10_000),
            next_open: Instant::from_micros(i64::MIN),
            now: Instant::from_micros(0),
            last_problem: None,
            counters: CanCounters::default(),
        }
    }

    /// True when the socket is open.
    pub fn is_open(&self) -> bool {
        self.sock.is_some()
    }

    fn problem(&mut self, what: &str, e: &std::io::Error) {
        if self.last_problem != Some(e.kind()) {
            log::error!("can: {what} on {}: {e}{}", self.iface, hint(e));
            self.last_problem = Some(e.kind());
        }
    }

    /// Tries to open the interface now.
    pub fn try_open(&mut self, now: Instant) -> Result<(), std::io::Error> {
        self.next_open = now.add_micros(self.retry_us);
        let r = CanSocket::open(&self.iface).and_then(|s| {
            s.set_nonblocking(true)?;
            s.set_error_filter_accept_all()?;
            Ok(s)
        });
        match r {
            Ok(s) => {
                self.sock = Some(s);
                self.counters.opens += 1;
                // While a problem persists (e.g. a downed interface that opens but cannot
                // send), reopening stays quiet; the first successful send logs recovery.
                if self.last_problem.is_none() {
                    log::info!("can: {} open", self.iface);
                }
                Ok(())
            }
            Err(e) => {
                self.counters.open_failures = self.counters.open_failures.saturating_add(1);
                self.problem("cannot open", &e);
                Err(e)
            }
        }
    }

    fn lost(&mut self, e: &std::io::Error) {
        self.problem("interface lost, will reopen", e);
        self.sock = None;
        self.next_open = self.now.add_micros(self.retry_us);
    }

    fn fatal_for_socket(e: &std::io::Error) -> bool {
        matches!(
            e.raw_os_error(),
            Some(libc::ENETDOWN) | Some(libc::ENODEV) | Some(libc::ENXIO) | Some(libc::EBADF)
        )
    }
}

impl CanBus for SocketCanBus {
    fn service(&mut self, now: Instant) {
        self.now = now;
        if self.sock.is_none() && now >= self.next_open {
            let _ = self.try_open(now);
        }
    }

    fn recv(&mut self) -> Option<CanFrame> {
        loop {
            let sock = self.sock.as_ref()?;
            match sock.read_frame() {
                Ok(ScFrame::Data(d)) => {
                    let Id::Standard(id) = d.id() else {
                        self.counters.ignored += 1;
                        continue;
                    };
                    self.counters.rx = self.counters.rx.wrapping_add(1);
                    return CanFrame::from_parts(id.as_raw() as u32, d.data());
                }
                Ok(ScFrame::Remote(_)) => self.counters.ignored += 1,
                Ok(ScFrame::Error(e)) => {
                    self.counters.error_frames = self.counters.error_frames.saturating_add(1);
                    if e.error_bits() & libc::CAN_ERR_BUSOFF != 0 {
                        self.counters.bus_off = self.counters.bus_off.saturating_add(1);
                        log::error!(
                            "can: {} is bus-off (count {}): no frames go out until the controller restarts (set `restart-ms` on the interface)",
                            self.iface,
                            self.counters.bus_off
                        );
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => return None,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => {
                    self.counters.rx_errors = self.counters.rx_errors.saturating_add(1);
                    if Self::fatal_for_socket(&e) {
                        self.lost(&e);
                    } else {
                        self.problem("receive error", &e);
                    }
                    return None;
                }
            }
        }
    }

    fn send(&mut self, f: &CanFrame) -> bool {
        let Some(sock) = self.sock.as_ref() else {
            self.counters.tx_failures = self.counters.tx_failures.saturating_add(1);
            return false;
        };
        let Some(id) = StandardId::new(f.id) else {
            return false;
        };
        let Some(frame) = CanDataFrame::new(id, f.bytes()) else {
            return false;
        };
        match sock.write_frame(&ScFrame::Data(frame)) {
            Ok(()) => {
                self.counters.tx = self.counters.tx.wrapping_add(1);
                if self.last_problem.is_some() {
                    log::info!("can: {} sending again", self.iface);
                    self.last_problem = None;
                }
                true
            }
            Err(e) => {
                self.counters.tx_failures = self.counters.tx_failures.saturating_add(1);
                if Self::fatal_for_socket(&e) {
                    self.lost(&e);
                } else {
                    self.problem("write failed", &e);
                }
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_can_support_or_interface_is_handled() {
        // This kernel has no SocketCAN (EAFNOSUPPORT); elsewhere the interface is missing
        // (ENODEV). Either way: an error, a retry later, frames refused, no panic.
        let mut bus = SocketCanBus::new("adaprpf-none0", Millis::new(100));
        bus.service(Instant::from_millis(0));
        assert!(!bus.is_open());
        assert_eq!(bus.counters.open_failures, 1);
        assert!(bus.recv().is_none());
        assert!(!bus.send(&CanFrame::new(0x111, [0; 8])));
        bus.service(Instant::from_millis(50));
        assert_eq!(bus.counters.open_failures, 1, "retry only after retry_ms");
        bus.service(Instant::from_millis(100));
        assert_eq!(bus.counters.open_failures, 2);
        assert_eq!(bus.counters.tx_failures, 1);
    }

    #[test]
    fn an_existing_non_can_interface_is_handled() {
        // `lo` exists: here socket(AF_CAN) itself fails (EAFNOSUPPORT); with SocketCAN in
        // the kernel, binding a CAN socket to it may fail or succeed. Never a panic.
        let mut bus = SocketCanBus::new("lo", Millis::new(100));
        match bus.try_open(Instant::from_millis(0)) {
            Err(e) if e.raw_os_error() == Some(libc::EAFNOSUPPORT) => {
                assert!(hint(&e).contains("SocketCAN"));
                assert_eq!(bus.counters.open_failures, 1);
            }
            Err(_) => assert_eq!(bus.counters.open_failures, 1),
            Ok(()) => {
                let _ = bus.recv();
                let _ = bus.send(&CanFrame::new(0x111, [0; 8]));
            }
        }
    }

    #[test]
    fn hints_name_the_cause() {
        let e = std::io::Error::from_raw_os_error(libc::EAFNOSUPPORT);
        assert!(hint(&e).contains("SocketCAN"));
        let e = std::io::Error::from_raw_os_error(libc::ENETDOWN);
        assert!(hint(&e).contains("down"));
    }
}
