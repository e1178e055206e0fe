//! The Python telemetry decoder (`tools/python/adap_rpf_sender.py`, used by the ROS 2 bridge)
//! against the firmware's own telemetry encoder: every field of a fully populated message
//! (and of an empty one), the candidates included, comes back equal; a tampered tag and trailing bytes are refused.

use adap_rpf::wire::packet::{emit, Kind};
use adap_rpf::wire::telemetry::Bf16;
use adap_rpf::wire::{Key, TelemetryCandidate, TelemetryMsg, MAX_DATAGRAM};
use adap_rpf::Pose2;
use std::io::Write;
use std::process::{Command, Stdio};

fn python_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../python")
}

/// A telemetry message with every field set to a distinct value (f32-exact numbers).
fn full_message() -> TelemetryMsg {
    let mut t = TelemetryMsg {
        cycle: 123_456,
        tick_us: -9_876_543_210,
        status: 3,
        reaction: 2,
        faults: 0b10_0000_0101,
        control: 7,
        planned: [0.75, -0.125],
        released: [0.5, -0.0625],
        robot: Pose2::new(1.5, -2.25, 0.375),
        target: Some([3.0, 4.5]),
        point: None,
        critics: [0.5, 1.25, 2.0, 3.5, 0.0625],
        total: 7.3125,
        // bfloat16-exact values, every critic distinct.
        rollout_critics: [12.5, 0.375, 3.0, 1024.0, 0.0078125, 96.0, 2.25].map(Bf16::from_f32),
        compute_us: 4321,
        max_wake_late_us: 70_000,
        overruns: 5,
        rejected: 300,
        latched: 0x0808,
        latency_us: 65_432,
        ..Default::default()
    };
    for i in 0..30 {
        t.goals.push([i as f32 * 0.5, -(i as f32) * 0.25]).unwrap();
    }
    for i in 0..31 {
        t.optimal
            .push(Pose2::new(i as f32 * 0.125, 1.0, -(i as f32) * 0.0625))
            .unwrap();
    }
    for i in 0..32 {
        t.people.push([i as f32, 100.0 - i as f32]).unwrap();
    }
    // All 50 candidates: both coordinate extremes, feasible and not, saturated costs.
    for i in 0..50 {
        let f = i as f32;
        let c = match i {
            0 => TelemetryCandidate::quantise(1e6, -1e6, 1e6, true),
            1 => TelemetryCandidate::quantise(f32::NAN, 1.0, 1.0, true),
            _ => TelemetryCandidate::quantise(f * 0.37 - 9.0, 3.0 - f * 0.11, f * 1.37, i % 3 != 0),
        };
        t.candidates.push(c).unwrap();
    }
    t
}

fn datagram(key: &Key, t: &TelemetryMsg, seq: u64, ts: i64) -> Vec<u8> {
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = emit(&mut buf, key, Kind::Telemetry, seq, ts, |b| t.emit(b)).unwrap();
    buf[..n].to_vec()
}

/// Runs the Python decoder on hex datagrams (one per line); one JSON line (or `ERR ...`) each.
fn python_decode(key: &[u8], datagrams: &[Vec<u8>]) -> Vec<String> {
    let script = format!(
        "import sys, json\nsys.path.insert(0, {dir:?})\nimport adap_rpf_sender as s\n\
         key = bytes.fromhex({key:?})\nfor line in sys.stdin:\n    try:\n        \
         k, seq, ts, t = s.decode_telemetry(key, bytes.fromhex(line.strip()))\n        \
         print(json.dumps({{'seq': seq, 'ts': ts, 't': t}}))\n    except ValueError as e:\n        \
         print('ERR', e)\n",
        dir = python_dir().to_string_lossy(),
        key = key.iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    let mut child = Command::new("python3")
        .args(["-c", &script])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python3");
    let mut input = String::new();
    for d in datagrams {
        input += &d.iter().map(|b| format!("{b:02x}")).collect::<String>();
        input += "\n";
    }
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

fn floats(v: &[f32]) -> String {
    let f: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", f.join(", "))
}

fn list<'a>(v: impl Iterator<Item = &'a [f32]>) -> String {
    let items: Vec<String> = v.map(floats).collect();
    format!("[{}]", items.join(", "))
}

/// What Python's `json.dumps` prints for the decoded message (Python's float repr and
/// Rust's `{:?}` agree on these f32-exact values).
fn expected_json(t: &TelemetryMsg) -> String {
    let opt = |p: Option<[f32; 2]>| p.map(|p| floats(&p)).unwrap_or("null".into());
    let optimal: Vec<[f32; 3]> = t.optimal.iter().map(|p| [p.x, p.y, p.theta]).collect();
    format!(
        "{{\"cycle\": {}, \"tick_us\": {}, \"status\": {}, \"reaction\": {}, \"faults\": {}, \"control\": {}, \
         \"planned\": {}, \"released\": {}, \"robot\": {}, \"target\": {}, \"point\": {}, \"critics\": {}, \
         \"total\": {:?}, \"rollout_critics\": {}, \"goals\": {}, \"optimal\": {}, \"people\": {}, \"compute_us\": {}, \
         \"max_wake_late_us\": {}, \"overruns\": {}, \"rejected\": {}, \"latched\": {}, \
         \"latency_us\": {}, \"candidates\": {}}}",
        t.cycle,
        t.tick_us,
        t.status,
        t.reaction,
        t.faults,
        t.control,
        floats(&t.planned),
        floats(&t.released),
        floats(&[t.robot.x, t.robot.y, t.robot.theta]),
        opt(t.target),
        opt(t.point),
        floats(&t.critics),
        t.total,
        floats(&t.rollout_critics.map(Bf16::to_f32)),
        list(t.goals.iter().map(|g| &g[..])),
        list(optimal.iter().map(|p| &p[..])),
        list(t.people.iter().map(|p| &p[..])),
        t.compute_us,
        t.max_wake_late_us,
        t.overruns,
        t.rejected,
        t.latched,
        t.latency_us,
        candidates(&t.candidates)
    )
}

/// The candidates as Python decodes them: metres and cost as `n / 100` (a float division,
/// so f64 here), null cost when infeasible.
fn candidates(c: &[TelemetryCandidate]) -> String {
    let items: Vec<String> = c
        .iter()
        .map(|c| {
            let cost = if c.feasible {
                format!("{:?}", f64::from(c.cost_centi) / 100.0)
            } else {
                "null".into()
            };
            format!(
                "{{\"x\": {:?}, \"y\": {:?}, \"feasible\": {}, \"cost\": {cost}}}",
                f64::from(c.x_cm) / 100.0,
                f64::from(c.y_cm) / 100.0,
                c.feasible
            )
        })
        .collect();
    format!("[{}]", items.join(", "))
}

#[test]
fn python_decodes_every_telemetry_field() {
    let keyb: Vec<u8> = (40u8..72).collect();
    let key = Key::new(&keyb).unwrap();
    let full = full_message();
    let empty = TelemetryMsg::default();
    let d_full = datagram(&key, &full, 42, 1_700_000_000_123_456);
    let d_empty = datagram(&key, &empty, 43, 1_700_000_000_223_456);
    let mut tampered = d_full.clone();
    tampered[30] ^= 0x10;
    // trailing byte inside a correctly signed body: re-sign a longer body
    let mut long = [0u8; MAX_DATAGRAM];
    let n = emit(&mut long, &key, Kind::Telemetry, 44, 5, |b| {
        let n = full.emit(b)?;
        b[n] = 0;
        Ok::<usize, adap_rpf::wire::BodyError>(n + 1)
    })
    .unwrap();
    let mut tracks_kind = [0u8; MAX_DATAGRAM];
    let m = emit(&mut tracks_kind, &key, Kind::Tracks, 45, 5, |b| {
        full.emit(b)
    })
    .unwrap();
    let out = python_decode(
        &keyb,
        &[
            d_full,
            d_empty,
            tampered,
            long[..n].to_vec(),
            tracks_kind[..m].to_vec(),
        ],
    );
    assert_eq!(out.len(), 5, "{out:?}");
    let want_full = format!(
        "{{\"seq\": 42, \"ts\": 1700000000123456, \"t\": {}}}",
        expected_json(&full)
    );
    assert_eq!(out[0], want_full);
    let want_empty = format!(
        "{{\"seq\": 43, \"ts\": 1700000000223456, \"t\": {}}}",
        expected_json(&empty)
    );
    assert_eq!(out[1], want_empty);
    assert!(out[2].starts_with("ERR MAC"), "{}", out[2]);
    assert!(out[3].starts_with("ERR trailing"), "{}", out[3]);
    assert!(out[4].starts_with("ERR kind 1"), "{}", out[4]);
}

#[test]
fn python_telemetry_unit_tests() {
    let out = Command::new("python3")
        .args(["-m", "unittest", "-v", "test_adap_rpf_telemetry"])
        .current_dir(python_dir())
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("python3");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("Ran 4 tests"), "{err}");
}
