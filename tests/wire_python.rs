//! The Python sender (tools/python) against the Rust encoder and decoder: byte-identical
//! test vectors, every vector accepted by the firmware's receiver, and the Python test suite
//! run against the binary's `--decode`.

use adap_rpf::capacity::{MAP_BYTES, MAX_PEOPLE};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, MapMsg, Receiver, RxConfig, Sender, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Millis, Pose2};
use std::process::Command;

fn python_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/python")
}

fn rust_vectors() -> Vec<Vec<u8>> {
    let key: Vec<u8> = (0u8..32).collect();
    let mut s = Sender::new(Key::new(&key).unwrap(), 1000);
    let mut out = Vec::new();
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut push = |n: usize, buf: &[u8]| out.push(buf[..n].to_vec());
    let m = TrackMsg::new(Pose2::new(0.0, 0.0, 0.0), None);
    push(s.tracks(&m, 1_700_000_000_000_000, &mut buf).unwrap(), &buf);
    let mut m = TrackMsg::new(Pose2::new(1.5, -2.25, 0.125), Some(7));
    m.tracks.push(WireTrack::new(7, 3.0, 4.0)).unwrap();
    push(s.tracks(&m, 1_700_000_000_100_000, &mut buf).unwrap(), &buf);
    let mut m = TrackMsg::new(Pose2::new(-0.5, 0.25, -3.0), Some(300));
    m.tracks
        .push(WireTrack {
            id: 300,
            x: 1.0,
            y: -1.0,
            velocity: Some([0.5, -0.75]),
            confidence: Some(0.875),
        })
        .unwrap();
    m.tracks
        .push(WireTrack {
            confidence: Some(1.0),
            ..WireTrack::new(1, 2.5, 0.0)
        })
        .unwrap();
    m.tracks
        .push(WireTrack {
            velocity: Some([0.0, 0.0]),
            ..WireTrack::new(u32::MAX, -8.0, 16.0)
        })
        .unwrap();
    push(s.tracks(&m, 1_700_000_000_200_000, &mut buf).unwrap(), &buf);
    let mut m = TrackMsg::new(Pose2::new(0.0, 0.0, 0.0), Some(0));
    for i in 0..MAX_PEOPLE {
        m.tracks
            .push(WireTrack::new(i as u32, i as f32 * 0.5, -(i as f32) * 0.25))
            .unwrap();
    }
    push(s.tracks(&m, 1_700_000_000_300_000, &mut buf).unwrap(), &buf);
    let mut lm = adap_rpf::LocalMap::empty(-3.2, -1.5, 0.125);
    lm.set(0, 0, true);
    lm.set(1, 1, true);
    lm.set(63, 63, true);
    assert_eq!(lm.bits[8], 0x02);
    assert_eq!(lm.bits[MAP_BYTES - 1], 0x80);
    push(
        s.map(&MapMsg::from_map(&lm), 1_700_000_000_400_000, &mut buf)
            .unwrap(),
        &buf,
    );
    let r = adap_rpf::wire::ResumeMsg::new("operator \u{e9}").unwrap();
    push(s.resume(&r, 1_700_000_000_500_000, &mut buf).unwrap(), &buf);
    out
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len() / 2)
        .map(|i| u8::from_str_radix(&s[2 * i..2 * i + 2], 16).unwrap())
        .collect()
}

#[test]
fn python_vectors_are_byte_identical_and_accepted() {
    let out = Command::new("python3")
        .arg(python_dir().join("adap_rpf_sender.py"))
        .arg("--vectors")
        .output()
        .expect("python3 must be installed to test the Python sender");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let py: Vec<Vec<u8>> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(unhex)
        .collect();
    let rs = rust_vectors();
    assert_eq!(py.len(), rs.len());
    for (i, (p, r)) in py.iter().zip(&rs).enumerate() {
        assert_eq!(hex(p), hex(r), "vector {i}");
    }
    // And the firmware's receiver accepts every one of them, in order.
    let key: Vec<u8> = (0u8..32).collect();
    let mut allow = AllowList::new();
    allow.push("127.0.0.1".parse().unwrap()).unwrap();
    let mut rx = Receiver::new(
        Key::new(&key).unwrap(),
        allow,
        RxConfig {
            max_age: Millis::new(u32::MAX),
            max_future: Millis::new(u32::MAX),
            ..RxConfig::default()
        },
    );
    for (i, p) in py.iter().enumerate() {
        let r = rx.receive("127.0.0.1".parse().unwrap(), p, 1_700_000_000_600_000);
        assert!(r.is_ok(), "vector {i}: {r:?}");
    }
    assert_eq!(rx.tracks().tracks.len(), MAX_PEOPLE);
    assert_eq!(rx.map().unwrap().bits[0], 1);
    assert_eq!(rx.counters().resumes, 1);
    assert_eq!(
        rx.take_resume().unwrap().operator.as_str(),
        "operator \u{e9}"
    );
}

#[test]
fn python_suite_against_the_binary_decoder() {
    let out = Command::new("python3")
        .args(["-m", "unittest", "-v", "test_adap_rpf_sender"])
        .current_dir(python_dir())
        .env("ADAP_RPF_BIN", env!("CARGO_BIN_EXE_adap-rpf"))
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("python3");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("skipped"), "decoder tests must run: {err}");
    assert!(err.contains("Ran 8 tests"), "{err}");
}
