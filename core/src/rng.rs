//! [`SplitMix64`]: the one seeded generator of core, behind every randomised algorithm
//! (RANSAC's samples in [`crate::planes`], the calibration's and the refinement's plane
//! segmentation).
//!
//! A tiny generator of our own (Steele, Lea, Flood 2014; the seeding generator of
//! xoshiro) instead of a dependency: core keeps its dependency list short, and the
//! stream of samples for a seed can never change with a crate upgrade.

/// SplitMix64: 64-bit state, full period, one multiply-xorshift finaliser per draw.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator whose stream is fixed by `seed`.
    pub(crate) fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `0..bound` (`bound > 0`) by the multiply-shift map; its bias,
    /// below `bound / 2⁶⁴`, is irrelevant for sampling points.
    pub(crate) fn below(&mut self, bound: usize) -> usize {
        debug_assert!(bound > 0);
        ((u128::from(self.next_u64()) * bound as u128) >> 64) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_stream() {
        // First outputs of the reference C code (splitmix64.c) for seed 0.
        let mut rng = SplitMix64::new(0);
        assert_eq!(rng.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(rng.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(rng.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn same_seed_same_stream_and_below_is_uniform_over_its_range() {
        let (mut a, mut b) = (SplitMix64::new(7), SplitMix64::new(7));
        let mut counts = [0_usize; 5];
        for _ in 0..10_000 {
            assert_eq!(a.next_u64(), b.next_u64());
            let k = a.below(5);
            assert_eq!(k, b.below(5));
            counts[k] += 1;
        }
        // Each of 5 cells expects 2000 draws, σ = √(10⁴ · 0.2 · 0.8) = 40: allow 5σ.
        assert!(
            counts.iter().all(|&c| (c as i64 - 2000).abs() < 200),
            "{counts:?}"
        );
    }
}
