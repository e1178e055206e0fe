//! The fused rollout-and-cost kernel: one pass per horizon step over all samples.

use super::model::{control_cost, effort, encroachment, goal_cost, unicycle_step};
use super::noise::BANK_LEN;
use super::KeepOut;
use crate::capacity::{MAX_HORIZON, MAX_PEOPLE, MAX_SAMPLES};
use crate::config::PlannerConfig;
use crate::types::{Pose2, Vec2};

/// Lanes of the manual reductions (fixed, so sums are bit-identical on every machine).
const LANES: usize = 8;

/// Parameters of one solve, read once from the configuration.
#[derive(Debug, Clone, Copy)]
pub struct Params {
    /// Samples K.
    pub samples: usize,
    /// Steps N.
    pub steps: usize,
    /// Step, s.
    pub dt: f32,
    /// Temperature λ.
    pub lambda: f32,
    /// Noise standard deviations.
    pub std: (f32, f32),
    /// 1/σ².
    pub inv_var: (f32, f32),
    /// Velocity limits (v_min, v_max, ω_min, ω_max).
    pub limits: (f32, f32, f32, f32),
    /// Goal weight.
    pub w_goal: f32,
    /// Effort weight.
    pub w_u: f32,
}

impl Params {
    /// From the planner configuration, with K and N already bounded.
    pub fn from_config(cfg: &PlannerConfig, samples: usize, steps: usize) -> Self {
        let m = &cfg.mppi;
        let l = &cfg.limits;
        Self {
            samples,
            steps,
            dt: cfg.dt,
            lambda: m.lambda,
            std: (m.std_v, m.std_omega),
            inv_var: (1.0 / (m.std_v * m.std_v), 1.0 / (m.std_omega * m.std_omega)),
            limits: (l.v_min, l.v_max, l.omega_min, l.omega_max),
            w_goal: m.w_goal,
            w_u: m.w_u,
        }
    }
}

/// Per-sample scratch arrays (structure of arrays).
#[derive(Clone)]
pub struct Scratch {
    x: [f32; MAX_SAMPLES],
    y: [f32; MAX_SAMPLES],
    c: [f32; MAX_SAMPLES],
    s: [f32; MAX_SAMPLES],
    /// Total cost S_k of each sample.
    pub cost: [f32; MAX_SAMPLES],
    /// Softmax weight of each sample.
    pub weight: [f32; MAX_SAMPLES],
    /// 0 for the noise-free nominal sample 0, 1 for the others.
    mask: [f32; MAX_SAMPLES],
}

impl Scratch {
    /// Zeroed scratch.
    pub const fn new() -> Self {
        let mut mask = [1.0; MAX_SAMPLES];
        mask[0] = 0.0;
        Self {
            x: [0.0; MAX_SAMPLES],
            y: [0.0; MAX_SAMPLES],
            c: [0.0; MAX_SAMPLES],
            s: [0.0; MAX_SAMPLES],
            cost: [0.0; MAX_SAMPLES],
            weight: [0.0; MAX_SAMPLES],
            mask,
        }
    }

    /// Rolls out every sample and accumulates its cost (paper Eq. 12: Σ_k w_goal·J_goal +
    /// w_enc·J_enc + w_u·J_u, plus the MPPI control cost). Keep-outs that no sample can reach
    /// at a step (farther than the top speed allows, plus their radius) are skipped: exact
    /// pruning. Returns the number of (keep-out, step) pairs evaluated.
    #[allow(clippy::too_many_arguments)]
    pub fn rollout(
        &mut self,
        p: &Params,
        start: Pose2,
        goals: &[Vec2; MAX_HORIZON],
        keepouts: &[KeepOut<'_>],
        u_v: &[f32; MAX_HORIZON],
        u_w: &[f32; MAX_HORIZON],
        bank: &[f32; BANK_LEN],
        offsets: &[(usize, usize); MAX_HORIZON],
    ) -> u32 {
        let n = p.samples;
        let (c0, s0) = (libm::cosf(start.theta), libm::sinf(start.theta));
        self.x[..n].fill(start.x);
        self.y[..n].fill(start.y);
        self.c[..n].fill(c0);
        self.s[..n].fill(s0);
        self.cost[..n].fill(0.0);
        let reach_per_step = p.limits.0.abs().max(p.limits.1.abs()) * p.dt;
        let (vmin, vmax, wmin, wmax) = p.limits;
        let mut pairs = 0u32;
        let mut act: [(f32, f32, f32, f32); MAX_PEOPLE + 1] =
            [(0.0, 0.0, 0.0, 0.0); MAX_PEOPLE + 1];

        for t in 0..p.steps {
            let (ov, ow) = offsets[t];
            let ev = &bank[ov..ov + n];
            let ew = &bank[ow..ow + n];
            let (uv, uw) = (u_v[t], u_w[t]);
            let g = goals[t];
            let (xs, ys, cs, ss, cost, mask) = (
                &mut self.x[..n],
                &mut self.y[..n],
                &mut self.c[..n],
                &mut self.s[..n],
                &mut self.cost[..n],
                &self.mask[..n],
            );
            for k in 0..n {
                let v = (uv + p.std.0 * ev[k] * mask[k]).max(vmin).min(vmax);
                let w = (uw + p.std.1 * ew[k] * mask[k]).max(wmin).min(wmax);
                let (nx, ny, nc, ns) = unicycle_step(xs[k], ys[k], cs[k], ss[k], v, w, p.dt);
                xs[k] = nx;
                ys[k] = ny;
                cs[k] = nc;
                ss[k] = ns;
                cost[k] += p.w_goal * goal_cost(nx - g.x, ny - g.y)
                    + p.w_u * effort(v, w)
                    + control_cost(p.lambda, (uv, uw), (v - uv, w - uw), p.inv_var);
            }
            // Keep-outs this step, pruned to those some sample can reach.
            let reach = reach_per_step * (t + 1) as f32;
            let mut na = 0;
            for ko in keepouts {
                let q = ko.path[t + 1];
                let lim = reach + ko.radius;
                let d = goal_cost(q.x - start.x, q.y - start.y);
                if ko.weight > 0.0 && ko.radius > 0.0 && d < lim * lim && na < act.len() {
                    act[na] = (q.x, q.y, ko.radius * ko.radius, ko.weight);
                    na += 1;
                }
            }
            pairs += na as u32;
            for &(qx, qy, r2, wgt) in &act[..na] {
                for k in 0..n {
                    let d2 = goal_cost(xs[k] - qx, ys[k] - qy);
                    cost[k] += wgt * encroachment(d2, r2);
                }
            }
        }
        pairs
    }

    /// Softmax weights w_k ∝ exp(−(S_k − min S)/λ), normalised. Non-finite costs get weight
    /// zero. Returns (min S, effective sample size).
    pub fn softmax(&mut self, n: usize, lambda: f32) -> (f32, f32) {
        let mut min = f32::INFINITY;
        for &c in &self.cost[..n] {
            if c < min {
                min = c;
            }
        }
        if !min.is_finite() {
            // Every sample non-finite: all weight on the nominal sample.
            self.weight[..n].fill(0.0);
            self.weight[0] = 1.0;
            return (min, 1.0);
        }
        let inv = 1.0 / lambda;
        let mut acc = [0.0f32; LANES];
        for (i, (w, &c)) in self.weight[..n].iter_mut().zip(&self.cost[..n]).enumerate() {
            *w = if c.is_finite() {
                libm::expf(-(c - min) * inv)
            } else {
                0.0
            };
            acc[i % LANES] += *w;
        }
        let sum: f32 = acc.iter().sum();
        let norm = 1.0 / sum; // sum ≥ 1: the minimum has weight exp(0)
        let mut sq = [0.0f32; LANES];
        for (i, w) in self.weight[..n].iter_mut().enumerate() {
            *w *= norm;
            sq[i % LANES] += *w * *w;
        }
        let ess = 1.0 / sq.iter().sum::<f32>();
        (min, ess)
    }

    /// U_t += Σ_k w_k ε_k,t with ε the perturbation actually applied after clamping.
    pub fn update(
        &self,
        p: &Params,
        u_v: &mut [f32; MAX_HORIZON],
        u_w: &mut [f32; MAX_HORIZON],
        bank: &[f32; BANK_LEN],
        offsets: &[(usize, usize); MAX_HORIZON],
    ) {
        let n = p.samples;
        let (vmin, vmax, wmin, wmax) = p.limits;
        for t in 0..p.steps {
            let (ov, ow) = offsets[t];
            let ev = &bank[ov..ov + n];
            let ew = &bank[ow..ow + n];
            let (uv, uw) = (u_v[t], u_w[t]);
            let mut av = [0.0f32; LANES];
            let mut aw = [0.0f32; LANES];
            let wts = &self.weight[..n];
            let mask = &self.mask[..n];
            let chunks = n / LANES;
            for ch in 0..chunks {
                for l in 0..LANES {
                    let k = ch * LANES + l;
                    let v = (uv + p.std.0 * ev[k] * mask[k]).max(vmin).min(vmax);
                    let w = (uw + p.std.1 * ew[k] * mask[k]).max(wmin).min(wmax);
                    av[l] += wts[k] * (v - uv);
                    aw[l] += wts[k] * (w - uw);
                }
            }
            for k in chunks * LANES..n {
                let v = (uv + p.std.0 * ev[k] * mask[k]).max(vmin).min(vmax);
                let w = (uw + p.std.1 * ew[k] * mask[k]).max(wmin).min(wmax);
                av[0] += wts[k] * (v - uv);
                aw[0] += wts[k] * (w - uw);
            }
            u_v[t] = uv + av.iter().sum::<f32>();
            u_w[t] = uw + aw.iter().sum::<f32>();
        }
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Self::new()
    }
}
