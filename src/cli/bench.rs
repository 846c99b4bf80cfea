//! `radiosity bench`: the engine's throughput next to raw Embree on the same rays and machine.
//!
//! Raw Embree is timed on exactly the occlusion segments the form factor pass casts,
//! regenerated from the same seeds into a buffer (untimed) and then queried with nothing else
//! in the loop: as single rays (`rtcOccluded1`) and as packets of 4, 8 and 16
//! (`rtcOccludedN`, the packets filled before the clock starts), on the same rayon threads as
//! the engine. `--method` picks the estimator (default `area`; `projected`, or `auto`, whose
//! empty-shaft pairs cast no rays). The engine figure is the whole form factor pass (culling,
//! sampling, kernel, rays) divided into its rays; the ratio is against the fastest raw variant.
//! Then the pass's CPU time is split into its stages, each replayed alone ([`split`]).

mod hierarchical;
mod split;

use std::time::Instant;

use anyhow::{bail, Context, Result};
use rayon::prelude::*;

use radiosity::formfactor::{
    build_estimator, compute, compute_hemicube, cull, samples_per_pair, AreaSampling, Auto,
    Estimator, EstimatorSettings, FormFactorMatrix, FormFactorStats, HemicubeOptions, Method,
    PairCull, Projected,
};
use radiosity::raytrace::{Packet16, Packet4, Packet8, RayPacket, RayScene, Segment, Tracer};
use radiosity::scene::Scene;
use radiosity::solve::{GaussSeidel, Jacobi, SolveParams, Solver, Start, System};

use super::args::BenchArgs;
use super::formfactors::load_scene;
use super::progress;

/// Segments buffered per batch of rows when replaying rays (about 100 MB of segments and
/// 170 MB of packets).
const BATCH_SEGMENTS: usize = 3_000_000;

pub fn run(args: &BenchArgs) -> Result<()> {
    if args.hierarchical {
        return hierarchical::run(args);
    }
    let scene = load_scene(&args.scene)?;
    let t = Instant::now();
    let tracer = Tracer::new(&scene).context("building the Embree scene")?;
    let build_seconds = t.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    say!(
        "scene        {} ({} patches, {} triangles)",
        scene.name,
        scene.patches.len(),
        tracer.ray_scene().triangle_count()
    );
    say!("threads      {threads}");
    say!("embree build {build_seconds:.3} s");

    if !matches!(args.method, Method::Area | Method::Projected | Method::Auto) {
        bail!("bench times area, projected or auto (not {})", args.method);
    }
    let settings = EstimatorSettings::new(args.samples, args.seed);
    let est = build_estimator(args.method, &scene, &tracer, &settings)
        .map_err(super::accuracy::estimator_in_flags)?;
    say!(
        "method       {} ({} samples per pair)",
        args.method,
        samples_per_pair(args.method, args.samples)
    );
    let est = est.as_ref();
    let bar = progress::bar("engine", scene.patches.len() as u64, args.quiet);
    let (engine_cpu, (matrix, stats)) = split::cpu_timed(|| compute(&scene, est, &|| bar.inc(1)));
    bar.finish_and_clear();
    let engine_rate = stats.rays_per_second();
    say!(
        "engine       {} rays in {:.3} s: {:.3} Mrays/s; {:.0} pairs/s ({} pairs, {} culled)",
        stats.rays,
        stats.seconds,
        engine_rate / 1e6,
        stats.pairs as f64 / stats.seconds,
        stats.pairs,
        stats.culled
    );
    if stats.unoccluded_without_rays > 0 {
        say!(
            "             {} pairs with an empty shaft solved without rays (not in the ray rate)",
            stats.unoccluded_without_rays
        );
    }

    let raw = replay(&scene, &tracer, est, args.quiet);
    let rate = |seconds: f64| raw.rays as f64 / seconds / 1e6;
    let packets: Vec<String> = PACKET_WIDTHS
        .iter()
        .zip(raw.packet_seconds)
        .map(|(w, s)| format!("rtcOccluded{w} {:.3} ({s:.3} s)", rate(s)))
        .collect();
    say!(
        "raw embree   {} rays, Mrays/s: rtcOccluded1 {:.3} ({:.3} s), {}",
        raw.rays,
        rate(raw.single_seconds),
        raw.single_seconds,
        packets.join(", ")
    );
    if raw.rays != stats.rays {
        say!(
            "warning: replayed {} rays, the pass cast {}",
            raw.rays,
            stats.rays
        );
    }
    let fastest = raw
        .packet_seconds
        .iter()
        .fold(raw.single_seconds, |m, &s| m.min(s));
    let raw_rate = raw.rays as f64 / fastest;
    let engine = Engine {
        cpu: engine_cpu,
        stats: &stats,
        embree16_cpu: raw.packet16_cpu,
    };
    match args.method {
        _ if split::cpu_seconds().is_none() => {
            say!("split        not measured: no per-thread CPU times (/proc/self/task)")
        }
        Method::Area => area_split(&scene, &tracer, est, args, &engine),
        Method::Auto => auto_split(&scene, &tracer, args, &engine),
        _ => {}
    }
    hemicube_rate(&scene, args.quiet)?;
    solver_rates(&scene, &matrix);
    let nnz = matrix.nnz().max(1);
    say!(
        "memory       peak {:.1} MiB; matrix {} nonzero, {:.1} bytes per nonzero",
        radiosity::machine::peak_memory_bytes().map_or(f64::NAN, |b| b as f64 / f64::from(1 << 20)),
        matrix.nnz(),
        matrix.memory_bytes() as f64 / nnz as f64
    );
    say!("ratio engine/raw: {:.2}", engine_rate / raw_rate);
    if raw.packet16_cpu > 0.0 && engine_cpu > 0.0 {
        say!(
            "ratio engine/raw rtcOccluded16, CPU time: {:.2}",
            raw.packet16_cpu / engine_cpu
        );
    }
    Ok(())
}

/// The whole pass as timed, for the splits.
struct Engine<'a> {
    /// CPU seconds of the pass (all threads).
    cpu: f64,
    stats: &'a FormFactorStats,
    /// CPU seconds of raw `rtcOccluded16` on the pass's segments.
    embree16_cpu: f64,
}

/// Nanoseconds per `count` of `seconds`.
fn ns_per(seconds: f64, count: u64) -> f64 {
    seconds * 1e9 / count.max(1) as f64
}

/// Prints the `area` pass's CPU time per ray split into its stages ([`split`]).
fn area_split(
    scene: &Scene,
    tracer: &Tracer,
    estimator: &dyn Estimator,
    args: &BenchArgs,
    engine: &Engine,
) {
    // One thread, a few milliseconds: wall time (a running thread's CPU time is only
    // brought up to date at the scheduler's tick).
    let t = Instant::now();
    let area = AreaSampling::new(scene, tracer, args.samples, args.seed);
    let points = t.elapsed().as_secs_f64();
    let s = split::area_stages(scene, &area, estimator);
    let rays = engine.stats.rays;
    if s.rays != rays {
        say!(
            "warning: the split replayed {} rays, the pass cast {rays}",
            s.rays
        );
    }
    let rows = [
        ("culling", s.cull),
        ("kernel", s.kernel - s.cull),
        ("packet fill", s.fill - s.kernel),
        ("accumulation", s.accumulate - s.fill),
        ("embree", s.cast - s.accumulate),
        ("pair finish", s.pair - s.cast),
        ("rows, matrix", engine.cpu - s.pair),
    ];
    say!("split        CPU ns per ray (each stage replayed alone on the same pairs)");
    for (name, seconds) in rows {
        say!(
            "  {name:<13} {:>7.2} ns  {:>5.1} %",
            ns_per(seconds, rays),
            100.0 * seconds / engine.cpu
        );
    }
    say!(
        "  {:<13} {:>7.2} ns  (the pass; its own work besides embree {:.2} ns)",
        "engine",
        ns_per(engine.cpu, rays),
        ns_per(engine.cpu - (s.cast - s.accumulate), rays)
    );
    say!(
        "  {:<13} {:>7.2} ns  (raw rtcOccluded16 on the same segments, packets filled beforehand)",
        "raw embree",
        ns_per(engine.embree16_cpu, rays)
    );
    say!(
        "  {:<13} {:>7.2} ns  (made once when the estimator is built, not in the pass)",
        "points",
        ns_per(points, rays)
    );
    pair_cost(engine, s.cull);
}

/// The pass's CPU time per pair against culling alone (the least a pair can cost).
fn pair_cost(engine: &Engine, cull: f64) {
    let pairs = engine.stats.pairs;
    say!(
        "per pair     {:.1} ns CPU, culling test alone {:.1} ns ({:.0}x)",
        ns_per(engine.cpu, pairs),
        ns_per(cull, pairs),
        engine.cpu / cull.max(f64::MIN_POSITIVE)
    );
}

/// Prints the `auto` pass's CPU time per pair split by stage and route ([`split`]).
fn auto_split(scene: &Scene, tracer: &Tracer, args: &BenchArgs, engine: &Engine) {
    // As `build_estimator` makes it without a target error.
    let settings = EstimatorSettings::new(args.samples, args.seed);
    let b = settings.budget;
    let auto = Auto::new(
        scene,
        settings.quadrature,
        Projected::new(scene, tracer, b, args.seed)
            .with_control_variate(settings.quadrature)
            .for_occupied_shafts(),
        Some(AreaSampling::new(scene, tracer, b.samples, args.seed)),
    );
    let s = split::auto_stages(scene, &auto);
    let pairs = engine.stats.pairs;
    let kept = pairs - engine.stats.culled;
    let route_each = (s.route - s.cull) / kept.max(1) as f64;
    say!("split        CPU per pair (each stage replayed alone on the same pairs)");
    say!(
        "  {:<22} {:>10.1} ns  {:>5.1} %  ({pairs} pairs)",
        "culling",
        ns_per(s.cull, pairs),
        100.0 * s.cull / engine.cpu
    );
    say!(
        "  {:<22} {:>10.1} ns  {:>5.1} %  ({kept} pairs kept)",
        "shaft and route",
        route_each * 1e9,
        100.0 * (s.route - s.cull) / engine.cpu
    );
    let names = [
        "contour (empty shaft)",
        "area sampling",
        "projected sampling",
    ];
    let mut estimated = 0.0;
    for ((name, &seconds), &route_pairs) in names.iter().zip(&s.estimate).zip(&s.pairs) {
        // The estimate repeats the route's tests: take them out once more.
        let seconds = seconds - s.route - route_each * route_pairs as f64;
        estimated += seconds;
        say!(
            "  {name:<22} {:>10.1} ns  {:>5.1} %  ({route_pairs} pairs)",
            ns_per(seconds, route_pairs),
            100.0 * seconds / engine.cpu,
        );
    }
    let rest = engine.cpu - s.route - estimated;
    say!(
        "  {:<22} {:>10.1} ns  {:>5.1} %",
        "rest (rows, matrix)",
        ns_per(rest, pairs),
        100.0 * rest / engine.cpu
    );
    pair_cost(engine, s.cull);
}

struct Replay {
    rays: u64,
    single_seconds: f64,
    /// Seconds for packets of 4, 8 and 16.
    packet_seconds: [f64; 3],
    /// CPU seconds (all threads) for packets of 16.
    packet16_cpu: f64,
}

/// Widths of the packets timed, in the order of [`Replay::packet_seconds`].
const PACKET_WIDTHS: [usize; 3] = [4, 8, 16];

/// Regenerates the pass's segments batch by batch and times raw Embree on them.
fn replay(scene: &Scene, tracer: &Tracer, est: &dyn Estimator, quiet: bool) -> Replay {
    let n = scene.patches.len();
    let mut out = Replay {
        rays: 0,
        single_seconds: 0.0,
        packet_seconds: [0.0; 3],
        packet16_cpu: 0.0,
    };
    let tracer_rays = tracer.ray_scene();
    let bar = progress::bar("raw embree", n as u64, quiet);
    let mut row = 0;
    while row < n {
        let mut batch: Vec<Segment> = Vec::new();
        while row < n && batch.len() < BATCH_SEGMENTS {
            let pi = &scene.patches[row];
            for (j, pj) in scene.patches.iter().enumerate() {
                if j != row && cull(pi, pj) == PairCull::Keep {
                    est.segments(row, j, &mut batch);
                }
            }
            row += 1;
            bar.inc(1);
        }
        out.rays += batch.len() as u64;
        let t = Instant::now();
        let hits: usize = batch
            .par_chunks(4096)
            .map(|c| {
                c.iter()
                    .filter(|s| tracer_rays.occluded(s.origin, s.dir, s.tnear, s.tfar))
                    .count()
            })
            .sum();
        out.single_seconds += t.elapsed().as_secs_f64();
        let timed = [
            time_packets::<Packet4>(tracer_rays, &batch),
            time_packets::<Packet8>(tracer_rays, &batch),
            time_packets::<Packet16>(tracer_rays, &batch),
        ];
        out.packet16_cpu += timed[2].2;
        for (k, (seconds, packet_hits, _)) in timed.into_iter().enumerate() {
            out.packet_seconds[k] += seconds;
            debug_assert_eq!(hits, packet_hits);
            std::hint::black_box(packet_hits);
        }
        std::hint::black_box(hits);
    }
    bar.finish_and_clear();
    out
}

/// Seconds `rtcOccludedN` takes over `segments` in packets of `P::WIDTH`, the blocked count
/// and the CPU seconds. The packets are filled before the clock starts: the timed loop is
/// Embree alone.
fn time_packets<P: RayPacket>(rays: &RayScene, segments: &[Segment]) -> (f64, usize, f64) {
    let mut packets: Vec<P> = segments
        .chunks(P::WIDTH)
        .map(|c| {
            let mut p = P::empty();
            for s in c {
                p.push(s.origin, s.dir, s.tnear, s.tfar);
            }
            p
        })
        .collect();
    let t = Instant::now();
    let (cpu, blocked) = split::cpu_timed(|| {
        packets
            .par_chunks_mut(256)
            .map(|c| {
                c.iter_mut()
                    .map(|p| rays.occluded_packet(p).count_ones() as usize)
                    .sum::<usize>()
            })
            .sum()
    });
    (t.elapsed().as_secs_f64(), blocked, cpu)
}

/// Hemicube rows (patches) per second at R = 128, one hemicube per patch.
fn hemicube_rate(scene: &Scene, quiet: bool) -> Result<()> {
    let opts = HemicubeOptions::default();
    let bar = progress::bar("hemicube", scene.patches.len() as u64, quiet);
    let (_, stats) = compute_hemicube(scene, &opts, &|| bar.inc(1))?;
    bar.finish_and_clear();
    say!(
        "hemicube     R = {}: {:.0} patches/s ({:.3} s)",
        opts.resolution,
        scene.patches.len() as f64 / stats.seconds,
        stats.seconds
    );
    Ok(())
}

/// Jacobi and Gauss-Seidel iterations per second on the matrix (green channel).
fn solver_rates(scene: &Scene, f: &FormFactorMatrix) {
    let area: Vec<f64> = scene.patches.iter().map(|p| p.area).collect();
    let rho: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| p.reflectance[1] as f64)
        .collect();
    let e: Vec<f64> = scene
        .patches
        .iter()
        .map(|p| std::f64::consts::PI * p.emission[1] as f64)
        .collect();
    let sys = System::new(f, &area, &rho, &e);
    let params = SolveParams {
        abs_tol: 0.0,
        rel_tol: 0.0,
        max_iters: 20,
        start: Start::Emission,
    };
    let mut parts = Vec::new();
    for solver in [&Jacobi as &dyn Solver, &GaussSeidel] {
        let t = Instant::now();
        let mut iterations = 0;
        let _ = solver.solve(&sys, &params, &mut |r| iterations = r.iteration);
        parts.push(format!(
            "{} {:.0} iterations/s",
            solver.name(),
            iterations as f64 / t.elapsed().as_secs_f64()
        ));
    }
    say!("solvers      {}", parts.join(", "));
}
