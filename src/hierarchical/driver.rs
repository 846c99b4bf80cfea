//! The driver: build the hierarchy, then alternate refinement and solve until no link needs
//! refining.
//!
//! Every input face with some reflectance starts with one link from the root cluster (faces
//! with `ρ = 0` gather nothing: their radiosity is their emission). A refinement pass takes
//! every link and, while its transported error ([`super::oracle::transported_error`] with the
//! source's current radiosity) exceeds `ε`, replaces it by links from the source to the
//! receiver's children or from the source's children to the receiver — whichever of the two
//! is larger and can still be split (elements down to the minimum size, clusters down to
//! faces). Links whose source gives no light are left as they are: they carry nothing, and
//! the next pass, after the solve, looks at them again. Decisions and new links are computed
//! in parallel waves; nodes are created in a fixed order between waves, so the result does
//! not depend on the thread count.

use std::time::Instant;

use rayon::prelude::*;

use super::clusters::Clusters;
use super::elements::Elements;
use super::gather::{solve_gather, FaceData, GatherOperator};
use super::links::{Link, LinkSet, Radiosity};
use super::node::{Node, NodeId, MAX_NODES};
use super::oracle::{transported_error, Eval, Geometry, LinkKind};
use super::profile::{Evaluated, PhaseClock, Profile};
use super::{HierarchicalError, Settings, Solution, Stats};
use crate::formfactor::covered;
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// What to do with one link this wave.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Decision {
    Keep,
    /// Too much error, but neither end can be split further.
    Floor,
    SplitReceiver,
    SplitSource,
}

struct State<'a> {
    geo: Geometry<'a>,
    faces: FaceData,
    elements: Elements,
    clusters: Clusters,
    min_element: f32,
    /// ε, a fraction of what the receiver gets.
    epsilon: f64,
    /// The receiver radiosity below which ε is taken of this instead: the absolute floor
    /// ([`super::FLOOR_FRACTION`] of the scene's mean radiosity, updated each pass).
    floor: f64,
    max_memory: Option<u64>,
    /// Per face: partly inside other geometry, so its pieces are tested when split.
    partly_covered: Vec<bool>,
    /// Per face: closed, its links' total form factor set to 1 ([`super::closure`]).
    closed: Vec<bool>,
    /// Cast no rays for cluster links sure to be refined ([`surely_refined`]); off only to
    /// test that the result is the same.
    skip_certain_rays: bool,
    /// The CPU clock of the phases ([`super::profile`]).
    clock: PhaseClock,
}

/// Runs the method on `scene` (see the module docs).
pub fn run(
    scene: &Scene,
    tracer: Option<&Tracer>,
    settings: &Settings,
) -> Result<Solution, HierarchicalError> {
    settings.check()?;
    if scene.patches.len() >= MAX_NODES {
        return Err(HierarchicalError::TooManyFaces(scene.patches.len()));
    }
    super::check_memory_estimate(scene, settings)?;
    refine_and_solve(scene, tracer, settings)
}

/// The run itself, once the settings and the memory estimate have passed; refinement still
/// stops with [`HierarchicalError::Memory`] if its links and elements outgrow the limit (the
/// estimate's links are calibrated, not a bound).
fn refine_and_solve(
    scene: &Scene,
    tracer: Option<&Tracer>,
    settings: &Settings,
) -> Result<Solution, HierarchicalError> {
    refine_and_solve_with(scene, tracer, settings, true)
}

/// [`refine_and_solve`], with or without the rays of cluster links sure to be refined.
fn refine_and_solve_with(
    scene: &Scene,
    tracer: Option<&Tracer>,
    settings: &Settings,
    skip_certain_rays: bool,
) -> Result<Solution, HierarchicalError> {
    let t0 = Instant::now();
    let mut clock = PhaseClock::start();
    let mut profile = Profile::default();
    let faces = face_data(scene);
    let e_max = faces.e.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
    let scale = if e_max > 0.0 { e_max } else { 1.0 };
    let (elements, clusters) = (Elements::roots(scene), Clusters::build(scene));
    let geo = Geometry::new(scene, tracer, settings.rays, settings.seed, &clusters.order);
    clock.lap(&mut profile.hierarchy_seconds);
    let closed = match tracer {
        Some(t) => super::closure::closed_faces(scene, t, settings.seed),
        None => vec![false; scene.patches.len()],
    };
    clock.lap(&mut profile.closure_seconds);
    let mut st = State {
        geo,
        faces,
        elements,
        clusters,
        min_element: settings.min_element,
        epsilon: settings.epsilon,
        floor: 0.0,
        max_memory: settings.max_memory,
        partly_covered: Vec::new(),
        closed,
        skip_certain_rays,
        clock,
    };
    let mut b = operator(&st, &LinkSet::default()).emission();
    uncover(&mut st, &mut b, settings.seed)?;
    st.clock.lap(&mut profile.cover_seconds);
    let mut stats = Stats {
        setup_seconds: t0.elapsed().as_secs_f64(),
        profile: Box::new(profile),
        ..Stats::default()
    };
    let mut initial = Vec::new();
    if let Some(root) = st.clusters.root {
        for f in 0..scene.patches.len() {
            if scene.patches[f].is_black() {
                stats.black_receivers += 1;
            } else {
                initial.push((f as u32, root));
            }
        }
    }
    let mut links = LinkSet::default();
    loop {
        st.floor = super::FLOOR_FRACTION * mean_radiosity(&st.elements, &st.faces, &b);
        let t = Instant::now();
        let (mut set, split) = refine(&mut st, links, &mut b, &initial, &mut stats)?;
        set.set_scale(super::closure::row_scale(&set, &st.elements, &st.closed));
        links = set;
        initial.clear();
        st.clock.lap(&mut stats.profile.link_set_seconds);
        stats.refine_seconds += t.elapsed().as_secs_f64();
        stats.passes += 1;
        let t = Instant::now();
        let info = solve_gather(
            &operator(&st, &links),
            &mut b,
            settings.abs_tol,
            settings.rel_tol,
            settings.max_iters,
        )?;
        st.clock.lap(&mut stats.profile.solve_seconds);
        stats.solve_seconds += t.elapsed().as_secs_f64();
        stats.iterations += info.iterations;
        if split == 0 {
            break;
        }
        if stats.passes >= settings.max_passes {
            stats.stopped_at_max_passes = true;
            break;
        }
    }
    count_final(&st, &links, &b, &mut stats);
    Ok(Solution {
        faces: st.faces,
        elements: st.elements,
        clusters: st.clusters,
        links,
        b,
        stats,
        e_max: scale,
    })
}

fn operator<'s>(st: &'s State, links: &'s LinkSet) -> GatherOperator<'s> {
    GatherOperator {
        links,
        elements: &st.elements,
        clusters: &st.clusters,
        faces: &st.faces,
    }
}

/// Reflectance and emitted radiosity per face.
pub fn face_data(scene: &Scene) -> FaceData {
    FaceData {
        rho: scene.reflectances(),
        e: scene.emitted_radiosity(),
        normal: scene.patches.iter().map(|p| p.normal.as_dvec3()).collect(),
    }
}

/// One refinement pass over `links` plus the `initial` (receiver, source) pairs; returns the
/// new link set and how many links were split.
fn refine(
    st: &mut State,
    links: LinkSet,
    b: &mut Radiosity,
    initial: &[(u32, NodeId)],
    stats: &mut Stats,
) -> Result<(LinkSet, usize), HierarchicalError> {
    let mut work = links.into_links();
    let mut unvalued = vec![false; work.len()];
    st.clock.lap(&mut stats.profile.link_set_seconds);
    let (new, flags) = evaluate(st, b, initial, stats);
    st.clock.lap(&mut stats.profile.evaluate_seconds);
    work.extend(new);
    unvalued.extend(flags);
    let mut kept = Vec::with_capacity(work.len());
    let mut split = 0;
    while !work.is_empty() {
        let decisions: Vec<Decision> = work.par_iter().map(|l| decide(st, b, l)).collect();
        let mut pairs = Vec::new();
        for ((l, d), &unvalued) in work.iter().zip(decisions).zip(&unvalued) {
            let r = l.receiver as usize;
            debug_assert!(!unvalued || !matches!(d, Decision::Keep | Decision::Floor));
            // A link left unvalued (its rays skipped, as it was sure to be refined) that
            // cannot be refined after all is valued now, as it would have been.
            match d {
                Decision::Keep | Decision::Floor => kept.push(valued(st, l, unvalued, stats)),
                Decision::SplitReceiver => match split_element(st, b, r)? {
                    Some(kids) => {
                        split += 1;
                        pairs.extend(kids.map(|c| (c as u32, l.source)));
                    }
                    None => kept.push(valued(st, l, unvalued, stats)),
                },
                Decision::SplitSource => {
                    let kids: Vec<NodeId> = match l.source.node() {
                        Node::Cluster(k) => st.clusters.items[k].children.to_vec(),
                        Node::Element(e) => match split_element(st, b, e)? {
                            Some(kids) => kids.map(NodeId::element).collect(),
                            None => Vec::new(),
                        },
                    };
                    if kids.is_empty() {
                        kept.push(valued(st, l, unvalued, stats));
                    } else {
                        split += 1;
                        pairs.extend(kids.into_iter().map(|s| (l.receiver, s)));
                    }
                }
            }
        }
        check_memory(st, kept.len() + work.len() + pairs.len())?;
        st.clock.lap(&mut stats.profile.decide_seconds);
        (work, unvalued) = evaluate(st, b, &pairs, stats);
        st.clock.lap(&mut stats.profile.evaluate_seconds);
    }
    Ok((LinkSet::new(kept, st.elements.len()), split))
}

/// Bytes per element: the element with its corners, and its radiosity and gathered sums.
const ELEMENT_BYTES: u64 =
    (std::mem::size_of::<super::elements::Element>() + 4 * 12 + 2 * 24) as u64;

/// Fails if `links` links (kept, in work and about to be evaluated) and the elements so far
/// would exceed the memory limit.
fn check_memory(st: &State, links: usize) -> Result<(), HierarchicalError> {
    let Some(limit) = st.max_memory else {
        return Ok(());
    };
    let link = std::mem::size_of::<Link>() as u64 + 1;
    let needed = (links as u64)
        .saturating_mul(link)
        .saturating_add((st.elements.len() as u64).saturating_mul(ELEMENT_BYTES));
    if needed > limit {
        return Err(HierarchicalError::Memory { needed, limit });
    }
    Ok(())
}

/// Splits of a partly covered face made before refinement, so that its open part is
/// told apart from the part inside other geometry (a face of 16 pieces after two).
const COVER_SPLITS: u32 = 2;

/// Finds the faces partly inside other geometry ([`crate::formfactor::covered`]) and splits
/// them [`COVER_SPLITS`] times (not below the size floor): averages over their trees then
/// leave out the covered pieces, so a face sends and shows the radiosity of its open part,
/// as the full matrix's rows divided by the open fraction do.
fn uncover(st: &mut State, b: &mut Radiosity, seed: u64) -> Result<(), HierarchicalError> {
    let Some(tracer) = st.geo.tracer else {
        return Ok(());
    };
    let open = covered::covered_fractions(st.geo.scene, tracer, seed);
    st.partly_covered = open.iter().map(|&a| a > 0.0 && a < 1.0).collect();
    for (f, &alpha) in open.iter().enumerate() {
        if alpha <= 0.0 {
            st.elements.items[f].open = false;
        }
        if !st.partly_covered[f] {
            continue;
        }
        let mut level = vec![f];
        for _ in 0..COVER_SPLITS {
            let mut next = Vec::new();
            for e in level {
                if st.elements.items[e].size > st.min_element {
                    if let Some(kids) = split_element(st, b, e)? {
                        next.extend(kids);
                    }
                }
            }
            level = next;
        }
    }
    Ok(())
}

/// Splits element `e` (children start with its radiosity); its children, or `None` if it
/// cannot be split. The children of a partly covered face are tested for cover.
fn split_element(
    st: &mut State,
    b: &mut Radiosity,
    e: usize,
) -> Result<Option<std::ops::Range<usize>>, HierarchicalError> {
    if !st.elements.split(e) {
        return Ok(None);
    }
    if st.elements.len() >= MAX_NODES {
        return Err(HierarchicalError::TooManyElements(st.elements.len()));
    }
    let kids = st.elements.items[e].children();
    let face = st.elements.items[e].face as usize;
    let parent_open = st.elements.items[e].open;
    if let (Some(tracer), true) = (st.geo.tracer, st.partly_covered.get(face) == Some(&true)) {
        let scene = st.geo.scene;
        let patch = &scene.patches[face];
        let flags: Vec<bool> = st.elements.items[kids.clone()]
            .par_iter()
            .map(|k| !covered::point_covered(scene, tracer, patch, k.centroid))
            .collect();
        for (k, open) in kids.clone().zip(flags) {
            st.elements.items[k].open = open;
        }
    } else {
        for k in kids.clone() {
            st.elements.items[k].open = parent_open;
        }
    }
    let v = b.elements[e];
    b.elements.resize(st.elements.len(), v);
    Ok(Some(kids))
}

/// New links for (receiver, source) pairs, culled ones dropped, in the pairs' order; with
/// each, whether it was left unvalued: a cluster link whose error bound alone will have it
/// refined in this pass ([`surely_refined`]) casts no rays, its value never being used.
fn evaluate(
    st: &State,
    b: &Radiosity,
    pairs: &[(u32, NodeId)],
    stats: &mut Stats,
) -> (Vec<Link>, Vec<bool>) {
    let done: Vec<Evaluation> = pairs
        .par_iter()
        .map(|&(r, s)| {
            let start = Instant::now();
            let found = evaluate_one(st, b, r, s);
            let nanos = u32::try_from(start.elapsed().as_nanos()).unwrap_or(u32::MAX);
            let rays = found.map_or(0, |(eval, _)| eval.rays);
            let link = found.map(|(eval, unvalued)| {
                let link = Link {
                    receiver: r,
                    source: s,
                    f: eval.f,
                    df: eval.df,
                    kind: eval.kind,
                };
                (link, unvalued)
            });
            (link, rays, nanos)
        })
        .collect();
    stats.links_evaluated += pairs.len() as u64;
    let (mut links, mut unvalued) = (
        Vec::with_capacity(done.len()),
        Vec::with_capacity(done.len()),
    );
    for (found, rays, nanos) in done {
        let kind = match found {
            None => Evaluated::Culled,
            Some((l, u)) => {
                links.push(l);
                unvalued.push(u);
                match (l.kind, u) {
                    (LinkKind::Unoccluded, _) => Evaluated::Unoccluded,
                    (LinkKind::Sampled, _) => Evaluated::ShaftRays,
                    (LinkKind::Cluster, false) => Evaluated::Cluster,
                    (LinkKind::Cluster, true) => Evaluated::ClusterBound,
                }
            }
        };
        let k = &mut stats.profile.kinds[kind as usize];
        k.evaluations += 1;
        k.rays += u64::from(rays);
        k.thread_seconds += f64::from(nanos) * 1e-9;
        stats.rays += u64::from(rays);
        stats.unvalued_links += u64::from(kind == Evaluated::ClusterBound);
    }
    (links, unvalued)
}

/// The link from `s` to element `r`, and whether it was left unvalued; `None` if culled.
fn evaluate_one(st: &State, b: &Radiosity, r: u32, s: NodeId) -> Option<(Eval, bool)> {
    let p = &st.elements.items[r as usize];
    match s.node() {
        Node::Element(q) => st
            .geo
            .element_link(r as usize, p, q, &st.elements.items[q])
            .map(|eval| (eval, false)),
        Node::Cluster(k) => {
            let refined = |df: f32, f_max: f64| {
                st.skip_certain_rays && surely_refined(st, b, r as usize, s, df, f_max)
            };
            let cl = &st.clusters.items[k];
            st.geo.cluster_link_unless(r as usize, p, k, cl, &refined)
        }
    }
}

/// One pair evaluated: its link (if not culled) and whether it was left unvalued, the rays
/// it cast and the nanoseconds it took.
type Evaluation = (Option<(Link, bool)>, u32, u32);

/// The link `l` with its value: if it was left `unvalued`, the full evaluation with its
/// rays (the same seeds, so the value it would have had).
fn valued(st: &State, l: &Link, unvalued: bool, stats: &mut Stats) -> Link {
    let (true, Node::Cluster(k)) = (unvalued, l.source.node()) else {
        return *l;
    };
    let (r, p) = (l.receiver as usize, &st.elements.items[l.receiver as usize]);
    let cl = &st.clusters.items[k];
    match st.geo.cluster_link(r, p, k, cl) {
        Some(eval) => {
            stats.rays += u64::from(eval.rays);
            Link {
                f: eval.f,
                df: eval.df,
                kind: eval.kind,
                ..*l
            }
        }
        None => *l,
    }
}

/// True if a cluster link into `receiver` from `source` with upper bound `df` and a value
/// of at most `f_max` will be refined ([`decide`] finds it above the tolerance) whatever its
/// rays find: the floor of its error ([`super::oracle::cluster_error_floor`]) already
/// exceeds the tolerance. The radiosity and tolerance are the ones [`decide`] reads later in
/// the same pass: within a pass `b` changes only by new elements' entries.
fn surely_refined(
    st: &State,
    b: &Radiosity,
    receiver: usize,
    source: NodeId,
    df: f32,
    f_max: f64,
) -> bool {
    let p = &st.elements.items[receiver];
    let rho = st.faces.rho[p.face as usize];
    let (bs, bm) = (
        b.seen_from(source, p.centroid, &st.clusters),
        b.max_of(source),
    );
    let floor = (0..3)
        .map(|c| super::oracle::cluster_error_floor(df, f_max, rho[c], bs[c], bm[c]))
        .fold(0.0, f64::max);
    floor > tolerance(st, b, receiver)
}

/// The area-weighted mean over the input faces of their brightest channel's radiosity.
fn mean_radiosity(elements: &Elements, faces: &FaceData, b: &Radiosity) -> f64 {
    let (mut sum, mut area) = (0.0, 0.0);
    for f in 0..faces.e.len() {
        let a = elements.items[f].area;
        sum += a * b.elements[f].iter().copied().fold(0.0, f64::max);
        area += a;
    }
    if area > 0.0 {
        sum / area
    } else {
        0.0
    }
}

/// The error a link into `receiver` may carry: `ε` times the receiver's current radiosity
/// (its brightest channel), or times the floor where the receiver is darker.
fn tolerance(st: &State, b: &Radiosity, receiver: usize) -> f64 {
    let own = b.elements[receiver].iter().copied().fold(0.0, f64::max);
    st.epsilon * own.max(st.floor)
}

/// Keep, refine which end, or at the floor (see the module docs).
fn decide(st: &State, b: &Radiosity, l: &Link) -> Decision {
    let p = &st.elements.items[l.receiver as usize];
    let rho = st.faces.rho[p.face as usize];
    let bs = b.seen_from(l.source, p.centroid, &st.clusters);
    let bm = b.max_of(l.source);
    let err = (0..3)
        .map(|c| transported_error(l.kind, l.f, l.df, rho[c], bs[c], bm[c]))
        .fold(0.0, f64::max);
    if err <= tolerance(st, b, l.receiver as usize) || err.is_nan() {
        return Decision::Keep;
    }
    let recv = (p.size, p.size > st.min_element);
    let src = match l.source.node() {
        Node::Cluster(k) => {
            let c = &st.clusters.items[k];
            ((c.hi - c.lo).length(), true)
        }
        Node::Element(e) => {
            let q = &st.elements.items[e];
            (q.size, q.size > st.min_element)
        }
    };
    match (recv.1, src.1) {
        (true, true) if src.0 > recv.0 => Decision::SplitSource,
        (true, _) => Decision::SplitReceiver,
        (false, true) => Decision::SplitSource,
        (false, false) => Decision::Floor,
    }
}

/// Final counts: links by kind, links at the size floor, links from dark sources.
fn count_final(st: &State, links: &LinkSet, b: &Radiosity, stats: &mut Stats) {
    for l in links.links() {
        match l.kind {
            LinkKind::Unoccluded => stats.unoccluded_links += 1,
            LinkKind::Sampled => stats.sampled_links += 1,
            LinkKind::Cluster => stats.cluster_links += 1,
        }
        match decide(st, b, l) {
            Decision::Floor => stats.floor_links += 1,
            Decision::Keep => {
                if b.max_of(l.source).iter().all(|&v| v <= 0.0) {
                    stats.dark_source_links += 1;
                }
            }
            _ => stats.unrefined_links += 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Patch;
    use glam::Vec3;

    /// Two facing unit squares, one emitting.
    fn plates() -> Scene {
        let sq = |id: u32, z: f32, flip: bool, radiance: f32| {
            let mut v = vec![
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(1.0, 1.0, z),
                Vec3::new(0.0, 1.0, z),
            ];
            if flip {
                v.reverse();
            }
            Patch::new(id, id, 0, v, [0.5; 3], [radiance; 3]).expect("valid square")
        };
        Scene::from_patches(
            "plates",
            vec!["a".into(), "b".into()],
            vec![sq(0, 0.0, false, 1.0), sq(1, 1.0, true, 0.0)],
        )
    }

    /// Skipping the rays of cluster links sure to be refined changes nothing but the rays
    /// cast: the same links, values and radiosity, bit for bit, and each skipped link saves
    /// its rays (less those valued after all, when their receiver could not be split).
    #[test]
    fn links_sure_to_be_refined_cast_no_rays_and_change_nothing() {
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
        let run =
            |skip| refine_and_solve_with(&scene, Some(&tracer), &settings, skip).expect("runs");
        let (all, skipped) = (run(false), run(true));
        assert_eq!(all.links.links(), skipped.links.links());
        assert_eq!(all.b.elements, skipped.b.elements);
        assert_eq!(all.stats.links_evaluated, skipped.stats.links_evaluated);
        assert_eq!(all.stats.unvalued_links, 0);
        let saved = all.stats.rays - skipped.stats.rays;
        let unvalued = skipped.stats.unvalued_links;
        assert!(unvalued > 0 && saved > 0, "{unvalued} links, {saved} rays");
        assert!(saved <= unvalued * u64::from(super::super::oracle::CLUSTER_RAYS));
    }

    #[test]
    fn refinement_still_stops_at_the_memory_limit() {
        let scene = plates();
        let settings = Settings {
            epsilon: 1e-6,
            min_element: 0.01,
            max_memory: Some(64 << 10),
            ..Settings::for_scene(&scene)
        };
        // The estimate refuses it first ...
        assert!(matches!(
            run(&scene, None, &settings),
            Err(HierarchicalError::MemoryEstimate(_))
        ));
        // ... and without it, refinement stops once links and elements pass 64 KiB.
        match refine_and_solve(&scene, None, &settings) {
            Err(HierarchicalError::Memory { needed, limit }) => {
                assert_eq!(limit, 64 << 10);
                assert!(needed > limit);
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("refinement did not stop"),
        }
    }
}
