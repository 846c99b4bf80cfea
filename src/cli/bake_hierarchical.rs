//! The summary of a hierarchical bake (`radiosity bake --method hierarchical`, or the
//! method chosen for a large scene): elements, links, rays, error, memory and times.

use radiosity::bake::{BakeConfig, Baked, HierarchyRun};
use radiosity::hierarchical::{HierarchicalError, HierarchyNames};
use radiosity::machine::{human_bytes, peak_memory_bytes};

/// The hierarchy's settings as the command line names them.
const FLAGS: HierarchyNames<'static> = HierarchyNames {
    epsilon: "--epsilon",
    min_element: "--min-element",
    max_memory: "--max-memory",
};

/// A hierarchical run's error, a setting it was refused over named by its flag; `what` is the
/// context the caller's error gave it.
pub(super) fn hierarchy_in_flags(e: HierarchicalError, what: &'static str) -> anyhow::Error {
    match e {
        HierarchicalError::Solve(_) | HierarchicalError::Tolerance { .. } => {
            anyhow::Error::from(e).context(what)
        }
        named => anyhow::anyhow!(named.describe(&FLAGS)).context(what),
    }
}

/// Prints what the hierarchy did and the files written.
pub(super) fn print_summary(config: &BakeConfig, baked: &Baked, run: &HierarchyRun) {
    print_hierarchy(baked, run);
    let error = run.solution.error_estimate();
    say!(
        "error        links may carry {:.2e} (area mean) / {:.2e} (worst leaf) of max E per bounce; all bounces <= {:.2e}",
        error.mean, error.max, error.all_bounces
    );
    if let Some(r) = &run.residual {
        let (passes, contraction, seconds) = (r.passes, r.contraction, r.seconds);
        let applied = config.hierarchy.residual.passes;
        let what = match applied {
            0 => "measured the error of the hierarchy's radiosity".to_string(),
            n => format!("corrected the leaves' radiosity {n} time(s) (last step contraction {contraction:.2})"),
        };
        say!("residual     {passes} pass(es) {what}: {seconds:.2} s");
    }
    if let Some(bar) = run.residual.as_ref().map(|r| &r.face_bar) {
        let (mut sum_a, mut sum_b, mut sum_s) = (0.0, 0.0, 0.0);
        for ((p, b), s) in baked.scene.patches.iter().zip(&baked.b).zip(bar) {
            sum_a += p.area;
            sum_b += p.area * b.iter().sum::<f64>();
            sum_s += p.area * s.iter().sum::<f64>();
        }
        if sum_a > 0.0 && sum_b > 0.0 {
            say!(
                "error bar    {:.2} % of the radiosity (area mean of the faces' bars)",
                100.0 * sum_s / sum_b
            );
        }
    }
    say!(
        "render       {}x{}, {} spp, {:?} shading of {} leaves{}: {:.2} s",
        baked.camera.width,
        baked.camera.height,
        config.render.spp,
        config.render.shading,
        run.leaves.patches.len(),
        baked
            .attributes
            .iter()
            .find(|(k, _)| k == "radiosity/gather")
            .map_or(String::new(), |(_, v)| format!(", final gather ({v})")),
        baked.render_seconds
    );
    let estimate = &run.estimate;
    let peak = peak_memory_bytes().map_or("unknown (no /proc/self/status)".into(), human_bytes);
    say!(
        "memory       peak {peak}; estimated before refinement {} with no face split ({} links), {} with every face split to the minimum ({} elements, {} links)",
        human_bytes(estimate.bytes),
        estimate.links,
        human_bytes(estimate.bytes_max),
        estimate.elements_max,
        estimate.links_max
    );
    for p in config.outputs.all() {
        say!("wrote        {}", p.display());
    }
}

fn print_hierarchy(baked: &Baked, run: &HierarchyRun) {
    let (scene, settings, sol) = (&baked.scene, &run.settings, &run.solution);
    let (load_seconds, render_seconds) = (run.load_seconds, baked.render_seconds);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The library names ε and the memory limit in words; the command line by their flags.
    #[test]
    fn a_refused_hierarchy_is_named_by_its_flags_only_on_the_command_line() {
        for e in [
            HierarchicalError::Epsilon(0.0),
            HierarchicalError::MinElement(-1.0),
            HierarchicalError::TooManyElements(7),
            HierarchicalError::Memory {
                needed: 2,
                limit: 1,
            },
        ] {
            let library = e.to_string();
            assert!(!library.contains("--"), "{library}");
            let cli = format!("{:#}", hierarchy_in_flags(e, "hierarchical radiosity"));
            assert!(
                cli.starts_with("hierarchical radiosity: ") && cli.contains("--"),
                "{cli}"
            );
        }
        let e = HierarchicalError::Epsilon(0.0);
        assert!(e
            .to_string()
            .starts_with("the refinement tolerance ε must be"));
        let cli = format!("{:#}", hierarchy_in_flags(e, "run"));
        assert_eq!(
            cli,
            "run: --epsilon must be a positive finite number, got 0"
        );
    }
}
