//! `rpf-telemetry`: records the firmware's telemetry stream and draws a run as SVG.
//!
//! ```text
//! rpf-telemetry record --listen 127.0.0.1:47801 --out run.rec [--duration SECS]
//! rpf-telemetry svg --in run.rec --key-file /etc/adap-rpf/key --out run.svg
//! rpf-telemetry stats --in run.rec --key-file /etc/adap-rpf/key
//! ```

use std::net::UdpSocket;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use track_sender::load_key;
use track_sender::svg::{append_record, read_recording, render};

const HELP: &str = "\
rpf-telemetry: record adap-rpf telemetry and draw a run

USAGE:
  rpf-telemetry record --listen ADDR --out FILE [--duration SECS]
  rpf-telemetry svg --in FILE --key-file PATH --out FILE.svg
  rpf-telemetry stats --in FILE --key-file PATH
";

fn run() -> Result<(), String> {
    use lexopt::prelude::*;
    let mut p = lexopt::Parser::from_env();
    let mut cmd = None;
    let (mut listen, mut out, mut input, mut key, mut dur) = (None, None, None, None, None);
    let s = track_sender::string_value;
    while let Some(a) = p.next().map_err(|e| e.to_string())? {
        match a {
            Short('h') | Long("help") => {
                print!("{HELP}");
                return Ok(());
            }
            Value(v) if cmd.is_none() => {
                cmd = Some(v.into_string().map_err(|_| "command: not UTF-8")?)
            }
            Long("listen") => listen = Some(s(&mut p)?),
            Long("out") => out = Some(s(&mut p)?),
            Long("in") => input = Some(s(&mut p)?),
            Long("key-file") => key = Some(load_key(&s(&mut p)?)?),
            Long("duration") => {
                let v = s(&mut p)?;
                dur = Some(
                    v.parse::<f64>()
                        .ok()
                        .filter(|d| d.is_finite() && *d > 0.0)
                        .ok_or(format!("--duration {v:?}: a positive number"))?,
                );
            }
            _ => return Err(format!("{}; see --help", a.unexpected())),
        }
    }
    match cmd.as_deref() {
        Some("record") => {
            let listen = listen.ok_or("record: --listen is required")?;
            let out = out.ok_or("record: --out is required")?;
            let sock = UdpSocket::bind(&listen).map_err(|e| format!("{listen}: {e}"))?;
            sock.set_read_timeout(Some(Duration::from_millis(100)))
                .map_err(|e| e.to_string())?;
            let start = Instant::now();
            let mut rec = Vec::new();
            let mut buf = [0u8; 2048];
            let mut n_msgs = 0usize;
            while dur.is_none_or(|d| start.elapsed().as_secs_f64() < d) {
                if let Ok((n, _)) = sock.recv_from(&mut buf) {
                    append_record(&mut rec, &buf[..n]);
                    n_msgs += 1;
                    if n_msgs % 50 == 0 {
                        std::fs::write(&out, &rec).map_err(|e| format!("{out}: {e}"))?;
                    }
                }
            }
            std::fs::write(&out, &rec).map_err(|e| format!("{out}: {e}"))?;
            eprintln!("rpf-telemetry: {n_msgs} datagrams recorded to {out}");
            Ok(())
        }
        Some("svg") => {
            let input = input.ok_or("svg: --in is required")?;
            let out = out.ok_or("svg: --out is required")?;
            let key = key.ok_or("svg: --key-file is required")?;
            let bytes = std::fs::read(&input).map_err(|e| format!("{input}: {e}"))?;
            let r = read_recording(&bytes, &key);
            if r.rejected > 0 || r.truncated {
                eprintln!(
                    "rpf-telemetry: {} records rejected{}",
                    r.rejected,
                    if r.truncated {
                        ", last record truncated"
                    } else {
                        ""
                    }
                );
            }
            std::fs::write(&out, render(&r.msgs)).map_err(|e| format!("{out}: {e}"))?;
            eprintln!("rpf-telemetry: {} cycles drawn to {out}", r.msgs.len());
            Ok(())
        }
        Some("stats") => {
            let input = input.ok_or("stats: --in is required")?;
            let key = key.ok_or("stats: --key-file is required")?;
            let bytes = std::fs::read(&input).map_err(|e| format!("{input}: {e}"))?;
            let r = read_recording(&bytes, &key);
            let mut c: Vec<u32> = r.msgs.iter().map(|m| m.compute_us).collect();
            c.sort_unstable();
            let pct = |q: f64| {
                c.get(((c.len() as f64 - 1.0) * q).round() as usize)
                    .copied()
                    .unwrap_or(0)
            };
            let wake = r.msgs.iter().map(|m| m.max_wake_late_us).max().unwrap_or(0);
            let following = r.msgs.iter().filter(|m| m.status == 0).count();
            println!(
                "cycles {} (following {following}), planner compute us: median {} p99 {} max {}; worst I/O wake-up lateness {wake} us; overruns {}; rejected datagrams {}",
                r.msgs.len(),
                pct(0.5),
                pct(0.99),
                pct(1.0),
                r.msgs.last().map(|m| m.overruns).unwrap_or(0),
                r.msgs.last().map(|m| m.rejected).unwrap_or(0)
            );
            Ok(())
        }
        Some(c) => Err(format!("unknown command {c:?}; see --help")),
        None => Err("a command is required (record or svg); see --help".into()),
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rpf-telemetry: {e}");
            ExitCode::from(2)
        }
    }
}
