//! Regression tests for what fuzzing and the attacks on the binary found in the
//! firmware. Each test fails on the code before its fix.

use adap_rpf::control::{
    CanBus, Datagrams, Firmware, FirmwareParams, PlanExec, PlanRequest, PlanResult,
};
use adap_rpf::drive::CanFrame;
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::Key;
use adap_rpf::Instant;
use std::net::SocketAddr;

const SRC: &str = "10.1.1.1:5000";

/// A socket that hands out one datagram the way `recv_from` does: truncated to the buffer,
/// returning the truncated length.
struct Truncating(Option<Vec<u8>>);

impl Datagrams for Truncating {
    fn recv(&mut self, buf: &mut [u8]) -> Option<(usize, SocketAddr)> {
        let d = self.0.take()?;
        let n = d.len().min(buf.len());
        buf[..n].copy_from_slice(&d[..n]);
        Some((n, SRC.parse().unwrap()))
    }
    fn send_to(&mut self, _: &[u8], _: SocketAddr) -> bool {
        true
    }
}

struct NoBus;
impl CanBus for NoBus {
    fn recv(&mut self) -> Option<CanFrame> {
        None
    }
    fn send(&mut self, _: &CanFrame) -> bool {
        true
    }
}

struct NoPlan;
impl PlanExec for NoPlan {
    fn start(&mut self, _: &PlanRequest) {}
    fn poll(&mut self) -> Option<PlanResult> {
        None
    }
}

/// Found by the `oversized` attack of tests/hostile_network.rs: a datagram longer than
/// `MAX_DATAGRAM` was truncated by `recv_from` to exactly `MAX_DATAGRAM` bytes and then
/// checked (an HMAC over 1440 bytes) as if it were complete, and counted as a bad MAC.
/// Fix: the loop's receive buffer is one byte longer, so it is refused by its length.
#[test]
fn an_oversized_datagram_is_refused_by_length_not_by_mac() {
    let key = Key::new(b"regression test key of 32 bytes.").unwrap();
    let mut allow = AllowList::new();
    allow.push("10.1.1.1".parse().unwrap()).unwrap();
    let mut fw = Firmware::new(
        FirmwareParams::default(),
        key,
        allow,
        Instant::from_millis(0),
    );
    let mut d = vec![0x52, 0x50, 1, 1];
    d.extend_from_slice(&[0; 16]);
    d.extend_from_slice(&[0xAB; 3000]);
    let mut udp = Truncating(Some(d));
    fw.tick(
        Instant::from_millis(0),
        0,
        &mut NoBus,
        &mut udp,
        &mut NoPlan,
    )
    .unwrap();
    let c = *fw.receiver().counters();
    assert_eq!((c.malformed, c.bad_mac), (1, 0), "{c:?}");
}
