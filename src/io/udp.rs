//! The UDP transport: one non-blocking socket, errors counted and logged, never fatal.

use super::clock::MonoClock;
use crate::control::transport::Datagrams;
use crate::types::Instant;
use nix::poll::{ppoll, PollFd, PollFlags};
use nix::sys::time::TimeSpec;
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsFd;

/// A non-blocking UDP socket.
pub struct UdpTransport {
    sock: UdpSocket,
    /// Receive errors (other than "no datagram").
    pub recv_errors: u32,
    /// Send errors.
    pub send_errors: u32,
    /// `ppoll` failures other than a signal (each wait then sleeps to its deadline).
    pub poll_errors: u32,
}

impl UdpTransport {
    /// Binds `addr` and makes the socket non-blocking.
    pub fn bind(addr: SocketAddr) -> std::io::Result<Self> {
        let sock = UdpSocket::bind(addr)?;
        sock.set_nonblocking(true)?;
        Ok(Self {
            sock,
            recv_errors: 0,
            send_errors: 0,
            poll_errors: 0,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.sock.local_addr()
    }

    /// Waits until a datagram can be read or `until` (on `clock`) has come, whichever is
    /// first (`ppoll`, nanosecond timeout; at once when `until` has passed). True when a
    /// datagram is waiting. A signal restarts the wait for the time left; any other poll
    /// error is counted and logged (rate-limited) and the wait becomes a plain sleep to
    /// `until`, so a failing `ppoll` can never turn the loop into a busy spin.
    pub fn wait_readable(&mut self, clock: &MonoClock, until: Instant) -> bool {
        let fd = self.sock.as_fd();
        wait_with(clock, until, &mut self.poll_errors, |timeout| {
            let mut fds = [PollFd::new(fd, PollFlags::POLLIN)];
            ppoll(&mut fds, Some(timeout), None)
        })
    }
}

/// [`UdpTransport::wait_readable`]'s rule around one `poll` call (tests give it a failing
/// one).
fn wait_with(
    clock: &MonoClock,
    until: Instant,
    errors: &mut u32,
    mut poll: impl FnMut(TimeSpec) -> nix::Result<i32>,
) -> bool {
    loop {
        let left_us = until.micros.saturating_sub(clock.now().micros);
        if left_us <= 0 {
            return false;
        }
        let timeout = TimeSpec::new(left_us / 1_000_000, (left_us % 1_000_000) * 1000);
        match poll(timeout) {
            Ok(n) => return n > 0,
            Err(nix::errno::Errno::EINTR) => continue,
            Err(e) => {
                *errors = errors.saturating_add(1);
                if *errors <= 10 || *errors % 1000 == 0 {
                    log::warn!(
                        "udp: ppoll failed ({} so far): {e}; sleeping to the deadline",
                        *errors
                    );
                }
                clock.sleep_until(until);
                return false;
            }
        }
    }
}

impl Datagrams for UdpTransport {
    fn recv(&mut self, buf: &mut [u8]) -> Option<(usize, SocketAddr)> {
        loop {
            match self.sock.recv_from(buf) {
                Ok(r) => return Some(r),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return None,
                Err(e) if e.kind() == ErrorKind::Interrupted => continue,
                Err(e) => {
                    // E.g. ECONNREFUSED reported for an earlier telemetry send.
                    self.recv_errors = self.recv_errors.saturating_add(1);
                    if self.recv_errors <= 10 || self.recv_errors % 1000 == 0 {
                        log::warn!("udp: receive error ({} so far): {e}", self.recv_errors);
                    }
                    return None;
                }
            }
        }
    }

    fn send_to(&mut self, buf: &[u8], to: SocketAddr) -> bool {
        match self.sock.send_to(buf, to) {
            Ok(_) => true,
            Err(e) => {
                self.send_errors = self.send_errors.saturating_add(1);
                if self.send_errors <= 10 || self.send_errors % 1000 == 0 {
                    log::warn!(
                        "udp: send to {to} failed ({} so far): {e}",
                        self.send_errors
                    );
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
    fn a_failing_poll_sleeps_to_the_deadline_instead_of_spinning() {
        let clock = MonoClock::new();
        let until = clock.now().add_micros(30_000);
        let (mut errors, mut calls) = (0, 0);
        let ready = wait_with(&clock, until, &mut errors, |_| {
            calls += 1;
            Err(nix::errno::Errno::ENOMEM)
        });
        assert!(!ready);
        assert!(clock.now() >= until, "returned before the deadline");
        assert_eq!((errors, calls), (1, 1));
    }

    #[test]
    fn a_signal_restarts_the_wait_and_a_ready_socket_ends_it() {
        let clock = MonoClock::new();
        let until = clock.now().add_micros(1_000_000);
        let (mut errors, mut calls) = (0, 0);
        let ready = wait_with(&clock, until, &mut errors, |t| {
            calls += 1;
            assert!(t.tv_sec() == 0 || t.tv_sec() == 1);
            if calls < 3 {
                Err(nix::errno::Errno::EINTR)
            } else {
                Ok(1)
            }
        });
        assert!(ready);
        assert_eq!((errors, calls), (0, 3));
        assert!(clock.now() < until);
    }
}
