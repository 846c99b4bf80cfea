//! Counter-based hashing: seeds for independent random streams.

/// A 64-bit mix of a seed and three counters (SplitMix64 finaliser over a combined key).
#[inline]
pub fn hash64(seed: u64, a: u64, b: u64, c: u64) -> u64 {
    let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
    for x in [a, b, c] {
        h = mix(h ^ mix(x.wrapping_add(0x632B_E59B_D9B4_E019)));
    }
    h
}

#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 32-bit scramble seed of stream (`a`, `b`, `c`) under `seed`, e.g. (patch i, patch j,
/// replicate r).
#[inline]
pub fn stream_seed(seed: u64, a: u64, b: u64, c: u64) -> u32 {
    (hash64(seed, a, b, c) >> 32) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_in_every_counter() {
        let s = stream_seed(7, 1, 2, 3);
        assert_ne!(s, stream_seed(8, 1, 2, 3));
        assert_ne!(s, stream_seed(7, 2, 1, 3));
        assert_ne!(s, stream_seed(7, 1, 2, 4));
        assert_eq!(s, stream_seed(7, 1, 2, 3));
    }
}
