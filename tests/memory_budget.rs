//! Keeps `memory-budget.md` true: every row's byte count must equal `core::mem::size_of`
//! of the buffer it names, the total must equal `size_of::<Planner>()`, and the planning
//! cycle must run within the stack the file states.

use adap_rpf::capacity::*;
use adap_rpf::mppi::kernel::{Scratch, CHUNKS, LANES};
use adap_rpf::mppi::map::{MapField, TABLE_LEN};
use adap_rpf::mppi::noise::BANK_LEN;
use adap_rpf::mppi::Mppi;
use adap_rpf::predict::{Predictions, Track, TrackTable};
use adap_rpf::sample::{Candidate, Sampler};
use adap_rpf::{
    Diagnostics, Instant, LocalMap, Observation, PersonObs, Planner, PlannerConfig, Pose2, Vec2,
};
use std::mem::size_of;

/// (row name in the file, element count, bytes by size_of).
fn expected() -> Vec<(&'static str, usize, usize)> {
    vec![
        ("track table", MAX_PEOPLE, size_of::<TrackTable>()),
        ("track history", HISTORY, size_of::<Track>()),
        (
            "predictions",
            MAX_PEOPLE * (MAX_HORIZON + 1),
            size_of::<Predictions>(),
        ),
        (
            "frozen predictions",
            MAX_PEOPLE * (MAX_HORIZON + 1),
            size_of::<Predictions>(),
        ),
        (
            "candidates",
            NUM_CANDIDATES,
            size_of::<[Candidate; NUM_CANDIDATES]>(),
        ),
        ("sampler", NUM_CANDIDATES, size_of::<Sampler>()),
        ("noise bank", BANK_LEN, size_of::<[f32; BANK_LEN]>()),
        ("rollout scratch", 8 * CHUNKS * LANES, size_of::<Scratch>()),
        (
            "nominal controls",
            2 * MAX_HORIZON,
            size_of::<[f32; 2 * MAX_HORIZON]>(),
        ),
        (
            "optimal rollout",
            MAX_HORIZON + 1,
            size_of::<[Pose2; MAX_HORIZON + 1]>(),
        ),
        ("map penalty", TABLE_LEN, size_of::<MapField>()),
        (
            "mppi",
            BANK_LEN + 8 * MAX_SAMPLES + TABLE_LEN,
            size_of::<Mppi>(),
        ),
        (
            "goal trajectory",
            MAX_HORIZON,
            size_of::<[Vec2; MAX_HORIZON]>(),
        ),
        ("diagnostics", 1, size_of::<Diagnostics>()),
        ("planner total", 1, size_of::<Planner>()),
    ]
}

fn budget() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/memory-budget.md"))
        .expect("memory-budget.md")
}

/// Rows `| name | type | elements | bytes |` of the file.
fn rows(text: &str) -> Vec<(String, usize, usize)> {
    text.lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            if cells.len() < 6 {
                return None;
            }
            let n = cells[3].replace([',', '_'], "").parse().ok()?;
            let b = cells[4].replace([',', '_'], "").parse().ok()?;
            Some((cells[1].to_string(), n, b))
        })
        .collect()
}

#[test]
fn memory_budget_matches_size_of() {
    let file = rows(&budget());
    let mut problems = Vec::new();
    for (name, n, bytes) in expected() {
        match file.iter().find(|r| r.0 == name) {
            None => problems.push(format!(
                "row `{name}` missing (elements {n}, bytes {bytes})"
            )),
            Some(r) if r.1 != n || r.2 != bytes => problems.push(format!(
                "row `{name}`: file says {} elements / {} bytes, code has {n} / {bytes}",
                r.1, r.2
            )),
            _ => {}
        }
    }
    for r in &file {
        if !expected().iter().any(|e| e.0 == r.0) && !r.0.starts_with("firmware") {
            problems.push(format!(
                "row `{}` is in the file but not checked by this test",
                r.0
            ));
        }
    }
    assert!(
        problems.is_empty(),
        "memory-budget.md is out of date:\n{}",
        problems.join("\n")
    );
}

/// The stack the file states (`Stack for one cycle: N KiB`).
fn stated_stack() -> usize {
    let text = budget();
    let line = text
        .lines()
        .find(|l| l.contains("Stack for one cycle:"))
        .expect("stack line");
    let kib: usize = line
        .split(':')
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.trim_matches('*').parse().ok())
        .expect("a number of KiB");
    kib * 1024
}

#[test]
fn planning_cycle_fits_the_stated_stack() {
    let stack = stated_stack();
    // The planner itself lives on the heap (Box); only the cycle's frames use this stack.
    // MPPI's detour restart seeds on: they keep a restart group's plan on the stack.
    let mut cfg = PlannerConfig {
        horizon: MAX_HORIZON,
        ..PlannerConfig::default()
    };
    cfg.mppi.restart_seed = adap_rpf::config::RestartSeed::Detour;
    cfg.mppi.restart_samples = 32;
    let mut planner = Box::new(Planner::new(cfg).unwrap());
    let handle = std::thread::Builder::new()
        .stack_size(stack)
        .spawn(move || {
            let mut people = [PersonObs::new(0, 0.0, 0.0); MAX_PEOPLE];
            // A map with occupied cells near the robot: the map keep-out runs too.
            let mut map = LocalMap::empty(-3.2, -3.2, 0.1);
            for r in (0..MAP_SIDE).step_by(5) {
                map.set(40, r, true);
                map.set(r, 20, true);
            }
            for k in 0..50i64 {
                for (i, p) in people.iter_mut().enumerate() {
                    let t = 0.1 * k as f32;
                    *p = PersonObs::new(
                        i as u32,
                        2.0 + t + (i % 6) as f32,
                        (i / 6) as f32 - 2.5 + 0.1 * t,
                    );
                }
                let obs = Observation {
                    time: Instant::from_millis(k * 100),
                    robot: Pose2::new(0.1 * k as f32, 0.0, 0.0),
                    target_id: Some(0),
                    people: &people,
                    map: Some(&map),
                };
                planner.update(&obs);
            }
            planner.diagnostics().status
        })
        .unwrap();
    // A stack overflow aborts the whole test process: that is this test failing.
    let status = handle.join().unwrap();
    println!(
        "50 cycles at full capacity, with a map, ran in a {} KiB stack; last status {status:?}",
        stack / 1024
    );
}
