//! The telemetry body decoder (read by the tools and the bench from the network).
#![no_main]

use adap_rpf::wire::TelemetryMsg;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(m) = TelemetryMsg::parse(data) else {
        return;
    };
    let mut buf = [0u8; 4096];
    let len = m.emit(&mut buf).expect("an accepted message re-encodes");
    let back = TelemetryMsg::parse(&buf[..len]).expect("round trip");
    // Bit-level comparison (floats are not validated here and may be NaN).
    let mut buf2 = [0u8; 4096];
    let len2 = back.emit(&mut buf2).unwrap();
    assert_eq!(&buf[..len], &buf2[..len2]);
});
