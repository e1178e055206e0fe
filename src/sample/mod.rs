//! Adaptive trajectory sampling (paper Sec. III-B): Sobol candidates in the rear
//! semi-annulus, the five-term cost, selection, and the person-following goal trajectory.

pub mod cost;
pub(crate) mod sobol;

use crate::capacity::{MAX_HORIZON, NUM_CANDIDATES};
use crate::config::{OcclusionStep, PlannerConfig};
use crate::critic::SampleCritic;
use crate::predict::Predictions;
use crate::types::{LocalMap, Vec2};
use core::f32::consts::PI;
use sobol::SOBOL_POINTS;

/// Index of each term in [`Candidate::terms`] (= [`SampleCritic::index`]).
pub mod term {
    /// Occlusion (Eq. 5).
    pub const OCC: usize = crate::critic::SampleCritic::Occlusion.index();
    /// Proximity (Eq. 6).
    pub const PROX: usize = crate::critic::SampleCritic::Proximity.index();
    /// Distance (Eq. 8).
    pub const DIST: usize = crate::critic::SampleCritic::Distance.index();
    /// Travel (Eq. 9).
    pub const TRAV: usize = crate::critic::SampleCritic::Travel.index();
    /// Stickiness (Eq. 10).
    pub const STICK: usize = crate::critic::SampleCritic::Stickiness.index();
}

/// One evaluated candidate following point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Position, world frame.
    pub pos: Vec2,
    /// Its polar angle around the target (third component of Eq. 3).
    pub theta: f32,
    /// Unweighted cost terms, one per critic, see [`term`] and [`SampleCritic`].
    pub terms: [f32; SampleCritic::COUNT],
    /// Weighted total (Eq. 4; a disabled critic weighs zero); `f32::INFINITY` when occupied
    /// in the local map.
    pub total: f32,
    /// Not in an occupied cell and total below M.
    pub feasible: bool,
}

impl Candidate {
    /// Each critic's weighted cost w_j·J_j with the sampler's effective weights
    /// ([`SampleCritic::weights`]); their sum, in order, is [`Self::total`] (zeros for a
    /// candidate in an occupied cell).
    pub fn critic_costs(&self, cfg: &PlannerConfig) -> [f32; SampleCritic::COUNT] {
        cost::weighted_terms(&self.terms, &SampleCritic::weights(&cfg.sample))
    }
}

/// How this cycle's following point was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choice {
    /// The best of this cycle's candidates.
    Selected(usize),
    /// The previous point, kept (re-selection only every few cycles).
    Kept,
    /// The fixed relative point (ablation without adaptive sampling).
    Fixed,
    /// No candidate was feasible; the previous point is reused if there is one.
    NoFeasible,
}

/// Sampler state carried between cycles, and this cycle's evaluated candidates.
#[derive(Debug, Clone)]
pub struct Sampler {
    /// This cycle's evaluated candidates.
    candidates: heapless::Vec<Candidate, NUM_CANDIDATES>,
    /// Previous following point as an offset from the target: (d, θ_rel).
    prev_rel: Option<(f32, f32)>,
    /// Previous following point, world frame (for stickiness).
    prev_point: Option<Vec2>,
    heading: Option<f32>,
    cycles_since_select: u32,
}

/// The outcome of one sampling step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleResult {
    /// How the point was obtained.
    pub choice: Choice,
    /// The following point c*, if any.
    pub point: Option<Vec2>,
    /// Target heading φ used.
    pub heading: f32,
    /// Target speed, m/s.
    pub target_speed: f32,
}

impl Default for Sampler {
    fn default() -> Self {
        Self::new()
    }
}

impl Sampler {
    /// A sampler with no history.
    pub const fn new() -> Self {
        Self {
            candidates: heapless::Vec::new(),
            prev_rel: None,
            prev_point: None,
            heading: None,
            cycles_since_select: 0,
        }
    }

    /// Forgets the previous point and heading (for example when the target changes).
    pub fn reset(&mut self) {
        self.prev_rel = None;
        self.prev_point = None;
        self.heading = None;
        self.cycles_since_select = 0;
        self.candidates.clear();
    }

    /// The candidates evaluated by the last [`Sampler::step`]: one when the point was kept
    /// or fixed, `sample.candidates` when the sampler selected (indices as in
    /// [`Choice::Selected`]); empty after [`Sampler::reset`].
    #[inline]
    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    /// The candidate this cycle's `choice` refers to (`None` for [`Choice::NoFeasible`]).
    pub fn chosen(&self, choice: Choice) -> Option<&Candidate> {
        match choice {
            Choice::Selected(i) => self.candidates.get(i),
            Choice::Kept | Choice::Fixed => self.candidates.first(),
            Choice::NoFeasible => None,
        }
    }

    /// The target's heading φ (Eq. 1 on the current and the predicted next position, i.e.
    /// the direction of the CVM velocity); kept from the last cycle when the target stands
    /// still, and toward the target from the robot before any motion was seen.
    fn update_heading(
        &mut self,
        cfg: &PlannerConfig,
        vel: Vec2,
        p_target: Vec2,
        robot: Vec2,
    ) -> f32 {
        if vel.norm() >= cfg.predict.still_speed.max(1e-3) {
            let phi = cost::heading(Vec2::zeros(), vel);
            self.heading = Some(phi);
            phi
        } else if let Some(phi) = self.heading {
            phi
        } else {
            let d = p_target - robot;
            if d.norm() > 1e-3 {
                cost::heading(robot, p_target)
            } else {
                0.0
            }
        }
    }

    /// Scores a point `c` against the scene (Eq. 4–10). `sample_preds` are the predictions
    /// the sampling stage may use (frozen in the no-prediction ablations).
    fn evaluate(
        &self,
        cfg: &PlannerConfig,
        c: Vec2,
        theta: f32,
        preds: &Predictions,
        target: usize,
        robot: Vec2,
        map: Option<&LocalMap>,
    ) -> Candidate {
        let s = &cfg.sample;
        if map.is_some_and(|m| m.is_occupied(c)) {
            return Candidate {
                pos: c,
                theta,
                terms: [0.0; 5],
                total: f32::INFINITY,
                feasible: false,
            };
        }
        let n = preds.steps().max(1);
        let k_arr = cost::arrival_step(c, robot, s.v_assumed, cfg.dt(), n) + 1;
        let k_occ = match s.occlusion_step {
            OcclusionStep::Horizon => n,
            OcclusionStep::Arrival => k_arr,
        };
        let p_target_now = preds[target].path[0];
        let p_target_occ = preds[target].path[k_occ];
        let cam = if s.camera_follows_target {
            c + (p_target_occ - p_target_now)
        } else {
            c
        };

        let tbox = cost::project_cylinder(
            cam,
            s.camera_height,
            p_target_occ,
            s.person_radius,
            s.person_height,
        );
        let target_range = (p_target_occ - cam).norm();
        let mut iou_sum = 0.0;
        let mut peds = 0u32;
        let mut d_min = f32::INFINITY;
        for j in preds.pedestrians() {
            peds += 1;
            let q = preds[j].path[k_occ];
            if !(s.skip_behind_target && (q - cam).norm() > target_range) {
                let pbox = cost::project_cylinder(
                    cam,
                    s.camera_height,
                    q,
                    s.person_radius,
                    s.person_height,
                );
                iou_sum += cost::iou(&tbox, &pbox);
            }
            d_min = d_min.min((preds[j].path[k_arr] - c).norm());
        }
        let occ = if peds > 0 { iou_sum / peds as f32 } else { 0.0 };
        let terms = [
            occ,
            cost::proximity(d_min, s.d_max, s.prox_eps, s.big_m),
            cost::distance(c, p_target_now, s.d_star),
            cost::travel(c, robot),
            cost::stickiness(c, self.prev_point),
        ];
        let w = SampleCritic::weights(s);
        let total = cost::total_cost(&terms, &w);
        Candidate {
            pos: c,
            theta,
            terms,
            total,
            feasible: total.is_finite() && total < s.big_m,
        }
    }

    /// Chooses this cycle's following point. `preds` must contain the target.
    pub fn step(
        &mut self,
        cfg: &PlannerConfig,
        preds: &Predictions,
        target: usize,
        robot: Vec2,
        map: Option<&LocalMap>,
    ) -> SampleResult {
        let vel = preds[target].velocity;
        let p_t = preds[target].path[0];
        let phi = self.update_heading(cfg, vel, p_t, robot);
        let mut result = SampleResult {
            choice: Choice::NoFeasible,
            point: None,
            heading: phi,
            target_speed: vel.norm(),
        };
        self.candidates.clear();

        if !cfg.ablation.adaptive_sampling {
            let th = phi + PI;
            let c = cost::candidate(p_t, cfg.sample.d_star, th);
            let fixed = self.evaluate(cfg, c, th, preds, target, robot, map);
            self.keep_one(fixed);
            result.choice = Choice::Fixed;
            result.point = Some(c);
            self.remember(c, p_t, phi);
            return result;
        }

        // Keep the previous point (as an offset from the target) between re-selections,
        // while it is still feasible and the robot is near it.
        if let Some((d, rel)) = self.prev_rel {
            let th = phi + rel;
            let c = cost::candidate(p_t, d, th);
            if self.cycles_since_select < cfg.sample.reselect_every
                && (c - robot).norm() <= cfg.sample.reselect_distance
            {
                let kept = self.evaluate(cfg, c, th, preds, target, robot, map);
                if kept.feasible {
                    self.cycles_since_select += 1;
                    self.keep_one(kept);
                    result.choice = Choice::Kept;
                    result.point = Some(c);
                    self.prev_point = Some(c);
                    return result;
                }
            }
        }

        let s = &cfg.sample;
        let mut best: Option<usize> = None;
        for (i, &u) in SOBOL_POINTS.iter().take(s.candidates).enumerate() {
            let (r, th) = cost::polar(u, phi, s.r_min, s.r_max);
            let c = cost::candidate(p_t, r, th);
            let cand = self.evaluate(cfg, c, th, preds, target, robot, map);
            if self.candidates.push(cand).is_err() {
                break;
            }
            if cand.feasible && best.is_none_or(|b| cand.total < self.candidates[b].total) {
                best = Some(i);
            }
        }
        match best {
            Some(b) => {
                let c = self.candidates[b].pos;
                result.choice = Choice::Selected(b);
                result.point = Some(c);
                self.remember(c, p_t, phi);
            }
            None => {
                // Nothing feasible: keep the last offset if there is one (the planner reports it).
                result.choice = Choice::NoFeasible;
                result.point = self
                    .prev_rel
                    .map(|(d, rel)| cost::candidate(p_t, d, phi + rel));
                self.cycles_since_select = cfg.sample.reselect_every; // re-select next cycle
            }
        }
        result
    }

    fn keep_one(&mut self, c: Candidate) {
        self.candidates.clear();
        // Cannot fail: the capacity is at least one.
        let _ = self.candidates.push(c);
    }

    fn remember(&mut self, c: Vec2, p_t: Vec2, phi: f32) {
        let off = c - p_t;
        self.prev_rel = Some((off.norm(), libm::atan2f(off.y, off.x) - phi));
        self.prev_point = Some(c);
        self.cycles_since_select = 1;
    }
}

/// The person-following goal trajectory (paper Sec. III-B.3): with d = |c* − p_t| and
/// θ_rel = ∠(c* − p_t) − φ, g_k = p̂_target(t + k·dt) + d·(cos(φ_k + θ_rel), sin(φ_k + θ_rel))
/// for k = 1..N. Under CVM φ_k = φ, so this is the target's predicted path shifted by
/// c* − p_t. `target_path[k]` is p̂_target(t + k·dt); `out[k − 1]` receives g_k.
pub fn goal_trajectory(
    target_path: &[Vec2; MAX_HORIZON + 1],
    point: Vec2,
    steps: usize,
    out: &mut [Vec2; MAX_HORIZON],
) {
    let off = point - target_path[0];
    for k in 1..=steps.min(MAX_HORIZON) {
        out[k - 1] = target_path[k] + off;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::VelocityEstimator;
    use crate::predict::{ConstantVelocity, TrackTable};
    use crate::types::{Instant, PersonObs};

    /// Where the target (id 1) starts.
    const T0: Vec2 = Vec2::new(1.0, 0.5);

    /// The target at [`T0`] walking +x at `speed`, one person (id 2) standing at `T0 +
    /// ped`; predictions over the default horizon (2.5 s).
    fn scene(cfg: &PlannerConfig, speed: f32, ped: Vec2) -> Predictions {
        let mut table = TrackTable::new();
        let now = Instant::from_millis(0);
        let q = T0 + ped;
        let seen = [
            PersonObs::new(1, T0.x, T0.y).with_velocity(speed, 0.0),
            PersonObs::new(2, q.x, q.y).with_velocity(0.0, 0.0),
        ];
        table.update(now, &seen, Vec2::zeros(), Some(1));
        let cvm =
            ConstantVelocity::new(VelocityEstimator::EndPoints, 8).with_reported_velocity(true);
        let mut preds = Predictions::new();
        preds.compute(&table, &cvm, now, cfg.dt(), cfg.horizon, Some(1));
        preds
    }

    /// The occlusion term of the candidate at `T0 + c`.
    fn occlusion(cfg: &PlannerConfig, preds: &Predictions, c: Vec2) -> f32 {
        let target = preds.target().unwrap();
        Sampler::new()
            .evaluate(
                cfg,
                T0 + c,
                PI,
                preds,
                target,
                T0 - Vec2::new(3.0, 0.0),
                None,
            )
            .terms[term::OCC]
    }

    #[test]
    fn the_occlusion_camera_can_follow_the_target_along_its_prediction() {
        let fixed = PlannerConfig::default();
        let mut moving = fixed;
        moving.sample.camera_follows_target = true;
        let occ = |cfg: &PlannerConfig, speed: f32, ped: (f32, f32), c: (f32, f32)| {
            occlusion(
                cfg,
                &scene(cfg, speed, Vec2::new(ped.0, ped.1)),
                Vec2::new(c.0, c.1),
            )
        };
        // Offsets from the target's start; it walks 2.5 m along +x by t + N.
        // Someone standing 1 m ahead of a candidate straight behind the walking target:
        // in the candidate's line of sight to the target's predicted position, behind the
        // camera that has moved on with the target.
        assert!(occ(&fixed, 1.0, (-0.5, 0.0), (-1.5, 0.0)) > 0.03);
        assert_eq!(occ(&moving, 1.0, (-0.5, 0.0), (-1.5, 0.0)), 0.0);
        // A candidate 2.5 m to the target's left: the moved camera (2.5, 2.5) looks
        // straight down at the target (2.5, 0) past someone standing at (2.5, 1.2); from
        // the candidate itself they stand well to the side of the target.
        assert_eq!(occ(&fixed, 1.0, (2.5, 1.2), (0.0, 2.5)), 0.0);
        assert!(occ(&moving, 1.0, (2.5, 1.2), (0.0, 2.5)) > 0.1);
        // A standing target: the camera does not move, the same cost either way.
        let still = occ(&fixed, 0.0, (-0.5, 0.3), (-1.5, 0.0));
        assert!(still > 0.1);
        assert_eq!(occ(&moving, 0.0, (-0.5, 0.3), (-1.5, 0.0)), still);
    }
}
