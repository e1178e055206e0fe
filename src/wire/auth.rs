//! Authentication: the pre-shared key and HMAC-SHA256, the sliding replay window and the
//! source-address allow-list.

use core::net::IpAddr;
use hmac::{KeyInit, Mac};

type HmacSha256 = hmac::Hmac<sha2::Sha256>;

/// Tag bytes (full HMAC-SHA256 output).
pub const TAG_BYTES: usize = 32;
/// Shortest key accepted, bytes.
pub const MIN_KEY: usize = 16;
/// Longest key accepted, bytes.
pub const MAX_KEY: usize = 64;
/// Most source addresses in an allow-list.
pub const MAX_SOURCES: usize = 8;

/// Why a key is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyError {
    /// Shorter than [`MIN_KEY`] or longer than [`MAX_KEY`] bytes.
    BadLength,
    /// A hex key file with a character that is not a hex digit, or an odd number of digits.
    BadHex,
}

impl core::fmt::Display for KeyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            KeyError::BadLength => write!(f, "key must be {MIN_KEY} to {MAX_KEY} bytes"),
            KeyError::BadHex => f.write_str("key must be hex digits (two per byte)"),
        }
    }
}

/// The pre-shared key, with the HMAC state keyed once.
#[derive(Clone)]
pub struct Key {
    mac: HmacSha256,
}

impl core::fmt::Debug for Key {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Key(..)")
    }
}

impl Key {
    /// A key from raw bytes ([`MIN_KEY`]..=[`MAX_KEY`]).
    pub fn new(bytes: &[u8]) -> Result<Key, KeyError> {
        if bytes.len() < MIN_KEY || bytes.len() > MAX_KEY {
            return Err(KeyError::BadLength);
        }
        let mac = HmacSha256::new_from_slice(bytes).map_err(|_| KeyError::BadLength)?;
        Ok(Key { mac })
    }

    /// A key from hex text (surrounding whitespace ignored), as in a key file.
    pub fn from_hex(text: &str) -> Result<Key, KeyError> {
        let t = text.trim().as_bytes();
        if t.len() % 2 != 0 {
            return Err(KeyError::BadHex);
        }
        let mut raw = [0u8; MAX_KEY];
        if t.len() / 2 > MAX_KEY {
            return Err(KeyError::BadLength);
        }
        for (i, pair) in t.chunks(2).enumerate() {
            let hi = hex_digit(pair[0]).ok_or(KeyError::BadHex)?;
            let lo = hex_digit(pair[1]).ok_or(KeyError::BadHex)?;
            raw[i] = hi << 4 | lo;
        }
        Key::new(&raw[..t.len() / 2])
    }

    /// The tag of `data`.
    pub fn tag(&self, data: &[u8]) -> [u8; TAG_BYTES] {
        let mut m = self.mac.clone();
        m.update(data);
        let out = m.finalize().into_bytes();
        let mut t = [0u8; TAG_BYTES];
        t.copy_from_slice(&out[..TAG_BYTES]);
        t
    }

    /// True when `tag` is the tag of `data` (constant time).
    pub fn verify(&self, data: &[u8], tag: &[u8]) -> bool {
        let mut m = self.mac.clone();
        m.update(data);
        m.verify_slice(tag).is_ok()
    }
}

fn hex_digit(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Why a sequence number is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayError {
    /// Already accepted once.
    Replayed,
    /// Older than the window.
    TooOld,
}

/// A 64-wide sliding anti-replay window (as IPsec's): the highest sequence number accepted
/// so far plus a bitmap of the 63 below it. Out-of-order delivery within the window is
/// accepted once; anything older or repeated is refused.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReplayWindow {
    top: Option<u64>,
    bits: u64,
}

impl ReplayWindow {
    /// Window width.
    pub const WIDTH: u64 = 64;

    /// An empty window (accepts any first number).
    pub const fn new() -> Self {
        Self { top: None, bits: 0 }
    }

    /// Checks `seq` without recording it.
    pub fn check(&self, seq: u64) -> Result<(), ReplayError> {
        let Some(top) = self.top else { return Ok(()) };
        if seq > top {
            return Ok(());
        }
        let back = top - seq;
        if back >= Self::WIDTH {
            Err(ReplayError::TooOld)
        } else if self.bits & (1u64 << back) != 0 {
            Err(ReplayError::Replayed)
        } else {
            Ok(())
        }
    }

    /// Checks and records `seq`.
    pub fn accept(&mut self, seq: u64) -> Result<(), ReplayError> {
        self.check(seq)?;
        match self.top {
            None => {
                self.top = Some(seq);
                self.bits = 1;
            }
            Some(top) if seq > top => {
                let shift = seq - top;
                self.bits = if shift >= Self::WIDTH {
                    0
                } else {
                    self.bits << shift
                };
                self.bits |= 1;
                self.top = Some(seq);
            }
            Some(top) => self.bits |= 1u64 << (top - seq),
        }
        Ok(())
    }

    /// The highest number accepted.
    pub fn top(&self) -> Option<u64> {
        self.top
    }
}

/// The source addresses datagrams are accepted from (empty = refuse everything).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AllowList {
    addrs: heapless::Vec<IpAddr, MAX_SOURCES>,
}

impl AllowList {
    /// An empty list.
    pub const fn new() -> Self {
        Self {
            addrs: heapless::Vec::new(),
        }
    }

    /// Adds an address; `Err` when the list is full.
    pub fn push(&mut self, a: IpAddr) -> Result<(), IpAddr> {
        if self.addrs.contains(&a) {
            return Ok(());
        }
        self.addrs.push(a)
    }

    /// True when `a` is allowed (IPv4-mapped IPv6 addresses compare as IPv4).
    pub fn allows(&self, a: IpAddr) -> bool {
        let a = match a {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map(IpAddr::V4).unwrap_or(a),
            v4 => v4,
        };
        self.addrs.contains(&a)
    }

    /// The addresses.
    pub fn addrs(&self) -> &[IpAddr] {
        &self.addrs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hmac_matches_rfc4231_case_1() {
        // RFC 4231 test case 1: key = 0x0b × 20, data = "Hi There".
        let k = Key::new(&[0x0b; 20]).unwrap();
        let t = k.tag(b"Hi There");
        assert_eq!(
            t[..8],
            [0xb0, 0x34, 0x4c, 0x61, 0xd8, 0xdb, 0x38, 0x53],
            "RFC 4231 test case 1"
        );
        assert!(k.verify(b"Hi There", &t));
        assert!(!k.verify(b"Hi there", &t));
        assert!(!k.verify(b"Hi There", &t[..16]));
    }

    #[test]
    fn keys_are_validated() {
        assert_eq!(Key::new(&[0; 15]).err(), Some(KeyError::BadLength));
        assert_eq!(Key::new(&[0; 65]).err(), Some(KeyError::BadLength));
        assert!(Key::from_hex(" 000102030405060708090a0b0c0d0e0F\n").is_ok());
        assert_eq!(Key::from_hex("0g").err(), Some(KeyError::BadHex));
        assert_eq!(Key::from_hex("000").err(), Some(KeyError::BadHex));
        assert_eq!(Key::from_hex("00").err(), Some(KeyError::BadLength));
        let long = [b'a'; 200];
        assert_eq!(
            Key::from_hex(core::str::from_utf8(&long).unwrap()).err(),
            Some(KeyError::BadLength)
        );
    }

    #[test]
    fn replay_window_accepts_each_number_once() {
        let mut w = ReplayWindow::new();
        assert_eq!(w.accept(100), Ok(()));
        assert_eq!(w.accept(100), Err(ReplayError::Replayed));
        assert_eq!(w.accept(99), Ok(()));
        assert_eq!(w.accept(99), Err(ReplayError::Replayed));
        assert_eq!(w.accept(102), Ok(()));
        assert_eq!(w.accept(101), Ok(()));
        assert_eq!(w.accept(100), Err(ReplayError::Replayed));
        assert_eq!(w.accept(102 - 63), Ok(()));
        assert_eq!(w.accept(102 - 64), Err(ReplayError::TooOld));
        assert_eq!(w.accept(1000), Ok(()));
        assert_eq!(w.accept(999), Ok(()));
        assert_eq!(w.accept(102), Err(ReplayError::TooOld));
        assert_eq!(w.top(), Some(1000));
        let mut w = ReplayWindow::new();
        assert_eq!(w.accept(u64::MAX), Ok(()));
        assert_eq!(w.accept(0), Err(ReplayError::TooOld));
    }

    #[test]
    fn allow_list() {
        let mut l = AllowList::new();
        assert!(!l.allows("127.0.0.1".parse().unwrap()));
        l.push("127.0.0.1".parse().unwrap()).unwrap();
        assert!(l.allows("127.0.0.1".parse().unwrap()));
        assert!(l.allows("::ffff:127.0.0.1".parse().unwrap()));
        assert!(!l.allows("127.0.0.2".parse().unwrap()));
        for i in 0..20u8 {
            let _ = l.push(IpAddr::V4(core::net::Ipv4Addr::new(10, 0, 0, i)));
        }
        assert_eq!(l.addrs().len(), MAX_SOURCES);
    }
}
