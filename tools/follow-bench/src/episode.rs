//! One episode: a scenario, a method, the world loop and the six metrics.

use crate::geom::{footprint_distance, V2};
use crate::methods::{Controller, Input, Method, Snapshot, TARGET_ID};
use crate::observe::{Detection, NoiseParams, ObservationMode, Observer};
use crate::scenario::Scenario;
use crate::sim::{
    lidar, target_visible, Robot, Scan, VisibilityRule, World, DT, PERSON_RADIUS, ROBOT_RADIUS,
};
use adap_rpf::{Command, Instant, PersonObs, PlannerConfig, Pose2};

/// Lower bound of the personal zone (TPZ), m beyond the two radii.
pub const TPZ_LO: f64 = 0.45;
/// Upper bound of the personal zone (TPZ).
pub const TPZ_HI: f64 = 1.2;
/// Privacy-zone bound (TPrZ).
pub const TPRZ: f64 = 0.45;

/// Per-step facts that the metrics are computed from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepFacts {
    /// Target visible (benchmark rule) after the step.
    pub visible: bool,
    /// Robot–target centre distance, m.
    pub target_dist: f64,
    /// Distance to the nearest pedestrian (centre), m; infinite when there is none.
    pub nearest_ped: f64,
    /// The robot collided in this step.
    pub collision: bool,
    /// Planning time of the step, s.
    pub plan_s: f64,
}

/// The six metrics of one episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Visible steps / max_steps.
    pub tvr: f64,
    /// 1 when no collision happened.
    pub cv: f64,
    /// 1 when the target is visible at the final step and no collision happened.
    pub ts: f64,
    /// Seconds in the personal zone of the target.
    pub tpz_s: f64,
    /// Seconds intruding on a pedestrian's privacy zone.
    pub tprz_s: f64,
    /// Mean planning time per step, ms.
    pub apt_ms: f64,
    /// Steps simulated.
    pub steps: u32,
    /// Whom the robot hit (0 = the target, i = pedestrian i), if it did.
    pub hit: Option<usize>,
    /// Robot speed when it hit, m/s.
    pub hit_speed: f64,
    /// 1 unless the collision that ended the episode was the robot's fault by the crowd
    /// benchmark's rule ([`crate::crowds::contact_at_fault`]: the robot moving faster than
    /// 0.1 m/s and either driving toward the person or touching someone standing), for
    /// anyone in contact then, each with the velocity they moved with in that step (after
    /// the benchmark's contact rule, which stops someone nearly touching the robot). A
    /// person walking into a robot that stands, or that reverses away or turns without
    /// driving toward them, is not its fault (the rule does not read a turn's sweep).
    pub cv_at_fault: f64,
    /// 1 unless the collision that ended the episode happened while the robot moved faster
    /// than 0.1 m/s, in any direction ([`crate::crowds::AT_FAULT_SPEED`]; the crowd
    /// benchmark's "moving contact", the stricter count).
    pub cv_moving: f64,
}

/// The metrics of an episode from its per-step facts (ended by a collision or after
/// `max_steps`); the TVR denominator is always `max_steps`.
pub fn metrics(facts: &[StepFacts], max_steps: u32) -> Metrics {
    let collided = facts.iter().any(|f| f.collision);
    let vis = facts.iter().filter(|f| f.visible).count();
    let r = ROBOT_RADIUS + PERSON_RADIUS;
    let tpz = facts
        .iter()
        .filter(|f| {
            let d = f.target_dist - r;
            TPZ_LO < d && d < TPZ_HI
        })
        .count();
    let tprz = facts.iter().filter(|f| f.nearest_ped - r < TPRZ).count();
    let last_visible = facts.last().is_some_and(|f| f.visible);
    let n = facts.len().max(1) as f64;
    Metrics {
        tvr: vis as f64 / max_steps.max(1) as f64,
        cv: if collided { 0.0 } else { 1.0 },
        ts: if !collided && last_visible { 1.0 } else { 0.0 },
        tpz_s: tpz as f64 * DT,
        tprz_s: tprz as f64 * DT,
        apt_ms: facts.iter().map(|f| f.plan_s).sum::<f64>() / n * 1e3,
        steps: facts.len() as u32,
        hit: None,
        hit_speed: 0.0,
        cv_at_fault: 1.0,
        cv_moving: 1.0,
    }
}

/// Episode options.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Visibility rule.
    pub rule: VisibilityRule,
    /// Keep a full trace (for the renderer).
    pub trace: bool,
    /// Override of the episode length (steps); None = the benchmark's 2·m.
    pub max_steps: Option<u32>,
    /// The pose handed to the controller is this far ahead of the body origin along the
    /// heading (0 = the origin, the benchmark's robot state; 0.25 = the footprint's centre).
    pub reference_offset: f64,
    /// What the planner is told.
    pub observation: ObservationMode,
    /// Seed of the noisy detector (mixed with the scenario's name per episode).
    pub observation_seed: u64,
    /// Errors of the noisy detector.
    pub noise: NoiseParams,
}

/// In the benchmark's code the first this many steps fall back to the target's true state
/// (the reference planner's history is shorter than 8 until then); mimicked in
/// [`ObservationMode::Benchmark`].
pub const TRUE_TARGET_STEPS: u32 = 7;

impl Default for Options {
    fn default() -> Self {
        Self {
            rule: VisibilityRule::Raster,
            trace: false,
            max_steps: None,
            reference_offset: 0.0,
            observation: ObservationMode::Benchmark,
            observation_seed: 1,
            noise: NoiseParams::default(),
        }
    }
}

/// A recorded frame.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Frame {
    /// Robot pose after the step.
    pub robot: (f64, f64, f64),
    /// Everyone after the step (target first).
    pub people: Vec<V2>,
    /// Lidar ranges and angles of the step.
    pub scan: Vec<(f64, f64)>,
    /// Target visible.
    pub visible: bool,
    /// What the controller planned this step.
    pub plan: Snapshot,
}

impl Frame {
    /// A frame of the robot pose, everyone's position, the step's scan, the target's
    /// visibility and the controller's plan.
    pub fn new(
        robot: (f64, f64, f64),
        people: Vec<V2>,
        scan: &Scan,
        visible: bool,
        plan: Snapshot,
    ) -> Self {
        Self {
            robot,
            people,
            scan: scan
                .angles
                .iter()
                .cloned()
                .zip(scan.ranges.iter().cloned())
                .collect(),
            visible,
            plan,
        }
    }
}

/// Result of one episode.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The episode's metrics.
    pub metrics: Metrics,
    /// Per-step facts.
    pub facts: Vec<StepFacts>,
    /// Frames (empty unless tracing).
    pub frames: Vec<Frame>,
    /// Steps where the beam rule and the raster rule disagreed.
    pub rule_disagreements: u32,
}

/// Runs the observer on the world as it is now (the robot's lidar at its pose origin).
fn observe(world: &World, observer: &mut Observer, force_target: bool, out: &mut Vec<Detection>) {
    let r = &world.robot;
    let pos = world.positions();
    let vel = world.velocities();
    let ids: Vec<u32> = (0..pos.len() as u32).map(|i| TARGET_ID + i).collect();
    observer.observe(
        (r.x, r.y, r.theta),
        &pos,
        &vel,
        &[PERSON_RADIUS],
        &ids,
        Some(0),
        force_target,
        out,
    );
}

/// The planner's view of the detections (ids, positions and the velocities the
/// observation model reports: exact in `benchmark` and `oracle` mode, none when `noisy`).
pub(crate) fn to_obs(dets: &[Detection]) -> Vec<PersonObs> {
    dets.iter()
        .map(|d| {
            let o = PersonObs::new(d.id, d.pos.x as f32, d.pos.y as f32);
            match d.vel {
                Some(v) => o.with_velocity(v.x as f32, v.y as f32),
                None => o,
            }
        })
        .collect()
}

/// FNV-1a of a name, to give every episode its own detector stream.
fn name_hash(s: &str) -> u64 {
    fnv1a(s.bytes())
}

/// FNV-1a of a byte stream (seeds of the detector streams).
pub(crate) fn fnv1a(bytes: impl Iterator<Item = u8>) -> u64 {
    bytes.fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn pose(r: &Robot, offset: f64) -> Pose2 {
    Pose2::new(
        (r.x + offset * r.theta.cos()) as f32,
        (r.y + offset * r.theta.sin()) as f32,
        r.theta as f32,
    )
}

/// Runs `method` on `sc`.
pub fn run(
    sc: &Scenario,
    method: Method,
    base: &PlannerConfig,
    opt: &Options,
) -> Result<Outcome, String> {
    let ctl = method.controller(base)?;
    Ok(run_with(sc, ctl, opt))
}

/// Runs a given controller on `sc`.
pub fn run_with(sc: &Scenario, mut ctl: Box<dyn Controller>, opt: &Options) -> Outcome {
    let max_steps = opt.max_steps.unwrap_or_else(|| sc.max_steps());
    let mut world = World::new(sc);
    let mut facts = Vec::with_capacity(max_steps as usize);
    let mut frames = Vec::new();
    let mut visible = true;
    let mut disagreements = 0;
    let mut hit_info = None;
    let mode = opt.observation;
    let seed = opt.observation_seed ^ name_hash(&sc.name);
    let mut observer = Observer::with_noise(mode, opt.noise, seed, DT);
    let force = |step: u32| mode == ObservationMode::Benchmark && step < TRUE_TARGET_STEPS;
    // Benchmark and noisy: decided from the scan taken after the robot's move and before the
    // pedestrians' move, so one tick behind; the first from the initial state.
    let mut dets = Vec::new();
    observe(&world, &mut observer, force(0), &mut dets);
    for step in 0..max_steps {
        if mode == ObservationMode::Oracle {
            observe(&world, &mut observer, false, &mut dets);
        }
        let people = to_obs(&dets);
        let input = Input {
            time: Instant::from_micros(step as i64 * 100_000),
            robot: pose(&world.robot, opt.reference_offset),
            velocity: Command::new(world.robot.v as f32, world.robot.omega as f32),
            people: &people,
            target_visible: match mode {
                ObservationMode::Oracle => visible,
                _ => dets.iter().any(|d| d.index == 0),
            },
        };
        let t0 = std::time::Instant::now();
        let cmd = ctl.plan(&input);
        let plan_s = t0.elapsed().as_secs_f64();
        world.step_robot(cmd.v as f64, cmd.omega as f64);
        if mode != ObservationMode::Oracle {
            observe(&world, &mut observer, force(step + 1), &mut dets);
        }
        world.step_people();
        let pos = world.positions();
        let scan: Scan = lidar(&world.robot, &pos);
        visible = target_visible(opt.rule, &world.robot, pos[0], &scan);
        let other = match opt.rule {
            VisibilityRule::Raster => VisibilityRule::Beam,
            VisibilityRule::Beam => VisibilityRule::Raster,
        };
        if opt.trace && visible != target_visible(other, &world.robot, pos[0], &scan) {
            disagreements += 1;
        }
        let rp = world.robot.pos();
        let hit = world.robot_collision();
        let collision = hit.is_some();
        if let Some(h) = hit {
            // Everyone in contact is judged (the episode ends here); each with the velocity
            // they moved with in this step.
            let r = &world.robot;
            let fault = world.people.iter().any(|p| {
                footprint_distance(r.x, r.y, r.theta, p.pos) <= PERSON_RADIUS
                    && crate::crowds::contact_at_fault(r, p.pos, p.vel).0
            });
            hit_info = Some((h, r.v, fault));
        }
        facts.push(StepFacts {
            visible,
            target_dist: rp.dist(pos[0]),
            nearest_ped: pos[1..]
                .iter()
                .map(|p| rp.dist(*p))
                .fold(f64::INFINITY, f64::min),
            collision,
            plan_s,
        });
        if opt.trace {
            let r = &world.robot;
            frames.push(Frame::new(
                (r.x, r.y, r.theta),
                pos.clone(),
                &scan,
                visible,
                ctl.snapshot(),
            ));
        }
        if collision {
            break;
        }
    }
    let mut m = metrics(&facts, max_steps);
    if let Some((h, v, fault)) = hit_info {
        m.hit = Some(h);
        m.hit_speed = v;
        m.cv_at_fault = if fault { 0.0 } else { 1.0 };
        m.cv_moving = if v.abs() > crate::crowds::AT_FAULT_SPEED {
            0.0
        } else {
            1.0
        };
    }
    Outcome {
        metrics: m,
        facts,
        frames,
        rule_disagreements: disagreements,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(visible: bool, target_dist: f64, nearest_ped: f64, collision: bool) -> StepFacts {
        StepFacts {
            visible,
            target_dist,
            nearest_ped,
            collision,
            plan_s: 0.002,
        }
    }

    #[test]
    fn metric_formulas_on_a_crafted_episode() {
        let r = ROBOT_RADIUS + PERSON_RADIUS;
        // 4 steps of a 10-step episode, no collision, visible at the end.
        let e = [
            f(true, r + 1.0, r + 0.2, false),  // TPZ yes, TPrZ yes
            f(false, r + 0.3, r + 0.5, false), // TPZ no (too close), TPrZ no
            f(true, r + 1.3, r + 0.44, false), // TPZ no (too far), TPrZ yes
            f(true, r + 0.46, 9.0, false),     // TPZ yes
        ];
        let m = metrics(&e, 10);
        assert!((m.tvr - 0.3).abs() < 1e-12);
        assert_eq!((m.cv, m.ts), (1.0, 1.0));
        assert!((m.tpz_s - 0.2).abs() < 1e-12);
        assert!((m.tprz_s - 0.2).abs() < 1e-12);
        assert!((m.apt_ms - 2.0).abs() < 1e-9);
        assert_eq!(m.steps, 4);
        // Invisible at the final step: no success.
        let mut e2 = e.to_vec();
        e2.push(f(false, r + 1.0, 9.0, false));
        assert_eq!(metrics(&e2, 10).ts, 0.0);
        // A collision fails CV and TS even when visible; TVR keeps the full denominator.
        let mut e3 = e.to_vec();
        e3.push(f(true, r + 1.0, 9.0, true));
        let m3 = metrics(&e3, 10);
        assert_eq!((m3.cv, m3.ts), (0.0, 0.0));
        assert!((m3.tvr - 0.4).abs() < 1e-12);
    }
}
