//! The telemetry message (kind 3), one per planning cycle, sent by the firmware.

use super::{decode_body, encode_body, BodyError};
use crate::capacity::{MAX_HORIZON, MAX_PEOPLE, NUM_CANDIDATES};
use crate::critic::{MppiCritic, SampleCritic};
use crate::planner::Status;
use crate::types::Pose2;
use serde::{Deserialize, Serialize};

/// One planning cycle as seen from outside.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TelemetryMsg {
    /// Planning cycle number since start.
    pub cycle: u32,
    /// Monotonic time of the planning tick, µs since firmware start.
    pub tick_us: i64,
    /// Planner status code ([`status_code`]): 0 following, 1 target lost, 2 no feasible
    /// candidate, 3 holding, 4 invalid input, 5 searching, 255 not planned (fallback).
    pub status: u8,
    /// Watchdog reaction code ([`crate::watchdog::Reaction::code`]).
    pub reaction: u8,
    /// Active watchdog fault bits ([`crate::watchdog::Fault::bit`]).
    pub faults: u16,
    /// Drive control state code ([`crate::drive::ControlState::code`]).
    pub control: u8,
    /// The planner's command (v m/s, ω rad/s).
    pub planned: [f32; 2],
    /// The command released at this cycle's release instant.
    pub released: [f32; 2],
    /// Robot pose used for planning (dead-reckoned), tracking frame.
    pub robot: Pose2,
    /// Target position, if seen.
    pub target: Option<[f32; 2]>,
    /// The chosen following point, if any.
    pub point: Option<[f32; 2]>,
    /// The chosen candidate's cost per critic, weighted ([`SampleCritic::ALL`]'s order:
    /// occlusion, proximity, distance, travel, stickiness); they sum to [`Self::total`].
    pub critics: [f32; SampleCritic::COUNT],
    /// Their weighted total.
    pub total: f32,
    /// The optimal MPPI rollout's cost per critic ([`MppiCritic::ALL`]'s order: goal,
    /// encroachment, target clearance, collision, effort, map, sight), as bfloat16 (2 bytes each).
    pub rollout_critics: [Bf16; MppiCritic::COUNT],
    /// Goal trajectory.
    pub goals: heapless::Vec<[f32; 2], MAX_HORIZON>,
    /// MPPI optimal rollout poses.
    pub optimal: heapless::Vec<Pose2, { MAX_HORIZON + 1 }>,
    /// Other people's positions.
    pub people: heapless::Vec<[f32; 2], MAX_PEOPLE>,
    /// Planner compute time, µs.
    pub compute_us: u32,
    /// Worst I/O tick wake-up lateness since the previous telemetry, µs.
    pub max_wake_late_us: u32,
    /// Planner overruns since start.
    pub overruns: u32,
    /// Datagrams rejected since start (all reasons).
    pub rejected: u32,
    /// Latched stop bits awaiting an operator resume ([`crate::watchdog::Fault::bit`]).
    pub latched: u16,
    /// Input latency of the released command: from the sender's timestamp of the newest
    /// tracks datagram it was planned from to the release, µs (0: not planned from tracks).
    pub latency_us: u32,
    /// This cycle's evaluated candidate following points, in sampling order (one, the kept
    /// or fixed point, when the planner did not re-sample; none when it did not sample).
    pub candidates: heapless::Vec<Candidate, NUM_CANDIDATES>,
}

/// One candidate following point as sent in telemetry: 7 bytes on the wire, whatever the
/// values (fixed-width integers, so the worst-case datagram size does not depend on them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Candidate {
    /// x, centimetres (tracking frame), saturated to the i16 range; 0 when not finite.
    #[serde(with = "postcard::fixint::le")]
    pub x_cm: i16,
    /// y, centimetres, as [`Self::x_cm`].
    #[serde(with = "postcard::fixint::le")]
    pub y_cm: i16,
    /// Feasible: not in an occupied cell, total cost finite and below M, position finite.
    pub feasible: bool,
    /// Weighted total cost in hundredths ([`COST_SCALE`]), rounded and saturated at
    /// `u16::MAX` (655.35); 0 when not feasible (the cost is then meaningless).
    #[serde(with = "postcard::fixint::le")]
    pub cost_centi: u16,
}

/// Units of [`Candidate::cost_centi`] per unit of cost.
pub const COST_SCALE: f32 = 100.0;

/// A bfloat16: the upper 16 bits of an `f32` (sign, the full 8-bit exponent, 7 mantissa
/// bits), rounded to nearest even; 2 bytes on the wire, fixed-width little-endian. Any
/// range (no saturation), about 3 significant digits, infinities and NaN kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Bf16(#[serde(with = "postcard::fixint::le")] pub u16);

impl Bf16 {
    /// The nearest bfloat16 to `x` (ties to even; a NaN stays a quiet NaN).
    pub fn from_f32(x: f32) -> Self {
        let b = x.to_bits();
        if x.is_nan() {
            return Self((b >> 16) as u16 | 0x0040);
        }
        // No overflow: the largest non-NaN pattern is 0xff80_0000.
        Self(((b + 0x7fff + ((b >> 16) & 1)) >> 16) as u16)
    }

    /// Its value.
    pub fn to_f32(self) -> f32 {
        f32::from_bits(u32::from(self.0) << 16)
    }

    /// Every value of an array, rounded.
    pub fn array<const N: usize>(x: &[f32; N]) -> [Self; N] {
        x.map(Self::from_f32)
    }
}

/// Metres to saturated centimetres; `None` when not finite.
fn to_cm(m: f32) -> Option<i16> {
    if !m.is_finite() {
        return None;
    }
    // `as` saturates; the rounding is done before it, in f32.
    Some(libm::roundf(m * 100.0).clamp(i16::MIN as f32, i16::MAX as f32) as i16)
}

impl Candidate {
    /// Quantises a candidate at (`x`, `y`) m with weighted total `total`. A non-finite
    /// coordinate becomes 0 and the candidate infeasible; a non-finite cost makes it
    /// infeasible.
    pub fn quantise(x: f32, y: f32, total: f32, feasible: bool) -> Self {
        let (xc, yc) = (to_cm(x), to_cm(y));
        let feasible = feasible && xc.is_some() && yc.is_some() && total.is_finite();
        let cost_centi = if feasible {
            libm::roundf(total * COST_SCALE).clamp(0.0, u16::MAX as f32) as u16
        } else {
            0
        };
        Self {
            x_cm: xc.unwrap_or(0),
            y_cm: yc.unwrap_or(0),
            feasible,
            cost_centi,
        }
    }

    /// Position, metres.
    pub fn position(&self) -> [f32; 2] {
        [self.x_cm as f32 / 100.0, self.y_cm as f32 / 100.0]
    }

    /// Total cost (resolution 0.01, saturated at 655.35), or `None` when infeasible.
    pub fn cost(&self) -> Option<f32> {
        self.feasible.then(|| self.cost_centi as f32 / COST_SCALE)
    }
}

/// The telemetry code of a planner status.
pub const fn status_code(s: Status) -> u8 {
    match s {
        Status::Following => 0,
        Status::TargetLost => 1,
        Status::NoFeasibleCandidate => 2,
        Status::Holding => 3,
        Status::InvalidInput => 4,
        Status::Searching => 5,
    }
}

impl TelemetryMsg {
    /// Parses a body (floats are not validated: telemetry is for display).
    pub fn parse(body: &[u8]) -> Result<Self, BodyError> {
        decode_body(body)
    }

    /// Writes the body into `out`; returns its length.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize, BodyError> {
        encode_body(self, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{packet::emit, Key, Kind, Packet, HEADER_LEN, MAX_DATAGRAM, TAG_LEN};

    /// Every sequence full, every varint at its longest, every option present.
    fn worst_case() -> TelemetryMsg {
        let mut m = TelemetryMsg {
            cycle: u32::MAX,
            tick_us: i64::MIN,
            status: u8::MAX,
            reaction: u8::MAX,
            faults: u16::MAX,
            control: u8::MAX,
            planned: [f32::MAX; 2],
            released: [f32::MIN; 2],
            robot: Pose2::new(f32::MAX, f32::MIN, f32::MAX),
            target: Some([f32::MAX; 2]),
            point: Some([f32::MIN; 2]),
            critics: [f32::MAX; SampleCritic::COUNT],
            total: f32::MAX,
            rollout_critics: [Bf16::from_f32(f32::MAX); MppiCritic::COUNT],
            compute_us: u32::MAX,
            max_wake_late_us: u32::MAX,
            overruns: u32::MAX,
            rejected: u32::MAX,
            latched: u16::MAX,
            latency_us: u32::MAX,
            ..Default::default()
        };
        while m.goals.push([f32::MAX; 2]).is_ok() {}
        while m.optimal.push(Pose2::new(f32::MAX, f32::MIN, 1.0)).is_ok() {}
        while m.people.push([f32::MIN; 2]).is_ok() {}
        let c = Candidate::quantise(1e9, -1e9, 1e9, true);
        while m.candidates.push(c).is_ok() {}
        m
    }

    /// The bound the firmware relies on: the worst-case telemetry body fits one datagram
    /// (1472 bytes with header and tag) with at least 64 bytes to spare.
    #[test]
    fn the_worst_case_message_fits_one_datagram_with_margin() {
        let m = worst_case();
        assert_eq!(m.goals.len(), MAX_HORIZON);
        assert_eq!(m.optimal.len(), MAX_HORIZON + 1);
        assert_eq!(m.people.len(), MAX_PEOPLE);
        assert_eq!(m.candidates.len(), NUM_CANDIDATES);
        let mut body = [0u8; 4096];
        let n = m.emit(&mut body).unwrap();
        // Every length the encoding allows, summed: the message above reaches it.
        let bound = 5
            + 10
            + 1
            + 1
            + 3
            + 1
            + 8
            + 8
            + 12
            + 9
            + 9
            + 20
            + 4
            + 2 * MppiCritic::COUNT
            + 1
            + MAX_HORIZON * 8
            + 1
            + (MAX_HORIZON + 1) * 12
            + 1
            + MAX_PEOPLE * 8
            + 5
            + 5
            + 5
            + 5
            + 3
            + 5
            + 1
            + NUM_CANDIDATES * 7;
        assert_eq!(n, bound);
        let key = Key::new(&[7u8; 32]).unwrap();
        let mut buf = [0u8; MAX_DATAGRAM];
        let len = emit(&mut buf, &key, Kind::Telemetry, u64::MAX, i64::MIN, |b| {
            m.emit(b)
        })
        .unwrap();
        assert_eq!(len, HEADER_LEN + n + TAG_LEN);
        assert!(
            len + 64 <= MAX_DATAGRAM,
            "worst-case telemetry datagram {len} bytes"
        );
        let p = Packet::new_checked(&buf[..len]).unwrap();
        assert!(p.verify(&key));
        assert_eq!(TelemetryMsg::parse(p.body()).unwrap(), m);
    }

    #[test]
    fn candidates_are_quantised_saturated_and_sanitised() {
        let c = Candidate::quantise(1.234, -0.005, 4.56789, true);
        assert_eq!(
            (c.x_cm, c.y_cm, c.feasible, c.cost_centi),
            (123, -1, true, 457)
        );
        assert_eq!(c.cost(), Some(4.57));
        assert_eq!(c.position(), [1.23, -0.01]);
        let far = Candidate::quantise(1e6, -1e6, 1e6, true);
        assert_eq!(
            (far.x_cm, far.y_cm, far.cost_centi),
            (i16::MAX, i16::MIN, u16::MAX)
        );
        assert!(far.feasible);
        let neg = Candidate::quantise(0.0, 0.0, -2.0, true);
        assert_eq!((neg.feasible, neg.cost_centi), (true, 0));
        for (x, y, total) in [
            (f32::NAN, 1.0, 1.0),
            (1.0, f32::INFINITY, 1.0),
            (1.0, 1.0, f32::NAN),
            (1.0, 1.0, f32::INFINITY),
        ] {
            let c = Candidate::quantise(x, y, total, true);
            assert!(!c.feasible, "{x} {y} {total}");
            assert_eq!(c.cost(), None);
            assert_eq!(c.cost_centi, 0);
            assert!(c.x_cm == 0 || x.is_finite());
            assert!(c.y_cm == 0 || y.is_finite());
        }
        let nan = Candidate::quantise(f32::NAN, f32::NEG_INFINITY, 1.0, true);
        assert_eq!((nan.x_cm, nan.y_cm), (0, 0));
        let inf = Candidate::quantise(1.0, 2.0, 5.0, false);
        assert_eq!(
            (inf.x_cm, inf.y_cm, inf.feasible, inf.cost_centi),
            (100, 200, false, 0)
        );
        // 7 bytes each on the wire, little-endian fixed-width integers.
        let mut m = TelemetryMsg::default();
        m.candidates
            .push(Candidate::quantise(-0.01, 2.56, 0.02, true))
            .unwrap();
        let mut buf = [0u8; 256];
        let n = m.emit(&mut buf).unwrap();
        assert_eq!(&buf[n - 8..n], &[1, 0xff, 0xff, 0x00, 0x01, 1, 2, 0]);
    }

    #[test]
    fn bfloat16_rounds_to_nearest_even_and_keeps_range() {
        // Exact in bfloat16: 2⁻¹⁰⁰ and 2¹²⁷ among them (the whole f32 exponent range).
        let (tiny, huge) = (f32::from_bits(0x0d80_0000), f32::from_bits(0x7f00_0000));
        for x in [0.0f32, -0.0, 1.0, -2.5, 0.5, tiny, huge, f32::INFINITY] {
            assert_eq!(Bf16::from_f32(x).to_f32(), x, "{x}");
        }
        // 1 + 2⁻⁸ lies halfway between 1 and 1 + 2⁻⁷: ties to even (1).
        assert_eq!(Bf16::from_f32(1.0 + 1.0 / 256.0).to_f32(), 1.0);
        assert_eq!(
            Bf16::from_f32(1.0 + 3.0 / 256.0).to_f32(),
            1.0 + 4.0 / 256.0
        );
        // Relative error at most 2⁻⁸; the largest finite f32 rounds up to infinity.
        for x in [1234.567f32, 0.012_345, 19_200.0, 655.36] {
            let y = Bf16::from_f32(x).to_f32();
            assert!((y - x).abs() <= x / 256.0, "{x} {y}");
        }
        assert_eq!(Bf16::from_f32(f32::MAX).to_f32(), f32::INFINITY);
        assert!(Bf16::from_f32(f32::NAN).to_f32().is_nan());
        // Two bytes, little-endian: 1.0 = 0x3f80.
        let mut m = TelemetryMsg::default();
        m.rollout_critics[0] = Bf16::from_f32(1.0);
        let mut buf = [0u8; 256];
        let n = m.emit(&mut buf).unwrap();
        // After 6 one-byte fields, planned, released, robot, two empty options, critics and
        // total: 6 + 8 + 8 + 12 + 2 + 20 + 4 = 60 bytes.
        assert_eq!(&buf[60..62], &[0x80, 0x3f]);
        // Then the other rollout critics, ten one-byte lengths and varints.
        assert_eq!(n, 60 + 2 * MppiCritic::COUNT + 10);
    }

    #[test]
    fn a_full_message_fits_one_datagram_and_round_trips() {
        let mut m = TelemetryMsg {
            cycle: u32::MAX,
            tick_us: i64::MIN,
            status: 1,
            target: Some([1.0, 2.0]),
            point: Some([1.0, 2.0]),
            compute_us: u32::MAX,
            max_wake_late_us: u32::MAX,
            overruns: u32::MAX,
            rejected: u32::MAX,
            faults: u16::MAX,
            ..Default::default()
        };
        while m.goals.push([1.0, 2.0]).is_ok() {}
        while m.optimal.push(Pose2::new(1.0, 2.0, 3.0)).is_ok() {}
        while m.people.push([1.0, 2.0]).is_ok() {}
        let mut buf = [0u8; MAX_DATAGRAM];
        let n = m
            .emit(&mut buf[..MAX_DATAGRAM - HEADER_LEN - TAG_LEN])
            .unwrap();
        assert!(n < 1200, "{n}");
        assert_eq!(TelemetryMsg::parse(&buf[..n]).unwrap(), m);
        assert!(TelemetryMsg::parse(&buf[..n - 1]).is_err());
    }
}
