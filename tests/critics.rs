//! Named critics: in hand-built scenes where a critic matters, disabling it changes the
//! chosen following point (the sampler's critics) or the command (MPPI's), and its part of
//! the cost breakdown becomes zero; the chosen candidate's breakdown sums to its total and
//! the optimal rollout's to its cost, cycle after cycle in a moving crowd.

mod common;

use adap_rpf::critic::{MppiCritic, SampleCritic};
use adap_rpf::sample::Choice;
use adap_rpf::{Instant, LocalMap, Observation, PersonObs, Planner, PlannerConfig, Pose2, Vec2};

/// Turns one critic off.
fn without(cfg: &PlannerConfig, c: SampleCritic) -> PlannerConfig {
    let mut cfg = *cfg;
    let s = &mut cfg.sample.critics;
    match c {
        SampleCritic::Occlusion => s.occlusion = false,
        SampleCritic::Proximity => s.proximity = false,
        SampleCritic::Distance => s.distance = false,
        SampleCritic::Travel => s.travel = false,
        SampleCritic::Stickiness => s.stickiness = false,
    }
    cfg
}

/// Turns one MPPI critic off.
fn without_mppi(cfg: &PlannerConfig, c: MppiCritic) -> PlannerConfig {
    let mut cfg = *cfg;
    let m = &mut cfg.mppi.critics;
    match c {
        MppiCritic::Goal => m.goal = false,
        MppiCritic::Encroachment => m.encroachment = false,
        MppiCritic::TargetClearance => m.target_clearance = false,
        MppiCritic::Collision => m.collision = false,
        MppiCritic::Effort => m.effort = false,
        MppiCritic::Map => cfg.mppi.map_keepout = false,
        MppiCritic::Sight => m.sight = false,
    }
    cfg
}

/// Runs `frames` (people per cycle, target id 1, 0.1 s apart) from the robot at the origin
/// facing +x; returns the planner after the last one.
fn run(cfg: PlannerConfig, frames: &[Vec<PersonObs>], map: Option<&LocalMap>) -> Box<Planner> {
    let mut p = Box::new(Planner::new(cfg).unwrap());
    for (k, people) in frames.iter().enumerate() {
        p.update(&Observation {
            time: Instant::from_millis(k as i64 * 100),
            robot: Pose2::new(0.0, 0.0, 0.0),
            target_id: Some(1),
            people,
            map,
        });
    }
    p
}

/// The chosen point of the last cycle, which must have re-selected.
fn chosen(p: &Planner) -> Vec2 {
    let d = p.diagnostics();
    assert!(
        matches!(d.choice, Some(Choice::Selected(_))),
        "{:?}",
        d.choice
    );
    d.point.unwrap()
}

/// The target 2 to 4 m ahead of the robot (one cycle: the heading is the robot → target
/// direction), alone for distance and travel (their trade-off then decides), with a
/// pedestrian between them near the spot straight behind the target for occlusion, and
/// also a third person beside the point chosen without them for proximity; for
/// stickiness, a second cycle after the target stepped sideways, re-selecting every cycle.
/// (Which Sobol candidate wins is discrete: in other placements a critic can leave the
/// choice unchanged.)
fn sampler_scene(c: SampleCritic) -> Vec<Vec<PersonObs>> {
    let target = PersonObs::new(1, 3.0, 0.0);
    let between = PersonObs::new(2, 2.2, 0.15);
    match c {
        SampleCritic::Distance => vec![vec![target]],
        SampleCritic::Travel => vec![vec![PersonObs::new(1, 2.0, 0.0)]],
        SampleCritic::Occlusion => vec![vec![target, between]],
        SampleCritic::Proximity => vec![vec![target, between, PersonObs::new(3, 1.85, -1.6)]],
        SampleCritic::Stickiness => vec![
            vec![PersonObs::new(1, 4.0, 0.0), between],
            vec![PersonObs::new(1, 4.0, 0.6), between],
        ],
    }
}

#[test]
fn disabling_a_sampler_critic_changes_the_chosen_point_and_zeroes_its_cost() {
    let mut cfg = PlannerConfig::default();
    cfg.sample.reselect_every = 1;
    for c in SampleCritic::ALL {
        let frames = sampler_scene(c);
        let on = run(cfg, &frames, None);
        let off = run(without(&cfg, c), &frames, None);
        let (a, b) = (chosen(&on), chosen(&off));
        assert_ne!(a, b, "{}: the same point {a:?} with and without", c.name());
        let (don, doff) = (on.diagnostics(), off.diagnostics());
        assert!(
            don.critics[c.index()] > 0.0,
            "{}: costs nothing at the chosen point {:?}",
            c.name(),
            don.critics
        );
        assert_eq!(doff.critics[c.index()], 0.0, "{}", c.name());
        // Off, the chosen point is cheaper under the reduced weights than the one chosen on.
        let w = SampleCritic::weights(&without(&cfg, c).sample);
        let at = |p: &Planner, x: Vec2| {
            let s = p.sampler();
            s.candidates()
                .iter()
                .find(|k| k.pos == x)
                .map(|k| adap_rpf::sample::cost::total_cost(&k.terms, &w))
                .unwrap()
        };
        assert!(at(&off, b) <= at(&off, a), "{}", c.name());
    }
}

/// Robot at the origin facing +x, the target 2 m ahead walking toward it (so the following
/// point is on the target's far side), a pedestrian beside the straight path (for the
/// collision critic, 0.63 m from the robot: inside its keep-out) and a block of occupied
/// cells on the path's other side. (With the robot inside the collision keep-out that
/// critic dominates and the others leave the command unchanged.)
fn mppi_scene(c: MppiCritic) -> (Vec<Vec<PersonObs>>, LocalMap) {
    let ped = if c == MppiCritic::Collision {
        PersonObs::new(2, 0.2, 0.6)
    } else {
        PersonObs::new(2, 0.9, 0.5)
    };
    let frames: Vec<Vec<PersonObs>> = (0..3)
        .map(|k| vec![PersonObs::new(1, 2.0 - 0.05 * k as f32, 0.0), ped])
        .collect();
    let mut map = LocalMap::empty(-3.2, -3.2, 0.1);
    for col in 38..42 {
        for row in 24..28 {
            map.set(col, row, true);
        }
    }
    (frames, map)
}

#[test]
fn disabling_an_mppi_critic_changes_the_command_and_zeroes_its_cost() {
    let mut cfg = PlannerConfig::default();
    // Room to reverse: with the default −0.2 m/s, backing away from the approaching target
    // saturates at the limit with and without the target clearance, hiding its effect.
    cfg.limits.v_min = -0.5;
    let command = |p: &Planner| {
        (
            p.mppi().nominal_v()[0].to_bits(),
            p.mppi().nominal_omega()[0].to_bits(),
        )
    };
    for c in MppiCritic::ALL {
        let (frames, map) = mppi_scene(c);
        // The line of sight is off by default (radius 0); on for its own case, where the
        // pedestrian stands between the robot and the target, 0.5 m from the sight line.
        let mut cfg = cfg;
        if c == MppiCritic::Sight {
            cfg.mppi.sight_radius = 0.8;
        }
        let on = run(cfg, &frames, Some(&map));
        if c == MppiCritic::Sight {
            assert!(on.diagnostics().mppi.optimal_critics[c.index()] > 0.0);
        }
        assert!(
            on.diagnostics().mppi.steps > 0,
            "{:?}",
            on.diagnostics().status
        );
        let off = run(without_mppi(&cfg, c), &frames, Some(&map));
        assert_ne!(
            command(&on),
            command(&off),
            "{}: the same command without it",
            c.name()
        );
        assert_eq!(
            off.diagnostics().mppi.optimal_critics[c.index()],
            0.0,
            "{}",
            c.name()
        );
    }
}

#[test]
fn the_breakdowns_sum_to_the_totals_in_a_moving_crowd() {
    let cfg = PlannerConfig::default();
    let mut crowd = common::Crowd::new(30, 7);
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let (mut selected, mut enc) = (0, 0.0f32);
    for _ in 0..300 {
        let out = p.update(&crowd.observation());
        crowd.advance(out.command);
        let d = p.diagnostics();
        if matches!(d.choice, Some(Choice::Selected(_) | Choice::Kept)) {
            selected += 1;
            let sum: f32 = d.critics.iter().sum();
            assert_eq!(
                sum.to_bits(),
                d.total.to_bits(),
                "{:?} {}",
                d.critics,
                d.total
            );
            for c in SampleCritic::ALL {
                let w = c.weight(&cfg.sample);
                assert_eq!(d.critics[c.index()], d.terms[c.index()] * w);
            }
        }
        if d.mppi.steps > 0 {
            let m = &d.mppi;
            let sum: f32 = m.optimal_critics.iter().sum();
            assert!(
                (sum - m.optimal_cost).abs() <= 1e-5 * m.optimal_cost.max(1.0),
                "{:?} sum {sum} != {}",
                m.optimal_critics,
                m.optimal_cost
            );
            assert!(m.optimal_critics.iter().all(|x| *x >= 0.0));
            assert!(m.optimal_critics[MppiCritic::Goal.index()] > 0.0);
            enc = enc.max(m.optimal_critics[MppiCritic::Encroachment.index()]);
        }
    }
    assert!(selected > 100, "{selected} cycles with a chosen candidate");
    assert!(
        enc > 0.0,
        "the crowd never encroached on the optimal rollout"
    );
}

/// `mppi.keepout_decay_s`: the people's keep-outs weigh less the further ahead their
/// prediction. The target walks ahead along +x; a pedestrian 2.5 m to the left walks
/// across the path, predicted to reach it in about 2 s, beyond the horizon's first second.
/// Without decay the plan backs off from that far crossing; with τ = 0.3 s the far part of
/// their path weighs little and the plan goes on faster (1.21 against 0.93 m/s).
#[test]
fn a_keepout_decay_weighs_far_predictions_less() {
    let mut cfg = PlannerConfig::default();
    cfg.mppi.keepout_decay_s = 0.0;
    let frames = |ped: fn(f32) -> PersonObs| -> Vec<Vec<PersonObs>> {
        (0..5)
            .map(|k| {
                let t = 0.1 * k as f32;
                vec![PersonObs::new(1, 2.5 + t, 0.0), ped(t)]
            })
            .collect()
    };
    let crossing = frames(|t| PersonObs::new(2, 2.0, 2.5 - 1.2 * t));
    let speed = |cfg: PlannerConfig, f: &[Vec<PersonObs>]| {
        let p = run(cfg, f, None);
        assert!(
            p.diagnostics().mppi.steps > 0,
            "{:?}",
            p.diagnostics().status
        );
        p.mppi().nominal_v()[0]
    };
    let mut decayed = cfg;
    decayed.mppi.keepout_decay_s = 0.3;
    let v_off = speed(cfg, &crossing);
    let v_on = speed(decayed, &crossing);
    assert!(v_on > v_off + 0.05, "decayed {v_on} vs {v_off}");
}

/// `mppi.sight_radius`: the line-of-sight term moves the plan so that a pedestrian standing
/// near the line from the robot to the target blocks less of it. The target walks ahead
/// along +x, 3 m away; someone stands 1.5 m ahead, 0.25 m to the left of that line. The
/// optimal rollout planned with the term has a smaller line-of-sight cost (summed over its
/// steps, radius 0.8 m, against the planner's prediction of the target) than the one
/// planned without.
#[test]
fn the_line_of_sight_term_keeps_a_pedestrian_off_the_sight_line() {
    use adap_rpf::mppi::model::sight_cost;
    let frames: Vec<Vec<PersonObs>> = (0..6)
        .map(|k| {
            let t = 0.1 * k as f32;
            vec![
                PersonObs::new(1, 3.0 + t, 0.0),
                PersonObs::new(2, 1.5, 0.25),
            ]
        })
        .collect();
    let ped = Vec2::new(1.5, 0.25);
    // The optimal rollout's line-of-sight cost (against the planner's own prediction of
    // the target) and the planner's own figure for it.
    let blocked = |cfg: PlannerConfig| {
        let p = run(cfg, &frames, None);
        assert!(
            p.diagnostics().mppi.steps > 0,
            "{:?}",
            p.diagnostics().status
        );
        let preds = p.predictions();
        let target = &preds[preds.target().unwrap()].path;
        let mut sum = 0.0;
        for (k, q) in p.mppi().optimal()[1..].iter().enumerate() {
            let g = target[k + 1];
            sum += sight_cost((g.x - q.x, g.y - q.y), (ped.x - q.x, ped.y - q.y), 0.64);
        }
        let planned = p.diagnostics().mppi.optimal_critics[MppiCritic::Sight.index()];
        (sum, planned)
    };
    let off = PlannerConfig::default();
    let mut on = off;
    on.mppi.sight_radius = 0.8;
    // Strong enough to move this one plan clearly (the default weight nudges it).
    on.mppi.w_sight = 50.0;
    let (b_off, _) = blocked(off);
    let (b_on, planned_on) = blocked(on);
    // The planner's figure is this cost times the weight.
    assert!(
        (planned_on - on.mppi.w_sight * b_on).abs() <= 1e-3 * planned_on.max(1.0),
        "{planned_on} vs {}",
        on.mppi.w_sight * b_on
    );
    assert!(b_off > 0.5, "the scene must block the sight line: {b_off}");
    assert!(
        b_on < 0.95 * b_off,
        "blocked {b_on} with the term, {b_off} without"
    );
}
