//! `feedback-partial` and `spoofed-v1`: what the firmware makes of partial or foreign
//! feedback on the bus.

use super::must_be_moving;
use hil::codec;
use hil::rig::{check, following, get, ms, now_us, sleep_ms, Env, Rig, R};
use hil::safety;
use std::time::Duration;

/// The firmware's `watchdog.feedback_timeout_ms` (deployed default, hil.toml keeps it).
const FEEDBACK_TIMEOUT_MS: f64 = 200.0;
/// Its `stop_decel_v` (m/s²): the "no CAN feedback" reaction stops at this rate.
const STOP_DECEL: f64 = 2.0;
/// One I/O tick plus the emulated VM's scheduling slack.
const SLACK_MS: f64 = 20.0 + 150.0;

/// Withholds one frame kind (`mute 211|221`) for 3 s while the others continue: the
/// first zero 0x111 within `feedback_timeout_ms` + v/`stop_decel_v` + slack of the last
/// frame of that kind, only zero after it while it lasts; then the frame comes back and
/// the robot moves again (by itself, or after a resume if the firmware latched it).
fn mute_phase(rig: &Rig<'_>, which: &str, id: u16) -> Result<(String, bool), String> {
    let v0 = must_be_moving(rig)?;
    let t_mute = now_us();
    rig.ctl.cmd(&format!("mute {which} on"))?;
    sleep_ms(3000);
    let t_end = now_us();
    rig.ctl.cmd(&format!("mute {which} off"))?;
    let last = rig
        .mon
        .frames(id, t_mute - 500_000)
        .iter()
        .map(|f| f.t_us)
        .filter(|t| *t < t_end)
        .max()
        .ok_or(format!("no 0x{id:03x} before the mute"))?;
    // the other feedback kept coming
    let other = if id == 0x211 { 0x221 } else { 0x211 };
    let others = rig
        .mon
        .frames(other, last)
        .iter()
        .filter(|f| f.t_us < t_end)
        .count();
    let leaked = rig
        .mon
        .frames(id, last + 1)
        .iter()
        .filter(|f| f.t_us < t_end)
        .count();
    let cmds = rig.commands(last);
    let zero = safety::first_zero_after(&cmds, last);
    let zero_ms = zero.map(|z| ms(z - last));
    let (n, nz) = zero
        .map(|z| safety::zero_window(&cmds, z, t_end))
        .unwrap_or((0, 0));
    let bound = FEEDBACK_TIMEOUT_MS + v0 / STOP_DECEL * 1e3 + SLACK_MS;
    let mut back = rig
        .wait_moving(Duration::from_secs(3))
        .map(|t| (t, "itself"));
    if back.is_none() {
        let t = now_us();
        rig.resume(&format!("hil-feedback-{which}"))?;
        back = rig
            .wait_moving(Duration::from_secs(5))
            .map(|m| (m.max(t), "resume"));
    }
    let figs = format!(
        "0x{id:03x} withheld 3 s (0x{other:03x} frames meanwhile {others}, leaked {leaked}): v0={v0:.2} first_zero={} (bound {bound:.0}) \
         nonzero_after_zero={nz}/{n} back->moving={}",
        zero_ms.map(|z| format!("{z:.0}ms")).unwrap_or("none".into()),
        back.map(|(t, how)| format!("{:.0}ms ({how})", ms(t - t_end)))
            .unwrap_or("never".into())
    );
    let ok = others > 10
        && leaked == 0
        && zero_ms.is_some_and(|z| z <= bound)
        && n > 0
        && nz == 0
        && back.is_some();
    Ok((figs, ok))
}

/// 0x211 withheld while 0x221 and the motor frames continue, then 0x221 withheld while
/// 0x211 and the motor frames continue: each stops the robot within the feedback bound.
pub fn feedback_partial(env: &Env) -> R {
    let mut rig = following(env, "feedback-partial", "straight", 59, 32.0, &[])?;
    sleep_ms(5000);
    let (a, oa) = mute_phase(&rig, "211", 0x211)?;
    sleep_ms(4000);
    let (b, ob) = mute_phase(&rig, "221", 0x221)?;
    let alive = rig.fw_alive();
    let w = rig.world_result(Duration::from_secs(30))?;
    let figs = format!(
        "{a}; {b}; collisions={} fw_alive={alive}",
        w.g("collisions")
    );
    check(oa && ob && alive && w.g("collisions") == 0.0, || {
        figs.clone()
    })?;
    Ok(figs)
}

/// One 0x131 (the v2 brake command) and one 0x151 (a v1 system state) frame while
/// following: the firmware keeps running and following. Then a consistent v1 picture
/// (0x211 and 0x221 withheld, twenty-five 0x151 in 5 s): the firmware refuses, exit status 3.
pub fn spoofed_v1(env: &Env) -> R {
    let mut rig = following(env, "spoofed-v1", "straight", 63, 24.0, &[])?;
    sleep_ms(5000);
    must_be_moving(&rig)?;
    let t_inj = now_us();
    rig.inject(&adap_rpf::drive::CanFrame::new(
        adap_rpf::drive::frame::id::BRAKE_COMMAND,
        [0; 8],
    ))?;
    sleep_ms(500);
    rig.inject(&codec::v1_system(0))?;
    sleep_ms(3000);
    let alive_after = rig.fw_alive();
    let v_after = get(&rig.ctl.state()?, "v");
    let moved = rig.travel_over(4000)?;
    let t_v1 = now_us();
    let (n, nz) = safety::zero_window(&rig.commands(t_inj), t_inj, t_v1);
    // the real thing: a v1 robot sends 0x151 and no v2 system or motion state
    rig.ctl.cmd("mute 211 on")?;
    rig.ctl.cmd("mute 221 on")?;
    sleep_ms(300);
    // 5 per second for 5 s: the last 2 s hold 10, with no v2 frame for 2 s before them
    for i in 0..25u8 {
        rig.inject(&codec::v1_system(i))?;
        sleep_ms(200);
    }
    let exit = rig
        .fw
        .as_mut()
        .and_then(|p| p.wait_exit(Duration::from_secs(3)));
    let _ = rig.ctl.cmd("mute 211 off");
    let _ = rig.ctl.cmd("mute 221 off");
    let w = rig.world_result(Duration::from_secs(30))?;
    let d: Vec<f64> = w
        .ticks
        .iter()
        .filter(|t| (t_inj as f64..t_v1 as f64).contains(&get(t, "mono_us")))
        .map(|t| get(t, "d"))
        .collect();
    let m = d.len();
    let inr = d.iter().filter(|x| (0.45..=3.0).contains(*x)).count() as f64 / m.max(1) as f64;
    let figs = format!(
        "after one 0x131 + one 0x151: fw_alive={alive_after} v={v_after:.2} moved={moved:.1}m in 4 s moving_cmds={nz}/{n} in_range={inr:.2} (n={m}); \
         consistent v1 picture (25 x 0x151 in 5 s, no 0x211/0x221): exit={exit:?} (want 3)"
    );
    // Still following: judged over the next 4 s (distance travelled, moving commands), not
    // by the one speed sample `v_after` (reported only), which can catch a momentary slow-down
    // behind the target (0.18 m/s once in CI while the robot travelled 4.3 m in those 4 s).
    check(
        alive_after && moved >= 1.5 && nz * 10 >= n * 8 && inr >= 0.7 && exit == Some(3),
        || figs.clone(),
    )?;
    Ok(figs)
}
