//! Scenarios: the benchmark's YAML files (loader), a seeded generator for the four crowd
//! scenarios at any density, and start/goal statistics to compare the two.

use crate::geom::V2;
use adap_rpf::mppi::noise::SplitMix64;
use std::fmt;
use std::path::Path;
use yaml_rust2::{Yaml, YamlLoader};

/// The four Follow-Bench crowd scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Pedestrians cross a circle around the centre to the opposite point.
    Circular,
    /// Random starts and goals in the central square.
    Crowd,
    /// Pedestrians move along ±x.
    Parallel,
    /// Pedestrians move along ±y, crossing the target's path.
    Perpendicular,
}

impl Kind {
    /// All four, in the paper's order.
    pub const ALL: [Kind; 4] = [
        Kind::Circular,
        Kind::Crowd,
        Kind::Parallel,
        Kind::Perpendicular,
    ];

    /// The name used in the benchmark's file names ("Circular", ...).
    pub fn file_name(self) -> &'static str {
        match self {
            Kind::Circular => "Circular",
            Kind::Crowd => "Crowd",
            Kind::Parallel => "Parallel",
            Kind::Perpendicular => "Perpendicular",
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Circular => "circular",
            Kind::Crowd => "crowd",
            Kind::Parallel => "parallel",
            Kind::Perpendicular => "perpendicular",
        }
    }

    /// Parses a lower-case or file-style name.
    pub fn parse(s: &str) -> Option<Kind> {
        Kind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s))
    }

    /// The eval config's `-m` value for this scenario and density; the episode horizon is
    /// `2·m` steps. Densities between the table's are rounded to the nearest entry.
    pub fn m(self, humans: usize) -> u32 {
        let row: [u32; 6] = match self {
            Kind::Circular => [80, 95, 107, 112, 121, 128],
            Kind::Crowd => [76, 82, 89, 98, 108, 116],
            Kind::Parallel => [72, 77, 74, 76, 77, 80],
            Kind::Perpendicular => [76, 84, 89, 99, 106, 112],
        };
        let i = ((humans as f64 / 5.0).round() as usize).clamp(1, 6) - 1;
        row[i]
    }

    /// Episode length in steps (2·m).
    pub fn max_steps(self, humans: usize) -> u32 {
        2 * self.m(humans)
    }
}

/// One pedestrian: start and goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Human {
    /// Start position.
    pub start: V2,
    /// Goal position.
    pub goal: V2,
}

/// One scenario instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name (file stem or generated name).
    pub name: String,
    /// Scenario kind.
    pub kind: Kind,
    /// Robot start (x, y, θ).
    pub robot: (f64, f64, f64),
    /// Target start.
    pub target_start: V2,
    /// Target goal.
    pub target_goal: V2,
    /// Pedestrians, in file order.
    pub humans: Vec<Human>,
}

impl Scenario {
    /// Number of pedestrians.
    pub fn density(&self) -> usize {
        self.humans.len()
    }

    /// Episode length in steps.
    pub fn max_steps(&self) -> u32 {
        self.kind.max_steps(self.humans.len())
    }
}

/// A scenario file that could not be read.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadError {
    /// The file (or "<string>").
    pub file: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file, self.message)
    }
}

impl std::error::Error for LoadError {}

fn num(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(_) => y.as_f64(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    }
    .filter(|v| v.is_finite())
}

fn triple(y: &Yaml, what: &str) -> Result<(f64, f64, f64), String> {
    let v = y
        .as_vec()
        .ok_or_else(|| format!("`{what}` must be a list [x, y, theta]"))?;
    if v.len() < 2 {
        return Err(format!("`{what}` needs at least x and y"));
    }
    let x = num(&v[0]).ok_or_else(|| format!("`{what}`: x is not a finite number"))?;
    let yy = num(&v[1]).ok_or_else(|| format!("`{what}`: y is not a finite number"))?;
    let th = if v.len() > 2 {
        num(&v[2]).ok_or_else(|| format!("`{what}`: theta is not a finite number"))?
    } else {
        0.0
    };
    Ok((x, yy, th))
}

/// Infers the scenario kind from a benchmark file name such as
/// `NormalCircularOrcaH10W0_back_1`.
pub fn kind_from_name(name: &str) -> Option<Kind> {
    Kind::ALL
        .into_iter()
        .find(|k| name.contains(&format!("Normal{}Orca", k.file_name())))
}

/// Parses a scenario in the benchmark's YAML format. `kind` is used when given, otherwise
/// inferred from `name` (default Crowd, whose horizon the file does not carry).
pub fn parse(text: &str, name: &str, kind: Option<Kind>) -> Result<Scenario, LoadError> {
    let err = |m: String| LoadError {
        file: name.to_string(),
        message: m,
    };
    let docs = YamlLoader::load_from_str(text).map_err(|e| err(format!("invalid YAML: {e}")))?;
    let doc = docs.first().ok_or_else(|| err("empty file".into()))?;
    if !doc.is_hash() {
        return Err(err("top level must be a mapping".into()));
    }
    let first = |key: &str| -> Result<&Yaml, LoadError> {
        let v = &doc[key];
        match v.as_vec().and_then(|l| l.first()) {
            Some(f) => Ok(f),
            None => Err(err(format!("`{key}` must be a non-empty list"))),
        }
    };
    let robot = triple(&first("robot")?["state"], "robot[0].state").map_err(err)?;
    let target = first("target")?;
    let ts = triple(&target["state"], "target[0].state").map_err(err)?;
    let tg = triple(&target["goal"], "target[0].goal").map_err(err)?;
    let mut humans = Vec::new();
    match &doc["human"] {
        Yaml::Array(list) => {
            for (i, h) in list.iter().enumerate() {
                let s = triple(&h["state"], &format!("human[{i}].state")).map_err(err)?;
                let g = match &h["goal"] {
                    Yaml::Array(segs) if !segs.is_empty() => {
                        let last = &segs[segs.len() - 1];
                        match last.as_vec() {
                            // A segment [[x, y, θ], [x, y, θ]]: the goal is its second point.
                            Some(seg) if seg.len() == 2 && seg[0].is_array() => {
                                triple(&seg[1], &format!("human[{i}].goal"))
                            }
                            Some(_) if last.as_vec().is_some_and(|v| !v[0].is_array()) => {
                                triple(last, &format!("human[{i}].goal"))
                            }
                            _ => triple(&segs[0], &format!("human[{i}].goal")),
                        }
                        .map_err(err)?
                    }
                    _ => return Err(err(format!("human[{i}].goal must be a non-empty list"))),
                };
                humans.push(Human {
                    start: V2::new(s.0, s.1),
                    goal: V2::new(g.0, g.1),
                });
            }
        }
        Yaml::BadValue | Yaml::Null => {}
        _ => return Err(err("`human` must be a list".into())),
    }
    if humans.len() > 31 {
        return Err(err(format!(
            "{} pedestrians: the planner tracks at most 31 besides the target",
            humans.len()
        )));
    }
    let kind = kind.or_else(|| kind_from_name(name)).unwrap_or(Kind::Crowd);
    Ok(Scenario {
        name: name.to_string(),
        kind,
        robot,
        target_start: V2::new(ts.0, ts.1),
        target_goal: V2::new(tg.0, tg.1),
        humans,
    })
}

/// Loads one scenario file.
pub fn load_file(path: &Path) -> Result<Scenario, LoadError> {
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = std::fs::read_to_string(path).map_err(|e| LoadError {
        file: path.display().to_string(),
        message: format!("cannot read: {e}"),
    })?;
    parse(&text, &name, None).map_err(|mut e| {
        e.file = path.display().to_string();
        e
    })
}

/// Loads every `*.yaml` file of `dir`, sorted by name.
pub fn load_dir(dir: &Path) -> Result<Vec<Scenario>, LoadError> {
    let rd = std::fs::read_dir(dir).map_err(|e| LoadError {
        file: dir.display().to_string(),
        message: format!("cannot read directory: {e}"),
    })?;
    let mut paths: Vec<_> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml" || x == "yml"))
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(LoadError {
            file: dir.display().to_string(),
            message: "no .yaml files".into(),
        });
    }
    paths.iter().map(|p| load_file(p)).collect()
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_open01()
}

/// Minimum start (and goal) separation between pedestrians in the real files, m.
pub const MIN_SEPARATION: f64 = 1.2;
/// Minimum distance of a pedestrian start from the target's start, m.
pub const MIN_TARGET_DISTANCE: f64 = 2.0;

/// Generates instance `instance` of `kind` with `humans` pedestrians, deterministically from
/// `seed`. Distributions follow the real files (see `docs/benchmark.md`): circle of radius
/// 5 m (≤ 15 people) or 8 m around (15, 15) to the opposite point; crowd starts and goals
/// uniform in [10.6, 19.4]²; parallel starts there, moving ±x by 2..14 m; perpendicular
/// x uniform in [10, 20], start and goal y in [10, 20]. Starts are at least 1.2 m apart and
/// 2 m from the target.
pub fn generate(kind: Kind, humans: usize, instance: u32, seed: u64) -> Scenario {
    let mix = seed
        ^ (kind as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (humans as u64).wrapping_mul(0xbf58_476d_1ce4_e5b9)
        ^ (instance as u64).wrapping_mul(0x94d0_49bb_1331_11eb);
    let mut rng = SplitMix64::new(mix);
    let far = kind == Kind::Circular && humans >= 20;
    let (robot, ts) = if far {
        ((3.5, 15.0, 0.0), V2::new(5.0, 15.0))
    } else {
        ((6.5, 15.0, 0.0), V2::new(8.0, 15.0))
    };
    let mut hs: Vec<Human> = Vec::with_capacity(humans);
    let mut tries = 0u32;
    let mut restarts = 0u32;
    while hs.len() < humans {
        tries += 1;
        if tries > 2_000 && restarts < 500 {
            // Jammed (dense circles): start the layout again.
            hs.clear();
            tries = 0;
            restarts += 1;
        }
        // Relax the separation only if no layout was found after many restarts.
        let sep = if restarts >= 500 { 0.8 } else { MIN_SEPARATION };
        let h = match kind {
            Kind::Circular => {
                let r = if far { 8.0 } else { 5.0 };
                let a = uniform(&mut rng, -std::f64::consts::PI, std::f64::consts::PI);
                let s = V2::new(15.0 + r * a.cos(), 15.0 + r * a.sin());
                Human {
                    start: s,
                    goal: V2::new(30.0 - s.x, 30.0 - s.y),
                }
            }
            Kind::Crowd => {
                let s = V2::new(uniform(&mut rng, 10.6, 19.4), uniform(&mut rng, 10.6, 19.4));
                let g = V2::new(uniform(&mut rng, 10.6, 19.4), uniform(&mut rng, 10.6, 19.4));
                Human { start: s, goal: g }
            }
            Kind::Parallel => {
                let s = V2::new(uniform(&mut rng, 10.6, 19.4), uniform(&mut rng, 10.6, 19.4));
                let len = uniform(&mut rng, 2.0, 14.0);
                let dir = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
                let gx = (s.x + dir * len).clamp(0.6, 29.4);
                Human {
                    start: s,
                    goal: V2::new(gx, s.y),
                }
            }
            Kind::Perpendicular => {
                let x = uniform(&mut rng, 10.0, 20.0);
                Human {
                    start: V2::new(x, uniform(&mut rng, 10.0, 20.0)),
                    goal: V2::new(x, uniform(&mut rng, 10.0, 20.0)),
                }
            }
        };
        if h.start.dist(ts) < MIN_TARGET_DISTANCE || h.start.dist(h.goal) < 0.9 {
            continue;
        }
        let goal_sep = matches!(kind, Kind::Circular | Kind::Crowd);
        if hs
            .iter()
            .any(|o| o.start.dist(h.start) < sep || (goal_sep && o.goal.dist(h.goal) < sep))
        {
            continue;
        }
        hs.push(h);
    }
    Scenario {
        name: format!("gen_{}_H{}_{}", kind.name(), humans, instance),
        kind,
        robot,
        target_start: ts,
        target_goal: V2::new(28.0, 15.0),
        humans: hs,
    }
}

/// Summary statistics of pedestrian starts and goals over a set of scenarios.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Pedestrians counted.
    pub n: usize,
    /// Mean, min and max of start x.
    pub sx: (f64, f64, f64),
    /// ... of start y.
    pub sy: (f64, f64, f64),
    /// ... of goal x.
    pub gx: (f64, f64, f64),
    /// ... of goal y.
    pub gy: (f64, f64, f64),
    /// ... of the start–goal distance.
    pub len: (f64, f64, f64),
    /// Smallest start separation between two pedestrians of one instance.
    pub min_sep: f64,
    /// Smallest distance of a pedestrian start from the target start.
    pub min_target: f64,
}

fn mmm(v: &[f64]) -> (f64, f64, f64) {
    let n = v.len().max(1) as f64;
    (
        v.iter().sum::<f64>() / n,
        v.iter().cloned().fold(f64::INFINITY, f64::min),
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// Statistics of `scs`.
pub fn stats(scs: &[&Scenario]) -> Stats {
    let mut sx = vec![];
    let mut sy = vec![];
    let mut gx = vec![];
    let mut gy = vec![];
    let mut len = vec![];
    let mut min_sep = f64::INFINITY;
    let mut min_target = f64::INFINITY;
    for s in scs {
        for (i, h) in s.humans.iter().enumerate() {
            sx.push(h.start.x);
            sy.push(h.start.y);
            gx.push(h.goal.x);
            gy.push(h.goal.y);
            len.push(h.start.dist(h.goal));
            min_target = min_target.min(h.start.dist(s.target_start));
            for o in &s.humans[..i] {
                min_sep = min_sep.min(o.start.dist(h.start));
            }
        }
    }
    Stats {
        n: sx.len(),
        sx: mmm(&sx),
        sy: mmm(&sy),
        gx: mmm(&gx),
        gy: mmm(&gy),
        len: mmm(&len),
        min_sep,
        min_target,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn horizon_table() {
        assert_eq!(Kind::Circular.max_steps(5), 160);
        assert_eq!(Kind::Crowd.max_steps(30), 232);
        assert_eq!(Kind::Parallel.max_steps(15), 148);
        assert_eq!(Kind::Perpendicular.max_steps(20), 198);
    }

    #[test]
    fn generator_is_deterministic_and_respects_the_rules() {
        for k in Kind::ALL {
            for h in [5, 30] {
                let a = generate(k, h, 3, 7);
                assert_eq!(a, generate(k, h, 3, 7));
                assert_ne!(a.humans, generate(k, h, 4, 7).humans);
                assert_eq!(a.humans.len(), h);
                let st = stats(&[&a]);
                assert!(st.min_sep >= MIN_SEPARATION, "{k:?} {h}: {}", st.min_sep);
                assert!(st.min_target >= MIN_TARGET_DISTANCE);
            }
        }
        let c = generate(Kind::Circular, 25, 1, 1);
        assert_eq!(c.target_start, V2::new(5.0, 15.0));
        for h in &c.humans {
            assert!((h.start.dist(V2::new(15.0, 15.0)) - 8.0).abs() < 1e-9);
        }
    }

    #[test]
    fn bad_files_are_errors_not_panics() {
        assert!(parse("::: not yaml [", "x", None).is_err());
        assert!(parse("robot: 3", "x", None).is_err());
        assert!(parse("robot:\n  - state: [1, 2, 0]\n", "x", None).is_err());
        let e = parse(
            "robot:\n  - state: [1, 2, 0]\ntarget:\n  - state: [a, 2, 0]\n    goal: [1, 2, 0]\n",
            "x",
            None,
        )
        .unwrap_err();
        assert!(e.message.contains("target[0].state"), "{e}");
    }
}
