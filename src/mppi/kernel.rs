//! The fused rollout-and-cost kernel: one pass per horizon step over all samples.
//!
//! Samples are stored in chunks of [`LANES`] (`[[f32; LANES]; MAX_SAMPLES / LANES]`) and every
//! inner loop runs over one chunk's lanes, so the compiler emits SIMD code without relying
//! on floating-point reassociation; the sums are therefore bit-identical on every machine.
//! The sample count is rounded up to a whole chunk.

use super::map::MapField;
use super::model::{control_cost, effort, encroachment, goal_cost, sight_cost, unicycle_step};
use super::noise::BANK_LEN;
use super::{KeepOut, Sight};
use crate::capacity::{MAX_HORIZON, MAX_KEEPOUTS, MAX_SAMPLES};
use crate::config::PlannerConfig;
use crate::critic::MppiCritic;
use crate::math::{fast_max, fast_min};
use crate::types::{Pose2, Vec2};

/// SIMD lanes of one chunk of samples.
pub const LANES: usize = 8;
/// Chunks at full capacity.
pub const CHUNKS: usize = MAX_SAMPLES / LANES;
const _: () = assert!(MAX_SAMPLES % LANES == 0);

type Lane = [f32; LANES];
const ZERO: Lane = [0.0; LANES];

/// Parameters of one solve, read once from the configuration.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Params {
    /// Chunks of samples (K rounded up to a multiple of [`LANES`]).
    pub(crate) chunks: usize,
    /// Steps N.
    pub(crate) steps: usize,
    /// Step, s.
    pub(crate) dt: f32,
    /// Temperature λ.
    pub(crate) lambda: f32,
    /// Weight γ of the control-cost term.
    pub(crate) gamma: f32,
    /// Noise standard deviations.
    pub(crate) std: (f32, f32),
    /// 1/σ².
    pub(crate) inv_var: (f32, f32),
    /// Velocity limits (v_min, v_max, ω_min, ω_max).
    pub(crate) limits: (f32, f32, f32, f32),
    /// Goal weight ([`MppiCritic::Goal`]; zero when disabled).
    pub(crate) w_goal: f32,
    /// Effort weight ([`MppiCritic::Effort`]; zero when disabled).
    pub(crate) w_u: f32,
    /// Largest change of (v, ω) per step (acceleration × dt; infinite when unbounded).
    pub(crate) max_step_change: (f32, f32),
    /// Velocity the rollouts start from (the robot's current command).
    pub(crate) current: (f32, f32),
    /// Footprint-centre offset along the heading, m.
    pub(crate) body_offset: f32,
    /// Per-step ratio of the keep-outs' weight ([`super::model::keepout_decay_ratio`]; 1 =
    /// no decay).
    pub(crate) decay: f32,
}

impl Params {
    /// From the planner configuration, with K and N already bounded.
    pub(crate) fn from_config(cfg: &PlannerConfig, samples: usize, steps: usize) -> Self {
        let m = &cfg.mppi;
        let l = &cfg.limits;
        Self {
            chunks: samples.div_ceil(LANES).clamp(1, CHUNKS),
            steps,
            dt: cfg.dt(),
            lambda: m.lambda,
            gamma: m.gamma,
            std: (m.std_v, m.std_omega),
            inv_var: (1.0 / (m.std_v * m.std_v), 1.0 / (m.std_omega * m.std_omega)),
            limits: (l.v_min, l.v_max, l.omega_min, l.omega_max),
            w_goal: MppiCritic::Goal.effective_weight(m),
            w_u: MppiCritic::Effort.effective_weight(m),
            max_step_change: (
                step_change(l.accel_v, cfg.dt()),
                step_change(l.accel_omega, cfg.dt()),
            ),
            current: (0.0, 0.0),
            body_offset: m.body_offset,
            decay: super::model::keepout_decay_ratio(cfg.dt(), m.keepout_decay_s),
        }
    }

    /// Samples actually rolled out.
    pub(crate) fn samples(&self) -> usize {
        self.chunks * LANES
    }

    /// The applied control of a sample: nominal + σ·ε·mask, limited to `prev` ± the
    /// acceleration bound, then clamped to the velocity limits.
    /// `ACCEL = false` skips the acceleration bound (it is infinite), saving registers.
    #[inline(always)]
    fn control<const ACCEL: bool>(
        &self,
        u: (f32, f32),
        e: (f32, f32),
        mask: f32,
        prev: (f32, f32),
    ) -> (f32, f32) {
        let (vmin, vmax, wmin, wmax) = self.limits;
        let mut v = u.0 + self.std.0 * e.0 * mask;
        let mut w = u.1 + self.std.1 * e.1 * mask;
        if ACCEL {
            let (dv, dw) = self.max_step_change;
            v = fast_min(fast_max(v, prev.0 - dv), prev.0 + dv);
            w = fast_min(fast_max(w, prev.1 - dw), prev.1 + dw);
        }
        (
            fast_min(fast_max(v, vmin), vmax),
            fast_min(fast_max(w, wmin), wmax),
        )
    }

    /// True when an acceleration bound is configured.
    pub(crate) fn bounded_accel(&self) -> bool {
        self.max_step_change.0.is_finite() || self.max_step_change.1.is_finite()
    }
}

/// acceleration × dt, or infinity for an unbounded (zero) acceleration.
pub(crate) fn step_change(accel: f32, dt: f32) -> f32 {
    if accel > 0.0 {
        accel * dt
    } else {
        f32::INFINITY
    }
}

/// Per-sample scratch arrays (structure of arrays, in chunks of [`LANES`]).
#[derive(Clone)]
pub struct Scratch {
    x: [Lane; CHUNKS],
    y: [Lane; CHUNKS],
    c: [Lane; CHUNKS],
    s: [Lane; CHUNKS],
    /// Total cost S_k of each sample.
    pub(crate) cost: [Lane; CHUNKS],
    /// Softmax weight of each sample.
    pub(crate) weight: [Lane; CHUNKS],
    /// Each sample's previous applied (v, ω), for the acceleration bound.
    vp: [Lane; CHUNKS],
    wp: [Lane; CHUNKS],
}

/// The noise mask of chunk `ch`'s lanes: 0 for the noise-free nominal sample (sample 0), 1
/// for every other. A whole lane array, so that the sample loops stay branch-free (and
/// vectorised) whatever else the compiler inlines around them.
#[inline(always)]
fn mask(ch: usize) -> Lane {
    const NOMINAL: Lane = {
        let mut m = [1.0; LANES];
        m[0] = 0.0;
        m
    };
    if ch == 0 {
        NOMINAL
    } else {
        [1.0; LANES]
    }
}

/// A window of [`LANES`] noise values of the bank.
#[inline(always)]
fn lane_of(bank: &[f32; BANK_LEN], at: usize) -> Lane {
    let mut out = ZERO;
    out.copy_from_slice(&bank[at..at + LANES]);
    out
}

impl Scratch {
    /// Zeroed scratch.
    pub(crate) const fn new() -> Self {
        Self {
            x: [ZERO; CHUNKS],
            y: [ZERO; CHUNKS],
            c: [ZERO; CHUNKS],
            s: [ZERO; CHUNKS],
            cost: [ZERO; CHUNKS],
            weight: [ZERO; CHUNKS],
            vp: [ZERO; CHUNKS],
            wp: [ZERO; CHUNKS],
        }
    }

    /// Rolls out every sample and accumulates its cost (paper Eq. 12: Σ_k w_goal·J_goal +
    /// w_enc·J_enc + w_u·J_u, plus the MPPI control cost). Keep-outs farther than their
    /// radius from the box around all samples at a step are skipped: exact pruning, their
    /// term is zero for every sample. The static map's keep-out cost (`map`, see
    /// [`super::map`]) is added in the same pass, at steps where the samples' box reaches a
    /// non-zero penalty. With `sight`, the line-of-sight term ([`Sight`]) is added for the
    /// pedestrians near the box around the samples and the target (pruned exactly too).
    /// Returns the number of (keep-out, step) pairs evaluated and the number of steps at
    /// which the map was looked up.
    pub(crate) fn rollout<const ACCEL: bool>(
        &mut self,
        p: &Params,
        start: Pose2,
        goals: &[Vec2; MAX_HORIZON],
        keepouts: &[KeepOut<'_>],
        sight: Option<&Sight<'_>>,
        map: Option<&MapField>,
        u_v: &[f32; MAX_HORIZON],
        u_w: &[f32; MAX_HORIZON],
        bank: &[f32; BANK_LEN],
        offsets: &[(usize, usize); MAX_HORIZON],
    ) -> (u32, u32) {
        let nch = p.chunks;
        let (c0, s0) = (libm::cosf(start.theta), libm::sinf(start.theta));
        self.x[..nch].fill([start.x; LANES]);
        self.y[..nch].fill([start.y; LANES]);
        self.c[..nch].fill([c0; LANES]);
        self.s[..nch].fill([s0; LANES]);
        self.cost[..nch].fill(ZERO);
        self.vp[..nch].fill([p.current.0; LANES]);
        self.wp[..nch].fill([p.current.1; LANES]);
        let off = p.body_offset;
        let mut pairs = 0u32;
        let mut map_steps = 0u32;
        let mut act: [(f32, f32, f32, f32); MAX_KEEPOUTS] = [(0.0, 0.0, 0.0, 0.0); MAX_KEEPOUTS];
        // The keep-outs' weight factor at step t + 1.
        let mut fade = 1.0f32;

        for t in 0..p.steps {
            let (ov, ow) = offsets[t];
            let u = (u_v[t], u_w[t]);
            let g = goals[t];
            fade *= p.decay;
            let mut lo_x = [f32::INFINITY; LANES];
            let mut lo_y = [f32::INFINITY; LANES];
            let mut hi_x = [f32::NEG_INFINITY; LANES];
            let mut hi_y = [f32::NEG_INFINITY; LANES];
            for ch in 0..nch {
                let ev = lane_of(bank, ov + ch * LANES);
                let ew = lane_of(bank, ow + ch * LANES);
                let (xs, ys, cs, ss, cost, vp, wp) = (
                    &mut self.x[ch],
                    &mut self.y[ch],
                    &mut self.c[ch],
                    &mut self.s[ch],
                    &mut self.cost[ch],
                    &mut self.vp[ch],
                    &mut self.wp[ch],
                );
                let mk = mask(ch);
                for l in 0..LANES {
                    let (v, w) = p.control::<ACCEL>(u, (ev[l], ew[l]), mk[l], (vp[l], wp[l]));
                    vp[l] = v;
                    wp[l] = w;
                    let (nx, ny, nc, ns) = unicycle_step(xs[l], ys[l], cs[l], ss[l], v, w, p.dt);
                    xs[l] = nx;
                    ys[l] = ny;
                    cs[l] = nc;
                    ss[l] = ns;
                    cost[l] += p.w_goal * goal_cost(nx - g.x, ny - g.y)
                        + p.w_u * effort(v, w)
                        + control_cost(p.gamma, u, (v - u.0, w - u.1), p.inv_var);
                    lo_x[l] = fast_min(nx, lo_x[l]);
                    lo_y[l] = fast_min(ny, lo_y[l]);
                    hi_x[l] = fast_max(nx, hi_x[l]);
                    hi_y[l] = fast_max(ny, hi_y[l]);
                }
            }
            let fold_min = |a: &Lane| a.iter().fold(f32::INFINITY, |m, &b| m.min(b));
            let fold_max = |a: &Lane| a.iter().fold(f32::NEG_INFINITY, |m, &b| m.max(b));
            // The footprint centres lie within |offset| of the positions.
            let pad = off.abs();
            let (bx0, bx1, by0, by1) = (
                fold_min(&lo_x) - pad,
                fold_max(&hi_x) + pad,
                fold_min(&lo_y) - pad,
                fold_max(&hi_y) + pad,
            );

            // Keep-outs this step that reach the samples' bounding box.
            let mut na = 0;
            for ko in keepouts {
                let q = ko.path[t + 1];
                let dx = (bx0 - q.x).max(q.x - bx1).max(0.0);
                let dy = (by0 - q.y).max(q.y - by1).max(0.0);
                let r2 = ko.radius * ko.radius;
                if ko.weight > 0.0 && r2 > 0.0 && goal_cost(dx, dy) < r2 && na < act.len() {
                    act[na] = (q.x, q.y, r2, ko.weight * fade);
                    na += 1;
                }
            }
            pairs += na as u32;
            // The map, when its non-zero penalties reach the samples' box this step.
            let map_here = map.filter(|m| m.reaches(bx0, bx1, by0, by1));
            map_steps += u32::from(map_here.is_some());
            // Chunk outer, keep-out inner: each chunk's footprint centres are computed once
            // and its cost stays in registers across all active keep-outs and the map.
            if na > 0 || map_here.is_some() {
                let act = &act[..na];
                for ch in 0..nch {
                    let (xs, ys, cs, ss) = (&self.x[ch], &self.y[ch], &self.c[ch], &self.s[ch]);
                    let mut bx = ZERO;
                    let mut by = ZERO;
                    for l in 0..LANES {
                        bx[l] = xs[l] + off * cs[l];
                        by[l] = ys[l] + off * ss[l];
                    }
                    let mut acc = self.cost[ch];
                    for &(qx, qy, r2, wgt) in act {
                        for l in 0..LANES {
                            acc[l] += wgt * encroachment(goal_cost(bx[l] - qx, by[l] - qy), r2);
                        }
                    }
                    if let Some(m) = map_here {
                        m.add_cost(&bx, &by, &mut acc);
                    }
                    self.cost[ch] = acc;
                }
            }

            // The line of sight (not in the paper): the pedestrians whose predicted position
            // lies within the radius of the box around the samples and the target's predicted
            // position can stand between the two (exact pruning, as for the keep-outs).
            if let Some(si) = sight {
                let g = si.target[t + 1];
                let r = si.radius;
                let (sx0, sx1) = (fold_min(&lo_x).min(g.x) - r, fold_max(&hi_x).max(g.x) + r);
                let (sy0, sy1) = (fold_min(&lo_y).min(g.y) - r, fold_max(&hi_y).max(g.y) + r);
                let mut no = 0;
                for ko in Sight::occluders(keepouts) {
                    let q = ko.path[t + 1];
                    if q.x > sx0 && q.x < sx1 && q.y > sy0 && q.y < sy1 && no < act.len() {
                        act[no] = (q.x, q.y, 0.0, 0.0);
                        no += 1;
                    }
                }
                let (r2, wgt) = (r * r, si.weight);
                if no > 0 {
                    for ch in 0..nch {
                        let (xs, ys) = (&self.x[ch], &self.y[ch]);
                        let mut acc = self.cost[ch];
                        for &(qx, qy, _, _) in &act[..no] {
                            for l in 0..LANES {
                                let a = (g.x - xs[l], g.y - ys[l]);
                                acc[l] += wgt * sight_cost(a, (qx - xs[l], qy - ys[l]), r2);
                            }
                        }
                        self.cost[ch] = acc;
                    }
                }
            }
        }
        (pairs, map_steps)
    }

    /// Softmax weights w_k ∝ exp(−(S_k − min S)/λ), normalised. Non-finite costs get weight
    /// zero. Returns (min S, effective sample size 1/Σw²).
    pub(crate) fn softmax(&mut self, p: &Params) -> (f32, f32) {
        let nch = p.chunks;
        let mut min = f32::INFINITY;
        for c in self.cost[..nch].iter().flatten() {
            if *c < min {
                min = *c;
            }
        }
        if !min.is_finite() {
            // Every sample non-finite: all weight on the nominal sample.
            self.weight[..nch].fill(ZERO);
            self.weight[0][0] = 1.0;
            return (min, 1.0);
        }
        let inv = 1.0 / p.lambda;
        let mut acc = ZERO;
        for (wc, cc) in self.weight[..nch].iter_mut().zip(&self.cost[..nch]) {
            for l in 0..LANES {
                let c = cc[l];
                wc[l] = if c.is_finite() {
                    libm::expf(-(c - min) * inv)
                } else {
                    0.0
                };
                acc[l] += wc[l];
            }
        }
        let norm = 1.0 / acc.iter().sum::<f32>(); // ≥ 1 in the sum: the minimum has weight 1
        let mut sq = ZERO;
        for wc in self.weight[..nch].iter_mut() {
            for l in 0..LANES {
                wc[l] *= norm;
                sq[l] += wc[l] * wc[l];
            }
        }
        (min, 1.0 / sq.iter().sum::<f32>())
    }

    /// U_t += Σ_k w_k ε_k,t with ε the perturbation actually applied after clamping.
    pub(crate) fn update<const ACCEL: bool>(
        &mut self,
        p: &Params,
        u_v: &mut [f32; MAX_HORIZON],
        u_w: &mut [f32; MAX_HORIZON],
        bank: &[f32; BANK_LEN],
        offsets: &[(usize, usize); MAX_HORIZON],
    ) {
        self.vp[..p.chunks].fill([p.current.0; LANES]);
        self.wp[..p.chunks].fill([p.current.1; LANES]);
        for t in 0..p.steps {
            let (ov, ow) = offsets[t];
            let u = (u_v[t], u_w[t]);
            let mut av = ZERO;
            let mut aw = ZERO;
            for ch in 0..p.chunks {
                let ev = lane_of(bank, ov + ch * LANES);
                let ew = lane_of(bank, ow + ch * LANES);
                let wts = &self.weight[ch];
                let (vp, wp) = (&mut self.vp[ch], &mut self.wp[ch]);
                let mk = mask(ch);
                for l in 0..LANES {
                    let (v, w) = p.control::<ACCEL>(u, (ev[l], ew[l]), mk[l], (vp[l], wp[l]));
                    vp[l] = v;
                    wp[l] = w;
                    av[l] += wts[l] * (v - u.0);
                    aw[l] += wts[l] * (w - u.1);
                }
            }
            u_v[t] = u.0 + av.iter().sum::<f32>();
            u_w[t] = u.1 + aw.iter().sum::<f32>();
        }
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Self::new()
    }
}
