//! Telemetry recordings and their picture: a top view of the run (robot path, target path,
//! people, goal trajectories, MPPI optimal rollouts, following points) over a time plot of
//! the commands (planned and released) with fallbacks and faults marked.

use adap_rpf::wire::{Key, Kind, Packet, TelemetryMsg};
use std::fmt::Write;

/// Appends one datagram to a recording (`u16` little-endian length, then the bytes).
pub fn append_record(out: &mut Vec<u8>, datagram: &[u8]) {
    let n = datagram.len().min(u16::MAX as usize);
    out.extend_from_slice(&(n as u16).to_le_bytes());
    out.extend_from_slice(&datagram[..n]);
}

/// What [`read_recording`] found.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Recording {
    /// Decoded telemetry, in order.
    pub msgs: Vec<TelemetryMsg>,
    /// Records that were not authentic telemetry (bad MAC, other kind, malformed).
    pub rejected: usize,
    /// Trailing bytes of a truncated record.
    pub truncated: bool,
}

/// Reads a recording, keeping the authentic telemetry datagrams.
pub fn read_recording(bytes: &[u8], key: &Key) -> Recording {
    let mut r = Recording::default();
    let mut i = 0;
    while i + 2 <= bytes.len() {
        let n = u16::from_le_bytes([bytes[i], bytes[i + 1]]) as usize;
        i += 2;
        if i + n > bytes.len() {
            r.truncated = true;
            break;
        }
        let d = &bytes[i..i + n];
        i += n;
        match Packet::new_checked(d) {
            Ok(p) if p.kind() == Kind::Telemetry && p.verify(key) => {
                match TelemetryMsg::parse(p.body()) {
                    Ok(m) => r.msgs.push(m),
                    Err(_) => r.rejected += 1,
                }
            }
            _ => r.rejected += 1,
        }
    }
    if i < bytes.len() && !r.truncated {
        r.truncated = true;
    }
    r
}

struct Bounds {
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
}

impl Bounds {
    fn add(&mut self, x: f32, y: f32) {
        if x.is_finite() && y.is_finite() {
            self.x0 = self.x0.min(x);
            self.x1 = self.x1.max(x);
            self.y0 = self.y0.min(y);
            self.y1 = self.y1.max(y);
        }
    }
}

/// Draws a run as an SVG document.
pub fn render(msgs: &[TelemetryMsg]) -> String {
    const W: f32 = 900.0;
    const MAP_H: f32 = 620.0;
    const PLOT_H: f32 = 240.0;
    const M: f32 = 30.0;
    let mut b = Bounds {
        x0: f32::INFINITY,
        x1: f32::NEG_INFINITY,
        y0: f32::INFINITY,
        y1: f32::NEG_INFINITY,
    };
    for m in msgs {
        b.add(m.robot.x, m.robot.y);
        if let Some([x, y]) = m.target {
            b.add(x, y);
        }
        for p in &m.people {
            b.add(p[0], p[1]);
        }
        for g in &m.goals {
            b.add(g[0], g[1]);
        }
    }
    if !b.x0.is_finite() {
        b = Bounds {
            x0: -1.0,
            x1: 1.0,
            y0: -1.0,
            y1: 1.0,
        };
    }
    let span = (b.x1 - b.x0).max(b.y1 - b.y0).max(1.0) * 1.1;
    let cx = 0.5 * (b.x0 + b.x1);
    let cy = 0.5 * (b.y0 + b.y1);
    let scale = (W - 2.0 * M).min(MAP_H - 2.0 * M) / span;
    let px = |x: f32| W / 2.0 + (x - cx) * scale;
    let py = |y: f32| MAP_H / 2.0 - (y - cy) * scale;
    let mut s = String::new();
    let h = MAP_H + PLOT_H + 40.0;
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="sans-serif" font-size="12">
<rect width="100%" height="100%" fill="white"/>
<text x="{M}" y="18">adap-rpf run: {} cycles; 1 m = {:.0} px</text>
"##,
        msgs.len(),
        scale
    );
    // People (grey, faint over time), goal trajectories and rollouts every 10th cycle.
    for (k, m) in msgs.iter().enumerate() {
        if k % 10 != 0 {
            continue;
        }
        for p in &m.people {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.1}" cy="{:.1}" r="3" fill="#999" fill-opacity="0.35"/>"##,
                px(p[0]),
                py(p[1])
            );
        }
        if m.optimal.len() > 1 {
            s.push_str(r##"<polyline fill="none" stroke="#f28e2b" stroke-width="1" points=""##);
            for p in &m.optimal {
                let _ = write!(s, "{:.1},{:.1} ", px(p.x), py(p.y));
            }
            s.push_str("\"/>\n");
        }
        for g in &m.goals {
            let _ = writeln!(
                s,
                r##"<circle cx="{:.1}" cy="{:.1}" r="1.5" fill="#59a14f"/>"##,
                px(g[0]),
                py(g[1])
            );
        }
        if let Some([x, y]) = m.point {
            let _ = writeln!(
                s,
                r##"<path d="M{:.1},{:.1}l6,6m0,-6l-6,6" stroke="#b07aa1" stroke-width="2"/>"##,
                px(x) - 3.0,
                py(y) - 3.0
            );
        }
    }
    let mut path = |pts: &mut dyn Iterator<Item = (f32, f32)>, color: &str, w: f32| {
        let _ = write!(
            s,
            r##"<polyline fill="none" stroke="{color}" stroke-width="{w}" points=""##
        );
        for (x, y) in pts {
            let _ = write!(s, "{:.1},{:.1} ", px(x), py(y));
        }
        s.push_str("\"/>\n");
    };
    path(
        &mut msgs.iter().filter_map(|m| m.target.map(|t| (t[0], t[1]))),
        "#e15759",
        2.0,
    );
    path(
        &mut msgs.iter().map(|m| (m.robot.x, m.robot.y)),
        "#4e79a7",
        2.5,
    );
    // Legend.
    for (i, (c, t)) in [
        ("#4e79a7", "robot"),
        ("#e15759", "target"),
        ("#f28e2b", "MPPI optimal rollout"),
        ("#59a14f", "goal trajectory"),
        ("#b07aa1", "following point"),
        ("#999", "other people"),
    ]
    .iter()
    .enumerate()
    {
        let y = 40.0 + 16.0 * i as f32;
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="10" height="10" fill="{c}"/><text x="{}" y="{}">{t}</text>"##,
            W - 190.0,
            y - 9.0,
            W - 175.0,
            y
        );
    }
    // Time plot.
    let top = MAP_H + 20.0;
    let n = msgs.len().max(2) as f32;
    let tx = |k: usize| M + (W - 2.0 * M) * k as f32 / (n - 1.0);
    let vmax = msgs
        .iter()
        .flat_map(|m| [m.planned[0].abs(), m.released[0].abs(), m.released[1].abs()])
        .filter(|v| v.is_finite())
        .fold(0.5f32, f32::max);
    let ty = |v: f32| top + PLOT_H / 2.0 - v / vmax * (PLOT_H / 2.0 - 10.0);
    let _ = writeln!(
        s,
        r##"<rect x="{M}" y="{top}" width="{}" height="{PLOT_H}" fill="none" stroke="#ccc"/>
<line x1="{M}" y1="{:.1}" x2="{}" y2="{:.1}" stroke="#ccc"/>
<text x="{}" y="{}">v released (blue), v planned (light), omega released (orange); red: fallback or fault; ±{:.2}</text>"##,
        W - 2.0 * M,
        ty(0.0),
        W - M,
        ty(0.0),
        M + 4.0,
        top + 14.0,
        vmax
    );
    for (k, m) in msgs.iter().enumerate() {
        if m.status == 255 || m.faults != 0 {
            let _ = writeln!(
                s,
                r##"<rect x="{:.1}" y="{}" width="2" height="6" fill="#e15759"/>"##,
                tx(k) - 1.0,
                top + PLOT_H - 6.0
            );
        }
    }
    let mut series = |f: &dyn Fn(&TelemetryMsg) -> f32, color: &str, dash: &str| {
        let _ = write!(
            s,
            r##"<polyline fill="none" stroke="{color}" stroke-width="1.5" {dash} points=""##
        );
        for (k, m) in msgs.iter().enumerate() {
            let v = f(m);
            if v.is_finite() {
                let _ = write!(s, "{:.1},{:.1} ", tx(k), ty(v));
            }
        }
        s.push_str("\"/>\n");
    };
    series(&|m| m.planned[0], "#a0cbe8", r#"stroke-dasharray="4 3""#);
    series(&|m| m.released[0], "#4e79a7", "");
    series(&|m| m.released[1], "#f28e2b", "");
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use adap_rpf::wire::packet::emit;
    use adap_rpf::Pose2;

    fn msg(k: u32) -> TelemetryMsg {
        let mut m = TelemetryMsg {
            cycle: k,
            robot: Pose2::new(k as f32 * 0.1, 0.0, 0.0),
            target: Some([k as f32 * 0.1 + 1.5, 0.0]),
            point: Some([k as f32 * 0.1 + 0.8, 0.2]),
            planned: [0.8, 0.0],
            released: [0.7, 0.1],
            status: if k == 5 { 255 } else { 0 },
            ..Default::default()
        };
        m.goals.push([1.0, 0.0]).unwrap();
        m.optimal.push(Pose2::new(0.0, 0.0, 0.0)).unwrap();
        m.optimal.push(Pose2::new(0.5, 0.1, 0.0)).unwrap();
        m.people.push([2.0, 1.0]).unwrap();
        m
    }

    #[test]
    fn recordings_round_trip_and_reject_forgeries() {
        let key = Key::new(&[1; 32]).unwrap();
        let other = Key::new(&[2; 32]).unwrap();
        let mut rec = Vec::new();
        let mut buf = [0u8; 1472];
        for k in 0..20 {
            let m = msg(k);
            let kk = if k == 7 { &other } else { &key };
            let n = emit(&mut buf, kk, Kind::Telemetry, k as u64, 0, |b| m.emit(b)).unwrap();
            append_record(&mut rec, &buf[..n]);
        }
        rec.push(9); // a truncated record
        let r = read_recording(&rec, &key);
        assert_eq!(r.msgs.len(), 19);
        assert_eq!(r.rejected, 1);
        assert!(r.truncated);
        assert_eq!(r.msgs[0], msg(0));
    }

    #[test]
    fn svg_draws_paths_and_markers() {
        let msgs: Vec<_> = (0..30).map(msg).collect();
        let s = render(&msgs);
        assert!(s.starts_with("<svg"));
        assert!(s.trim_end().ends_with("</svg>"));
        assert!(s.matches("<polyline").count() >= 5 + 3);
        assert!(s.contains("stroke=\"#4e79a7\""));
        assert_eq!(
            s.matches("width=\"2\" height=\"6\"").count(),
            1,
            "one fallback marker"
        );
        let empty = render(&[]);
        assert!(empty.contains("0 cycles"));
    }
}
