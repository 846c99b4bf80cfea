//! `radiosity bake --method hierarchical`: hierarchical radiosity with clustering instead of
//! the full form factor matrix, then the same render and outputs as every bake.
//!
//! Input faces (or the patches of `--patch-size`) are the roots of the element trees. The
//! image renders the leaf elements; `--patches-out` keeps its meaning (one row per input
//! face, the area-weighted average of its leaves), `--leaves-out` adds one row per leaf, and
//! the EXR's `patch` layer holds leaf indices.

use std::time::Instant;

use anyhow::{bail, Context, Result};

use radiosity::bake::limits::default_max_memory;
use radiosity::hierarchical::{
    check_memory_estimate, default_min_element, solve_scene, Settings, Solution,
};
use radiosity::machine::{human_bytes, peak_memory_bytes};
use radiosity::raytrace::Tracer;
use radiosity::render::{self, RenderOptions};
use radiosity::scene::Scene;

use super::args::{BakeArgs, Layer, PatchSize};
use radiosity::bake::{choose_camera, describe_camera, write_outputs, BakeFiles};

use super::bake::{camera_choice, output_paths, setting_in_flags};
use super::formfactors::load_scene_unchecked;
use super::progress;

pub fn run(args: &BakeArgs) -> Result<()> {
    let outputs = output_paths(args);
    outputs.check(&args.scene.scene)?;
    let camera_choice = camera_choice(&args.camera);
    camera_choice
        .check()
        .map_err(|e| anyhow::anyhow!(setting_in_flags(&e)))?;
    if let Some(l) = args.layers.iter().find(|l| **l != Layer::Patch) {
        bail!("--layers {l:?} is not available with --method hierarchical (only patch)");
    }
    if args.bounces.is_some() {
        bail!("--bounces is not available with --method hierarchical");
    }
    let est = &args.estimator;
    let load_start = Instant::now();
    let scene = load_scene_unchecked(&args.scene, args.scene.patch_size.map(PatchSize::Fixed))?;
    let settings = Settings {
        epsilon: est.epsilon,
        min_element: est
            .min_element
            .unwrap_or_else(|| default_min_element(&scene)),
        seed: est.seed,
        abs_tol: args.abs_tol,
        rel_tol: args.tol,
        max_iters: args.max_iters,
        max_memory: Some(args.scene.max_memory.unwrap_or_else(default_max_memory)),
        ..Settings::for_scene(&scene)
    };
    // Refused here, before the ray tracer and the hierarchy take any memory.
    let estimate = check_memory_estimate(&scene, &settings).context("hierarchical radiosity")?;
    let tracer = Tracer::new(&scene).context("building the Embree scene")?;
    let camera = choose_camera(&camera_choice, &args.scene.scene, &scene)?;
    let load_seconds = load_start.elapsed().as_secs_f64();
    let bar = progress::spinner("hierarchical", args.quiet);
    bar.set_message("refining and solving");
    let sol = solve_scene(&scene, Some(&tracer), &settings).context("hierarchical radiosity")?;
    bar.finish_and_clear();

    let render_start = Instant::now();
    let (leaves, leaf_b) = sol.leaf_scene(&scene);
    let leaf_tracer = Tracer::new(&leaves).context("building the Embree scene of the leaves")?;
    let opts = RenderOptions {
        spp: args.spp,
        shading: args.shading.into(),
        seed: est.seed,
    };
    let frame = render::render(&leaves, &leaf_tracer, &camera, &opts, &[("rgb", &leaf_b)]);
    let render_seconds = render_start.elapsed().as_secs_f64();
    drop(leaf_tracer);

    let face_b = sol.face_radiosity();
    let error = sol.error_estimate();
    let attributes = vec![
        ("radiosity/scene".to_string(), scene.name.clone()),
        (
            "radiosity/patches".to_string(),
            scene.patches.len().to_string(),
        ),
        (
            "radiosity/elements".to_string(),
            leaves.patches.len().to_string(),
        ),
        ("radiosity/method".to_string(), "hierarchical".to_string()),
        (
            "radiosity/epsilon".to_string(),
            settings.epsilon.to_string(),
        ),
        (
            "radiosity/min-element".to_string(),
            settings.min_element.to_string(),
        ),
        ("radiosity/seed".to_string(), est.seed.to_string()),
        ("radiosity/camera".to_string(), describe_camera(&camera)),
        (
            "radiosity/units".to_string(),
            "radiance B/pi, W m^-2 sr^-1".to_string(),
        ),
    ];
    // The glTF holds the leaf elements, shaded as the image is.
    write_outputs(
        &outputs,
        &BakeFiles {
            frame: &frame,
            attributes: &attributes,
            camera: &camera,
            per_face: (&scene, &face_b, &[]),
            leaves: Some((&leaves, &leaf_b)),
            mesh: (&leaves, &leaf_b),
            patch_layer: args.layers.contains(&Layer::Patch),
            smooth: args.shading == super::args::ShadingArg::Smooth,
        },
    )?;
    print_summary(&scene, &settings, &sol, load_seconds, render_seconds);
    say!(
        "error        links may carry {:.2e} (area mean) / {:.2e} (worst leaf) of max E per bounce; all bounces <= {:.2e}",
        error.mean, error.max, error.all_bounces
    );
    say!(
        "render       {}x{}, {} spp, {:?} shading of {} leaves: {:.2} s",
        camera.width,
        camera.height,
        opts.spp,
        opts.shading,
        leaves.patches.len(),
        render_seconds
    );
    let peak = peak_memory_bytes().map_or("unknown (no /proc/self/status)".into(), human_bytes);
    say!(
        "memory       peak {peak}; estimated before refinement {} with no face split ({} links), {} with every face split to the minimum ({} elements, {} links)",
        human_bytes(estimate.bytes),
        estimate.links,
        human_bytes(estimate.bytes_max),
        estimate.elements_max,
        estimate.links_max
    );
    say!("wrote        {}", args.out.display());
    for p in [
        &args.preview,
        &args.patches_out,
        &args.leaves_out,
        &args.gltf,
    ]
    .into_iter()
    .flatten()
    {
        say!("wrote        {}", p.display());
    }
    Ok(())
}

fn print_summary(
    scene: &Scene,
    settings: &Settings,
    sol: &Solution,
    load_seconds: f64,
    render_seconds: f64,
) {
    let s = &sol.stats;
    let leaves = sol.leaves().len();
    say!(
        "scene        {} ({} faces, {} warnings)",
        scene.name,
        scene.patches.len(),
        scene.warnings.len()
    );
    say!(
        "hierarchical epsilon {} of max E ({:.3e} W/m^2), min element {}",
        settings.epsilon,
        settings.epsilon * sol.e_max,
        settings.min_element
    );
    say!(
        "elements     {} ({} leaves), {} clusters",
        sol.elements.len(),
        leaves,
        sol.clusters.items.len()
    );
    say!(
        "links        {}: {} unoccluded (exact), {} through occupied shafts ({} rays each), {} to clusters; {} evaluated",
        sol.links.len(),
        s.unoccluded_links,
        s.sampled_links,
        settings.rays,
        s.cluster_links,
        s.links_evaluated
    );
    say!(
        "             {} at the size floor, {} from dark sources left unrefined, {} black receivers without links{}",
        s.floor_links,
        s.dark_source_links,
        s.black_receivers,
        if s.stopped_at_max_passes {
            format!(", {} still above epsilon at the pass limit", s.unrefined_links)
        } else {
            String::new()
        }
    );
    say!("rays         {}", s.rays);
    say!(
        "passes       {} refinement passes, {} solver iterations",
        s.passes,
        s.iterations
    );
    say!(
        "time         load {:.2} s, setup {:.2} s, refine {:.2} s, solve {:.2} s, render {:.2} s",
        load_seconds,
        s.setup_seconds,
        s.refine_seconds,
        s.solve_seconds,
        render_seconds
    );
}
