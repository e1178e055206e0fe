//! Every planner parameter in one struct, with this implementation's defaults.
//!
//! Many defaults are the paper's or, where the paper is silent, its reference
//! implementation's; others were changed by the benchmark (the README's "Defaults changed by
//! the benchmark" gives each reason) or belong to features the paper does not have (the
//! occlusion handling, the keep-outs, the map). [`crate::params::PARAMS`] gives each
//! parameter's paper or reference value beside the default. [`PlannerConfig::validate`]
//! rejects a configuration with an error naming the field, so a bad file never reaches the
//! control loop.

use crate::capacity::{HISTORY, MAX_HORIZON, MAX_SAMPLES, NUM_CANDIDATES};
use crate::critic::{MppiCritics, SampleCritics};
use crate::types::Millis;
use core::fmt;
use serde::{Deserialize, Serialize};

/// What is wrong with a configuration value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// NaN or infinite.
    NotFinite,
    /// Must be ≥ 0.
    Negative,
    /// Must be > 0.
    NotPositive,
    /// Larger than the compile-time capacity (or another upper bound).
    TooLarge,
    /// A lower bound that is not below its upper bound.
    NotBelowUpper,
    /// Outside the range the algorithm is defined for, or breaking a rule between two
    /// fields (the parameter table, [`crate::params::PARAMS`], states the range or rule).
    OutOfRange,
    /// Text that is not what the field takes (an address, an interface name, a level).
    Unparsable,
    /// An empty list or text where at least one entry is needed.
    Empty,
}

/// A rejected configuration: which field, and why. Every section's validation (planner,
/// drive, watchdog, timing and the firmware's file) returns this one type; its message
/// adds the field's valid range and unit from the parameter table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigError {
    /// TOML path of the field, e.g. `planner.sample.r_min`.
    pub field: &'static str,
    /// The problem.
    pub problem: Problem,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let why = match self.problem {
            Problem::NotFinite => "must be a finite number",
            Problem::Negative => "must not be negative",
            Problem::NotPositive => "must be greater than zero",
            Problem::TooLarge => "exceeds the compile-time capacity or its upper bound",
            Problem::NotBelowUpper => "must be smaller than its upper bound",
            Problem::OutOfRange => "is outside its valid range",
            Problem::Unparsable => "is not a valid value",
            Problem::Empty => "must not be empty",
        };
        write!(f, "configuration field `{}` {}", self.field, why)?;
        if let Some(p) = crate::params::find(self.field) {
            write!(f, " (valid: {}", p.range)?;
            if !p.unit.is_empty() {
                write!(f, " {}", p.unit)?;
            }
            f.write_str(")")?;
        }
        Ok(())
    }
}

impl ConfigError {
    /// The error for `field` with `problem`.
    pub const fn new(field: &'static str, problem: Problem) -> Self {
        Self { field, problem }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

/// How a track's velocity is estimated from its history.
///
/// In a file: `velocity = "end_points"`, `"least_squares"` or `"kalman"` (the filter with
/// [`KalmanNoise::DEFAULT`]), or `velocity = { kalman = { accel_noise = 1.0 } }` to set the
/// filter's noise (missing fields keep their defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityEstimator {
    /// (newest − oldest) / (t_newest − t_oldest) over the window.
    EndPoints,
    /// Least-squares line through the window's timestamped positions.
    LeastSquares,
    /// A constant-velocity Kalman filter run over the window's timestamped positions
    /// (`predict::kalman`); with `smooth_position` the prediction also starts from the
    /// filtered position.
    Kalman(KalmanNoise),
}

/// The noise model of the constant-velocity Kalman filter (`predict.velocity = "kalman"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KalmanNoise {
    /// Process noise: standard deviation of a person's acceleration, modelled as white and
    /// constant over each interval between observations, m/s² (default 0.5: a walker
    /// changing speed or heading by about 0.5 m/s within a second; chosen from 0.25–4 on the
    /// tuning seeds 101 and 202, docs/benchmark.md).
    pub accel_noise: f32,
    /// Measurement noise: standard deviation of a detected position per axis, m (default
    /// 0.1, the `noisy` detector's σ; a lidar tracker is typically 0.05–0.15).
    pub position_noise: f32,
    /// Standard deviation of the velocity before the first observation, m/s (default 1.5:
    /// a walker's speed is unknown until seen twice).
    pub initial_speed: f32,
    /// Innovation gate, in standard deviations (Mahalanobis distance of a new position from
    /// the filter's prediction, default 5): a position farther than this is taken as a
    /// different person under the same id (or a tracking jump) and restarts the filter there.
    pub gate: f32,
}

impl KalmanNoise {
    /// The documented defaults.
    pub const DEFAULT: KalmanNoise = KalmanNoise {
        accel_noise: 0.5,
        position_noise: 0.1,
        initial_speed: 1.5,
        gate: 5.0,
    };
}

impl Default for KalmanNoise {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl<'de> Deserialize<'de> for VelocityEstimator {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        const NAMES: &[&str] = &["end_points", "least_squares", "kalman"];
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = VelocityEstimator;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"end_points\", \"least_squares\", \"kalman\" or { kalman = {..} }")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                match v {
                    "end_points" => Ok(VelocityEstimator::EndPoints),
                    "least_squares" => Ok(VelocityEstimator::LeastSquares),
                    "kalman" => Ok(VelocityEstimator::Kalman(KalmanNoise::DEFAULT)),
                    _ => Err(E::unknown_variant(v, NAMES)),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Self::Value, A::Error> {
                use serde::de::Error;
                let Some(k) = map.next_key::<Key>()? else {
                    return Err(A::Error::invalid_length(0, &self));
                };
                let out = match k {
                    Key::Kalman => VelocityEstimator::Kalman(map.next_value()?),
                };
                if map.next_key::<Key>()?.is_some() {
                    return Err(A::Error::invalid_length(2, &self));
                }
                Ok(out)
            }
        }
        #[derive(Deserialize)]
        #[serde(rename_all = "snake_case")]
        enum Key {
            Kalman,
        }
        d.deserialize_any(V)
    }
}

/// The seed MPPI's restart group is drawn around (`mppi.restart_seed`; not in the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestartSeed {
    /// One group around `mppi::model::pursuit_seed`: straight toward the goals, people
    /// ignored.
    Pursuit,
    /// Two groups of half the restart's chunks each (rounded down; an odd chunk is not
    /// drawn), around `mppi::model::detour_seed` passing people on the left and on the
    /// right (where no keep-out, the target's own included, is near the way, both are the
    /// pursuit seed); the cheaper of those that win the restart rule is kept. With only one
    /// chunk for the restart, the pursuit seed.
    Detour,
}

/// Which predicted step the occlusion cost looks at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OcclusionStep {
    /// t + N, the end of the horizon (the paper, Eq. 5).
    Horizon,
    /// The candidate's arrival step k_i (the reference implementation).
    Arrival,
}

/// Prediction (paper Sec. III-A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PredictConfig {
    /// Observations used per track, ≤ [`HISTORY`] (reference 8).
    pub history: usize,
    /// Velocity estimator.
    pub velocity: VelocityEstimator,
    /// A track not seen for longer than this is dropped (until then it is extrapolated from
    /// its last observation).
    pub max_unseen_ms: Millis,
    /// Speeds below this (m/s) count as standing still: the target's last heading is kept.
    pub still_speed: f32,
    /// Start each prediction from the least-squares line through the history at its newest
    /// time (with `velocity = "kalman"`: from the filter's position estimate) instead of the
    /// raw newest position (smooths a noisy detector; off = the paper).
    pub smooth_position: bool,
    /// Standard deviation of a detected position, m: the velocity of a track with a short
    /// history is shrunk toward standing still by as much as that noise makes it uncertain
    /// (`predict::cvm::shrink`; not in the paper; 0 = off, as with exact detections). Used by
    /// the `end_points` and `least_squares` estimators; `kalman` has its own `position_noise`.
    pub position_noise: f32,
    /// Detector noise above which predictions are smoothed, m (default 0.05; not in the
    /// paper; 0 = off):
    /// each cycle the detections' position noise is estimated from the tracks themselves
    /// (`predict::noise::pooled_noise`, the median residual of straight-line fits, averaged
    /// over cycles with a 2 s time constant); when it is at least this, velocities and start positions come from the constant-velocity
    /// Kalman filter with that noise as its `position_noise` (its other noise parameters
    /// those of `velocity = "kalman"` when set, else the defaults) and `smooth_position`;
    /// below it, or before any cycle had 3 tracks of 6+ observations to tell (a robot
    /// following one person alone never has), from `velocity` as configured; the estimate
    /// is kept through cycles with too few tracks. For a perception host whose noise is not known in advance. The default
    /// lies between the estimates seen with exact detections (Follow-Bench's tuning seed
    /// 101: 99 % of cycles below 0.04 m; generated crowd scenes below 0.007 m) and with the
    /// `noisy` detector's σ 0.1 m (all above 0.06 m); measured on the tuning data,
    /// docs/benchmark.md.
    pub auto_smooth: f32,
    /// Use the velocity the perception stack reports with an observation
    /// (`PersonObs::velocity`, the wire's optional `velocity`) instead of estimating it
    /// from the track's history, when one is reported (not finite: ignored and counted).
    /// The benchmark's observation gives exact velocities and the paper's planner uses
    /// them; a person seen for the first time then has a velocity at once instead of
    /// reading as standing. Off: reported velocities are ignored (for a tracker whose
    /// velocities are poorer than the planner's own estimate). On by default, chosen on
    /// the tuning data (docs/benchmark.md, "Velocities as the sensor reports them"); a
    /// perception host that sends no velocities is unaffected.
    pub reported_velocity: bool,
    /// Reported velocities are ignored while they disagree with the tracks' own estimates
    /// by this much or more, m/s per axis (the median over tracks of 6+ observations, a 2 s
    /// running mean: `predict::noise::check_reported`; 0 = always used; not in the paper).
    /// For a tracker whose velocities are poor: on the tuning data a tracker's velocity
    /// noise of σ 0.2 m/s helped, σ 0.5 m/s cost badly (docs/benchmark.md).
    pub reported_velocity_check: f32,
    /// Interaction-aware correction of the predictions (people push each other and the
    /// robot apart, social-force style), push at contact in m/s²; 0 = off (plain CVM).
    pub interaction: f32,
    /// Range of that push, m.
    pub interaction_range: f32,
}

impl Default for PredictConfig {
    fn default() -> Self {
        Self {
            history: 8,
            velocity: VelocityEstimator::EndPoints,
            max_unseen_ms: Millis::new(1000),
            still_speed: 0.05,
            smooth_position: false,
            position_noise: 0.0,
            auto_smooth: 0.05,
            reported_velocity: true,
            reported_velocity_check: 0.4,
            interaction: 0.0,
            interaction_range: 1.2,
        }
    }
}

/// Following through partial observability (not in the paper): what the planner does while
/// the target or a pedestrian is not seen. Every switch off gives the behaviour without it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OcclusionConfig {
    /// While the target has been unseen for at most this long, the robot keeps following
    /// its predicted path (status `Following`).
    pub follow_prediction_ms: Millis,
    /// Then, for at most this long, it searches (status `Searching`): the target is held
    /// still at its extrapolated position (last seen plus its velocity times the time
    /// unseen, up to [`Self::max_extrapolation_ms`]: where it should re-emerge from behind
    /// its occluder) and the sampler picks the point with the clearest view of it;
    /// afterwards the target's track is dropped (status `TargetLost`); 0 = no search (the
    /// target is dropped after the follow phase). Default 12 s (on the tuning seeds 6 s →
    /// 12 s with the extrapolation 3 s → 10 s: mean TSR 81.7 → 87.6 %, CVR unchanged;
    /// docs/benchmark.md).
    pub search_ms: Millis,
    /// An unseen track is extrapolated at its velocity for at most this long after it was
    /// last seen (then its position is held). Default 10 s.
    pub max_extrapolation_ms: Millis,
    /// Growth of an unseen pedestrian's encroachment radius (`mppi.d_safe`), metres per
    /// second unseen; 0 = fixed radius until the track is dropped (`predict.max_unseen_s`).
    pub uncertainty_growth: f32,
    /// Most the encroachment radius grows, m.
    pub uncertainty_max: f32,
}

impl Default for OcclusionConfig {
    fn default() -> Self {
        Self {
            follow_prediction_ms: Millis::new(800),
            search_ms: Millis::new(12_000),
            max_extrapolation_ms: Millis::new(10_000),
            uncertainty_growth: 0.3,
            uncertainty_max: 0.6,
        }
    }
}

impl OcclusionConfig {
    /// Every switch off: the target is dropped like any track, no growth, unbounded
    /// extrapolation.
    pub const OFF: OcclusionConfig = OcclusionConfig {
        follow_prediction_ms: Millis::ZERO,
        search_ms: Millis::ZERO,
        max_extrapolation_ms: Millis::from_secs(3600),
        uncertainty_growth: 0.0,
        uncertainty_max: 0.0,
    };

    /// How long the target's track is kept unseen: the follow phase plus the search.
    pub fn target_max_unseen(&self) -> Millis {
        Millis::new(
            self.follow_prediction_ms
                .get()
                .saturating_add(self.search_ms.get()),
        )
    }
}

/// Adaptive trajectory sampling (paper Sec. III-B).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleConfig {
    /// Candidates per cycle, ≤ [`NUM_CANDIDATES`] (paper 50).
    pub candidates: usize,
    /// Inner radius of the semi-annulus, m (reference 0.8).
    pub r_min: f32,
    /// Outer radius, m (reference 3.0).
    pub r_max: f32,
    /// Occlusion weight (paper 10).
    pub w_occ: f32,
    /// Proximity weight (paper 1).
    pub w_prox: f32,
    /// Distance weight (paper 10).
    pub w_dist: f32,
    /// Travel weight (paper 1; the reference code has 0.5).
    pub w_trav: f32,
    /// Stickiness weight (paper 0.5; the reference code has 1).
    pub w_stick: f32,
    /// Proximity threshold d_max, m (paper 1.2; reference 2.5).
    pub d_max: f32,
    /// Proximity collision bound ε, m (reference 1e-6).
    pub prox_eps: f32,
    /// Penalty M; also the rejection threshold of the total cost (paper 1000).
    pub big_m: f32,
    /// Desired following distance d*, m (paper 1.5).
    pub d_star: f32,
    /// Speed assumed to reach a candidate when computing its arrival step, m/s (reference 1).
    pub v_assumed: f32,
    /// Predicted step at which occlusion is evaluated.
    pub occlusion_step: OcclusionStep,
    /// Where the occlusion cost's camera stands at that step: `false` at the candidate
    /// itself (the paper and the reference: a point behind the target's present position,
    /// looking at its predicted one); `true` at the candidate moved on with the target, by
    /// the target's predicted displacement to that step, which is where the following
    /// trajectory (Sec. III-B.3) puts the robot then. Only the occlusion term moves; the
    /// proximity term keeps looking from the candidate at its arrival step.
    pub camera_follows_target: bool,
    /// Height of the virtual panoramic camera, m (reference 0.5).
    pub camera_height: f32,
    /// Radius of the cylinder that stands for a person, m (reference 0.4).
    pub person_radius: f32,
    /// Height of that cylinder, m (reference 1.7).
    pub person_height: f32,
    /// Skip pedestrians farther from the camera than the target (they cannot occlude it).
    /// The reference counts them (false).
    pub skip_behind_target: bool,
    /// Re-select the following point only every this many cycles (reference 3; 1 = always).
    pub reselect_every: u32,
    /// ... or when the robot is farther than this from the current point, m (reference 3.75).
    pub reselect_distance: f32,
    /// Target slower than this (m/s) and robot within [`Self::hold_distance`]: command zero.
    pub hold_speed: f32,
    /// See [`Self::hold_speed`], m (reference 1.5).
    pub hold_distance: f32,
    /// Enable switches of the five cost terms, the sampler's critics
    /// ([`crate::critic::SampleCritic`]; all on; a disabled one weighs zero).
    pub critics: SampleCritics,
}

impl Default for SampleConfig {
    fn default() -> Self {
        Self {
            candidates: NUM_CANDIDATES,
            r_min: 0.8,
            r_max: 3.0,
            w_occ: 10.0,
            w_prox: 1.0,
            w_dist: 10.0,
            w_trav: 1.0,
            w_stick: 0.5,
            d_max: 1.2,
            prox_eps: 1e-6,
            big_m: 1000.0,
            d_star: 1.5,
            v_assumed: 1.0,
            occlusion_step: OcclusionStep::Horizon,
            camera_follows_target: false,
            camera_height: 0.5,
            person_radius: 0.4,
            person_height: 1.7,
            skip_behind_target: false,
            reselect_every: 3,
            reselect_distance: 3.75,
            hold_speed: 0.05,
            hold_distance: 1.5,
            critics: SampleCritics::ALL_ON,
        }
    }
}

/// Prediction-aware MPPI (paper Sec. III-C).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MppiConfig {
    /// Rollouts per cycle K, ≤ [`MAX_SAMPLES`] (reference 500).
    pub samples: usize,
    /// Temperature λ (reference 1.0; default 10: the weighted average of the better
    /// rollouts rather than nearly the single best one, see the README; γ stays 1).
    pub lambda: f32,
    /// Weight γ of the MPPI control-cost term γ·Uᵀ Σ⁻¹ ε (Williams et al. use γ = λ; the
    /// reference's λ = γ = 1; the default, like Nav2, separates the two: γ 1, λ 10).
    pub gamma: f32,
    /// Standard deviation of the linear-velocity perturbation, m/s (reference √2).
    pub std_v: f32,
    /// Standard deviation of the angular-velocity perturbation, rad/s (reference √0.8).
    pub std_omega: f32,
    /// Goal-tracking weight (reference 1.0).
    pub w_goal: f32,
    /// Encroachment weight (reference 4.0).
    pub w_enc: f32,
    /// Control-effort weight (reference 0.1).
    pub w_u: f32,
    /// Safety margin d_safe around every predicted pedestrian, m (paper 1.2).
    pub d_safe: f32,
    /// Keep-clear radius around the (predicted) target itself, m; 0 disables it. Not in
    /// the paper: a real robot must never drive into the person it follows.
    pub target_clearance: f32,
    /// Weight of the target keep-clear term (same form as encroachment).
    pub w_target: f32,
    /// Radius of a second, steeper keep-out around every person, the target included
    /// (robot body + person + margin), m; 0 disables it (the paper has only the
    /// encroachment term).
    pub collision_radius: f32,
    /// Weight of that collision keep-out (same form as encroachment).
    pub w_collision: f32,
    /// Radius of the line-of-sight term, m: at every step, each pedestrian predicted
    /// between the rollout's position and the target's predicted position costs
    /// `w_sight·max(0, r² − d⊥²)`, d⊥ their distance from that sight line
    /// ([`crate::mppi::model::sight_cost`]); 0 disables it, the default. Not in the paper
    /// (its occlusion term chooses the following point only): on the tuning data it kept
    /// the target in view more often but cost contacts the robot was at fault for
    /// (docs/benchmark.md), so a deployment measures before switching it on.
    pub sight_radius: f32,
    /// Weight of that line-of-sight term.
    pub w_sight: f32,
    /// Distance from the pose's origin forward to the centre of the robot's footprint, m:
    /// keep-out distances are measured from there (0 = the origin, as in the paper).
    pub body_offset: f32,
    /// Keep the rollouts clear of the local map's occupied cells (default true). Not in the
    /// paper, whose MPPI avoids people only: off, the map only filters candidate points.
    pub map_keepout: bool,
    /// Clearance r from the footprint centre to an occupied cell, m (default 0.5: the Scout
    /// Mini's half-diagonal 0.42 m plus a margin; distances are exact to within a cell's
    /// diagonal); 0 disables the map term.
    pub map_clearance: f32,
    /// Weight of the map keep-out `w_map·max(0, r² − d²)` per step (same form as
    /// encroachment; default 1000, as the collision keep-out).
    pub w_map: f32,
    /// Time constant τ of the keep-outs' weight along the horizon, s: the people's (and the
    /// target's) keep-outs at step k weigh exp(−k·dt/τ) of their weight, predictions further
    /// ahead counting less (`model::keepout_decay_ratio`); 0 = every step alike, as the
    /// paper, and the default: 0.5 s gained TSR with exact observations but cost at-fault
    /// contacts with the noisy detector, and lets the plan into the collision radius of
    /// people standing still, whose prediction is no guess (docs/benchmark.md). The static
    /// map's keep-out does not decay.
    pub keepout_decay_s: f32,
    /// Rollouts of the `samples` drawn around fresh seeds each cycle, the restart group
    /// (`restart_seed`: by default two seeds steering round people, `model::detour_seed`;
    /// or `model::pursuit_seed`, straight toward the goals), in whole chunks of
    /// 8 samples (rounded up), at most half of `samples`' chunks (more are not used; ≤
    /// `MAX_SAMPLES / 2`); the others are drawn around the warm start. Not in the paper (0 = its MPPI):
    /// a warm start alone keeps the side it once chose round a person, so noisy early
    /// predictions of someone coming toward the robot could send it the long way round
    /// (docs/benchmark.md).
    pub restart_samples: usize,
    /// The restart group's result replaces the warm start's when its optimal rollout costs
    /// at least this fraction less ([`crate::mppi::restart_wins`]), in [0, 1].
    pub restart_margin: f32,
    /// What the restart group is drawn around: `"pursuit"` (one seed straight toward the
    /// goals) or `"detour"` (two seeds that steer round people, one passing on each side).
    pub restart_seed: RestartSeed,
    /// Seed of the deterministic noise generator.
    pub seed: u64,
    /// Enable switches of the stage costs, MPPI's critics ([`crate::critic::MppiCritic`];
    /// all on; a disabled one weighs zero; the map keep-out's switch is
    /// [`Self::map_keepout`]).
    pub critics: MppiCritics,
}

impl Default for MppiConfig {
    fn default() -> Self {
        Self {
            samples: 500,
            lambda: 10.0,
            gamma: 1.0,
            std_v: core::f32::consts::SQRT_2,
            std_omega: 0.894_427_2,
            w_goal: 1.0,
            w_enc: 70.0,
            w_u: 0.1,
            d_safe: 0.9,
            target_clearance: 1.0,
            w_target: 50.0,
            collision_radius: 0.8,
            w_collision: 1000.0,
            sight_radius: 0.0,
            w_sight: 5.0,
            body_offset: 0.0,
            map_keepout: true,
            map_clearance: 0.5,
            w_map: 1000.0,
            keepout_decay_s: 0.0,
            restart_samples: 16,
            restart_margin: 0.7,
            restart_seed: RestartSeed::Detour,
            seed: 0x5eed_ada9,
            critics: MppiCritics::ALL_ON,
        }
    }
}

/// Velocity limits of the base, applied to every rollout and to the output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Lowest linear velocity, m/s (reference 0; default −0.2: backing away from a target
    /// that stops, slowly: on the tuning seeds −0.2 beat −0.5, −0.3, −0.1 and 0).
    pub v_min: f32,
    /// Highest linear velocity, m/s (reference 2).
    pub v_max: f32,
    /// Lowest angular velocity, rad/s (reference −π/2).
    pub omega_min: f32,
    /// Highest angular velocity, rad/s (reference π/2).
    pub omega_max: f32,
    /// Linear acceleration bound of the base, m/s², modelled in the rollouts and applied
    /// to the output; 0 = unbounded (the paper's MPPI has no acceleration model).
    pub accel_v: f32,
    /// Angular acceleration bound, rad/s²; 0 = unbounded.
    pub accel_omega: f32,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            v_min: -0.2,
            v_max: 2.0,
            omega_min: -core::f32::consts::FRAC_PI_2,
            omega_max: core::f32::consts::FRAC_PI_2,
            accel_v: 0.0,
            accel_omega: 0.0,
        }
    }
}

/// The ablation switches of the paper's Table II: one planner, configured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ablation {
    /// Adaptive sampling on; off = a fixed relative following point d* behind the target.
    pub adaptive_sampling: bool,
    /// Use predictions when scoring candidates; off = current positions held static.
    pub predict_in_sampling: bool,
    /// Use predictions in MPPI (goal trajectory and encroachment); off = static.
    pub predict_in_mppi: bool,
}

impl Default for Ablation {
    fn default() -> Self {
        Self {
            adaptive_sampling: true,
            predict_in_sampling: true,
            predict_in_mppi: true,
        }
    }
}

/// All planner parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Control / prediction step Δt (paper 0.1 s); [`Self::dt`] gives it in seconds.
    pub dt_ms: Millis,
    /// Prediction and MPPI horizon N = T in steps, ≤ [`MAX_HORIZON`] (reference 25).
    pub horizon: usize,
    /// How people's motion is predicted over the horizon.
    pub predict: PredictConfig,
    /// Partial observability: following an unseen target, search, unseen pedestrians.
    pub occlusion: OcclusionConfig,
    /// Candidate sampling and scoring.
    pub sample: SampleConfig,
    /// MPPI.
    pub mppi: MppiConfig,
    /// Velocity limits.
    pub limits: Limits,
    /// Ablation switches.
    pub ablation: Ablation,
    /// Speed-and-separation guard on the output ([`crate::guard`]).
    pub guard: crate::guard::GuardConfig,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            dt_ms: Millis::new(100),
            horizon: 25,
            predict: PredictConfig::default(),
            occlusion: OcclusionConfig::default(),
            sample: SampleConfig::default(),
            mppi: MppiConfig::default(),
            limits: Limits::default(),
            ablation: Ablation::default(),
            guard: crate::guard::GuardConfig::default(),
        }
    }
}

fn finite(field: &'static str, x: f32) -> Result<(), ConfigError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ConfigError {
            field,
            problem: Problem::NotFinite,
        })
    }
}

fn non_negative(field: &'static str, x: f32) -> Result<(), ConfigError> {
    finite(field, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError {
            field,
            problem: Problem::Negative,
        })
    }
}

fn positive(field: &'static str, x: f32) -> Result<(), ConfigError> {
    finite(field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(ConfigError {
            field,
            problem: Problem::NotPositive,
        })
    }
}

fn count(field: &'static str, n: usize, max: usize) -> Result<(), ConfigError> {
    if n == 0 {
        Err(ConfigError {
            field,
            problem: Problem::NotPositive,
        })
    } else if n > max {
        Err(ConfigError {
            field,
            problem: Problem::TooLarge,
        })
    } else {
        Ok(())
    }
}

/// `Ok` when `lo <= x <= hi` (NaN is never), else [`Problem::OutOfRange`] naming `field`.
pub(crate) fn within<T: PartialOrd>(
    field: &'static str,
    x: T,
    lo: T,
    hi: T,
) -> Result<(), ConfigError> {
    if lo <= x && x <= hi {
        Ok(())
    } else {
        Err(ConfigError::new(field, Problem::OutOfRange))
    }
}

/// `Ok` when `0 < x <= hi`, else the error naming `field`.
pub(crate) fn positive_upto(field: &'static str, x: f32, hi: f32) -> Result<(), ConfigError> {
    positive(field, x)?;
    within(field, x, 0.0, hi)
}

/// `Ok` when `0 <= x <= hi` (finite), else the error naming `field` ([`Problem::TooLarge`]
/// above `hi`).
pub(crate) fn non_negative_upto(field: &'static str, x: f32, hi: f32) -> Result<(), ConfigError> {
    non_negative(field, x)?;
    if x > hi {
        return Err(ConfigError::new(field, Problem::TooLarge));
    }
    Ok(())
}

/// `Ok` when `min <= d <= max` ms, else the error naming `field`.
pub(crate) fn duration(
    field: &'static str,
    d: Millis,
    min: u32,
    max: u32,
) -> Result<(), ConfigError> {
    if d.get() < min {
        Err(ConfigError {
            field,
            problem: Problem::NotPositive,
        })
    } else if d.get() > max {
        Err(ConfigError {
            field,
            problem: Problem::TooLarge,
        })
    } else {
        Ok(())
    }
}

fn ordered(field: &'static str, lo: f32, hi: f32) -> Result<(), ConfigError> {
    if lo < hi {
        Ok(())
    } else {
        Err(ConfigError {
            field,
            problem: Problem::NotBelowUpper,
        })
    }
}

impl PlannerConfig {
    /// The paper's / reference implementation's configuration: encroachment weight 4 with
    /// d_safe 1.2 m, no collision keep-out, forward-only, λ = γ = 1 (the defaults differ
    /// there; see the README). Only our keep-clear zone around the target (0.8 m, weight 4)
    /// is kept, since a real robot must never drive into the person it follows.
    pub fn paper() -> Self {
        let mut c = Self::default();
        c.mppi.lambda = 1.0;
        c.mppi.gamma = 1.0;
        c.mppi.w_enc = 4.0;
        c.mppi.d_safe = 1.2;
        c.mppi.collision_radius = 0.0;
        c.mppi.w_collision = 0.0;
        c.mppi.target_clearance = 0.8;
        c.mppi.w_target = 4.0;
        c.mppi.keepout_decay_s = 0.0;
        c.mppi.restart_samples = 0;
        c.limits.v_min = 0.0;
        c.guard.enabled = false;
        // The reference keeps every track ever seen and predicts it from its last
        // observation with the velocity the simulator gave with it (a lost target stays
        // frozen where it was last seen): reported velocities, no search, no growth, no
        // age limit, no extrapolation of the lag.
        c.predict.reported_velocity = true;
        c.predict.max_unseen_ms = Millis::from_secs(3600);
        c.predict.position_noise = 0.0;
        c.predict.auto_smooth = 0.0;
        c.predict.reported_velocity_check = 0.0;
        c.occlusion = OcclusionConfig {
            follow_prediction_ms: Millis::from_secs(3600),
            search_ms: Millis::ZERO,
            max_extrapolation_ms: Millis::ZERO,
            uncertainty_growth: 0.0,
            uncertainty_max: 0.0,
        };
        c
    }

    /// The control / prediction step Δt, seconds.
    pub fn dt(&self) -> f32 {
        self.dt_ms.as_secs_f32()
    }

    /// Checks every field; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        duration("planner.dt_ms", self.dt_ms, 1, 1000)?;
        count("planner.horizon", self.horizon, MAX_HORIZON)?;

        let p = &self.predict;
        count("planner.predict.history", p.history, HISTORY)?;
        if p.history < 2 {
            return Err(ConfigError {
                field: "planner.predict.history",
                problem: Problem::OutOfRange,
            });
        }
        duration(
            "planner.predict.max_unseen_ms",
            p.max_unseen_ms,
            1,
            3_600_000,
        )?;
        non_negative("planner.predict.still_speed", p.still_speed)?;
        non_negative_upto("planner.predict.position_noise", p.position_noise, 1.0)?;
        non_negative_upto("planner.predict.auto_smooth", p.auto_smooth, 1.0)?;
        non_negative_upto(
            "planner.predict.reported_velocity_check",
            p.reported_velocity_check,
            10.0,
        )?;
        non_negative("planner.predict.interaction", p.interaction)?;
        non_negative("planner.predict.interaction_range", p.interaction_range)?;
        if let VelocityEstimator::Kalman(k) = p.velocity {
            positive("planner.predict.velocity.kalman.accel_noise", k.accel_noise)?;
            positive(
                "planner.predict.velocity.kalman.position_noise",
                k.position_noise,
            )?;
            positive(
                "planner.predict.velocity.kalman.initial_speed",
                k.initial_speed,
            )?;
            positive("planner.predict.velocity.kalman.gate", k.gate)?;
        }

        let o = &self.occlusion;
        for (field, d) in [
            (
                "planner.occlusion.follow_prediction_ms",
                o.follow_prediction_ms,
            ),
            ("planner.occlusion.search_ms", o.search_ms),
            (
                "planner.occlusion.max_extrapolation_ms",
                o.max_extrapolation_ms,
            ),
        ] {
            duration(field, d, 0, 3_600_000)?;
        }
        for (field, x, max) in [
            (
                "planner.occlusion.uncertainty_growth",
                o.uncertainty_growth,
                10.0,
            ),
            ("planner.occlusion.uncertainty_max", o.uncertainty_max, 10.0),
        ] {
            non_negative(field, x)?;
            if x > max {
                return Err(ConfigError {
                    field,
                    problem: Problem::TooLarge,
                });
            }
        }

        let s = &self.sample;
        count("planner.sample.candidates", s.candidates, NUM_CANDIDATES)?;
        non_negative("planner.sample.r_min", s.r_min)?;
        positive("planner.sample.r_max", s.r_max)?;
        ordered("planner.sample.r_min", s.r_min, s.r_max)?;
        non_negative("planner.sample.w_occ", s.w_occ)?;
        non_negative("planner.sample.w_prox", s.w_prox)?;
        non_negative("planner.sample.w_dist", s.w_dist)?;
        non_negative("planner.sample.w_trav", s.w_trav)?;
        non_negative("planner.sample.w_stick", s.w_stick)?;
        positive("planner.sample.d_max", s.d_max)?;
        positive("planner.sample.prox_eps", s.prox_eps)?;
        ordered("planner.sample.prox_eps", s.prox_eps, s.d_max)?;
        positive("planner.sample.big_m", s.big_m)?;
        non_negative("planner.sample.d_star", s.d_star)?;
        positive("planner.sample.v_assumed", s.v_assumed)?;
        non_negative("planner.sample.camera_height", s.camera_height)?;
        positive("planner.sample.person_radius", s.person_radius)?;
        positive("planner.sample.person_height", s.person_height)?;
        if s.reselect_every == 0 {
            return Err(ConfigError {
                field: "planner.sample.reselect_every",
                problem: Problem::NotPositive,
            });
        }
        positive("planner.sample.reselect_distance", s.reselect_distance)?;
        non_negative("planner.sample.hold_speed", s.hold_speed)?;
        non_negative("planner.sample.hold_distance", s.hold_distance)?;

        let m = &self.mppi;
        count("planner.mppi.samples", m.samples, MAX_SAMPLES)?;
        positive("planner.mppi.lambda", m.lambda)?;
        non_negative("planner.mppi.gamma", m.gamma)?;
        positive("planner.mppi.std_v", m.std_v)?;
        positive("planner.mppi.std_omega", m.std_omega)?;
        non_negative("planner.mppi.w_goal", m.w_goal)?;
        non_negative("planner.mppi.w_enc", m.w_enc)?;
        non_negative("planner.mppi.w_u", m.w_u)?;
        non_negative("planner.mppi.d_safe", m.d_safe)?;
        non_negative("planner.mppi.target_clearance", m.target_clearance)?;
        non_negative("planner.mppi.w_target", m.w_target)?;
        non_negative("planner.mppi.collision_radius", m.collision_radius)?;
        non_negative("planner.mppi.w_collision", m.w_collision)?;
        non_negative_upto("planner.mppi.sight_radius", m.sight_radius, 5.0)?;
        non_negative("planner.mppi.w_sight", m.w_sight)?;
        finite("planner.mppi.body_offset", m.body_offset)?;
        if m.body_offset.abs() > 2.0 {
            return Err(ConfigError {
                field: "planner.mppi.body_offset",
                problem: Problem::OutOfRange,
            });
        }
        non_negative("planner.mppi.map_clearance", m.map_clearance)?;
        if m.map_clearance > 5.0 {
            return Err(ConfigError {
                field: "planner.mppi.map_clearance",
                problem: Problem::OutOfRange,
            });
        }
        non_negative("planner.mppi.w_map", m.w_map)?;
        non_negative_upto("planner.mppi.keepout_decay_s", m.keepout_decay_s, 100.0)?;
        within(
            "planner.mppi.restart_samples",
            m.restart_samples,
            0,
            MAX_SAMPLES / 2,
        )?;
        within("planner.mppi.restart_margin", m.restart_margin, 0.0, 1.0)?;

        let l = &self.limits;
        finite("planner.limits.v_min", l.v_min)?;
        finite("planner.limits.v_max", l.v_max)?;
        finite("planner.limits.omega_min", l.omega_min)?;
        finite("planner.limits.omega_max", l.omega_max)?;
        non_negative("planner.limits.accel_v", l.accel_v)?;
        non_negative("planner.limits.accel_omega", l.accel_omega)?;
        ordered("planner.limits.v_min", l.v_min, l.v_max)?;
        ordered("planner.limits.omega_min", l.omega_min, l.omega_max)?;
        if l.v_min > 0.0 {
            return Err(ConfigError {
                field: "planner.limits.v_min",
                problem: Problem::OutOfRange,
            });
        }
        let out_of_range = |field| {
            Err(ConfigError {
                field,
                problem: Problem::OutOfRange,
            })
        };
        if l.omega_min > 0.0 {
            return out_of_range("planner.limits.omega_min");
        }
        if l.omega_max < 0.0 {
            return out_of_range("planner.limits.omega_max");
        }
        // |ω|·dt must stay small for the rollout's series sin/cos (see math::small_sin_cos).
        if l.omega_max.abs() * self.dt() > 0.4 {
            return out_of_range("planner.limits.omega_max");
        }
        if l.omega_min.abs() * self.dt() > 0.4 {
            return out_of_range("planner.limits.omega_min");
        }
        if l.v_max.abs() > 10.0 {
            return out_of_range("planner.limits.v_max");
        }
        if l.v_min.abs() > 10.0 {
            return out_of_range("planner.limits.v_min");
        }
        self.guard.validate()?;
        // Under acceleration bounds the planner brakes at most at them, so the guard may not
        // assume faster braking than they allow (its stop would not be the robot's).
        let g = &self.guard;
        if g.enabled && l.accel_v > 0.0 && g.decel > l.accel_v {
            return out_of_range("planner.guard.decel");
        }
        if g.enabled && l.accel_omega > 0.0 && g.accel_omega > l.accel_omega {
            return out_of_range("planner.guard.accel_omega");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_guard_may_not_brake_faster_than_the_acceleration_bounds() {
        let mut c = PlannerConfig::default();
        // The deployed pairing: equal bounds.
        c.limits.accel_v = 1.0;
        c.limits.accel_omega = 2.0;
        c.validate().unwrap();
        let mut slow = c;
        slow.limits.accel_v = 0.5;
        assert_eq!(slow.validate().unwrap_err().field, "planner.guard.decel");
        let mut slow_turn = c;
        slow_turn.limits.accel_omega = 1.0;
        assert_eq!(
            slow_turn.validate().unwrap_err().field,
            "planner.guard.accel_omega"
        );
        // Without bounds, or with the guard off, no rule.
        let mut unbounded = slow;
        unbounded.limits.accel_v = 0.0;
        unbounded.validate().unwrap();
        let mut off = slow;
        off.guard.enabled = false;
        off.validate().unwrap();
    }

    #[test]
    fn defaults_are_valid_and_match_the_paper() {
        let c = PlannerConfig::default();
        c.validate().unwrap();
        assert_eq!(c.sample.candidates, 50);
        assert_eq!(
            (
                c.sample.w_occ,
                c.sample.w_prox,
                c.sample.w_dist,
                c.sample.w_trav,
                c.sample.w_stick
            ),
            (10.0, 1.0, 10.0, 1.0, 0.5)
        );
        assert_eq!(c.sample.d_max, 1.2);
        assert_eq!(c.sample.big_m, 1000.0);
        assert_eq!(c.sample.d_star, 1.5);
        let p = PlannerConfig::paper();
        p.validate().unwrap();
        assert_eq!(
            (p.mppi.d_safe, p.mppi.w_enc, p.mppi.lambda),
            (1.2, 4.0, 1.0)
        );
        assert_eq!(p.mppi.collision_radius, 0.0);
        assert_eq!(c.dt(), 0.1);
    }

    fn err(f: impl FnOnce(&mut PlannerConfig)) -> ConfigError {
        let mut c = PlannerConfig::default();
        f(&mut c);
        c.validate().unwrap_err()
    }

    #[test]
    fn each_bad_value_names_its_field() {
        assert_eq!(err(|c| c.sample.w_occ = -1.0).field, "planner.sample.w_occ");
        assert_eq!(err(|c| c.sample.w_occ = -1.0).problem, Problem::Negative);
        assert_eq!(err(|c| c.sample.r_min = 3.0).field, "planner.sample.r_min");
        assert_eq!(
            err(|c| c.sample.r_min = 3.0).problem,
            Problem::NotBelowUpper
        );
        assert_eq!(
            err(|c| c.limits.v_max = f32::INFINITY).problem,
            Problem::NotFinite
        );
        assert_eq!(
            err(|c| c.limits.v_max = f32::NAN).field,
            "planner.limits.v_max"
        );
        assert_eq!(
            err(|c| c.mppi.samples = MAX_SAMPLES + 1).problem,
            Problem::TooLarge
        );
        assert_eq!(err(|c| c.mppi.samples = 0).problem, Problem::NotPositive);
        assert_eq!(
            err(|c| c.horizon = MAX_HORIZON + 1).field,
            "planner.horizon"
        );
        assert_eq!(err(|c| c.dt_ms = Millis::ZERO).field, "planner.dt_ms");
        assert_eq!(
            err(|c| c.dt_ms = Millis::new(1001)).problem,
            Problem::TooLarge
        );
        assert_eq!(err(|c| c.mppi.lambda = 0.0).field, "planner.mppi.lambda");
        assert_eq!(
            err(|c| c.predict.history = 1).field,
            "planner.predict.history"
        );
        assert_eq!(
            err(|c| c.sample.reselect_every = 0).field,
            "planner.sample.reselect_every"
        );
        assert_eq!(
            err(|c| c.limits.omega_max = 5.0).field,
            "planner.limits.omega_max"
        );
        // Each limit check names the field that broke it.
        assert_eq!(
            err(|c| c.limits.omega_max = -0.1).field,
            "planner.limits.omega_max"
        );
        assert_eq!(
            err(|c| c.limits.omega_min = -5.0).field,
            "planner.limits.omega_min"
        );
        assert_eq!(
            err(|c| c.limits.v_min = -11.0).field,
            "planner.limits.v_min"
        );
        assert_eq!(err(|c| c.limits.v_max = 11.0).field, "planner.limits.v_max");
        for bad in [f32::NAN, -0.1, 101.0, f32::INFINITY] {
            assert_eq!(
                err(|c| c.mppi.keepout_decay_s = bad).field,
                "planner.mppi.keepout_decay_s"
            );
        }
        for bad in [f32::NAN, -0.1, 1.1] {
            assert_eq!(
                err(|c| c.mppi.restart_margin = bad).field,
                "planner.mppi.restart_margin"
            );
        }
        assert_eq!(
            err(|c| c.mppi.restart_samples = MAX_SAMPLES / 2 + 1).field,
            "planner.mppi.restart_samples"
        );
        assert_eq!(
            err(|c| c.mppi.map_clearance = f32::NAN).field,
            "planner.mppi.map_clearance"
        );
        assert_eq!(
            err(|c| c.mppi.map_clearance = 6.0).problem,
            Problem::OutOfRange
        );
        assert_eq!(err(|c| c.mppi.w_map = -1.0).field, "planner.mppi.w_map");
        assert_eq!(
            err(|c| c.mppi.w_map = f32::INFINITY).problem,
            Problem::NotFinite
        );
        assert_eq!(
            err(|c| c.occlusion.search_ms = Millis::from_secs(3601)).field,
            "planner.occlusion.search_ms"
        );
        assert_eq!(
            err(|c| c.occlusion.uncertainty_growth = f32::NAN).problem,
            Problem::NotFinite
        );
        assert_eq!(
            err(|c| c.occlusion.uncertainty_max = 11.0).problem,
            Problem::TooLarge
        );
        assert_eq!(
            err(|c| c.predict.position_noise = 1.5).problem,
            Problem::TooLarge
        );
        assert_eq!(
            err(|c| c.predict.position_noise = -0.1).problem,
            Problem::Negative
        );
        assert_eq!(
            err(|c| c.predict.position_noise = f32::INFINITY).problem,
            Problem::NotFinite
        );
        assert_eq!(
            err(|c| c.predict.auto_smooth = 2.0).problem,
            Problem::TooLarge
        );
        assert_eq!(
            err(|c| c.predict.auto_smooth = -0.01).problem,
            Problem::Negative
        );
        assert_eq!(
            err(|c| c.predict.auto_smooth = f32::NAN).problem,
            Problem::NotFinite
        );
        let mut fast = PlannerConfig::default();
        fast.limits.omega_max = core::f32::consts::PI;
        fast.limits.omega_min = -core::f32::consts::PI;
        fast.validate().unwrap();
    }

    #[cfg(feature = "std")]
    #[test]
    fn error_message_names_the_field() {
        let e = err(|c| c.sample.w_dist = -2.0);
        assert_eq!(
            std::format!("{e}"),
            "configuration field `planner.sample.w_dist` must not be negative (valid: [0, ∞))"
        );
    }
}
