//! The `follow-bench` command line.
use follow_bench::episode::{run, Options};
use follow_bench::methods::Method;
use follow_bench::scenario::{generate, Kind};
use follow_bench::sim::VisibilityRule;

fn main() {
    let cfg = adap_rpf::PlannerConfig::default();
    for k in Kind::ALL {
        for h in [5, 30] {
            let sc = generate(k, h, 1, 1);
            let t = std::time::Instant::now();
            let o = run(
                &sc,
                Method::AdapRpf,
                &cfg,
                &Options {
                    rule: VisibilityRule::Raster,
                    trace: false,
                    max_steps: None,
                },
            )
            .unwrap();
            println!(
                "{:?} {} {:?} {:.2}s",
                k,
                h,
                o.metrics,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
