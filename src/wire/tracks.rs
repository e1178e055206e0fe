//! The people-tracks message (kind 1): robot pose, target id, up to
//! [`crate::capacity::MAX_PEOPLE`] tracks.

use super::{all_finite, decode_body, encode_body, BodyError};
use crate::capacity::MAX_PEOPLE;
use crate::types::{People, PersonObs, Pose2};
use serde::{Deserialize, Serialize};

/// One tracked person as sent on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WireTrack {
    /// Track id (stable while the person is tracked).
    pub id: u32,
    /// Position x in the tracking frame, metres.
    pub x: f32,
    /// Position y in the tracking frame, metres.
    pub y: f32,
    /// Optional velocity (vx, vy), m/s, the perception stack's estimate. Validated (finite);
    /// given to the planner, which uses it with `predict.reported_velocity` on and else
    /// estimates velocity from the track history itself.
    pub velocity: Option<[f32; 2]>,
    /// Optional detection confidence in [0, 1]; tracks below the configured minimum are
    /// not given to the planner.
    pub confidence: Option<f32>,
}

impl WireTrack {
    /// A track with position only.
    pub const fn new(id: u32, x: f32, y: f32) -> Self {
        Self {
            id,
            x,
            y,
            velocity: None,
            confidence: None,
        }
    }

    fn is_valid(&self) -> bool {
        all_finite(&[self.x, self.y])
            && self.velocity.is_none_or(|v| all_finite(&v))
            && self
                .confidence
                .is_none_or(|c| c.is_finite() && (0.0..=1.0).contains(&c))
    }
}

/// The tracks message body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackMsg {
    /// Robot pose in the tracking frame at the message's timestamp.
    pub robot: Pose2,
    /// Id of the person to follow, if known.
    pub target_id: Option<u32>,
    /// Every tracked person, the target included.
    pub tracks: heapless::Vec<WireTrack, MAX_PEOPLE>,
}

impl Default for TrackMsg {
    fn default() -> Self {
        Self::new(Pose2::default(), None)
    }
}

impl TrackMsg {
    /// A message with no tracks.
    pub const fn new(robot: Pose2, target_id: Option<u32>) -> Self {
        Self {
            robot,
            target_id,
            tracks: heapless::Vec::new(),
        }
    }

    /// Parses and validates a body: non-finite numbers and confidences outside [0, 1] are
    /// rejected, more than `MAX_PEOPLE` tracks is [`BodyError::TooMany`].
    pub fn parse(body: &[u8]) -> Result<Self, BodyError> {
        let m: TrackMsg = decode_body(body)?;
        m.check()?;
        Ok(m)
    }

    /// Checks every number.
    pub fn check(&self) -> Result<(), BodyError> {
        if !self.robot.is_finite() || !self.tracks.iter().all(WireTrack::is_valid) {
            return Err(BodyError::Invalid);
        }
        Ok(())
    }

    /// Writes the body into `out`; returns its length.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize, BodyError> {
        self.check()?;
        encode_body(self, out)
    }

    /// Replaces `out` with the tracks whose confidence is at least `min_confidence` (a
    /// track without a confidence always qualifies), as planner observations; returns how
    /// many (it cannot overflow: both hold [`MAX_PEOPLE`]).
    pub fn people(&self, min_confidence: f32, out: &mut People) -> usize {
        out.clear();
        for t in &self.tracks {
            if t.confidence.is_none_or(|c| c >= min_confidence) {
                let _ = out.push(PersonObs {
                    velocity: t.velocity,
                    ..PersonObs::new(t.id, t.x, t.y)
                });
            }
        }
        out.len()
    }

    /// The target's track, if the target id is set and present.
    pub fn target(&self) -> Option<&WireTrack> {
        let id = self.target_id?;
        self.tracks.iter().find(|t| t.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> TrackMsg {
        let mut m = TrackMsg::new(Pose2::new(1.0, -2.0, 0.5), Some(7));
        m.tracks.push(WireTrack::new(7, 3.0, 4.0)).unwrap();
        m.tracks
            .push(WireTrack {
                id: 300,
                x: -1.0,
                y: 0.25,
                velocity: Some([0.5, -0.5]),
                confidence: Some(0.2),
            })
            .unwrap();
        m
    }

    #[test]
    fn round_trip_and_exact_bytes() {
        let m = sample();
        let mut buf = [0u8; 256];
        let n = m.emit(&mut buf).unwrap();
        let b = &buf[..n];
        // robot pose: three f32 LE
        assert_eq!(&b[0..4], &1.0f32.to_le_bytes());
        assert_eq!(&b[4..8], &(-2.0f32).to_le_bytes());
        assert_eq!(&b[8..12], &0.5f32.to_le_bytes());
        assert_eq!(&b[12..14], &[1, 7]); // Some(7)
        assert_eq!(b[14], 2); // two tracks
        assert_eq!(b[15], 7); // id varint
        assert_eq!(&b[24..26], &[0, 0]); // no velocity, no confidence
        assert_eq!(&b[26..28], &[0xac, 0x02]); // id 300 varint
        assert_eq!(n, 26 + 2 + 8 + 1 + 8 + 1 + 4);
        assert_eq!(TrackMsg::parse(b).unwrap(), m);
        assert_eq!(m.target().map(|t| t.id), Some(7));
        let mut out = People::new();
        assert_eq!(m.people(0.5, &mut out), 1);
        assert_eq!(m.people(0.1, &mut out), 2);
        // The velocity reaches the planner's observation.
        assert_eq!(out[0], PersonObs::new(7, 3.0, 4.0));
        assert_eq!(
            out[1],
            PersonObs::new(300, -1.0, 0.25).with_velocity(0.5, -0.5)
        );
    }

    #[test]
    fn the_documented_example_bytes() {
        // docs/wire-format.md, "Kind 1: tracks", example.
        let doc: [u8; 26] = [
            0x00, 0x00, 0x80, 0x3F, 0x00, 0x00, 0x00, 0xC0, 0x00, 0x00, 0x00, 0x3F, 0x01, 0x07,
            0x01, 0x07, 0x00, 0x00, 0x40, 0x40, 0x00, 0x00, 0x80, 0x40, 0x00, 0x00,
        ];
        let mut m = TrackMsg::new(Pose2::new(1.0, -2.0, 0.5), Some(7));
        m.tracks.push(WireTrack::new(7, 3.0, 4.0)).unwrap();
        let mut buf = [0u8; 64];
        let n = m.emit(&mut buf).unwrap();
        assert_eq!(&buf[..n], &doc[..]);
        assert_eq!(TrackMsg::parse(&doc).unwrap(), m);
    }

    #[test]
    fn bad_bodies_are_rejected() {
        let m = sample();
        let mut buf = [0u8; 256];
        let n = m.emit(&mut buf).unwrap();
        for cut in 0..n {
            assert!(TrackMsg::parse(&buf[..cut]).is_err(), "cut {cut}");
        }
        buf[n] = 0;
        assert_eq!(
            TrackMsg::parse(&buf[..n + 1]),
            Err(BodyError::TrailingBytes)
        );
        let mut nan = buf;
        nan[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
        assert_eq!(TrackMsg::parse(&nan[..n]), Err(BodyError::Invalid));
        let mut inf = buf;
        inf[16..20].copy_from_slice(&f32::INFINITY.to_le_bytes());
        assert_eq!(TrackMsg::parse(&inf[..n]), Err(BodyError::Invalid));
        let mut conf = buf;
        conf[n - 4..n].copy_from_slice(&1.5f32.to_le_bytes());
        assert_eq!(TrackMsg::parse(&conf[..n]), Err(BodyError::Invalid));
        let mut tag = buf;
        tag[12] = 2; // Option tag 2
        assert_eq!(TrackMsg::parse(&tag[..n]), Err(BodyError::Malformed));
        // An emitter refuses invalid values too.
        let mut bad = sample();
        bad.robot.x = f32::NAN;
        assert_eq!(bad.emit(&mut buf), Err(BodyError::Invalid));
        assert_eq!(
            sample().emit(&mut buf[..10]),
            Err(BodyError::BufferTooSmall)
        );
    }

    #[test]
    fn more_than_capacity_is_too_many() {
        let mut b = [0u8; 1024];
        b[..12].fill(0);
        b[12] = 0; // no target
        b[13] = (MAX_PEOPLE + 1) as u8;
        let mut i = 14;
        for id in 0..=MAX_PEOPLE {
            b[i] = id as u8;
            i += 1 + 8 + 2;
        }
        assert_eq!(TrackMsg::parse(&b[..i]), Err(BodyError::TooMany));
        b[13] = MAX_PEOPLE as u8;
        let m = TrackMsg::parse(&b[..i - 11]).unwrap();
        assert_eq!(m.tracks.len(), MAX_PEOPLE);
    }
}
