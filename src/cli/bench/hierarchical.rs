//! `radiosity bench --hierarchical`: where the hierarchical bake's time goes, and its rays
//! against raw Embree on the same scene.
//!
//! Runs the hierarchy with the bake's defaults (its solver tolerance, seed 0, the default
//! minimum element; `--epsilon` as the bake's) and prints its phases in CPU time, the link
//! evaluations of refinement by kind ([`radiosity::hierarchical::profile`]) and the rays
//! they cast. Then the rays of the final links (every k-th link, at most about
//! [`RAW_RAYS`] rays) are regenerated and cast again through raw `rtcOccluded1`, the call
//! the refinement makes, with nothing else in the loop: the refinement's rays at that rate
//! are what Embree costs it, the rest of its time is its own work.

use anyhow::{Context, Result};
use rayon::prelude::*;

use radiosity::hierarchical::profile::{link_rays, Evaluated, Profile};
use radiosity::hierarchical::{default_min_element, solve_scene, Settings, Stats};
use radiosity::raytrace::{Segment, Tracer};
use radiosity::scene::{self, LoadOptions, Scene};

use super::super::args::BenchArgs;
use super::split::cpu_timed;

/// About as many rays as the raw replay casts (32 bytes each in memory).
const RAW_RAYS: u64 = 4_000_000;

pub fn run(args: &BenchArgs) -> Result<()> {
    let options = LoadOptions {
        patch_size: args.scene.patch_size,
    };
    let scene =
        scene::load(&args.scene.scene, &options).map_err(super::super::bake::scene_in_flags)?;
    let tracer = Tracer::new(&scene).context("building the Embree scene")?;
    let settings = bake_settings(&scene, args);
    say!(
        "scene        {} ({} faces), {} threads",
        scene.name,
        scene.patches.len(),
        rayon::current_num_threads()
    );
    let t = std::time::Instant::now();
    let (cpu, solution) = cpu_timed(|| solve_scene(&scene, Some(&tracer), &settings));
    let solution = solution.map_err(|e| {
        super::super::bake_hierarchical::hierarchy_in_flags(e, "hierarchical radiosity")
    })?;
    let wall = t.elapsed().as_secs_f64();
    let s = &solution.stats;
    say!(
        "hierarchical epsilon {}, min element {}: {} elements, {} links, {} passes, {} solver iterations",
        settings.epsilon,
        settings.min_element,
        solution.elements.len(),
        solution.links.len(),
        s.passes,
        s.iterations
    );
    print_phases(&s.profile, cpu, wall);
    print_kinds(s);
    let every = every_kth(s);
    let rays = link_rays(&solution, &scene, &tracer, &settings, every);
    let raw = raw_seconds(&tracer, &rays);
    print_rays(s, &rays, raw, every);
    Ok(())
}

/// The settings `bake --method hierarchical` uses by default, ε from `--epsilon`.
fn bake_settings(scene: &Scene, args: &BenchArgs) -> Settings {
    let solve = radiosity::bake::SolveSettings::default();
    Settings {
        epsilon: args.epsilon,
        min_element: default_min_element(scene),
        seed: args.seed,
        abs_tol: solve.abs_tol,
        rel_tol: solve.tol,
        max_iters: solve.max_iters,
        ..Settings::for_scene(scene)
    }
}

fn print_phases(p: &Profile, cpu: f64, wall: f64) {
    let phases = [
        (
            "hierarchy (elements, clusters, shafts)",
            p.hierarchy_seconds,
        ),
        ("closure rays", p.closure_seconds),
        ("cover test", p.cover_seconds),
        ("refinement: link evaluation", p.evaluate_seconds),
        ("refinement: decisions and splits", p.decide_seconds),
        ("link sets and row closure", p.link_set_seconds),
        ("solve (gather, push-pull)", p.solve_seconds),
    ];
    say!("phases       CPU s (all threads), share of the run's {cpu:.2} s CPU, {wall:.2} s wall");
    for (name, seconds) in phases {
        say!(
            "  {name:<38} {seconds:>8.2} s  {:>5.1} %",
            100.0 * seconds / cpu
        );
    }
    say!(
        "  {:<38} {:>8.2} s  {:>5.1} %",
        "other",
        cpu - p.total_seconds(),
        100.0 * (cpu - p.total_seconds()) / cpu
    );
}

fn print_kinds(s: &Stats) {
    let p = &s.profile;
    say!(
        "evaluations  by kind: CPU s (the evaluation phase split by the threads' clocks per link)"
    );
    for kind in Evaluated::ALL {
        let k = &p.kinds[kind as usize];
        let seconds = p.kind_cpu_seconds(kind);
        say!(
            "  {:<20} {:>10} links {:>8.2} s  {:>7.2} us each  {:>11} rays",
            kind.name(),
            k.evaluations,
            seconds,
            seconds * 1e6 / k.evaluations.max(1) as f64,
            k.rays
        );
    }
}

/// Every how many final links the raw replay takes, for about [`RAW_RAYS`] rays.
fn every_kth(s: &Stats) -> usize {
    let per_link = s.rays as f64 / s.links_evaluated.max(1) as f64;
    let final_rays = per_link * (s.sampled_links + s.cluster_links) as f64;
    (final_rays / RAW_RAYS as f64).ceil().max(1.0) as usize
}

/// CPU seconds of raw `rtcOccluded1` on `rays`, on the same threads.
fn raw_seconds(tracer: &Tracer, rays: &[Segment]) -> f64 {
    let scene = tracer.ray_scene();
    let (cpu, blocked) = cpu_timed(|| {
        rays.par_chunks(4096)
            .map(|c| {
                c.iter()
                    .filter(|s| scene.occluded(s.origin, s.dir, s.tnear, s.tfar))
                    .count()
            })
            .sum::<usize>()
    });
    std::hint::black_box(blocked);
    cpu
}

fn print_rays(s: &Stats, rays: &[Segment], raw: f64, every: usize) {
    let p = &s.profile;
    let casting = [Evaluated::ShaftRays, Evaluated::Cluster];
    let cast_cpu: f64 = casting.iter().map(|&k| p.kind_cpu_seconds(k)).sum();
    let raw_per_ray = raw / rays.len().max(1) as f64;
    let embree = raw_per_ray * s.rays as f64;
    say!(
        "rays         {} in refinement: {:.2} Mrays/s over the CPU time of the evaluations that cast them ({:.2} s)",
        s.rays,
        s.rays as f64 / cast_cpu.max(f64::MIN_POSITIVE) / 1e6,
        cast_cpu
    );
    say!(
        "raw embree   rtcOccluded1 on {} rays of 1 in {every} final links: {:.2} Mrays/s CPU",
        rays.len(),
        1e-6 / raw_per_ray.max(f64::MIN_POSITIVE)
    );
    say!(
        "             refinement's rays at that rate: {embree:.2} CPU s, {:.1} % of link evaluation, {:.1} % of the evaluations that cast them",
        100.0 * embree / p.evaluate_seconds.max(f64::MIN_POSITIVE),
        100.0 * embree / cast_cpu.max(f64::MIN_POSITIVE)
    );
}
