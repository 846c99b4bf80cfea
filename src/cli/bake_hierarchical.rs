//! `radiosity bake --method hierarchical`: the arguments made into the library's
//! [`radiosity::bake::bake_hierarchy`] (hierarchical radiosity with clustering instead of the
//! full form factor matrix, then the same render and outputs as every bake), and its summary
//! printed.

use anyhow::Result;

use radiosity::bake::{bake_hierarchy, write_outputs, BakedHierarchy, HierarchySettings};
use radiosity::formfactor::Method;
use radiosity::machine::{human_bytes, peak_memory_bytes};
use radiosity::solve::SolverKind;

use super::args::BakeArgs;
use super::bake::{config, in_flags, Progress};

pub fn run(args: &BakeArgs) -> Result<()> {
    let config = config(args, Method::default(), SolverKind::GaussSeidel)?;
    let hierarchy = HierarchySettings {
        epsilon: args.estimator.epsilon,
        min_element: args.estimator.min_element,
    };
    let baked =
        bake_hierarchy(&config, &hierarchy, &Progress::new(args.quiet)).map_err(in_flags)?;
    write_outputs(&config.outputs, &baked.files(&config))?;
    print_summary(&baked);
    let error = baked.solution.error_estimate();
    say!(
        "error        links may carry {:.2e} (area mean) / {:.2e} (worst leaf) of max E per bounce; all bounces <= {:.2e}",
        error.mean, error.max, error.all_bounces
    );
    say!(
        "render       {}x{}, {} spp, {:?} shading of {} leaves: {:.2} s",
        baked.camera.width,
        baked.camera.height,
        config.render.spp,
        config.render.shading,
        baked.leaves.patches.len(),
        baked.render_seconds
    );
    let estimate = &baked.estimate;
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

fn print_summary(baked: &BakedHierarchy) {
    let (scene, settings, sol) = (&baked.scene, &baked.settings, &baked.solution);
    let (load_seconds, render_seconds) = (baked.load_seconds, baked.render_seconds);
    let s = &sol.stats;
    let leaves = sol.leaves().len();
    say!(
        "scene        {} ({} faces, {} warnings)",
        scene.name,
        scene.patches.len(),
        scene.warnings.len()
    );
    say!(
        "hierarchical epsilon {} of each receiver's radiosity (max E {:.3e} W/m^2), min element {}",
        settings.epsilon,
        sol.e_max,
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
