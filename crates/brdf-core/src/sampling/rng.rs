//! A small deterministic random number generator for Monte Carlo estimators (tests, the path
//! tracer, benchmarks): SplitMix64 (Steele, Lea & Flood 2014). Seeded per pixel or per case, so
//! results do not depend on thread scheduling.

/// SplitMix64: 64 bits of state, one multiply-xorshift finaliser per output; passes BigCrush.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator seeded with `seed` (any value, 0 included).
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    /// A generator for stream `index` of `seed` (e.g. one per pixel): the pair is hashed so
    /// neighbouring indices give unrelated sequences.
    pub fn for_stream(seed: u64, index: u64) -> SplitMix64 {
        let k = mix64(index.wrapping_add(0x632B_E59B_D9B4_E019));
        SplitMix64::new(mix64(mix64(seed) ^ k).wrapping_add(k.rotate_left(23)))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.state)
    }

    /// A uniform value in [0, 1) with 53 random bits.
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Two uniform values in [0, 1).
    #[inline]
    pub fn next_2d(&mut self) -> [f64; 2] {
        [self.next_f64(), self.next_f64()]
    }
}

/// SplitMix64's output finaliser (a bijective 64-bit mixer).
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_mean_and_range() {
        let mut r = SplitMix64::new(0);
        let n = 200_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let v = r.next_f64();
            assert!((0.0..1.0).contains(&v));
            sum += v;
        }
        // Mean of U(0,1) is ½ with standard error 1/√(12n) ≈ 6.5e-4.
        assert!((sum / n as f64 - 0.5).abs() < 4e-3);
        let a: Vec<u64> = (0..4)
            .map(|_| SplitMix64::for_stream(1, 7).next_u64())
            .collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]), "deterministic");
        assert_ne!(
            SplitMix64::for_stream(1, 7).next_u64(),
            SplitMix64::for_stream(1, 8).next_u64()
        );
    }
}
