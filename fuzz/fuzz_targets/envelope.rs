//! Raw datagrams as they arrive on the track port: the envelope view and the whole
//! receiver. Without the key nothing may ever be accepted.
#![no_main]

use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Packet, Receiver, RxConfig, HEADER_LEN, MAX_DATAGRAM, TAG_LEN};
use libfuzzer_sys::fuzz_target;

const WALL: i64 = 1_800_000_000_000_000;

fuzz_target!(|data: &[u8]| {
    let key = Key::new(b"fuzzing key, 32 bytes long......").unwrap();
    if let Ok(p) = Packet::new_checked(data) {
        assert!(data.len() >= HEADER_LEN + TAG_LEN && data.len() <= MAX_DATAGRAM);
        let _ = (p.kind(), p.seq(), p.timestamp_us());
        assert_eq!(p.body().len() + HEADER_LEN + TAG_LEN, data.len());
        assert_eq!(p.signed().len() + p.tag().len(), data.len());
        let _ = p.verify(&key);
    }
    let mut allow = AllowList::new();
    allow.push("127.0.0.1".parse().unwrap()).unwrap();
    let mut rx = Receiver::new(key, allow, RxConfig::default());
    let src = "127.0.0.1".parse().unwrap();
    // The fuzzer cannot know the key: any acceptance is a MAC bypass.
    assert!(rx.receive(src, data, WALL).is_err());
    assert_eq!(rx.counters().rejected(), 1);
});
