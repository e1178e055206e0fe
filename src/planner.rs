//! One planning cycle: observation and time in, command, status and diagnostics out.
//!
//! Predict → sample → MPPI, with the ablation switches of the paper's Table II as
//! configuration. The planner owns all of its storage (no heap) and reads no clock.

use crate::capacity::{MAX_HORIZON, MAX_KEEPOUTS};
use crate::config::{ConfigError, OcclusionConfig, PlannerConfig};
use crate::critic::{MppiCritic, SampleCritic};
use crate::mppi::{KeepOut, Mppi, MppiStats, Sight};
use crate::predict::{Predictions, TrackTable, UpdateReport};
use crate::sample::{goal_trajectory, Choice, Sampler};
use crate::types::{Command, Instant, Observation, Vec2};

/// What the planner is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Status {
    /// A following point was chosen (or kept) and MPPI tracks it.
    Following,
    /// No target id, or the target is not (or no longer) tracked: command zero.
    TargetLost,
    /// No candidate was feasible: the last point is kept if there is one, otherwise the
    /// robot holds its position; MPPI still keeps clear of everyone.
    NoFeasibleCandidate,
    /// The target stands still and the robot is close enough: command zero.
    Holding,
    /// The target has been unseen for longer than `occlusion.follow_prediction_ms`: it is
    /// held where its extrapolation has it (up to `occlusion.max_extrapolation_ms` along
    /// its last velocity) and the robot moves to the point with the clearest view of it,
    /// keeping clear of everyone; after `occlusion.search_ms` the search gives up and the
    /// status becomes [`Status::TargetLost`].
    Searching,
    /// The robot pose was not finite: command zero, nothing else done.
    InvalidInput,
}

/// The result of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output {
    /// Velocity command, finite and within the configured limits.
    pub command: Command,
    /// What happened.
    pub status: Status,
}

/// Everything the last cycle computed, for telemetry and tests.
#[derive(Debug, Clone)]
pub struct Diagnostics {
    /// Time of the cycle.
    pub time: Instant,
    /// Its status.
    pub status: Status,
    /// How the following point was chosen (None when no sampling ran).
    pub choice: Option<Choice>,
    /// The following point c*.
    pub point: Option<Vec2>,
    /// Unweighted cost terms of the chosen candidate (occ, prox, dist, trav, stick).
    pub terms: [f32; SampleCritic::COUNT],
    /// Its cost per critic ([`SampleCritic::ALL`]'s order): each term times its effective
    /// weight; they sum, in that order, to [`Self::total`] exactly (zeros, and an infinite
    /// total, when no candidate was chosen). The optimal MPPI rollout's breakdown is
    /// [`MppiStats::optimal_critics`] in [`Self::mppi`].
    pub critics: [f32; SampleCritic::COUNT],
    /// Its weighted total.
    pub total: f32,
    /// Target heading φ.
    pub heading: f32,
    /// Target speed, m/s.
    pub target_speed: f32,
    /// The target was not in this observation and is extrapolated.
    pub target_extrapolated: bool,
    /// Goal trajectory g_1..g_N (`steps` valid).
    pub goals: [Vec2; MAX_HORIZON],
    /// Horizon steps.
    pub steps: usize,
    /// What the track table did with this observation.
    pub tracks: UpdateReport,
    /// People predicted (target included).
    pub people: usize,
    /// The detections' position noise estimated from the tracks, m (the running mean of
    /// `predict::noise::pooled_noise`, `predict::noise::NoiseEstimate`; None when both
    /// `predict.auto_smooth` and `guard.noise_sigmas` are off, or no cycle yet had enough
    /// long tracks).
    pub noise: Option<f32>,
    /// `predict.auto_smooth` found the detections noisy this cycle and switched its
    /// predictions to the smoothing Kalman filter (the model used differs from the
    /// configured one).
    pub smoothed: bool,
    /// How far the reported velocities are from the tracks' own estimates, m/s per axis
    /// (the running mean of `predict::noise::pooled_velocity_disagreement`; None when
    /// `predict.reported_velocity` or its check is off, or no cycle yet had enough long
    /// tracks with a reported velocity).
    pub velocity_disagreement: Option<f32>,
    /// The reported velocities were ignored this cycle: they disagreed by at least
    /// `predict.reported_velocity_check`.
    pub reported_ignored: bool,
    /// MPPI counters (zero when MPPI did not run).
    pub mppi: MppiStats,
    /// Candidates evaluated.
    pub candidates_evaluated: u32,
    /// Times the clock went backwards (the track table was reset each time).
    pub time_reversals: u32,
    /// The speed limit the guard ([`crate::guard`]) computed for this cycle's command, m/s
    /// (∞ when nobody limits it, the guard is off or MPPI did not run).
    pub guard_limit: f32,
    /// The standstill clearance the guard kept this cycle, m: `guard.margin`, plus
    /// `guard.noise_sigmas` times the estimated detector noise (0 when the guard did not
    /// run).
    pub guard_margin: f32,
    /// MPPI's linear velocity before the guard, m/s.
    pub unguarded_v: f32,
    /// Someone seen stood over the sensor this cycle ([`crate::guard::sensor_covered`]):
    /// the guard holds the robot (its command is zero, braked within the acceleration
    /// bound).
    pub sensor_covered: bool,
    /// The sensor was blind within the last `guard.blind_hold_ms` but is clear now: the
    /// guard still holds the robot (as for [`Self::sensor_covered`]).
    pub blind_hold: bool,
}

impl Diagnostics {
    const fn new() -> Self {
        Self {
            time: Instant::from_micros(0),
            status: Status::TargetLost,
            choice: None,
            point: None,
            terms: [0.0; SampleCritic::COUNT],
            critics: [0.0; SampleCritic::COUNT],
            total: 0.0,
            heading: 0.0,
            target_speed: 0.0,
            target_extrapolated: false,
            goals: [Vec2::new(0.0, 0.0); MAX_HORIZON],
            steps: 0,
            tracks: UpdateReport::ZERO,
            people: 0,
            noise: None,
            smoothed: false,
            velocity_disagreement: None,
            reported_ignored: false,
            mppi: MppiStats::ZERO,
            candidates_evaluated: 0,
            time_reversals: 0,
            guard_limit: f32::INFINITY,
            guard_margin: 0.0,
            unguarded_v: 0.0,
            blind_hold: false,
            sensor_covered: false,
        }
    }
}

/// The Adap-RPF planner. Construct once at start-up (about 180 KiB); call
/// [`Planner::update`] once per control period.
#[derive(Debug, Clone)]
pub struct Planner {
    cfg: PlannerConfig,
    tracks: TrackTable,
    preds: Predictions,
    frozen: Predictions,
    sampler: Sampler,
    mppi: Mppi,
    diag: Diagnostics,
    last_time: Option<Instant>,
    last_target: Option<u32>,
    time_reversals: u32,
    /// The last cycle whose scan was blind (someone over the sensor), for
    /// `guard.blind_hold_ms`.
    last_blind: Option<Instant>,
    /// The running estimates each cycle's prediction model is chosen from (the detector's
    /// noise: `predict.auto_smooth`, `guard.noise_sigmas`; the reported velocities'
    /// disagreement: `predict.reported_velocity_check`).
    model: crate::predict::noise::ModelSelector,
}

impl Planner {
    /// A planner with a validated configuration.
    pub fn new(cfg: PlannerConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let mut tracks = TrackTable::new();
        tracks.set_max_unseen(cfg.predict.max_unseen_ms.as_secs_f32());
        tracks.set_target_max_unseen(cfg.occlusion.target_max_unseen().as_secs_f32());
        Ok(Self {
            cfg,
            tracks,
            preds: Predictions::new(),
            frozen: Predictions::new(),
            sampler: Sampler::new(),
            mppi: Mppi::new(cfg.mppi.seed),
            diag: Diagnostics::new(),
            last_time: None,
            last_target: None,
            time_reversals: 0,
            last_blind: None,
            model: crate::predict::noise::ModelSelector::new(),
        })
    }

    /// The configuration in use.
    #[inline]
    pub fn config(&self) -> &PlannerConfig {
        &self.cfg
    }

    /// What the last cycle computed.
    #[inline]
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diag
    }

    /// This cycle's predictions (the full CVM ones, whatever the ablation).
    #[inline]
    pub fn predictions(&self) -> &Predictions {
        &self.preds
    }

    /// This cycle's evaluated candidates.
    #[inline]
    pub fn sampler(&self) -> &Sampler {
        &self.sampler
    }

    /// The MPPI state (nominal sequence, optimal rollout).
    #[inline]
    pub fn mppi(&self) -> &Mppi {
        &self.mppi
    }

    /// The track table.
    #[inline]
    pub fn tracks(&self) -> &TrackTable {
        &self.tracks
    }

    /// Tells the planner the robot's measured velocity (odometry). The next cycle's guard
    /// models the stop from it (`guard.accel`, `guard.accel_omega`) and, with an
    /// acceleration bound configured, its rollouts start from it. Without it both use the
    /// planner's last output. Non-finite values are ignored.
    pub fn set_measured_velocity(&mut self, velocity: Command) {
        self.mppi.set_current(velocity);
    }

    /// Forgets every track, the following point and the MPPI warm start.
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.sampler.reset();
        self.mppi.reset();
        self.last_time = None;
        self.last_blind = None;
        self.model = crate::predict::noise::ModelSelector::new();
    }

    fn finish(&mut self, command: Command, status: Status) -> Output {
        let l = &self.cfg.limits;
        let command = Command::new(
            crate::math::clamp_finite(command.v, l.v_min, l.v_max),
            crate::math::clamp_finite(command.omega, l.omega_min, l.omega_max),
        );
        self.diag.status = status;
        Output { command, status }
    }

    /// The speed-and-separation guard on `cmd` (when enabled): its linear velocity limited
    /// so that the robot can stop before reaching anyone tracked, and, when that leaves it
    /// standing, its turn rate so that the turn's sweep fits ([`crate::guard`]); the stop
    /// modelled from `start`, the base's present velocity (measured, see
    /// [`Planner::set_measured_velocity`], or else the last output). With acceleration
    /// bounds (`limits.accel_v`, `limits.accel_omega`), it brakes the speed and the turn
    /// from `start` (the velocity this cycle's rollouts started from) at most at those
    /// bounds, and the next cycle's rollouts start from the guarded command, so consecutive
    /// outputs keep the bounds; validation requires the guard's braking to be no faster
    /// (`guard.decel` ≤ `limits.accel_v`, `guard.accel_omega` ≤ `limits.accel_omega`), so
    /// that the bounded brake is the guard's own.
    fn guard(&mut self, robot: &crate::types::Pose2, start: Command, cmd: Command) -> Command {
        self.diag.unguarded_v = cmd.v;
        let mut g = self.cfg.guard;
        if !g.enabled || !cmd.v.is_finite() {
            return cmd;
        }
        // The person's position uncertainty, from the detections' estimated noise.
        if let Some(sigma) = self.model.noise() {
            let extra = g.noise_sigmas * sigma;
            if extra.is_finite() && extra > 0.0 {
                g.margin += extra;
            }
        }
        self.diag.guard_margin = g.margin;
        let g = &g;
        let checked = crate::guard::limit_command(
            g,
            robot,
            self.cfg.mppi.body_offset,
            start,
            cmd,
            &self.preds,
        );
        self.diag.guard_limit = checked.limit;
        self.diag.sensor_covered = checked.sensor_covered;
        let now = self.diag.time;
        if checked.sensor_covered {
            self.last_blind = Some(now);
        }
        // After a blind scan, stay stopped `blind_hold_ms` longer (people hidden meanwhile
        // are seen again, with a velocity, within a few scans). Time never runs back here:
        // `update` resets the planner, `last_blind` included, when it does.
        let held = !checked.sensor_covered
            && self
                .last_blind
                .is_some_and(|t| now.secs_since(t) < g.blind_hold_ms.as_secs_f32());
        self.diag.blind_hold = held;
        let guarded = if held { Command::ZERO } else { checked.command };
        // Under an acceleration bound, brake no harder than it allows.
        let dt = self.cfg.dt();
        let v = bounded_brake(guarded.v, cmd.v, start.v, self.cfg.limits.accel_v * dt);
        let omega = bounded_brake(
            guarded.omega,
            cmd.omega,
            start.omega,
            self.cfg.limits.accel_omega * dt,
        );
        let out = Command::new(v, omega);
        if v != cmd.v || omega != cmd.omega {
            self.mppi.set_current(out);
        }
        out
    }

    /// Runs one planning cycle on `obs`. Bounded work whatever the input; never panics.
    pub fn update(&mut self, obs: &Observation<'_>) -> Output {
        self.diag.time = obs.time;
        self.diag.choice = None;
        self.diag.point = None;
        self.diag.mppi = MppiStats::default();
        self.diag.candidates_evaluated = 0;
        self.diag.steps = 0;
        self.diag.guard_limit = f32::INFINITY;
        self.diag.guard_margin = 0.0;
        self.diag.unguarded_v = 0.0;
        self.diag.sensor_covered = false;
        self.diag.blind_hold = false;
        self.diag.noise = None;
        self.diag.smoothed = false;
        self.diag.velocity_disagreement = None;
        self.diag.reported_ignored = false;
        if !obs.robot.is_finite() {
            self.mppi.reset();
            return self.finish(Command::ZERO, Status::InvalidInput);
        }
        if self.last_time.is_some_and(|t| obs.time < t) {
            // The clock went backwards: histories would mix two time bases.
            self.time_reversals = self.time_reversals.saturating_add(1);
            self.reset();
        }
        self.diag.time_reversals = self.time_reversals;
        self.last_time = Some(obs.time);
        if obs.target_id != self.last_target {
            self.sampler.reset();
            self.last_target = obs.target_id;
        }

        let robot = obs.robot.position();
        let cfg = self.cfg;
        let steps = cfg.horizon;
        self.diag.tracks = self
            .tracks
            .update(obs.time, obs.people, robot, obs.target_id);
        let model = self.model.select(&cfg, &self.tracks, obs.time);
        self.diag.noise = model.noise;
        self.diag.smoothed = model.smoothed;
        self.diag.velocity_disagreement = model.velocity_disagreement;
        self.diag.reported_ignored = model.reported_ignored;
        let cvm = model.cvm;
        self.preds
            .compute(&self.tracks, &cvm, obs.time, cfg.dt(), steps, obs.target_id);
        let interaction = crate::predict::interact::Interaction {
            strength: cfg.predict.interaction,
            range: cfg.predict.interaction_range,
            relax_s: 0.5,
            max_speed: 2.0,
        };
        crate::predict::interact::apply(&mut self.preds, robot, cfg.dt(), &interaction);
        self.diag.people = self.preds.len();
        let Some(target) = self.preds.target() else {
            self.sampler.reset();
            self.mppi.reset();
            return self.finish(Command::ZERO, Status::TargetLost);
        };
        self.diag.target_extrapolated = !self.preds[target].seen;
        let searching = is_searching(&cfg.occlusion, self.preds[target].unseen_s);
        if searching {
            self.preds.hold(target);
        }
        let ab = cfg.ablation;
        if !(ab.predict_in_sampling && ab.predict_in_mppi) {
            self.frozen.clone_from(&self.preds);
            self.frozen.freeze();
        }

        // Sample (Sec. III-B).
        let sample_preds = if ab.predict_in_sampling {
            &self.preds
        } else {
            &self.frozen
        };
        let res = self
            .sampler
            .step(&cfg, sample_preds, target, robot, obs.map);
        self.diag.candidates_evaluated = self.sampler.candidates().len() as u32;
        self.diag.choice = Some(res.choice);
        self.diag.point = res.point;
        self.diag.heading = res.heading;
        self.diag.target_speed = res.target_speed;
        let chosen = self.sampler.chosen(res.choice).copied();
        self.diag.terms = chosen.map_or([0.0; SampleCritic::COUNT], |c| c.terms);
        self.diag.critics = chosen.map_or([0.0; SampleCritic::COUNT], |c| c.critic_costs(&cfg));
        self.diag.total = chosen.map_or(f32::INFINITY, |c| c.total);

        // Hold only for a target seen now: an unseen one may be walking on behind its
        // occluder.
        let p_target = self.preds[target].path[0];
        if self.preds[target].seen
            && res.target_speed < cfg.sample.hold_speed
            && (p_target - robot).norm() < cfg.sample.hold_distance
        {
            self.mppi.reset();
            return self.finish(Command::ZERO, Status::Holding);
        }

        // Static obstacles of the local map: a keep-out cost in the rollouts (mppi::map).
        self.mppi.set_map(&cfg, obs.map);

        // Goal trajectory (Sec. III-B.3).
        let mppi_preds = if ab.predict_in_mppi {
            &self.preds
        } else {
            &self.frozen
        };
        let status = match res.point {
            Some(point) if searching => {
                goal_trajectory(&mppi_preds[target].path, point, steps, &mut self.diag.goals);
                Status::Searching
            }
            None if searching => {
                self.diag.goals[..steps].fill(robot);
                Status::Searching
            }
            Some(point) => {
                goal_trajectory(&mppi_preds[target].path, point, steps, &mut self.diag.goals);
                if res.choice == Choice::NoFeasible {
                    Status::NoFeasibleCandidate
                } else {
                    Status::Following
                }
            }
            None => {
                self.diag.goals[..steps].fill(robot);
                Status::NoFeasibleCandidate
            }
        };
        self.diag.steps = steps;

        // Prediction-aware MPPI (Sec. III-C).
        // Per person an encroachment zone (Eq. 14; the target's own clearance for the
        // target) and the collision zone (the followed person is a person too), each
        // weighted by its critic's effective weight. The kernel skips zones of zero radius
        // or weight (so a disabled critic). Capacity 2 × MAX_PEOPLE: pushes cannot fail.
        let m = &cfg.mppi;
        let mut keepouts: heapless::Vec<KeepOut<'_>, MAX_KEEPOUTS> = heapless::Vec::new();
        for j in 0..mppi_preds.len() {
            let path = &mppi_preds[j].path;
            let (radius, critic) = if j == target {
                (m.target_clearance, MppiCritic::TargetClearance)
            } else {
                let grow = uncertainty_margin(&cfg.occlusion, mppi_preds[j].unseen_s);
                (m.d_safe + grow, MppiCritic::Encroachment)
            };
            let _ = keepouts.push(KeepOut {
                path,
                radius,
                weight: critic.effective_weight(m),
                critic,
            });
            let critic = MppiCritic::Collision;
            let _ = keepouts.push(KeepOut {
                path,
                radius: m.collision_radius,
                weight: critic.effective_weight(m),
                critic,
            });
        }
        // The line of sight to the target's predicted path (`mppi.sight_radius`; off by
        // default).
        let sight = Sight::new(&cfg, &mppi_preds[target].path);
        let start = self.mppi.current();
        let cmd = self
            .mppi
            .solve(&cfg, obs.robot, &self.diag.goals, &keepouts, sight.as_ref());
        drop(keepouts);
        self.diag.mppi = *self.mppi.stats();
        let cmd = self.guard(&obs.robot, start, cmd);
        self.finish(cmd, status)
    }
}

/// `limited` (the guard's cut of `wanted`) raised, where needed, to what a base at
/// `current` can reach braking by at most `step` (> 0; 0 = no bound) in one cycle, never
/// beyond `wanted`; only when `wanted` keeps `current`'s sign.
fn bounded_brake(limited: f32, wanted: f32, current: f32, step: f32) -> f32 {
    if step > 0.0 && current * wanted > 0.0 {
        let floor = current.abs() - step;
        if limited.abs() < floor {
            return wanted.signum() * floor.min(wanted.abs());
        }
    }
    limited
}

/// True when a target unseen for `unseen_s` seconds is being searched for: a search is
/// configured and the follow-the-prediction phase is over.
pub fn is_searching(o: &OcclusionConfig, unseen_s: f32) -> bool {
    !o.search_ms.is_zero() && unseen_s > o.follow_prediction_ms.as_secs_f32()
}

/// How much a pedestrian's encroachment radius grows after `unseen_s` seconds unseen:
/// `uncertainty_growth · unseen_s`, at most `uncertainty_max` (0 for one seen now).
pub fn uncertainty_margin(o: &OcclusionConfig, unseen_s: f32) -> f32 {
    let g = (o.uncertainty_growth * unseen_s.max(0.0)).min(o.uncertainty_max);
    if g.is_finite() && g > 0.0 {
        g
    } else {
        0.0
    }
}
