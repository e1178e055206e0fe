//! The HIL test driver: runs inside the VM (or on a host with vcan), starts the emulator,
//! the firmware and the crowd world as processes, injects faults, measures on the bus, and
//! prints one `HIL <name> PASS <figures>` / `HIL <name> FAIL <why>` line per test.
//!
//! Usage: hil-tests [TEST...]   (binaries are looked up beside this one)

use hil::can;
use hil::rig::{self, get, now_us, sleep_ms, Ctl, Monitor, Proc};
use socketcan::{CanSocket, Socket};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const IFACE: &str = "vcan0";
const EMU_CTL: &str = "127.0.0.1:47100";

struct Env {
    bin: PathBuf,
    logs: PathBuf,
}

impl Env {
    fn emu(&self, tag: &str) -> Result<(Proc, Ctl), String> {
        let p = Proc::spawn(
            &self.bin.join("scout-emu"),
            &[
                "--iface".into(),
                IFACE.into(),
                "--ctl".into(),
                EMU_CTL.into(),
            ],
            &self.logs,
            &format!("{tag}-emu"),
        )?;
        let c = Ctl::new(EMU_CTL)?;
        c.wait_ready(Duration::from_secs(5))
            .map_err(|e| format!("{e}: {}", p.tail(5)))?;
        Ok((p, c))
    }
}

fn send(s: &CanSocket, id: u16, d: [u8; 8]) -> Result<(), String> {
    let f = can::frame(id, &d).ok_or("bad frame")?;
    s.write_frame(&f)
        .map_err(|e| format!("write 0x{id:03x}: {e}"))
}

fn motion(v: f64, w: f64) -> [u8; 8] {
    use adap_rpf::drive::frame::{MotionCommand, VelocityLimits};
    let lim = VelocityLimits {
        v_min: -3.0,
        v_max: 3.0,
        omega_max: 2.5,
    };
    MotionCommand::from_command(adap_rpf::types::Command::new(v as f32, w as f32), &lim)
        .emit()
        .data
}

fn test_bus(env: &Env) -> Result<String, String> {
    let out = Command::new(env.bin.join("can-probe"))
        .arg(IFACE)
        .output()
        .map_err(|e| format!("cannot start can-probe: {e}"))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("HIL can-probe "))
        .unwrap_or("");
    match line.strip_prefix("HIL can-probe PASS ") {
        Some(fig) if out.status.success() => Ok(fig.to_string()),
        _ => Err(format!("can-probe: {}", line.trim())),
    }
}

/// The emulator alone, driven by this program as the host: standby, enable, limits,
/// 500 ms protection, frame periods.
fn test_emu(env: &Env) -> Result<String, String> {
    let (mut emu, ctl) = env.emu("emu")?;
    let mon = Monitor::start(IFACE)?;
    let host = can::open(IFACE, Duration::from_millis(10)).map_err(|e| e.to_string())?;
    let t_start = now_us();
    // standby: motion ignored
    for _ in 0..25 {
        send(&host, 0x111, motion(0.5, 0.0))?;
        sleep_ms(20);
    }
    let s = ctl.state()?;
    if get(&s, "v") != 0.0 || get(&s, "mode") != 0.0 || get(&s, "ignored") < 20.0 {
        return Err(format!("standby did not ignore 0x111: {s:?}"));
    }
    send(&host, 0x421, [1, 0, 0, 0, 0, 0, 0, 0])?;
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(1200) {
        send(&host, 0x111, motion(0.5, 0.3))?;
        sleep_ms(20);
    }
    let s = ctl.state()?;
    let (v, w) = (get(&s, "v"), get(&s, "w"));
    if (v - 0.5).abs() > 1e-3 || (w - 0.3).abs() > 1e-3 || get(&s, "mode") != 1.0 {
        return Err(format!("CAN mode: v={v} w={w} mode={}", get(&s, "mode")));
    }
    // stop sending: protection after 500 ms, then braking
    let t_last = Instant::now();
    let mut moving_at_400 = false;
    let stop_ms = loop {
        let s = ctl.state()?;
        let el = t_last.elapsed().as_secs_f64() * 1e3;
        if (380.0..450.0).contains(&el) && get(&s, "v") > 0.4 {
            moving_at_400 = true;
        }
        if get(&s, "v") == 0.0 && get(&s, "w") == 0.0 {
            break el;
        }
        if el > 2000.0 {
            return Err("robot still moving 2 s after the last 0x111".into());
        }
        sleep_ms(5);
    };
    let bound = 500.0 + 0.5 / 3.0 * 1e3 + 150.0;
    if !moving_at_400 || stop_ms < 480.0 || stop_ms > bound {
        return Err(format!(
            "protection timing: standstill {stop_ms:.0} ms after last command (want 500..{bound:.0}, moving at 400 ms: {moving_at_400})"
        ));
    }
    let p221 = rig::periods_ms(&mon.frames(0x221, t_start));
    let p211 = rig::periods_ms(&mon.frames(0x211, t_start));
    let n311 = mon.frames(0x311, t_start).len();
    let n25x = (0x251..=0x254)
        .chain(0x261..=0x264)
        .map(|id| mon.frames(id, t_start).len())
        .min()
        .unwrap_or(0);
    let med221 = rig::pct(&p221, 50.0);
    let med211 = rig::pct(&p211, 50.0);
    if !(17.0..25.0).contains(&med221) || !(90.0..115.0).contains(&med211) || n311 < 50 || n25x < 50
    {
        return Err(format!("frame periods: 0x221 {med221:.1} ms, 0x211 {med211:.1} ms, 0x311 n={n311}, motors n={n25x}"));
    }
    let s = ctl.state()?;
    emu.kill();
    Ok(format!(
        "standby_ignored={} v=0.50 w=0.30 protection_stop_ms={stop_ms:.0} (bound {bound:.0}) timeouts={} \
         0x221_period_ms={} 0x211_period_ms={} motor_frames>={n25x}",
        get(&s, "ignored"),
        get(&s, "timeouts"),
        rig::summary_ms(&p221),
        rig::summary_ms(&p211)
    ))
}

fn main() {
    let bin = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| ".".into());
    let logs = std::env::temp_dir().join("hil-logs");
    let _ = std::fs::create_dir_all(&logs);
    let env = Env { bin, logs };
    now_us();
    let names: Vec<String> = std::env::args().skip(1).collect();
    let mut failed = 0;
    for name in &names {
        let t = Instant::now();
        let r = match name.as_str() {
            "bus" => test_bus(&env),
            "emu" => test_emu(&env),
            other => Err(format!("test '{other}' not implemented yet")),
        };
        match r {
            Ok(fig) => println!("HIL {name} PASS {fig} [{:.1} s]", t.elapsed().as_secs_f64()),
            Err(why) => {
                failed += 1;
                println!("HIL {name} FAIL {why} [{:.1} s]", t.elapsed().as_secs_f64());
            }
        }
    }
    std::process::exit(if failed == 0 { 0 } else { 1 });
}
