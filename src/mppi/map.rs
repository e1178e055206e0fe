//! Static obstacles of the local occupancy map as a keep-out cost in the MPPI rollouts.
//!
//! Not in the paper: its MPPI avoids people only, and the map only filters candidate
//! following points (Sec. III-B.2). Here every occupied cell also pushes the rollouts away.
//!
//! Once per cycle the map ([`LocalMap`], [`MAP_SIDE`]² cells) becomes a penalty table with
//! one entry per cell, `w_map·max(0, r² − d²)` with r = `mppi.map_clearance` and d the
//! distance from the cell's centre to the nearest occupied cell (an exact Euclidean distance
//! transform of the cell centres, less half a cell: an occupied cell is a square, not a
//! point). The fused kernel looks the table up at each sample's footprint centre, so a map
//! costs the same per sample-step whatever the number of occupied cells, and no occupied cell
//! is ever left out: the table's capacity is the map's own. Points outside the grid are free,
//! as in [`LocalMap::is_occupied`].
//!
//! Distances are exact at cell centres; between centres the table is constant per cell, so
//! the distance a sample sees is within 0.71 cell of its own (0.21 cell more for obstacles
//! off the grid axes). `map_clearance` should therefore include a cell's diagonal.

use crate::capacity::MAP_SIDE;
use crate::math::{fast_max, fast_min, sqrt_fast};
use crate::types::LocalMap;

/// Cells of the map.
pub const MAP_CELLS: usize = MAP_SIDE * MAP_SIDE;
/// Side of the penalty table: the map's cells plus a ring of free cells, which every point
/// off the grid is clamped to (so the lookup needs no comparison).
pub(crate) const TABLE_SIDE: usize = MAP_SIDE + 2;
/// Entries of the penalty table.
pub const TABLE_LEN: usize = TABLE_SIDE * TABLE_SIDE;
const SIDE: f32 = MAP_SIDE as f32;
const TSIDE: f32 = TABLE_SIDE as f32;
const LANES: usize = super::kernel::LANES;

/// The map's keep-out cost, ready for the rollouts. See the module documentation.
#[derive(Debug, Clone)]
pub struct MapField {
    /// Weighted penalty per cell, row-major with a free ring: map cell (col, row) is entry
    /// `(row + 1)·TABLE_SIDE + col + 1`. While building, the first [`MAP_CELLS`] entries
    /// hold the distance transform row-major without the ring.
    pen: [f32; TABLE_LEN],
    /// World position of the grid's lower-left corner, m.
    origin: (f32, f32),
    /// 1 / cell side, 1/m.
    inv_res: f32,
    /// World box (x_min, x_max, y_min, y_max) outside which every penalty is zero.
    reach: (f32, f32, f32, f32),
    /// Occupied cells in the table (0: the field is off).
    occupied: u32,
}

impl MapField {
    /// A field that costs nothing (no map).
    pub(crate) const fn new() -> Self {
        Self {
            pen: [0.0; TABLE_LEN],
            origin: (0.0, 0.0),
            inv_res: 1.0,
            reach: (0.0, 0.0, 0.0, 0.0),
            occupied: 0,
        }
    }

    /// True when the field has an occupied cell: only then does it cost anything.
    pub(crate) fn active(&self) -> bool {
        self.occupied > 0
    }

    /// Occupied cells of the map represented in the table (every one of the map's).
    pub(crate) fn occupied(&self) -> u32 {
        self.occupied
    }

    /// Builds the table from `map` with clearance r = `clearance` (m) and weight `weight`.
    /// No map, a map without occupied cells, a non-finite or non-positive resolution, a
    /// non-finite origin, or a zero clearance or weight leave the field off. Bounded work:
    /// [`MAP_CELLS`] × (2·r/resolution + 3, at most 2·[`MAP_SIDE`] + 1) steps.
    pub(crate) fn build(&mut self, map: Option<&LocalMap>, clearance: f32, weight: f32) {
        self.occupied = 0;
        let Some(m) = map else { return };
        let res = m.resolution;
        let usable = res > 0.0
            && res.is_finite()
            && m.origin_x.is_finite()
            && m.origin_y.is_finite()
            && clearance > 0.0
            && clearance.is_finite()
            && weight > 0.0
            && weight.is_finite();
        if !usable {
            return;
        }
        let occupied = column_distances(m, &mut self.pen);
        if occupied == 0 {
            return;
        }
        // Beyond `reach_cells` (centre to centre) the penalty is zero.
        let reach_cells = fast_min(clearance / res + 1.0, SIDE);
        let (lo, hi) = row_distances(&mut self.pen, reach_cells);
        penalties(&mut self.pen, res, clearance, weight);
        let (c0, c1, r0, r1) = (lo.1 as f32, hi.1 as f32, lo.0 as f32, hi.0 as f32);
        self.reach = (
            m.origin_x + c0 * res,
            m.origin_x + c1 * res,
            m.origin_y + r0 * res,
            m.origin_y + r1 * res,
        );
        self.origin = (m.origin_x, m.origin_y);
        self.inv_res = 1.0 / res;
        self.occupied = occupied;
    }

    /// True when the world box `[x0, x1] × [y0, y1]` (the samples at one step) overlaps the
    /// region where the penalty is non-zero; otherwise the step's map term is zero for every
    /// sample and is skipped (exact pruning, as for the people's keep-outs).
    #[inline(always)]
    pub(crate) fn reaches(&self, x0: f32, x1: f32, y0: f32, y1: f32) -> bool {
        let (a0, a1, b0, b1) = self.reach;
        self.active() && x0 <= a1 && x1 >= a0 && y0 <= b1 && y1 >= b0
    }

    /// Index of the table entry for the world point (x, y): its cell's, or one of the free
    /// ring's off the grid or for a non-finite point. Only min/max and arithmetic (no
    /// comparison, no `as` conversion, neither of which vectorises), so that eight lanes run
    /// as one; a point exactly on a cell boundary may take either neighbour.
    #[inline(always)]
    pub(crate) fn cell_index(&self, x: f32, y: f32) -> i32 {
        let gx = (x - self.origin.0) * self.inv_res + 1.0;
        let gy = (y - self.origin.1) * self.inv_res + 1.0;
        // ⌊g⌋ as round(g − ½) of g clamped into the table (fast_max maps a NaN to 0).
        let col = round_small(fast_min(fast_max(gx, 0.0), TSIDE - 0.01) - 0.5);
        let row = round_small(fast_min(fast_max(gy, 0.0), TSIDE - 0.01) - 0.5);
        small_to_i32(row * TSIDE + col)
    }

    /// The table entry at `i` (clamped into the table: never out of bounds).
    #[inline(always)]
    fn entry(&self, i: i32) -> f32 {
        self.pen[(i.max(0) as usize).min(TABLE_LEN - 1)]
    }

    /// The weighted map cost at the world point (x, y): `w_map·max(0, r² − d²)`.
    #[inline(always)]
    pub(crate) fn penalty(&self, x: f32, y: f32) -> f32 {
        self.entry(self.cell_index(x, y))
    }

    /// Adds the map cost at eight footprint centres (bx, by) to `acc`: the indices are
    /// computed eight at a time, then the eight table entries are loaded.
    #[inline(always)]
    pub(crate) fn add_cost(&self, bx: &[f32; LANES], by: &[f32; LANES], acc: &mut [f32; LANES]) {
        let mut idx = [0i32; LANES];
        for l in 0..LANES {
            idx[l] = self.cell_index(bx[l], by[l]);
        }
        for l in 0..LANES {
            acc[l] += self.entry(idx[l]);
        }
    }
}

impl Default for MapField {
    fn default() -> Self {
        Self::new()
    }
}

/// 1.5·2²³: adding it to |x| < 2²² leaves round(x) in the low mantissa bits.
const MAGIC: f32 = 12_582_912.0;

/// round(x) (ties to even) for |x| < 2²², exactly, in vectorisable float arithmetic.
#[inline(always)]
fn round_small(x: f32) -> f32 {
    (x + MAGIC) - MAGIC
}

/// The integer x (|x| < 2²², integer-valued) as an i32, by its bits after adding [`MAGIC`].
#[inline(always)]
fn small_to_i32(x: f32) -> i32 {
    (x + MAGIC).to_bits() as i32 - 0x4B40_0000
}

/// First pass of the distance transform: per column, the distance in cells from every cell
/// to the nearest occupied cell of the same column (infinity if the column has none), into
/// `g` (row-major, without the ring). Returns the number of occupied cells.
fn column_distances(m: &LocalMap, g: &mut [f32; TABLE_LEN]) -> u32 {
    let mut occupied = 0u32;
    let mut run = [f32::INFINITY; MAP_SIDE]; // per column: distance to the last occupied below
    for r in 0..MAP_SIDE {
        for c in 0..MAP_SIDE {
            let i = r * MAP_SIDE + c;
            let occ = m.bits[i / 8] & (1 << (i % 8)) != 0;
            occupied += u32::from(occ);
            run[c] = if occ { 0.0 } else { run[c] + 1.0 };
            g[i] = run[c];
        }
    }
    let mut run = [f32::INFINITY; MAP_SIDE]; // ... and above
    for r in (0..MAP_SIDE).rev() {
        for c in 0..MAP_SIDE {
            let i = r * MAP_SIDE + c;
            run[c] = if g[i] == 0.0 { 0.0 } else { run[c] + 1.0 };
            g[i] = fast_min(g[i], run[c]);
        }
    }
    occupied
}

/// Second pass, per row: the squared Euclidean distance in cells to the nearest occupied
/// cell, min over columns c' within `reach` of (column distance at c')² + (c − c')², in
/// place; the inner loop runs over a whole row (padded with infinity), so it vectorises.
/// Returns the (row, column) lower and upper bounds (exclusive) of the cells closer than
/// `reach`.
fn row_distances(g: &mut [f32; TABLE_LEN], reach: f32) -> ((usize, usize), (usize, usize)) {
    let span = reach as usize; // reach ≤ MAP_SIDE
    let (mut lo, mut hi) = ((MAP_SIDE, MAP_SIDE), (0, 0));
    let mut pad = [f32::INFINITY; 3 * MAP_SIDE];
    for r in 0..MAP_SIDE {
        let row = r * MAP_SIDE..(r + 1) * MAP_SIDE;
        pad[MAP_SIDE..2 * MAP_SIDE].copy_from_slice(&g[row.clone()]);
        let mut best = [f32::INFINITY; MAP_SIDE];
        for k in 0..=2 * span {
            let off = k as f32 - span as f32;
            let shifted = &pad[MAP_SIDE + k - span..2 * MAP_SIDE + k - span];
            for c in 0..MAP_SIDE {
                best[c] = fast_min(shifted[c] * shifted[c] + off * off, best[c]);
            }
        }
        g[row].copy_from_slice(&best);
        for (c, &b) in best.iter().enumerate() {
            if b < reach * reach {
                lo = (lo.0.min(r), lo.1.min(c));
                hi = (hi.0.max(r + 1), hi.1.max(c + 1));
            }
        }
    }
    (lo, hi)
}

/// Last pass: squared distances in cells → weighted penalties `w·max(0, r² − d²)` with
/// d = max(0, (√d²_cells − ½)·res), moved row by row into the ringed layout (from the last
/// row backwards: every row moves to later entries), and the ring cleared.
fn penalties(pen: &mut [f32; TABLE_LEN], res: f32, clearance: f32, weight: f32) {
    let r2 = clearance * clearance;
    let mut out = [0.0f32; MAP_SIDE];
    for row in (0..MAP_SIDE).rev() {
        let src = &pen[row * MAP_SIDE..(row + 1) * MAP_SIDE];
        for c in 0..MAP_SIDE {
            // Capped so that the square root stays finite; far cells cost nothing anyway.
            let d = fast_max((sqrt_fast(fast_min(src[c], 1e12)) - 0.5) * res, 0.0);
            out[c] = if d < clearance {
                weight * fast_max(r2 - d * d, 0.0)
            } else {
                0.0
            };
        }
        let at = (row + 1) * TABLE_SIDE + 1;
        pen[at..at + MAP_SIDE].copy_from_slice(&out);
    }
    for k in 0..TABLE_SIDE {
        pen[k] = 0.0;
        pen[(TABLE_SIDE - 1) * TABLE_SIDE + k] = 0.0;
        pen[k * TABLE_SIDE] = 0.0;
        pen[k * TABLE_SIDE + TABLE_SIDE - 1] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(map: &LocalMap, clearance: f32) -> MapField {
        let mut f = MapField::new();
        f.build(Some(map), clearance, 2.0);
        f
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let mut m = LocalMap::empty(-3.2, -3.2, 0.1);
        let mut s = 12345u32;
        let mut occ = [(0usize, 0usize); 40];
        for k in 0..40 {
            s = s.wrapping_mul(1_103_515_245).wrapping_add(12345);
            let (c, r) = ((s >> 8) as usize % MAP_SIDE, (s >> 20) as usize % MAP_SIDE);
            m.set(c, r, true);
            occ[k] = (c, r);
        }
        let f = field(&m, 0.8);
        assert!(f.occupied() > 30 && f.occupied() <= 40);
        for r in 0..MAP_SIDE {
            for c in 0..MAP_SIDE {
                let d2 = occ
                    .iter()
                    .map(|&(oc, or)| {
                        let (dx, dy) = (c as f32 - oc as f32, r as f32 - or as f32);
                        dx * dx + dy * dy
                    })
                    .fold(f32::INFINITY, f32::min);
                let d = ((libm::sqrtf(d2) - 0.5) * 0.1).max(0.0);
                let want = if d < 0.8 { 2.0 * (0.64 - d * d) } else { 0.0 };
                let x = -3.2 + (c as f32 + 0.5) * 0.1;
                let y = -3.2 + (r as f32 + 0.5) * 0.1;
                let got = f.penalty(x, y);
                assert!(
                    (got - want).abs() < 1e-5,
                    "cell ({c}, {r}): {got} vs {want}"
                );
                if want > 0.0 {
                    assert!(
                        f.reaches(x, x, y, y),
                        "cell ({c}, {r}) outside the reach box"
                    );
                }
            }
        }
    }

    #[test]
    fn occupied_cell_costs_the_full_penalty_and_off_grid_is_free() {
        let mut m = LocalMap::empty(0.0, 0.0, 0.5);
        m.set(10, 20, true);
        let f = field(&m, 0.6);
        assert_eq!(f.occupied(), 1);
        assert!((f.penalty(5.2, 10.2) - 2.0 * 0.36).abs() < 1e-6);
        assert_eq!(f.penalty(-0.1, 10.2), 0.0);
        assert_eq!(f.penalty(f32::NAN, 10.2), 0.0);
        assert_eq!(f.penalty(1e30, -1e30), 0.0);
        assert!(!f.reaches(20.0, 25.0, 0.0, 5.0));
        // Every point of a cell maps to it; the last row and column included.
        let at = |c: usize, r: usize| ((r + 1) * TABLE_SIDE + c + 1) as i32;
        for (x, y) in [(5.01, 10.01), (5.49, 10.49), (5.25, 10.25)] {
            assert_eq!(f.cell_index(x, y), at(10, 20));
        }
        assert_eq!(f.cell_index(31.99, 31.99), at(63, 63));
        assert_eq!(f.cell_index(0.01, 0.01), at(0, 0));
        for (x, y) in [(32.01, 1.0), (-0.01, 1.0), (1.0, 1e30), (f32::NAN, 0.0)] {
            let i = f.cell_index(x, y) as usize;
            let (r, c) = (i / TABLE_SIDE, i % TABLE_SIDE);
            assert!(
                r == 0 || c == 0 || r == TABLE_SIDE - 1 || c == TABLE_SIDE - 1,
                "{x} {y}"
            );
        }
    }

    #[test]
    fn unusable_maps_leave_the_field_off() {
        let mut full = LocalMap::empty(0.0, 0.0, 0.1);
        full.bits = [0xff; crate::capacity::MAP_BYTES];
        let mut f = MapField::new();
        f.build(Some(&full), 0.5, 1.0);
        assert_eq!(f.occupied(), MAP_CELLS as u32);
        for (res, ox) in [(0.0, 0.0), (f32::NAN, 0.0), (-1.0, 0.0), (0.1, f32::NAN)] {
            let mut m = full.clone();
            m.resolution = res;
            m.origin_x = ox;
            f.build(Some(&m), 0.5, 1.0);
            assert!(!f.active());
        }
        f.build(Some(&full), 0.0, 1.0);
        assert!(!f.active());
        f.build(Some(&LocalMap::empty(0.0, 0.0, 0.1)), 0.5, 1.0);
        assert!(!f.active());
        f.build(None, 0.5, 1.0);
        assert!(!f.active() && !f.reaches(-1e9, 1e9, -1e9, 1e9));
    }
}
