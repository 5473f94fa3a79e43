//! A tiny seeded generator (SplitMix64) so RANSAC is deterministic without a dependency.

/// SplitMix64 (Steele, Lea, Flood 2014): one `u64` of state, full period, good enough
/// to draw RANSAC samples.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started at `seed`.
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniform index below `n` (`n > 0`), by the multiply-shift reduction.
    pub(crate) fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_indices_in_range() {
        let (mut a, mut b) = (SplitMix64::new(7), SplitMix64::new(7));
        let mut counts = [0_usize; 5];
        for _ in 0..10_000 {
            assert_eq!(a.next_u64(), b.next_u64());
            counts[a.below(5)] += 1;
            b.below(5);
        }
        // Each of 5 cells expects 2000 draws, σ ≈ 40: allow 5σ.
        assert!(
            counts.iter().all(|&c| (c as i64 - 2000).abs() < 200),
            "{counts:?}"
        );
    }

    #[test]
    fn reference_value_of_splitmix64() {
        // First output for seed 0 in the reference implementation.
        assert_eq!(SplitMix64::new(0).next_u64(), 0xe220_a839_7b1d_cdaf);
    }
}
