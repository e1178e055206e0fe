//! Reports: the paper's published numbers, markdown tables with ours beside them, and SVG
//! plots of each metric against density.

use crate::methods::Method;
use crate::render::xml;
use crate::scenario::Kind;
use crate::sweep::Row;
use std::fmt::Write;

/// The metrics reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Task success rate, %.
    Tsr,
    /// Target visibility rate, %.
    Tvr,
    /// Collision-free rate, %.
    Cvr,
    /// Episodes not ended by a contact while the robot moved, % (not a paper metric).
    CvrMoving,
    /// Episodes not ended by a contact that was the robot's fault, % (not a paper metric).
    CvrAtFault,
    /// Personal-zone time, s.
    Tpz,
    /// Privacy-zone intrusion time, s.
    Tprz,
    /// Planning time per step, ms.
    Apt,
}

impl Metric {
    /// All metrics.
    pub const ALL: [Metric; 8] = [
        Metric::Tsr,
        Metric::Tvr,
        Metric::Cvr,
        Metric::CvrMoving,
        Metric::CvrAtFault,
        Metric::Tpz,
        Metric::Tprz,
        Metric::Apt,
    ];

    /// File-name key.
    pub fn key(self) -> &'static str {
        match self {
            Metric::Tsr => "tsr",
            Metric::Tvr => "tvr",
            Metric::Cvr => "cvr",
            Metric::CvrMoving => "cvr-moving",
            Metric::CvrAtFault => "cvr-at-fault",
            Metric::Tpz => "tpz",
            Metric::Tprz => "tprz",
            Metric::Apt => "apt",
        }
    }

    /// Title with unit.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Tsr => "TSR (%), target visible at the final step and no collision",
            Metric::Tvr => "TVR (%), visible steps / max_steps",
            Metric::Cvr => "CVR (%), collision-free episodes",
            Metric::CvrMoving => {
                "CVR moving (%), episodes not ended by a contact while the robot moved faster than 0.1 m/s"
            }
            Metric::CvrAtFault => {
                "CVR at fault (%), episodes not ended by a contact that was the robot's fault (robot faster than 0.1 m/s and driving toward the person or touching someone standing)"
            }
            Metric::Tpz => "TPZ (s), time in the target's personal zone",
            Metric::Tprz => "TPrZ (s), time intruding on a pedestrian's privacy zone",
            Metric::Apt => "APT (ms), planning time per step",
        }
    }

    /// This metric of a row.
    pub fn of(self, r: &Row) -> f64 {
        match self {
            Metric::Tsr => r.tsr,
            Metric::Tvr => r.tvr,
            Metric::Cvr => r.cvr,
            Metric::CvrMoving => r.cvr_moving,
            Metric::CvrAtFault => r.cvr_at_fault,
            Metric::Tpz => r.tpz_s,
            Metric::Tprz => r.tprz_s,
            Metric::Apt => r.apt_ms,
        }
    }
}

/// The densities of the paper's tables.
pub const PAPER_DENSITIES: [usize; 6] = [5, 10, 15, 20, 25, 30];

/// Paper Table I (TSR %), per scenario, for Wang's, Vu's, RDA-Traj and Adap-RPF.
pub const TABLE1: [(&str, [[f64; 6]; 4]); 4] = [
    (
        "Wang's (NMPC)",
        [
            [43.75, 16.25, 6.25, 2.50, 3.75, 11.25],
            [85.00, 37.50, 30.00, 13.75, 0.00, 0.00],
            [95.00, 95.00, 90.00, 75.00, 70.00, 40.00],
            [83.75, 38.75, 17.50, 10.00, 3.75, 0.00],
        ],
    ),
    (
        "Vu's (predefined points)",
        [
            [67.50, 50.00, 21.25, 23.75, 23.75, 20.00],
            [78.75, 57.50, 25.00, 13.75, 16.25, 2.50],
            [86.25, 73.75, 61.25, 62.50, 35.00, 22.50],
            [73.75, 32.50, 22.50, 12.50, 8.75, 10.00],
        ],
    ),
    (
        "RDA-Traj (fixed point)",
        [
            [77.50, 57.50, 35.00, 35.00, 22.50, 12.50],
            [82.50, 82.50, 57.50, 55.50, 35.00, 35.00],
            [95.00, 95.00, 82.50, 85.00, 72.50, 77.50],
            [82.50, 72.50, 47.50, 42.50, 32.50, 25.00],
        ],
    ),
    (
        "Adap-RPF",
        [
            [83.62, 64.34, 49.45, 33.68, 47.39, 37.43],
            [93.75, 72.50, 61.25, 42.50, 32.50, 12.50],
            [100.00, 98.75, 98.75, 90.00, 92.50, 85.00],
            [90.00, 78.75, 65.00, 56.25, 31.25, 17.50],
        ],
    ),
];

/// Paper Table II (averaged over scenarios): (TVR, TSR) per ablation variant.
pub fn table2(m: Method) -> Option<([f64; 6], [f64; 6])> {
    Some(match m {
        Method::AblFixedPoint => (
            [86.15, 77.18, 61.92, 52.98, 38.89, 41.03],
            [85.00, 75.94, 59.06, 48.44, 30.32, 31.56],
        ),
        Method::AblNoPrediction => (
            [62.56, 46.33, 29.61, 25.41, 21.86, 19.56],
            [58.44, 38.44, 19.38, 14.06, 8.12, 5.94],
        ),
        Method::AblPredMppiOnly => (
            [81.52, 74.50, 59.36, 50.01, 40.64, 36.06],
            [80.62, 74.06, 55.94, 44.68, 33.44, 24.06],
        ),
        Method::AblPredSamplingOnly => (
            [78.32, 61.90, 47.22, 40.17, 34.02, 32.78],
            [77.50, 58.44, 42.50, 31.88, 25.31, 21.25],
        ),
        Method::AdapRpf => (
            [91.96, 79.68, 70.40, 58.76, 55.68, 44.26],
            [91.25, 77.18, 65.94, 51.88, 47.82, 34.38],
        ),
        _ => return None,
    })
}

fn table1_row(m: Method) -> Option<usize> {
    match m {
        Method::PredefinedPoints => Some(1),
        Method::KfFixedPoint => Some(2),
        Method::AdapRpf => Some(3),
        _ => None,
    }
}

/// The paper's number for `metric` of `method` at `humans`, per scenario (`Some(kind)`) or
/// averaged over the scenarios (`None`), where the paper gives one.
pub fn paper(metric: Metric, method: Method, kind: Option<Kind>, humans: usize) -> Option<f64> {
    let i = PAPER_DENSITIES.iter().position(|&d| d == humans)?;
    let ki = kind.map(|k| Kind::ALL.iter().position(|&x| x == k).unwrap_or(0));
    match (metric, ki) {
        (Metric::Tsr, Some(k)) => table1_row(method).map(|r| TABLE1[r].1[k][i]),
        (Metric::Tsr, None) => table2(method).map(|t| t.1[i]).or_else(|| {
            table1_row(method).map(|r| TABLE1[r].1.iter().map(|s| s[i]).sum::<f64>() / 4.0)
        }),
        (Metric::Tvr, None) => table2(method).map(|t| t.0[i]),
        (Metric::Cvr, None) => match method {
            Method::AdapRpf => Some([85.0, 73.1, 69.4, 48.8, 46.9, 32.3][i]),
            Method::PredefinedPoints => Some([93.1, 86.9, 75.0, 64.4, 51.3, 47.4][i]),
            _ => None,
        },
        (Metric::Tprz, None) if method == Method::AdapRpf => {
            Some([0.73, 1.27, 2.06, 2.83, 3.45, 3.09][i])
        }
        (Metric::Tpz, None) if method == Method::AdapRpf => {
            Some([40.5, 33.5, 30.3, 21.9, 20.6, 14.9][i])
        }
        _ => None,
    }
}

/// Our value of `metric` for `method` at `humans`, per scenario or averaged over the
/// scenarios present.
pub fn ours(
    rows: &[Row],
    metric: Metric,
    method: Method,
    kind: Option<Kind>,
    humans: usize,
) -> Option<f64> {
    let sel: Vec<&Row> = rows
        .iter()
        .filter(|r| {
            r.method == method.key()
                && r.humans == humans
                && kind.is_none_or(|k| r.scenario == k.name())
        })
        .collect();
    if sel.is_empty() {
        None
    } else {
        Some(sel.iter().map(|r| metric.of(r)).sum::<f64>() / sel.len() as f64)
    }
}

fn densities(rows: &[Row]) -> Vec<usize> {
    let mut d: Vec<usize> = rows.iter().map(|r| r.humans).collect();
    d.sort_unstable();
    d.dedup();
    d
}

fn kinds(rows: &[Row]) -> Vec<Kind> {
    Kind::ALL
        .into_iter()
        .filter(|k| rows.iter().any(|r| r.scenario == k.name()))
        .collect()
}

fn cell(o: Option<f64>, p: Option<f64>) -> String {
    match (o, p) {
        (Some(o), Some(p)) => format!("{o:.1} ({p:.1})"),
        (Some(o), None) => format!("{o:.1}"),
        (None, Some(p)) => format!("– ({p:.1})"),
        (None, None) => "–".into(),
    }
}

/// A markdown table of `metric`: averaged over scenarios, then per scenario; each cell is
/// "ours (paper)" where the paper gives a number.
pub fn markdown(rows: &[Row], methods: &[Method], metric: Metric) -> String {
    let ds = densities(rows);
    let mut s = String::new();
    let _ = writeln!(s, "## {}\n", metric.title());
    let _ = writeln!(
        s,
        "Cells: ours (paper's published number, where it gives one). Columns: pedestrians.\n"
    );
    let head = |s: &mut String, first: &str| {
        let _ = write!(s, "| {first} |");
        for d in &ds {
            let _ = write!(s, " H{d} |");
        }
        let _ = write!(s, "\n|---|");
        for _ in &ds {
            s.push_str("---|");
        }
        s.push('\n');
    };
    let _ = writeln!(s, "### Averaged over scenarios\n");
    head(&mut s, "method");
    for &m in methods {
        let _ = write!(s, "| {} |", m.label());
        for &d in &ds {
            let _ = write!(
                s,
                " {} |",
                cell(ours(rows, metric, m, None, d), paper(metric, m, None, d))
            );
        }
        s.push('\n');
    }
    if metric == Metric::Tsr {
        let _ = write!(s, "| paper only: {} |", TABLE1[0].0);
        for &d in &ds {
            let p = PAPER_DENSITIES
                .iter()
                .position(|&x| x == d)
                .map(|i| TABLE1[0].1.iter().map(|r| r[i]).sum::<f64>() / 4.0);
            let _ = write!(s, " {} |", cell(None, p));
        }
        s.push('\n');
    }
    let _ = writeln!(s, "\n### Per scenario\n");
    head(&mut s, "method / scenario");
    for &m in methods {
        for k in kinds(rows) {
            let _ = write!(s, "| {} / {} |", m.key(), k.name());
            for &d in &ds {
                let _ = write!(
                    s,
                    " {} |",
                    cell(
                        ours(rows, metric, m, Some(k), d),
                        paper(metric, m, Some(k), d)
                    )
                );
            }
            s.push('\n');
        }
    }
    s
}

/// (name, colour, dashed, points) of one plotted line.
type Series<'a> = (String, &'a str, bool, Vec<(usize, f64)>);

const COLOURS: [&str; 8] = [
    "#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#ff7f0e", "#17becf", "#7f7f7f",
];

/// An SVG line plot of `metric` (averaged over scenarios) against density, one line per
/// method, with the paper's Adap-RPF numbers dashed where it gives them.
pub fn plot(rows: &[Row], methods: &[Method], metric: Metric) -> String {
    let ds = densities(rows);
    let (w, h, ml, mr, mt, mb) = (720.0, 420.0, 60.0, 300.0, 40.0, 50.0);
    let mut series: Vec<Series<'_>> = Vec::new();
    for (i, &m) in methods.iter().enumerate() {
        let pts: Vec<(usize, f64)> = ds
            .iter()
            .filter_map(|&d| ours(rows, metric, m, None, d).map(|v| (d, v)))
            .collect();
        series.push((m.key().to_string(), COLOURS[i % COLOURS.len()], false, pts));
    }
    let pp: Vec<(usize, f64)> = ds
        .iter()
        .filter_map(|&d| paper(metric, Method::AdapRpf, None, d).map(|v| (d, v)))
        .collect();
    if !pp.is_empty() {
        series.push(("paper: Adap-RPF".into(), COLOURS[0], true, pp));
    }
    let ymax = series
        .iter()
        .flat_map(|s| s.3.iter().map(|p| p.1))
        .fold(0.0f64, f64::max);
    let ymax = match metric {
        Metric::Tsr | Metric::Tvr | Metric::Cvr | Metric::CvrMoving | Metric::CvrAtFault => 100.0,
        _ => (ymax * 1.1).max(1e-3),
    };
    let (dmin, dmax) = (
        *ds.first().unwrap_or(&5) as f64,
        (*ds.last().unwrap_or(&30) as f64).max(*ds.first().unwrap_or(&5) as f64 + 1.0),
    );
    let px = |d: f64| ml + (d - dmin) / (dmax - dmin) * (w - ml - mr);
    let py = |v: f64| mt + (1.0 - v / ymax) * (h - mt - mb);
    let mut s = String::new();
    svg_open(&mut s, w, h);
    let _ = writeln!(
        s,
        "<text x=\"{ml}\" y=\"22\" font-size=\"14\">{}, averaged over scenarios</text>",
        xml(metric.title())
    );
    for k in 0..=5 {
        let v = ymax * k as f64 / 5.0;
        let y = py(v);
        let _ = writeln!(
            s,
            "<line x1=\"{ml}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{v:.1}</text>",
            w - mr,
            ml - 6.0,
            y + 4.0
        );
    }
    for &d in &ds {
        let x = px(d as f64);
        let _ = writeln!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{mt}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#eee\"/><text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{d}</text>",
            h - mb,
            h - mb + 18.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">pedestrians</text>",
        (ml + w - mr) / 2.0,
        h - 10.0
    );
    for (i, (name, col, dashed, pts)) in series.iter().enumerate() {
        let dash = if *dashed {
            " stroke-dasharray=\"6,4\""
        } else {
            ""
        };
        let _ = write!(
            s,
            "<polyline fill=\"none\" stroke=\"{col}\" stroke-width=\"2\"{dash} points=\""
        );
        for &(d, v) in pts {
            let _ = write!(s, "{:.1},{:.1} ", px(d as f64), py(v));
        }
        s.push_str("\"/>\n");
        for &(d, v) in pts {
            let _ = writeln!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{col}\"/>",
                px(d as f64),
                py(v)
            );
        }
        let ly = mt + 10.0 + 20.0 * i as f64;
        let lx = w - mr + 15.0;
        let _ = writeln!(
            s,
            "<line x1=\"{lx}\" y1=\"{ly}\" x2=\"{:.1}\" y2=\"{ly}\" stroke=\"{col}\" stroke-width=\"2\"{dash}/><text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            lx + 25.0,
            lx + 30.0,
            ly + 4.0,
            xml(name)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Opens a plot: the `<svg>` element of `w` × `h` and its white background.
pub(crate) fn svg_open(s: &mut String, w: f64, h: f64) {
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>"
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_lookup() {
        assert_eq!(paper(Metric::Tsr, Method::AdapRpf, None, 5), Some(91.25));
        assert_eq!(
            paper(Metric::Tsr, Method::AdapRpf, Some(Kind::Parallel), 30),
            Some(85.0)
        );
        assert_eq!(
            paper(Metric::Tsr, Method::KfFixedPoint, Some(Kind::Crowd), 20),
            Some(55.5)
        );
        assert_eq!(paper(Metric::Cvr, Method::AdapRpf, None, 30), Some(32.3));
        assert_eq!(
            paper(Metric::Tvr, Method::AblNoPrediction, None, 10),
            Some(46.33)
        );
        assert_eq!(paper(Metric::Tsr, Method::AdapRpf, None, 7), None);
    }
}
