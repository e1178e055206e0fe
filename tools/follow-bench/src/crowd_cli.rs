//! The `crowds` command and `episode --crowd FILE --target ID`: file output of the crowd
//! benchmark (results.json, episodes.json, run.json, markdown tables, SVG plots, the
//! prediction table) and the rendering of one recorded episode.

use crate::crowd::{self, Recording};
use crate::crowd_bench::{
    aggregate, episode_table, markdown, plot, run_all, scenes, select, CrowdMetric, CrowdRow,
};
use crate::crowd_predict::{literature, planner_horizon, DisplacementError};
use crate::crowds::{episode_of, run_method, CrowdOptions};
use crate::episode::Frame;
use crate::geom::V2;
use crate::methods::{Method, Snapshot};
use crate::render;
use crate::scenario::{Kind, Scenario};
use adap_rpf::predict::ConstantVelocity;
use adap_rpf::PlannerConfig;
use std::fmt::Write as _;
use std::path::Path;

/// Published constant-velocity-type baselines on the literature protocol (8 observed,
/// 12 predicted, one sample apart): Social GAN (Gupta et al., CVPR 2018), Table 1, "Linear"
/// (a linear regressor on the observed positions): (scene, ADE m, FDE m).
pub const PUBLISHED_LINEAR: [(&str, f64, f64); 4] = [
    ("eth", 1.33, 2.94),
    ("hotel", 0.39, 0.72),
    ("univ", 0.82, 1.59),
    ("zara1", 0.62, 1.21),
];

fn write(path: &Path, text: &str) -> Result<(), String> {
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))
}

fn json<T: serde::Serialize>(v: &T) -> Result<String, String> {
    serde_json::to_string_pretty(v).map_err(|e| e.to_string())
}

/// Offline prediction errors of one scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PredictionRow {
    /// Scene.
    pub scene: String,
    /// The planner's CVM (its velocity estimator over its history window) on the
    /// literature protocol.
    pub lit_planner_cvm: DisplacementError,
    /// CVM from the last two observations (the usual constant-velocity baseline) on the
    /// literature protocol.
    pub lit_cvm_last2: DisplacementError,
    /// The planner's CVM on its own protocol (history at 10 Hz, 2.5 s horizon).
    pub horizon_planner_cvm: DisplacementError,
}

/// Computes the prediction table of every recording with `cfg`'s predictor.
pub fn prediction_rows(recs: &[Recording], cfg: &PlannerConfig) -> Vec<PredictionRow> {
    use rayon::prelude::*;
    let planner = ConstantVelocity::new(cfg.predict.velocity, cfg.predict.history)
        .with_position_noise(cfg.predict.position_noise);
    let last2 = ConstantVelocity::new(cfg.predict.velocity, 2);
    recs.par_iter()
        .map(|r| PredictionRow {
            scene: r.name.clone(),
            lit_planner_cvm: literature(r, &planner),
            lit_cvm_last2: literature(r, &last2),
            horizon_planner_cvm: planner_horizon(
                r,
                &planner,
                cfg.predict.history,
                cfg.horizon,
                cfg.dt() as f64,
            ),
        })
        .collect()
}

/// The prediction table in markdown.
pub fn prediction_markdown(rows: &[PredictionRow], cfg: &PlannerConfig) -> String {
    let mut s = String::from("## Prediction error on the recordings (ADE / FDE, m)\n\n");
    let _ = writeln!(
        s,
        "Literature protocol: 8 observed samples, 12 predicted, one recorded sample apart (0.4 s: 3.2 s observed, 4.8 s predicted; in ETH, whose true time base is 0.667 s per sample, 5.3 s and 8 s, counted in samples as the literature does), a window at every sample of every person. Planner protocol: {} observations at {} s (the planner's history), {} steps of {} s ({:.1} s). Published: Social GAN (Gupta et al., CVPR 2018) Table 1, \"Linear\" baseline.\n",
        cfg.predict.history,
        cfg.dt(),
        cfg.horizon,
        cfg.dt(),
        cfg.horizon as f32 * cfg.dt()
    );
    s.push_str("| scene | windows | CVM, last 2 observations (literature protocol) | planner's CVM, 8-sample end-point velocity (literature protocol) | published Linear | planner's CVM, its own 2.5 s horizon (windows) |\n|---|---|---|---|---|---|\n");
    for r in rows {
        let pubd = PUBLISHED_LINEAR
            .iter()
            .find(|p| p.0 == r.scene)
            .map_or("–".to_string(), |p| format!("{:.2} / {:.2}", p.1, p.2));
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} / {:.2} | {:.2} / {:.2} | {} | {:.2} / {:.2} ({}) |",
            r.scene,
            r.lit_cvm_last2.windows,
            r.lit_cvm_last2.ade_m,
            r.lit_cvm_last2.fde_m,
            r.lit_planner_cvm.ade_m,
            r.lit_planner_cvm.fde_m,
            pubd,
            r.horizon_planner_cvm.ade_m,
            r.horizon_planner_cvm.fde_m,
            r.horizon_planner_cvm.windows
        );
    }
    s
}

/// The whole crowd benchmark: loads `data_dir`, runs `methods`, writes everything to `out`.
pub fn crowds(
    data_dir: &Path,
    out: &Path,
    methods: &[Method],
    cfg: &PlannerConfig,
    opt: &CrowdOptions,
) -> Result<(), String> {
    let observation = opt.observation;
    let recs = crowd::load_dir(data_dir).map_err(|e| e.to_string())?;
    for r in &recs {
        println!(
            "{}: {:.4} s per frame id (a sample every {:.3} s), median walking speed {:.2} m/s",
            r.name,
            r.frame_s,
            r.frame_s * crowd::FRAME_STEP as f64,
            r.median_walking_speed()
        );
        if r.median_walking_speed() > crowd::MAX_PLAUSIBLE_WALKING_SPEED {
            eprintln!(
                "warning: {}: people walk at a median {:.2} m/s, faster than people walk: check the file's time base (crowd::KNOWN_TIME_BASES)",
                r.name,
                r.median_walking_speed()
            );
        }
    }
    let sel = select(&recs, opt.edge_pad_s);
    let total: usize = sel.iter().map(|s| s.0.len()).sum();
    println!(
        "{} scenes, {} episodes ({} skipped) x {} methods on {} threads, observation {}",
        recs.len(),
        total,
        sel.iter().map(|s| s.1.len()).sum::<usize>(),
        methods.len(),
        rayon::current_num_threads(),
        observation.key()
    );
    let opt = CrowdOptions {
        trace: false,
        ..*opt
    };
    let wall = std::time::Instant::now();
    let eps = run_all(&recs, &sel, methods, cfg, &opt)?;
    let bench_s = wall.elapsed().as_secs_f64();
    let t_pred = std::time::Instant::now();
    let preds = prediction_rows(&recs, cfg);
    let pred_s = t_pred.elapsed().as_secs_f64();
    let rows = aggregate(&recs, &sel, methods, &eps, observation.key());
    let plain: Vec<&CrowdRow> = rows.iter().map(|(r, _)| r).collect();
    write(&out.join("results.json"), &json(&plain)?)?;
    write(
        &out.join("episodes.json"),
        &serde_json::to_string(&eps).map_err(|e| e.to_string())?,
    )?;
    let skipped: Vec<_> = recs
        .iter()
        .zip(&sel)
        .map(|(r, s)| serde_json::json!({"scene": r.name, "skipped": s.1}))
        .collect();
    let scene_info: Vec<_> = recs
        .iter()
        .zip(&sel)
        .map(|(r, s)| {
            serde_json::json!({"scene": r.name, "people": r.tracks.len(),
                "max_simultaneous": r.max_simultaneous(), "episodes": s.0.len(), "skipped": s.1.len(),
                "seconds_per_frame_id": r.frame_s,
                "median_walking_speed_mps": r.median_walking_speed()})
        })
        .collect();
    write(
        &out.join("run.json"),
        &json(&serde_json::json!({
            "data_dir": data_dir.display().to_string(),
            "observation": observation.key(), "edge_pad_s": opt.edge_pad_s,
            "episodes": eps.len(), "benchmark_wall_s": bench_s, "prediction_wall_s": pred_s,
            "threads": rayon::current_num_threads(),
            "episode_rule": {
                "min_duration_s": crowd::MIN_TARGET_DURATION_S,
                "min_displacement_m": crowd::MIN_TARGET_DISPLACEMENT_M,
                "min_start_motion_m": crowd::MIN_START_MOTION_M,
                "heading_window_s": crowd::HEADING_WINDOW_S,
            },
            "scenes": scene_info, "skipped": skipped, "planner_config": cfg,
        }))?,
    )?;
    write(&out.join("prediction.json"), &json(&preds)?)?;
    let names = scenes(&recs);
    let note = format!(
        "Cells: mean over the scene's episodes. The planner was told: `{}` observation. People are extrapolated {} s before entering and after leaving the annotated area. Tuned on: none of the recordings (planner defaults from Follow-Bench generated seeds 101–808 and generated crowd scenes, `synth-crowds` seeds 11–14). Episode rule: the target is recorded ≥ {} s, displaced ≥ {} m, moving ≥ {} m in its first {} s; the robot starts {} m behind it.",
        observation.key(),
        opt.edge_pad_s,
        crowd::MIN_TARGET_DURATION_S,
        crowd::MIN_TARGET_DISPLACEMENT_M,
        crowd::MIN_START_MOTION_M,
        crowd::HEADING_WINDOW_S,
        crate::crowds::ROBOT_START_BEHIND
    );
    let mut all = format!(
        "# Crowd benchmark: recorded ETH/UCY scenes (`{}` observation)\n\n",
        observation.key()
    );
    for m in CrowdMetric::ALL {
        let t = markdown(&rows, methods, &names, m, &note);
        write(&out.join(format!("{}.md", m.key())), &t)?;
        write(
            &out.join(format!("{}.svg", m.key())),
            &plot(&rows, methods, &names, m),
        )?;
        all.push_str(&t);
        all.push('\n');
    }
    all.push_str("## Episodes, contacts, capacity and online prediction error\n\n");
    all.push_str(&episode_table(&rows, methods, &names));
    all.push('\n');
    let pm = prediction_markdown(&preds, cfg);
    write(&out.join("prediction.md"), &pm)?;
    all.push_str(&pm);
    write(&out.join("tables.md"), &all)?;
    print!(
        "{}",
        markdown(&rows, methods, &names, CrowdMetric::Tsr, &note)
    );
    print!(
        "{}",
        markdown(&rows, methods, &names, CrowdMetric::AtFault, "")
    );
    print!("{pm}");
    println!(
        "{} episodes in {:.1} s wall (+{:.1} s prediction tables); wrote {}",
        eps.len(),
        bench_s,
        pred_s,
        out.display()
    );
    Ok(())
}

fn shift(p: V2, d: V2) -> V2 {
    p + d
}

fn shift_snapshot(s: &Snapshot, d: V2) -> Snapshot {
    Snapshot {
        candidates: s.candidates.iter().map(|&(c, ok)| (c + d, ok)).collect(),
        point: s.point.map(|p| p + d),
        goals: s.goals.iter().map(|&g| g + d).collect(),
        rollout: s.rollout.iter().map(|&g| g + d).collect(),
        status: s.status.clone(),
    }
}

/// Frames for a picture of frame `k`: everyone present at `k` (target first), each shown
/// at their nearest recorded position in earlier frames, everything shifted by `d` (the
/// renderer draws the 30 × 30 m positive quadrant).
fn picture_frames(frames: &[Frame], ids: &[Vec<u32>], k: usize, d: V2) -> Vec<Frame> {
    let keep = &ids[k];
    let mut last: Vec<Option<V2>> = vec![None; keep.len()];
    // First known position of each, for frames before they appear.
    let mut first: Vec<Option<V2>> = vec![None; keep.len()];
    for (f, fid) in frames.iter().zip(ids).take(k + 1) {
        for (j, id) in keep.iter().enumerate() {
            if first[j].is_none() {
                if let Some(i) = fid.iter().position(|x| x == id) {
                    first[j] = Some(f.people[i]);
                }
            }
        }
    }
    frames[..=k]
        .iter()
        .zip(ids)
        .map(|(f, fid)| {
            let people = keep
                .iter()
                .enumerate()
                .map(|(j, id)| {
                    let p = fid
                        .iter()
                        .position(|x| x == id)
                        .map(|i| f.people[i])
                        .or(last[j])
                        .or(first[j])
                        .unwrap_or(V2::ZERO);
                    last[j] = Some(p);
                    shift(p, d)
                })
                .collect();
            Frame {
                robot: (f.robot.0 + d.x, f.robot.1 + d.y, f.robot.2),
                people,
                scan: f.scan.clone(),
                visible: f.visible,
                plan: shift_snapshot(&f.plan, d),
            }
        })
        .collect()
}

/// Runs and renders the episode following pedestrian `target` of the recording `file`.
pub fn episode(
    file: &Path,
    target: u32,
    method: Method,
    cfg: &PlannerConfig,
    opt: &CrowdOptions,
    frame: Option<usize>,
    out: &Path,
) -> Result<(), String> {
    let observation = opt.observation;
    let rec = crowd::load_file(file).map_err(|e| e.to_string())?;
    let ti = rec
        .index_of(target)
        .ok_or_else(|| format!("{}: no pedestrian {target}", file.display()))?;
    let ep = episode_of(&rec, ti, opt.edge_pad_s).map_err(|s| {
        format!(
            "{}: the robot's start behind pedestrian {target} overlaps pedestrian {}",
            file.display(),
            s.overlaps
        )
    })?;
    if ep.steps == 0 {
        return Err(format!(
            "{}: pedestrian {target} is recorded for less than one step",
            file.display()
        ));
    }
    let elig = crowd::eligibility(&rec.tracks[ti]);
    let opt = CrowdOptions {
        trace: true,
        ..*opt
    };
    let o = run_method(&rec, &ep, method, cfg, &opt)?;
    let m = &o.metrics;
    println!(
        "{} following pedestrian {target} of {} ({} steps, {:?} by the episode rule, {} observation)",
        method.label(),
        rec.name,
        ep.steps,
        elig,
        observation.key()
    );
    println!(
        "TVR {:.1} %  success {}  contact steps {}  moving contact {}  at-fault {}  TPZ {:.1} s  TPrZ {:.1} s  min clearance {:.2} m  APT {:.2} ms  ({} of {} steps)",
        100.0 * m.bench.tvr,
        if m.ts > 0.5 { "yes" } else { "no" },
        m.contact_steps,
        m.moving_contact_step
            .map_or("no".to_string(), |k| format!("from step {k}")),
        if m.at_fault { "YES" } else { "no" },
        m.bench.tpz_s,
        m.bench.tprz_s,
        m.min_clearance_m,
        m.bench.apt_ms,
        m.bench.steps,
        ep.steps
    );
    let (lo, _) = rec.bounds();
    let d = V2::new(4.0 - lo.x, 4.0 - lo.y);
    let sc = Scenario {
        name: format!(
            "{} pedestrian {target} (coordinates shifted by {:+.2}, {:+.2} m)",
            rec.name, d.x, d.y
        ),
        kind: Kind::Crowd,
        robot: ep.robot,
        target_start: rec.tracks[ti].samples[0],
        target_goal: rec.tracks[ti].samples[rec.tracks[ti].samples.len() - 1],
        humans: vec![],
    };
    let last = o.frames.len().saturating_sub(1);
    if o.frames.is_empty() {
        return Err("the episode has no frames".into());
    }
    let title = format!("{} — {} pedestrian {target}", method.label(), rec.name);
    let k = frame.unwrap_or(last).min(last);
    let pic = out.join("episode.svg");
    write(
        &pic,
        &render::svg(
            &sc,
            &picture_frames(&o.frames, &o.frame_ids, k, d),
            k,
            &title,
        ),
    )?;
    for (n, i) in [last / 4, last / 2, 3 * last / 4]
        .into_iter()
        .filter(|&i| i < last)
        .enumerate()
    {
        write(
            &out.join(format!("frame-{}.svg", n + 1)),
            &render::svg(
                &sc,
                &picture_frames(&o.frames, &o.frame_ids, i, d),
                i,
                &title,
            ),
        )?;
    }
    write(
        &out.join("episode.json"),
        &json(&serde_json::json!({
            "method": method.key(), "scene": rec.name, "target": target,
            "observation": observation.key(), "episode": ep, "metrics": m,
        }))?,
    )?;
    println!("wrote {} (and frame-1..3.svg, episode.json)", pic.display());
    Ok(())
}
