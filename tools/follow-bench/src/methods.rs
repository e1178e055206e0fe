//! The compared methods, all built from the `adap_rpf` library: the planner itself under its
//! ablation switches, and two baselines whose goal differs from the sampler's (a Kalman
//! fixed-point follower and a predefined-points follower), tracked by the library's MPPI.

use crate::geom::V2;
use adap_rpf::capacity::{MAX_HORIZON, MAX_KEEPOUTS};
use adap_rpf::critic::MppiCritic;
use adap_rpf::mppi::{KeepOut, Mppi, Sight};
use adap_rpf::predict::{Predictions, TrackTable};
use adap_rpf::sample::goal_trajectory;
use adap_rpf::{Command, Instant, Observation, PersonObs, Planner, PlannerConfig, Pose2, Vec2};

/// A method of the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum Method {
    /// Full Adap-RPF (the planner's configuration as given).
    AdapRpf,
    /// Ablation 1: fixed relative following point, MPPI with prediction.
    AblFixedPoint,
    /// Ablation 2: no prediction anywhere.
    AblNoPrediction,
    /// Ablation 3: prediction in MPPI only.
    AblPredMppiOnly,
    /// Ablation 4: prediction in sampling only.
    AblPredSamplingOnly,
    /// Fixed point 1.8 m behind a Kalman-predicted target, tracked by our MPPI (the idea
    /// of the benchmark's RDA-Traj baseline, not its ADMM/convex MPC).
    KfFixedPoint,
    /// A few predefined points behind the target, first free one wins (Vu / Hoeller
    /// style), tracked by our MPPI.
    PredefinedPoints,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 7] = [
        Method::AdapRpf,
        Method::AblFixedPoint,
        Method::AblNoPrediction,
        Method::AblPredMppiOnly,
        Method::AblPredSamplingOnly,
        Method::KfFixedPoint,
        Method::PredefinedPoints,
    ];

    /// Short key used on the command line and in results.json.
    pub fn key(self) -> &'static str {
        match self {
            Method::AdapRpf => "adap-rpf",
            Method::AblFixedPoint => "abl-fixed-point",
            Method::AblNoPrediction => "abl-no-prediction",
            Method::AblPredMppiOnly => "abl-pred-mppi-only",
            Method::AblPredSamplingOnly => "abl-pred-sampling-only",
            Method::KfFixedPoint => "kf-fixed-point",
            Method::PredefinedPoints => "predefined-points",
        }
    }

    /// Honest human-readable name.
    pub fn label(self) -> &'static str {
        match self {
            Method::AdapRpf => "Adap-RPF (full)",
            Method::AblFixedPoint => "ablation: fixed point, MPPI with prediction",
            Method::AblNoPrediction => "ablation: no prediction anywhere",
            Method::AblPredMppiOnly => "ablation: prediction in MPPI only",
            Method::AblPredSamplingOnly => "ablation: prediction in sampling only",
            Method::KfFixedPoint => "fixed-point+KF (RDA-Traj-like), our MPPI",
            Method::PredefinedPoints => "predefined points (Vu/Hoeller-like), our MPPI",
        }
    }

    /// Parses a key.
    pub fn parse(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.key() == s)
    }

    /// The planner configuration of this method, from the base configuration.
    pub fn config(self, base: &PlannerConfig) -> PlannerConfig {
        let mut c = *base;
        let ab = &mut c.ablation;
        match self {
            Method::AblFixedPoint => ab.adaptive_sampling = false,
            Method::AblNoPrediction => {
                ab.predict_in_sampling = false;
                ab.predict_in_mppi = false;
            }
            Method::AblPredMppiOnly => ab.predict_in_sampling = false,
            Method::AblPredSamplingOnly => ab.predict_in_mppi = false,
            _ => {}
        }
        c
    }

    /// A fresh controller for one episode.
    pub fn controller(self, base: &PlannerConfig) -> Result<Box<dyn Controller>, String> {
        let cfg = self.config(base);
        let planner = Planner::new(cfg).map_err(|e| e.to_string())?;
        Ok(match self {
            Method::KfFixedPoint => Box::new(KfFollower::new(cfg)),
            Method::PredefinedPoints => Box::new(PredefinedFollower::new(cfg)),
            _ => Box::new(AdapController {
                planner: Box::new(planner),
            }),
        })
    }
}

/// What a controller planned, for the renderer.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Snapshot {
    /// Candidate following points and whether each was feasible.
    pub candidates: Vec<(V2, bool)>,
    /// The chosen following point.
    pub point: Option<V2>,
    /// The goal trajectory.
    pub goals: Vec<V2>,
    /// The optimal MPPI rollout.
    pub rollout: Vec<V2>,
    /// The planner's status (empty for the baselines).
    pub status: String,
}

/// One step's input to a controller.
#[derive(Debug, Clone, Copy)]
pub struct Input<'a> {
    /// Simulation time of the step.
    pub time: Instant,
    /// Robot pose.
    pub robot: Pose2,
    /// The robot's velocity (v, ω), as its wheel odometry would measure it.
    pub velocity: Command,
    /// Everyone observed (target id 0, pedestrians 1..).
    pub people: &'a [PersonObs],
    /// Was the target visible at the last step (benchmark rule)?
    pub target_visible: bool,
}

/// A person-following controller.
pub trait Controller: Send {
    /// Plans one step.
    fn plan(&mut self, input: &Input<'_>) -> Command;
    /// What the last step planned.
    fn snapshot(&self) -> Snapshot;
}

/// A controller that drives one fixed command whatever it is told (tests of the
/// benchmarks' physics and contact rules).
#[derive(Debug, Clone, Copy)]
pub struct Constant(pub Command);

impl Controller for Constant {
    fn plan(&mut self, _: &Input<'_>) -> Command {
        self.0
    }
    fn snapshot(&self) -> Snapshot {
        Snapshot::default()
    }
}

/// The target's track id in every observation.
pub const TARGET_ID: u32 = 0;

fn v2(p: Vec2) -> V2 {
    V2::new(p.x as f64, p.y as f64)
}

struct AdapController {
    planner: Box<Planner>,
}

impl Controller for AdapController {
    fn plan(&mut self, i: &Input<'_>) -> Command {
        // The base's velocity: the guard models the stop from it.
        self.planner.set_measured_velocity(i.velocity);
        self.planner
            .update(&Observation {
                time: i.time,
                robot: i.robot,
                target_id: Some(TARGET_ID),
                people: i.people,
                map: None,
            })
            .command
    }

    fn snapshot(&self) -> Snapshot {
        let d = self.planner.diagnostics();
        let s = self.planner.sampler();
        let m = self.planner.mppi();
        Snapshot {
            candidates: s
                .candidates()
                .iter()
                .map(|c| (v2(c.pos), c.feasible))
                .collect(),
            point: d.point.map(v2),
            goals: d.goals[..d.steps].iter().map(|&g| v2(g)).collect(),
            rollout: if d.steps > 0 {
                m.optimal()
                    .iter()
                    .map(|p| V2::new(p.x as f64, p.y as f64))
                    .collect()
            } else {
                vec![]
            },
            status: format!("{:?}", d.status),
        }
    }
}

/// Shared pieces of the two baselines: CVM predictions of everyone and the MPPI tracker.
struct Tracker {
    cfg: PlannerConfig,
    tracks: TrackTable,
    preds: Predictions,
    mppi: Box<Mppi>,
    goals: [Vec2; MAX_HORIZON],
    steps: usize,
    heading: Option<f32>,
    /// The running estimates its prediction model is chosen from, as the planner's.
    model: adap_rpf::predict::noise::ModelSelector,
}

impl Tracker {
    fn new(cfg: PlannerConfig) -> Self {
        let mut tracks = TrackTable::new();
        tracks.set_max_unseen(cfg.predict.max_unseen_ms.as_secs_f32());
        // The same track lifetimes as the planner's, so that the baselines keep an unseen
        // target as long as it does.
        tracks.set_target_max_unseen(cfg.occlusion.target_max_unseen().as_secs_f32());
        Self {
            cfg,
            tracks,
            preds: Predictions::new(),
            mppi: Box::new(Mppi::new(cfg.mppi.seed)),
            goals: [Vec2::zeros(); MAX_HORIZON],
            steps: 0,
            heading: None,
            model: adap_rpf::predict::noise::ModelSelector::new(),
        }
    }

    /// Updates tracks and predictions; returns the target's slot.
    fn observe(&mut self, i: &Input<'_>) -> Option<usize> {
        let robot = Vec2::new(i.robot.x, i.robot.y);
        self.tracks.update(i.time, i.people, robot, Some(TARGET_ID));
        // The planner's predictions, `predict.auto_smooth` and the velocity check included.
        let cvm = self.model.select(&self.cfg, &self.tracks, i.time).cvm;
        self.preds.compute(
            &self.tracks,
            &cvm,
            i.time,
            self.cfg.dt(),
            self.cfg.horizon,
            Some(TARGET_ID),
        );
        self.preds.target()
    }

    /// The target's heading from its CVM velocity (kept while it stands still).
    fn heading(&mut self, t: usize, robot: Vec2) -> f32 {
        let v = self.preds[t].velocity;
        if v.norm() > self.cfg.predict.still_speed.max(1e-3) {
            self.heading = Some(v.y.atan2(v.x));
        }
        self.heading.unwrap_or_else(|| {
            let d = self.preds[t].path[0] - robot;
            d.y.atan2(d.x)
        })
    }

    /// Tracks `self.goals` with MPPI, keeping clear of the pedestrians and the target with
    /// the same keep-outs the planner builds (encroachment, target clearance and, when
    /// configured, the steeper collision keep-out around everyone), the line of sight to
    /// the predicted target when `mppi.sight_radius` is set (off by default), and the
    /// planner's speed-and-separation guard on the command.
    fn solve(&mut self, robot: Pose2, velocity: Command) -> Command {
        let cfg = self.cfg;
        self.steps = cfg.horizon;
        let m = &cfg.mppi;
        let w_collision = MppiCritic::Collision.effective_weight(m);
        let collision = m.collision_radius > 0.0 && w_collision > 0.0;
        let mut keep: Vec<KeepOut<'_>> = Vec::with_capacity(MAX_KEEPOUTS);
        let ko = |path, radius, critic: MppiCritic| KeepOut {
            path,
            radius,
            weight: critic.effective_weight(m),
            critic,
        };
        for j in self.preds.pedestrians() {
            keep.push(ko(&self.preds[j].path, m.d_safe, MppiCritic::Encroachment));
            if collision {
                keep.push(ko(
                    &self.preds[j].path,
                    m.collision_radius,
                    MppiCritic::Collision,
                ));
            }
        }
        if let Some(t) = self.preds.target() {
            keep.push(ko(
                &self.preds[t].path,
                m.target_clearance,
                MppiCritic::TargetClearance,
            ));
            if collision {
                keep.push(ko(
                    &self.preds[t].path,
                    m.collision_radius,
                    MppiCritic::Collision,
                ));
            }
        }
        // The planner's line-of-sight term too, to the predicted target (off by default).
        let sight = self
            .preds
            .target()
            .and_then(|t| Sight::new(&cfg, &self.preds[t].path));
        let cmd = self
            .mppi
            .solve(&cfg, robot, &self.goals, &keep, sight.as_ref());
        drop(keep);
        // The same speed-and-separation guard as the planner's (`adap_rpf::guard`): a
        // safety layer of the robot, not part of either method.
        adap_rpf::guard::limit_command(
            &cfg.guard,
            &robot,
            m.body_offset,
            velocity,
            cmd,
            &self.preds,
        )
        .command
    }

    fn rollout(&self) -> Vec<V2> {
        self.mppi
            .optimal()
            .iter()
            .map(|p| V2::new(p.x as f64, p.y as f64))
            .collect()
    }
}

/// Constant-velocity Kalman filter on (x, y, vx, vy) with the benchmark's RDA-Traj noise
/// settings (P0 0.1², R 0.5², Q 0.05²).
#[derive(Debug, Clone)]
pub struct Kalman {
    /// State (x, y, vx, vy).
    pub x: [f64; 4],
    /// Covariance P of the state.
    pub p: [[f64; 4]; 4],
    init: bool,
}

impl Default for Kalman {
    fn default() -> Self {
        Self::new()
    }
}

impl Kalman {
    /// An uninitialised filter.
    pub fn new() -> Self {
        Self {
            x: [0.0; 4],
            p: [[0.0; 4]; 4],
            init: false,
        }
    }

    /// One predict + update with measurement `z` after `dt` seconds.
    pub fn step(&mut self, z: V2, dt: f64) {
        let (p0, r, q) = (0.1f64.powi(2), 0.5f64.powi(2), 0.05f64.powi(2));
        if !self.init {
            self.x = [z.x, z.y, 0.0, 0.0];
            self.p = [[0.0; 4]; 4];
            for i in 0..4 {
                self.p[i][i] = p0;
            }
            self.init = true;
            return;
        }
        // Predict: x = F x, P = F P Fᵀ + Q.
        let f = [
            [1.0, 0.0, dt, 0.0],
            [0.0, 1.0, 0.0, dt],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let mut x = [0.0; 4];
        for i in 0..4 {
            x[i] = (0..4).map(|j| f[i][j] * self.x[j]).sum();
        }
        let mut fp = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                fp[i][j] = (0..4).map(|k| f[i][k] * self.p[k][j]).sum();
            }
        }
        let mut p = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                p[i][j] =
                    (0..4).map(|k| fp[i][k] * f[j][k]).sum::<f64>() + if i == j { q } else { 0.0 };
            }
        }
        // Update with H = [I 0]: S = P[0..2][0..2] + R, K = P[:, 0..2] S⁻¹.
        let s = [[p[0][0] + r, p[0][1]], [p[1][0], p[1][1] + r]];
        let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
        if det.abs() < 1e-12 {
            self.x = x;
            self.p = p;
            return;
        }
        let si = [
            [s[1][1] / det, -s[0][1] / det],
            [-s[1][0] / det, s[0][0] / det],
        ];
        let mut k = [[0.0; 2]; 4];
        for i in 0..4 {
            for j in 0..2 {
                k[i][j] = p[i][0] * si[0][j] + p[i][1] * si[1][j];
            }
        }
        let y = [z.x - x[0], z.y - x[1]];
        for i in 0..4 {
            x[i] += k[i][0] * y[0] + k[i][1] * y[1];
        }
        let mut np = p;
        for i in 0..4 {
            for j in 0..4 {
                np[i][j] = p[i][j] - (k[i][0] * p[0][j] + k[i][1] * p[1][j]);
            }
        }
        self.x = x;
        self.p = np;
    }

    /// Predicted position `t` seconds ahead.
    pub fn predict(&self, t: f64) -> V2 {
        V2::new(self.x[0] + self.x[2] * t, self.x[1] + self.x[3] * t)
    }
}

/// Fixed point 1.8 m behind the KF-predicted target on the line from the robot, one goal
/// per predicted step (20 steps, 2 s; held beyond); when the target is not visible, a goal
/// 0.2 m behind its predicted position at +2 s. Tracked by the library's MPPI. Our
/// addition: a goal is never closer than 1.8 m to the target's current position.
struct KfFollower {
    tr: Tracker,
    kf: Kalman,
}

impl KfFollower {
    fn new(cfg: PlannerConfig) -> Self {
        Self {
            tr: Tracker::new(cfg),
            kf: Kalman::new(),
        }
    }
}

impl Controller for KfFollower {
    fn plan(&mut self, i: &Input<'_>) -> Command {
        let Some(t) = self.tr.observe(i) else {
            return Command::ZERO;
        };
        let z = v2(self.tr.preds[t].path[0]);
        self.kf.step(z, self.tr.cfg.dt() as f64);
        let robot = V2::new(i.robot.x as f64, i.robot.y as f64);
        let dt = self.tr.cfg.dt() as f64;
        let n = self.tr.cfg.horizon;
        for k in 1..=n {
            let g = if i.target_visible {
                let p = self.kf.predict(k.min(20) as f64 * dt);
                let d = p - robot;
                let l = d.norm();
                let g = if l > 1.8 { p - d / l * 1.8 } else { robot };
                // Our addition: never closer than 1.8 m to where the target is now (the
                // slow KF keeps predicting motion after the target stops).
                let dz = z - robot;
                if g.dist(z) < 1.8 && dz.norm() > 1e-6 {
                    z - dz / dz.norm() * 1.8
                } else {
                    g
                }
            } else {
                let p = self.kf.predict(2.0);
                let v = V2::new(self.kf.x[2], self.kf.x[3]);
                let l = v.norm();
                if l > 1e-3 {
                    p - v / l * 0.2
                } else {
                    p
                }
            };
            self.tr.goals[k - 1] = Vec2::new(g.x as f32, g.y as f32);
        }
        self.tr.solve(i.robot, i.velocity)
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            candidates: vec![],
            point: self.tr.goals[..self.tr.steps].first().map(|&g| v2(g)),
            goals: self.tr.goals[..self.tr.steps]
                .iter()
                .map(|&g| v2(g))
                .collect(),
            rollout: self.tr.rollout(),
            status: String::new(),
        }
    }
}

/// Predefined candidate points around the target (distance, angle from its heading).
pub const PREDEFINED: [(f32, f32); 5] = [
    (1.5, std::f32::consts::PI),
    (1.5, std::f32::consts::PI - std::f32::consts::FRAC_PI_6),
    (1.5, std::f32::consts::PI + std::f32::consts::FRAC_PI_6),
    (1.5, std::f32::consts::PI - std::f32::consts::FRAC_PI_3),
    (1.5, std::f32::consts::PI + std::f32::consts::FRAC_PI_3),
];

/// A few predefined points behind the target; the first one that is free (no pedestrian
/// within 1 m) and has a clear line of sight to the target (no pedestrian within 0.4 m of
/// the segment) wins; otherwise the point straight behind. The goal trajectory is the
/// target's CVM path shifted by the point's offset, tracked by the library's MPPI.
struct PredefinedFollower {
    tr: Tracker,
    cands: Vec<(V2, bool)>,
    point: Option<V2>,
}

impl PredefinedFollower {
    fn new(cfg: PlannerConfig) -> Self {
        Self {
            tr: Tracker::new(cfg),
            cands: vec![],
            point: None,
        }
    }
}

fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 > 1e-9 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

impl Controller for PredefinedFollower {
    fn plan(&mut self, i: &Input<'_>) -> Command {
        let Some(t) = self.tr.observe(i) else {
            return Command::ZERO;
        };
        let robot = Vec2::new(i.robot.x, i.robot.y);
        let phi = self.tr.heading(t, robot);
        let pt = self.tr.preds[t].path[0];
        self.cands.clear();
        let mut chosen = None;
        for &(d, a) in &PREDEFINED {
            let c = pt + Vec2::new((phi + a).cos(), (phi + a).sin()) * d;
            let free = self.tr.preds.pedestrians().all(|j| {
                let q = self.tr.preds[j].path[0];
                (q - c).norm() > 1.0 && seg_dist(q, c, pt) > 0.4
            });
            self.cands.push((v2(c), free));
            if free && chosen.is_none() {
                chosen = Some(c);
            }
        }
        let c = chosen.unwrap_or_else(|| {
            pt + Vec2::new((phi + PREDEFINED[0].1).cos(), (phi + PREDEFINED[0].1).sin())
                * PREDEFINED[0].0
        });
        self.point = Some(v2(c));
        goal_trajectory(
            &self.tr.preds[t].path,
            c,
            self.tr.cfg.horizon,
            &mut self.tr.goals,
        );
        self.tr.solve(i.robot, i.velocity)
    }

    fn snapshot(&self) -> Snapshot {
        Snapshot {
            candidates: self.cands.clone(),
            point: self.point,
            goals: self.tr.goals[..self.tr.steps]
                .iter()
                .map(|&g| v2(g))
                .collect(),
            rollout: self.tr.rollout(),
            status: String::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kalman_learns_a_constant_velocity() {
        let mut kf = Kalman::new();
        for k in 0..60 {
            kf.step(V2::new(0.1 * k as f64, 2.0), 0.1);
        }
        assert!((kf.x[2] - 1.0).abs() < 0.05, "{:?}", kf.x);
        assert!(kf.x[3].abs() < 0.05);
        let p = kf.predict(2.0);
        assert!((p.x - 7.9).abs() < 0.15, "{p:?}");
    }

    #[test]
    fn method_keys_round_trip() {
        for m in Method::ALL {
            assert_eq!(Method::parse(m.key()), Some(m));
        }
        assert_eq!(Method::parse("nope"), None);
    }
}
