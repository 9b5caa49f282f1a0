//! Shared helpers of the rmp-control integration tests: seeded random numbers.

use rmp_core::Twist;

/// xorshift64: deterministic, dependency-free.
pub struct Rng(pub u64);
impl Rng {
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[-1, 1)`.
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }
    /// Each entry uniform in `[-scale, scale)`.
    pub fn twist(&mut self, scale: f64) -> Twist {
        Twist::from_fn(|_, _| scale * self.symmetric())
    }
}
