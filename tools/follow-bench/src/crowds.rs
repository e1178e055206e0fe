//! The crowd benchmark: recorded ETH/UCY scenes replayed around the benchmark's robot.
//!
//! Each eligible recorded person ([`crate::crowd::targets`]) is the target of one episode;
//! everyone else present is replayed from the recording (linearly interpolated to the 0.1 s
//! planning step) and does not react to the robot. The robot (Follow-Bench's diff-drive
//! model, acceleration rule and footprint) starts [`ROBOT_START_BEHIND`] behind the target on
//! its initial heading; an episode whose start footprint touches someone is skipped and
//! counted. The episode lasts as long as the target's recording.
//!
//! Contacts (footprint within a person's 0.3 m radius) are counted three ways: every
//! contact; contacts while the robot moves faster than [`AT_FAULT_SPEED`] (the first rule,
//! "moving contacts"); and at-fault contacts ([`contact_at_fault`]): the robot moving and
//! either driving toward the person (closing faster than [`AT_FAULT_SPEED`] by its own
//! motion) or touching someone standing still. Recorded people do not react to the robot,
//! so a person walking into a robot from behind or from the side, which it does not move
//! toward, is not the robot's fault (nuPlan's at-fault rule for non-reactive log replay
//! likewise excludes rear-end and stopped-ego collisions). The episode ends at the first
//! at-fault contact; other contacts are counted and the replay goes on (the recorded
//! person walks on). TSR here = target visible at the final step and no at-fault contact;
//! TSR with no moving contact, and with no contact at all, are reported beside it.

use crate::crowd::{initial_heading, targets, Recording};
use crate::episode::{metrics, Frame, Metrics, StepFacts, TRUE_TARGET_STEPS};
use crate::geom::{footprint_distance, wrap, V2};
use crate::methods::{Controller, Input, Method, TARGET_ID};
use crate::observe::{Detection, ObservationMode, Observer};
use crate::sim::{accelerate, lidar, Raster, Robot, DT, PERSON_RADIUS, ROBOT_ACC, ROBOT_VMAX};
use adap_rpf::predict::{Predictions, TrackTable};
use adap_rpf::{Command, Instant, PersonObs, PlannerConfig, Pose2, Vec2};

/// Robot start: this far behind the target's start along its initial heading (Follow-Bench
/// starts the robot 1.5 m behind the target), m.
pub const ROBOT_START_BEHIND: f64 = 1.5;
/// The robot counts as moving above this speed, and as driving toward someone when its
/// velocity's component toward them exceeds it; a person counts as standing below it, m/s.
pub const AT_FAULT_SPEED: f64 = 0.1;

/// A contact that begins this soon after the person appeared in the replay (the recording's
/// first sample less the entry extrapolation) is not the robot's fault, s: the planner is
/// told about people one tick after they appear and its command acts in the following
/// move, so it cannot react to someone who appears (out of nothing, at the edge of the
/// annotated area) next to it within two planning steps.
pub const APPEAR_GRACE_S: f64 = 0.2;

/// Whether a contact with the person at `p` walking at `person_vel` is the robot's fault:
/// the robot moves faster than [`AT_FAULT_SPEED`] and either its velocity's component
/// from its footprint centre toward the person exceeds [`AT_FAULT_SPEED`] (it drives into
/// them) or the person stands (slower than [`AT_FAULT_SPEED`]). Returns (at fault, toward).
/// A contact is judged once, in the step it begins (see [`run_episode`]).
pub fn contact_at_fault(robot: &Robot, p: V2, person_vel: V2) -> (bool, bool) {
    if robot.v.abs() <= AT_FAULT_SPEED {
        return (false, false);
    }
    let c = robot.pos()
        + V2::new(robot.theta.cos(), robot.theta.sin())
            * f64::from(crate::sim::FOOTPRINT_CENTRE_OFFSET);
    let d = p - c;
    let closing = if d.norm() > 1e-9 {
        robot.vel().dot(d / d.norm())
    } else {
        robot.v.abs()
    };
    let toward = closing > AT_FAULT_SPEED;
    (toward || person_vel.norm() < AT_FAULT_SPEED, toward)
}
/// Default entry/exit extrapolation of the replayed people, s (see
/// [`crate::crowd::Track::at_padded`]).
pub const EDGE_PAD_S: f64 = 2.0;

/// One episode of a recording: who is followed, from when, for how long, from where.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdEpisode {
    /// Scene name.
    pub scene: String,
    /// The target's pedestrian id in the file.
    pub target: u32,
    /// The target's index in the recording's tracks.
    pub target_index: usize,
    /// Start time, s (the target's first sample).
    pub t0: f64,
    /// Planning steps (the target's recorded duration / 0.1 s).
    pub steps: u32,
    /// Robot start (x, y, θ).
    pub robot: (f64, f64, f64),
}

/// An episode that was not run because the robot's start footprint touches someone.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Skipped {
    /// The target's pedestrian id.
    pub target: u32,
    /// The pedestrian id of the person the start overlaps.
    pub overlaps: u32,
}

/// The episode following the person at track index `ti`, or the person its start overlaps
/// (everyone present at the start, with `pad` seconds of entry extrapolation).
pub fn episode_of(r: &Recording, ti: usize, pad: f64) -> Result<CrowdEpisode, Skipped> {
    let tr = &r.tracks[ti];
    let t0 = tr.t_start();
    let start = tr.samples[0];
    let th = initial_heading(tr);
    let robot = (
        start.x - ROBOT_START_BEHIND * th.cos(),
        start.y - ROBOT_START_BEHIND * th.sin(),
        th,
    );
    for (j, p) in r.present_padded(t0, pad) {
        if footprint_distance(robot.0, robot.1, robot.2, p) <= PERSON_RADIUS {
            return Err(Skipped {
                target: tr.id,
                overlaps: r.tracks[j].id,
            });
        }
    }
    Ok(CrowdEpisode {
        scene: r.name.clone(),
        target: tr.id,
        target_index: ti,
        t0,
        steps: (tr.duration() / DT + 1e-6).floor() as u32,
        robot,
    })
}

/// Every episode of a recording (the episode rule of [`crate::crowd::eligibility`]) and
/// the skipped ones.
pub fn episodes(r: &Recording, pad: f64) -> (Vec<CrowdEpisode>, Vec<Skipped>) {
    let mut run = Vec::new();
    let mut skipped = Vec::new();
    for ti in targets(r) {
        match episode_of(r, ti, pad) {
            Ok(e) => run.push(e),
            Err(s) => skipped.push(s),
        }
    }
    (run, skipped)
}

/// Options of a crowd episode.
#[derive(Debug, Clone, Copy)]
pub struct CrowdOptions {
    /// Observation model.
    pub observation: ObservationMode,
    /// Seed of the noisy detector (mixed with the scene and target per episode).
    pub observation_seed: u64,
    /// Keep frames for the renderer.
    pub trace: bool,
    /// Pose handed to the controller this far ahead of the body origin (see
    /// [`crate::episode::Options::reference_offset`]).
    pub reference_offset: f64,
    /// Entry/exit extrapolation of the replayed people, s (0 = exactly the recording).
    pub edge_pad_s: f64,
}

impl Default for CrowdOptions {
    fn default() -> Self {
        Self {
            observation: ObservationMode::Benchmark,
            observation_seed: 1,
            trace: false,
            reference_offset: 0.0,
            edge_pad_s: EDGE_PAD_S,
        }
    }
}

/// What one crowd episode measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CrowdMetrics {
    /// Follow-Bench's metrics with every contact as a collision (so `cv` = no contact at
    /// all, `ts` = visible at the end and no contact at all).
    pub bench: Metrics,
    /// Target visible at the final step and no at-fault contact (the TSR reported).
    pub ts: f64,
    /// Steps with a contact.
    pub contact_steps: u32,
    /// A contact happened while the robot moved faster than [`AT_FAULT_SPEED`] (the
    /// first, speed-only at-fault rule).
    pub moving_contact: bool,
    /// Target visible at the final step and no moving contact.
    pub ts_no_moving_contact: f64,
    /// An at-fault contact ([`contact_at_fault`]) happened (and ended the episode).
    pub at_fault: bool,
    /// Recorded id of whom the robot touched at fault (the target is its own id).
    pub at_fault_with: Option<u32>,
    /// How long that person had been in the recording at the contact, s (people appear
    /// where the annotated area begins).
    pub at_fault_person_recorded_s: f64,
    /// That person's position in the robot's body frame at the contact (x < 0: behind).
    pub at_fault_local: (f64, f64),
    /// The robot's speed at the at-fault contact, m/s.
    pub at_fault_speed: f64,
    /// At that contact the robot moved toward the person (its velocity's component along
    /// footprint centre → person above [`AT_FAULT_SPEED`]); false when the person stood.
    pub at_fault_toward: bool,
    /// Step (from 0) of the first moving contact, if any.
    pub moving_contact_step: Option<u32>,
    /// Smallest clearance between the robot's footprint and anyone's 0.3 m disc, m
    /// (≤ 0: contact).
    pub min_clearance_m: f64,
    /// Most people the planner was told about in one step.
    pub max_observed: u32,
    /// Observations dropped by the track table's capacity rule (nearest 32 kept).
    pub capacity_drops: u32,
    /// Steps in which the capacity rule dropped someone.
    pub capacity_steps: u32,
    /// Sum of the planner predictor's average displacement errors over its horizon, m.
    pub ade_sum: f64,
    /// Sum of its final displacement errors, m.
    pub fde_sum: f64,
    /// Predictions evaluated (person-steps).
    pub pred_n: u64,
}

/// Result of one crowd episode.
#[derive(Debug, Clone)]
pub struct CrowdOutcome {
    /// Metrics.
    pub metrics: CrowdMetrics,
    /// Frames (empty unless tracing): `people` holds everyone present, target first.
    pub frames: Vec<Frame>,
    /// Recorded ids of `frames[k].people` (target first).
    pub frame_ids: Vec<Vec<u32>>,
}

/// Observation id of track index `i` (the target is [`TARGET_ID`]).
fn obs_id(i: usize, target: usize) -> u32 {
    if i == target {
        TARGET_ID
    } else {
        i as u32 + 1
    }
}

/// Everyone present at `t`, target first: (track index, position).
fn scene_at(r: &Recording, t: f64, target: usize, pad: f64) -> Vec<(usize, V2)> {
    let mut v = r.present_padded(t, pad);
    if let Some(k) = v.iter().position(|&(i, _)| i == target) {
        let tp = v.remove(k);
        v.insert(0, tp);
    }
    v
}

/// The people of an episode as the observer sees them: every track that can be present
/// during the episode, in a fixed order (so that the noisy detector's identity state
/// follows each person), absent ones parked at [`ABSENT`] (never observed: far beyond any
/// range; not NaN, which the ray test would treat as a hit at 0 m).
/// Where absent people are parked for the observer, m.
pub const ABSENT: V2 = V2::new(1.0e7, 1.0e7);

struct Cast {
    /// Track indices.
    tracks: Vec<usize>,
    /// Observation ids.
    ids: Vec<u32>,
    /// Index of the target in `tracks`.
    target: usize,
    pos: Vec<V2>,
    vel: Vec<V2>,
}

impl Cast {
    fn new(r: &Recording, ep: &CrowdEpisode, pad: f64) -> Self {
        let t1 = ep.t0 + ep.steps as f64 * DT;
        let mut tracks: Vec<usize> = (0..r.tracks.len())
            .filter(|&i| {
                let tr = &r.tracks[i];
                tr.t_start() - pad <= t1 + DT && tr.t_end() + pad >= ep.t0 - DT
            })
            .collect();
        if let Some(k) = tracks.iter().position(|&i| i == ep.target_index) {
            tracks.remove(k);
        }
        tracks.insert(0, ep.target_index);
        let ids = tracks.iter().map(|&i| obs_id(i, ep.target_index)).collect();
        let n = tracks.len();
        Self {
            tracks,
            ids,
            target: 0,
            pos: vec![ABSENT; n],
            vel: vec![V2::ZERO; n],
        }
    }

    /// Positions (and velocities over the last 0.1 s) at time `t`.
    fn set(&mut self, r: &Recording, t: f64, pad: f64) {
        for (j, &i) in self.tracks.iter().enumerate() {
            let tr = &r.tracks[i];
            match (tr.at_padded(t, pad), tr.at_padded(t - DT, pad)) {
                (Some(p), Some(q)) => {
                    self.pos[j] = p;
                    self.vel[j] = (p - q) / DT;
                }
                (Some(p), None) => {
                    self.pos[j] = p;
                    self.vel[j] = V2::ZERO;
                }
                _ => {
                    self.pos[j] = ABSENT;
                    self.vel[j] = V2::ZERO;
                }
            }
        }
    }

    fn observe(
        &self,
        observer: &mut Observer,
        robot: &Robot,
        force_target: bool,
        out: &mut Vec<Detection>,
    ) {
        if observer.mode() == ObservationMode::Oracle {
            // Everyone present, exactly.
            out.clear();
            for j in 0..self.tracks.len() {
                if self.pos[j] != ABSENT {
                    out.push(Detection {
                        index: j,
                        id: self.ids[j],
                        pos: self.pos[j],
                        vel: Some(self.vel[j]),
                    });
                }
            }
            return;
        }
        observer.observe(
            (robot.x, robot.y, robot.theta),
            &self.pos,
            &self.vel,
            &[PERSON_RADIUS],
            &self.ids,
            Some(self.target),
            force_target,
            out,
        );
    }
}

/// FNV-1a of a scene name and target id: each episode's own detector stream.
fn episode_hash(scene: &str, target: u32) -> u64 {
    crate::episode::fnv1a(scene.bytes().chain(target.to_le_bytes()))
}

/// The benchmark's target-visibility rule for a person at `p` given a scan's raster.
fn visible_in(raster: &Raster, robot: &Robot, p: V2) -> bool {
    let local = (p - robot.pos()).rotate(-robot.theta);
    raster.target_visible(local, PERSON_RADIUS)
}

/// A replayed person's velocity at `t`: over the last 0.1 s, or the next 0.1 s at the
/// instant they appear.
fn person_velocity(tr: &crate::crowd::Track, t: f64, pad: f64) -> V2 {
    match (
        tr.at_padded(t - DT, pad),
        tr.at_padded(t, pad),
        tr.at_padded(t + DT, pad),
    ) {
        (Some(a), Some(b), _) => (b - a) / DT,
        (None, Some(b), Some(c)) => (c - b) / DT,
        _ => V2::ZERO,
    }
}

fn drive(r: &mut Robot, v: f64, omega: f64) {
    r.v = accelerate(r.v, v, ROBOT_ACC.0, ROBOT_VMAX.0, DT);
    r.omega = accelerate(r.omega, omega, ROBOT_ACC.1, ROBOT_VMAX.1, DT);
    r.x += r.v * r.theta.cos() * DT;
    r.y += r.v * r.theta.sin() * DT;
    r.theta = wrap(r.theta + r.omega * DT);
}

/// The planner's predictor (its configured model, smoothing and `auto_smooth` included) run
/// beside the controller on the same observations, scored against the recording.
struct PredictionProbe {
    tracks: TrackTable,
    preds: Predictions,
    /// The configuration whose model is scored; the probe chooses each cycle's model
    /// exactly as the planner does (`model`).
    cfg: PlannerConfig,
    model: adap_rpf::predict::noise::ModelSelector,
    dt: f32,
    steps: usize,
}

impl PredictionProbe {
    fn new(cfg: &PlannerConfig) -> Self {
        let mut tracks = TrackTable::new();
        tracks.set_max_unseen(cfg.predict.max_unseen_ms.as_secs_f32());
        Self {
            tracks,
            preds: Predictions::new(),
            cfg: *cfg,
            model: adap_rpf::predict::noise::ModelSelector::new(),
            dt: cfg.dt(),
            steps: cfg.horizon,
        }
    }

    /// Updates with the observation; returns (capacity drops, ADE sum, FDE sum, count).
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        r: &Recording,
        target: usize,
        time: Instant,
        t: f64,
        people: &[PersonObs],
        robot: Vec2,
    ) -> (u32, f64, f64, u64) {
        let rep = self.tracks.update(time, people, robot, Some(TARGET_ID));
        let cvm = self.model.select(&self.cfg, &self.tracks, time).cvm;
        self.preds.compute(
            &self.tracks,
            &cvm,
            time,
            self.dt,
            self.steps,
            Some(TARGET_ID),
        );
        let (mut ade, mut fde, mut n) = (0.0, 0.0, 0u64);
        let n_steps = self.preds.steps();
        if n_steps == 0 {
            return (rep.dropped_capacity, 0.0, 0.0, 0);
        }
        'slot: for s in 0..self.preds.len() {
            if !self.preds[s].seen {
                continue;
            }
            let id = self.preds[s].id;
            let ti = if id == TARGET_ID {
                target
            } else {
                id as usize - 1
            };
            let Some(tr) = r.tracks.get(ti) else {
                continue;
            };
            let mut sum = 0.0;
            let mut last = 0.0;
            for k in 1..=n_steps {
                let Some(truth) = tr.at(t + k as f64 * self.dt as f64) else {
                    continue 'slot;
                };
                let p = self.preds[s].path[k];
                let e = truth.dist(V2::new(p.x as f64, p.y as f64));
                sum += e;
                last = e;
            }
            ade += sum / n_steps as f64;
            fde += last;
            n += 1;
        }
        (rep.dropped_capacity, ade, fde, n)
    }
}

/// Runs one crowd episode with `ctl`; `cfg` is the configuration whose predictor is scored.
pub fn run_episode(
    r: &Recording,
    ep: &CrowdEpisode,
    mut ctl: Box<dyn Controller>,
    cfg: &PlannerConfig,
    opt: &CrowdOptions,
) -> CrowdOutcome {
    let target = ep.target_index;
    let mut robot = Robot {
        x: ep.robot.0,
        y: ep.robot.1,
        theta: ep.robot.2,
        v: 0.0,
        omega: 0.0,
    };
    let mut probe = PredictionProbe::new(cfg);
    let mut facts = Vec::with_capacity(ep.steps as usize);
    let mut frames = Vec::new();
    let mut frame_ids = Vec::new();
    let mut m = CrowdMetrics {
        bench: metrics(&[], ep.steps),
        ts: 0.0,
        contact_steps: 0,
        moving_contact: false,
        ts_no_moving_contact: 0.0,
        at_fault: false,
        at_fault_with: None,
        at_fault_person_recorded_s: 0.0,
        at_fault_local: (0.0, 0.0),
        at_fault_speed: 0.0,
        at_fault_toward: false,
        moving_contact_step: None,
        min_clearance_m: f64::INFINITY,
        max_observed: 0,
        capacity_drops: 0,
        capacity_steps: 0,
        ade_sum: 0.0,
        fde_sum: 0.0,
        pred_n: 0,
    };
    let mut visible = true;
    // Track indices in contact with the robot at the previous step.
    let mut touching: Vec<usize> = Vec::new();
    let mut touching_now: Vec<usize> = Vec::new();
    let mode = opt.observation;
    let pad = opt.edge_pad_s;
    let mut observer = Observer::new(
        mode,
        opt.observation_seed ^ episode_hash(&r.name, ep.target),
        DT,
    );
    let force = |step: u32| mode == ObservationMode::Benchmark && step < TRUE_TARGET_STEPS;
    let mut cast = Cast::new(r, ep, pad);
    let mut dets = Vec::new();
    // Benchmark and noisy: as in Follow-Bench, one tick behind (the people as they were
    // before their last move, seen from the robot's current pose); oracle: now.
    cast.set(r, ep.t0, pad);
    cast.observe(&mut observer, &robot, force(0), &mut dets);
    for step in 0..ep.steps {
        let t = ep.t0 + step as f64 * DT;
        if mode == ObservationMode::Oracle {
            cast.set(r, t, pad);
            cast.observe(&mut observer, &robot, false, &mut dets);
        }
        let people = crate::episode::to_obs(&dets);
        m.max_observed = m.max_observed.max(people.len() as u32);
        let time = Instant::from_micros(step as i64 * 100_000);
        let off = opt.reference_offset;
        let pose = Pose2::new(
            (robot.x + off * robot.theta.cos()) as f32,
            (robot.y + off * robot.theta.sin()) as f32,
            robot.theta as f32,
        );
        let (drops, a, f, n) = probe.step(r, target, time, t, &people, Vec2::new(pose.x, pose.y));
        m.capacity_drops += drops;
        m.capacity_steps += u32::from(drops > 0);
        m.ade_sum += a;
        m.fde_sum += f;
        m.pred_n += n;
        let input = Input {
            time,
            robot: pose,
            velocity: Command::new(robot.v as f32, robot.omega as f32),
            people: &people,
            target_visible: match mode {
                ObservationMode::Oracle => visible,
                _ => dets.iter().any(|d| d.index == cast.target),
            },
        };
        let t_plan = std::time::Instant::now();
        let cmd = ctl.plan(&input);
        let plan_s = t_plan.elapsed().as_secs_f64();
        drive(&mut robot, cmd.v as f64, cmd.omega as f64);
        if mode != ObservationMode::Oracle {
            cast.set(r, t, pad);
            cast.observe(&mut observer, &robot, force(step + 1), &mut dets);
        }
        let next = scene_at(r, t + DT, target, opt.edge_pad_s);
        let pos: Vec<V2> = next.iter().map(|&(_, p)| p).collect();
        let scan = lidar(&robot, &pos);
        let raster = Raster::build(&scan);
        let tpos = r.tracks[target].at(t + DT);
        visible = tpos.is_some_and(|p| visible_in(&raster, &robot, p));
        let rp = robot.pos();
        let mut contact_with = None;
        let mut fault_with = None;
        let mut nearest_ped = f64::INFINITY;
        touching_now.clear();
        for &(i, p) in &next {
            let c = footprint_distance(robot.x, robot.y, robot.theta, p) - PERSON_RADIUS;
            m.min_clearance_m = m.min_clearance_m.min(c);
            if c <= 0.0 {
                touching_now.push(i);
                if contact_with.is_none() {
                    contact_with = Some(i);
                }
                // Judged in the step the contact begins, unless the person has only just
                // appeared.
                let tr = &r.tracks[i];
                let appeared = tr.t_start() - pad.max(0.0);
                let onset = !touching.contains(&i);
                if onset && t + DT - appeared > APPEAR_GRACE_S + 1e-6 {
                    let (fault, toward) =
                        contact_at_fault(&robot, p, person_velocity(tr, t + DT, pad));
                    if fault && fault_with.is_none() {
                        fault_with = Some((i, p, toward));
                    }
                }
            }
            if i != target {
                nearest_ped = nearest_ped.min(rp.dist(p));
            }
        }
        std::mem::swap(&mut touching, &mut touching_now);
        let contact = contact_with.is_some();
        m.contact_steps += u32::from(contact);
        if contact && robot.v.abs() > AT_FAULT_SPEED && !m.moving_contact {
            m.moving_contact = true;
            m.moving_contact_step = Some(step);
        }
        facts.push(StepFacts {
            visible,
            target_dist: tpos.map_or(f64::INFINITY, |p| rp.dist(p)),
            nearest_ped,
            collision: contact,
            plan_s,
        });
        if opt.trace {
            frames.push(Frame::new(
                (robot.x, robot.y, robot.theta),
                pos.clone(),
                &scan,
                visible,
                ctl.snapshot(),
            ));
            frame_ids.push(next.iter().map(|&(i, _)| r.tracks[i].id).collect());
        }
        if let Some((i, p, toward)) = fault_with {
            m.at_fault = true;
            m.at_fault_with = Some(r.tracks[i].id);
            m.at_fault_speed = robot.v;
            m.at_fault_person_recorded_s = t + DT - r.tracks[i].t_start();
            let l = (p - robot.pos()).rotate(-robot.theta);
            m.at_fault_local = (l.x, l.y);
            m.at_fault_toward = toward;
            break;
        }
    }
    m.bench = metrics(&facts, ep.steps);
    // This run's own contact judgement (every contact, judged at its onset).
    m.bench.cv_at_fault = if m.at_fault { 0.0 } else { 1.0 };
    m.bench.cv_moving = if m.moving_contact { 0.0 } else { 1.0 };
    let last_visible = facts.last().is_some_and(|f| f.visible);
    m.ts = if last_visible && !m.at_fault {
        1.0
    } else {
        0.0
    };
    // An at-fault contact is also a moving one, so this run (which ends only at an
    // at-fault contact) decides the speed-only TSR exactly too.
    m.ts_no_moving_contact = if last_visible && !m.moving_contact {
        1.0
    } else {
        0.0
    };
    CrowdOutcome {
        metrics: m,
        frames,
        frame_ids,
    }
}

/// Runs `method` on one episode.
pub fn run_method(
    r: &Recording,
    ep: &CrowdEpisode,
    method: Method,
    base: &PlannerConfig,
    opt: &CrowdOptions,
) -> Result<CrowdOutcome, String> {
    let ctl = method.controller(base)?;
    Ok(run_episode(r, ep, ctl, &method.config(base), opt))
}
