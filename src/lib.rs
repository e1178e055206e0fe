//! # adap-rpf
//!
//! The Adap-RPF person-following planner (Ye et al., "Adap-RPF: Adaptive Trajectory Sampling
//! for Robot Person Following in Dynamic Crowded Environments", arXiv 2510.11308) as an
//! allocation-free, statically sized library, plus the pieces the Scout Mini firmware needs.
//!
//! The pipeline of one planning cycle is visible in the module tree:
//!
//! 1. [`predict`]: fixed-capacity track table and constant-velocity prediction (paper Sec. III-A);
//! 2. [`sample`]: Sobol candidates in the rear semi-annulus, the five cost terms, selection and
//!    the person-following goal trajectory (Sec. III-B);
//! 3. [`mppi`]: prediction-aware MPPI over a differential-drive model (Sec. III-C);
//! 4. [`planner`]: one call per cycle, time passed in, command + status + diagnostics out.
//!
//! Around it, the firmware: [`drive`] (the Scout Mini CAN protocol, driver and odometry),
//! [`watchdog`] (faults, reactions and the latch), [`wire`] (authenticated UDP messages) and
//! [`control`] (the scheduler, the release rule and the loop over transports).
//! Every cost term of steps 2 and 3 is a named [`critic`] with its weight and enable switch.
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
pub use types::{Command, Instant, LocalMap, Observation, PersonObs, Pose2, Vec2};
