//! Sequences of *signed* datagrams through the receiver, so that the fuzzer reaches the
//! freshness, replay and body checks behind the MAC. Each decision is compared with a
//! model of the documented rules (allow-list, key, kind, age window, 64-wide replay window,
//! strictly increasing timestamps per kind, body validity): the receiver must accept exactly
//! what the model accepts, and what it keeps must be valid.
#![no_main]

use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::packet::emit;
use adap_rpf::wire::{
    Key, Kind, MapMsg, Receiver, RxConfig, TrackMsg, HEADER_LEN, MAX_DATAGRAM, TAG_LEN,
};
use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use std::collections::BTreeSet;
use std::net::IpAddr;

#[derive(Arbitrary, Debug)]
struct Dgram {
    kind: u8,
    seq: u16,
    ts_off_ms: i16,
    wall_step_ms: u8,
    foreign: bool,
    forged: bool,
    body: Vec<u8>,
}

const WALL0: i64 = 1_800_000_000_000_000;

#[derive(Default)]
struct Model {
    seen: BTreeSet<u64>,
    last_ts: Option<i64>,
}

impl Model {
    fn seq_ok(&self, seq: u64) -> bool {
        match self.seen.iter().next_back() {
            None => true,
            Some(&top) => seq > top || (top - seq < 64 && !self.seen.contains(&seq)),
        }
    }
}

fuzz_target!(|input: Vec<Dgram>| {
    let key = Key::new(b"fuzzing key, 32 bytes long......").unwrap();
    let forger = Key::new(b"a different key, 32 bytes long..").unwrap();
    let mut allow = AllowList::new();
    allow.push("127.0.0.1".parse().unwrap()).unwrap();
    let cfg = RxConfig::default();
    let mut rx = Receiver::new(key.clone(), allow, cfg);
    let ok_src: IpAddr = "127.0.0.1".parse().unwrap();
    let bad_src: IpAddr = "127.0.0.2".parse().unwrap();
    let mut models = [Model::default(), Model::default()];
    let mut wall = WALL0;
    let mut buf = [0u8; MAX_DATAGRAM];
    for d in input.iter().take(64) {
        wall += d.wall_step_ms as i64 * 1000;
        let kind = match d.kind % 4 {
            0 => Kind::Tracks,
            1 => Kind::Map,
            _ => Kind::Telemetry,
        };
        let seq = d.seq as u64;
        let ts = wall - d.ts_off_ms as i64 * 1000;
        let body = &d.body[..d.body.len().min(MAX_DATAGRAM - HEADER_LEN - TAG_LEN)];
        let k = if d.forged { &forger } else { &key };
        let n = emit(&mut buf, k, kind, seq, ts, |b| {
            b[..body.len()].copy_from_slice(body);
            Ok::<usize, ()>(body.len())
        })
        .unwrap();
        let src = if d.foreign { bad_src } else { ok_src };
        let got = rx.receive(src, &buf[..n], wall);

        let age = wall - ts;
        let w = kind.index();
        let expect = !d.foreign
            && !d.forged
            && kind != Kind::Telemetry
            && age <= cfg.max_age.as_micros()
            && age >= -cfg.max_future.as_micros()
            && models[w].seq_ok(seq)
            && models[w].last_ts.is_none_or(|l| ts > l)
            && match kind {
                Kind::Tracks => TrackMsg::parse(body).is_ok(),
                _ => MapMsg::parse(body).is_ok(),
            };
        assert_eq!(got.is_ok(), expect, "{d:?} -> {got:?}");
        if let Ok(r) = got {
            assert_eq!(
                (r.kind, r.seq, r.timestamp_us, r.age_us),
                (kind, seq, ts, age)
            );
            models[w].seen.insert(seq);
            models[w].last_ts = Some(ts);
            rx.tracks().check().expect("kept tracks are valid");
            if let Some(m) = rx.map() {
                m.check().expect("kept map is valid");
            }
        }
    }
    let c = *rx.counters();
    assert_eq!(
        (c.tracks + c.maps + c.rejected()) as usize,
        input.len().min(64),
        "every datagram counted once"
    );
});
