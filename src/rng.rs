//! The simulator's deterministic random generator: `rand_pcg`'s
//! `Pcg64Mcg` (128-bit multiplicative congruential, PCG's XSL-RR output),
//! so that a seed gives the same run on every machine.
//!
//! Normals come from `rand_distr`'s ziggurat ([`StandardNormal`]): one 64-bit
//! draw, a table lookup and a compare in 99 % of the samples. The virtual
//! hardware draws 18 of them per control tick (sensor noise), so this is
//! about a tenth of a tick. Its rare tail uses `libm`'s `exp` and `ln`
//! (`rand_distr` without `std_math`), which give the same bits on every
//! platform.

use rand_core::{Rng as _, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

/// The simulator's generator: `Pcg64Mcg` with ziggurat normals.
#[derive(Clone, Debug)]
pub struct Rng {
    inner: Pcg64Mcg,
}

impl Rng {
    /// A generator from a seed (any value, 0 included; `seed_from_u64`).
    pub fn new(seed: u64) -> Self {
        Self {
            inner: Pcg64Mcg::seed_from_u64(seed),
        }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_bits(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in [0, 1): the top 53 bits of a draw.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_bits() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Standard normal (ziggurat, see the module docs).
    #[inline]
    pub fn normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.inner)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The normals have the moments and the tail mass of N(0, 1): over 10^6
    /// samples the standard errors are 1e-3 (mean), 1.4e-3 (variance) and
    /// 5e-5 (the 0.27 % beyond 3 sigma), so 5 standard errors bound each.
    #[test]
    fn normals_are_standard() {
        let mut rng = Rng::new(7);
        let n = 1_000_000;
        let (mut s1, mut s2, mut tail) = (0.0, 0.0, 0usize);
        for _ in 0..n {
            let x = rng.normal();
            s1 += x;
            s2 += x * x;
            tail += usize::from(x.abs() > 3.0);
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        let p3 = tail as f64 / n as f64;
        assert!(mean.abs() < 5e-3, "mean {mean}");
        assert!((var - 1.0).abs() < 7e-3, "variance {var}");
        assert!((p3 - 0.002_699_8).abs() < 2.5e-4, "P(|x| > 3) = {p3}");
    }

    /// A seed gives one sequence; another seed another.
    #[test]
    fn seeded() {
        let draw = |seed| {
            let mut r = Rng::new(seed);
            (0..8).map(|_| r.normal().to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(draw(3), draw(3));
        assert_ne!(draw(3), draw(4));
        let mut r = Rng::new(0);
        assert!((0..1000).all(|_| (0.0..1.0).contains(&r.next_f64())));
    }
}
