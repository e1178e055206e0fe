//! `track-sender resume` sends one authenticated resume datagram that the firmware's
//! receiver accepts, naming the operator; bad names are refused.

use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Kind, Packet, Receiver, RxConfig};
use std::net::UdpSocket;
use std::process::Command;
use std::time::Duration;

const KEY_HEX: &str = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";

#[test]
fn resume_command_sends_one_authenticated_resume() {
    let dir = std::env::temp_dir().join(format!("track-sender-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let key_file = dir.join("key");
    std::fs::write(&key_file, KEY_HEX).unwrap();
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let to = sock.local_addr().unwrap().to_string();
    let run = |op: &str| {
        Command::new(env!("CARGO_BIN_EXE_track-sender"))
            .args(["resume", "--to", &to, "--key-file"])
            .arg(&key_file)
            .args(["--operator", op])
            .output()
            .unwrap()
    };
    let out = run("night shift");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut buf = [0u8; 2048];
    let (n, src) = sock.recv_from(&mut buf).unwrap();
    let mut allow = AllowList::new();
    allow.push(src.ip()).unwrap();
    // The datagram is checked after track-sender has exited: on a loaded machine that can
    // take longer than the default 250 ms age limit, which this test is not about (the
    // receiver's own tests are); a minute is the limit here, and the age is printed.
    let rx_cfg = RxConfig {
        max_age: adap_rpf::Millis::new(60_000),
        ..RxConfig::default()
    };
    let mut rx = Receiver::new(Key::from_hex(KEY_HEX).unwrap(), allow, rx_cfg);
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64;
    let age_us = Packet::new_checked(&buf[..n]).map(|p| wall - p.timestamp_us());
    println!("resume datagram checked {age_us:?} us after it was stamped");
    let r = rx.receive(src.ip(), &buf[..n], wall).unwrap();
    assert_eq!(r.kind, Kind::Resume);
    assert_eq!(rx.take_resume().unwrap().operator.as_str(), "night shift");
    let out = run(&"x".repeat(40));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--operator"));
    let _ = std::fs::remove_dir_all(&dir);
}
