//! The planner behind the wire: sequences of observations with any robot pose, any people
//! (every f32 bit pattern: huge, tiny, NaN, ±inf; with or without a reported velocity, also
//! any bit pattern), duplicated ids, any time steps (zero,
//! negative, huge), the target missing, and any valid local map (as `MapMsg::check`
//! admits). Every output must be a finite command within the configured limits.
#![no_main]

use adap_rpf::capacity::MAX_PEOPLE;
use adap_rpf::{Instant, LocalMap, Observation, PersonObs, Planner, PlannerConfig, Pose2};
use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

#[derive(Arbitrary, Debug)]
struct Cycle {
    dt_us: i32,
    robot: (f32, f32, f32),
    target: Option<u8>,
    people: Vec<(u8, f32, f32, Option<(f32, f32)>)>,
    map: Option<(f32, f32, u8, [u8; 16])>,
}

fn config() -> &'static PlannerConfig {
    static C: OnceLock<PlannerConfig> = OnceLock::new();
    C.get_or_init(|| {
        let mut c = PlannerConfig::default();
        c.mppi.samples = 32; // the same code paths, a faster fuzzer
        c
    })
}

fuzz_target!(|cycles: Vec<Cycle>| {
    let cfg = config();
    let lim = cfg.limits;
    let mut p = Box::new(Planner::new(*cfg).unwrap());
    let mut map = Box::new(LocalMap::empty(0.0, 0.0, 0.1));
    let mut people = Vec::with_capacity(2 * MAX_PEOPLE);
    let mut t: i64 = 1_000_000;
    for c in cycles.iter().take(12) {
        t = t.saturating_add(c.dt_us as i64);
        people.clear();
        for &(id, x, y, vel) in c.people.iter().take(2 * MAX_PEOPLE) {
            let o = PersonObs::new(id as u32 % 8, x, y);
            people.push(match vel {
                Some((vx, vy)) => o.with_velocity(vx, vy),
                None => o,
            });
        }
        let m = match c.map {
            Some((ox, oy, r, ref bits)) if ox.is_finite() && oy.is_finite() => {
                map.origin_x = ox;
                map.origin_y = oy;
                map.resolution = ((r as f32 + 1.0) * 0.04).min(10.0); // (0, 10]
                for (i, b) in map.bits.iter_mut().enumerate() {
                    *b = bits[i % 16];
                }
                Some(&*map)
            }
            _ => None,
        };
        let obs = Observation {
            time: Instant::from_micros(t),
            robot: Pose2::new(c.robot.0, c.robot.1, c.robot.2),
            target_id: c.target.map(|x| x as u32 % 8),
            people: &people,
            map: m,
        };
        let out = p.update(&obs);
        let v = out.command;
        assert!(v.v.is_finite() && v.omega.is_finite(), "{out:?} for {c:?}");
        assert!((lim.v_min..=lim.v_max).contains(&v.v), "{out:?} for {c:?}");
        assert!(
            (lim.omega_min..=lim.omega_max).contains(&v.omega),
            "{out:?} for {c:?}"
        );
    }
});
