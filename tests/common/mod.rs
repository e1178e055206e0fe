//! Helpers of the tests and benchmarks: a deterministic moving crowd (the target walks a
//! gentle curve, pedestrians cross the scene on straight lines, and the robot integrates the
//! planner's commands in closed loop, so every cycle sees a realistic, changing scene), a
//! map with pillars, the counting allocator of the no-allocation proofs
//! ([`counting_alloc`]) and the firmware binary as a process ([`firmware`]).
#![allow(dead_code)]

pub mod counting_alloc;
pub mod firmware;

use adap_rpf::{Command, Instant, Observation, PersonObs, Pose2};

/// Id of the target in every scene.
pub const TARGET: u32 = 1000;

/// A closed-loop scene.
pub struct Crowd {
    /// Pedestrians: position and velocity.
    pub peds: Vec<([f32; 2], [f32; 2])>,
    /// Target position.
    pub target: [f32; 2],
    /// Robot pose.
    pub robot: Pose2,
    /// Step counter.
    pub step: i64,
    /// Observation buffer (owned here, lent to the planner).
    pub obs: Vec<PersonObs>,
}

fn lcg(s: &mut u64) -> f32 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*s >> 40) as f32) / (1u64 << 24) as f32
}

impl Crowd {
    /// `n` pedestrians around a target starting at (8, 15), robot 1.5 m behind it.
    pub fn new(n: usize, seed: u64) -> Self {
        let mut s = seed.wrapping_add(0x9e37_79b9);
        let peds = (0..n)
            .map(|_| {
                let p = [8.0 + 14.0 * lcg(&mut s), 11.0 + 8.0 * lcg(&mut s)];
                let a = std::f32::consts::TAU * lcg(&mut s);
                let sp = 0.4 + 0.9 * lcg(&mut s);
                (p, [sp * a.cos(), sp * a.sin()])
            })
            .collect();
        let mut c = Self {
            peds,
            target: [8.0, 15.0],
            robot: Pose2::new(6.5, 15.0, 0.0),
            step: 0,
            obs: Vec::with_capacity(n + 1),
        };
        c.fill_obs();
        c
    }

    fn fill_obs(&mut self) {
        self.obs.clear();
        self.obs
            .push(PersonObs::new(TARGET, self.target[0], self.target[1]));
        for (i, (p, _)) in self.peds.iter().enumerate() {
            self.obs.push(PersonObs::new(i as u32, p[0], p[1]));
        }
    }

    /// The observation of the current step (no allocation).
    pub fn observation(&self) -> Observation<'_> {
        Observation {
            time: Instant::from_millis(self.step * 100),
            robot: self.robot,
            target_id: Some(TARGET),
            people: &self.obs,
            map: None,
        }
    }

    /// Advances 0.1 s with the robot executing `cmd` (no allocation).
    pub fn advance(&mut self, cmd: Command) {
        let dt = 0.1;
        let t = self.step as f32 * dt;
        self.target[0] += 1.0 * dt;
        self.target[1] += 0.4 * (0.3 * t).cos() * dt;
        if self.target[0] > 24.0 {
            self.target[0] = 8.0;
        }
        for (p, v) in self.peds.iter_mut() {
            p[0] += v[0] * dt;
            p[1] += v[1] * dt;
            if p[0] < 6.0 || p[0] > 26.0 {
                v[0] = -v[0];
            }
            if p[1] < 9.0 || p[1] > 21.0 {
                v[1] = -v[1];
            }
        }
        let r = &mut self.robot;
        r.x += cmd.v * r.theta.cos() * dt;
        r.y += cmd.v * r.theta.sin() * dt;
        r.theta += cmd.omega * dt;
        // Keep the robot near the target so the scene stays a following scene.
        let dx = self.target[0] - r.x;
        let dy = self.target[1] - r.y;
        if dx * dx + dy * dy > 36.0 {
            r.x = self.target[0] - 1.5;
            r.y = self.target[1];
        }
        self.step += 1;
        for (o, (p, _)) in self.obs.iter_mut().skip(1).zip(self.peds.iter()) {
            o.x = p[0];
            o.y = p[1];
        }
        self.obs[0].x = self.target[0];
        self.obs[0].y = self.target[1];
    }
}

/// A local map "full of obstacles" around `robot`: 0.2 m square pillars every 0.6 m in
/// both directions, fixed in the world (one cell in nine occupied), on a 64 × 64 grid of
/// 0.1 m cells centred on the robot and aligned to the pillars' grid (no allocation).
pub fn pillar_map(robot: Pose2) -> adap_rpf::LocalMap {
    use adap_rpf::capacity::MAP_SIDE;
    let res = 0.1f32;
    let half = MAP_SIDE as f32 * res / 2.0;
    let ox = ((robot.x - half) / res).floor();
    let oy = ((robot.y - half) / res).floor();
    let mut map = adap_rpf::LocalMap::empty(ox * res, oy * res, res);
    for r in 0..MAP_SIDE {
        for c in 0..MAP_SIDE {
            let (wc, wr) = (ox as i64 + c as i64, oy as i64 + r as i64);
            if wc.rem_euclid(6) < 2 && wr.rem_euclid(6) < 2 {
                map.set(c, r, true);
            }
        }
    }
    map
}

/// The configuration of the guard's turn scene ([`turn_scene_step`]): MPPI blind to
/// pedestrians (no encroachment or collision cost) and forward only, so that the guard
/// alone keeps the robot from the person beside it.
pub fn turn_scene_config() -> adap_rpf::PlannerConfig {
    let mut c = adap_rpf::PlannerConfig::default();
    c.mppi.w_enc = 0.0;
    c.mppi.w_collision = 0.0;
    c.limits.v_min = 0.0;
    c
}

/// Cycle `k` of the guard's turn scene: the robot standing at the origin facing +x, the
/// target (id 1) walking away on its left from (0.5, 2.0) at 1 m/s, and someone (id 2)
/// standing at (0.25, `side_y`): at 0.66 m just off the left side of the front, inside the
/// guard's margin. Returns the planner's command.
pub fn turn_scene_step(p: &mut adap_rpf::Planner, k: i64, side_y: f32) -> Command {
    let walked = 0.1 * k as f32;
    let people = [
        PersonObs::new(1, 0.5, 2.0 + walked),
        PersonObs::new(2, 0.25, side_y),
    ];
    p.update(&Observation {
        time: Instant::from_millis(k * 100),
        robot: Pose2::new(0.0, 0.0, 0.0),
        target_id: Some(1),
        people: &people,
        map: None,
    })
    .command
}
