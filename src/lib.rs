//! # adap-rpf
//!
//! The Adap-RPF person-following planner (Ye et al., "Adap-RPF: Adaptive Trajectory Sampling
//! for Robot Person Following in Dynamic Crowded Environments", arXiv 2510.11308) as an
//! allocation-free, statically sized library, plus the pieces the Scout Mini firmware needs.
//!
//! The pipeline, in the order one cycle runs it (each stage owns its storage, sized by
//! [`capacity`]; the caller owns the stages, inside one [`Planner`]):
//!
//! 1. [`predict`]: the track table (a `heapless` history per person) and each person's
//!    constant-velocity future, optionally corrected for interactions (paper Sec. III-A);
//! 2. [`sample`]: Sobol candidates in the rear semi-annulus, their five cost terms, the
//!    selected following point and the person-following goal trajectory (Sec. III-B);
//! 3. [`mppi`]: prediction-aware MPPI over a differential-drive model, which turns the goal
//!    trajectory and everyone's keep-outs into a velocity command (Sec. III-C);
//! 4. [`planner`]: the three stages as one call per cycle: time and an [`Observation`] in,
//!    [`Command`] + [`Status`] + [`Diagnostics`] out;
//! 5. [`drive`]: where the command goes: the Scout Mini CAN protocol, the driver's
//!    control-mode state machine and wheel odometry (fed back through
//!    [`Planner::set_measured_velocity`]).
//!
//! Around the pipeline, the firmware: [`watchdog`] (faults, reactions and the latch between
//! the planner's command and the robot), [`wire`] (authenticated UDP messages in and
//! telemetry out) and [`control`] (the scheduler, the release rule and the loop over
//! transports). Every cost term of stages 2 and 3 is a named [`critic`] with its weight and
//! enable switch; [`config`] holds every parameter and [`params`] their table; [`types`] the
//! plain data that flows between the stages.
//!
//! Everything outside `io/` and the binary is `#![no_std]` without `alloc`: time is an
//! argument, capacities are constants ([`capacity`]) and a full buffer is a counted outcome.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
// `!(x > y)` is deliberate: it is true for NaN, which must take the safe branch. Index loops
// over several parallel arrays read better than zipped iterators in the numeric kernels.
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    clippy::needless_range_loop,
    clippy::too_many_arguments
)]

pub mod capacity;
pub mod config;
pub mod control;
pub mod critic;
pub mod drive;
pub mod guard;
#[cfg(feature = "std")]
pub mod io;
pub mod math;
pub mod mppi;
pub mod params;
pub mod planner;
pub mod predict;
pub mod sample;
pub mod types;
pub mod watchdog;
pub mod wire;

pub use config::{ConfigError, PlannerConfig};
pub use planner::{Diagnostics, Output, Planner, Status};
pub use types::{Command, Instant, LocalMap, Millis, Observation, People, PersonObs, Pose2, Vec2};
