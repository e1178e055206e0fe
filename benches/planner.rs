//! Whole-cycle and MPPI-alone benchmarks at worst-case load: 30 pedestrians plus the
//! target, 2048 MPPI samples, 30 steps, over ≥1000 cycles of a moving crowd; then the same
//! with a local map full of obstacles around the robot (0.2 m pillars every 0.6 m).
//! Ends with a `BENCH planner ...` line and a `BENCH planner_map ...` line.

#[path = "../tests/common/mod.rs"]
mod common;

use adap_rpf::capacity::{MAX_HORIZON, MAX_SAMPLES};
use adap_rpf::critic::MppiCritic;
use adap_rpf::mppi::{KeepOut, Mppi, Sight};
use adap_rpf::{Observation, Planner, PlannerConfig, Vec2};
use criterion::{criterion_group, Criterion};
use std::hint::black_box;
use std::time::Instant as Clock;

const PEDS: usize = 30;
const CYCLES: usize = 1500;

fn worst_case() -> PlannerConfig {
    let mut c = PlannerConfig::default();
    c.mppi.samples = MAX_SAMPLES;
    c.horizon = MAX_HORIZON;
    // Every optional switch on (the occlusion handling is on by default).
    c.predict.smooth_position = true;
    // The Kalman filter (with smoothing on it also gives the start positions): the costliest
    // estimator.
    c.predict.velocity =
        adap_rpf::config::VelocityEstimator::Kalman(adap_rpf::config::KalmanNoise::DEFAULT);
    c.predict.interaction = 2.0;
    // Two restart groups around seeds that test every keep-out at every step and side.
    c.mppi.restart_seed = adap_rpf::config::RestartSeed::Detour;
    // The detector-noise estimate runs every cycle (the filter is on already).
    c.predict.auto_smooth = 0.05;
    // The line-of-sight term (off by default) over every pedestrian near the sight line.
    c.mppi.sight_radius = 0.8;
    c
}

fn criterion_benches(c: &mut Criterion) {
    let cfg = worst_case();
    let mut planner = Box::new(Planner::new(cfg).expect("config"));
    let mut crowd = common::Crowd::new(PEDS, 7);
    c.bench_function("planner_cycle_2048x30_31people", |b| {
        b.iter(|| {
            let out = planner.update(&crowd.observation());
            crowd.advance(out.command);
            black_box(out)
        })
    });
    let mut planner = Box::new(Planner::new(cfg).expect("config"));
    let mut crowd = common::Crowd::new(PEDS, 7);
    c.bench_function("planner_cycle_2048x30_31people_map", |b| {
        b.iter(|| {
            let map = common::pillar_map(crowd.robot);
            let out = planner.update(&Observation {
                map: Some(&map),
                ..crowd.observation()
            });
            crowd.advance(out.command);
            black_box(out)
        })
    });
    // The detector-noise estimate alone (`predict.auto_smooth`, `guard.noise_sigmas`): 31
    // full tracks, the planner's 8-observation window.
    let mut tracks = adap_rpf::predict::TrackTable::new();
    let mut crowd = common::Crowd::new(PEDS, 7);
    for _ in 0..10 {
        let obs = crowd.observation();
        tracks.update(obs.time, obs.people, obs.robot.position(), obs.target_id);
        crowd.advance(adap_rpf::Command::ZERO);
    }
    c.bench_function("noise_estimate_31_tracks", |b| {
        b.iter(|| {
            black_box(adap_rpf::predict::noise::pooled_noise(
                black_box(&tracks),
                8,
            ))
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = criterion_benches
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i]
}

/// One closed-loop planner run of the per-cycle measurement: its own planner and crowd.
struct CycleRun {
    planner: Box<Planner>,
    crowd: common::Crowd,
    map: Box<adap_rpf::LocalMap>,
    with_map: bool,
    times: Vec<f64>,
    cells: u64,
    steps: u64,
}

impl CycleRun {
    fn new(cfg: PlannerConfig, with_map: bool) -> Self {
        let crowd = common::Crowd::new(PEDS, 11);
        Self {
            planner: Box::new(Planner::new(cfg).expect("config")),
            map: Box::new(common::pillar_map(crowd.robot)),
            crowd,
            with_map,
            times: Vec::with_capacity(CYCLES),
            cells: 0,
            steps: 0,
        }
    }

    /// One cycle, with the pillar map around the robot when `with_map`; timed if `record`.
    fn cycle(&mut self, record: bool) {
        *self.map = common::pillar_map(self.crowd.robot);
        let obs = Observation {
            map: self.with_map.then_some(&*self.map),
            ..self.crowd.observation()
        };
        let t0 = Clock::now();
        let out = self.planner.update(&obs);
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        if record {
            self.times.push(dt);
            self.cells += u64::from(self.planner.diagnostics().mppi.map_cells);
            self.steps += u64::from(self.planner.diagnostics().mppi.map_steps);
        }
        self.crowd.advance(black_box(out).command);
    }
}

/// MPPI alone on the same kind of scene: goal line ahead, 31 moving keep-outs, and the
/// pillar map when `with_map`.
struct MppiRun {
    mppi: Box<Mppi>,
    crowd: common::Crowd,
    paths: Vec<[Vec2; MAX_HORIZON + 1]>,
    with_map: bool,
    /// Seconds in set_map + solve, and in set_map alone.
    total: f64,
    build: f64,
}

impl MppiRun {
    fn new(with_map: bool) -> Self {
        Self {
            mppi: Box::new(Mppi::new(1)),
            crowd: common::Crowd::new(PEDS, 13),
            paths: vec![[Vec2::zeros(); MAX_HORIZON + 1]; PEDS + 1],
            with_map,
            total: 0.0,
            build: 0.0,
        }
    }

    fn cycle(&mut self, cfg: &PlannerConfig) {
        let crowd = &self.crowd;
        for (j, path) in self.paths.iter_mut().enumerate() {
            let (p, v) = if j == 0 {
                (crowd.target, [1.0, 0.0])
            } else {
                crowd.peds[j - 1]
            };
            for (k, q) in path.iter_mut().enumerate() {
                *q = Vec2::new(p[0] + v[0] * 0.1 * k as f32, p[1] + v[1] * 0.1 * k as f32);
            }
        }
        let mut goals = [Vec2::zeros(); MAX_HORIZON];
        for (k, g) in goals.iter_mut().enumerate() {
            *g = Vec2::new(
                crowd.target[0] - 1.5 + 0.1 * (k + 1) as f32,
                crowd.target[1],
            );
        }
        let keepouts: Vec<KeepOut<'_>> = self
            .paths
            .iter()
            .map(|p| KeepOut {
                path: p,
                radius: 1.2,
                weight: 4.0,
                critic: MppiCritic::Encroachment,
            })
            .collect();
        let map = common::pillar_map(crowd.robot);
        let t0 = Clock::now();
        self.mppi.set_map(cfg, self.with_map.then_some(&map));
        self.build += t0.elapsed().as_secs_f64();
        let sight = Sight::new(cfg, &self.paths[0]);
        let cmd = self
            .mppi
            .solve(cfg, crowd.robot, &goals, &keepouts, sight.as_ref());
        self.total += t0.elapsed().as_secs_f64();
        self.crowd.advance(black_box(cmd));
    }

    /// ns per sample-step (the map's table build included).
    fn ns_per_sample_step(&self) -> f64 {
        self.total * 1e9 / (CYCLES * MAX_SAMPLES * MAX_HORIZON) as f64
    }
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();

    // Without and with the map, interleaved cycle by cycle, so that both see the same load
    // of a shared machine.
    let cfg = worst_case();
    let mut runs = [CycleRun::new(cfg, false), CycleRun::new(cfg, true)];
    for i in 0..50 + CYCLES {
        for r in runs.iter_mut() {
            r.cycle(i >= 50);
        }
    }
    let mut alone = [MppiRun::new(false), MppiRun::new(true)];
    for _ in 0..CYCLES {
        for m in alone.iter_mut() {
            m.cycle(&cfg);
        }
    }
    for (r, m) in runs.iter_mut().zip(&alone) {
        r.times.sort_by(|a, b| a.total_cmp(b));
        let n = CYCLES as f64;
        let map = if r.with_map {
            format!(
                " map_cells={:.0} map_steps={:.1} map_build_us={:.1}",
                r.cells as f64 / n,
                r.steps as f64 / n,
                m.build * 1e6 / n
            )
        } else {
            String::new()
        };
        println!(
            "BENCH {} cycle_median_us={:.1} cycle_p99_us={:.1} cycle_max_us={:.1} mppi_ns_per_sample_step={:.2} samples={} horizon={} people={}{map}",
            if r.with_map { "planner_map" } else { "planner" },
            percentile(&r.times, 0.5),
            percentile(&r.times, 0.99),
            r.times[r.times.len() - 1],
            m.ns_per_sample_step(),
            MAX_SAMPLES,
            MAX_HORIZON,
            PEDS + 1
        );
    }
}
