//! A tiny deterministic xorshift64 generator for seeded checks and tests (not for statistics):
//! the same seed gives the same sequence on every platform.

/// Marsaglia xorshift64 (13, 7, 17).
#[derive(Debug, Clone)]
pub struct XorShift64(u64);

impl XorShift64 {
    /// A generator from `seed` (zero is replaced by one: xorshift must not start at zero).
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }

    /// Next value, uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Next value, uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}
