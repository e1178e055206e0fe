//! # follow-bench
//!
//! A re-implementation of the Follow-Bench dynamic-crowd benchmark (Ye et al., arXiv
//! 2509.10796) that runs the project's real `adap_rpf` planner: the world simulator
//! ([`sim`], [`orca`]), the benchmark's scenario files and a seeded generator ([`scenario`]),
//! the compared methods ([`methods`]), what the planner is told ([`observe`]), episodes and
//! the six metrics ([`episode`]), the sweep and its reports ([`sweep`], [`report`]) and an
//! SVG episode renderer ([`render`]); and a second benchmark replaying recorded pedestrian
//! scenes ([`crowd`], [`crowds`], [`crowd_bench`], [`crowd_predict`], [`crowd_cli`]), with generated scenes of that kind to tune on
//! ([`synth_crowd`]).
#![deny(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod crowd;
pub mod crowd_bench;
pub mod crowd_cli;
pub mod crowd_predict;
pub mod crowds;
pub mod episode;
pub mod geom;
pub mod methods;
pub mod observe;
pub mod orca;
pub mod render;
pub mod report;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod synth_crowd;
