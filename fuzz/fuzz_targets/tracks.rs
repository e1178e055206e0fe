//! The tracks body decoder: whatever it accepts is finite, in range, within capacity, and
//! survives a round trip.
#![no_main]

use adap_rpf::capacity::MAX_PEOPLE;
use adap_rpf::wire::TrackMsg;
use adap_rpf::People;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(m) = TrackMsg::parse(data) else { return };
    assert!(m.robot.is_finite());
    assert!(m.tracks.len() <= MAX_PEOPLE);
    for t in &m.tracks {
        assert!(t.x.is_finite() && t.y.is_finite());
        if let Some(v) = t.velocity {
            assert!(v[0].is_finite() && v[1].is_finite());
        }
        if let Some(c) = t.confidence {
            assert!((0.0..=1.0).contains(&c));
        }
    }
    let mut out = People::new();
    let n = m.people(0.5, &mut out);
    assert!(n <= m.tracks.len() && n == out.len());
    assert!(out.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
    // The people given to the planner are the tracks with enough confidence, in order, each
    // with its track's id, position and velocity as sent.
    let kept = m
        .tracks
        .iter()
        .filter(|t| t.confidence.is_none_or(|c| c >= 0.5));
    assert_eq!(kept.clone().count(), out.len());
    for (p, t) in out.iter().zip(kept) {
        assert_eq!((p.id, p.x, p.y, p.velocity), (t.id, t.x, t.y, t.velocity));
        assert_eq!(p.reported_velocity().is_some(), p.velocity.is_some());
    }
    let _ = m.target();
    let mut buf = [0u8; 2048];
    let len = m.emit(&mut buf).expect("an accepted message re-encodes");
    assert_eq!(TrackMsg::parse(&buf[..len]).as_ref(), Ok(&m));
});
