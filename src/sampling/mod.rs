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
