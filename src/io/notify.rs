//! The systemd notify protocol on one non-blocking unix datagram socket opened at
//! start-up: `READY=1`, `STOPPING=1` and `WATCHDOG=1` (kicked at half `WATCHDOG_USEC`,
//! only while the caller says the loop is healthy). No allocation per kick.

use crate::types::Instant;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};

/// The notifier.
pub struct Notifier {
    sock: UnixDatagram,
    interval_us: Option<i64>,
    last_kick: Option<Instant>,
    /// Kicks sent.
    pub kicks: u32,
    /// Kicks withheld because the loop was unhealthy.
    pub withheld: u32,
    /// Send failures.
    pub failures: u32,
}

impl Notifier {
    /// From `NOTIFY_SOCKET` / `WATCHDOG_USEC` (None when not started by systemd).
    pub fn from_env() -> Result<Option<Self>, String> {
        let Some(path) = std::env::var_os("NOTIFY_SOCKET") else {
            return Ok(None);
        };
        let path = path.to_string_lossy().into_owned();
        let wd = std::env::var("WATCHDOG_USEC").ok();
        let pid_ok = std::env::var("WATCHDOG_PID")
            .ok()
            .is_none_or(|p| p.trim() == std::process::id().to_string());
        let interval = match (wd, pid_ok) {
            (Some(us), true) => Some(
                us.trim()
                    .parse::<i64>()
                    .map_err(|_| format!("WATCHDOG_USEC={us} is not a number"))?
                    / 2,
            ),
            _ => None,
        };
        Self::connect(&path, interval).map(Some)
    }

    /// Connects to `path` (`@name` = abstract namespace); kicks every `interval_us`.
    pub fn connect(path: &str, interval_us: Option<i64>) -> Result<Self, String> {
        let addr = if let Some(abs) = path.strip_prefix('@') {
            SocketAddr::from_abstract_name(abs.as_bytes())
        } else {
            SocketAddr::from_pathname(path)
        }
        .map_err(|e| format!("NOTIFY_SOCKET={path}: {e}"))?;
        let sock = UnixDatagram::unbound().map_err(|e| format!("notify socket: {e}"))?;
        sock.connect_addr(&addr)
            .map_err(|e| format!("cannot connect to NOTIFY_SOCKET={path}: {e}"))?;
        sock.set_nonblocking(true)
            .map_err(|e| format!("notify socket: {e}"))?;
        Ok(Self {
            sock,
            interval_us: interval_us.filter(|i| *i > 0),
            last_kick: None,
            kicks: 0,
            withheld: 0,
            failures: 0,
        })
    }

    fn send(&mut self, msg: &[u8]) -> bool {
        match self.sock.send(msg) {
            Ok(_) => true,
            Err(e) => {
                self.failures = self.failures.saturating_add(1);
                if self.failures <= 3 {
                    log::warn!("systemd notify failed: {e}");
                }
                false
            }
        }
    }

    /// `READY=1`.
    pub fn ready(&mut self) -> bool {
        self.send(b"READY=1")
    }

    /// `STOPPING=1`.
    pub fn stopping(&mut self) -> bool {
        self.send(b"STOPPING=1")
    }

    /// The watchdog interval in use, µs.
    pub fn interval_us(&self) -> Option<i64> {
        self.interval_us
    }

    /// Kicks the watchdog if due and `healthy`; returns true when a kick was sent.
    pub fn kick(&mut self, now: Instant, healthy: bool) -> bool {
        let Some(iv) = self.interval_us else {
            return false;
        };
        if self
            .last_kick
            .is_some_and(|t| now.micros.saturating_sub(t.micros) < iv)
        {
            return false;
        }
        if !healthy {
            self.withheld = self.withheld.saturating_add(1);
            return false;
        }
        self.last_kick = Some(now);
        let ok = self.send(b"WATCHDOG=1");
        if ok {
            self.kicks += 1;
        }
        ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kicks_only_while_healthy_and_when_due() {
        let dir = std::env::temp_dir().join(format!("adap-rpf-notify-{}", std::process::id()));
        let _ = std::fs::remove_file(&dir);
        let server = UnixDatagram::bind(&dir).unwrap();
        server.set_nonblocking(true).unwrap();
        let mut n = Notifier::connect(dir.to_str().unwrap(), Some(1_000_000)).unwrap();
        assert!(n.ready());
        let mut b = [0u8; 64];
        let k = server.recv(&mut b).unwrap();
        assert_eq!(&b[..k], b"READY=1");
        assert!(!n.kick(Instant::from_millis(0), false));
        assert!(n.kick(Instant::from_millis(10), true));
        assert!(!n.kick(Instant::from_millis(500), true), "not due");
        assert!(n.kick(Instant::from_millis(1010), true));
        assert!(!n.kick(Instant::from_millis(2100), false));
        assert_eq!((n.kicks, n.withheld), (2, 2));
        let k = server.recv(&mut b).unwrap();
        assert_eq!(&b[..k], b"WATCHDOG=1");
        let _ = std::fs::remove_file(&dir);
        assert!(Notifier::connect("/nonexistent/sock", None).is_err());
    }
}
