//! The sweep: methods × scenarios × densities × instances, in parallel, aggregated into rows.

use crate::episode::{run, Metrics, Options};
use crate::methods::Method;
use crate::scenario::{generate, Kind, Scenario};
use adap_rpf::PlannerConfig;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::BTreeMap;

/// One aggregated row of results.json (rates in %).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    /// Method key.
    pub method: String,
    /// Observation model (`benchmark`, `oracle` or `noisy`).
    pub observation: String,
    /// Scenario name (circular, crowd, parallel, perpendicular).
    pub scenario: String,
    /// Number of pedestrians (the target not counted).
    pub humans: usize,
    /// Episodes averaged.
    pub episodes: usize,
    /// Target visibility rate, %.
    pub tvr: f64,
    /// Collision-free rate, %.
    pub cvr: f64,
    /// Share of episodes not ended by a collision that was the robot's fault, %
    /// ([`Metrics::cv_at_fault`]; ≥ `cvr`).
    pub cvr_at_fault: f64,
    /// Share of episodes not ended by a collision while the robot moved faster than
    /// 0.1 m/s, % ([`Metrics::cv_moving`]; between `cvr` and `cvr_at_fault`).
    pub cvr_moving: f64,
    /// Task success rate, %.
    pub tsr: f64,
    /// Time in the target's personal zone, s.
    pub tpz_s: f64,
    /// Time intruding on pedestrians' privacy zone, s.
    pub tprz_s: f64,
    /// Mean planning time per step, ms.
    pub apt_ms: f64,
}

/// The instances a sweep runs.
pub fn generated(kinds: &[Kind], densities: &[usize], instances: u32, seed: u64) -> Vec<Scenario> {
    let mut v = Vec::new();
    for &k in kinds {
        for &h in densities {
            for i in 1..=instances {
                v.push(generate(k, h, i, seed));
            }
        }
    }
    v
}

/// One episode's identity and metrics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpisodeRecord {
    /// Method key.
    pub method: String,
    /// Observation model.
    pub observation: String,
    /// Scenario instance name.
    pub instance: String,
    /// Scenario kind.
    pub scenario: String,
    /// Number of pedestrians (the target not counted).
    pub humans: usize,
    /// The episode's metrics.
    pub metrics: Metrics,
}

/// Runs every method on every scenario, in parallel, with a progress bar when `progress`.
pub fn run_all(
    methods: &[Method],
    scenarios: &[Scenario],
    base: &PlannerConfig,
    opt: &Options,
    progress: bool,
) -> Result<Vec<EpisodeRecord>, String> {
    let jobs: Vec<(Method, &Scenario)> = methods
        .iter()
        .flat_map(|&m| scenarios.iter().map(move |s| (m, s)))
        .collect();
    let pb = if progress {
        let pb = ProgressBar::new(jobs.len() as u64);
        if let Ok(st) = ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} episodes, eta {eta}",
        ) {
            pb.set_style(st.progress_chars("=> "));
        }
        pb
    } else {
        ProgressBar::hidden()
    };
    let out: Result<Vec<EpisodeRecord>, String> = jobs
        .par_iter()
        .map(|&(m, s)| {
            let o = run(s, m, base, opt)?;
            pb.inc(1);
            Ok(EpisodeRecord {
                method: m.key().to_string(),
                observation: opt.observation.key().to_string(),
                instance: s.name.clone(),
                scenario: s.kind.name().to_string(),
                humans: s.density(),
                metrics: o.metrics,
            })
        })
        .collect();
    pb.finish_and_clear();
    out
}

/// Averages episodes per (method, observation, scenario, humans), in method order, then
/// observation, then scenario order.
pub fn aggregate(methods: &[Method], eps: &[EpisodeRecord]) -> Vec<Row> {
    type Key = (usize, String, String, usize);
    let mut groups: BTreeMap<Key, Vec<&Metrics>> = BTreeMap::new();
    for e in eps {
        let mi = methods
            .iter()
            .position(|m| m.key() == e.method)
            .unwrap_or(usize::MAX);
        groups
            .entry((mi, e.observation.clone(), e.scenario.clone(), e.humans))
            .or_default()
            .push(&e.metrics);
    }
    groups
        .into_iter()
        .map(|((mi, observation, sc, h), ms)| {
            let n = ms.len() as f64;
            let mean = |f: &dyn Fn(&Metrics) -> f64| ms.iter().map(|m| f(m)).sum::<f64>() / n;
            Row {
                method: methods
                    .get(mi)
                    .map_or_else(|| "?".to_string(), |m| m.key().to_string()),
                observation,
                scenario: sc,
                humans: h,
                episodes: ms.len(),
                tvr: 100.0 * mean(&|m| m.tvr),
                cvr: 100.0 * mean(&|m| m.cv),
                cvr_at_fault: 100.0 * mean(&|m| m.cv_at_fault),
                cvr_moving: 100.0 * mean(&|m| m.cv_moving),
                tsr: 100.0 * mean(&|m| m.ts),
                tpz_s: mean(&|m| m.tpz_s),
                tprz_s: mean(&|m| m.tprz_s),
                apt_ms: mean(&|m| m.apt_ms),
            }
        })
        .collect()
}
