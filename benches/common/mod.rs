//! Shared bench fixtures: the robots and reproducible states.
#![allow(dead_code)]

use zfd_core::Robot;

/// The two benchmark robots: the paper arm (built in) and the UR5 (URDF from tests/data).
pub fn robots() -> Vec<(&'static str, Robot)> {
    let ur5 = Robot::from_urdf_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/ur5_robot.urdf"
    ))
    .expect("tests/data/ur5_robot.urdf loads");
    vec![("paper-arm", Robot::paper_arm()), ("ur5", ur5)]
}

/// A small deterministic generator (xorshift64*), so benches need no RNG crate.
pub struct Lcg(u64);

impl Lcg {
    /// Seeded generator.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * x
    }
    /// A vector of `n` uniform values in [lo, hi).
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}
