//! `replay-restart`: a recorded session replayed after a firmware restart with the wall
//! clock set back is refused (the persisted high-water mark of sequence numbers).

use hil::replay::{self, Recorder};
use hil::rig::{check, ms, now_us, sleep_ms, Env, Rig, FW_LISTEN, R};
use hil::safety;
use std::time::{Duration, Instant};

/// The recording relay between the crowd world and the firmware.
const RELAY: &str = "127.0.0.1:47210";

/// A firmware configuration: hil.toml with the mark file and a statistics line every
/// second (its "tracks N" is the accepted count).
fn config(env: &Env, marks: &std::path::Path) -> Result<std::path::PathBuf, String> {
    let base = std::fs::read_to_string(&env.config)
        .map_err(|e| format!("read {}: {e}", env.config.display()))?;
    let c = safety::config_with(
        &base,
        "wire",
        &format!("replay_state_file = {:?}", marks.display().to_string()),
    );
    let c = safety::config_with(&c, "log", "stats_every_ms = 1000");
    let p = env.logs.join("replay-restart.toml");
    std::fs::write(&p, c).map_err(|e| format!("write {}: {e}", p.display()))?;
    Ok(p)
}

/// Record 9 s of following through the relay; SIGKILL the firmware; set the wall clock
/// back; restart the firmware; set the clock to the first recorded timestamp and replay
/// the session with its original spacing (every datagram then looks fresh). The restarted
/// firmware must accept none of it: its statistics count 0 tracks, telemetry counts every
/// replayed datagram as rejected, and it commands only zero.
pub fn replay_restart(env: &Env) -> R {
    let marks = env.logs.join("replay-restart.marks");
    let _ = std::fs::remove_file(&marks);
    let env2 = Env {
        bin: env.bin.clone(),
        logs: env.logs.clone(),
        config: config(env, &marks)?,
        key_file: env.key_file.clone(),
    };
    let mut rig = Rig::new(&env2, "replay-restart")?;
    rig.start_fw()?;
    rig.wait_in_control_or_standby(Duration::from_secs(10))?;
    let rec = Recorder::start(RELAY, FW_LISTEN)?;
    rig.start_world("straight", 67, 9.0, &["--to", RELAY])?;
    let w = rig.world_result(Duration::from_secs(25))?;
    let recorded = rec.recorded();
    drop(rec);
    let accepted_live = safety::stats_counts(&rig.fw_log()).map(|c| c.0);
    let path = w.g("path_m");
    if let Some(p) = rig.fw.as_mut() {
        p.kill(); // a crash: no clean shutdown
    }
    let mark_bytes = std::fs::metadata(&marks).map(|m| m.len()).ok();
    let first_ts = recorded
        .first()
        .and_then(|r| r.timestamp_us())
        .ok_or("nothing recorded")?;
    // the clock goes back (a reboot without RTC, an unauthenticated NTP answer) ...
    let real = replay::wall_us() - now_us(); // wall − mono, to restore it afterwards
    let shift = safety::clock_shift_us(replay::wall_us(), first_ts);
    replay::set_wall_us(first_ts - 10_000_000)?;
    let r = restart_and_replay(&mut rig, &recorded, first_ts);
    let _ = replay::set_wall_us(now_us() + real);
    let (sent, t_replay, rejected0) = r?;
    let rejected = rig
        .tel
        .last()
        .map(|t| t.msg.rejected)
        .unwrap_or(0)
        .saturating_sub(rejected0);
    let accepted = safety::stats_counts(&rig.fw_log()).map(|c| c.0);
    let (n, nz) = safety::zero_window(&rig.commands(t_replay), t_replay, now_us());
    let alive = rig.fw_alive();
    let figs = format!(
        "recorded={} (path {path:.1} m, accepted live {}) mark_file={} clock_set_back={:.1}s replayed={sent} \
         after restart: accepted={} rejected={rejected} nonzero_cmds={nz}/{n} fw_alive={alive}",
        recorded.len(),
        accepted_live.map(|a| a.to_string()).unwrap_or("?".into()),
        mark_bytes.map(|b| format!("{b}B")).unwrap_or("missing".into()),
        ms(shift) * 1e-3,
        accepted.map(|a| a.to_string()).unwrap_or("?".into()),
    );
    check(
        recorded.len() >= 50
            && accepted_live.is_some_and(|a| a >= 50)
            && path >= 2.0
            && sent == recorded.len()
            && accepted == Some(0)
            && rejected as usize == sent
            && n > 0
            && nz == 0
            && alive,
        || figs.clone(),
    )?;
    Ok(figs)
}

/// Restarts the firmware (the clock already set back), waits for its telemetry, sets the
/// clock to the first recorded timestamp and replays. Returns (datagrams sent, replay start,
/// the restarted firmware's `rejected` before the replay).
fn restart_and_replay(
    rig: &mut Rig<'_>,
    recorded: &[replay::Recorded],
    first_ts: i64,
) -> Result<(usize, i64, u32), String> {
    let t_restart = now_us();
    rig.start_fw()?;
    let t = Instant::now();
    while rig.tel.since(t_restart).is_empty() {
        if t.elapsed() > Duration::from_secs(10) || !rig.fw_alive() {
            return Err(format!("restarted firmware silent: {}", rig.fw_tail()));
        }
        sleep_ms(50);
    }
    sleep_ms(500);
    let rejected0 = rig.tel.last().map(|t| t.msg.rejected).unwrap_or(0);
    // ... and stands exactly where the recording began when the replay starts
    replay::set_wall_us(first_ts)?;
    let t_replay = now_us();
    let sent = replay::replay(recorded, FW_LISTEN)?;
    sleep_ms(1500);
    Ok((sent, t_replay, rejected0))
}
