//! Every CAN frame decoder: any id (also > 0x7FF), any length byte (also > 8), any data.
#![no_main]

use adap_rpf::drive::frame::{CanFrame, Feedback, FrameError};
use libfuzzer_sys::fuzz_target;
use std::fmt::Write;

fuzz_target!(|data: &[u8]| {
    if data.len() < 3 {
        return;
    }
    let id = u16::from_le_bytes([data[0], data[1]]);
    let len = data[2];
    let mut d = [0u8; 8];
    let rest = &data[3..];
    d[..rest.len().min(8)].copy_from_slice(&rest[..rest.len().min(8)]);
    let f = CanFrame { id, len, data: d };
    assert!(f.bytes().len() <= 8);
    let mut s = String::new();
    write!(s, "{f}").unwrap();
    match Feedback::parse(&f) {
        Ok(fb) => {
            if let Feedback::MotorHigh(m) = fb {
                assert!((1..=4).contains(&m.motor));
            }
            if let Feedback::MotorLow(m) = fb {
                assert!((1..=4).contains(&m.motor));
            }
        }
        Err(FrameError::UnknownId) | Err(FrameError::TooShort) => {}
    }
    // The same bytes through the constructor the SocketCAN edge uses.
    if let Some(g) = CanFrame::from_parts(id as u32, &rest[..rest.len().min(len as usize)]) {
        assert!(g.len <= 8 && g.id <= 0x7FF);
        let _ = Feedback::parse(&g);
    }
});
