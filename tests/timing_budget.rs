//! Timing budget of the planning cycle at worst-case load (30 pedestrians + the target,
//! 2048 samples, 30 steps). The bound asserted is generous (the 10 Hz period, 100 ms, for
//! the median and the maximum), so that it never flakes on a loaded machine; the real
//! figures are printed, and `cargo bench --bench planner` measures them properly.

mod common;

use adap_rpf::capacity::{MAX_HORIZON, MAX_SAMPLES};
use adap_rpf::{Planner, PlannerConfig};
use std::time::Instant;

#[test]
fn worst_case_cycle_fits_the_control_period() {
    let mut cfg = PlannerConfig::default();
    cfg.mppi.samples = MAX_SAMPLES;
    cfg.horizon = MAX_HORIZON;
    let mut planner = Box::new(Planner::new(cfg).unwrap());
    let mut crowd = common::Crowd::new(30, 9);
    let cycles = if cfg!(debug_assertions) { 20 } else { 300 };
    let mut times = Vec::with_capacity(cycles);
    for _ in 0..cycles {
        let t0 = Instant::now();
        let out = planner.update(&crowd.observation());
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        crowd.advance(out.command);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[times.len() / 2];
    let max = times[times.len() - 1];
    println!(
        "TIMING planner cycles={cycles} median_ms={median:.3} max_ms={max:.3} (debug={})",
        cfg!(debug_assertions)
    );
    // Debug builds are ~90x slower; the budget applies to the release build.
    let budget_ms = if cfg!(debug_assertions) {
        10_000.0
    } else {
        100.0
    };
    assert!(median < budget_ms, "median {median} ms");
    assert!(max < budget_ms, "max {max} ms");
}
