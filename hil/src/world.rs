//! A simple scripted crowd: people walking polylines at constant speeds (with pauses),
//! a target to follow and bystanders. Pure: positions are functions of time. [`Sensor`]
//! decides what a sensor at the robot reports of them.

use adap_rpf::types::Pose2;
use adap_rpf::wire::{TrackMsg, WireTrack};
use follow_bench::geom::V2;
use follow_bench::observe::{Detection, ObservationMode, Observer};

/// Radius of a person for the sensor's occlusion rule, m.
pub const PERSON_RADIUS: f64 = 0.3;

/// One scripted person.
#[derive(Debug, Clone)]
pub struct Person {
    pub id: u32,
    /// Waypoints (x, y) in the world frame.
    pub path: Vec<(f64, f64)>,
    /// Walking speed, m/s.
    pub speed: f64,
    /// Start walking at this time (s).
    pub start: f64,
    /// (at time s, for d s): stand still.
    pub pauses: Vec<(f64, f64)>,
}

impl Person {
    /// Distance walked by time `t`.
    fn walked(&self, t: f64) -> f64 {
        let mut moving = (t - self.start).max(0.0);
        for &(at, d) in &self.pauses {
            if t > at {
                moving -= (t - at).min(d);
            }
        }
        moving.max(0.0) * self.speed
    }

    /// Position and velocity at time `t` (stops at the end of its path).
    pub fn at(&self, t: f64) -> ((f64, f64), (f64, f64)) {
        let mut s = self.walked(t);
        let paused = self.pauses.iter().any(|&(at, d)| t > at && t < at + d) || t < self.start;
        for w in self.path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            if len <= 1e-9 {
                continue;
            }
            let dir = ((b.0 - a.0) / len, (b.1 - a.1) / len);
            if s <= len {
                let v = if paused {
                    (0.0, 0.0)
                } else {
                    (dir.0 * self.speed, dir.1 * self.speed)
                };
                return ((a.0 + dir.0 * s, a.1 + dir.1 * s), v);
            }
            s -= len;
        }
        (*self.path.last().unwrap_or(&(0.0, 0.0)), (0.0, 0.0))
    }
}

/// A scenario instance: the target (id 1) and bystanders, robot starting at the origin
/// facing +x.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub people: Vec<Person>,
    pub target_id: u32,
}

/// Deterministic small PRNG (xorshift) for scenario variation.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [a, b).
    pub fn uni(&mut self, a: f64, b: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        a + (b - a) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Known scenario names.
pub const SCENARIOS: &[&str] = &["straight", "turns", "stop-go", "crowd"];

/// Builds a scenario instance; `None` for an unknown name.
pub fn scenario(name: &str, seed: u64) -> Option<Scenario> {
    let mut r = Rng::new(seed);
    let d0 = r.uni(1.3, 1.8); // initial distance robot → target
    let sp = r.uni(0.55, 0.8);
    let start = 1.5; // target stands while the firmware takes control
    let mut people = Vec::new();
    let target_path = match name {
        "straight" | "crowd" => vec![(d0, 0.0), (d0 + 60.0, r.uni(-2.0, 2.0))],
        "turns" => {
            let l = r.uni(4.0, 6.0);
            let side = if r.uni(0.0, 1.0) < 0.5 { 1.0 } else { -1.0 };
            vec![
                (d0, 0.0),
                (d0 + l, 0.0),
                (d0 + l + 2.0, side * 2.0),
                (d0 + l + 2.0, side * (2.0 + l)),
                (d0 + l + 6.0, side * (2.0 + l)),
                (d0 + l + 40.0, side * (2.0 + l)),
            ]
        }
        "stop-go" => vec![(d0, 0.0), (d0 + 60.0, 0.0)],
        _ => return None,
    };
    let pauses = if name == "stop-go" {
        vec![
            (start + r.uni(4.0, 6.0), r.uni(2.0, 3.0)),
            (start + 12.0, 2.0),
        ]
    } else {
        vec![]
    };
    people.push(Person {
        id: 1,
        path: target_path,
        speed: sp,
        start,
        pauses,
    });
    if name == "crowd" {
        // oncoming people in lanes beside the target's path
        for (i, lane) in [1.6, -1.7, 2.4].iter().enumerate() {
            let x0 = r.uni(12.0, 20.0) + 4.0 * i as f64;
            people.push(Person {
                id: 10 + i as u32,
                path: vec![(x0, *lane), (x0 - 40.0, *lane)],
                speed: r.uni(0.8, 1.1),
                start: 0.0,
                pauses: vec![],
            });
        }
        // people walking the same way further out, and one standing bystander
        people.push(Person {
            id: 20,
            path: vec![(r.uni(0.0, 3.0), -2.6), (60.0, -2.6)],
            speed: r.uni(0.6, 0.9),
            start: 0.0,
            pauses: vec![],
        });
        let xs = r.uni(7.0, 10.0);
        people.push(Person {
            id: 21,
            path: vec![(xs, 2.2), (xs, 2.2)],
            speed: 0.0,
            start: 0.0,
            pauses: vec![],
        });
    }
    Some(Scenario {
        name: name.to_string(),
        people,
        target_id: 1,
    })
}

/// What a sensor at the robot reports: the benchmark's rule (a 360° lidar's raster +
/// flood-fill visibility, partly occluded counts, edge within 5 m), then, in
/// [`ObservationMode::Noisy`], the detector's errors (σ 0.1 m, 10 % misses, pedestrian id
/// switches about once per 30 s, no velocity). Seeded and deterministic.
pub struct Sensor {
    observer: Observer,
    pos: Vec<V2>,
    vel: Vec<V2>,
    ids: Vec<u32>,
    /// This tick's detections.
    pub detections: Vec<Detection>,
}

impl Sensor {
    /// A sensor in `mode`, its detector seeded with `seed`, ticking every `dt` seconds.
    pub fn new(mode: ObservationMode, seed: u64, dt: f64) -> Self {
        Self {
            observer: Observer::new(mode, seed, dt),
            pos: Vec::new(),
            vel: Vec::new(),
            ids: Vec::new(),
            detections: Vec::new(),
        }
    }

    /// Observes `sc` at time `t` from the robot pose `(x, y, θ)`; returns whether the
    /// target is in view (in range and not fully hidden, before detector misses). The
    /// detections are left in [`Sensor::detections`] (ids are the reported ids).
    pub fn observe(&mut self, sc: &Scenario, t: f64, robot: (f64, f64, f64)) -> bool {
        let people: Vec<_> = sc
            .people
            .iter()
            .map(|p| {
                let (q, v) = p.at(t);
                (p.id, q, v)
            })
            .collect();
        self.observe_people(&people, sc.target_id, robot)
    }

    /// As [`Sensor::observe`] for a list of people `(id, position, velocity)`, always in the
    /// same order (the detector's identity state follows the index; people who are not
    /// there are parked far away, e.g. at `follow_bench::crowds::ABSENT`).
    pub fn observe_people(
        &mut self,
        people: &[crate::crowd_replay::ReplayPerson],
        target_id: u32,
        robot: (f64, f64, f64),
    ) -> bool {
        self.pos.clear();
        self.vel.clear();
        self.ids.clear();
        let mut target = None;
        for (i, &(id, (x, y), (vx, vy))) in people.iter().enumerate() {
            self.pos.push(V2::new(x, y));
            self.vel.push(V2::new(vx, vy));
            self.ids.push(id);
            if id == target_id {
                target = Some(i);
            }
        }
        let in_view = target.is_some_and(|i| {
            follow_bench::observe::observed(
                robot,
                &self.pos,
                &[PERSON_RADIUS],
                follow_bench::sim::LIDAR_RANGE,
            )[i]
        });
        self.observer.observe(
            robot,
            &self.pos,
            &self.vel,
            &[PERSON_RADIUS],
            &self.ids,
            target,
            false,
            &mut self.detections,
        );
        in_view
    }
}

impl Sensor {
    /// This tick's detections as the tracks message a perception host would send from the
    /// robot pose `robot`: nearest first with the target (`target_id`) ahead of everyone,
    /// so that a message full at its capacity keeps the nearest; each with the detector's
    /// velocity when it gives one and confidence 0.95. Sorts [`Sensor::detections`].
    pub fn message(&mut self, robot: (f64, f64, f64), target_id: u32) -> TrackMsg {
        let mut msg = TrackMsg::new(
            Pose2::new(robot.0 as f32, robot.1 as f32, robot.2 as f32),
            Some(target_id),
        );
        let near = |d: &Detection| {
            if d.id == target_id {
                -1.0
            } else {
                (d.pos.x - robot.0).hypot(d.pos.y - robot.1)
            }
        };
        self.detections.sort_by(|a, b| near(a).total_cmp(&near(b)));
        for det in &self.detections {
            let mut w = WireTrack::new(det.id, det.pos.x as f32, det.pos.y as f32);
            w.velocity = det.vel.map(|v| [v.x as f32, v.y as f32]);
            w.confidence = Some(0.95);
            let _ = msg.tracks.push(w);
        }
        msg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sensor_sees_what_is_in_view_and_keeps_the_target_id() {
        let sc = Scenario {
            name: "t".into(),
            target_id: 1,
            people: vec![
                Person {
                    id: 1,
                    path: vec![(3.0, 0.0), (3.0, 0.0)],
                    speed: 0.0,
                    start: 0.0,
                    pauses: vec![],
                },
                // straight between the robot and the target: hides it
                Person {
                    id: 7,
                    path: vec![(1.5, 0.0), (1.5, 0.0)],
                    speed: 0.0,
                    start: 0.0,
                    pauses: vec![],
                },
                // out of range
                Person {
                    id: 8,
                    path: vec![(0.0, 6.0), (0.0, 6.0)],
                    speed: 0.0,
                    start: 0.0,
                    pauses: vec![],
                },
            ],
        };
        let mut s = Sensor::new(ObservationMode::Benchmark, 1, 0.1);
        assert!(!s.observe(&sc, 0.0, (0.0, 0.0, 0.0)));
        let ids: Vec<u32> = s.detections.iter().map(|d| d.id).collect();
        assert_eq!(ids, vec![7]);
        // From the side the target is in view; the noisy detector reports it (mostly) with
        // its own id and never reports the far one.
        let mut n = Sensor::new(ObservationMode::Noisy, 1, 0.1);
        let mut seen = 0;
        for k in 0..100 {
            assert!(n.observe(&sc, k as f64 * 0.1, (1.5, -2.0, 0.0)));
            assert!(n.detections.iter().all(|d| d.index != 2));
            seen += n.detections.iter().filter(|d| d.id == 1).count();
        }
        assert!((80..100).contains(&seen), "target detected {seen} times");
    }

    #[test]
    fn person_walks_and_pauses() {
        let p = Person {
            id: 1,
            path: vec![(0.0, 0.0), (10.0, 0.0)],
            speed: 1.0,
            start: 1.0,
            pauses: vec![(3.0, 2.0)],
        };
        assert_eq!(p.at(0.5).0, (0.0, 0.0));
        assert!((p.at(2.0).0 .0 - 1.0).abs() < 1e-9);
        assert!((p.at(4.0).0 .0 - 2.0).abs() < 1e-9);
        assert_eq!(p.at(4.0).1, (0.0, 0.0));
        assert!((p.at(6.0).0 .0 - 3.0).abs() < 1e-9);
        for n in SCENARIOS {
            assert!(scenario(n, 3).is_some());
        }
    }
}
