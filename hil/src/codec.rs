//! Robot-side view of the Scout Mini frames the emulator speaks.
//!
//! PROVISIONAL: written before `adap_rpf::drive` existed. Once the library's drive module
//! lands, every function here becomes a thin call into it (the architecture rule: the
//! emulator uses the library's frame code, never a copy).

/// A frame from the host, decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HostFrame {
    /// 0x111: linear (m/s), angular (rad/s).
    Motion { v: f64, w: f64 },
    /// 0x421 byte 0.
    Mode(u8),
    /// 0x441 byte 0.
    ClearError(u8),
    /// Any other id (robot's own frames, lights, ...).
    Other,
}

fn be16(d: &[u8], i: usize) -> i16 {
    i16::from_be_bytes([d[i], d[i + 1]])
}

/// Decodes a host frame; `None` for a known id with a bad length.
pub fn decode_host(id: u16, d: &[u8]) -> Option<HostFrame> {
    match id {
        0x111 if d.len() == 8 => Some(HostFrame::Motion {
            v: be16(d, 0) as f64 * 1e-3,
            w: be16(d, 2) as f64 * 1e-3,
        }),
        0x421 if !d.is_empty() => Some(HostFrame::Mode(d[0])),
        0x441 if !d.is_empty() => Some(HostFrame::ClearError(d[0])),
        0x111 | 0x421 | 0x441 => None,
        _ => Some(HostFrame::Other),
    }
}

fn sat16(x: f64) -> i16 {
    x.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}

fn sat32(x: f64) -> i32 {
    x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
}

/// 0x211 system state.
pub fn system_state(vehicle: u8, mode: u8, batt_dv: u16, err: u16, counter: u8) -> [u8; 8] {
    let b = batt_dv.to_be_bytes();
    let e = err.to_be_bytes();
    [vehicle, mode, b[0], b[1], e[0], e[1], 0, counter]
}

/// 0x221 motion state (same layout as 0x111).
pub fn motion_state(v: f64, w: f64) -> [u8; 8] {
    let a = sat16(v * 1e3).to_be_bytes();
    let b = sat16(w * 1e3).to_be_bytes();
    [a[0], a[1], b[0], b[1], 0, 0, 0, 0]
}

/// 0x311 odometry, cumulative wheel travel in mm.
pub fn odometry(left_m: f64, right_m: f64) -> [u8; 8] {
    let l = sat32(left_m * 1e3).to_be_bytes();
    let r = sat32(right_m * 1e3).to_be_bytes();
    [l[0], l[1], l[2], l[3], r[0], r[1], r[2], r[3]]
}

/// 0x251..0x254 motor high-speed info.
pub fn motor_high(rpm: f64, amps: f64, pulses: f64) -> [u8; 8] {
    let s = sat16(rpm).to_be_bytes();
    let c = sat16(amps * 10.0).to_be_bytes();
    let p = sat32(pulses).to_be_bytes();
    [s[0], s[1], c[0], c[1], p[0], p[1], p[2], p[3]]
}

/// 0x261..0x264 motor low-speed info.
pub fn motor_low(volts: f64, driver_c: i16, motor_c: i8, state_bits: u8) -> [u8; 8] {
    let v = ((volts * 10.0).round().clamp(0.0, 65535.0) as u16).to_be_bytes();
    let t = driver_c.to_be_bytes();
    [v[0], v[1], t[0], t[1], motor_c as u8, state_bits, 0, 0]
}

/// Host side, for the test driver's bus monitor: decodes 0x111's (v, w).
pub fn motion_command(d: &[u8]) -> Option<(f64, f64)> {
    match decode_host(0x111, d) {
        Some(HostFrame::Motion { v, w }) => Some((v, w)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_examples() {
        assert_eq!(
            decode_host(0x111, &[0x00, 0x96, 0, 0, 0, 0, 0, 0]),
            Some(HostFrame::Motion { v: 0.15, w: 0.0 })
        );
        assert_eq!(motion_state(-0.5, 0.05)[..4], [0xFE, 0x0C, 0x00, 0x32]);
        assert_eq!(decode_host(0x111, &[0; 3]), None);
    }
}
