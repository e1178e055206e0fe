//! Closed loop in memory: the firmware (real planner, watchdog, driver) drives a simulated
//! Scout Mini after a walking target; tracks are produced in the world frame from the
//! simulated robot's true pose, telemetry is collected and drawn. Asserts that the robot
//! follows. `ADAP_RPF_SVG=path` also writes the picture.

use adap_rpf::control::{Firmware, FirmwareParams, InlinePlanner, MemUdp, SimRobot};
use adap_rpf::wire::auth::AllowList;
use adap_rpf::wire::{Key, Packet, Sender, TelemetryMsg, TrackMsg, WireTrack, MAX_DATAGRAM};
use adap_rpf::{Instant, Planner, PlannerConfig, Pose2};

fn target_at(t: f32) -> (f32, f32) {
    // 8 s straight along +x at 0.8 m/s, then a left turn on a 3 m radius.
    if t < 8.0 {
        (1.5 + 0.8 * t, 0.0)
    } else {
        let a = 0.8 * (t - 8.0) / 3.0;
        (1.5 + 6.4 + 3.0 * a.sin(), 3.0 - 3.0 * a.cos())
    }
}

#[test]
fn the_robot_follows_a_walking_target() {
    let key = Key::new(&[0x11; 32]).unwrap();
    let mut allow = AllowList::new();
    allow.push("10.0.0.5".parse().unwrap()).unwrap();
    let params = FirmwareParams {
        telemetry: Some("10.0.0.9:47801".parse().unwrap()),
        ..Default::default()
    };
    let mut cfg = PlannerConfig::default();
    cfg.limits.v_max = 1.5;
    cfg.limits.omega_min = -1.0;
    cfg.limits.omega_max = 1.0;
    cfg.limits.accel_v = 1.0;
    cfg.limits.accel_omega = 2.0;
    if cfg!(debug_assertions) {
        cfg.mppi.samples = 200;
    }
    let mut fw = Firmware::new(params, key.clone(), allow, Instant::from_millis(0));
    let mut exec = InlinePlanner::new(Planner::new(cfg).unwrap(), 3_000);
    let mut robot = SimRobot::default();
    let mut udp = MemUdp::default();
    let mut sender = Sender::new(key.clone(), 1);
    let src = "10.0.0.5:9000".parse().unwrap();
    let wall0 = 1_800_000_000_000_000i64;
    let mut buf = [0u8; MAX_DATAGRAM];
    let mut pose = Pose2::default();
    let mut telemetry = Vec::new();
    let mut worst_gap: f32 = 0.0;
    let mut closest = f32::INFINITY;
    for k in 0..800i64 {
        let ms = k * 20;
        let t = ms as f32 * 1e-3;
        if k % 5 == 0 {
            let (tx, ty) = target_at(t);
            let mut m = TrackMsg::new(pose, Some(1));
            m.tracks.push(WireTrack::new(1, tx, ty)).unwrap();
            m.tracks.push(WireTrack::new(2, 5.0, 1.3)).unwrap();
            m.tracks.push(WireTrack::new(3, 9.0, -1.2)).unwrap();
            let n = sender
                .tracks(&m, wall0 + ms * 1000 - 2000, &mut buf)
                .unwrap();
            udp.inject(&buf[..n], src);
            if t > 5.0 {
                let d = ((tx - pose.x).powi(2) + (ty - pose.y).powi(2)).sqrt();
                worst_gap = worst_gap.max(d);
                closest = closest.min(d);
            }
        }
        fw.tick(
            Instant::from_millis(ms),
            wall0 + ms * 1000,
            &mut robot,
            &mut udp,
            &mut exec,
        )
        .unwrap();
        // The simulated robot obeyed this tick's command for 20 ms: integrate its true pose.
        let (v, w) = robot.velocity;
        let mid = pose.theta + 0.5 * w * 0.02;
        pose.x += v * 0.02 * mid.cos();
        pose.y += v * 0.02 * mid.sin();
        pose.theta += w * 0.02;
        while let Some((d, _)) = udp.outbox.pop_front() {
            let p = Packet::new_checked(&d[..]).unwrap();
            assert!(p.verify(&key));
            telemetry.push(TelemetryMsg::parse(p.body()).unwrap());
        }
    }
    assert_eq!(fw.gate().overruns(), 0);
    assert!(telemetry.len() >= 150);
    let following = telemetry.iter().filter(|m| m.status == 0).count();
    assert!(
        following > 100,
        "following in {following} of {} cycles",
        telemetry.len()
    );
    assert!(pose.x > 5.0, "the robot moved along: {pose:?}");
    assert!(
        worst_gap < 4.0,
        "the robot kept up: worst distance {worst_gap}"
    );
    assert!(
        closest > 0.5,
        "never ran into the target: closest {closest}"
    );
    let svg = track_sender::svg::render(&telemetry);
    assert!(svg.contains("<polyline"));
    if let Ok(path) = std::env::var("ADAP_RPF_SVG") {
        std::fs::write(path, svg).unwrap();
    }
}
