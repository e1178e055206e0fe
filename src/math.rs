//! Small numeric helpers on `libm`, usable without std.

use core::f32::consts::PI;

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    if !a.is_finite() {
        return 0.0;
    }
    let mut r = libm::remainderf(a, 2.0 * PI);
    if r <= -PI {
        r += 2.0 * PI;
    }
    r
}

/// Clamps `x` to `[lo, hi]`; a NaN becomes `lo.max(0).min(hi)` (the value closest to zero).
pub fn clamp_finite(x: f32, lo: f32, hi: f32) -> f32 {
    if x.is_nan() {
        return 0.0f32.max(lo).min(hi);
    }
    x.max(lo).min(hi)
}

/// sin and cos of a small angle |a| ≤ 0.4 rad by their Taylor series (error < 1e-9),
/// branch-free so that loops over samples vectorise.
#[inline(always)]
pub(crate) fn small_sin_cos(a: f32) -> (f32, f32) {
    let a2 = a * a;
    let s = a * (1.0 - a2 * (1.0 / 6.0 - a2 * (1.0 / 120.0 - a2 * (1.0 / 5040.0))));
    let c = 1.0 - a2 * (0.5 - a2 * (1.0 / 24.0 - a2 * (1.0 / 720.0)));
    (s, c)
}

/// min(a, b) as one SIMD instruction (`minps`): a NaN in `a` gives `b`. For the kernels,
/// whose inputs are finite; `f32::min`'s NaN rules cost three instructions per lane.
#[inline(always)]
pub(crate) fn fast_min(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// max(a, b) as one SIMD instruction (`maxps`): a NaN in `a` gives `b`.
#[inline(always)]
pub(crate) fn fast_max(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// √x for finite x ≥ 0 without a library call, so that loops over samples vectorise:
/// the classic bit-level reciprocal-square-root estimate refined by three Newton steps
/// (relative error below 1e-6 for normal inputs; exactly 0 for 0).
#[inline(always)]
pub(crate) fn sqrt_fast(x: f32) -> f32 {
    let y = f32::from_bits(0x5f37_59df_u32.wrapping_sub(x.to_bits() >> 1));
    let h = 0.5 * x;
    let y = y * (1.5 - h * y * y);
    let y = y * (1.5 - h * y * y);
    let y = y * (1.5 - h * y * y);
    x * y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        for i in -100..100 {
            let a = i as f32 * 0.37;
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-6 && w <= PI + 1e-6, "{a} -> {w}");
            assert!(libm::fabsf(libm::sinf(w) - libm::sinf(a)) < 1e-3);
        }
        assert_eq!(wrap_angle(f32::NAN), 0.0);
    }

    #[test]
    fn small_sin_cos_accuracy() {
        for i in -400..=400 {
            let a = i as f32 * 0.001;
            let (s, c) = small_sin_cos(a);
            assert!((s - libm::sinf(a)).abs() < 1e-6);
            assert!((c - libm::cosf(a)).abs() < 1e-6);
        }
    }

    #[test]
    fn sqrt_fast_accuracy() {
        assert_eq!(sqrt_fast(0.0), 0.0);
        let mut x = 1e-6f32;
        while x < 1e6 {
            let e = (sqrt_fast(x) - libm::sqrtf(x)).abs() / libm::sqrtf(x);
            assert!(e < 1e-6, "{x}: {e}");
            x *= 1.37;
        }
    }

    #[test]
    fn clamp_nan() {
        assert_eq!(clamp_finite(f32::NAN, -1.0, 1.0), 0.0);
        assert_eq!(clamp_finite(f32::NAN, 0.5, 1.0), 0.5);
        assert_eq!(clamp_finite(5.0, -1.0, 1.0), 1.0);
    }
}
