//! The firmware binary (`adap-rpf`) as the process tests see it: a scratch folder with the
//! key installed, free loopback ports, the `--dry-run` child, and [`Firmware`], a running
//! binary read through its statistics lines, drop reasons and telemetry.

use adap_rpf::wire::{Key, Kind, Packet, TelemetryMsg};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Wall clock, µs since the Unix epoch (the senders' timestamps).
pub fn wall_us() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64
}

/// Writes a key file as it must be installed: readable by its owner only.
pub fn write_key(path: &std::path::Path, hex: &str) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::write(path, format!("{hex}\n")).unwrap();
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600)).unwrap();
}

/// A fresh folder for test `name` of this process with the key `hex` installed in it:
/// (folder, key file).
pub fn scratch(name: &str, hex: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("adap-rpf-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let key_file = dir.join("key");
    write_key(&key_file, hex);
    (dir, key_file)
}

/// A loopback UDP port free a moment ago.
pub fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A loopback socket for the firmware's telemetry, reads timing out after `timeout`.
pub fn telemetry_socket(timeout: Duration) -> UdpSocket {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(timeout)).unwrap();
    s
}

/// Starts `adap-rpf` with `args`, stdout discarded, stderr to `stderr`.
pub fn spawn_firmware(args: &[&str], stderr: Stdio) -> Child {
    Command::new(env!("CARGO_BIN_EXE_adap-rpf"))
        .args(args)
        // stderr goes to the test, not the journal: lines keep their timestamps.
        .env_remove("JOURNAL_STREAM")
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("spawn adap-rpf")
}

/// Waits for `child` to exit, then reads what it wrote to its piped stderr: (exit status,
/// log).
pub fn wait_with_log(child: &mut Child) -> (std::process::ExitStatus, String) {
    let status = child.wait().unwrap();
    let mut log = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut log).unwrap();
    (status, log)
}

/// Received-datagram counters from one statistics line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub ticks: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub skipped: u64,
}

fn num_after(line: &str, word: &str) -> Option<u64> {
    let i = line.find(word)? + word.len();
    line[i..]
        .trim_start()
        .split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

pub fn parse_stats(line: &str) -> Option<Stats> {
    if !line.contains("stats: ") {
        return None;
    }
    Some(Stats {
        ticks: num_after(line, "stats: ticks")?,
        accepted: num_after(line, " tracks")? + num_after(line, " maps")?,
        rejected: num_after(line, " rejected")?,
        skipped: num_after(line, "skipped ticks")?,
    })
}

/// The running binary, read through its statistics lines and its telemetry.
pub struct Firmware {
    child: Child,
    lines: Receiver<String>,
    pub port: u16,
    pub telemetry: Arc<Mutex<Vec<(Instant, TelemetryMsg)>>>,
    stop: Arc<AtomicBool>,
    dir: std::path::PathBuf,
    pub last: Stats,
    /// When `last` was read.
    pub last_at: Instant,
    log: Vec<String>,
}

impl Firmware {
    /// Starts `adap-rpf --config … --dry-run --run-for run_for_s` with `args`: key `key_hex`,
    /// tracks on a free loopback port from 127.0.0.1 only, `wire_extra` added to `[wire]`,
    /// telemetry received and kept, a statistics line every second. Returns once the first
    /// statistics line is out.
    pub fn start(
        name: &str,
        key_hex: &str,
        run_for_s: u32,
        wire_extra: &str,
        args: &[&str],
    ) -> Firmware {
        let (dir, key_file) = scratch(name, key_hex);
        let port = free_port();
        let telem = telemetry_socket(Duration::from_millis(50));
        let config = dir.join("adap-rpf.toml");
        std::fs::write(
            &config,
            format!(
                "[wire]\nlisten = \"127.0.0.1:{port}\"\nallow = [\"127.0.0.1\"]\nkey_file = {:?}\n{wire_extra}\n\
                 [telemetry]\naddress = \"{}\"\n\n[log]\nlevel = \"info\"\nstats_every_ms = 1000\n",
                key_file.to_str().unwrap(),
                telem.local_addr().unwrap()
            ),
        )
        .unwrap();
        let mut run = vec![
            "--config",
            config.to_str().unwrap(),
            "--dry-run",
            "--run-for",
        ];
        let run_for = run_for_s.to_string();
        run.push(&run_for);
        run.extend_from_slice(args);
        let mut child = spawn_firmware(&run, Stdio::piped());
        let (tx, lines) = channel();
        let err = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines() {
                let Ok(l) = l else { break };
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let telemetry = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        {
            let k = Key::from_hex(key_hex).unwrap();
            let (telemetry, stop) = (telemetry.clone(), stop.clone());
            std::thread::spawn(move || {
                let mut b = [0u8; 4096];
                while !stop.load(Ordering::Relaxed) {
                    let Ok((n, _)) = telem.recv_from(&mut b) else {
                        continue;
                    };
                    let Ok(p) = Packet::new_checked(&b[..n]) else {
                        continue;
                    };
                    if p.kind() == Kind::Telemetry && p.verify(&k) {
                        if let Ok(m) = TelemetryMsg::parse(p.body()) {
                            telemetry.lock().unwrap().push((Instant::now(), m));
                        }
                    }
                }
            });
        }
        let mut fw = Firmware {
            child,
            lines,
            port,
            telemetry,
            stop,
            dir,
            last: Stats::default(),
            last_at: Instant::now(),
            log: Vec::new(),
        };
        // Ready once the first statistics line is out.
        fw.last = fw.next_stats(Duration::from_secs(10));
        fw
    }

    pub fn to(&self) -> String {
        format!("127.0.0.1:{}", self.port)
    }

    /// The next statistics line (panics after `timeout`); drop lines seen on the way are
    /// returned through `self.log`.
    pub fn next_stats(&mut self, timeout: Duration) -> Stats {
        let until = Instant::now() + timeout;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            let l = self.lines.recv_timeout(left).unwrap_or_else(|_| {
                panic!(
                    "no statistics line within {timeout:?}; log:\n{}",
                    self.log.join("\n")
                )
            });
            let s = parse_stats(&l);
            self.log.push(l);
            if let Some(s) = s {
                self.last_at = Instant::now();
                return s;
            }
        }
    }

    /// Waits until `n` more datagrams than at the last statistics line have been handled
    /// (accepted or rejected) or dropped by the kernel (socket buffer full, counted from
    /// `kernel_drops0`); returns (accepted, rejected, kernel drops, drop reasons).
    pub fn handled(
        &mut self,
        n: u64,
        kernel_drops0: u64,
    ) -> (u64, u64, u64, BTreeMap<String, u64>) {
        let start = self.log.len();
        let before = self.last;
        let until = Instant::now() + Duration::from_secs(10);
        loop {
            let s = self.next_stats(Duration::from_secs(5));
            self.last = s;
            let done = (s.accepted + s.rejected) - (before.accepted + before.rejected);
            let kdrops = self.kernel_drops() - kernel_drops0;
            if done + kdrops >= n || Instant::now() > until {
                let mut reasons = BTreeMap::new();
                for l in &self.log[start..] {
                    if let Some(i) = l.find("dropped datagram from ") {
                        let r = l[i..].split_once(": ").map(|x| x.1).unwrap_or("?");
                        *reasons.entry(r.to_string()).or_default() += 1;
                    }
                }
                return (
                    s.accepted - before.accepted,
                    s.rejected - before.rejected,
                    kdrops,
                    reasons,
                );
            }
        }
    }

    pub fn rss_kb(&self) -> u64 {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).unwrap();
        let l = s.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
        l.split_whitespace().nth(1).unwrap().parse().unwrap()
    }

    /// Kernel drops on the firmware's socket (/proc/net/udp, last column).
    pub fn kernel_drops(&self) -> u64 {
        let hex = format!(":{:04X} ", self.port);
        let t = std::fs::read_to_string("/proc/net/udp").unwrap();
        t.lines()
            .find(|l| {
                l.split_whitespace()
                    .nth(1)
                    .is_some_and(|a| a.ends_with(hex.trim()))
            })
            .and_then(|l| l.split_whitespace().last()?.parse().ok())
            .unwrap_or(0)
    }

    pub fn finish(mut self) -> String {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.stop.store(true, Ordering::Relaxed);
        while let Ok(l) = self.lines.recv_timeout(Duration::from_millis(200)) {
            self.log.push(l);
        }
        let _ = std::fs::remove_dir_all(&self.dir);
        self.log.join("\n")
    }
}

/// The `k`-th message of a 10 Hz track stream: the target (id 3) walks away along x at
/// 0.5 m/s from 2 m ahead, a bystander (id 4) stands at (3, 2).
pub fn walking_target(k: u32) -> adap_rpf::wire::TrackMsg {
    use adap_rpf::wire::{TrackMsg, WireTrack};
    let t = k as f32 * 0.1;
    let mut m = TrackMsg::new(adap_rpf::Pose2::default(), Some(3));
    m.tracks
        .push(WireTrack::new(3, 2.0 + 0.5 * t, 0.0))
        .unwrap();
    m.tracks.push(WireTrack::new(4, 3.0, 2.0)).unwrap();
    m
}
