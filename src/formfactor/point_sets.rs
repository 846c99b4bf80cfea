//! Each patch's sample points, computed once and shared by every pair the patch is in.
//!
//! The area estimator's point pairs for (i, j) are 4-D Owen-scrambled Sobol points: two
//! coordinates place `x` on `i`, two place `y` on `j`. The index shuffle of replicate `r` is
//! the same for every pair and each dimension's digit scramble depends only on its own patch
//! ([`crate::sampling::sobol2_shared`]), so `x`'s half depends on (i, r) alone and `y`'s on
//! (j, r) alone: each patch's points as a source and as a target are computed once per pass,
//! not once per pair, with the pair's 4-D stratification kept. Pair (i, j) and pair (j, i)
//! use different halves (i as source and j as target, or the other way round), so the two
//! estimates stay independent, which the reciprocity diagnostic relies on.
//!
//! A point is stored with its self-intersection offset ([`Tracer::offset`]), so a ray costs
//! a subtraction, a kernel and the push into the packet. When the sets of all patches would
//! exceed the cache limit ([`CACHE_BYTES`] by default), each pair computes its two sets on the
//! fly (the same points, so the same results).

use glam::Vec3;

use crate::raytrace::Tracer;
use crate::sampling::{hash64, sobol2_shared, stream_seed, PolygonSampler};
use crate::scene::Scene;

/// Default largest memory the precomputed sets may take; beyond it points are made per pair.
pub const CACHE_BYTES: usize = 256 << 20;

/// A sample point on a patch and the distance its ray end is pushed off the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct SurfacePoint {
    pub p: Vec3,
    pub offset: f32,
}

/// Which half of the 4-D point a set is: the patch sending (`x`) or receiving (`y`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Source = 0,
    Target = 1,
}

/// The sample points of every patch in both roles, replicate after replicate.
pub struct PointSets<'a> {
    tracer: &'a Tracer,
    samplers: Vec<PolygonSampler>,
    replicates: u32,
    per_replicate: u32,
    seed: u64,
    /// `[source, target]`, each `patches × replicates × per_replicate` points, or empty when
    /// the sets are made per pair.
    cached: [Vec<SurfacePoint>; 2],
}

impl<'a> PointSets<'a> {
    /// The sets for `replicates × per_replicate` points per patch and role, precomputed if
    /// they fit in `cache_bytes`.
    pub fn new(
        scene: &Scene,
        tracer: &'a Tracer,
        replicates: u32,
        per_replicate: u32,
        seed: u64,
        cache_bytes: usize,
    ) -> PointSets<'a> {
        let mut sets = PointSets {
            samplers: scene
                .patches
                .iter()
                .map(|p| PolygonSampler::new(&p.vertices))
                .collect(),
            tracer,
            replicates,
            per_replicate,
            // A domain of its own, so no stream here is also a pair stream of another
            // estimator (`stream_seed(seed, i, j, r)`) run with the same seed.
            seed: hash64(seed, u64::from(u32::from_be_bytes(*b"area")), 0, 0),
            cached: [Vec::new(), Vec::new()],
        };
        let per_patch = sets.len();
        let bytes = 2 * per_patch * scene.patches.len() * std::mem::size_of::<SurfacePoint>();
        if bytes <= cache_bytes {
            for role in [Role::Source, Role::Target] {
                let mut all = vec![SurfacePoint::default(); per_patch * scene.patches.len()];
                for (patch, chunk) in all.chunks_exact_mut(per_patch).enumerate() {
                    sets.fill(patch, role, chunk);
                }
                sets.cached[role as usize] = all;
            }
        }
        sets
    }

    /// Points per patch and role.
    pub fn len(&self) -> usize {
        (self.replicates * self.per_replicate) as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether every set was precomputed (false: made per pair, beyond the cache limit).
    pub fn is_cached(&self) -> bool {
        !self.cached[0].is_empty()
    }

    /// Patch `patch`'s points in `role`: replicate 0's `per_replicate` points, then
    /// replicate 1's, and so on. `scratch` holds them when they are not cached.
    #[inline]
    pub fn get<'s>(
        &'s self,
        patch: usize,
        role: Role,
        scratch: &'s mut Vec<SurfacePoint>,
    ) -> &'s [SurfacePoint] {
        let n = self.len();
        let cached = &self.cached[role as usize];
        if !cached.is_empty() {
            return &cached[patch * n..(patch + 1) * n];
        }
        scratch.resize(n, SurfacePoint::default());
        self.fill(patch, role, scratch);
        scratch
    }

    /// Computes patch `patch`'s points in `role` into `out` (length [`PointSets::len`]).
    fn fill(&self, patch: usize, role: Role, out: &mut [SurfacePoint]) {
        let sampler = &self.samplers[patch];
        let m = self.per_replicate as usize;
        for (r, points) in out.chunks_exact_mut(m).enumerate() {
            let r = r as u64;
            // Shared by all pairs of replicate r; the digit scrambles are the patch's own.
            let shuffle = stream_seed(self.seed, u64::MAX, r, 0);
            let dim = |d: u64| stream_seed(self.seed, patch as u64, r, 1 + 2 * role as u64 + d);
            let scramble = [dim(0), dim(1)];
            for (k, point) in points.iter_mut().enumerate() {
                let u = sobol2_shared(k as u32, role as u32, shuffle, scramble);
                let p = sampler.sample(u);
                *point = SurfacePoint {
                    p,
                    offset: self.tracer.offset(p),
                };
            }
        }
    }
}

impl Default for SurfacePoint {
    fn default() -> Self {
        SurfacePoint {
            p: Vec3::ZERO,
            offset: 0.0,
        }
    }
}
