//! Pure helpers of the safety-case HIL tests (latching, robot errors, feedback freshness,
//! replay across restarts, end-to-end latency) and of the timing test: configuration
//! variants, bus-trace questions, the latency matching and the release latency. No clock,
//! no sockets; unit-tested here.

use crate::codec;
use crate::rig::Seen;
use crate::telemetry::Tel;

/// `toml` with `line` (one `key = value`) added to the table `[section]`: inserted right
/// after the section header, or a new section appended when there is none. A key the
/// section already has is replaced (TOML refuses duplicate keys).
pub fn config_with(toml: &str, section: &str, line: &str) -> String {
    let header = format!("[{section}]");
    let key = line.split('=').next().unwrap_or("").trim();
    let mut out = Vec::new();
    let mut in_section = false;
    let mut done = false;
    for l in toml.lines() {
        let t = l.trim();
        if t.starts_with('[') {
            in_section = t == header;
            out.push(l.to_string());
            if in_section && !done {
                out.push(line.to_string());
                done = true;
            }
            continue;
        }
        let same_key = in_section
            && !key.is_empty()
            && t.split('=').next().map(str::trim) == Some(key)
            && t.contains('=');
        if !same_key {
            out.push(l.to_string());
        }
    }
    if !done {
        out.push(String::new());
        out.push(header);
        out.push(line.to_string());
    }
    let mut s = out.join("\n");
    s.push('\n');
    s
}

/// A 0x111 frame as seen on the bus: arrival (µs), linear and angular velocity.
pub type Cmd = (i64, f64, f64);

/// True for a zero motion command.
pub fn is_zero(c: &Cmd) -> bool {
    c.1 == 0.0 && c.2 == 0.0
}

/// The first zero command at or after `t`.
pub fn first_zero_after(cmds: &[Cmd], t: i64) -> Option<i64> {
    cmds.iter().find(|c| c.0 >= t && is_zero(c)).map(|c| c.0)
}

/// Commands in `[from, to)`: (how many, how many not zero).
pub fn zero_window(cmds: &[Cmd], from: i64, to: i64) -> (usize, usize) {
    let w: Vec<&Cmd> = cmds.iter().filter(|c| c.0 >= from && c.0 < to).collect();
    (w.len(), w.iter().filter(|c| !is_zero(c)).count())
}

/// The first non-zero command at or after `t`.
pub fn first_nonzero_after(cmds: &[Cmd], t: i64) -> Option<i64> {
    cmds.iter().find(|c| c.0 >= t && !is_zero(c)).map(|c| c.0)
}

/// The last `stats:` line of a firmware log: (tracks accepted, datagrams rejected).
pub fn stats_counts(log: &str) -> Option<(u64, u64)> {
    let l = log.lines().rev().find(|l| l.contains("stats:"))?;
    let after = |k: &str| -> Option<u64> {
        let i = l.find(k)? + k.len();
        l[i..]
            .trim_start()
            .split(|c: char| !c.is_ascii_digit())
            .next()?
            .parse()
            .ok()
    };
    Some((after(" tracks ")?, after(" rejected ")?))
}

/// One planning cycle's telemetry, as the latency matching needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleTel {
    /// Arrival of the telemetry datagram (µs, the driver's clock); it is sent in the tick
    /// of the release, right after the CAN frames.
    pub rx_us: i64,
    /// The released command (v, ω).
    pub released: [f64; 2],
    /// The firmware's own figure: the sender's timestamp of the newest tracks datagram the
    /// command was planned from → release, µs (0: none).
    pub latency_us: u32,
}

/// One cycle matched on the bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct E2e {
    /// The datagram's sender timestamp → its release frame on the bus, ms.
    pub stamp_to_bus_ms: f64,
    /// The firmware's `latency_us`, ms.
    pub firmware_ms: f64,
    /// (release frame − `latency_us`) − the datagram's timestamp, ms: how far the
    /// firmware's figure is from the bus (0 when it is exact; > 0 under-reported).
    pub disagreement_ms: f64,
}

/// Matches each cycle with a `latency_us` to its release frame and the datagram it was
/// planned from. The release frame is the latest 0x111 at most `window_us` before the
/// telemetry's arrival (and at most 2 ms after it) carrying the released value (±1.5 mm/s,
/// ±1.5 mrad/s); the datagram is the one whose timestamp (`stamps`, sorted, on the same
/// clock as the frames) is nearest to the release frame − `latency_us`, within 50 ms (the
/// datagrams come every 100 ms). Returns the matched cycles and the number not matched.
pub fn match_latency(
    stamps: &[i64],
    cmds: &[Cmd],
    tel: &[CycleTel],
    window_us: i64,
) -> (Vec<E2e>, usize) {
    let mut out = Vec::new();
    let mut unmatched = 0;
    for t in tel.iter().filter(|t| t.latency_us > 0) {
        let frame = cmds
            .iter()
            .filter(|c| c.0 <= t.rx_us + 2_000 && c.0 >= t.rx_us - window_us)
            .filter(|c| {
                (c.1 - t.released[0]).abs() < 0.0015 && (c.2 - t.released[1]).abs() < 0.0015
            })
            .max_by_key(|c| c.0);
        let Some(f) = frame else {
            unmatched += 1;
            continue;
        };
        let claimed = f.0 - t.latency_us as i64;
        let i = stamps.partition_point(|s| *s < claimed);
        let nearest = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| stamps.get(k).copied())
            .min_by_key(|s| (s - claimed).abs())
            .filter(|s| (s - claimed).abs() <= 50_000);
        let Some(s) = nearest else {
            unmatched += 1;
            continue;
        };
        out.push(E2e {
            stamp_to_bus_ms: (f.0 - s) as f64 * 1e-3,
            firmware_ms: t.latency_us as f64 * 1e-3,
            disagreement_ms: (claimed - s) as f64 * 1e-3,
        });
    }
    (out, unmatched)
}

/// The wall-clock shift that makes a recorded session look fresh when it is replayed
/// now: `wall_now_us` − the first recorded timestamp (µs; positive: the clock goes back).
pub fn clock_shift_us(wall_now_us: i64, first_recorded_ts_us: i64) -> i64 {
    wall_now_us - first_recorded_ts_us
}

/// Cycle start → the 0x111 frame that carries its released command, measured on the
/// bus. `tick_us` (the cycle's start: an I/O tick, or the arrival of its tracks) is on the
/// firmware's own clock (µs since its start), so first the clock offset is found: for each
/// cycle, the 0x111 closest to its telemetry datagram (sent right after the release), within
/// 60 ms, whose value equals the telemetry's `released`; the smallest (frame − tick)
/// is taken as a release exactly `release_offset_us` (the configured release offset) after
/// its tick. Then each cycle's release frame is the first 0x111 at or after its release
/// deadline on the monotonic clock (2 ms tolerance), its value checked; latency = frame
/// arrival − tick deadline. Returns (latencies ms, cycles whose release frame was not found
/// or carried another value).
pub fn release_latencies(fr: &[Seen], tel: &[Tel], release_offset_us: i64) -> (Vec<f64>, usize) {
    let released = |t: &Tel, f: &Seen| {
        let (tv, tw) = (t.msg.released[0] as f64, t.msg.released[1] as f64);
        codec::motion_command(&f.data[..f.len as usize])
            .is_some_and(|(v, w)| (v - tv).abs() < 0.0015 && (w - tw).abs() < 0.0015)
    };
    // fallback (overrun) cycles carry no tick of their own (status 255): not measured here
    let planned: Vec<&Tel> = tel.iter().filter(|t| t.msg.status != 255).collect();
    let base = planned
        .iter()
        .filter_map(|t| {
            fr.iter()
                .filter(|f| (f.t_us - t.rx_us).abs() <= 60_000 && released(t, f))
                .min_by_key(|f| (f.t_us - t.rx_us).abs())
                .map(|f| f.t_us - t.msg.tick_us)
        })
        .min();
    let Some(base) = base else {
        return (Vec::new(), planned.len());
    };
    let offset = base - release_offset_us; // firmware clock → CLOCK_MONOTONIC
    let mut lat = Vec::new();
    let mut unmatched = 0;
    for t in planned {
        let tick = t.msg.tick_us + offset;
        let due = tick + release_offset_us - 2_000;
        // the first 0x111 at or after the release deadline (two, when a late loop caught up)
        let hit = fr
            .iter()
            .skip_while(|f| f.t_us < due)
            .take(2)
            .find(|f| released(t, f));
        match hit {
            Some(f) => lat.push((f.t_us - tick) as f64 * 1e-3),
            None => unmatched += 1,
        }
    }
    (lat, unmatched)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_key_inserted_replaced_or_section_added() {
        let base = "# c\n[can]\niface = \"vcan0\"\n\n[wire]\nlisten = \"x\"\nmax_seq_jump = 5\n";
        let a = config_with(base, "wire", "replay_state_file = \"/tmp/m\"");
        assert_eq!(
            a,
            "# c\n[can]\niface = \"vcan0\"\n\n[wire]\nreplay_state_file = \"/tmp/m\"\nlisten = \"x\"\nmax_seq_jump = 5\n"
        );
        let b = config_with(base, "wire", "max_seq_jump = 7");
        assert!(b.contains("max_seq_jump = 7") && !b.contains("max_seq_jump = 5"));
        let c = config_with(base, "log", "stats_every_ms = 1000");
        assert!(c.ends_with("\n[log]\nstats_every_ms = 1000\n"), "{c}");
        // a key of the same name in another section stays
        let d = config_with("[a]\nk = 1\n[b]\nk = 2\n", "b", "k = 3");
        assert_eq!(d, "[a]\nk = 1\n[b]\nk = 3\n");
    }

    #[test]
    fn command_windows() {
        let c: Vec<Cmd> = vec![
            (0, 0.5, 0.0),
            (20, 0.0, 0.0),
            (40, 0.0, 0.1),
            (60, 0.0, 0.0),
        ];
        assert_eq!(first_zero_after(&c, 0), Some(20));
        assert_eq!(first_zero_after(&c, 41), Some(60));
        assert_eq!(first_zero_after(&c, 61), None);
        assert_eq!(zero_window(&c, 10, 60), (2, 1));
        assert_eq!(zero_window(&c, 10, 40), (1, 0));
        assert_eq!(first_nonzero_after(&c, 1), Some(40));
    }

    #[test]
    fn stats_line() {
        let log = "x\n[info] stats: ticks 50 plans 10 planned releases 9 overruns 0 skipped ticks 0 worst wake-up 300 us; tracks 12 maps 0 rejected 34; control in control; faults 0x0000\nstats: garbage\n";
        assert_eq!(stats_counts(log), None);
        let log = &log[..log.len() - "stats: garbage\n".len()];
        assert_eq!(stats_counts(log), Some((12, 34)));
        assert_eq!(stats_counts("nothing"), None);
    }

    #[test]
    fn latency_matching() {
        // datagrams stamped every 100 ms from t = 1000 µs; each command released 25 ms
        // after its stamp (latency 25 ms); telemetry 1 ms after the frame
        let stamps: Vec<i64> = (0..5).map(|i| 1_000 + i * 100_000).collect();
        let mut cmds = Vec::new();
        let mut tel = Vec::new();
        for (i, s) in stamps.iter().enumerate() {
            let v = 0.1 * (i + 1) as f64;
            let f = s + 25_000;
            // the frame before carries the previous value, the next one repeats this one
            cmds.push((f - 20_000, v - 0.1, 0.0));
            cmds.push((f, v, 0.0));
            cmds.push((f + 20_000, v, 0.0));
            tel.push(CycleTel {
                rx_us: f + 1_000,
                released: [v, 0.0],
                latency_us: 25_000,
            });
        }
        // a fallback cycle (no latency) and a cycle whose value never reached the bus
        tel.push(CycleTel {
            rx_us: 300_000,
            released: [0.0, 0.0],
            latency_us: 0,
        });
        tel.push(CycleTel {
            rx_us: 300_000,
            released: [9.0, 0.0],
            latency_us: 20_000,
        });
        let (m, un) = match_latency(&stamps, &cmds, &tel, 30_000);
        assert_eq!((m.len(), un), (5, 1));
        for e in &m {
            assert!((e.stamp_to_bus_ms - 25.0).abs() < 1e-9, "{e:?}");
            assert!(e.disagreement_ms.abs() < 1e-9);
            assert!((e.firmware_ms - 25.0).abs() < 1e-9);
        }
        // an under-reported latency shows as a positive disagreement, an over-reported one
        // as a negative; beyond 50 ms from any datagram: not matched
        let with = |l: u32| {
            let t: Vec<CycleTel> = tel[1..2]
                .iter()
                .map(|t| CycleTel {
                    latency_us: l,
                    ..*t
                })
                .collect();
            match_latency(&stamps, &cmds, &t, 30_000)
        };
        assert!((with(5_000).0[0].disagreement_ms - 20.0).abs() < 1e-9);
        assert!((with(40_000).0[0].disagreement_ms + 15.0).abs() < 1e-9);
        // the first datagram released 25 ms after its stamp, claimed 90 ms: 65 ms before it
        let early: Vec<CycleTel> = tel[..1]
            .iter()
            .map(|t| CycleTel {
                latency_us: 90_000,
                ..*t
            })
            .collect();
        assert_eq!(match_latency(&stamps, &cmds, &early, 30_000).1, 1);
        assert_eq!(match_latency(&[], &cmds, &tel[..1], 30_000).1, 1);
    }

    #[test]
    fn clock_shift_is_now_minus_the_first_timestamp() {
        assert_eq!(clock_shift_us(5_000, 2_000), 3_000);
    }

    /// A 0x111 frame carrying (v, 0) seen at `t_us`.
    fn motion_frame(t_us: i64, v: f32) -> Seen {
        use adap_rpf::drive::frame::{MotionCommand, VelocityLimits};
        let lim = VelocityLimits {
            v_min: -3.0,
            v_max: 3.0,
            omega_max: 2.5,
        };
        let f = MotionCommand::from_command(adap_rpf::types::Command::new(v, 0.0), &lim).emit();
        Seen {
            t_us,
            id: 0x111,
            len: 8,
            data: f.data,
        }
    }

    #[test]
    fn release_latency_on_the_bus() {
        // planning ticks every 100 ms on a firmware clock 3 s behind CLOCK_MONOTONIC; each
        // cycle's command released 20 ms after its tick, the 0x111 stream every 20 ms
        // (1.5 ms after the release grid), telemetry 2 ms after the release
        const OFF: i64 = 3_000_000;
        let tick = |k: i64| 5_000_000 + k * 100_000;
        let v = |k: i64| 0.1 * (k + 1) as f32;
        let mut fr = Vec::new();
        for k in 0..8 {
            for j in 0..5 {
                let t = tick(k) + 1_500 + j * 20_000;
                // cycle 3: its first release frame lost on the bus; cycle 5: never released
                // (the previous command goes on)
                if k == 3 && j == 1 {
                    continue;
                }
                let released = if j == 0 || k == 5 { v(k - 1) } else { v(k) };
                fr.push(motion_frame(t, released));
            }
        }
        let tel: Vec<Tel> = (0..8)
            .map(|k| Tel {
                rx_us: tick(k) + 22_000,
                seq: k as u64,
                msg: adap_rpf::wire::TelemetryMsg {
                    tick_us: tick(k) - OFF,
                    released: [v(k), 0.0],
                    // cycle 7 fell back (overrun): not measured
                    status: if k == 7 { 255 } else { 0 },
                    ..Default::default()
                },
            })
            .collect();
        let (lat, unmatched) = release_latencies(&fr, &tel, 20_000);
        // the earliest release defines the clock offset: every on-time release measures
        // exactly the offset; cycle 3's came one frame (20 ms) later
        let lat: Vec<f64> = lat.iter().map(|l| (l * 1e3).round() / 1e3).collect();
        assert_eq!(lat, [20.0, 20.0, 20.0, 40.0, 20.0, 20.0]);
        assert_eq!(unmatched, 1);
        assert_eq!(release_latencies(&[], &tel, 20_000), (vec![], 7));
        assert_eq!(release_latencies(&fr, &[], 20_000), (vec![], 0));
    }
}
