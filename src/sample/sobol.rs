//! The 2-D Sobol sequence, computed at compile time.

use crate::capacity::NUM_CANDIDATES;

const BITS: usize = 32;

/// Direction numbers of dimension 2 (primitive polynomial x + 1, m₁ = 1):
/// m_k = 2·m_{k−1} ⊕ m_{k−1}, v_k = m_k / 2^k, stored as 32-bit fixed point.
const fn directions_dim2() -> [u32; BITS] {
    let mut v = [0u32; BITS];
    let mut m: u64 = 1;
    let mut k = 0;
    while k < BITS {
        v[k] = (m << (BITS - 1 - k)) as u32;
        m = (m << 1) ^ m;
        k += 1;
    }
    v
}

/// The i-th point of the Gray-code-ordered 2-D Sobol sequence (the order SciPy and the
/// reference implementation use), in [0, 1)².
pub const fn sobol_2d(i: u32) -> (f32, f32) {
    let g = i ^ (i >> 1);
    let d2 = directions_dim2();
    let mut x1: u32 = 0;
    let mut x2: u32 = 0;
    let mut k = 0;
    while k < BITS {
        if g & (1 << k) != 0 {
            x1 ^= 1 << (BITS - 1 - k); // dimension 1: van der Corput in base 2
            x2 ^= d2[k];
        }
        k += 1;
    }
    let scale = 1.0 / 4_294_967_296.0;
    (x1 as f32 * scale, x2 as f32 * scale)
}

const fn table() -> [(f32, f32); NUM_CANDIDATES] {
    let mut t = [(0.0, 0.0); NUM_CANDIDATES];
    let mut i = 0;
    while i < NUM_CANDIDATES {
        // Skip the all-zero first point, as the reference implementation does.
        t[i] = sobol_2d(i as u32 + 1);
        i += 1;
    }
    t
}

/// The [`NUM_CANDIDATES`] Sobol points used for candidate sampling, built at compile time.
pub static SOBOL_POINTS: [(f32, f32); NUM_CANDIDATES] = table();

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_like_the_reference() {
        assert_eq!(SOBOL_POINTS[0], (0.5, 0.5));
        assert_eq!(SOBOL_POINTS[1], (0.75, 0.25));
        assert_eq!(SOBOL_POINTS[2], (0.25, 0.75));
        assert_eq!(SOBOL_POINTS[3], (0.375, 0.375));
        assert_eq!(SOBOL_POINTS[4], (0.875, 0.875));
        assert_eq!(sobol_2d(0), (0.0, 0.0));
    }

    #[test]
    fn points_are_distinct_and_stratified() {
        // The first 2^k points of a (0, 2)-sequence put one point in every dyadic box of
        // area 2^-k: check k = 4 on points 0..16.
        let mut boxes = [false; 16];
        for i in 0..16 {
            let (a, b) = sobol_2d(i);
            let ix = (a * 4.0) as usize;
            let iy = (b * 4.0) as usize;
            assert!(!boxes[iy * 4 + ix], "box hit twice at {i}");
            boxes[iy * 4 + ix] = true;
        }
        for (i, p) in SOBOL_POINTS.iter().enumerate() {
            assert!(p.0 >= 0.0 && p.0 < 1.0 && p.1 >= 0.0 && p.1 < 1.0);
            assert!(SOBOL_POINTS[..i].iter().all(|q| q != p));
        }
    }
}
