#[path = "../tests/common/mod.rs"]
mod common;
use adap_rpf::{Planner, PlannerConfig};

fn run(cfg: PlannerConfig, seed: u64, n: usize) -> (usize, usize, f32) {
    let mut p = Box::new(Planner::new(cfg).unwrap());
    let mut crowd = common::Crowd::new(n, seed);
    let (mut in_band, mut contacts, mut min_clear) = (0, 0, f32::MAX);
    for _ in 0..600 {
        let out = p.update(&crowd.observation());
        crowd.advance(out.command);
        let r = crowd.robot;
        let d = ((crowd.target[0] - r.x).powi(2) + (crowd.target[1] - r.y).powi(2)).sqrt();
        if (0.45..=3.0).contains(&d) {
            in_band += 1;
        }
        for (q, _) in &crowd.peds {
            let c = ((q[0] - r.x).powi(2) + (q[1] - r.y).powi(2)).sqrt();
            min_clear = min_clear.min(c);
            if c < 0.75 {
                contacts += 1;
            }
        }
    }
    (in_band, contacts, min_clear)
}

fn main() {
    let args: Vec<f32> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let mut cfg = PlannerConfig::default();
    if args.len() >= 6 {
        cfg.mppi.samples = args[0] as usize;
        cfg.mppi.std_v = args[1];
        cfg.mppi.std_omega = args[2];
        cfg.mppi.lambda = args[3];
        cfg.mppi.w_enc = args[4];
        cfg.limits.v_min = args[5];
    }
    let (mut b, mut c) = (0, 0);
    for seed in 0..10 {
        let (ib, ct, mc) = run(cfg, seed, 15);
        b += ib;
        c += ct;
        print!("[{ib} {ct} {mc:.2}] ");
    }
    println!("\nTOTAL in_band {b}/6000 contacts {c}");
}
