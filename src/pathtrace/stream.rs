//! Counter-based random streams: one independent stream per (seed, pixel, sample).
//!
//! A stream's numbers are a pure function of its key and their position in it, so a pixel's
//! value does not depend on which thread renders it or in what order. Streams of different
//! samples are independent (no shared scrambling, no low-discrepancy coupling), which is what
//! makes the sample variance over a pixel's samples an unbiased estimate of their variance.

use crate::sampling::hash64;

/// Keeps the path tracer's streams apart from any other stream keyed by the same seed.
const DOMAIN: u64 = 0x7061_7468_7472_6163;

/// A SplitMix64 sequence started from a hash of (seed, pixel, sample).
#[derive(Clone, Debug)]
pub(crate) struct Stream {
    state: u64,
}

impl Stream {
    /// The stream of sample `sample` of pixel `pixel` (row-major index) under `seed`.
    #[inline]
    pub(crate) fn new(seed: u64, pixel: u64, sample: u64) -> Stream {
        Stream {
            state: hash64(seed, pixel, sample, DOMAIN),
        }
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`, 24 random bits.
    #[inline]
    pub(crate) fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform in `[0, 1)`, 53 random bits.
    #[inline]
    pub(crate) fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct_per_key() {
        let take = |s: &mut Stream| (0..4).map(|_| s.f64()).collect::<Vec<_>>();
        let a = take(&mut Stream::new(1, 2, 3));
        assert_eq!(a, take(&mut Stream::new(1, 2, 3)));
        assert_ne!(a, take(&mut Stream::new(1, 2, 4)));
        assert_ne!(a, take(&mut Stream::new(1, 3, 3)));
        assert_ne!(a, take(&mut Stream::new(2, 2, 3)));
        let mut s = Stream::new(9, 9, 9);
        let n = 1 << 16;
        let mean = (0..n).map(|_| f64::from(s.f32())).sum::<f64>() / f64::from(n);
        assert!((mean - 0.5).abs() < 5e-3, "{mean}");
    }
}
