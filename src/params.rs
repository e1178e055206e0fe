//! The parameter table: every key of the configuration file once, with its unit, the paper's
//! or reference implementation's value, its valid range and a one-line description (after
//! PX4's module parameter metadata).
//!
//! Defaults are not repeated here: the `Default` impls of the configuration structs are their
//! only source, and the std side (`io::config`) reads them from the serialised default
//! configuration when it prints the table (`adap-rpf --print-params`, the README's
//! "Parameters" table). `tests/params_table.rs` checks that every key has exactly one row,
//! that each range agrees with the validation and that the README and
//! `deploy/adap-rpf.toml` agree with the table.
//!
//! Adding a parameter is adding one [`p`] line in its section, in the order of the struct.

use crate::capacity::{HISTORY, MAX_HORIZON, MAX_SAMPLES, NUM_CANDIDATES};

/// One end of a numeric range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// No bound on this side (∞, or the type's limit).
    Unbounded,
    /// The value itself is allowed.
    Incl(f64),
    /// Values up to, not including, this one.
    Excl(f64),
    /// Another parameter's value (TOML path), included.
    Key(&'static str),
    /// Another parameter's value (TOML path), excluded.
    KeyExcl(&'static str),
}

/// The values a parameter may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Every value of its type (booleans, seeds, counters without a limit).
    Any,
    /// A number between two ends.
    Between(Bound, Bound),
    /// One of these words.
    OneOf(&'static [&'static str]),
    /// A constraint that two ends do not express (said in words, checked by the validation).
    Rule(&'static str),
}

impl core::fmt::Display for Bound {
    /// A number as Rust prints it (`20`, `0.5`), ∞ as `∞`, another parameter by its path.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Bound::Unbounded => f.write_str("∞"),
            Bound::Incl(x) | Bound::Excl(x) => write!(f, "{x}"),
            Bound::Key(k) | Bound::KeyExcl(k) => f.write_str(k),
        }
    }
}

impl Bound {
    fn included(self) -> bool {
        matches!(self, Bound::Incl(_) | Bound::Key(_))
    }
}

impl core::fmt::Display for Range {
    /// `[0, 3600]`, `(0, ∞)`, `a, b, c`, or the rule's words.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Range::Any => f.write_str("any"),
            Range::Between(lo, hi) => {
                let open = if lo.included() { '[' } else { '(' };
                let close = if hi.included() { ']' } else { ')' };
                if lo == Bound::Unbounded {
                    write!(f, "{open}−∞, {hi}{close}")
                } else {
                    write!(f, "{open}{lo}, {hi}{close}")
                }
            }
            Range::OneOf(words) => {
                for (i, w) in words.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    f.write_str(w)?;
                }
                Ok(())
            }
            Range::Rule(text) => f.write_str(text),
        }
    }
}

/// One configuration parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// TOML path, e.g. `planner.sample.w_occ`.
    pub name: &'static str,
    /// Unit ("" for a number without one, a switch or a word).
    pub unit: &'static str,
    /// The value the Adap-RPF paper ("paper …") or its reference implementation ("ref. …")
    /// gives, "—" where neither has the parameter.
    pub paper: &'static str,
    /// Valid values, as the validation (`io::config::FileConfig::validate`) accepts them.
    pub range: Range,
    /// What it does, one line.
    pub description: &'static str,
}

/// A table row (keeps each row on a line or two).
pub const fn p(
    name: &'static str,
    unit: &'static str,
    paper: &'static str,
    range: Range,
    description: &'static str,
) -> Param {
    Param {
        name,
        unit,
        paper,
        range,
        description,
    }
}

use Bound::{Excl, Incl, Key, KeyExcl, Unbounded};
use Range::{Any, Between, OneOf, Rule};

/// `[0, ∞)`.
const NON_NEG: Range = Between(Incl(0.0), Unbounded);
/// `(0, ∞)`.
const POS: Range = Between(Excl(0.0), Unbounded);
/// A switch.
const BOOL: Range = Any;

const fn upto(hi: usize) -> Range {
    Between(Incl(1.0), Incl(hi as f64))
}

const fn incl(lo: f64, hi: f64) -> Range {
    Between(Incl(lo), Incl(hi))
}

/// Every parameter of `io::config::FileConfig`, section by section in the order of the file.
#[rustfmt::skip]
pub const PARAMS: &[Param] = &[
    // [planner] (PlannerConfig, src/config.rs)
    p("planner.dt_ms", "ms", "paper 100", Rule("[1, 1000], = timing.plan_period_ms"),
        "control and prediction step"),
    p("planner.horizon", "steps", "ref. 25", upto(MAX_HORIZON),
        "prediction and MPPI horizon N = T (capacity 30)"),
    // [planner.predict]
    p("planner.predict.history", "", "ref. 8", Between(Incl(2.0), Incl(HISTORY as f64)),
        "observations used per track (capacity 8)"),
    p("planner.predict.velocity", "", "paper CVM", OneOf(&["end_points", "least_squares", "kalman"]),
        "velocity estimator of the constant-velocity model (kalman: `{ kalman = { accel_noise, position_noise, initial_speed, gate } }` sets its noise)"),
    p("planner.predict.max_unseen_ms", "ms", "ref. ∞ (every track kept)", incl(1.0, 3_600_000.0),
        "a track unseen this long is dropped (extrapolated until then)"),
    p("planner.predict.still_speed", "m/s", "—", NON_NEG,
        "slower than this counts as standing (the target's heading is kept)"),
    p("planner.predict.smooth_position", "", "—", BOOL,
        "start predictions from the history's least-squares fit (noisy detectors; off = paper)"),
    p("planner.predict.position_noise", "m", "— (0: exact)", incl(0.0, 1.0),
        "detection noise: a young track's end-point / least-squares velocity is shrunk toward standing (0 = off; kalman has its own)"),
    p("planner.predict.auto_smooth", "m", "— (0: off)", incl(0.0, 1.0),
        "detector noise above which predictions switch to the smoothing Kalman filter (noise estimated from the tracks: median residual of straight-line fits, a 2 s running mean, kept through cycles with under 3 tracks of 6+ observations; below it, or before the first estimate, `velocity` as set)"),
    p("planner.predict.reported_velocity", "", "ref. exact velocities", BOOL,
        "use the velocity reported with an observation (wire `velocity`) instead of the history's estimate"),
    p("planner.predict.reported_velocity_check", "m/s", "— (0: always used)", incl(0.0, 10.0),
        "reported velocities are ignored while they disagree with the tracks' own estimates by this much (median over tracks, 2 s running mean)"),
    p("planner.predict.interaction", "m/s²", "—", NON_NEG,
        "social-force push between people and from the robot in the predictions (0 = plain CVM)"),
    p("planner.predict.interaction_range", "m", "—", NON_NEG,
        "range of that push"),
    // [planner.occlusion] (not in the paper)
    p("planner.occlusion.follow_prediction_ms", "ms", "—", incl(0.0, 3_600_000.0),
        "an unseen target is followed along its prediction this long (below watchdog.target_missing_ms)"),
    p("planner.occlusion.search_ms", "ms", "—", incl(0.0, 3_600_000.0),
        "then searched for this long (status Searching), then dropped (0 = no search)"),
    p("planner.occlusion.max_extrapolation_ms", "ms", "—", incl(0.0, 3_600_000.0),
        "an unseen track is extrapolated at most this long, then held"),
    p("planner.occlusion.uncertainty_growth", "m/s", "—", incl(0.0, 10.0),
        "growth of an unseen pedestrian's encroachment radius (0 = fixed)"),
    p("planner.occlusion.uncertainty_max", "m", "—", incl(0.0, 10.0),
        "most that radius grows"),
    // [planner.sample]
    p("planner.sample.candidates", "", "paper 50", upto(NUM_CANDIDATES),
        "following-point candidates per cycle (capacity 50)"),
    p("planner.sample.r_min", "m", "ref. 0.8 (paper: personal zone)", Between(Incl(0.0), KeyExcl("planner.sample.r_max")),
        "inner radius of the rear semi-annulus"),
    p("planner.sample.r_max", "m", "ref. 3.0 (paper: social zone)", Between(KeyExcl("planner.sample.r_min"), Unbounded),
        "outer radius"),
    p("planner.sample.w_occ", "", "paper 10", NON_NEG, "occlusion weight (Eq. 4)"),
    p("planner.sample.w_prox", "", "paper 1", NON_NEG, "proximity weight"),
    p("planner.sample.w_dist", "", "paper 10", NON_NEG, "distance weight"),
    p("planner.sample.w_trav", "", "paper 1, ref. 0.5", NON_NEG, "travel weight"),
    p("planner.sample.w_stick", "", "paper 0.5, ref. 1", NON_NEG, "stickiness weight"),
    p("planner.sample.d_max", "m", "paper 1.2, ref. 2.5",
        Between(KeyExcl("planner.sample.prox_eps"), Unbounded), "proximity threshold d_max"),
    p("planner.sample.prox_eps", "m", "ref. 1e-6",
        Between(Excl(0.0), KeyExcl("planner.sample.d_max")), "proximity collision bound ε"),
    p("planner.sample.big_m", "", "paper 1000", POS,
        "penalty M, also the rejection threshold of a candidate's total cost"),
    p("planner.sample.d_star", "m", "paper 1.5", NON_NEG, "desired following distance d*"),
    p("planner.sample.v_assumed", "m/s", "ref. 1", POS,
        "speed assumed to reach a candidate (its arrival step)"),
    p("planner.sample.occlusion_step", "", "paper horizon, ref. arrival",
        OneOf(&["horizon", "arrival"]),
        "predicted step the occlusion cost looks at: t + N or the arrival step k_i"),
    p("planner.sample.camera_follows_target", "", "paper false", BOOL,
        "the occlusion camera stands where the following trajectory puts the robot at that step (the candidate moved on by the target's predicted displacement); false: at the candidate"),
    p("planner.sample.camera_height", "m", "ref. 0.5", NON_NEG,
        "height of the virtual panoramic camera"),
    p("planner.sample.person_radius", "m", "ref. 0.4", POS,
        "radius of the cylinder that stands for a person"),
    p("planner.sample.person_height", "m", "ref. 1.7", POS, "height of that cylinder"),
    p("planner.sample.skip_behind_target", "", "ref. false", BOOL,
        "ignore people farther from the camera than the target when scoring occlusion"),
    p("planner.sample.reselect_every", "cycles", "ref. 3", Between(Incl(1.0), Unbounded),
        "re-select the following point every this many cycles (1 = always)"),
    p("planner.sample.reselect_distance", "m", "ref. 3.75", POS,
        "... or when the robot is farther than this from it"),
    p("planner.sample.hold_speed", "m/s", "ref. 0.05", NON_NEG,
        "target slower than this and robot within hold_distance: command zero"),
    p("planner.sample.hold_distance", "m", "ref. 1.5", NON_NEG, "see hold_speed"),
    p("planner.sample.critics.occlusion", "", "paper true", BOOL, "occlusion critic (weight w_occ; off = weight 0)"),
    p("planner.sample.critics.proximity", "", "paper true", BOOL, "proximity critic (w_prox)"),
    p("planner.sample.critics.distance", "", "paper true", BOOL, "distance critic (w_dist)"),
    p("planner.sample.critics.travel", "", "paper true", BOOL, "travel critic (w_trav)"),
    p("planner.sample.critics.stickiness", "", "paper true", BOOL, "stickiness critic (w_stick)"),
    // [planner.mppi]
    p("planner.mppi.samples", "", "ref. 500", upto(MAX_SAMPLES),
        "rollouts per cycle K (capacity 2048)"),
    p("planner.mppi.lambda", "", "ref. 1", POS, "softmax temperature λ"),
    p("planner.mppi.gamma", "", "ref. 1", NON_NEG,
        "weight γ of the MPPI control-cost term (Williams et al.: γ = λ)"),
    p("planner.mppi.std_v", "m/s", "ref. √2", POS, "std of the linear-velocity perturbation"),
    p("planner.mppi.std_omega", "rad/s", "ref. √0.8", POS,
        "std of the angular-velocity perturbation"),
    p("planner.mppi.w_goal", "", "ref. 1", NON_NEG, "goal-tracking weight"),
    p("planner.mppi.w_enc", "", "ref. 4", NON_NEG,
        "encroachment weight (changed by the benchmark)"),
    p("planner.mppi.w_u", "", "ref. 0.1", NON_NEG, "control-effort weight"),
    p("planner.mppi.critics.goal", "", "paper true", BOOL, "goal-tracking critic (w_goal; off = weight 0)"),
    p("planner.mppi.critics.encroachment", "", "paper true", BOOL, "encroachment critic (w_enc)"),
    p("planner.mppi.critics.target_clearance", "", "—", BOOL, "target keep-clear critic (w_target)"),
    p("planner.mppi.critics.collision", "", "—", BOOL, "collision keep-out critic (w_collision)"),
    p("planner.mppi.critics.effort", "", "paper true", BOOL, "control-effort critic (w_u)"),
    p("planner.mppi.critics.sight", "", "—", BOOL, "line-of-sight critic (w_sight; active only with sight_radius > 0)"),
    p("planner.mppi.d_safe", "m", "paper 1.2", NON_NEG,
        "safety margin around every predicted pedestrian (changed by the benchmark)"),
    p("planner.mppi.target_clearance", "m", "—", NON_NEG,
        "keep-clear radius around the target itself, never driven into (0 = off)"),
    p("planner.mppi.w_target", "", "—", NON_NEG, "weight of the target keep-clear term"),
    p("planner.mppi.collision_radius", "m", "—", NON_NEG,
        "steep keep-out around every person, target included (0 = off)"),
    p("planner.mppi.w_collision", "", "—", NON_NEG, "weight of that keep-out"),
    p("planner.mppi.sight_radius", "m", "—", incl(0.0, 5.0),
        "line of sight to the target: people predicted between robot and target nearer the sight line than this cost (0 = off)"),
    p("planner.mppi.w_sight", "", "—", NON_NEG, "weight of that line-of-sight term"),
    p("planner.mppi.body_offset", "m", "—", incl(-2.0, 2.0),
        "pose origin to footprint centre, forward; keep-out distances are measured from there"),
    p("planner.mppi.map_keepout", "", "—", BOOL,
        "keep the rollouts clear of the local map's occupied cells (off: the map filters candidates only)"),
    p("planner.mppi.map_clearance", "m", "—", incl(0.0, 5.0),
        "clearance from the footprint centre to an occupied cell: Scout Mini half-diagonal 0.42 m + margin (0 = off)"),
    p("planner.mppi.w_map", "", "—", NON_NEG,
        "weight of the map keep-out w_map·max(0, r² − d²) per step"),
    p("planner.mppi.keepout_decay_s", "s", "ref. 0", incl(0.0, 100.0),
        "time constant of the people's keep-out weights along the horizon: step k weighs exp(−k·dt/τ) (0 = no decay, as the paper)"),
    p("planner.mppi.restart_samples", "", "ref. 0", incl(0.0, (MAX_SAMPLES / 2) as f64),
        "rollouts drawn each cycle around fresh seeds (restart_seed) instead of the warm start, in whole chunks of 8, at most half of `samples` (0 = off, as the paper)"),
    p("planner.mppi.restart_margin", "", "—", incl(0.0, 1.0),
        "the restart group's plan replaces the warm start's when it costs this fraction less"),
    p("planner.mppi.restart_seed", "", "—", OneOf(&["pursuit", "detour"]),
        "the restart group's seed: straight toward the goals, or two that steer round people (left, right)"),
    p("planner.mppi.seed", "", "—", Any, "seed of the noise generator (same inputs and seed: bit-identical output)"),
    // [planner.limits]
    p("planner.limits.v_min", "m/s", "ref. 0", Between(Incl(-10.0), Incl(0.0)),
        "lowest linear velocity of the plan"),
    p("planner.limits.v_max", "m/s", "ref. 2", Between(KeyExcl("planner.limits.v_min"), Incl(10.0)),
        "highest linear velocity of the plan"),
    p("planner.limits.omega_min", "rad/s", "ref. −π/2",
        Rule("[−400 / planner.dt_ms, 0], below omega_max"), "lowest angular velocity of the plan"),
    p("planner.limits.omega_max", "rad/s", "ref. π/2",
        Rule("[0, 400 / planner.dt_ms], above omega_min"), "highest angular velocity of the plan"),
    p("planner.limits.accel_v", "m/s²", "— (none)", NON_NEG,
        "linear acceleration bound modelled in the rollouts and applied to the output (0 = none)"),
    p("planner.limits.accel_omega", "rad/s²", "— (none)", NON_NEG,
        "angular acceleration bound (0 = none)"),
    // [planner.ablation] (the paper's Table II)
    p("planner.ablation.adaptive_sampling", "", "paper true", BOOL,
        "adaptive sampling; off = a fixed following point d* behind the target"),
    p("planner.ablation.predict_in_sampling", "", "paper true", BOOL,
        "use predictions when scoring candidates; off = current positions"),
    p("planner.ablation.predict_in_mppi", "", "paper true", BOOL,
        "use predictions in MPPI; off = current positions"),
    // [planner.guard] (not in the paper: speed-and-separation guard, src/guard.rs)
    p("planner.guard.enabled", "", "—", BOOL,
        "limit the command's speed so that the robot can stop before reaching anyone it moves toward"),
    p("planner.guard.decel", "m/s²", "—", Rule("(0, 100], ≤ planner.limits.accel_v when that is > 0"),
        "deceleration the base brakes at (Scout Mini: watchdog.accel_v)"),
    p("planner.guard.accel", "m/s²", "—", incl(0.0, 100.0),
        "fastest the base gains speed toward the command; the stop is modelled from its present velocity (0 = reaches the command at once)"),
    p("planner.guard.accel_omega", "rad/s²", "—", Rule("[0, 100], ≤ planner.limits.accel_omega when that is > 0"),
        "fastest the base's turn rate changes toward the command (0 = at once)"),
    p("planner.guard.reaction_ms", "ms", "—", incl(0.0, 10_000.0),
        "observation to braking: one control period"),
    p("planner.guard.sensing_ms", "ms", "—", incl(0.0, 10_000.0),
        "age of the people's positions when the command acts: each is moved on along its velocity this long"),
    p("planner.guard.margin", "m", "—", incl(0.0, 10.0),
        "clearance kept at standstill (detector noise σ)"),
    p("planner.guard.person_decel", "m/s²", "—", incl(0.0, 100.0),
        "hardest stop assumed of a person walking away (0 = they keep walking)"),
    p("planner.guard.person_radius", "m", "—", incl(0.0, 10.0),
        "radius of a person's disc"),
    p("planner.guard.half_length", "m", "—", incl(0.0, 10.0),
        "half the footprint's length about its centre (mppi.body_offset; Scout Mini 0.612 m)"),
    p("planner.guard.half_width", "m", "—", incl(0.0, 10.0),
        "half the footprint's width (Scout Mini 0.580 m)"),
    p("planner.guard.blind_radius", "m", "—", incl(0.0, 10.0),
        "someone seen closer than this to the sensor covers it: stop while it lasts (0 = never)"),
    p("planner.guard.blind_hold_ms", "ms", "—", incl(0.0, 10_000.0),
        "after a blind scan stay stopped this much longer once the sensor is clear (0 = move at once)"),
    p("planner.guard.sensor_offset", "m", "—", incl(-2.0, 2.0),
        "where the people sensor is, ahead of the pose origin"),
    p("planner.guard.unknown_speed", "m/s", "—", incl(0.0, 10.0),
        "speed assumed of someone with fewer than two observations and no reported velocity (velocity not measured), walking at the footprint centre until their next observation (0 = standing)"),
    p("planner.guard.noise_sigmas", "m/m", "—", incl(0.0, 10.0),
        "standstill clearance grows by this many times the detector noise estimated from the tracks (ISO/TS 15066 Z_d; 0 = off)"),
    // [drive] (DriveConfig, src/drive/control.rs)
    p("drive.v_min", "m/s", "—", incl(-3.0, 0.0), "most negative linear velocity sent"),
    p("drive.v_max", "m/s", "—", Between(Excl(0.0), Incl(3.0)), "largest linear velocity sent"),
    p("drive.omega_max", "rad/s", "—", Between(Excl(0.0), Incl(2.5)),
        "largest |angular velocity| sent"),
    p("drive.track_width", "m", "—", incl(0.1, 2.0),
        "distance between the left and right wheels, for odometry"),
    p("drive.enable_retry_ms", "ms", "—", incl(10.0, 1000.0),
        "re-send 0x421 = CAN mode at most this often while the robot is in standby"),
    p("drive.clear_errors_at_start", "", "—", BOOL,
        "send one 0x441 (clear all errors) at start-up, at most once per boot"),
    // [watchdog] (WatchdogConfig, src/watchdog.rs)
    p("watchdog.track_timeout_ms", "ms", "—", incl(20.0, 10_000.0),
        "no valid track frame this long: decelerate to standstill"),
    p("watchdog.target_missing_ms", "ms", "—", incl(0.0, 10_000.0),
        "target absent from the track frames this long: stop"),
    p("watchdog.feedback_timeout_ms", "ms", "—", incl(20.0, 450.0),
        "no 0x211 or no 0x221 this long: stop (the robot stops itself at 500)"),
    p("watchdog.no_feasible_ms", "ms", "—", incl(0.0, 10_000.0),
        "no feasible following point this long: stop"),
    p("watchdog.accel_v", "m/s²", "—", Between(Excl(0.0), Key("watchdog.stop_decel_v")),
        "linear acceleration limit (driving and deceleration)"),
    p("watchdog.accel_omega", "rad/s²", "—", Between(Excl(0.0), Key("watchdog.stop_decel_omega")),
        "angular acceleration limit"),
    p("watchdog.stop_decel_v", "m/s²", "—", Between(Key("watchdog.accel_v"), Incl(20.0)),
        "linear deceleration of a stop"),
    p("watchdog.stop_decel_omega", "rad/s²", "—", Between(Key("watchdog.accel_omega"), Incl(20.0)),
        "angular deceleration of a stop"),
    p("watchdog.overrun_limit", "cycles", "—", Between(Incl(1.0), Unbounded),
        "consecutive planner overruns after which the loop is unhealthy (no systemd kick)"),
    p("watchdog.resume_after_fault", "", "—", BOOL,
        "a latched stop ends by itself after resume_hold_ms (false: only an operator resume ends it)"),
    p("watchdog.resume_hold_ms", "ms", "—", incl(0.0, 60_000.0),
        "with resume_after_fault: how long no cause is active before motion resumes"),
    // [timing] (TimingConfig, src/control/schedule.rs)
    p("timing.io_period_ms", "ms", "—", incl(5.0, 100.0),
        "I/O tick period (a motion command every tick)"),
    p("timing.plan_period_ms", "ms", "—",
        Rule("a multiple of io_period_ms in [io_period_ms, 1000], = planner.dt_ms"),
        "longest time between planning cycles: without fresh tracks a fallback cycle starts one tick after it"),
    p("timing.min_plan_interval_ms", "ms", "—",
        Between(Key("timing.release_offset_ms"), Key("timing.plan_period_ms")),
        "shortest time between two cycles started by fresh tracks"),
    p("timing.release_offset_ms", "ms", "—", Between(Incl(1.0), Key("timing.min_plan_interval_ms")),
        "a cycle's command is released this long after it started (worst cycle plus a margin)"),
    // [wire] (io/config.rs)
    p("wire.listen", "", "—", Rule("an address like 0.0.0.0:47800"),
        "UDP address the track and map datagrams arrive at"),
    p("wire.allow", "", "—", Rule("1 to 8 IP addresses"), "source addresses datagrams are accepted from"),
    p("wire.key_file", "", "—", Rule("a file of mode 600 with 16 to 64 bytes as hex"),
        "the pre-shared key"),
    p("wire.max_age_ms", "ms", "—", incl(10.0, 10_000.0),
        "oldest accepted timestamp, behind our wall clock"),
    p("wire.max_future_ms", "ms", "—", incl(0.0, 10_000.0),
        "furthest accepted timestamp, ahead of our wall clock"),
    p("wire.min_confidence", "", "—", incl(0.0, 1.0), "tracks with a lower confidence are ignored"),
    p("wire.map_timeout_ms", "ms", "—", incl(0.0, 60_000.0), "a local map older than this is not used"),
    p("wire.max_datagrams_per_tick", "", "—", incl(1.0, 256.0), "most datagrams read per I/O period (the tick and the arrival wake-ups)"),
    p("wire.replay_state_file", "", "—", Any,
        "file keeping the accepted sequence numbers' high-water marks across restarts (\"\" = memory only)"),
    p("wire.max_seq_jump", "", "—", incl(0.0, (1u64 << 48) as f64),
        "most a sequence number may run ahead of the last beyond the µs its timestamp advanced"),
    p("wire.mark_margin", "", "—", incl(1.0, 1_000_000.0),
        "the stored high-water mark is written this far ahead (one write per this many datagrams)"),
    // [can]
    p("can.iface", "", "—", Rule("1 to 15 characters"), "SocketCAN interface"),
    p("can.reopen_ms", "ms", "—", incl(10.0, 60_000.0),
        "a missing or downed interface is reopened at most this often"),
    p("can.max_frames_per_tick", "", "—", incl(1.0, 1024.0), "most frames read per I/O tick"),
    // [telemetry]
    p("telemetry.address", "", "—", Rule("\"\" (off) or an address like 127.0.0.1:47801"),
        "UDP address telemetry is sent to once per planning cycle"),
    // [rt] (with --rt)
    p("rt.priority", "", "—", incl(1.0, 99.0),
        "SCHED_FIFO priority of the I/O thread (the planner thread gets one less)"),
    p("rt.io_cpu", "", "—", incl(-1.0, 1023.0), "CPU the I/O thread is pinned to (-1 = none)"),
    p("rt.planner_cpu", "", "—", incl(-1.0, 1023.0),
        "CPU the planner thread is pinned to (-1 = none)"),
    p("rt.lock_memory", "", "—", BOOL, "lock all memory (mlockall)"),
    // [log]
    p("log.level", "", "—", OneOf(&["off", "error", "warn", "info", "debug", "trace"]),
        "log level"),
    p("log.stats_every_ms", "ms", "—", Any, "a statistics line this often (0 = never)"),
];

/// The row of a parameter, by TOML path.
pub fn find(name: &str) -> Option<&'static Param> {
    PARAMS.iter().find(|p| p.name == name)
}
