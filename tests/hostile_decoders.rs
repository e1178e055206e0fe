//! Decoded non-finite numbers are rejected right after decoding, and a rejected body
//! changes nothing the loop uses. Every float field of the tracks and map bodies is, in
//! turn, replaced in the *encoded* bytes by NaN, +inf, -inf (and, where ranged, by an
//! out-of-range value); the decoders must refuse each, and the receiver must drop the
//! signed datagram as a bad body while keeping the last good message. Also the regression
//! inputs of the fuzz targets (fuzz/fuzz_targets) for the CAN decoders.

use adap_rpf::capacity::MAP_BYTES;
use adap_rpf::drive::frame::{CanFrame, Feedback};
use adap_rpf::drive::{DriveConfig, Driver};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::packet::emit;
use adap_rpf::wire::{
    BodyError, Key, Kind, MapMsg, Receiver, RxConfig, RxError, TrackMsg, WireTrack, MAX_DATAGRAM,
};
use adap_rpf::{Instant, LocalMap, Pose2};

const BAD: [f32; 3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];
const WALL: i64 = 1_800_000_000_000_000;

/// A tracks message whose every float is distinct, so its bytes can be found in the body.
fn distinct_tracks() -> (TrackMsg, Vec<f32>) {
    let mut m = TrackMsg::new(Pose2::new(1.125, -2.375, 0.4375), Some(7));
    m.tracks
        .push(WireTrack {
            id: 7,
            x: 3.0625,
            y: 4.1875,
            velocity: Some([0.5625, -0.6875]),
            confidence: Some(0.8125),
        })
        .unwrap();
    m.tracks
        .push(WireTrack {
            id: 300,
            x: -5.3125,
            y: 6.4375,
            velocity: None,
            confidence: Some(0.3125),
        })
        .unwrap();
    let floats = vec![
        1.125, -2.375, 0.4375, 3.0625, 4.1875, 0.5625, -0.6875, 0.8125, -5.3125, 6.4375, 0.3125,
    ];
    (m, floats)
}

fn find(body: &[u8], x: f32) -> usize {
    let pat = x.to_le_bytes();
    let hits: Vec<usize> = (0..=body.len() - 4)
        .filter(|&i| body[i..i + 4] == pat)
        .collect();
    assert_eq!(hits.len(), 1, "{x} appears once in the body");
    hits[0]
}

fn patched(body: &[u8], at: usize, v: f32) -> Vec<u8> {
    let mut b = body.to_vec();
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    b
}

#[test]
fn every_non_finite_track_field_is_rejected() {
    let (m, floats) = distinct_tracks();
    let mut buf = [0u8; 512];
    let n = m.emit(&mut buf).unwrap();
    let body = &buf[..n];
    assert_eq!(TrackMsg::parse(body).unwrap(), m);
    let mut tried = 0;
    for &x in &floats {
        let at = find(body, x);
        for bad in BAD {
            let b = patched(body, at, bad);
            assert_eq!(TrackMsg::parse(&b), Err(BodyError::Invalid), "{x} -> {bad}");
            tried += 1;
        }
    }
    assert_eq!(tried, 33);
    // Confidences outside [0, 1] (and signalling-NaN bit patterns) too.
    for (conf, bad) in [(0.8125f32, 1.0001f32), (0.3125, -0.0001), (0.8125, 1e30)] {
        let b = patched(body, find(body, conf), bad);
        assert_eq!(TrackMsg::parse(&b), Err(BodyError::Invalid), "{bad}");
    }
    let snan = f32::from_bits(0x7f80_0001);
    assert!(snan.is_nan());
    let b = patched(body, find(body, 3.0625), snan);
    assert_eq!(TrackMsg::parse(&b), Err(BodyError::Invalid));
}

#[test]
fn every_non_finite_map_field_is_rejected() {
    let m = MapMsg::from_map(&LocalMap::empty(-3.1875, 2.8125, 0.0625));
    let mut buf = [0u8; 1024];
    let n = m.emit(&mut buf).unwrap();
    let body = &buf[..n];
    assert!(MapMsg::parse(body).is_ok());
    for x in [-3.1875f32, 2.8125, 0.0625] {
        let at = find(body, x);
        for bad in BAD {
            let b = patched(body, at, bad);
            assert_eq!(MapMsg::parse(&b), Err(BodyError::Invalid), "{x} -> {bad}");
        }
    }
    let at = find(body, 0.0625);
    for bad in [0.0f32, -0.0, -0.1, 10.5, f32::MIN_POSITIVE * 0.0] {
        let b = patched(body, at, bad);
        assert_eq!(
            MapMsg::parse(&b),
            Err(BodyError::Invalid),
            "resolution {bad}"
        );
    }
    assert_eq!(m.bits.len(), MAP_BYTES);
}

fn receiver() -> (Receiver, Key) {
    let key = Key::new(b"decoder test key, 32 bytes......").unwrap();
    let mut a = AllowList::new();
    a.push("127.0.0.1".parse().unwrap()).unwrap();
    (Receiver::new(key.clone(), a, RxConfig::default()), key)
}

#[test]
fn an_authentic_datagram_with_a_non_finite_body_changes_nothing() {
    let (mut rx, key) = receiver();
    let src = "127.0.0.1".parse().unwrap();
    let (m, floats) = distinct_tracks();
    let mut body = [0u8; 1024];
    let n = m.emit(&mut body).unwrap();
    let mut d = [0u8; MAX_DATAGRAM];
    let len = emit(&mut d, &key, Kind::Tracks, 1, WALL, |b| {
        b[..n].copy_from_slice(&body[..n]);
        Ok::<usize, ()>(n)
    })
    .unwrap();
    rx.receive(src, &d[..len], WALL).unwrap();
    assert_eq!(rx.tracks(), &m);
    let mut seq = 2;
    for &x in &floats {
        let at = find(&body[..n], x);
        for bad in BAD {
            let b = patched(&body[..n], at, bad);
            let len = emit(&mut d, &key, Kind::Tracks, seq, WALL + seq as i64, |o| {
                o[..b.len()].copy_from_slice(&b);
                Ok::<usize, ()>(b.len())
            })
            .unwrap();
            seq += 1;
            assert_eq!(
                rx.receive(src, &d[..len], WALL),
                Err(RxError::Body(BodyError::Invalid))
            );
            assert_eq!(rx.tracks(), &m, "the last good message is kept");
        }
    }
    assert_eq!(rx.counters().bad_body, 33);
    assert_eq!(rx.counters().tracks, 1);
    // The same for a map datagram: no map is kept at all.
    let mm = MapMsg::from_map(&LocalMap::empty(0.0, 0.0, 0.0625));
    let n = mm.emit(&mut body).unwrap();
    let at = find(&body[..n], 0.0625);
    let b = patched(&body[..n], at, f32::NAN);
    let len = emit(&mut d, &key, Kind::Map, 1, WALL, |o| {
        o[..b.len()].copy_from_slice(&b);
        Ok::<usize, ()>(b.len())
    })
    .unwrap();
    assert!(rx.receive(src, &d[..len], WALL).is_err());
    assert!(rx.map().is_none());
}

#[test]
fn can_decoders_take_any_id_and_length_byte() {
    // Length bytes past 8 (a corrupted frame struct), ids past 11 bits, every id in the
    // protocol's range with every length 0..=15.
    let mut d = Driver::new(DriveConfig::default());
    let mut decoded = 0;
    for id in (0u16..0x800).chain([0x800, 0xFFFF]) {
        for len in 0u8..=15 {
            let f = CanFrame {
                id,
                len,
                data: [0xFF; 8],
            };
            assert!(f.bytes().len() <= 8);
            let _ = format!("{f}");
            if Feedback::parse(&f).is_ok() {
                decoded += 1;
            }
            let _ = d.on_frame(Instant::from_millis(id as i64), &f);
        }
    }
    assert!(decoded > 0);
    let c = *d.counters();
    assert_eq!(c.frames + c.unknown + c.short, (0x802 * 16) as u32);
    // Odometry extremes: counter wrap and jumps are re-based, never a non-finite pose.
    let mut d = Driver::new(DriveConfig::default());
    for (k, (l, r)) in [(0, 0), (i32::MAX, i32::MIN), (i32::MIN, i32::MAX), (-1, 1)]
        .into_iter()
        .enumerate()
    {
        let mut b = [0u8; 8];
        b[..4].copy_from_slice(&l.to_be_bytes());
        b[4..].copy_from_slice(&r.to_be_bytes());
        d.on_frame(
            Instant::from_millis(k as i64 * 20),
            &CanFrame::new(0x311, b),
        )
        .unwrap();
        assert!(d.odometer().pose().unwrap().is_finite());
    }
    assert!(d.odometer().resets() >= 2);
}
