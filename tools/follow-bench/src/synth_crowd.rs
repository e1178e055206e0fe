//! Generated recorded-crowd scenes: tuning data for the crowd benchmark that is not one of
//! the recordings.
//!
//! The crowd benchmark ([`crate::crowds`]) replays recorded people who do not react to the
//! robot. Its four scenes are held out: nothing is tuned on them. This module writes scenes
//! of the same kind in the same ETH/UCY text format, to tune on instead: a rectangular
//! plaza, people entering at its edges and crossing it to a point on another edge (so
//! counter-flows and crossing flows meet), some in side-by-side groups, some stopping for a
//! while on the way. The people avoid each other by ORCA ([`crate::orca`], a human-sized
//! radius and a 2 s horizon) and never see the robot, as in a replay. The scene is recorded
//! every 0.4 s (frame ids stepping by 10 at the default time base).
//!
//! The coarse figures (plaza size, number of people present, walking speeds, share of people
//! standing) are set per [`SynthParams`]; the defaults are round numbers of the order of
//! the UCY campus scene's (15 × 14 m, 33 people on average, median speed 0.7 m/s, 18 % of
//! samples standing), not fitted to anything the planner does there.

use crate::geom::V2;
use crate::orca::{orca_velocity, Line, Neighbour, OrcaParams};
use adap_rpf::mppi::noise::SplitMix64;
use std::fmt::Write as _;

/// Simulation step, s.
const DT: f64 = 0.1;
/// Simulation steps per recorded sample (0.4 s).
const STEPS_PER_SAMPLE: u64 = 4;
/// Frame ids per recorded sample (the ETH/UCY convention).
const FRAME_STEP: u64 = 10;
/// Two people's centres keep at least this apart (ORCA combined radius), m.
const COMBINED_RADIUS: f64 = 0.6;
/// A new person is placed only where nobody is within this, m.
const SPAWN_CLEARANCE: f64 = 1.0;
/// Side-by-side spacing of a group's members, m.
const GROUP_SPACING: f64 = 0.75;

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SynthParams {
    /// Seed of every random choice.
    pub seed: u64,
    /// People present at once (the generator tops the plaza up to this), ≥ 1.
    pub people: usize,
    /// Recorded duration, s.
    pub duration_s: f64,
    /// Plaza size (x, y), m.
    pub size: (f64, f64),
    /// Mean and spread (uniform half-width) of preferred walking speed, m/s.
    pub speed: (f64, f64),
    /// Share of newcomers who arrive as a group of 2 or 3.
    pub group_share: f64,
    /// Share of newcomers who stop once on the way, for 5–40 s.
    pub stop_share: f64,
    /// Share of crossings along the plaza's long axis (the rest cross it the other way).
    pub main_axis_share: f64,
}

impl SynthParams {
    /// The defaults with `people` present and `seed`.
    pub fn new(seed: u64, people: usize) -> SynthParams {
        SynthParams {
            seed,
            people,
            duration_s: 240.0,
            size: (16.0, 14.0),
            speed: (1.0, 0.35),
            group_share: 0.3,
            stop_share: 0.2,
            main_axis_share: 0.6,
        }
    }
}

#[derive(Debug, Clone)]
struct Walker {
    id: u32,
    pos: V2,
    vel: V2,
    goal: V2,
    speed: f64,
    /// Where it stops once (None: walks straight through), and for how long, s.
    stop: Option<(V2, f64)>,
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_open01()
}

/// A point on edge `e` (0 left, 1 right, 2 bottom, 3 top) at fraction `f` along it, `out`
/// metres outside the plaza.
fn edge_point(size: (f64, f64), e: u32, f: f64, out: f64) -> V2 {
    match e {
        0 => V2::new(-out, f * size.1),
        1 => V2::new(size.0 + out, f * size.1),
        2 => V2::new(f * size.0, -out),
        _ => V2::new(f * size.0, size.1 + out),
    }
}

/// Generates one scene and returns it as ETH/UCY text (`frame id x y` rows, sorted by
/// frame, then id). Deterministic in `p`.
pub fn generate(p: &SynthParams) -> String {
    let mut rng = SplitMix64::new(p.seed ^ 0x5eed_c0de_0000_0000 ^ (p.people as u64) << 20);
    let params = OrcaParams {
        combined_radius: COMBINED_RADIUS,
        time_horizon: 2.0,
        time_step: DT,
        responsibility: 0.5,
        max_speed: 2.0,
    };
    let steps = (p.duration_s / DT).round().max(0.0) as u64;
    let mut walkers: Vec<Walker> = Vec::new();
    let mut next_id = 1u32;
    let mut nbrs = Vec::new();
    let mut lines: Vec<Line> = Vec::new();
    let mut out = String::new();
    let mut next_spawn = 0.0;
    for step in 0..steps {
        let t = step as f64 * DT;
        // Top up: at most one arrival (person or group) per 0.5 s, so that people enter
        // spread out rather than in a block.
        if walkers.len() < p.people && t >= next_spawn {
            next_spawn = t + uniform(&mut rng, 0.2, 0.8);
            let main = rng.next_open01() < p.main_axis_share;
            let from = if main { rng.below(2) } else { 2 + rng.below(2) };
            let to = from ^ 1;
            let speed = (p.speed.0 + uniform(&mut rng, -p.speed.1, p.speed.1)).max(0.3);
            let fs = uniform(&mut rng, 0.1, 0.9);
            let fg = uniform(&mut rng, 0.1, 0.9);
            let start = edge_point(p.size, from, fs, 0.5);
            let goal = edge_point(p.size, to, fg, 1.5);
            let n = if rng.next_open01() < p.group_share {
                2 + rng.below(2) as usize
            } else {
                1
            };
            let stop = if rng.next_open01() < p.stop_share {
                let a = uniform(&mut rng, 0.25, 0.75);
                Some((start + (goal - start) * a, uniform(&mut rng, 5.0, 40.0)))
            } else {
                None
            };
            let dir = (goal - start) / (goal - start).norm().max(1e-9);
            let side = V2::new(-dir.y, dir.x);
            for k in 0..n.min(p.people - walkers.len()) {
                let off = side * ((k as f64 - (n as f64 - 1.0) / 2.0) * GROUP_SPACING);
                let pos = start + off;
                if walkers.iter().any(|w| w.pos.dist(pos) < SPAWN_CLEARANCE) {
                    continue;
                }
                walkers.push(Walker {
                    id: next_id,
                    pos,
                    vel: dir * speed,
                    goal: goal + off,
                    speed,
                    stop: stop.map(|(s, d)| (s + off, d)),
                });
                next_id += 1;
            }
        }
        // Record.
        if step % STEPS_PER_SAMPLE == 0 {
            let frame = step / STEPS_PER_SAMPLE * FRAME_STEP;
            let mut rows: Vec<&Walker> = walkers.iter().collect();
            rows.sort_by_key(|w| w.id);
            for w in rows {
                let _ = writeln!(out, "{frame}\t{}\t{:.4}\t{:.4}", w.id, w.pos.x, w.pos.y);
            }
        }
        // Move: everyone by ORCA among the people (nobody sees the robot).
        let mut next: Vec<V2> = Vec::with_capacity(walkers.len());
        for (i, w) in walkers.iter().enumerate() {
            let aim = match w.stop {
                Some((s, _)) if w.pos.dist(s) > 0.3 => s,
                Some(_) => w.pos,
                None => w.goal,
            };
            let d = aim - w.pos;
            let pref = if d.norm() < 1e-6 {
                V2::ZERO
            } else {
                d / d.norm() * w.speed.min(d.norm() / DT)
            };
            nbrs.clear();
            for (j, q) in walkers.iter().enumerate() {
                if j != i && q.pos.dist(w.pos) < 6.0 {
                    nbrs.push(Neighbour {
                        pos: q.pos,
                        vel: q.vel,
                    });
                }
            }
            let orca = OrcaParams {
                max_speed: w.speed * 1.3,
                ..params
            };
            next.push(orca_velocity(w.pos, w.vel, pref, &nbrs, &orca, &mut lines));
        }
        for (w, v) in walkers.iter_mut().zip(next) {
            w.vel = v;
            w.pos = w.pos + v * DT;
            if let Some((s, left)) = w.stop {
                if w.pos.dist(s) <= 0.3 {
                    w.stop = if left <= DT {
                        None
                    } else {
                        Some((s, left - DT))
                    };
                }
            }
        }
        walkers.retain(|w| w.stop.is_some() || w.pos.dist(w.goal) > 0.5);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd;

    #[test]
    fn a_generated_scene_loads_and_is_deterministic() {
        let p = SynthParams {
            duration_s: 60.0,
            ..SynthParams::new(7, 20)
        };
        let a = generate(&p);
        assert_eq!(a, generate(&p));
        assert_ne!(a, generate(&SynthParams { seed: 8, ..p }));
        let r = crowd::parse(&a, "synth").expect("the loader accepts the generated scene");
        // The plaza fills up to the requested count.
        assert!(r.max_simultaneous() <= 20);
        assert!(r.max_simultaneous() >= 15, "{}", r.max_simultaneous());
        // Some people cross it and can be followed.
        assert!(!crowd::targets(&r).is_empty());
        // People walk at plausible speeds.
        let v = r.median_walking_speed();
        assert!((0.5..1.6).contains(&v), "median speed {v}");
    }
}
