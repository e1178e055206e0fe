//! `adap-rpf`: the Scout Mini person-following firmware. People tracks over UDP in, motion
//! commands over SocketCAN out; a 50 Hz I/O tick, a planning cycle started by each fresh
//! tracks datagram (at most 12.5 Hz) and released a fixed offset later, and the watchdog.
//! See `docs/firmware.md`.

use adap_rpf::control::{CanBus, Firmware, SimRobot};
use adap_rpf::drive::FrameQueue;
use adap_rpf::io::can::SocketCanBus;
use adap_rpf::io::clock::{wall_us, MonoClock};
use adap_rpf::io::config::{help_section, load_key, params_markdown, parse_level, FileConfig};
use adap_rpf::io::marks::FileMarkStore;
use adap_rpf::io::notify::Notifier;
use adap_rpf::io::plan_thread::ThreadPlanner;
use adap_rpf::io::udp::UdpTransport;
use adap_rpf::io::{logger, rt};
use adap_rpf::wire::{Key, Kind, MapMsg, MarkStore, Packet, ResumeMsg, TelemetryMsg, TrackMsg};
use adap_rpf::{Command, Millis, Planner};
use nix::sys::signal::{SigSet, Signal};
use nix::sys::signalfd::{SfdFlags, SignalFd};
use std::io::Read;
use std::process::ExitCode;

const HELP: &str = "\
adap-rpf: Adap-RPF person-following firmware for the AgileX Scout Mini

USAGE: adap-rpf [OPTIONS]

OPTIONS:
  -c, --config PATH      TOML configuration file (default: built-in defaults;
                         CONFIGURATION below)
      --can-iface IFACE  SocketCAN interface (overrides can.iface)
      --listen ADDR      UDP address for track/map datagrams (overrides wire.listen)
      --allow IP         accept datagrams from IP (repeatable; overrides wire.allow)
      --key-file PATH    pre-shared key, hex (overrides wire.key_file)
      --telemetry ADDR   send one telemetry datagram per planning cycle to ADDR
      --dry-run          no CAN: a simulated Scout Mini answers; commands are logged
      --rt               real-time set-up: mlockall, SCHED_FIFO, CPU affinity ([rt])
      --clear-errors     send one clear-error frame (0x441, all) at start-up
      --log-level LEVEL  error, warn, info, debug or trace (overrides log.level)
      --run-for SECS     stop after SECS seconds
      --check-config     validate the configuration and the key, then exit
      --print-config     print the effective configuration as TOML, then exit
      --print-params     print the parameter table (unit, default, paper value,
                         range, meaning) as Markdown, then exit
      --decode PATH      decode one datagram from PATH ('-' = stdin), print it as
                         JSON (MAC checked when a key is given), then exit
  -h, --help             this text
  -V, --version          version

EXIT STATUS: 0 stopped normally, 1 runtime error, 2 bad arguments or configuration,
             3 the robot runs refused (v1) firmware.
";

/// How long a failing UDP bind is retried at start-up, s.
const BIND_RETRY_S: i64 = 30;

#[derive(Default)]
struct Args {
    config: Option<String>,
    can_iface: Option<String>,
    listen: Option<String>,
    allow: Vec<String>,
    key_file: Option<String>,
    telemetry: Option<String>,
    dry_run: bool,
    rt: bool,
    clear_errors: bool,
    log_level: Option<String>,
    run_for: Option<f64>,
    check: bool,
    print: bool,
    decode: Option<String>,
}

fn parse_args() -> Result<Option<Args>, String> {
    use lexopt::prelude::*;
    let mut a = Args::default();
    let mut p = lexopt::Parser::from_env();
    let val = |p: &mut lexopt::Parser, name: &str| -> Result<String, String> {
        p.value()
            .map_err(|e| format!("{name}: {e}"))?
            .into_string()
            .map_err(|_| format!("{name}: not valid UTF-8"))
    };
    while let Some(arg) = p.next().map_err(|e| e.to_string())? {
        match arg {
            Short('h') | Long("help") => {
                print!("{HELP}\n{}", help_section());
                return Ok(None);
            }
            Long("print-params") => {
                print!("{}", params_markdown());
                return Ok(None);
            }
            Short('V') | Long("version") => {
                println!("adap-rpf {}", env!("CARGO_PKG_VERSION"));
                return Ok(None);
            }
            Short('c') | Long("config") => a.config = Some(val(&mut p, "--config")?),
            Long("can-iface") => a.can_iface = Some(val(&mut p, "--can-iface")?),
            Long("listen") => a.listen = Some(val(&mut p, "--listen")?),
            Long("allow") => a.allow.push(val(&mut p, "--allow")?),
            Long("key-file") => a.key_file = Some(val(&mut p, "--key-file")?),
            Long("telemetry") => a.telemetry = Some(val(&mut p, "--telemetry")?),
            Long("dry-run") => a.dry_run = true,
            Long("rt") => a.rt = true,
            Long("clear-errors") => a.clear_errors = true,
            Long("log-level") => a.log_level = Some(val(&mut p, "--log-level")?),
            Long("run-for") => {
                let s = val(&mut p, "--run-for")?;
                let v: f64 = s
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite() && *v > 0.0)
                    .ok_or_else(|| {
                        format!("--run-for {s:?}: expected a positive number of seconds")
                    })?;
                a.run_for = Some(v);
            }
            Long("check-config") => a.check = true,
            Long("print-config") => a.print = true,
            Long("decode") => a.decode = Some(val(&mut p, "--decode")?),
            _ => return Err(format!("{}; see --help", arg.unexpected())),
        }
    }
    Ok(Some(a))
}

fn set_fifo(prio: i32) -> Result<(), String> {
    let p = libc::sched_param {
        sched_priority: prio,
    };
    // SAFETY: a plain system call on the calling thread; `p` outlives the call.
    let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &p) };
    if r == 0 {
        Ok(())
    } else {
        Err(format!(
            "SCHED_FIFO priority {prio} refused: {} (needs root, CAP_SYS_NICE or LimitRTPRIO in the unit file)",
            std::io::Error::from_raw_os_error(r)
        ))
    }
}

/// `--decode`'s output: the packet header's fields, then the body's by kind.
#[derive(serde::Serialize)]
struct Decoded<'a> {
    seq: u64,
    timestamp_us: i64,
    /// `null` without a key.
    mac_ok: Option<bool>,
    #[serde(flatten)]
    body: DecodedBody<'a>,
}

/// The body of a decoded datagram, tagged `"kind"`.
#[derive(serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
enum DecodedBody<'a> {
    Tracks {
        robot: [f32; 3],
        target_id: Option<u32>,
        tracks: &'a [adap_rpf::wire::WireTrack],
    },
    Map {
        origin: [f32; 2],
        resolution: f32,
        occupied: u32,
        bits_hex: String,
    },
    Telemetry {
        cycle: u32,
        status: u8,
        released: [f32; 2],
        faults: u16,
        latched: u16,
        latency_us: u32,
    },
    Resume {
        operator: &'a str,
    },
}

/// Decodes one datagram from `path` (`-`: stdin) and prints it as one line of JSON; false
/// when a key was given and the MAC does not verify.
fn decode(path: &str, key: Option<&Key>) -> Result<bool, String> {
    let mut bytes = Vec::new();
    if path == "-" {
        std::io::stdin()
            .read_to_end(&mut bytes)
            .map_err(|e| format!("stdin: {e}"))?;
    } else {
        bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    }
    let p = Packet::new_checked(&bytes[..]).map_err(|e| format!("datagram: {e}"))?;
    let mac = key.map(|k| p.verify(k));
    let (tracks, resume);
    let body = match p.kind() {
        Kind::Tracks => {
            tracks = TrackMsg::parse(p.body()).map_err(|e| format!("tracks body: {e}"))?;
            let r = tracks.robot;
            DecodedBody::Tracks {
                robot: [r.x, r.y, r.theta],
                target_id: tracks.target_id,
                tracks: &tracks.tracks,
            }
        }
        Kind::Map => {
            let m = MapMsg::parse(p.body()).map_err(|e| format!("map body: {e}"))?;
            DecodedBody::Map {
                origin: [m.origin_x, m.origin_y],
                resolution: m.resolution,
                occupied: m.bits.iter().map(|b| b.count_ones()).sum(),
                bits_hex: m.bits.iter().map(|b| format!("{b:02x}")).collect(),
            }
        }
        Kind::Telemetry => {
            let m = TelemetryMsg::parse(p.body()).map_err(|e| format!("telemetry body: {e}"))?;
            DecodedBody::Telemetry {
                cycle: m.cycle,
                status: m.status,
                released: m.released,
                faults: m.faults,
                latched: m.latched,
                latency_us: m.latency_us,
            }
        }
        Kind::Resume => {
            resume = ResumeMsg::parse(p.body()).map_err(|e| format!("resume body: {e}"))?;
            DecodedBody::Resume {
                operator: resume.operator.as_str(),
            }
        }
    };
    let out = Decoded {
        seq: p.seq(),
        timestamp_us: p.timestamp_us(),
        mac_ok: mac,
        body,
    };
    let line = serde_json::to_string(&out).map_err(|e| format!("json: {e}"))?;
    println!("{line}");
    Ok(mac != Some(false))
}

fn main() -> ExitCode {
    let args = match parse_args() {
        Ok(Some(a)) => a,
        Ok(None) => return ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("adap-rpf: {e}");
            return ExitCode::from(2);
        }
    };
    let code = match run(args) {
        Ok(code) => code,
        Err(e) => {
            log::error!("{e}");
            logger::flush_for(std::time::Duration::from_millis(500));
            eprintln!("adap-rpf: {e}");
            ExitCode::from(2)
        }
    };
    // The writer thread may be stuck on a stalled stderr: wait a little, never forever.
    logger::flush_for(std::time::Duration::from_millis(500));
    code
}

fn run(a: Args) -> Result<ExitCode, String> {
    let mut cfg = match &a.config {
        Some(p) => FileConfig::load(p).map_err(|e| e.to_string())?,
        None => FileConfig::default(),
    };
    if let Some(v) = &a.can_iface {
        cfg.can.iface = v.clone();
    }
    if let Some(v) = &a.listen {
        cfg.wire.listen = v.clone();
    }
    if !a.allow.is_empty() {
        cfg.wire.allow = a.allow.clone();
    }
    if let Some(v) = &a.key_file {
        cfg.wire.key_file = v.clone();
    }
    if let Some(v) = &a.telemetry {
        cfg.telemetry.address = v.clone();
    }
    if let Some(v) = &a.log_level {
        if parse_level(v).is_none() {
            return Err(format!(
                "--log-level {v:?}: expected error, warn, info, debug or trace"
            ));
        }
        cfg.log.level = v.clone();
    }
    if a.clear_errors {
        cfg.drive.clear_errors_at_start = true;
    }
    if let Some(path) = &a.decode {
        let key = if a.key_file.is_some() || a.config.is_some() {
            Some(load_key(&cfg.wire.key_file).map_err(|e| e.to_string())?)
        } else {
            None
        };
        return match decode(path, key.as_ref()) {
            Ok(true) => Ok(ExitCode::SUCCESS),
            Ok(false) => Ok(ExitCode::from(1)),
            Err(e) => {
                eprintln!("adap-rpf: {e}");
                Ok(ExitCode::from(1))
            }
        };
    }
    if a.print {
        print!("{}", cfg.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    let v = cfg.validate().map_err(|e| e.to_string())?;
    let key = load_key(&cfg.wire.key_file).map_err(|e| e.to_string())?;
    let planner = Planner::new(cfg.planner).map_err(|e| format!("planner: {e}"))?;
    if a.check {
        println!("configuration OK");
        return Ok(ExitCode::SUCCESS);
    }
    logger::init(v.level);
    let mut params = v.params.clone();
    params.log_commands = a.dry_run;

    // Signals are read from a non-blocking signalfd; block them before any thread starts.
    let mut mask = SigSet::empty();
    mask.add(Signal::SIGINT);
    mask.add(Signal::SIGTERM);
    mask.thread_block()
        .map_err(|e| format!("cannot block signals: {e}"))?;
    let sigfd = SignalFd::with_flags(&mask, SfdFlags::SFD_NONBLOCK | SfdFlags::SFD_CLOEXEC)
        .map_err(|e| format!("signalfd: {e}"))?;

    let clock = MonoClock::new();
    let rtc = cfg.rt.clone();
    let use_rt = a.rt;
    let exec = ThreadPlanner::spawn(planner, clock, move || {
        if use_rt {
            if rtc.planner_cpu >= 0 {
                if let Err(e) = rt::pin_to_cpu(rtc.planner_cpu as usize) {
                    log::error!("rt: planner thread: {e}");
                }
            }
            if let Err(e) = set_fifo((rtc.priority - 1).max(1)) {
                log::error!("rt: planner thread: {e}");
            }
        }
    })
    .map_err(|e| format!("cannot start the planner thread: {e}"))?;
    if a.rt {
        if cfg.rt.lock_memory {
            rt::lock_memory().map_err(|e| format!("--rt: {e}"))?;
        }
        if cfg.rt.io_cpu >= 0 {
            rt::pin_to_cpu(cfg.rt.io_cpu as usize).map_err(|e| format!("--rt: {e}"))?;
        }
        set_fifo(cfg.rt.priority).map_err(|e| format!("--rt: {e}"))?;
        log::info!(
            "rt: memory locked, SCHED_FIFO {} on CPU {}",
            cfg.rt.priority,
            cfg.rt.io_cpu
        );
    }

    // The address may not exist yet at boot (network still coming up): retry for a while
    // rather than exit; the robot is not commanded meanwhile (it stays in standby).
    let udp = {
        let give_up = clock.now().add_micros(BIND_RETRY_S * 1_000_000);
        loop {
            match UdpTransport::bind(v.listen) {
                Ok(u) => break u,
                Err(e) if clock.now() < give_up => {
                    log::warn!("cannot bind UDP {}: {e}; retrying", v.listen);
                    if let Ok(Some(_)) = sigfd.read_signal() {
                        return Err("stopped by a signal while waiting to bind".into());
                    }
                    std::thread::sleep(std::time::Duration::from_millis(500));
                }
                Err(e) => {
                    return Err(format!(
                        "cannot bind UDP {} (tried for {BIND_RETRY_S} s): {e}",
                        v.listen
                    ))
                }
            }
        }
    };
    let listen = udp.local_addr().map_err(|e| e.to_string())?;
    let notifier = Notifier::from_env().unwrap_or_else(|e| {
        log::warn!("systemd: {e}");
        None
    });
    log::info!(
        "adap-rpf {} listening on {listen} (sources {:?}), {}, telemetry {}",
        env!("CARGO_PKG_VERSION"),
        v.allow.addrs(),
        if a.dry_run {
            "dry run (simulated robot)".to_string()
        } else {
            format!("CAN {}", cfg.can.iface)
        },
        params
            .telemetry
            .map(|t| t.to_string())
            .unwrap_or_else(|| "off".into())
    );
    let store = (!cfg.wire.replay_state_file.is_empty())
        .then(|| FileMarkStore::new(&cfg.wire.replay_state_file));
    let restored = match &store {
        Some(st) => {
            let m = st.load().map_err(|e| e.to_string())?;
            match &m {
                Some(m) => log::info!(
                    "wire: replay marks restored from {}: {:?}",
                    st.path().display(),
                    m.0.map(|k| k.map(|k| k.seq))
                ),
                None => log::warn!(
                    "wire: no replay marks in {} yet (first start)",
                    st.path().display()
                ),
            }
            m
        }
        None => {
            log::warn!("wire: replay_state_file is empty: a replay after a restart with the clock set back is not detected");
            None
        }
    };
    let start = clock.now().add_micros(20_000);
    let mut fw = Firmware::with_marks(params, key, v.allow.clone(), start, store, restored);
    if cfg.drive.clear_errors_at_start {
        let marker = adap_rpf::io::boot::runtime_dir().join("errors-cleared");
        match adap_rpf::io::boot::boot_id()
            .and_then(|b| adap_rpf::io::boot::first_this_boot(&marker, &b))
        {
            Ok(true) => log::warn!("drive: clearing robot errors once this boot (0x441)"),
            Ok(false) => {
                fw.driver_mut().cancel_clear_errors();
                log::warn!(
                    "drive: robot errors were already cleared this boot ({}): not again",
                    marker.display()
                );
            }
            Err(e) => {
                fw.driver_mut().cancel_clear_errors();
                log::error!("drive: not clearing robot errors: {e}");
            }
        }
    }
    let ctx = Ctx {
        clock,
        udp,
        exec,
        notifier,
        sigfd,
        run_for: a.run_for,
        stats_every: cfg.log.stats_every_ms,
    };
    let code = if a.dry_run {
        run_loop(fw, SimRobot::default(), ctx)
    } else {
        let mut can = SocketCanBus::new(&cfg.can.iface, cfg.can.reopen_ms);
        let _ = can.try_open(clock.now());
        run_loop(fw, can, ctx)
    };
    Ok(code)
}

struct Ctx {
    clock: MonoClock,
    udp: UdpTransport,
    exec: ThreadPlanner,
    notifier: Option<Notifier>,
    sigfd: SignalFd,
    run_for: Option<f64>,
    stats_every: Millis,
}

fn run_loop(mut fw: Firmware<Option<FileMarkStore>>, mut can: impl CanBus, mut c: Ctx) -> ExitCode {
    if let Some(n) = c.notifier.as_mut() {
        n.ready();
        log::info!(
            "systemd: READY sent, watchdog every {:?} µs",
            n.interval_us()
        );
    }
    let t_start = c.clock.now();
    let stop_at = c.run_for.map(|s| t_start.add_micros((s * 1e6) as i64));
    let stats_us = c.stats_every.as_micros();
    let mut next_stats = t_start.add_micros(stats_us);
    let mut code = ExitCode::SUCCESS;
    loop {
        // Sleep until the next I/O tick or release instant, waking early when a datagram
        // arrives (a cycle starts on fresh tracks at once), unless this period's datagram
        // budget is spent.
        let deadline = fw.next_deadline();
        if fw.wants_datagrams() {
            c.udp.wait_readable(&c.clock, deadline);
        } else {
            c.clock.sleep_until(deadline);
        }
        let now = c.clock.now();
        let ev = fw.tick(now, wall_us(), &mut can, &mut c.udp, &mut c.exec);
        if ev.is_none_or(|e| e.io_tick.is_none()) {
            continue;
        }
        if fw.refused() {
            log::error!(
                "stopping: the robot runs protocol-v1 firmware, which this firmware refuses"
            );
            code = ExitCode::from(3);
            break;
        }
        if let Some(n) = c.notifier.as_mut() {
            n.kick(now, fw.healthy());
        }
        if stats_us > 0 && now >= next_stats {
            next_stats = next_stats.add_micros(stats_us);
            let k = *fw.counters();
            let r = *fw.receiver().counters();
            log::info!(
                "stats: ticks {} wake-ups {} plans {} planned releases {} overruns {} skipped ticks {} late releases {} worst wake-up {} us; tracks {} maps {} resumes {} rejected {} mark writes {} (ahead {}); udp errors recv {} send {} poll {}; control {}; faults {:#06x} latched {:#06x}; log lines dropped {} rate-limited {}",
                k.ticks,
                k.wakeups,
                k.plans,
                k.planned_releases,
                fw.gate().overruns(),
                fw.scheduler().skipped(),
                k.late_releases,
                k.max_wake_late_us,
                r.tracks,
                r.maps,
                r.resumes,
                r.rejected(),
                r.mark_writes,
                r.mark_refreshes,
                c.udp.recv_errors,
                c.udp.send_errors,
                c.udp.poll_errors,
                fw.driver().state().name(),
                fw.watchdog().faults(),
                fw.watchdog().latched(),
                logger::counters().0,
                logger::counters().1
            );
        }
        if let Ok(Some(sig)) = c.sigfd.read_signal() {
            log::info!("signal {}: stopping", sig.ssi_signo);
            break;
        }
        if stop_at.is_some_and(|t| now >= t) {
            log::info!("--run-for elapsed: stopping");
            break;
        }
    }
    // Leave the robot at standstill: a few zero commands.
    if let Some(n) = c.notifier.as_mut() {
        n.stopping();
    }
    let mut q = FrameQueue::new();
    for _ in 0..5 {
        let now = c.clock.now();
        fw.driver_mut().tick(now, Command::ZERO, &mut q);
        for f in q.iter() {
            can.send(f);
        }
        c.clock.sleep_until(now.add_micros(20_000));
    }
    let marks = fw.receiver().marks();
    if fw.mark_store().is_some() && !fw.mark_store().save(&marks) {
        log::error!("wire: could not store the final replay marks");
    }
    log::info!(
        "stopped after {} ticks, {} planned releases, {} overruns",
        fw.counters().ticks,
        fw.counters().planned_releases,
        fw.gate().overruns()
    );
    code
}
