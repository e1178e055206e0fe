//! Prediction-aware MPPI (paper Sec. III-C; Williams et al. 2017).
//!
//! Data layout: every per-sample quantity is a `[f32; MAX_SAMPLES]` array (structure of
//! arrays), and one pass per horizon step updates all samples' states and accumulates their
//! costs ([`kernel`]), so that the compiler vectorises across samples.

pub mod kernel;
pub mod map;
pub mod model;
pub mod noise;

use crate::capacity::{MAX_HORIZON, MAX_KEEPOUTS, MAX_SAMPLES};
use crate::config::{PlannerConfig, RestartSeed};
use crate::critic::MppiCritic;
use crate::types::{Command, LocalMap, Pose2, Vec2};
use map::MapField;
use noise::{SplitMix64, BANK_LEN};

/// A circular region the rollouts are pushed out of, over the horizon: cost
/// `weight·max(0, radius² − |p_k − centre_k|²)` at every step (paper Eq. 14 with its weight).
#[derive(Debug, Clone, Copy)]
pub struct KeepOut<'a> {
    /// Predicted centre at steps 0..=N (index 0 = now).
    pub path: &'a [Vec2; MAX_HORIZON + 1],
    /// Radius, m.
    pub radius: f32,
    /// Weight (the critic's effective weight; zero skips the region).
    pub weight: f32,
    /// The critic whose cost this is (for the optimal rollout's per-critic breakdown).
    pub critic: MppiCritic,
}

/// The line of sight kept to the target ([`MppiCritic::Sight`], not in the paper): at every
/// step, each person given with an encroachment keep-out (the pedestrians; the target's is
/// its clearance) who stands between the rollout and the target's predicted position costs
/// `weight·`[`model::sight_cost`] with radius `radius`.
#[derive(Debug, Clone, Copy)]
pub struct Sight<'a> {
    /// The target's predicted position at steps 0..=N (index 0 = now).
    pub target: &'a [Vec2; MAX_HORIZON + 1],
    /// Distance from the sight line within which a pedestrian costs, m.
    pub radius: f32,
    /// Weight (the critic's effective weight).
    pub weight: f32,
}

impl<'a> Sight<'a> {
    /// The configured line of sight to `target`, or `None` when the term is off (radius
    /// or effective weight zero).
    pub fn new(cfg: &PlannerConfig, target: &'a [Vec2; MAX_HORIZON + 1]) -> Option<Self> {
        let weight = MppiCritic::Sight.effective_weight(&cfg.mppi);
        let radius = cfg.mppi.sight_radius;
        (weight > 0.0 && radius > 0.0).then_some(Self {
            target,
            radius,
            weight,
        })
    }

    /// Who can stand in the line of sight: the people given with an encroachment keep-out
    /// (the pedestrians; the target's own zone is its clearance). The one rule the kernel
    /// and the exact rollout share.
    pub(crate) fn occluders<'k>(
        keepouts: &'k [KeepOut<'k>],
    ) -> impl Iterator<Item = &'k KeepOut<'k>> + 'k {
        keepouts
            .iter()
            .filter(|k| k.critic == MppiCritic::Encroachment)
    }
}

/// Work counters and costs of one MPPI solve.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MppiStats {
    /// Samples rolled out.
    pub samples: u32,
    /// Horizon steps.
    pub steps: u32,
    /// Keep-out regions given.
    pub keepouts: u32,
    /// (keep-out, step) pairs evaluated after pruning the unreachable ones.
    pub keepout_steps: u32,
    /// Lowest sample cost (of the group whose plan was kept, see [`Self::restarted`]).
    pub min_cost: f32,
    /// Cost of the optimal (updated nominal) rollout: its stage costs without the MPPI
    /// control-cost term.
    pub optimal_cost: f32,
    /// That cost per critic, [`MppiCritic::ALL`]'s order (each accumulated over the steps
    /// on its own; their sum equals [`Self::optimal_cost`] up to rounding).
    pub optimal_critics: [f32; MppiCritic::COUNT],
    /// Effective sample size 1/Σw² of the softmax weights (of the group kept).
    pub effective_samples: f32,
    /// Occupied map cells in the rollouts' map keep-out (all of the map's; 0 = no map term).
    pub map_cells: u32,
    /// Steps at which the map keep-out was evaluated (the others were pruned exactly).
    pub map_steps: u32,
    /// The result came from the restart's group (`mppi.restart_samples`), not the warm
    /// start's.
    pub restarted: bool,
}

/// The restart's optimal rollout replaces the warm start's when, given each as (total
/// cost, keep-out cost), it costs at least the fraction `margin` less in total,
/// `restart < warm·(1 − margin)` (a margin keeps the plan from flipping between two nearly
/// equal ways round), and comes no closer to people or obstacles: its keep-out cost is not
/// higher. The restart can only shorten the way, never trade clearance for it. Not in the
/// paper.
pub fn restart_wins(restart: (f32, f32), warm: (f32, f32), margin: f32) -> bool {
    restart.0 < warm.0 * (1.0 - margin) && restart.1 <= warm.1
}

/// A restart group's result and plan, kept while the other seed's group is solved.
#[derive(Clone, Copy)]
struct Restart {
    result: GroupResult,
    u_v: [f32; MAX_HORIZON],
    u_w: [f32; MAX_HORIZON],
    optimal: [Pose2; MAX_HORIZON + 1],
}

/// What one group of samples of a solve gave ([`Mppi::solve`]).
#[derive(Debug, Clone, Copy)]
struct GroupResult {
    /// (keep-out, step) pairs evaluated.
    pruned: u32,
    /// Steps at which the map was looked up.
    map_steps: u32,
    /// Lowest sample cost.
    min_cost: f32,
    /// Effective sample size.
    ess: f32,
    /// Cost of the updated sequence's exact rollout (no control-cost term).
    optimal_cost: f32,
    /// That cost per critic.
    optimal_critics: [f32; MppiCritic::COUNT],
}

/// The keep-out part of an optimal rollout's per-critic costs: encroachment, the target's
/// clearance, collision and the map.
fn keepout_cost(critics: &[f32; MppiCritic::COUNT]) -> f32 {
    [
        MppiCritic::Encroachment,
        MppiCritic::TargetClearance,
        MppiCritic::Collision,
        MppiCritic::Map,
    ]
    .iter()
    .map(|c| critics[c.index()])
    .sum()
}

impl MppiStats {
    /// Map keep-out cost of the optimal rollout (0: it keeps `map_clearance` from every
    /// occupied cell).
    pub fn optimal_map_cost(&self) -> f32 {
        self.optimal_critics[MppiCritic::Map.index()]
    }

    /// All counters zero.
    pub const ZERO: Self = Self {
        samples: 0,
        steps: 0,
        keepouts: 0,
        keepout_steps: 0,
        min_cost: 0.0,
        optimal_cost: 0.0,
        optimal_critics: [0.0; MppiCritic::COUNT],
        effective_samples: 0.0,
        map_cells: 0,
        map_steps: 0,
        restarted: false,
    };
}

/// MPPI state: the nominal control sequence (warm-started), the noise bank, and scratch
/// arrays for the rollouts, the map keep-out's table. About 154 KiB; see `memory-budget.md`.
#[derive(Clone)]
pub struct Mppi {
    /// Nominal linear velocities U_v, one per step (the warm start).
    u_v: [f32; MAX_HORIZON],
    /// Nominal angular velocities U_ω.
    u_w: [f32; MAX_HORIZON],
    bank: [f32; BANK_LEN],
    rng: SplitMix64,
    scratch: kernel::Scratch,
    /// The static map's keep-out cost, rebuilt by [`Mppi::set_map`].
    map: MapField,
    /// The optimal rollout of the last solve: poses at steps 0..=N.
    optimal: [Pose2; MAX_HORIZON + 1],
    /// Counters of the last solve.
    stats: MppiStats,
    /// The robot's current (v, ω): the rollouts start from it under an acceleration bound.
    /// [`Mppi::solve`] sets it to its own output; [`Mppi::set_current`] overrides it.
    current: Command,
    warm: bool,
}

impl core::fmt::Debug for Mppi {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Mppi")
            .field("u_v", &self.u_v)
            .field("u_w", &self.u_w)
            .field("stats", &self.stats)
            .finish()
    }
}

impl Mppi {
    /// A controller whose noise comes from `seed`; U starts at zero.
    pub fn new(seed: u64) -> Self {
        let mut m = Self {
            u_v: [0.0; MAX_HORIZON],
            u_w: [0.0; MAX_HORIZON],
            bank: [0.0; BANK_LEN],
            rng: SplitMix64::new(seed),
            scratch: kernel::Scratch::new(),
            map: MapField::new(),
            optimal: [Pose2::default(); MAX_HORIZON + 1],
            stats: MppiStats::default(),
            current: Command::ZERO,
            warm: false,
        };
        noise::fill_bank(&mut m.bank, &mut m.rng);
        m
    }

    /// The nominal linear velocities U_v (m/s), one per horizon step: after a solve, `[0]`
    /// is the command it returned and the rest the warm start of the next solve.
    #[inline]
    pub fn nominal_v(&self) -> &[f32; MAX_HORIZON] {
        &self.u_v
    }

    /// The nominal angular velocities U_ω (rad/s), as [`Mppi::nominal_v`].
    #[inline]
    pub fn nominal_omega(&self) -> &[f32; MAX_HORIZON] {
        &self.u_w
    }

    /// The optimal (updated nominal) rollout of the last solve, rolled out exactly: the
    /// poses at steps `0..=stats().steps` (just the default pose before the first solve).
    #[inline]
    pub fn optimal(&self) -> &[Pose2] {
        let steps = (self.stats.steps as usize).min(MAX_HORIZON);
        &self.optimal[..=steps]
    }

    /// Counters and costs of the last solve.
    #[inline]
    pub fn stats(&self) -> &MppiStats {
        &self.stats
    }

    /// Zeroes the nominal sequence (the next solve starts cold).
    pub fn reset(&mut self) {
        self.u_v = [0.0; MAX_HORIZON];
        self.u_w = [0.0; MAX_HORIZON];
        self.current = Command::ZERO;
        self.warm = false;
    }

    /// The (v, ω) the next solve starts from under an acceleration bound (its own last
    /// output, or the velocity given to [`Mppi::set_current`]).
    pub fn current(&self) -> Command {
        self.current
    }

    /// Tells the controller the robot's measured velocity (for example from odometry),
    /// which the next solve starts from when acceleration is bounded.
    pub fn set_current(&mut self, velocity: Command) {
        if velocity.v.is_finite() && velocity.omega.is_finite() {
            self.current = velocity;
        }
    }

    /// Sets the static obstacles the following solves keep clear of: occupied cells of `map`
    /// cost `mppi.w_map·max(0, mppi.map_clearance² − d²)` per step (see [`map`]); `None`, a
    /// map without occupied cells or `mppi.map_keepout = false` turn the term off.
    pub fn set_map(&mut self, cfg: &PlannerConfig, map: Option<&LocalMap>) {
        let m = &cfg.mppi;
        let map = map.filter(|_| MppiCritic::Map.enabled(m));
        self.map.build(map, m.map_clearance, m.w_map);
    }

    /// Shifts the nominal sequence one step earlier (warm start), repeating the last value.
    fn shift(&mut self, steps: usize) {
        let n = steps.min(MAX_HORIZON);
        if n == 0 {
            return;
        }
        self.u_v.copy_within(1..n, 0);
        self.u_w.copy_within(1..n, 0);
    }

    /// One MPPI iteration from `start` toward `goals[k − 1]` = g_k (k = 1..N), keeping clear of
    /// `keepouts`: shift U (warm start), roll out K perturbed sequences, weight them by
    /// softmax of −(S − min S)/λ, update U, and return the clamped U₀. With
    /// `mppi.restart_samples` > 0 (not in the paper) that many of the K (whole 8-sample
    /// chunks, at most half) are a second group, rolled out, weighted and updated on their
    /// own around [`model::pursuit_seed`] (with `mppi.restart_seed = "detour"`: two groups,
    /// around [`model::detour_seed`] to the left and to the right); its updated sequence
    /// replaces U when [`restart_wins`] (of two that win, the cheaper; then [`Mppi::stats`]'
    /// costs and ESS are that group's; its work counters count every group). `sight`, when
    /// given, adds the line-of-sight term ([`Sight`]).
    pub fn solve(
        &mut self,
        cfg: &PlannerConfig,
        start: Pose2,
        goals: &[Vec2; MAX_HORIZON],
        keepouts: &[KeepOut<'_>],
        sight: Option<&Sight<'_>>,
    ) -> Command {
        let steps = cfg.horizon.min(MAX_HORIZON);
        let k = cfg.mppi.samples.clamp(1, MAX_SAMPLES);
        let l = &cfg.limits;
        if self.warm {
            self.shift(steps);
        }
        self.warm = true;
        for t in 0..steps {
            self.u_v[t] = self.u_v[t].clamp(l.v_min, l.v_max);
            self.u_w[t] = self.u_w[t].clamp(l.omega_min, l.omega_max);
        }
        let keepouts = &keepouts[..keepouts.len().min(MAX_KEEPOUTS)];

        let mut offsets = [(0usize, 0usize); MAX_HORIZON];
        for o in offsets.iter_mut().take(steps) {
            let n = noise::BANK_LEN as u32 - MAX_SAMPLES as u32;
            *o = (self.rng.below(n) as usize, self.rng.below(n) as usize);
        }
        // The warm start's group, and (`mppi.restart_samples`, not in the paper) a second
        // group around a fresh goal-pursuit seed: alone, the warm start keeps the side it
        // once chose around a person even when the other side has become much cheaper.
        // The K samples' chunks are split between the two; the restart gets at most half.
        let chunks = k.div_ceil(kernel::LANES);
        let restart_chunks = cfg
            .mppi
            .restart_samples
            .div_ceil(kernel::LANES)
            .min(chunks / 2);
        let mut params =
            kernel::Params::from_config(cfg, (chunks - restart_chunks) * kernel::LANES, steps);
        params.current = (self.current.v, self.current.omega);
        let warm = self.solve_group(&params, start, goals, keepouts, sight, &offsets);
        let (mut kept, mut pruned, mut map_steps) = (warm, warm.pruned, warm.map_steps);
        let mut samples = params.samples();
        let mut restarted = false;
        if restart_chunks > 0 {
            let (warm_v, warm_w, warm_optimal) = (self.u_v, self.u_w, self.optimal);
            // Pursuit: one group; detour: one group passing people on the left, one on the
            // right, each with half the chunks.
            let detour = cfg.mppi.restart_seed == RestartSeed::Detour && restart_chunks >= 2;
            let sides: &[f32] = if detour { &[1.0, -1.0] } else { &[0.0] };
            let pr = kernel::Params {
                chunks: restart_chunks / sides.len(),
                ..params
            };
            let mut best: Option<Restart> = None;
            for &side in sides {
                let (u_v, u_w) = (&mut self.u_v, &mut self.u_w);
                if detour {
                    model::detour_seed(cfg, start, goals, self.current, keepouts, side, u_v, u_w);
                } else {
                    model::pursuit_seed(cfg, start, goals, self.current, u_v, u_w);
                }
                samples += pr.samples();
                let fresh = self.solve_group(&pr, start, goals, keepouts, sight, &offsets);
                pruned += fresh.pruned;
                map_steps += fresh.map_steps;
                let wins = restart_wins(
                    (fresh.optimal_cost, keepout_cost(&fresh.optimal_critics)),
                    (warm.optimal_cost, keepout_cost(&warm.optimal_critics)),
                    cfg.mppi.restart_margin,
                );
                if wins && best.is_none_or(|b| fresh.optimal_cost < b.result.optimal_cost) {
                    best = Some(Restart {
                        result: fresh,
                        u_v: self.u_v,
                        u_w: self.u_w,
                        optimal: self.optimal,
                    });
                }
            }
            if let Some(b) = best {
                (kept, restarted) = (b.result, true);
                (self.u_v, self.u_w, self.optimal) = (b.u_v, b.u_w, b.optimal);
            } else {
                (self.u_v, self.u_w, self.optimal) = (warm_v, warm_w, warm_optimal);
            }
        }
        self.stats = MppiStats {
            samples: samples as u32,
            steps: steps as u32,
            keepouts: keepouts.len() as u32,
            keepout_steps: pruned,
            min_cost: kept.min_cost,
            optimal_cost: kept.optimal_cost,
            optimal_critics: kept.optimal_critics,
            effective_samples: kept.ess,
            map_cells: self.map.occupied(),
            map_steps,
            restarted,
        };
        let cmd = Command::new(self.u_v[0], self.u_w[0]);
        self.current = cmd;
        cmd
    }

    /// Clamps the nominal sequence to the velocity limits `(v_min, v_max, ω_min, ω_max)`
    /// (non-finite values to the nearest of 0 within them).
    fn clamp_nominal(&mut self, steps: usize, l: &(f32, f32, f32, f32)) {
        for t in 0..steps {
            self.u_v[t] = crate::math::clamp_finite(self.u_v[t], l.0, l.1);
            self.u_w[t] = crate::math::clamp_finite(self.u_w[t], l.2, l.3);
        }
    }

    /// One group of samples around the nominal sequence: rollout, softmax, update, the
    /// clamp to the velocity limits, and the exact rollout of the updated sequence into
    /// [`Self::optimal()`].
    fn solve_group(
        &mut self,
        params: &kernel::Params,
        start: Pose2,
        goals: &[Vec2; MAX_HORIZON],
        keepouts: &[KeepOut<'_>],
        sight: Option<&Sight<'_>>,
        offsets: &[(usize, usize); MAX_HORIZON],
    ) -> GroupResult {
        // The acceleration bound is a compile-time switch of the kernel (saves registers).
        let (pruned, map_steps, min_cost, ess) = if params.bounded_accel() {
            self.iterate::<true>(params, start, goals, keepouts, sight, offsets)
        } else {
            self.iterate::<false>(params, start, goals, keepouts, sight, offsets)
        };
        self.clamp_nominal(params.steps, &params.limits);
        let (optimal_cost, optimal_critics) =
            self.rollout_optimal(params, start, goals, keepouts, sight);
        GroupResult {
            pruned,
            map_steps,
            min_cost,
            ess,
            optimal_cost,
            optimal_critics,
        }
    }

    /// Rollout, softmax and update of one group of samples around the nominal sequence,
    /// the acceleration bound fixed at compile time; returns (pairs evaluated, map steps
    /// evaluated, min S, ESS).
    fn iterate<const ACCEL: bool>(
        &mut self,
        params: &kernel::Params,
        start: Pose2,
        goals: &[Vec2; MAX_HORIZON],
        keepouts: &[KeepOut<'_>],
        sight: Option<&Sight<'_>>,
        offsets: &[(usize, usize); MAX_HORIZON],
    ) -> (u32, u32, f32, f32) {
        let (bank, s) = (&self.bank, &mut self.scratch);
        let map = Some(&self.map).filter(|m| m.active());
        let (pruned, map_steps) = s.rollout::<ACCEL>(
            params, start, goals, keepouts, sight, map, &self.u_v, &self.u_w, bank, offsets,
        );
        let (min_cost, ess) = s.softmax(params);
        s.update::<ACCEL>(params, &mut self.u_v, &mut self.u_w, bank, offsets);
        (pruned, map_steps, min_cost, ess)
    }

    /// Rolls the nominal sequence out exactly (libm sin/cos) into [`Self::optimal()`] and
    /// returns its cost (without the control-cost term) and that cost per critic.
    fn rollout_optimal(
        &mut self,
        p: &kernel::Params,
        start: Pose2,
        goals: &[Vec2; MAX_HORIZON],
        keepouts: &[KeepOut<'_>],
        sight: Option<&Sight<'_>>,
    ) -> (f32, [f32; MppiCritic::COUNT]) {
        let mut parts = [0.0f32; MppiCritic::COUNT];
        let mut map_cost = 0.0;
        let mut pose = start;
        self.optimal[0] = pose;
        let mut cost = 0.0;
        let mut fade = 1.0f32;
        for t in 0..p.steps {
            fade *= p.decay;
            let (v, w) = (self.u_v[t], self.u_w[t]);
            pose.x += v * libm::cosf(pose.theta) * p.dt;
            pose.y += v * libm::sinf(pose.theta) * p.dt;
            pose.theta = crate::math::wrap_angle(pose.theta + w * p.dt);
            self.optimal[t + 1] = pose;
            let g = goals[t];
            let goal = p.w_goal * model::goal_cost(pose.x - g.x, pose.y - g.y);
            let effort = p.w_u * model::effort(v, w);
            cost += goal + effort;
            parts[MppiCritic::Goal.index()] += goal;
            parts[MppiCritic::Effort.index()] += effort;
            let bx = pose.x + p.body_offset * libm::cosf(pose.theta);
            let by = pose.y + p.body_offset * libm::sinf(pose.theta);
            for ko in keepouts {
                let c = ko.path[t + 1];
                let d2 = model::goal_cost(bx - c.x, by - c.y);
                let enc = ko.weight * fade * model::encroachment(d2, ko.radius * ko.radius);
                cost += enc;
                parts[ko.critic.index()] += enc;
            }
            if self.map.active() {
                map_cost += self.map.penalty(bx, by);
            }
            if let Some(si) = sight {
                let g = si.target[t + 1];
                let a = (g.x - pose.x, g.y - pose.y);
                let r2 = si.radius * si.radius;
                for ko in Sight::occluders(keepouts) {
                    let q = ko.path[t + 1];
                    let c = si.weight * model::sight_cost(a, (q.x - pose.x, q.y - pose.y), r2);
                    cost += c;
                    parts[MppiCritic::Sight.index()] += c;
                }
            }
        }
        parts[MppiCritic::Map.index()] = map_cost;
        (cost + map_cost, parts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cycle `i` of a scene: goals along y = 0 at 0.7 m/s, and the path of a person walking
    /// head-on at 1 m/s, 0.45 m to the left of that line, from x = `x0` at cycle 0.
    fn scene(i: usize, x0: f32) -> ([Vec2; MAX_HORIZON], [Vec2; MAX_HORIZON + 1]) {
        let mut goals = [Vec2::new(0.0, 0.0); MAX_HORIZON];
        for (k, g) in goals.iter_mut().enumerate() {
            *g = Vec2::new(0.07 * (i + k + 1) as f32, 0.0);
        }
        let mut path = [Vec2::new(0.0, 0.0); MAX_HORIZON + 1];
        for (k, p) in path.iter_mut().enumerate() {
            *p = Vec2::new(x0 - 0.1 * (i + k) as f32, 0.45);
        }
        (goals, path)
    }

    /// The planner's two keep-outs of that person.
    fn keepouts<'a>(cfg: &PlannerConfig, path: &'a [Vec2; MAX_HORIZON + 1]) -> [KeepOut<'a>; 2] {
        [
            KeepOut {
                path,
                radius: cfg.mppi.d_safe,
                weight: cfg.mppi.w_enc,
                critic: MppiCritic::Encroachment,
            },
            KeepOut {
                path,
                radius: cfg.mppi.collision_radius,
                weight: cfg.mppi.w_collision,
                critic: MppiCritic::Collision,
            },
        ]
    }

    /// A warm start that has already chosen to pass the person on the left, a wide detour,
    /// with the robot turned `th0` to the left.
    fn committed_left(seed: u64) -> Mppi {
        let mut m = Mppi::new(seed);
        for t in 0..MAX_HORIZON {
            m.u_v[t] = 0.7;
            m.u_w[t] = if t < 8 {
                0.7
            } else if t < 16 {
                -0.7
            } else {
                0.0
            };
        }
        m.warm = true;
        m.current = Command::new(0.7, 0.7);
        m
    }

    /// The head-on scene closed-loop over 40 cycles from the committed left detour. Returns
    /// the robot's lateral offset when it meets the person and how many solves adopted the
    /// restart.
    fn head_on(restart: usize, th0: f32, x0: f32) -> (f32, u32) {
        let mut cfg = PlannerConfig::default();
        cfg.mppi.samples = 128;
        cfg.mppi.restart_samples = restart;
        cfg.mppi.restart_margin = 0.5;
        let mut m = committed_left(7);
        let mut pose = Pose2::new(0.0, 0.0, th0);
        let (mut y_meet, mut restarts) = (f32::NAN, 0);
        for i in 0..40 {
            let (goals, path) = scene(i, x0);
            let c = m.solve(&cfg, pose, &goals, &keepouts(&cfg, &path), None);
            restarts += u32::from(m.stats().restarted);
            pose.x += c.v * libm::cosf(pose.theta) * 0.1;
            pose.y += c.v * libm::sinf(pose.theta) * 0.1;
            pose.theta += c.omega * 0.1;
            if y_meet.is_nan() && pose.x >= path[0].x {
                y_meet = pose.y;
            }
        }
        (y_meet, restarts)
    }

    #[test]
    fn a_restart_leaves_a_detour_the_warm_start_chose() {
        let (warm, _) = head_on(0, 0.6, 4.0);
        let (restarted, n) = head_on(32, 0.6, 4.0);
        println!("lateral offset at the meeting: warm start only {warm:.2} m, with restart {restarted:.2} m ({n} adopted)");
        // Alone, the warm start keeps the wide detour on the person's far side; the
        // restart's group finds the short way round on the near side and takes over.
        assert!(warm > 0.45 + 0.8, "{warm}");
        assert!(restarted < 0.45 - 0.8, "{restarted}");
        assert!(n >= 1);
        // Facing the person squarely, both keep the near side.
        let (a, _) = head_on(0, 0.0, 4.0);
        let (b, _) = head_on(32, 0.0, 4.0);
        assert!(a < -0.3 && b < -0.3, "{a} {b}");
    }

    /// Someone steps into the way 1 m ahead, a little left of the line to goals that move
    /// ahead at 1 m/s, while the warm start drives straight at them: one solve with each
    /// restart seed. Returns whether the restart was adopted and the kept plan's keep-out
    /// cost.
    fn stepped_in(seed: RestartSeed) -> (bool, f32) {
        let mut cfg = PlannerConfig::default();
        cfg.mppi.samples = 128;
        cfg.mppi.restart_samples = 32;
        cfg.mppi.restart_seed = seed;
        let mut m = Mppi::new(7);
        m.u_v = [1.0; MAX_HORIZON];
        (m.warm, m.current) = (true, Command::new(1.0, 0.0));
        let goals = core::array::from_fn(|k| Vec2::new(1.5 + 0.1 * k as f32, 0.0));
        let path = [Vec2::new(1.0, 0.1); MAX_HORIZON + 1];
        m.solve(
            &cfg,
            Pose2::new(0.0, 0.0, 0.0),
            &goals,
            &keepouts(&cfg, &path),
            None,
        );
        (
            m.stats().restarted,
            keepout_cost(&m.stats().optimal_critics),
        )
    }

    /// The pursuit seed runs through the person, so its group cannot win; a detour seed
    /// steers round them and its plan is taken, clearer than the warm start's own dodge.
    #[test]
    fn a_detour_seed_takes_over_where_the_pursuit_seed_runs_into_someone() {
        let (p_adopted, p_keepout) = stepped_in(RestartSeed::Pursuit);
        let (d_adopted, d_keepout) = stepped_in(RestartSeed::Detour);
        println!("keep-out cost: pursuit {p_keepout:.1} (adopted {p_adopted}), detour {d_keepout:.1} (adopted {d_adopted})");
        assert!(!p_adopted);
        assert!(d_adopted);
        assert!(d_keepout < p_keepout, "{d_keepout} {p_keepout}");
    }

    /// A restart that never wins (margin 1) leaves the warm start's group exactly as a solve
    /// with only that group's samples: command, nominal, optimal rollout and costs bit for
    /// bit, with and without an acceleration bound; and after every solve, adopted or not,
    /// the optimal rollout is the returned sequence's.
    /// The fused kernel's line-of-sight cost is the exact rollout's: the nominal sample
    /// (chunk 0, lane 0, rolled out without noise) costs more with the term than without by
    /// what `rollout_optimal` adds for the same sequence (up to the kernel's approximate
    /// sin/cos), and a pedestrian far off every sight line (pruned) adds nothing. The
    /// keep-outs have no radius or weight, so only the line of sight differs.
    #[test]
    fn the_kernel_and_the_exact_rollout_agree_on_the_line_of_sight() {
        let mut cfg = PlannerConfig::default();
        cfg.mppi.sight_radius = 0.8;
        let steps = cfg.horizon;
        let mut m = Mppi::new(3);
        m.u_v[..steps].fill(0.8);
        m.u_w[..steps].fill(0.2);
        let target: [Vec2; MAX_HORIZON + 1] =
            core::array::from_fn(|k| Vec2::new(3.0 + 0.1 * k as f32, 0.5));
        let peds: [[Vec2; MAX_HORIZON + 1]; 3] = [
            core::array::from_fn(|k| Vec2::new(1.5, 1.6 - 0.12 * k as f32)),
            core::array::from_fn(|k| Vec2::new(3.2 - 0.1 * k as f32, 0.1)),
            [Vec2::new(-4.0, 4.0); MAX_HORIZON + 1],
        ];
        let keep = |n: usize| -> std::vec::Vec<KeepOut<'_>> {
            peds[..n]
                .iter()
                .map(|path| KeepOut {
                    path,
                    radius: 0.0,
                    weight: 0.0,
                    critic: MppiCritic::Encroachment,
                })
                .collect()
        };
        let goals: [Vec2; MAX_HORIZON] =
            core::array::from_fn(|k| Vec2::new(0.08 * (k + 1) as f32, 0.0));
        let sight = Sight::new(&cfg, &target).unwrap();
        let params = kernel::Params::from_config(&cfg, kernel::LANES, steps);
        let offsets = [(0usize, 0usize); MAX_HORIZON];
        let start = Pose2::new(0.0, 0.0, 0.0);
        let nominal = |m: &mut Mppi, ko: &[KeepOut<'_>], s: Option<&Sight<'_>>| {
            let Mppi {
                scratch,
                u_v,
                u_w,
                bank,
                ..
            } = m;
            scratch.rollout::<false>(
                &params, start, &goals, ko, s, None, u_v, u_w, bank, &offsets,
            );
            scratch.cost[0][0]
        };
        let (k_on, k_off) = (
            nominal(&mut m, &keep(3), Some(&sight)),
            nominal(&mut m, &keep(3), None),
        );
        let k_near = nominal(&mut m, &keep(2), Some(&sight));
        let (o_on, parts) = m.rollout_optimal(&params, start, &goals, &keep(3), Some(&sight));
        let (o_off, parts_off) = m.rollout_optimal(&params, start, &goals, &keep(3), None);
        let (kd, od) = (k_on - k_off, o_on - o_off);
        assert!(od > 1.0, "the scene must block the sight line: {od}");
        assert!((kd - od).abs() <= 1e-4 * od, "kernel {kd}, exact {od}");
        let part = parts[MppiCritic::Sight.index()];
        assert!(
            (part - od).abs() <= 1e-4 * od,
            "breakdown {part}, difference {od}"
        );
        assert_eq!(parts_off[MppiCritic::Sight.index()], 0.0);
        assert_eq!(
            k_near.to_bits(),
            k_on.to_bits(),
            "the far pedestrian costs nothing"
        );
    }

    #[test]
    fn a_losing_restart_changes_nothing_and_the_optimal_rollout_is_the_plan() {
        for accel in [0.0, 1.0] {
            let mut with = PlannerConfig::default();
            with.limits.accel_v = accel;
            with.limits.accel_omega = 2.0 * accel;
            with.mppi.samples = 128;
            with.mppi.restart_samples = 16;
            with.mppi.restart_margin = 1.0;
            let mut without = with;
            without.mppi.samples = 112;
            without.mppi.restart_samples = 0;
            let (mut a, mut b) = (committed_left(3), committed_left(3));
            let pose = Pose2::new(0.0, 0.0, 0.6);
            for i in 0..30 {
                let (goals, path) = scene(i, 4.0);
                let ca = a.solve(&with, pose, &goals, &keepouts(&with, &path), None);
                let cb = b.solve(&without, pose, &goals, &keepouts(&without, &path), None);
                assert_eq!(
                    (ca.v.to_bits(), ca.omega.to_bits()),
                    (cb.v.to_bits(), cb.omega.to_bits())
                );
                assert_eq!((a.u_v, a.u_w), (b.u_v, b.u_w));
                assert_eq!(a.optimal, b.optimal);
                let (sa, sb) = (a.stats(), b.stats());
                assert!(!sa.restarted);
                assert_eq!((sa.samples, sb.samples), (128, 112));
                assert_eq!(
                    (sa.optimal_cost, sa.optimal_critics),
                    (sb.optimal_cost, sb.optimal_critics)
                );
                assert_eq!(
                    (sa.min_cost, sa.effective_samples),
                    (sb.min_cost, sb.effective_samples)
                );
            }
        }
        let mut cfg = PlannerConfig::default();
        cfg.mppi.samples = 128;
        cfg.mppi.restart_samples = 32;
        cfg.mppi.restart_margin = 0.5;
        let mut m = committed_left(7);
        let mut pose = Pose2::new(0.0, 0.0, 0.6);
        let mut adopted = 0;
        for i in 0..30 {
            let (goals, path) = scene(i, 4.0);
            let c = m.solve(&cfg, pose, &goals, &keepouts(&cfg, &path), None);
            adopted += u32::from(m.stats().restarted);
            let mut q = pose;
            for t in 0..cfg.horizon {
                q.x += m.u_v[t] * libm::cosf(q.theta) * 0.1;
                q.y += m.u_v[t] * libm::sinf(q.theta) * 0.1;
                q.theta = crate::math::wrap_angle(q.theta + m.u_w[t] * 0.1);
                assert_eq!(m.optimal()[t + 1], q, "cycle {i} step {t}");
            }
            pose.x += c.v * libm::cosf(pose.theta) * 0.1;
            pose.y += c.v * libm::sinf(pose.theta) * 0.1;
            pose.theta += c.omega * 0.1;
        }
        assert!(adopted >= 1, "the restart was never adopted");
    }

    /// Hand values of the adoption rule: the total at least `margin` lower, the keep-out
    /// cost not higher; NaN never wins.
    #[test]
    fn restart_wins_hand_values() {
        assert!(restart_wins((2.9, 0.0), (10.0, 0.0), 0.7));
        assert!(!restart_wins((3.0, 0.0), (10.0, 0.0), 0.7));
        assert!(
            !restart_wins((1.0, 0.5), (10.0, 0.4), 0.7),
            "comes closer to someone"
        );
        assert!(restart_wins((1.0, 0.4), (10.0, 0.4), 0.7));
        assert!(restart_wins((9.9, 0.0), (10.0, 0.0), 0.0));
        assert!(
            !restart_wins((0.0, 0.0), (10.0, 0.0), 1.0),
            "margin 1: never"
        );
        assert!(!restart_wins((f32::NAN, 0.0), (10.0, 0.0), 0.5));
        assert!(!restart_wins((1.0, f32::NAN), (10.0, 0.0), 0.5));
    }

    /// The restart group takes whole chunks, at most half of them; samples ≤ 8 leave no
    /// room for it.
    #[test]
    fn the_restart_group_takes_whole_chunks_up_to_half() {
        let (goals, path) = scene(0, 4.0);
        for (samples, restart, total) in [
            (1, 16, 8),
            (16, 16, 16),
            (100, 1, 104),
            (500, 16, 504),
            (2048, 5, 2048),
            (2048, 2048, 2048),
        ] {
            let mut cfg = PlannerConfig::default();
            cfg.mppi.samples = samples;
            cfg.mppi.restart_samples = restart;
            let mut m = Mppi::new(1);
            let c = m.solve(
                &cfg,
                Pose2::new(0.0, 0.0, 0.0),
                &goals,
                &keepouts(&cfg, &path),
                None,
            );
            assert!(c.v.is_finite() && c.omega.is_finite());
            assert_eq!(
                m.stats().samples,
                total,
                "samples {samples} restart {restart}"
            );
        }
    }
}
