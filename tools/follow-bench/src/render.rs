//! SVG rendering of an episode: trails of everyone up to a frame, the robot's footprint, the
//! lidar scan, the candidates, the chosen point, the goal trajectory and the MPPI rollout.

use crate::episode::Frame;
use crate::geom::{footprint_corners, V2};
use crate::scenario::Scenario;
use crate::sim::PERSON_RADIUS;
use std::fmt::Write;

/// Pixels per metre.
const PX: f64 = 40.0;

struct View {
    x0: f64,
    y1: f64,
}

impl View {
    fn p(&self, v: V2) -> (f64, f64) {
        ((v.x - self.x0) * PX, (self.y1 - v.y) * PX)
    }
}

fn polyline(out: &mut String, v: &View, pts: &[V2], style: &str) {
    if pts.len() < 2 {
        return;
    }
    let fill = if style.contains("fill=") {
        ""
    } else {
        "fill=\"none\" "
    };
    let _ = write!(out, "<polyline {fill}{style} points=\"");
    for &q in pts {
        let (x, y) = v.p(q);
        let _ = write!(out, "{x:.1},{y:.1} ");
    }
    out.push_str("\"/>\n");
}

/// Draws frame `upto` (trails from the start) of an episode as a standalone SVG document.
pub fn svg(sc: &Scenario, frames: &[Frame], upto: usize, title: &str) -> String {
    let mut out = String::new();
    if frames.is_empty() {
        return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"/>\n".into();
    }
    let upto = upto.min(frames.len() - 1);
    let f = &frames[upto];
    // Crop: everything the robot and the target visited, plus 4 m.
    let mut lo = V2::new(f64::INFINITY, f64::INFINITY);
    let mut hi = V2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
    for fr in &frames[..=upto] {
        for q in [V2::new(fr.robot.0, fr.robot.1), fr.people[0]] {
            lo = V2::new(lo.x.min(q.x), lo.y.min(q.y));
            hi = V2::new(hi.x.max(q.x), hi.y.max(q.y));
        }
    }
    let m = 4.0;
    let (x0, x1) = ((lo.x - m).max(0.0), (hi.x + m).min(30.0));
    let (y0, y1) = ((lo.y - m).max(0.0), (hi.y + m).min(30.0));
    let v = View { x0, y1 };
    let (w, h) = ((x1 - x0) * PX, (y1 - y0) * PX + 40.0);
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 -40 {w:.0} {h:.0}\" font-family=\"sans-serif\" font-size=\"13\">"
    );
    let _ = writeln!(
        out,
        "<rect x=\"0\" y=\"-40\" width=\"{w:.0}\" height=\"{h:.0}\" fill=\"white\"/>"
    );
    // 1 m grid.
    let mut gx = x0.ceil();
    while gx <= x1 {
        let (px, _) = v.p(V2::new(gx, y0));
        let _ = writeln!(
            out,
            "<line x1=\"{px:.1}\" y1=\"0\" x2=\"{px:.1}\" y2=\"{:.1}\" stroke=\"#eee\"/>",
            (y1 - y0) * PX
        );
        gx += 1.0;
    }
    let mut gy = y0.ceil();
    while gy <= y1 {
        let (_, py) = v.p(V2::new(x0, gy));
        let _ = writeln!(
            out,
            "<line x1=\"0\" y1=\"{py:.1}\" x2=\"{:.1}\" y2=\"{py:.1}\" stroke=\"#eee\"/>",
            (x1 - x0) * PX
        );
        gy += 1.0;
    }
    // Lidar: rays to the end points.
    let rp = V2::new(f.robot.0, f.robot.1);
    let ends: Vec<V2> = f
        .scan
        .iter()
        .map(|&(a, r)| rp + V2::new((f.robot.2 + a).cos(), (f.robot.2 + a).sin()) * r)
        .collect();
    let mut scan_poly = ends.clone();
    scan_poly.push(ends[0]);
    polyline(
        &mut out,
        &v,
        &scan_poly,
        "stroke=\"#c9e3ff\" stroke-width=\"1\" fill=\"#eef6ff\"",
    );
    for &e in &ends {
        let (x, y) = v.p(e);
        let _ = writeln!(
            out,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"1.2\" fill=\"#7fb2e5\"/>"
        );
    }
    // Trails.
    let n = f.people.len();
    for i in (0..n).rev() {
        let trail: Vec<V2> = frames[..=upto].iter().map(|fr| fr.people[i]).collect();
        let style = if i == 0 {
            "stroke=\"#d62728\" stroke-width=\"2\""
        } else {
            "stroke=\"#999\" stroke-width=\"1\" stroke-dasharray=\"3,3\""
        };
        polyline(&mut out, &v, &trail, style);
    }
    let rtrail: Vec<V2> = frames[..=upto]
        .iter()
        .map(|fr| V2::new(fr.robot.0, fr.robot.1))
        .collect();
    polyline(
        &mut out,
        &v,
        &rtrail,
        "stroke=\"#1f77b4\" stroke-width=\"2\"",
    );
    // People now.
    for (i, &q) in f.people.iter().enumerate() {
        let (x, y) = v.p(q);
        let (fill, stroke) = if i == 0 {
            ("#d62728", "#7a0000")
        } else {
            ("#bbbbbb", "#555")
        };
        let _ = writeln!(
            out,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{:.1}\" fill=\"{fill}\" fill-opacity=\"0.8\" stroke=\"{stroke}\"/>",
            PERSON_RADIUS * PX
        );
    }
    // Candidates, goals, rollout, chosen point.
    for &(c, ok) in &f.plan.candidates {
        let (x, y) = v.p(c);
        let col = if ok { "#2ca02c" } else { "#ff7f0e" };
        let _ = writeln!(
            out,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"{col}\"/>"
        );
    }
    polyline(
        &mut out,
        &v,
        &f.plan.goals,
        "stroke=\"#9467bd\" stroke-width=\"2\" stroke-dasharray=\"5,3\"",
    );
    polyline(
        &mut out,
        &v,
        &f.plan.rollout,
        "stroke=\"#ff7f0e\" stroke-width=\"2\"",
    );
    if let Some(c) = f.plan.point {
        let (x, y) = v.p(c);
        let _ = writeln!(
            out,
            "<path d=\"M{:.1},{:.1} l5,5 m-10,0 l10,-10 m-10,0 l5,5\" transform=\"translate(0,0)\" stroke=\"#2ca02c\" stroke-width=\"3\"/>",
            x - 5.0,
            y - 5.0
        );
        let _ = writeln!(out, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"6\" fill=\"none\" stroke=\"#2ca02c\" stroke-width=\"2\"/>");
    }
    // Robot footprint and heading.
    let c = footprint_corners(f.robot.0, f.robot.1, f.robot.2);
    let mut poly = c.to_vec();
    poly.push(c[0]);
    polyline(
        &mut out,
        &v,
        &poly,
        "stroke=\"#0b3d91\" stroke-width=\"2\" fill=\"#1f77b4\" fill-opacity=\"0.5\"",
    );
    let nose = rp + V2::new(f.robot.2.cos(), f.robot.2.sin()) * 0.8;
    polyline(
        &mut out,
        &v,
        &[rp, nose],
        "stroke=\"#0b3d91\" stroke-width=\"2\"",
    );
    let _ = writeln!(
        out,
        "<text x=\"6\" y=\"-22\">{} — step {}/{} — target {}</text>",
        xml(title),
        upto + 1,
        frames.len(),
        if f.visible { "visible" } else { "NOT visible" }
    );
    let _ = writeln!(
        out,
        "<text x=\"6\" y=\"-6\" font-size=\"11\" fill=\"#555\">{}: red target, grey pedestrians, blue robot, light blue lidar, green/orange feasible/infeasible candidates, purple goals, orange MPPI rollout</text>",
        xml(&sc.name)
    );
    out.push_str("</svg>\n");
    out
}

/// Escapes text for XML.
pub fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
