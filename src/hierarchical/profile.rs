//! Where a hierarchical run's time goes: its phases in CPU time, refinement's link
//! evaluations by what they turned out to be, and the rays each kind cast.
//!
//! Phases are timed in CPU time, the sum over the process's threads of
//! `/proc/self/task/*/schedstat`, read only between phases (a few dozen times a run), so a
//! thread waiting for a core on a shared machine is not charged. Inside refinement's link
//! evaluation each link is timed with the monotonic clock around its own work on the thread
//! that evaluates it (two clock reads, about 1 % of a cluster link); the kinds' shares of
//! those times divide the evaluation phase's CPU time ([`Profile::kind_cpu_seconds`]).
//! [`link_rays`] regenerates the rays the final links cast, for timing raw Embree on the
//! same scene (`radiosity bench --hierarchical`).

use super::links::Link;
use super::node::Node;
use super::oracle::Geometry;
use super::{Settings, Solution};
use crate::raytrace::{Segment, Tracer};
use crate::scene::Scene;

/// CPU seconds the process's threads have run so far (`None` without `/proc`).
pub fn cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let path = task.ok()?.path().join("schedstat");
        // A thread that ended between the listing and the read ran nothing since.
        if let Ok(text) = std::fs::read_to_string(path) {
            ns = ns.saturating_add(text.split_whitespace().next()?.parse::<u64>().ok()?);
        }
    }
    Some(ns as f64 * 1e-9)
}

/// A clock of CPU time for one phase after another.
pub(crate) struct PhaseClock {
    last: f64,
}

impl PhaseClock {
    pub fn start() -> PhaseClock {
        PhaseClock {
            last: cpu_seconds().unwrap_or(0.0),
        }
    }

    /// CPU seconds since the last call (or the start), added to `phase`.
    pub fn lap(&mut self, phase: &mut f64) {
        let now = cpu_seconds().unwrap_or(0.0);
        *phase += (now - self.last).max(0.0);
        self.last = now;
    }
}

/// What a link evaluation turned out to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Evaluated {
    /// `F = 0` for sure (behind a plane, clipped away): no link.
    Culled = 0,
    /// Element to element, empty shaft: the exact contour integral, no rays.
    Unoccluded = 1,
    /// Element to element, geometry in the shaft: contour integral, shaft test and rays.
    ShaftRays = 2,
    /// Element to cluster, its visibility by rays.
    Cluster = 3,
    /// Element to cluster, refined on its bound alone: no rays.
    ClusterBound = 4,
}

impl Evaluated {
    pub const ALL: [Evaluated; 5] = [
        Evaluated::Culled,
        Evaluated::Unoccluded,
        Evaluated::ShaftRays,
        Evaluated::Cluster,
        Evaluated::ClusterBound,
    ];

    /// How the profile names it.
    pub fn name(self) -> &'static str {
        match self {
            Evaluated::Culled => "culled",
            Evaluated::Unoccluded => "unoccluded exact",
            Evaluated::ShaftRays => "shaft rays",
            Evaluated::Cluster => "cluster rays",
            Evaluated::ClusterBound => "cluster bound only",
        }
    }
}

/// Evaluations of one [`Evaluated`] kind.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KindProfile {
    pub evaluations: u64,
    pub rays: u64,
    /// Seconds of the evaluating threads' clocks, summed (see the module docs).
    pub thread_seconds: f64,
}

/// A run's CPU seconds per phase and its evaluations by kind.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Profile {
    /// Root elements, clusters, the shafts' hierarchy.
    pub hierarchy_seconds: f64,
    /// The closure's rays: which faces are closed (`hierarchical::closure`).
    pub closure_seconds: f64,
    /// The cover test of every face and the splits of the partly covered ones.
    pub cover_seconds: f64,
    /// Refinement: evaluating new links (contour integrals, shaft tests, rays, bounds).
    pub evaluate_seconds: f64,
    /// Refinement: the decisions on each link and the splits of elements.
    pub decide_seconds: f64,
    /// Each pass's link set grouped by receiver and its rows' closure.
    pub link_set_seconds: f64,
    /// The gather / push-pull solves.
    pub solve_seconds: f64,
    /// Per [`Evaluated`] kind, in the order of [`Evaluated::ALL`].
    pub kinds: [KindProfile; 5],
}

impl Profile {
    /// The evaluation phase's CPU seconds that fall to `kind`, by its share of the threads'
    /// clocks.
    pub fn kind_cpu_seconds(&self, kind: Evaluated) -> f64 {
        let total: f64 = self.kinds.iter().map(|k| k.thread_seconds).sum();
        if total > 0.0 {
            self.evaluate_seconds * self.kinds[kind as usize].thread_seconds / total
        } else {
            0.0
        }
    }

    /// Every phase's CPU seconds, summed.
    pub fn total_seconds(&self) -> f64 {
        self.hierarchy_seconds
            + self.closure_seconds
            + self.cover_seconds
            + self.evaluate_seconds
            + self.decide_seconds
            + self.link_set_seconds
            + self.solve_seconds
    }
}

/// The occlusion rays that every `every`-th of the final links of `solution` cast when it
/// was evaluated (links through occupied shafts and cluster links), regenerated from the
/// same seeds, in link order. `scene`, `tracer` and `settings` must be the run's. Links
/// refined away during the run cast rays too; these are the same kind of rays on the same
/// scene.
pub fn link_rays(
    solution: &Solution,
    scene: &Scene,
    tracer: &Tracer,
    settings: &Settings,
    every: usize,
) -> Vec<Segment> {
    let order = &solution.clusters.order;
    let geo = Geometry::new(scene, Some(tracer), settings.rays, settings.seed, order);
    let mut out = Vec::new();
    for l in solution.links.links().iter().step_by(every.max(1)) {
        rays_of(&geo, solution, tracer, l, &mut out);
    }
    out
}

fn rays_of(geo: &Geometry, sol: &Solution, tracer: &Tracer, l: &Link, out: &mut Vec<Segment>) {
    use super::oracle::LinkKind;
    let r = l.receiver as usize;
    let p = &sol.elements.items[r];
    let mut push = |x, nx, y, ny| {
        out.push(tracer.segment(x, nx, y, ny));
        false
    };
    match (l.kind, l.source.node()) {
        (LinkKind::Sampled, Node::Element(q)) => {
            geo.element_rays(r, p, q, &sol.elements.items[q], &mut push);
        }
        (LinkKind::Cluster, Node::Cluster(k)) if l.df.is_finite() => {
            let cl = &sol.clusters.items[k];
            geo.cluster_rays(r, p, k, cl, &mut push);
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hierarchical::oracle::CLUSTER_RAYS;

    /// The kinds account for every evaluation and every ray of the run, the phases for at
    /// most the CPU time the run took, and the regenerated rays of the final links are at
    /// most `rays` per link through an occupied shaft and [`CLUSTER_RAYS`] per bounded
    /// cluster link (point pairs with zero kernel cast none), and fewer than the run cast.
    #[test]
    fn the_profile_accounts_for_every_evaluation_and_ray() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.obj");
        let options = crate::scene::LoadOptions {
            patch_size: Some(150.0),
        };
        let scene = crate::scene::load(&path, &options).expect("loads");
        let tracer = Tracer::new(&scene).expect("embree");
        let settings = Settings {
            epsilon: 0.3,
            min_element: 80.0,
            ..Settings::for_scene(&scene)
        };
        let before = cpu_seconds().expect("/proc");
        let sol = crate::hierarchical::solve_scene(&scene, Some(&tracer), &settings).expect("runs");
        let cpu = cpu_seconds().expect("/proc") - before;
        let (s, p) = (&sol.stats, &sol.stats.profile);
        let sum = |f: fn(&KindProfile) -> u64| p.kinds.iter().map(f).sum::<u64>();
        assert_eq!(sum(|k| k.evaluations), s.links_evaluated);
        assert_eq!(sum(|k| k.rays), s.rays);
        let kind = |k: Evaluated| p.kinds[k as usize];
        assert_eq!(kind(Evaluated::ClusterBound).evaluations, s.unvalued_links);
        assert_eq!(kind(Evaluated::ClusterBound).rays, 0);
        assert_eq!(kind(Evaluated::Unoccluded).rays, 0);
        assert!(kind(Evaluated::ShaftRays).evaluations >= s.sampled_links);
        assert!(
            p.total_seconds() > 0.0 && p.total_seconds() <= cpu + 0.05,
            "{p:?} {cpu}"
        );
        let bounded = sol
            .links
            .links()
            .iter()
            .filter(|l| l.kind == super::super::oracle::LinkKind::Cluster && l.df.is_finite())
            .count() as u64;
        let rays = link_rays(&sol, &scene, &tracer, &settings, 1).len() as u64;
        let sampled = s.sampled_links * u64::from(settings.rays);
        assert!(rays > 0 && rays <= sampled + bounded * u64::from(CLUSTER_RAYS));
        assert!(rays <= s.rays, "{rays} > {}", s.rays);
    }
}
