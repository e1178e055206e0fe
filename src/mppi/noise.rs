//! Deterministic Gaussian noise for MPPI.
//!
//! The generator is SplitMix64 (Steele, Lea, Flood 2014): six lines, so that a dependency
//! update can never change the bit-identical output the tests demand. Normals come from
//! Box–Muller once, at start-up, into a bank of [`NOISE_BANK`] + [`MAX_SAMPLES`] values;
//! each cycle every (step, channel) reads a window of the bank at a fresh random offset, so
//! no transcendental function is evaluated per sample in the control loop.

use crate::capacity::{MAX_SAMPLES, NOISE_BANK};

/// SplitMix64 pseudo-random generator.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from `seed`.
    pub const fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform value in (0, 1).
    pub fn next_open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
    }

    /// A standard normal value (Box–Muller on two uniforms, the cosine branch): for tests
    /// and tools that want seeded Gaussian errors; the control loop reads the bank.
    pub fn next_normal(&mut self) -> f32 {
        let (u1, u2) = (self.next_open01(), self.next_open01());
        (libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)) as f32
    }

    /// A uniform index in 0..n (n > 0), by multiply-shift.
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * n as u64) >> 32) as u32
    }
}

/// Length of the noise bank.
pub const BANK_LEN: usize = NOISE_BANK + MAX_SAMPLES;

/// Fills `bank` with standard normals (Box–Muller on `rng`).
pub(crate) fn fill_bank(bank: &mut [f32; BANK_LEN], rng: &mut SplitMix64) {
    let mut i = 0;
    while i < BANK_LEN {
        let u1 = rng.next_open01();
        let u2 = rng.next_open01();
        let r = libm::sqrt(-2.0 * libm::log(u1));
        let a = 2.0 * core::f64::consts::PI * u2;
        bank[i] = (r * libm::cos(a)) as f32;
        if i + 1 < BANK_LEN {
            bank[i + 1] = (r * libm::sin(a)) as f32;
        }
        i += 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference_values() {
        // First outputs of SplitMix64 seeded with 0 (published reference values).
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn bank_is_standard_normal() {
        let mut bank = [0.0f32; BANK_LEN];
        fill_bank(&mut bank, &mut SplitMix64::new(42));
        let n = BANK_LEN as f64;
        let mean: f64 = bank.iter().map(|&x| x as f64).sum::<f64>() / n;
        let var: f64 = bank.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
        let tail = bank.iter().filter(|x| x.abs() > 1.96).count() as f64 / n;
        assert!((tail - 0.05).abs() < 0.01, "tail {tail}");
    }
}
