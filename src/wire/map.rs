//! The local-map message (kind 2): a fixed [`MAP_SIDE`]² occupancy bitmap
//! ([`LocalMap`]).

use super::{all_finite, decode_body, encode_body, BodyError};
use crate::capacity::{MAP_BYTES, MAP_SIDE};
use crate::types::LocalMap;
use serde::{Deserialize, Serialize};

/// The local-map message body. `bits` must hold exactly [`MAP_BYTES`] bytes; cell
/// `(col, row)` is bit `row·MAP_SIDE + col`, least significant bit first in each byte.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapMsg {
    /// World x of the grid's lower-left corner, metres.
    pub origin_x: f32,
    /// World y of the grid's lower-left corner, metres.
    pub origin_y: f32,
    /// Cell side, metres (> 0).
    pub resolution: f32,
    /// Occupancy bits.
    pub bits: heapless::Vec<u8, MAP_BYTES>,
}

impl MapMsg {
    /// The message for a map.
    pub fn from_map(m: &LocalMap) -> Self {
        let mut bits = heapless::Vec::new();
        // Same length as the capacity: cannot fail.
        let _ = bits.extend_from_slice(&m.bits);
        Self {
            origin_x: m.origin_x,
            origin_y: m.origin_y,
            resolution: m.resolution,
            bits,
        }
    }

    /// Parses and validates a body.
    pub fn parse(body: &[u8]) -> Result<Self, BodyError> {
        let m: MapMsg = decode_body(body)?;
        m.check()?;
        Ok(m)
    }

    /// Checks numbers and the bitmap length.
    pub fn check(&self) -> Result<(), BodyError> {
        let res_ok = self.resolution > 0.0 && self.resolution <= 10.0;
        if !all_finite(&[self.origin_x, self.origin_y, self.resolution])
            || !res_ok
            || self.bits.len() != MAP_BYTES
        {
            return Err(BodyError::Invalid);
        }
        Ok(())
    }

    /// Writes the body into `out`; returns its length.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize, BodyError> {
        self.check()?;
        encode_body(self, out)
    }

    /// Copies the message into a planner map (no allocation).
    pub fn write_to(&self, out: &mut LocalMap) {
        out.origin_x = self.origin_x;
        out.origin_y = self.origin_y;
        out.resolution = self.resolution;
        let n = self.bits.len().min(MAP_BYTES);
        out.bits[..n].copy_from_slice(&self.bits[..n]);
    }
}

const _: () = assert!(MAP_SIDE * MAP_SIDE / 8 == MAP_BYTES);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let mut lm = LocalMap::empty(-3.2, -3.2, 0.1);
        lm.set(3, 0, true);
        lm.set(63, 63, true);
        let m = MapMsg::from_map(&lm);
        let mut buf = [0u8; 600];
        let n = m.emit(&mut buf).unwrap();
        assert_eq!(n, 12 + 2 + MAP_BYTES);
        assert_eq!(&buf[12..14], &[0x80, 0x04]); // varint 512
        assert_eq!(buf[14], 0b1000);
        assert_eq!(buf[14 + MAP_BYTES - 1], 0x80);
        let back = MapMsg::parse(&buf[..n]).unwrap();
        let mut out = LocalMap::empty(0.0, 0.0, 1.0);
        back.write_to(&mut out);
        assert_eq!(out, lm);
    }

    #[test]
    fn bad_maps_are_rejected() {
        let m = MapMsg::from_map(&LocalMap::empty(0.0, 0.0, 0.1));
        let mut buf = [0u8; 600];
        let n = m.emit(&mut buf).unwrap();
        let mut b = buf;
        b[8..12].copy_from_slice(&0.0f32.to_le_bytes());
        assert_eq!(MapMsg::parse(&b[..n]), Err(BodyError::Invalid));
        let mut b = buf;
        b[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(MapMsg::parse(&b[..n]), Err(BodyError::Invalid));
        // A shorter bitmap.
        let mut b = buf;
        b[12..14].copy_from_slice(&[0xff, 0x03]); // 511
        assert_eq!(MapMsg::parse(&b[..n - 1]), Err(BodyError::Invalid));
        // A longer bitmap.
        let mut b = [0u8; 600];
        b[..n].copy_from_slice(&buf[..n]);
        b[12..14].copy_from_slice(&[0x81, 0x04]); // 513
        assert_eq!(MapMsg::parse(&b[..n + 1]), Err(BodyError::TooMany));
        assert!(MapMsg::parse(&buf[..n - 1]).is_err());
    }
}
