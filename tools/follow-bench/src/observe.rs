//! What the planner is told: the observation models.
//!
//! - [`ObservationMode::Benchmark`] — Follow-Bench's own rule: an object is observed when the
//!   robot's 360° lidar sees it (the raster + flood-fill rule of the TVR metric: not fully
//!   hidden, so a partly occluded object counts) and its edge is within the 5 m lidar range;
//!   observed objects are given exactly.
//! - [`ObservationMode::Oracle`] — everyone, exactly, always (the upper reference).
//! - [`ObservationMode::Noisy`] — a realistic detector: the same visibility and range, then
//!   Gaussian position noise, missed detections and identity switches of pedestrians (the
//!   target keeps its id, as a re-identification module would), no velocity; seeded.
//!
//! The API takes plain slices (positions, velocities, radii, ids) and a robot pose, not the
//! simulator's world, so that recorded crowds can be observed the same way.

use crate::geom::{ray_circle, V2};
use crate::sim::{Raster, Scan, BEAMS, LIDAR_RANGE};

/// How the planner learns about people.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationMode {
    /// The benchmark's rule: visible (raster rule) and edge within 5 m, exact state.
    #[default]
    Benchmark,
    /// Everyone's true position, always.
    Oracle,
    /// Visible and in range, then detector errors (noise, misses, id switches), seeded.
    Noisy,
}

impl ObservationMode {
    /// Every mode.
    pub const ALL: [ObservationMode; 3] = [
        ObservationMode::Benchmark,
        ObservationMode::Oracle,
        ObservationMode::Noisy,
    ];

    /// The key used on the command line and in results.json.
    pub fn key(self) -> &'static str {
        match self {
            ObservationMode::Benchmark => "benchmark",
            ObservationMode::Oracle => "oracle",
            ObservationMode::Noisy => "noisy",
        }
    }

    /// Parses a key (`benchmark`, `oracle`, `noisy`).
    pub fn parse(s: &str) -> Option<ObservationMode> {
        Self::ALL.into_iter().find(|m| m.key() == s)
    }
}

/// Errors of the noisy detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseParams {
    /// Standard deviation of the position noise per axis, m.
    pub pos_sigma: f64,
    /// Probability that a visible person is not detected in a step.
    pub miss_rate: f64,
    /// Identity switches per second per pedestrian (the target is never switched).
    pub id_switch_rate: f64,
    /// A tracker's velocity with each detection: the true velocity plus Gaussian noise of
    /// this standard deviation per axis, m/s; `None` (the default): no velocity reported,
    /// the planner estimates it.
    pub vel_sigma: Option<f64>,
}

impl Default for NoiseParams {
    /// σ 0.1 m, 10 % misses, one id switch per 30 s per pedestrian, no velocity.
    fn default() -> Self {
        Self {
            pos_sigma: 0.1,
            miss_rate: 0.1,
            id_switch_rate: 1.0 / 30.0,
            vel_sigma: None,
        }
    }
}

/// One detected person.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Index of the object in the input slices.
    pub index: usize,
    /// Id reported (switched ids are new numbers never used before).
    pub id: u32,
    /// Reported position, m.
    pub pos: V2,
    /// Reported velocity, m/s (None in noisy mode: the planner estimates it).
    pub vel: Option<V2>,
}

/// Casts [`BEAMS`] beams over 360° (linspace(−π, π)) from the pose `(x, y, θ)` against
/// circles at `pos` with `radii` (the last radius repeats if `radii` is shorter); range
/// [`LIDAR_RANGE`].
pub fn scan(robot: (f64, f64, f64), pos: &[V2], radii: &[f64]) -> Scan {
    let mut angles = Vec::with_capacity(BEAMS);
    let mut ranges = Vec::with_capacity(BEAMS);
    let mut hits = Vec::with_capacity(BEAMS);
    let o = V2::new(robot.0, robot.1);
    for i in 0..BEAMS {
        let a = -std::f64::consts::PI + std::f64::consts::TAU * i as f64 / (BEAMS - 1) as f64;
        let wa = robot.2 + a;
        let d = V2::new(wa.cos(), wa.sin());
        let mut best = LIDAR_RANGE;
        let mut hit = None;
        for (j, &c) in pos.iter().enumerate() {
            if let Some(t) = ray_circle(o, d, c, radius(radii, j)) {
                if t < best {
                    best = t;
                    hit = Some(j);
                }
            }
        }
        angles.push(a);
        ranges.push(best);
        hits.push(hit);
    }
    Scan {
        angles,
        ranges,
        hits,
    }
}

fn radius(radii: &[f64], j: usize) -> f64 {
    radii
        .get(j)
        .or(radii.last())
        .copied()
        .filter(|r| r.is_finite() && *r >= 0.0)
        .unwrap_or(0.0)
}

/// The benchmark's observation rule for every object: visible in the raster of the lidar
/// scan taken at `robot` (not all cells of its square unknown, so partly occluded counts)
/// and its edge within `range` (centre distance − radius ≤ range).
pub fn observed(robot: (f64, f64, f64), pos: &[V2], radii: &[f64], range: f64) -> Vec<bool> {
    let s = scan(robot, pos, radii);
    let raster = Raster::build(&s);
    let o = V2::new(robot.0, robot.1);
    pos.iter()
        .enumerate()
        .map(|(j, &p)| {
            let r = radius(radii, j);
            let local = (p - o).rotate(-robot.2);
            p.is_finite_v2() && o.dist(p) - r <= range && raster.target_visible(local, r)
        })
        .collect()
}

trait Finite {
    fn is_finite_v2(&self) -> bool;
}

impl Finite for V2 {
    fn is_finite_v2(&self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// SplitMix64: small, seeded, deterministic.
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A stateful observer: the mode, the detector's random stream and its identity state.
#[derive(Debug, Clone)]
pub struct Observer {
    mode: ObservationMode,
    noise: NoiseParams,
    range: f64,
    dt: f64,
    rng: Rng,
    /// Current reported id per object index (noisy mode), filled on first use.
    ids: Vec<Option<u32>>,
    next_id: u32,
}

/// First id handed out by an identity switch (far above any scenario's ids).
pub const SWITCHED_ID_BASE: u32 = 1_000_000;

impl Observer {
    /// An observer in `mode` with the default detector errors, range [`LIDAR_RANGE`],
    /// steps of `dt` seconds, and the detector's random stream seeded with `seed`.
    pub fn new(mode: ObservationMode, seed: u64, dt: f64) -> Self {
        Self::with_noise(mode, NoiseParams::default(), seed, dt)
    }

    /// As [`Observer::new`] with given detector errors.
    pub fn with_noise(mode: ObservationMode, noise: NoiseParams, seed: u64, dt: f64) -> Self {
        Self {
            mode,
            noise,
            range: LIDAR_RANGE,
            dt,
            rng: Rng(seed ^ 0x0b5e_7a71_0000_0001),
            ids: Vec::new(),
            next_id: SWITCHED_ID_BASE,
        }
    }

    /// The mode.
    pub fn mode(&self) -> ObservationMode {
        self.mode
    }

    /// One step's detections of the objects at `pos` (velocities `vel`, radii `radii`,
    /// true ids `ids`) seen from the robot pose `(x, y, θ)`, into `out` (cleared first).
    /// `target` is the index of the followed person: its id is never switched, and with
    /// `force_target` it is reported exactly even when not visible (the benchmark's
    /// fallback during its first steps). Missing velocities count as zero.
    #[allow(clippy::too_many_arguments)]
    pub fn observe(
        &mut self,
        robot: (f64, f64, f64),
        pos: &[V2],
        vel: &[V2],
        radii: &[f64],
        ids: &[u32],
        target: Option<usize>,
        force_target: bool,
        out: &mut Vec<Detection>,
    ) {
        out.clear();
        let n = pos.len().min(ids.len());
        let v = |j: usize| vel.get(j).copied().unwrap_or(V2::ZERO);
        let seen = match self.mode {
            ObservationMode::Oracle => vec![true; n],
            _ => observed(robot, &pos[..n], radii, self.range),
        };
        if self.ids.len() < n {
            self.ids.resize(n, None);
        }
        for j in 0..n {
            let is_target = Some(j) == target;
            let exact = Detection {
                index: j,
                id: ids[j],
                pos: pos[j],
                vel: Some(v(j)),
            };
            if is_target && force_target {
                out.push(exact);
                continue;
            }
            match self.mode {
                ObservationMode::Oracle | ObservationMode::Benchmark => {
                    if seen[j] {
                        out.push(exact);
                    }
                }
                ObservationMode::Noisy => {
                    // Draw every random number for every object every step, so that one
                    // object's visibility does not shift the others' noise.
                    let switch = self.rng.uniform() < self.noise.id_switch_rate * self.dt;
                    let miss = self.rng.uniform() < self.noise.miss_rate;
                    let (nx, ny) = (self.rng.normal(), self.rng.normal());
                    // Drawn only when velocities are reported, so that the stream without
                    // them is the one it always was.
                    let vel = self.noise.vel_sigma.map(|sv| {
                        let (ux, uy) = (self.rng.normal(), self.rng.normal());
                        v(j) + V2::new(ux * sv, uy * sv)
                    });
                    let id = self.ids[j].get_or_insert(ids[j]);
                    if switch && !is_target {
                        *id = self.next_id;
                        self.next_id = self.next_id.wrapping_add(1);
                    }
                    if seen[j] && !miss {
                        let s = self.noise.pos_sigma;
                        out.push(Detection {
                            index: j,
                            id: *id,
                            pos: pos[j] + V2::new(nx * s, ny * s),
                            vel,
                        });
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::PERSON_RADIUS;

    const R: [f64; 1] = [PERSON_RADIUS];
    const ROBOT: (f64, f64, f64) = (0.0, 0.0, 0.0);

    #[test]
    fn a_person_behind_another_is_not_observed() {
        // Target 3 m ahead, a pedestrian straight in front of it at 1.5 m.
        let pos = [V2::new(3.0, 0.0), V2::new(1.5, 0.0)];
        assert_eq!(observed(ROBOT, &pos, &R, 5.0), vec![false, true]);
        // Moved aside, both are seen.
        let pos = [V2::new(3.0, 0.0), V2::new(1.5, 1.5)];
        assert_eq!(observed(ROBOT, &pos, &R, 5.0), vec![true, true]);
    }

    #[test]
    fn beyond_the_lidar_range_is_not_observed() {
        // Edge at 5.2 m (centre 5.5 m): out of range, even though the raster would reach.
        let pos = [V2::new(5.5, 0.0), V2::new(0.0, 5.2)];
        assert_eq!(observed(ROBOT, &pos, &R, 5.0), vec![false, true]);
        // Edge at 4.9 m: in range.
        assert_eq!(observed(ROBOT, &[V2::new(5.2, 0.0)], &R, 5.0), vec![true]);
        // The range test itself, where the raster alone would see the person.
        let p = [V2::new(3.8, 0.0)];
        assert_eq!(observed(ROBOT, &p, &R, 5.0), vec![true]);
        assert_eq!(observed(ROBOT, &p, &R, 3.4), vec![false]);
    }

    #[test]
    fn a_partly_occluded_person_is_observed() {
        // The occluder covers only part of the target's angular width.
        let pos = [V2::new(3.0, 0.0), V2::new(1.5, 0.32)];
        let s = scan(ROBOT, &pos, &R);
        assert!(s.hits.contains(&Some(1)) && s.hits.contains(&Some(0)));
        // ... and some beams within the target's angular width hit the occluder first.
        let blocked = s
            .angles
            .iter()
            .zip(&s.hits)
            .filter(|(a, h)| a.abs() < 0.1 && **h == Some(1))
            .count();
        assert!(blocked > 0, "not partly occluded");
        assert_eq!(observed(ROBOT, &pos, &R, 5.0), vec![true, true]);
    }

    #[test]
    fn the_robot_heading_does_not_change_what_is_seen() {
        let pos = [V2::new(3.0, 0.0), V2::new(1.5, 0.0), V2::new(-2.0, 1.0)];
        for th in [0.0, 1.0, 2.5, -2.0] {
            assert_eq!(
                observed((0.0, 0.0, th), &pos, &R, 5.0),
                vec![false, true, true]
            );
        }
    }

    #[test]
    fn scan_matches_the_simulators_lidar() {
        use crate::sim::{lidar, Robot};
        let pos = [V2::new(3.0, 0.4), V2::new(1.5, -0.2), V2::new(-2.0, 1.0)];
        let robot = Robot {
            x: 0.2,
            y: -0.1,
            theta: 0.3,
            v: 0.0,
            omega: 0.0,
        };
        assert_eq!(scan((0.2, -0.1, 0.3), &pos, &R), lidar(&robot, &pos));
    }

    fn run(mode: ObservationMode, seed: u64, steps: usize) -> Vec<Vec<Detection>> {
        run_with(mode, NoiseParams::default(), seed, steps)
    }

    fn run_with(
        mode: ObservationMode,
        noise: NoiseParams,
        seed: u64,
        steps: usize,
    ) -> Vec<Vec<Detection>> {
        let mut o = Observer::with_noise(mode, noise, seed, 0.1);
        let ids = [0, 1, 2, 3];
        let mut out = Vec::new();
        let mut all = Vec::new();
        for k in 0..steps {
            let t = k as f64 * 0.1;
            let pos = [
                V2::new(2.0 + t.sin(), 0.0),
                V2::new(1.0, 2.0 - 0.2 * t.cos()),
                V2::new(-2.0, 1.0),
                V2::new(9.0, 0.0),
            ];
            let vel = [V2::new(1.0, 0.0), V2::new(0.0, -0.2), V2::ZERO, V2::ZERO];
            o.observe(ROBOT, &pos, &vel, &R, &ids, Some(0), false, &mut out);
            all.push(out.clone());
        }
        all
    }

    #[test]
    fn benchmark_mode_is_exact_and_oracle_sees_everyone() {
        let b = run(ObservationMode::Benchmark, 1, 1);
        assert_eq!(
            b[0].iter().map(|d| d.index).collect::<Vec<_>>(),
            vec![0, 1, 2]
        );
        assert_eq!(b[0][0].pos, V2::new(2.0, 0.0));
        assert_eq!(b[0][0].vel, Some(V2::new(1.0, 0.0)));
        let o = run(ObservationMode::Oracle, 1, 1);
        assert_eq!(o[0].len(), 4);
    }

    #[test]
    fn noisy_mode_is_seeded_and_deterministic() {
        let a = run(ObservationMode::Noisy, 7, 3000);
        let b = run(ObservationMode::Noisy, 7, 3000);
        assert_eq!(a, b, "same seed, same detections");
        let c = run(ObservationMode::Noisy, 8, 3000);
        assert_ne!(a, c, "another seed, other detections");
        let dets: Vec<&Detection> = a.iter().flatten().collect();
        // Never the out-of-range object, never a velocity.
        assert!(dets.iter().all(|d| d.index != 3 && d.vel.is_none()));
        // About 10 % misses of the three visible objects.
        let rate = dets.len() as f64 / (3.0 * 3000.0);
        assert!((0.87..0.93).contains(&rate), "detection rate {rate}");
        // Position noise of σ ≈ 0.1 m on the static pedestrian (index 2).
        let e: Vec<f64> = dets
            .iter()
            .filter(|d| d.index == 2)
            .map(|d| d.pos.x + 2.0)
            .collect();
        let sd = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        assert!((0.09..0.11).contains(&sd), "sigma {sd}");
        // The target keeps its id; pedestrians switch about once per 30 s (300 s here).
        assert!(dets.iter().filter(|d| d.index == 0).all(|d| d.id == 0));
        let switched: std::collections::BTreeSet<u32> = dets
            .iter()
            .filter(|d| d.index != 0 && d.id >= SWITCHED_ID_BASE)
            .map(|d| d.id)
            .collect();
        assert!(
            (5..=40).contains(&switched.len()),
            "{} switched ids",
            switched.len()
        );
    }

    #[test]
    fn the_noisy_detector_can_report_a_tracker_velocity() {
        let with = |sv| NoiseParams {
            vel_sigma: Some(sv),
            ..NoiseParams::default()
        };
        // σ 0: the exact velocity with every detection; seeded and deterministic.
        let a = run_with(ObservationMode::Noisy, with(0.0), 7, 200);
        assert_eq!(a, run_with(ObservationMode::Noisy, with(0.0), 7, 200));
        let dets: Vec<&Detection> = a.iter().flatten().collect();
        assert!(!dets.is_empty());
        assert!(dets
            .iter()
            .filter(|d| d.index == 2)
            .all(|d| d.vel == Some(V2::ZERO)));
        // σ 0.2 m/s: the static pedestrian's reported velocity has that spread.
        let b = run_with(ObservationMode::Noisy, with(0.2), 7, 3000);
        let e: Vec<f64> = b
            .iter()
            .flatten()
            .filter(|d| d.index == 2)
            .map(|d| d.vel.expect("reported").x)
            .collect();
        let sd = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
        assert!((0.18..0.22).contains(&sd), "sigma {sd}");
        // Without it (the default) nothing is reported.
        let c = run_with(ObservationMode::Noisy, NoiseParams::default(), 7, 200);
        assert!(c.iter().flatten().all(|d| d.vel.is_none()));
    }

    #[test]
    fn forced_target_is_reported_exactly_when_hidden() {
        let mut o = Observer::new(ObservationMode::Benchmark, 0, 0.1);
        let pos = [V2::new(3.0, 0.0), V2::new(1.5, 0.0)];
        let mut out = Vec::new();
        o.observe(ROBOT, &pos, &[], &R, &[0, 1], Some(0), false, &mut out);
        assert_eq!(out.iter().map(|d| d.index).collect::<Vec<_>>(), vec![1]);
        o.observe(ROBOT, &pos, &[], &R, &[0, 1], Some(0), true, &mut out);
        assert_eq!(out.iter().map(|d| d.index).collect::<Vec<_>>(), vec![0, 1]);
    }

    #[test]
    fn modes_parse() {
        for m in ObservationMode::ALL {
            assert_eq!(ObservationMode::parse(m.key()), Some(m));
        }
        assert_eq!(ObservationMode::parse("perfect"), None);
        assert_eq!(ObservationMode::default(), ObservationMode::Benchmark);
    }
}
