//! Where the pass's time goes: each stage replayed on its own over the same rows.
//!
//! The pass itself is timed whole and left undisturbed (no clock inside its loops). Each stage
//! is then run alone over exactly the pairs the pass estimates (every row, every pair that
//! passes [`cull`], on the same rayon threads), each replay doing one stage more than the one
//! before, so a stage's cost is the difference of two replays. The replays are interleaved
//! by blocks of rows, so the load of a shared machine falls on all of them alike:
//!
//! - `area`: culling alone; culling and the kernel loop (the points' reads, the cosines, the
//!   kernel and both segment ends, summed per replicate); then writing each segment into a
//!   packet of 16 as the pass does, without casting it; then adding the weights of the lanes
//!   as the pass does after a cast (with no lane blocked); then the estimator's own ray loop,
//!   packets cast (Embree in the pass is this minus the one before); then the pair as the
//!   pass makes it (the estimate's mean and error bar, the bound of an all-blocked pair, the
//!   stored entry). What is left of the pass is the rows' and the matrix's assembly.
//!   The points themselves are made once per pass, when the estimator is built.
//! - `auto`, per pair: culling alone; culling and the choice of estimator (the shaft test and
//!   the separation test); then each estimator on its own pairs only (contour integrals for
//!   empty shafts, area or projected sampling for the rest).
//!
//! Times are CPU time (the sum over the process's threads from `/proc/self/task/*/schedstat`,
//! in nanoseconds), not wall time: on a shared machine a thread waiting for a core is not
//! charged, so ratios within one run hold under load. A running thread's figure is brought
//! up to date at the scheduler's tick (a few milliseconds), which is why a stage is summed
//! over many blocks of a second or less each rather than read once per pair.

use std::hint::black_box;

use rayon::prelude::*;

use radiosity::formfactor::estimators::Route;
use radiosity::formfactor::{cull, estimate_pair, AreaSampling, Auto, Estimator, PairCull};
use radiosity::raytrace::{Packet16, RayPacket, VisibilityBatch, PACKET_WIDTH};
use radiosity::scene::Scene;

/// CPU seconds the process's threads have run so far (`None` without `/proc`).
pub fn cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let path = task.ok()?.path().join("schedstat");
        // A thread that ended between the listing and the read ran nothing since.
        if let Ok(text) = std::fs::read_to_string(path) {
            ns += text.split_whitespace().next()?.parse::<u64>().ok()?;
        }
    }
    Some(ns as f64 * 1e-9)
}

/// CPU seconds `f` takes, and its result.
pub fn cpu_timed<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let start = cpu_seconds().unwrap_or(0.0);
    let out = f();
    (cpu_seconds().unwrap_or(0.0) - start, out)
}

/// Rows per block of the interleaved replays: every stage runs on one block before the next
/// block, so a change of the machine's load over the run falls on every stage alike.
const BLOCK_ROWS: usize = 32;

/// A stage: what it does with one pair that passes [`cull`], returning a count to sum.
type Stage<'s> = &'s (dyn Fn(usize, usize) -> u64 + Sync);

/// CPU seconds of each stage over every pair the pass estimates, and the sum of what each
/// returned; the stages run block after block of rows ([`BLOCK_ROWS`]), each block through
/// every stage.
fn replay(scene: &Scene, stages: &[Stage]) -> Vec<(f64, u64)> {
    let n = scene.patches.len();
    let mut out = vec![(0.0, 0); stages.len()];
    for block in (0..n).step_by(BLOCK_ROWS) {
        let rows = block..(block + BLOCK_ROWS).min(n);
        for (stage, total) in stages.iter().zip(out.iter_mut()) {
            let (seconds, count) = cpu_timed(|| {
                rows.clone()
                    .into_par_iter()
                    .map(|i| {
                        let pi = &scene.patches[i];
                        let mut sum = 0;
                        for (j, pj) in scene.patches.iter().enumerate() {
                            if j != i && cull(pi, pj) == PairCull::Keep {
                                sum += stage(i, j);
                            }
                        }
                        sum
                    })
                    .sum::<u64>()
            });
            total.0 += seconds;
            total.1 += count;
        }
    }
    out
}

/// The stages of the `area` pass in CPU seconds, cumulative: each includes the ones before.
pub struct AreaStages {
    pub cull: f64,
    pub kernel: f64,
    pub fill: f64,
    pub accumulate: f64,
    /// The pair's whole ray loop as the estimator runs it: packets cast, weights added.
    pub cast: f64,
    /// The pair as the pass makes it: the estimator's estimate, its bar, the stored entry.
    pub pair: f64,
    /// Rays the replays generated (must be the pass's).
    pub rays: u64,
}

/// Replays the `area` pass's stages on `scene`; `estimator` is the pass's.
pub fn area_stages(scene: &Scene, area: &AreaSampling, estimator: &dyn Estimator) -> AreaStages {
    let cull = |_: usize, _: usize| 1;
    let kernel = |i: usize, j: usize| {
        let mut sums = [0.0f64; 16];
        let mut ends = glam::Vec3::ZERO;
        let mut rays = 0;
        area.for_each_ray(i, j, |r, o, dir, g| {
            sums[r] += g;
            ends += o + dir;
            rays += 1;
        });
        black_box((sums, ends));
        rays
    };
    let fill = |i: usize, j: usize| packets(area, i, j, false);
    let accumulate = |i: usize, j: usize| packets(area, i, j, true);
    let cast = |i: usize, j: usize| {
        let mut sums = [0.0f64; 16];
        let mut batch = VisibilityBatch::new(area.tracer());
        area.for_each_ray(i, j, |r, o, dir, g| {
            batch.push_ray(o, dir, 0.0, 1.0, g, r, &mut sums)
        });
        black_box(sums);
        batch.finish(&mut sums)
    };
    let pair = |i: usize, j: usize| black_box(estimate_pair(scene, estimator, i, j)).1;
    let t = replay(scene, &[&cull, &kernel, &fill, &accumulate, &cast, &pair]);
    AreaStages {
        cull: t[0].0,
        kernel: t[1].0,
        fill: t[2].0,
        accumulate: t[3].0,
        cast: t[4].0,
        pair: t[5].0,
        rays: t[1].1,
    }
}

/// Pair (i, j)'s rays written into packets of 16 as [`radiosity::raytrace::VisibilityBatch`]
/// does, never cast; with `accumulate`, each full packet's weights are then added as after a
/// cast where nothing was blocked. Returns the rays.
#[inline(never)]
fn packets(area: &AreaSampling, i: usize, j: usize, accumulate: bool) -> u64 {
    let mut packet = Packet16::new();
    let mut weights = [0.0f64; PACKET_WIDTH];
    let mut slots = [0u16; PACKET_WIDTH];
    let mut sums = [0.0f64; 16];
    let mut rays = 0;
    let mut flush = |packet: &mut Packet16, weights: &[f64], slots: &[u16], sums: &mut [f64]| {
        let len = packet.len();
        let blocked = black_box(0u16);
        if accumulate {
            for k in 0..len {
                if blocked & (1 << k) == 0 {
                    sums[slots[k] as usize] += weights[k];
                }
            }
        }
        black_box(&mut *packet);
        rays += len as u64;
        packet.clear();
    };
    area.for_each_ray(i, j, |r, o, dir, g| {
        let k = packet.len();
        weights[k] = g;
        slots[k] = r as u16;
        packet.push(o, dir, 0.0, 1.0);
        if packet.is_full() {
            flush(&mut packet, &weights, &slots, &mut sums);
        }
    });
    flush(&mut packet, &weights, &slots, &mut sums);
    black_box(sums);
    rays
}

/// The stages of the `auto` pass in CPU seconds and the pairs each route took.
pub struct AutoStages {
    /// Culling alone, over every pair.
    pub cull: f64,
    /// Culling and the route (shaft test, separation test) of every pair kept.
    pub route: f64,
    /// Culling, route, and the estimate of the route's pairs only, per [`ROUTES`] entry.
    pub estimate: [f64; 3],
    pub pairs: [u64; 3],
}

/// The routes in the order of [`AutoStages::estimate`].
pub const ROUTES: [Route; 3] = [Route::EmptyShaft, Route::Area, Route::Projected];

/// Replays the `auto` pass's stages on `scene`.
pub fn auto_stages(scene: &Scene, auto: &Auto) -> AutoStages {
    let cull = |_: usize, _: usize| 1;
    let route = |i: usize, j: usize| black_box(auto.route(i, j)) as u64;
    let only = |which: Route| {
        move |i: usize, j: usize| {
            if auto.route(i, j) != which {
                return 0;
            }
            black_box(estimate_pair(scene, auto, i, j));
            1
        }
    };
    let [empty, area, projected] = ROUTES.map(only);
    let t = replay(scene, &[&cull, &route, &empty, &area, &projected]);
    AutoStages {
        cull: t[0].0,
        route: t[1].0,
        estimate: [t[2].0, t[3].0, t[4].0],
        pairs: [t[2].1, t[3].1, t[4].1],
    }
}
