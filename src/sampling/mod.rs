//! Sampling: seeded counter-based randomness and points on patches.
//!
//! Every random number in the engine is a pure function of (seed, what it is for, index), so
//! results do not depend on thread count or scheduling. Low-discrepancy points come from
//! Owen-scrambled Sobol sequences (`sobol_burley`), scrambled per stream.

mod polygon;
mod rng;
pub mod spherical;

pub use polygon::PolygonSampler;
pub use rng::{hash64, stream_seed};

/// Owen-scrambled Sobol point `index` of a 4-D stream: two coordinates for a point on each of
/// two patches. `index` must be below 2¹⁶.
#[inline]
pub fn sobol4(index: u32, seed: u32) -> [f32; 4] {
    debug_assert!(index < 1 << 16);
    sobol_burley::sample_4d(index, 0, seed)
}

/// Owen-scrambled Sobol point `index` of 2-D stream `set` (dimensions `2·set`, `2·set + 1`).
#[inline]
pub fn sobol2(index: u32, dims: u32, seed: u32) -> [f32; 2] {
    [
        sobol_burley::sample(index, 2 * dims, seed),
        sobol_burley::sample(index, 2 * dims + 1, seed),
    ]
}

/// Largest sample index a single Sobol stream takes.
pub const MAX_STREAM_SAMPLES: u32 = 1 << 16;

/// Owen-scrambled Sobol point `index` in dimensions `2·half`, `2·half + 1` (`half` 0 or 1) of
/// a 4-D sequence whose index shuffle is `shuffle` and whose two digit scrambles are
/// `scramble`.
///
/// Unlike [`sobol4`], the index shuffle is a parameter of its own: two halves computed apart,
/// `[sobol2_shared(k, 0, s, a), sobol2_shared(k, 1, s, b)]` for `k` in a range, form one 4-D
/// Owen-scrambled Sobol point set (the same shuffled index in all four dimensions), with
/// each dimension scrambled independently. The area estimator precomputes each patch's half
/// once and pairs it with any other patch's half (`formfactor::point_sets`).
#[inline]
pub fn sobol2_shared(index: u32, half: u32, shuffle: u32, scramble: [u32; 2]) -> [f32; 2] {
    use sobol_burley::parts::{hash, owen_scramble_rev, sobol_rev, u32_to_f32_norm};
    debug_assert!(index < MAX_STREAM_SAMPLES && half < 2);
    let rev = owen_scramble_rev(index.reverse_bits(), hash(shuffle ^ 0x79c6_8e4a));
    let dim = |d: usize| {
        let sobol = sobol_rev(rev, 2 * half + d as u32);
        u32_to_f32_norm(owen_scramble_rev(sobol, hash(scramble[d])).reverse_bits())
    };
    [dim(0), dim(1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_halves_with_the_crates_scrambles_are_the_crates_4d_points() {
        // With sobol_burley's own per-dimension scramble values the two halves rebuild
        // `sample_4d` exactly: the construction is the crate's Owen-scrambled Sobol sequence,
        // only with the shuffle and the scrambles chosen by the caller.
        let seed = 0x1234_5678u32;
        let consts = [0x912f_69ba, 0x174f_18ab, 0x691e_72ca, 0xb40c_c1b8u32];
        let s = |d: usize| seed.wrapping_mul(0x9c8f_2d3b) ^ consts[d];
        for k in 0..1024 {
            let a = sobol2_shared(k, 0, seed, [s(0), s(1)]);
            let b = sobol2_shared(k, 1, seed, [s(2), s(3)]);
            assert_eq!([a[0], a[1], b[0], b[1]], sobol4(k, seed), "index {k}");
        }
    }
}
