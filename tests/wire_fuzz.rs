//! No panic on any input: random datagrams (unauthenticated and authenticated with random
//! bodies), random CAN frames into the driver, random TOML into the configuration parser.

use adap_rpf::drive::{CanFrame, DriveConfig, Driver};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::packet::emit;
use adap_rpf::wire::{Key, Kind, MapMsg, Receiver, RxConfig, TelemetryMsg, TrackMsg};
use adap_rpf::{Command, Instant, Millis};
use proptest::prelude::*;

fn receiver() -> Receiver {
    let mut a = AllowList::new();
    a.push("127.0.0.1".parse().unwrap()).unwrap();
    Receiver::new(
        Key::new(&[7; 32]).unwrap(),
        a,
        RxConfig {
            max_age: Millis::new(u32::MAX),
            max_future: Millis::new(u32::MAX),
            ..RxConfig::default()
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1600)) {
        let mut r = receiver();
        let _ = r.receive("127.0.0.1".parse().unwrap(), &bytes, 0);
        let _ = TrackMsg::parse(&bytes);
        let _ = MapMsg::parse(&bytes);
        let _ = TelemetryMsg::parse(&bytes);
    }

    #[test]
    fn authentic_datagrams_with_random_bodies_never_panic(
        kind in 1u8..=3,
        seq in any::<u64>(),
        ts in any::<i64>(),
        body in proptest::collection::vec(any::<u8>(), 0..1400),
    ) {
        let key = Key::new(&[7; 32]).unwrap();
        let mut buf = [0u8; 1472];
        let kind = Kind::from_code(kind).unwrap();
        let n = emit(&mut buf, &key, kind, seq, ts, |b| {
            let k = body.len().min(b.len());
            b[..k].copy_from_slice(&body[..k]);
            Ok::<usize, ()>(k)
        }).unwrap();
        let mut r = receiver();
        let res = r.receive("127.0.0.1".parse().unwrap(), &buf[..n], ts);
        if res.is_ok() {
            // Whatever was accepted is valid: finite numbers, capacities respected.
            prop_assert!(r.tracks().check().is_ok());
            prop_assert!(r.map().is_none_or(|m| m.check().is_ok()));
        }
    }

    #[test]
    fn random_can_frames_never_panic(
        frames in proptest::collection::vec((0u32..0x800, proptest::collection::vec(any::<u8>(), 0..=8)), 1..200),
        v in any::<f32>(),
        w in any::<f32>(),
    ) {
        let mut d = Driver::new(DriveConfig::default());
        let mut q = adap_rpf::drive::FrameQueue::new();
        for (i, (id, data)) in frames.iter().enumerate() {
            let f = CanFrame::from_parts(*id, data).unwrap();
            let now = Instant::from_millis(i as i64 * 7);
            let _ = d.on_frame(now, &f);
            let m = d.tick(now, Command::new(v, w), &mut q);
            // Whatever happens, the command sent is within the configured limits.
            prop_assert!(m.linear_mm_s >= -500 && m.linear_mm_s <= 1500);
            prop_assert!(m.angular_mrad_s.abs() <= 1000);
        }
    }

    #[test]
    fn random_configuration_text_never_panics(
        lines in proptest::collection::vec(
            (
                prop::sample::select(vec!["[planner]", "[planner.mppi]", "[drive]", "[watchdog]", "[timing]", "[wire]", "[can]", "[rt]", "[log]", ""]),
                prop::sample::select(vec!["dt", "samples", "v_max", "track_timeout_ms", "io_period_ms", "listen", "allow", "iface", "priority", "level", "horizon"]),
                prop::sample::select(vec!["0", "-1", "1e40", "nan", "inf", "\"x\"", "[\"1.2.3.4\"]", "99999999999", "0.1", "true"]),
            ),
            0..12,
        )
    ) {
        let mut text = String::new();
        for (sec, key, val) in &lines {
            text.push_str(&format!("{sec}\n{key} = {val}\n"));
        }
        if let Ok(c) = adap_rpf::io::config::FileConfig::parse(&text) {
            let _ = c.validate();
        }
    }
}
