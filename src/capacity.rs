//! Compile-time capacities of every fixed-size buffer in the planner.
//!
//! The work of one planning cycle is bounded by these numbers, whatever the input. The
//! configuration chooses how much of each capacity is used (for example 500 MPPI samples of
//! [`MAX_SAMPLES`]); it can never ask for more. `memory-budget.md` lists the resulting sizes.

/// Most people (the target included) the track table holds. Follow-Bench's densest scenario
/// has 30 pedestrians plus the target.
pub const MAX_PEOPLE: usize = 32;
/// Observations kept per track (the reference implementation keeps 8 at 10 Hz).
pub const HISTORY: usize = 8;
/// Most prediction / MPPI steps (the reference uses 25; the benchmark's worst case 30).
pub const MAX_HORIZON: usize = 30;
/// Most MPPI rollouts per cycle.
pub const MAX_SAMPLES: usize = 2048;
/// Candidate following points per cycle (the paper samples 50).
pub const NUM_CANDIDATES: usize = 50;
/// Width and height, in cells, of the optional local occupancy grid.
pub const MAP_SIDE: usize = 64;
/// Bytes of the local occupancy grid's bitmap (one bit a cell).
pub const MAP_BYTES: usize = MAP_SIDE * MAP_SIDE / 8;
/// Most keep-out regions MPPI evaluates: per person an encroachment zone and a collision
/// zone, plus the target's.
pub const MAX_KEEPOUTS: usize = 2 * MAX_PEOPLE + 2;
/// Gaussian values in the MPPI noise bank (plus [`MAX_SAMPLES`] for wrap-free windows).
pub const NOISE_BANK: usize = 16384;
