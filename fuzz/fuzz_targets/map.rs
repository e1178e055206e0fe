//! The local-map body decoder: whatever it accepts is finite, has a positive bounded
//! resolution and exactly the full bitmap.
#![no_main]

use adap_rpf::capacity::MAP_BYTES;
use adap_rpf::wire::MapMsg;
use adap_rpf::LocalMap;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(m) = MapMsg::parse(data) else { return };
    assert!(m.origin_x.is_finite() && m.origin_y.is_finite());
    assert!(m.resolution.is_finite() && m.resolution > 0.0 && m.resolution <= 10.0);
    assert_eq!(m.bits.len(), MAP_BYTES);
    let mut lm = LocalMap::empty(0.0, 0.0, 1.0);
    m.write_to(&mut lm);
    let _ = lm.is_occupied(adap_rpf::Vec2::new(m.origin_x + 0.5, m.origin_y + 0.5));
    let mut buf = [0u8; 1024];
    let len = m.emit(&mut buf).expect("an accepted map re-encodes");
    assert_eq!(MapMsg::parse(&buf[..len]).as_ref(), Ok(&m));
});
