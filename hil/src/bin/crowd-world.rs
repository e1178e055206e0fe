//! crowd-world: closes the loop. Runs a scripted crowd, reads the robot's true pose from the
//! emulator's control channel, and sends the people tracks to the firmware over UDP at
//! 10 Hz as authenticated `adap_rpf::wire` datagrams: only the people a sensor at the robot
//! would see (the benchmark's occlusion rule, 5 m range), with the noisy detector's errors
//! unless `--sensor` says otherwise. Prints one `T` line per tick and a `WORLD` summary at
//! the end (`visible` = the target in the sensor's view, `detected` = reported).
//!
//! Usage: crowd-world --key HEX [--to 127.0.0.1:47200] [--emu 127.0.0.1:47100]
//!        [--scenario straight|turns|stop-go|crowd] [--seed N] [--duration S] [--stop-at S]
//!        [--sensor noisy|benchmark|oracle]   (default noisy; oracle = everyone, exactly)
//!        [--hostile RATE]   (also send forged/replayed/stale/malformed datagrams, RATE/s)
//!        [--crowd FILE --target ID]   (replay a recorded ETH/UCY scene instead, following
//!                                      pedestrian ID; see hil::crowd_replay)

use adap_rpf::types::Pose2;
use adap_rpf::wire::packet::{emit, Kind};
use adap_rpf::wire::{Key, TrackMsg, WireTrack, MAX_DATAGRAM};
use follow_bench::observe::ObservationMode;
use hil::cli;
use hil::crowd_replay::{Replay, ReplayPerson};
use hil::rig::{get, now_us, Ctl};
use hil::world::{self, Rng, Sensor};
use std::net::UdpSocket;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

const IN_RANGE: (f64, f64) = (0.45, 3.0);
/// Robot centre to person centre below this is a collision.
const COLLISION: f64 = 0.40;

struct Args {
    key: String,
    to: String,
    emu: String,
    scenario: String,
    seed: u64,
    duration: f64,
    stop_at: Option<f64>,
    hostile: f64,
    sensor: ObservationMode,
    crowd: Option<String>,
    target: u32,
}

const USAGE: &str = "usage: crowd-world --key HEX [--to ADDR] [--emu ADDR] [--scenario straight|turns|stop-go|crowd] \
[--seed N] [--duration S] [--stop-at S] [--sensor noisy|benchmark|oracle] [--hostile RATE] [--crowd FILE --target ID]";

/// The arguments; `None` for `--help`.
fn parse_args(args: Vec<std::ffi::OsString>) -> Result<Option<Args>, String> {
    use lexopt::prelude::*;
    let mut a = Args {
        key: String::new(),
        to: "127.0.0.1:47200".into(),
        emu: "127.0.0.1:47100".into(),
        scenario: "straight".into(),
        seed: 1,
        duration: 20.0,
        stop_at: None,
        hostile: 0.0,
        sensor: ObservationMode::Noisy,
        crowd: None,
        target: 0,
    };
    let mut p = lexopt::Parser::from_args(args);
    while let Some(arg) = p.next().map_err(|e| e.to_string())? {
        match arg {
            Long("key") => a.key = cli::string(&mut p)?,
            Long("to") => a.to = cli::string(&mut p)?,
            Long("emu") => a.emu = cli::string(&mut p)?,
            Long("scenario") => a.scenario = cli::string(&mut p)?,
            Long("seed") => a.seed = cli::number(&mut p, "seed")?,
            Long("duration") => a.duration = cli::number(&mut p, "duration")?,
            Long("stop-at") => a.stop_at = Some(cli::number(&mut p, "stop-at")?),
            Long("hostile") => a.hostile = cli::number(&mut p, "hostile")?,
            Long("sensor") => {
                let v = cli::string(&mut p)?;
                a.sensor = ObservationMode::parse(&v)
                    .ok_or(format!("--sensor: noisy, benchmark or oracle, not {v}"))?
            }
            Long("crowd") => a.crowd = Some(cli::string(&mut p)?),
            Long("target") => a.target = cli::number(&mut p, "target")?,
            Short('h') | Long("help") => return Ok(None),
            other => return Err(cli::unexpected(other, USAGE)),
        }
    }
    if a.key.is_empty() {
        return Err(format!("--key HEX is required; {USAGE}"));
    }
    Ok(Some(a))
}

fn wall_us() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_micros() as i64)
        .unwrap_or(0)
}

fn sleep_until(t_us: i64) {
    let d = t_us - now_us();
    if d > 0 {
        std::thread::sleep(Duration::from_micros(d as u64));
    }
}

/// Recent genuine datagrams, for the replay attack.
type Recent = Arc<Mutex<Vec<Vec<u8>>>>;

/// Sends hostile datagrams at `rate`/s until `end_us`; returns counts per kind.
fn hostile(sock: UdpSocket, key: Key, recent: Recent, rate: f64, end_us: i64) -> [u64; 6] {
    let forged_key = Key::new(b"not-the-real-key-0123456789").ok();
    let mut rng = Rng::new(0xBAD);
    let mut counts = [0u64; 6]; // forged, replayed, stale, future, malformed, send errors
    let period = (1e6 / rate.max(1.0)) as i64;
    let mut next = now_us();
    let mut i = 0u64;
    let mut buf = [0u8; MAX_DATAGRAM + 64];
    // A bogus scene: the target 10 m to the left. Accepting it would turn the robot.
    let mut bogus = TrackMsg::new(Pose2::new(0.0, 0.0, 0.0), Some(1));
    let _ = bogus.tracks.push(WireTrack::new(1, 0.0, 10.0));
    while now_us() < end_us {
        sleep_until(next);
        next += period;
        i += 1;
        let kind = (i % 5) as usize;
        let n = match kind {
            0 => match &forged_key {
                // valid envelope, fresh timestamp, seq far ahead, wrong key
                Some(fk) => emit(&mut buf, fk, Kind::Tracks, 1_000_000 + i, wall_us(), |b| {
                    bogus.emit(b)
                })
                .unwrap_or(0),
                None => 0,
            },
            1 => {
                // exact copy of a genuine datagram already delivered
                let r = recent.lock().map(|v| v.clone()).unwrap_or_default();
                if r.is_empty() {
                    0
                } else {
                    let p = &r[(rng.uni(0.0, r.len() as f64) as usize).min(r.len() - 1)];
                    buf[..p.len()].copy_from_slice(p);
                    p.len()
                }
            }
            2 => emit(
                &mut buf,
                &key,
                Kind::Tracks,
                2_000_000 + i,
                wall_us() - 5_000_000,
                |b| bogus.emit(b),
            )
            .unwrap_or(0),
            3 => emit(
                &mut buf,
                &key,
                Kind::Tracks,
                3_000_000 + i,
                wall_us() + 5_000_000,
                |b| bogus.emit(b),
            )
            .unwrap_or(0),
            _ => {
                // malformed: random bytes, bad header fields, truncation, signed garbage body
                let m = (i / 5) % 6;
                let len = rng.uni(0.0, 200.0) as usize;
                for b in buf.iter_mut().take(len.max(60)) {
                    *b = rng.uni(0.0, 256.0) as u8;
                }
                match m {
                    0 => len,
                    1 => {
                        buf[0] = b'R';
                        buf[1] = b'P';
                        buf[2] = 9; // bad version
                        60
                    }
                    2 => {
                        buf[0] = b'R';
                        buf[1] = b'P';
                        buf[2] = 1;
                        buf[3] = 77; // bad kind
                        60
                    }
                    3 => {
                        // genuine datagram, truncated
                        let r = recent.lock().map(|v| v.last().cloned()).unwrap_or(None);
                        match r {
                            Some(p) if p.len() > 10 => {
                                let k = p.len() - 1 - (rng.uni(0.0, 9.0) as usize);
                                buf[..k].copy_from_slice(&p[..k]);
                                k
                            }
                            _ => 3,
                        }
                    }
                    4 => {
                        // correctly signed (the test holds the key) but the body is garbage
                        emit(
                            &mut buf,
                            &key,
                            Kind::Tracks,
                            4_000_000 + i,
                            wall_us(),
                            |b| {
                                let k = 17.min(b.len());
                                for x in b.iter_mut().take(k) {
                                    *x = 0xff;
                                }
                                Ok::<usize, ()>(k)
                            },
                        )
                        .unwrap_or(0)
                    }
                    _ => MAX_DATAGRAM + 40, // oversized
                }
            }
        };
        if n == 0 {
            continue;
        }
        let idx = if kind < 4 { kind } else { 4 };
        match sock.send(&buf[..n]) {
            Ok(_) => counts[idx] += 1,
            Err(_) => counts[5] += 1,
        }
    }
    counts
}

fn run(a: Args) -> Result<(), String> {
    let key = Key::from_hex(&a.key).map_err(|e| format!("bad --key: {e:?}"))?;
    // The people: a scripted scenario, or a recorded scene replayed (everyone at time t,
    // id, position, velocity; the target's id).
    let replay = match &a.crowd {
        Some(f) => Some(Replay::load(std::path::Path::new(f), a.target, 1.5)?),
        None => None,
    };
    let sc = match &replay {
        Some(r) => world::Scenario {
            name: format!("{}#{}", r.name(), r.target_id),
            people: Vec::new(),
            target_id: r.target_id,
        },
        None => world::scenario(&a.scenario, a.seed).ok_or(format!(
            "unknown scenario '{}' (known: {:?})",
            a.scenario,
            world::SCENARIOS
        ))?,
    };
    let people_at = |t: f64| -> Vec<ReplayPerson> {
        match &replay {
            Some(r) => r.at(t),
            None => sc
                .people
                .iter()
                .map(|p| {
                    let (q, v) = p.at(t);
                    (p.id, q, v)
                })
                .collect(),
        }
    };
    let sock = UdpSocket::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
    sock.connect(&a.to)
        .map_err(|e| format!("connect {}: {e}", a.to))?;
    let ctl = Ctl::quick(&a.emu, 40)?;
    let recent: Recent = Arc::new(Mutex::new(Vec::new()));
    let t0 = now_us();
    let end = t0 + (a.duration * 1e6) as i64;
    let attacker = if a.hostile > 0.0 {
        let s = UdpSocket::bind("127.0.0.1:0").map_err(|e| e.to_string())?;
        s.connect(&a.to).map_err(|e| e.to_string())?;
        let (k, r, rate) = (key.clone(), recent.clone(), a.hostile);
        Some(std::thread::spawn(move || hostile(s, k, r, rate, end)))
    } else {
        None
    };
    println!(
        "crowd-world: scenario {} seed {} people {} duration {:.1} s sensor {} -> {}",
        sc.name,
        a.seed,
        replay.as_ref().map_or(sc.people.len(), |r| r.len()),
        a.duration,
        a.sensor.key(),
        a.to
    );
    let mut sensor = Sensor::new(a.sensor, a.seed, 0.1);
    let mut detected = 0u64;
    let mut buf = [0u8; MAX_DATAGRAM];
    let (mut ticks, mut in_range, mut visible, mut collisions, mut sent) =
        (0u64, 0u64, 0u64, 0u64, 0u64);
    let (mut send_err, mut emu_err) = (0u64, 0u64);
    let (mut dmin, mut dmax, mut dsum, mut clear_min) =
        (f64::INFINITY, 0.0f64, 0.0f64, f64::INFINITY);
    let mut in_collision = false;
    let mut pose = (0.0, 0.0, 0.0);
    let mut path = 0.0;
    let mut seq = 0u64;
    let mut next = t0;
    while now_us() < end {
        sleep_until(next);
        next += 100_000;
        let now = now_us();
        let t = (now - t0) as f64 * 1e-6;
        match ctl.state() {
            Ok(s) => {
                let p = (get(&s, "x"), get(&s, "y"), get(&s, "th"));
                if p.0.is_finite() && p.1.is_finite() && p.2.is_finite() {
                    path += ((p.0 - pose.0).powi(2) + (p.1 - pose.1).powi(2)).sqrt();
                    pose = p;
                }
            }
            Err(_) => emu_err += 1,
        }
        let mut d_target = f64::NAN;
        let mut clear = f64::INFINITY;
        for (id, (x, y), _) in people_at(t) {
            let d = ((x - pose.0).powi(2) + (y - pose.1).powi(2)).sqrt();
            if id == sc.target_id {
                d_target = d;
            }
            clear = clear.min(d);
        }
        let in_view = match &replay {
            Some(r) => sensor.observe_people(&r.cast_at(t), sc.target_id, pose),
            None => sensor.observe(&sc, t, pose),
        };
        let msg = sensor.message(pose, sc.target_id);
        detected += msg.tracks.iter().filter(|w| w.id == sc.target_id).count() as u64;
        ticks += 1;
        if (IN_RANGE.0..=IN_RANGE.1).contains(&d_target) {
            in_range += 1;
        }
        if in_view {
            visible += 1;
        }
        dmin = dmin.min(d_target);
        dmax = dmax.max(d_target);
        dsum += d_target;
        clear_min = clear_min.min(clear);
        if clear < COLLISION && !in_collision {
            collisions += 1;
        }
        in_collision = clear < COLLISION;
        let stopped = a.stop_at.is_some_and(|s| t >= s);
        if !stopped {
            seq += 1;
            match emit(&mut buf, &key, Kind::Tracks, seq, wall_us(), |b| {
                msg.emit(b)
            }) {
                Ok(n) => match sock.send(&buf[..n]) {
                    Ok(_) => {
                        sent += 1;
                        if let Ok(mut r) = recent.lock() {
                            r.push(buf[..n].to_vec());
                            if r.len() > 20 {
                                r.remove(0);
                            }
                        }
                    }
                    Err(_) => send_err += 1,
                },
                Err(e) => return Err(format!("emit: {e:?}")),
            }
        }
        println!(
            "T mono_us={now} seq={seq} sent={} d={d_target:.3} clear={clear:.3} x={:.3} y={:.3} th={:.3}",
            !stopped as u8, pose.0, pose.1, pose.2
        );
    }
    let h = attacker.and_then(|t| t.join().ok()).unwrap_or([0; 6]);
    let n = ticks.max(1) as f64;
    println!(
        "WORLD scenario={} seed={} ticks={ticks} sent={sent} send_errors={send_err} emu_errors={emu_err} \
         in_range={:.3} visible={:.3} detected={:.3} d_min={dmin:.2} d_mean={:.2} d_max={dmax:.2} clear_min={clear_min:.2} \
         collisions={collisions} path_m={path:.1} hostile_forged={} hostile_replayed={} hostile_stale={} \
         hostile_future={} hostile_malformed={} hostile_send_errors={}",
        sc.name,
        a.seed,
        in_range as f64 / n,
        visible as f64 / n,
        detected as f64 / n,
        dsum / n,
        h[0],
        h[1],
        h[2],
        h[3],
        h[4],
        h[5]
    );
    Ok(())
}

fn main() {
    cli::main("crowd-world", USAGE, parse_args, run);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Args, String> {
        parse_args(cli::os_args(args))?.ok_or("help".into())
    }

    #[test]
    fn flags_and_defaults() {
        let a = parse(&[
            "--key",
            "00",
            "--seed",
            "7",
            "--stop-at",
            "8",
            "--sensor",
            "oracle",
        ])
        .unwrap();
        assert_eq!((a.key.as_str(), a.seed, a.stop_at), ("00", 7, Some(8.0)));
        assert_eq!(a.sensor, ObservationMode::Oracle);
        assert_eq!(
            (a.to.as_str(), a.duration, a.hostile),
            ("127.0.0.1:47200", 20.0, 0.0)
        );
        let a = parse(&["--key=00", "--crowd", "u.txt", "--target", "325"]).unwrap();
        assert_eq!((a.crowd.as_deref(), a.target), (Some("u.txt"), 325));
    }

    #[test]
    fn bad_arguments_say_what_is_wrong() {
        let err = |args: &[&str]| parse(args).err().unwrap_or_default();
        assert!(err(&[]).contains("--key HEX is required"));
        assert!(err(&["--key", "00", "--seed", "x"]).contains("x"));
        assert!(err(&["--key", "00", "--duration"]).contains("--duration"));
        assert!(err(&["--key", "00", "--speed", "2"]).contains("--speed"));
        assert!(err(&["--key", "00", "stray"]).contains("stray"));
        assert!(err(&["--key", "00", "--sensor", "lidar"]).contains("lidar"));
        assert!(parse_args(cli::os_args(&["--help"])).is_ok_and(|a| a.is_none()));
    }
}
