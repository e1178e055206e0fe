//! The `follow-bench` command line: demo, sweep, episode rendering, scenario check.

use follow_bench::crowd_cli;
use follow_bench::crowds::CrowdOptions;
use follow_bench::episode::{run, Options};
use follow_bench::methods::Method;
use follow_bench::observe::ObservationMode;
use follow_bench::render;
use follow_bench::report::{self, Metric};
use follow_bench::scenario::{self, Kind, Scenario};
use follow_bench::sim::VisibilityRule;
use follow_bench::sweep;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const HELP: &str = "\
follow-bench: the Follow-Bench dynamic-crowd benchmark, re-implemented, running the adap-rpf planner

USAGE:
    follow-bench <COMMAND> [OPTIONS]

COMMANDS:
    demo              Run the built-in default episode (crowd, 10 pedestrians), print its metrics
                      and write a picture (no files needed)
    sweep             Run methods x scenarios x densities x instances; write results.json, one
                      markdown table per metric (with the paper's numbers) and SVG plots
    episode           Run and render one instance (generated, a benchmark YAML file, or one
                      recorded pedestrian of a crowd file: --crowd FILE --target ID)
    crowds            Replay recorded pedestrian scenes (every *.txt of --data-dir, ETH/UCY
                      format): one episode per eligible recorded person as the target
    synth-crowds      Write generated crowd scenes to tune on (ETH/UCY format, people who
                      avoid each other but not the robot): one file per --people entry
                      (people present at once), seeded by --seed, into --out
    check-scenarios   Compare the generator with the benchmark's scenario files (start/goal
                      statistics) and measure the beam-vs-raster visibility rule difference

OPTIONS (where they apply):
    --out DIR                 Output directory [default: out/<command>]
    --method KEY              One method (episode, demo) [default: adap-rpf]
    --methods K1,K2,..        Methods (sweep, crowds) [default: all]
    --scenarios S1,S2,..      circular,crowd,parallel,perpendicular [default: all]
    --densities 5,10,..       Pedestrian counts [default: 5,10,15,20,25,30]
    --people N1,N2,..         People present at once (synth-crowds) [default: 15,30,45]
    --instances N             Generated instances per scenario and density [default: 20]
    --seed N                  Generator seed [default: 1]
    --scenario-dir DIR        Use the benchmark's YAML files from DIR instead of the generator
    --scenario FILE           One YAML file (episode)
    --generate KIND:H:I       One generated instance, e.g. crowd:20:3 (episode)
    --frame K                 Frame to draw (episode) [default: last]
    --visibility RULE         raster (the benchmark's) or beam [default: raster]
    --observation MODE        What the planner is told: benchmark (what the lidar sees, edge
                              within 5 m, exact), oracle (everyone, always) or noisy (a
                              detector: σ 0.1 m, 10 % misses, id switches, seeded by --seed)
                              [default: benchmark]
    --noise S,M,R[,V]         Noisy detector: position σ (m), miss rate, id switches per s
                              per pedestrian, and optionally a tracker's velocity with each
                              detection, the true one plus noise of σ V (m/s)
                              [default: 0.1,0.1,0.0333, no velocity]
    --max-steps N             Override the episode horizon (2*m of the eval config)
    --planner-config FILE     PlannerConfig as JSON (missing fields keep PlannerConfig::default())
    --paper                   Use PlannerConfig::paper() (the paper's values) instead of the default
    --reference-offset M      Hand the planner the pose M metres ahead of the body origin
                              (0.25 = footprint centre) [default: 0]
    --data-dir DIR            Recorded scenes (crowds) [default: shared/crowds, searched
                              upward from the current directory]
    --crowd FILE              One recorded scene (episode, with --target)
    --target ID               Pedestrian id of the file to follow (episode --crowd)
    --edge-pad S              Replayed people are extrapolated S s before entering and after
                              leaving the recording (crowds) [default: 2]
    --jobs N                  Worker threads [default: all cores]
    --no-progress             No progress bar
    -h, --help                This help

METHODS:
    adap-rpf, abl-fixed-point, abl-no-prediction, abl-pred-mppi-only, abl-pred-sampling-only,
    kf-fixed-point (fixed point + Kalman, RDA-Traj-like, our MPPI),
    predefined-points (Vu/Hoeller-like, our MPPI)
";

#[derive(Debug, Default)]
struct Args {
    command: String,
    out: Option<PathBuf>,
    method: Option<Method>,
    methods: Option<Vec<Method>>,
    scenarios: Option<Vec<Kind>>,
    densities: Option<Vec<usize>>,
    people: Option<Vec<usize>>,
    instances: Option<u32>,
    seed: u64,
    scenario_dir: Option<PathBuf>,
    scenario: Option<PathBuf>,
    generate: Option<(Kind, usize, u32)>,
    frame: Option<usize>,
    visibility: Option<VisibilityRule>,
    observation: ObservationMode,
    noise: follow_bench::observe::NoiseParams,
    max_steps: Option<u32>,
    planner_config: Option<PathBuf>,
    jobs: Option<usize>,
    no_progress: bool,
    reference_offset: f64,
    paper: bool,
    data_dir: Option<PathBuf>,
    crowd: Option<PathBuf>,
    target: Option<u32>,
    edge_pad: Option<f64>,
}

fn list<T>(s: &str, what: &str, f: impl Fn(&str) -> Option<T>) -> Result<Vec<T>, String> {
    let v: Result<Vec<T>, String> = s
        .split(',')
        .filter(|x| !x.is_empty())
        .map(|x| f(x.trim()).ok_or_else(|| format!("unknown {what} `{x}`")))
        .collect();
    let v = v?;
    if v.is_empty() {
        return Err(format!("empty list of {what}s"));
    }
    Ok(v)
}

fn parse_args() -> Result<Option<Args>, String> {
    use lexopt::prelude::*;
    let mut a = Args {
        seed: 1,
        ..Args::default()
    };
    let mut p = lexopt::Parser::from_env();
    let e = |x: lexopt::Error| x.to_string();
    while let Some(arg) = p.next().map_err(e)? {
        macro_rules! val {
            () => {
                p.value()
                    .map_err(e)?
                    .into_string()
                    .map_err(|_| "argument is not valid UTF-8".to_string())
            };
        }
        let num = |s: String, what: &str| -> Result<u64, String> {
            s.parse::<u64>()
                .map_err(|_| format!("{what} must be a non-negative integer, got `{s}`"))
        };
        match arg {
            Short('h') | Long("help") => return Ok(None),
            Value(v) if a.command.is_empty() => {
                a.command = v
                    .into_string()
                    .map_err(|_| "command is not valid UTF-8".to_string())?;
            }
            Long("out") => a.out = Some(PathBuf::from(val!()?)),
            Long("method") => {
                let v = val!()?;
                a.method = Some(Method::parse(&v).ok_or_else(|| format!("unknown method `{v}`"))?);
            }
            Long("methods") => a.methods = Some(list(&val!()?, "method", Method::parse)?),
            Long("scenarios") => a.scenarios = Some(list(&val!()?, "scenario", Kind::parse)?),
            Long("densities") => {
                let d = list(&val!()?, "density", |x| x.parse::<usize>().ok())?;
                if d.iter().any(|&h| h > 31) {
                    return Err("densities above 31 exceed the planner's capacity".into());
                }
                a.densities = Some(d);
            }
            Long("people") => {
                let d = list(&val!()?, "people count", |x| x.parse::<usize>().ok())?;
                if d.iter().any(|&h| h == 0 || h > 200) {
                    return Err("--people counts must be in 1..=200".into());
                }
                a.people = Some(d);
            }
            Long("instances") => {
                let n = num(val!()?, "--instances")?;
                if n == 0 || n > 100_000 {
                    return Err("--instances must be in 1..=100000".into());
                }
                a.instances = Some(n as u32);
            }
            Long("seed") => a.seed = num(val!()?, "--seed")?,
            Long("scenario-dir") => a.scenario_dir = Some(PathBuf::from(val!()?)),
            Long("scenario") => a.scenario = Some(PathBuf::from(val!()?)),
            Long("generate") => {
                let v = val!()?;
                let parts: Vec<&str> = v.split(':').collect();
                let bad = || format!("--generate wants KIND:H:I (e.g. crowd:20:3), got `{v}`");
                if parts.len() != 3 {
                    return Err(bad());
                }
                let k = Kind::parse(parts[0]).ok_or_else(bad)?;
                let h: usize = parts[1].parse().map_err(|_| bad())?;
                let i: u32 = parts[2].parse().map_err(|_| bad())?;
                if h > 31 {
                    return Err("at most 31 pedestrians".into());
                }
                a.generate = Some((k, h, i));
            }
            Long("frame") => a.frame = Some(num(val!()?, "--frame")? as usize),
            Long("visibility") => {
                a.visibility = Some(match val!()?.as_str() {
                    "raster" => VisibilityRule::Raster,
                    "beam" => VisibilityRule::Beam,
                    o => return Err(format!("--visibility must be raster or beam, got `{o}`")),
                })
            }
            Long("observation") => {
                let v = val!()?;
                a.observation = ObservationMode::parse(&v).ok_or_else(|| {
                    format!("--observation must be benchmark, oracle or noisy, got `{v}`")
                })?;
            }
            Long("noise") => {
                let v = val!()?;
                let x = list(&v, "noise value", |x| x.parse::<f64>().ok())?;
                let ok =
                    (x.len() == 3 || x.len() == 4) && x.iter().all(|x| x.is_finite() && *x >= 0.0);
                if !ok || x[0] > 10.0 || x[1] > 1.0 || x[2] > 100.0 || x.get(3) > Some(&10.0) {
                    return Err(format!(
                        "--noise wants SIGMA,MISS,RATE[,VSIGMA] (σ ≤ 10 m, miss ≤ 1, rate ≤ 100/s, \
                         velocity σ ≤ 10 m/s), got `{v}`"
                    ));
                }
                a.noise = follow_bench::observe::NoiseParams {
                    pos_sigma: x[0],
                    miss_rate: x[1],
                    id_switch_rate: x[2],
                    vel_sigma: x.get(3).copied(),
                };
            }
            Long("max-steps") => {
                let n = num(val!()?, "--max-steps")?;
                if n == 0 || n > 100_000 {
                    return Err("--max-steps must be in 1..=100000".into());
                }
                a.max_steps = Some(n as u32);
            }
            Long("planner-config") => a.planner_config = Some(PathBuf::from(val!()?)),
            Long("jobs") => {
                let n = num(val!()?, "--jobs")?;
                if n == 0 {
                    return Err("--jobs must be at least 1".into());
                }
                a.jobs = Some(n as usize);
            }
            Long("data-dir") => a.data_dir = Some(PathBuf::from(val!()?)),
            Long("crowd") => a.crowd = Some(PathBuf::from(val!()?)),
            Long("target") => {
                let n = num(val!()?, "--target")?;
                a.target = Some(u32::try_from(n).map_err(|_| "--target is too large")?);
            }
            Long("edge-pad") => {
                let v = val!()?;
                let x: f64 = v
                    .parse()
                    .map_err(|_| format!("--edge-pad must be a number, got `{v}`"))?;
                if !(0.0..=10.0).contains(&x) {
                    return Err("--edge-pad must be within 0..=10 s".into());
                }
                a.edge_pad = Some(x);
            }
            Long("no-progress") => a.no_progress = true,
            Long("paper") => a.paper = true,
            Long("reference-offset") => {
                let v = val!()?;
                let x: f64 = v
                    .parse()
                    .map_err(|_| format!("--reference-offset must be a number, got `{v}`"))?;
                if !(-1.0..=1.0).contains(&x) {
                    return Err("--reference-offset must be within ±1 m".into());
                }
                a.reference_offset = x;
            }
            _ => return Err(arg.unexpected().to_string()),
        }
    }
    if a.command.is_empty() {
        return Ok(None);
    }
    Ok(Some(a))
}

fn planner_config(a: &Args) -> Result<adap_rpf::PlannerConfig, String> {
    let cfg = match &a.planner_config {
        None if a.paper => adap_rpf::PlannerConfig::paper(),
        Some(_) if a.paper => {
            return Err("give either --paper or --planner-config, not both".into())
        }
        None => {
            // The benchmark robot's footprint centre is 0.25 m ahead of its pose origin
            // (body x ∈ [−0.1, 0.6]): robot geometry, so keep-out distances start there.
            let mut c = adap_rpf::PlannerConfig::default();
            c.mppi.body_offset = follow_bench::sim::FOOTPRINT_CENTRE_OFFSET;
            // The guard's footprint is this robot's box (0.7 × 0.55 m about that centre).
            let (x0, x1, y0, y1) = follow_bench::geom::FOOTPRINT;
            c.guard.half_length = ((x1 - x0) / 2.0) as f32;
            c.guard.half_width = ((y1 - y0) / 2.0) as f32;
            // This robot brakes to zero within one 0.1 s step (the benchmark's acceleration
            // rule), i.e. at 20 m/s² from its 2 m/s; the guard assumes 4 m/s², the lowest of
            // 2, 3, 4, 8 that cost no TSR on the tuning seeds 101 and 202 (docs/crowds.md).
            c.guard.decel = 4.0;
            // It gains speed at 2 m/s² and turn rate at π rad/s² (its acceleration rule):
            // the guard models each stop from its measured velocity under those limits.
            c.guard.accel = follow_bench::sim::ROBOT_ACC.0 as f32;
            c.guard.accel_omega = follow_bench::sim::ROBOT_ACC.1 as f32;
            c
        }
        Some(p) => {
            let t = std::fs::read_to_string(p)
                .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
            serde_json::from_str(&t).map_err(|e| format!("{}: {e}", p.display()))?
        }
    };
    cfg.validate().map_err(|e| e.to_string())?;
    Ok(cfg)
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn options(a: &Args, trace: bool) -> Options {
    Options {
        rule: a.visibility.unwrap_or(VisibilityRule::Raster),
        trace,
        max_steps: a.max_steps,
        reference_offset: a.reference_offset,
        observation: a.observation,
        observation_seed: a.seed,
        noise: a.noise,
    }
}

fn print_metrics(m: &follow_bench::episode::Metrics, max_steps: u32) {
    println!(
        "TVR {:.1} %  collision-free {}  success {}  TPZ {:.1} s  TPrZ {:.1} s  APT {:.2} ms  ({} of {} steps)",
        100.0 * m.tvr,
        if m.cv > 0.5 { "yes" } else { "NO" },
        if m.ts > 0.5 { "yes" } else { "no" },
        m.tpz_s,
        m.tprz_s,
        m.apt_ms,
        m.steps,
        max_steps
    );
}

/// Runs one traced episode and writes its pictures and metrics.
fn episode_out(a: &Args, sc: &Scenario, method: Method, out: &Path) -> Result<(), String> {
    let cfg = planner_config(a)?;
    let opt = options(a, true);
    let t = std::time::Instant::now();
    let o = run(sc, method, &cfg, &opt)?;
    let max_steps = opt.max_steps.unwrap_or_else(|| sc.max_steps());
    println!(
        "{} on {} ({} pedestrians, {:?} visibility, {} observation): {:.2} s wall",
        method.label(),
        sc.name,
        sc.density(),
        opt.rule,
        opt.observation.key(),
        t.elapsed().as_secs_f64()
    );
    print_metrics(&o.metrics, max_steps);
    let last = o.frames.len().saturating_sub(1);
    let k = a.frame.unwrap_or(last).min(last);
    let title = format!("{} — {}", method.label(), sc.name);
    let pic = out.join("episode.svg");
    write(&pic, &render::svg(sc, &o.frames, k, &title))?;
    let strip: Vec<usize> = [last / 4, last / 2, 3 * last / 4]
        .into_iter()
        .filter(|&i| i < last)
        .collect();
    for (n, &i) in strip.iter().enumerate() {
        write(
            &out.join(format!("frame-{}.svg", n + 1)),
            &render::svg(sc, &o.frames, i, &title),
        )?;
    }
    let json = serde_json::json!({
        "method": method.key(), "observation": opt.observation, "scenario": sc.name, "humans": sc.density(),
        "max_steps": max_steps, "metrics": o.metrics,
        "beam_vs_raster_disagreeing_steps": o.rule_disagreements,
    });
    write(
        &out.join("episode.json"),
        &serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?,
    )?;
    println!("wrote {} (and frame-1..3.svg, episode.json)", pic.display());
    Ok(())
}

/// The benchmark's scenario directory: `FOLLOW_BENCH_SCENARIOS`, else `shared/followbench/
/// scenarios` searched upward from the current directory.
fn default_scenario_dir() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("FOLLOW_BENCH_SCENARIOS") {
        return Some(PathBuf::from(p));
    }
    let mut d = std::env::current_dir().ok()?;
    loop {
        let c = d.join("shared/followbench/scenarios");
        if c.is_dir() {
            return Some(c);
        }
        if !d.pop() {
            return None;
        }
    }
}

fn crowd_options(a: &Args) -> CrowdOptions {
    CrowdOptions {
        observation: a.observation,
        observation_seed: a.seed,
        trace: false,
        reference_offset: a.reference_offset,
        edge_pad_s: a.edge_pad.unwrap_or(follow_bench::crowds::EDGE_PAD_S),
    }
}

/// `rel` searched upward from the current directory.
fn find_upward(rel: &str) -> Option<PathBuf> {
    let mut d = std::env::current_dir().ok()?;
    loop {
        let c = d.join(rel);
        if c.is_dir() {
            return Some(c);
        }
        if !d.pop() {
            return None;
        }
    }
}

fn cmd_check(a: &Args) -> Result<(), String> {
    let dir = a
        .scenario_dir
        .clone()
        .or_else(default_scenario_dir)
        .ok_or("no --scenario-dir given and no shared/followbench/scenarios found upward")?;
    let real = scenario::load_dir(&dir).map_err(|e| e.to_string())?;
    let instances = a.instances.unwrap_or(20);
    let mut md = String::from("# Generator vs the benchmark's scenario files\n\n");
    md.push_str(&format!(
        "Real: {} files in `{}`; generated: {instances} instances per scenario and density, seed {}.\nEach cell: mean [min, max].\n\n",
        real.len(),
        dir.display(),
        a.seed
    ));
    md.push_str("| scenario | source | peds | start x | start y | goal x | goal y | start–goal dist | min start sep | min dist to target |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let f = |t: (f64, f64, f64)| format!("{:.2} [{:.2}, {:.2}]", t.0, t.1, t.2);
    for k in Kind::ALL {
        let r: Vec<&Scenario> = real.iter().filter(|s| s.kind == k).collect();
        let dens: Vec<usize> = {
            let mut d: Vec<usize> = r.iter().map(|s| s.density()).collect();
            d.sort_unstable();
            d.dedup();
            d
        };
        let g = sweep::generated(&[k], &dens, instances, a.seed);
        let gr: Vec<&Scenario> = g.iter().collect();
        for (name, set) in [("real", &r), ("generated", &gr)] {
            let s = scenario::stats(set);
            md.push_str(&format!(
                "| {} | {name} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} |\n",
                k.name(),
                s.n,
                f(s.sx),
                f(s.sy),
                f(s.gx),
                f(s.gy),
                f(s.len),
                s.min_sep,
                s.min_target
            ));
        }
    }
    // Visibility rule difference, measured on the real files with Adap-RPF.
    let cfg = planner_config(a)?;
    use rayon::prelude::*;
    let res: Vec<(u32, u32, f64, f64)> = real
        .par_iter()
        .map(|sc| {
            let ra =
                run(sc, Method::AdapRpf, &cfg, &options(a, true)).map_err(|e| e.to_string())?;
            let mut ob = options(a, false);
            ob.rule = VisibilityRule::Beam;
            let rb = run(sc, Method::AdapRpf, &cfg, &ob).map_err(|e| e.to_string())?;
            Ok((
                ra.rule_disagreements,
                ra.metrics.steps,
                ra.metrics.tvr,
                rb.metrics.tvr,
            ))
        })
        .collect::<Result<_, String>>()?;
    let dis: u32 = res.iter().map(|r| r.0).sum();
    let steps: u32 = res.iter().map(|r| r.1).sum();
    let tvr_r = res.iter().map(|r| r.2).sum::<f64>() / res.len() as f64 * 100.0;
    let tvr_b = res.iter().map(|r| r.3).sum::<f64>() / res.len() as f64 * 100.0;
    md.push_str(&format!(
        "\n## Visibility rule: raster + flood fill (used) vs single beam hit\n\nAdap-RPF on the {} real files: the two rules disagree on {dis} of {steps} steps ({:.2} %); mean TVR {:.2} % (raster) vs {:.2} % (beam rule, separate runs).\n",
        real.len(),
        100.0 * dis as f64 / steps.max(1) as f64,
        tvr_r,
        tvr_b
    ));
    print!("{md}");
    if let Some(out) = &a.out {
        write(&out.join("scenario-check.md"), &md)?;
    }
    Ok(())
}

fn cmd_sweep(a: &Args) -> Result<(), String> {
    let cfg = planner_config(a)?;
    let methods = a.methods.clone().unwrap_or_else(|| Method::ALL.to_vec());
    let kinds = a.scenarios.clone().unwrap_or_else(|| Kind::ALL.to_vec());
    let dens = a
        .densities
        .clone()
        .unwrap_or_else(|| report::PAPER_DENSITIES.to_vec());
    let scs: Vec<Scenario> = match &a.scenario_dir {
        Some(d) => scenario::load_dir(d)
            .map_err(|e| e.to_string())?
            .into_iter()
            .filter(|s| kinds.contains(&s.kind) && dens.contains(&s.density()))
            .collect(),
        None => sweep::generated(&kinds, &dens, a.instances.unwrap_or(20), a.seed),
    };
    if scs.is_empty() {
        return Err("no scenario selected".into());
    }
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out/sweep"));
    println!(
        "{} methods x {} scenario instances = {} episodes on {} threads, {} observation",
        methods.len(),
        scs.len(),
        methods.len() * scs.len(),
        rayon::current_num_threads(),
        a.observation.key()
    );
    let wall = std::time::Instant::now();
    let cpu0 = cpu_seconds();
    let eps = sweep::run_all(&methods, &scs, &cfg, &options(a, false), !a.no_progress)?;
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
    let rows = sweep::aggregate(&methods, &eps);
    write(
        &out.join("results.json"),
        &serde_json::to_string_pretty(&rows).map_err(|e| e.to_string())?,
    )?;
    write(
        &out.join("episodes.json"),
        &serde_json::to_string(&eps).map_err(|e| e.to_string())?,
    )?;
    let mut all = String::new();
    for m in Metric::ALL {
        let t = report::markdown(&rows, &methods, m);
        write(&out.join(format!("{}.md", m.key())), &t)?;
        write(
            &out.join(format!("{}.svg", m.key())),
            &report::plot(&rows, &methods, m),
        )?;
        all.push_str(&t);
        all.push('\n');
    }
    let meta = serde_json::json!({
        "episodes": eps.len(), "wall_s": wall_s, "cpu_s": cpu_s, "threads": rayon::current_num_threads(),
        "seed": a.seed, "visibility": a.visibility.unwrap_or(VisibilityRule::Raster),
        "observation": a.observation,
        "noise": if a.observation == ObservationMode::Noisy {
            match a.noise.vel_sigma {
                None => serde_json::json!([a.noise.pos_sigma, a.noise.miss_rate, a.noise.id_switch_rate]),
                Some(sv) => serde_json::json!([a.noise.pos_sigma, a.noise.miss_rate, a.noise.id_switch_rate, sv]),
            }
        } else {
            serde_json::Value::Null
        },
        "source": a.scenario_dir.as_ref().map_or("generated".to_string(), |d| d.display().to_string()),
        "planner_config": cfg,
    });
    write(
        &out.join("run.json"),
        &serde_json::to_string_pretty(&meta).map_err(|e| e.to_string())?,
    )?;
    write(&out.join("tables.md"), &all)?;
    println!(
        "{}",
        report::markdown(&rows, &methods, Metric::Tsr)
            .split("### Per scenario")
            .next()
            .unwrap_or("")
    );
    println!(
        "{} episodes in {:.1} s wall{}; wrote {}",
        eps.len(),
        wall_s,
        cpu_s.map_or(String::new(), |c| format!(", {c:.1} s CPU")),
        out.display()
    );
    Ok(())
}

/// Process CPU time (user + system) from /proc/self/stat, if available.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ut: f64 = f.get(11)?.parse().ok()?;
    let st: f64 = f.get(12)?.parse().ok()?;
    Some((ut + st) / 100.0)
}

fn real_main() -> Result<(), String> {
    let Some(a) = parse_args()? else {
        print!("{HELP}");
        return Ok(());
    };
    if let Some(j) = a.jobs {
        rayon::ThreadPoolBuilder::new()
            .num_threads(j)
            .build_global()
            .map_err(|e| e.to_string())?;
    }
    match a.command.as_str() {
        "demo" => {
            let sc = scenario::generate(Kind::Crowd, 10, 1, 1);
            let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out/demo"));
            episode_out(&a, &sc, a.method.unwrap_or(Method::AdapRpf), &out)
        }
        "episode" if a.crowd.is_some() => {
            let (Some(file), Some(id)) = (&a.crowd, a.target) else {
                return Err("episode --crowd FILE needs --target ID".into());
            };
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("out/episode"));
            crowd_cli::episode(
                file,
                id,
                a.method.unwrap_or(Method::AdapRpf),
                &planner_config(&a)?,
                &crowd_options(&a),
                a.frame,
                &out,
            )
        }
        "crowds" => {
            let dir = a
                .data_dir
                .clone()
                .or_else(|| find_upward("shared/crowds"))
                .ok_or("no --data-dir given and no shared/crowds found upward")?;
            let out = a.out.clone().unwrap_or_else(|| PathBuf::from("out/crowds"));
            crowd_cli::crowds(
                &dir,
                &out,
                &a.methods.clone().unwrap_or_else(|| Method::ALL.to_vec()),
                &planner_config(&a)?,
                &crowd_options(&a),
            )
        }
        "episode" => {
            let sc = match (&a.scenario, a.generate) {
                (Some(p), None) => scenario::load_file(p).map_err(|e| e.to_string())?,
                (None, Some((k, h, i))) => scenario::generate(k, h, i, a.seed),
                _ => {
                    return Err(
                        "episode needs exactly one of --scenario FILE or --generate KIND:H:I"
                            .into(),
                    )
                }
            };
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("out/episode"));
            episode_out(&a, &sc, a.method.unwrap_or(Method::AdapRpf), &out)
        }
        "sweep" => cmd_sweep(&a),
        "synth-crowds" => cmd_synth(&a),
        "check-scenarios" => cmd_check(&a),
        c => Err(format!("unknown command `{c}` (try --help)")),
    }
}

fn cmd_synth(a: &Args) -> Result<(), String> {
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/synth-crowds"));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    for &n in a.people.as_deref().unwrap_or(&[15, 30, 45]) {
        let p = follow_bench::synth_crowd::SynthParams::new(a.seed, n);
        let path = out.join(format!("synth-{n}-s{}.txt", a.seed));
        std::fs::write(&path, follow_bench::synth_crowd::generate(&p))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        println!("{}", path.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("follow-bench: error: {e}");
            ExitCode::from(2)
        }
    }
}
