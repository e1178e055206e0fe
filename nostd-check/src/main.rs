//! `#![no_std]` `#![no_main]` binary that links the planning core and runs real cycles.
//! Exit status 0: 20 cycles produced finite, bounded commands; 1 otherwise.
#![no_std]
#![no_main]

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
    if ok {
        0
    } else {
        1
    }
}
