//! `#![no_std]` `#![no_main]` binary that links the planning core and the firmware loop and
//! runs both: 20 planner cycles, then 10 s of the firmware loop (authenticated track
//! datagrams in, the simulated Scout Mini's CAN frames out and in) on the in-memory
//! transports. Exit status 0 when the commands were finite and bounded and the loop drove
//! the robot after the target; 1 (planner) or 3 (loop) otherwise.
#![no_std]
#![no_main]

use adap_rpf::control::{Firmware, FirmwareParams, InlinePlanner, MemUdp, SimRobot};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Sender, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Instant, Observation, PersonObs, Planner, PlannerConfig, Pose2};

// The C library provides the process entry (`_start` → `__libc_start_main` → `main`) and
// memcpy/memset; nothing of Rust's std is linked.
#[link(name = "c")]
extern "C" {}

/// Unwinding never happens (`panic = "abort"`), but the precompiled `core` references it.
#[no_mangle]
pub extern "C" fn rust_eh_personality() {}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}

/// The C runtime's entry calls this (`no_main`: rustc generates no `main` of its own).
#[no_mangle]
pub extern "C" fn main(_argc: i32, _argv: *const *const u8) -> i32 {
    let cfg = PlannerConfig::default();
    let Ok(mut planner) = Planner::new(cfg) else {
        return 2;
    };
    let mut ok = true;
    for k in 0..20i64 {
        let t = k as f32 * 0.1;
        let people = [
            PersonObs::new(1, 2.0 + t, 0.0),
            PersonObs::new(2, 4.0, 1.0 - 0.5 * t),
            PersonObs::new(3, 1.0, -2.0 + 0.3 * t),
        ];
        let obs = Observation {
            time: Instant::from_millis(k * 100),
            robot: Pose2::new(0.8 * t, 0.0, 0.0),
            target_id: Some(1),
            people: &people,
            map: None,
        };
        let out = planner.update(&obs);
        let l = cfg.limits;
        ok &= out.command.v.is_finite()
            && out.command.omega.is_finite()
            && out.command.v >= l.v_min
            && out.command.v <= l.v_max;
    }
    if !ok {
        return 1;
    }
    if firmware_loop() {
        0
    } else {
        3
    }
}

/// 500 I/O ticks (20 ms) of the firmware loop, a fresh tracks datagram every 100 ms with the
/// target walking ahead; true when the loop planned, released and drove the robot forward.
fn firmware_loop() -> bool {
    let Ok(key) = Key::new(&[0x42; 32]) else {
        return false;
    };
    let src = core::net::SocketAddr::from(([127, 0, 0, 1], 4000));
    let mut allow = AllowList::new();
    if allow.push(src.ip()).is_err() {
        return false;
    }
    let mut fw = Firmware::new(
        FirmwareParams::default(),
        key.clone(),
        allow,
        Instant::from_millis(0),
    );
    let Ok(planner) = Planner::new(PlannerConfig::default()) else {
        return false;
    };
    let mut exec = InlinePlanner::new(planner, 2_000);
    let mut robot = SimRobot::default();
    let mut udp = MemUdp::default();
    let mut sender = Sender::new(key, 1);
    let mut buf = [0u8; MAX_DATAGRAM];
    let wall0 = 1_800_000_000_000_000i64;
    for k in 0..500i64 {
        let ms = k * 20;
        if k % 5 == 0 {
            let t = ms as f32 * 1e-3;
            let mut msg = TrackMsg::new(Pose2::default(), Some(7));
            let _ = msg.tracks.push(WireTrack::new(7, 1.5 + 0.8 * t, 0.0));
            let _ = msg.tracks.push(WireTrack::new(8, 3.0, 1.5));
            match sender.tracks(&msg, wall0 + ms * 1000 - 3000, &mut buf) {
                Ok(n) => {
                    udp.inject(&buf[..n], src);
                }
                Err(_) => return false,
            }
        }
        let _ = fw.tick(
            Instant::from_millis(ms),
            wall0 + ms * 1000,
            &mut robot,
            &mut udp,
            &mut exec,
        );
        let a = fw.active();
        if !(a.v.is_finite() && a.omega.is_finite()) {
            return false;
        }
    }
    fw.counters().planned_releases >= 80 && fw.driver().in_control() && robot.velocity.0 > 0.1
}
