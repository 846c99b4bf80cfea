//! Hierarchical radiosity with clustering: links between nodes at any level, refined where
//! the light they carry may be wrong by more than `ε`, instead of one form factor per pair
//! of patches.
//!
//! The method of Hanrahan, Salzman & Aupperle (1991) with the clusters of Smits, Arvo &
//! Greenberg (1994) and Sillion (1995), built on this engine's estimators:
//! - `elements`: each input face is the root of an element tree, split on demand down to
//!   `min_element`;
//! - `clusters`: a binary box hierarchy over the faces, so that no link between every pair
//!   of faces is ever made;
//! - `links`: the link set, which applies itself to a radiosity vector (the operator);
//! - `oracle`: each link's form factor — exact by the contour integral where the shaft is
//!   empty, visibility by occlusion rays where it is not, conservative bounds for clusters —
//!   and its error;
//! - `gather`: gather / push-pull as an operator, solved by the engine's Jacobi;
//! - `driver`: alternates refinement and solve until no link needs refining;
//! - [`memory`]: what a run will need, estimated before anything is allocated;
//! - `leaves`: the leaves as a scene for rendering, without cracks at T-vertices;
//! - `closure`: each leaf's links summed to at most 1, and to 1 where its face sees only
//!   fronts of faces (a closed room), so the solve is a contraction and keeps energy;
//!
//! **Units of ε.** `Settings::epsilon` is relative to the receiver: a link is refined while
//! the radiosity it brings its receiver may be off by more than `ε` times the receiver's
//! current radiosity (its brightest channel), with an absolute floor of `ε ·`
//! [`FLOOR_FRACTION`] `·` the scene's mean radiosity so dark corners do not refine without
//! end (the memory limit still stops a run). The solver's relative tolerance `rel_tol` is a
//! fraction of the largest emitted radiosity: each solve stops when its true residual is at
//! most `max(abs_tol, rel_tol · max π L_e)`, the rule every solver shares.

pub(crate) mod closure;
pub(crate) mod clusters;
pub(crate) mod driver;
pub(crate) mod elements;
pub(crate) mod gather;
pub(crate) mod leaves;
pub(crate) mod links;
pub mod memory;
pub(crate) mod node;
pub(crate) mod oracle;
pub mod profile;

use crate::raytrace::Tracer;
use crate::scene::Scene;

pub use clusters::Clusters;
pub use elements::Elements;
pub use gather::{FaceData, GatherOperator};
pub use links::{LinkSet, Radiosity};
pub use memory::MemoryEstimate;

/// What can go wrong before or during a hierarchical run.
///
/// A refusal over a setting names it in the library's words ([`HierarchyNames::SETTINGS`]);
/// [`HierarchicalError::describe`] names it as the caller calls it (a command line, its
/// flags).
#[derive(Debug, thiserror::Error)]
pub enum HierarchicalError {
    #[error("{}", self.describe(&HierarchyNames::SETTINGS))]
    Epsilon(f64),
    #[error("{}", self.describe(&HierarchyNames::SETTINGS))]
    MinElement(f32),
    #[error("solver tolerances must be finite, non-negative and not both zero, got absolute {abs_tol} and relative {rel_tol}")]
    Tolerance { abs_tol: f64, rel_tol: f64 },
    #[error("{0} faces: more than a hierarchy can index")]
    TooManyFaces(usize),
    #[error("{}", self.describe(&HierarchyNames::SETTINGS))]
    TooManyElements(usize),
    #[error("{}", self.describe(&HierarchyNames::SETTINGS))]
    Memory { needed: u64, limit: u64 },
    #[error("{}", self.describe(&HierarchyNames::SETTINGS))]
    MemoryEstimate(Box<MemoryRefusal>),
    /// A run whose refinement must reach the size floor and would not fit the memory or
    /// would take more than [`memory::MAX_SECONDS`]: the estimate and the setting to change.
    #[error("{}", self.describe(&HierarchyNames::SETTINGS))]
    Unbounded(Box<Unbounded>),
    #[error("hierarchical solve")]
    Solve(#[from] crate::solve::SolveError),
}

/// What a message calls the settings a hierarchical run can be refused over.
#[derive(Clone, Copy, Debug)]
pub struct HierarchyNames<'a> {
    pub epsilon: &'a str,
    pub min_element: &'a str,
    pub max_memory: &'a str,
}

impl HierarchyNames<'static> {
    /// The settings' own names.
    pub const SETTINGS: HierarchyNames<'static> = HierarchyNames {
        epsilon: "the refinement tolerance ε",
        min_element: "the minimum element size",
        max_memory: "the memory limit",
    };
}

impl HierarchicalError {
    /// The error with its settings called by `names`; the variants that name no setting as
    /// their [`Display`](std::fmt::Display) has them.
    pub fn describe(&self, names: &HierarchyNames) -> String {
        let HierarchyNames {
            epsilon: eps,
            min_element: min,
            max_memory: mem,
        } = *names;
        match self {
            HierarchicalError::Epsilon(e) => {
                format!("{eps} must be a positive finite number, got {e}")
            }
            HierarchicalError::MinElement(m) => {
                format!("{min} must be a positive finite length, got {m}")
            }
            HierarchicalError::TooManyElements(n) => format!(
                "refinement made {n} elements: more than a hierarchy can index (raise {min} or {eps})"
            ),
            HierarchicalError::Memory { needed, limit } => format!(
                "refinement needs at least {needed} bytes for its links and elements, over the limit of {limit} bytes (raise {mem} or {eps})"
            ),
            HierarchicalError::MemoryEstimate(r) => r.describe(names),
            HierarchicalError::Unbounded(u) => u.describe(names),
            other => other.to_string(),
        }
    }
}

/// A run refused before refinement: its estimate, the limit, and the ε that would fit.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryRefusal {
    pub estimate: MemoryEstimate,
    pub limit: u64,
    pub epsilon: f64,
    /// The smallest ε (by factors of √10 up) whose estimate fits, if any.
    pub epsilon_fit: Option<f64>,
}

impl MemoryRefusal {
    /// The estimate, the limit and what would fit, with the settings called by `names`.
    pub fn describe(&self, names: &HierarchyNames) -> String {
        let HierarchyNames {
            epsilon: eps,
            min_element: min,
            max_memory: mem,
        } = *names;
        let e = &self.estimate;
        let head = format!(
            "at {eps} {} the run needs an estimated {} with no face split (about {} links; up to {} with every face split to {min}), over {mem} {}; ",
            self.epsilon,
            crate::machine::human_bytes(e.bytes),
            e.links,
            crate::machine::human_bytes(e.bytes_max),
            crate::machine::human_bytes(self.limit)
        );
        let tail = match self.epsilon_fit {
            Some(x) => format!("would fit: {eps} {x:.2e}, or fewer faces, or raise {mem}"),
            None => format!("no larger {eps} fits: use fewer faces or raise {mem}"),
        };
        head + &tail
    }
}

/// A run whose refinement reaches the size floor and would not fit the memory limit or
/// [`memory::MAX_SECONDS`]: where it reaches the floor, the estimate, and the way out.
#[derive(Clone, Debug, PartialEq)]
pub struct Unbounded {
    pub floor: Floor,
    /// Elements, links, bytes and seconds estimated where refinement reaches the floor.
    pub elements: u64,
    pub links: u64,
    pub bytes: u64,
    pub seconds: f64,
    pub min_element: f32,
    /// The memory limit (`None`: no limit) and the threads the time is estimated for.
    pub max_memory: Option<u64>,
    pub threads: usize,
}

/// Where refinement goes down to the minimum element, and what would bound it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Floor {
    /// Along every edge where faces meet; a minimum element of `fit` or more would fit.
    Edges { fit: f64 },
    /// Over every face: `epsilon` is below the calibrated range, which starts at `calibrated`.
    Faces { epsilon: f64, calibrated: f64 },
}

impl Unbounded {
    /// The estimate, the limits and the setting to change, called by `names`.
    pub fn describe(&self, names: &HierarchyNames) -> String {
        let HierarchyNames {
            epsilon: eps,
            min_element: min,
            max_memory: mem,
        } = *names;
        let limits = format!(
            "{} of {mem} and an hour on {} thread(s)",
            self.max_memory
                .map_or("no limit".into(), crate::machine::human_bytes),
            self.threads
        );
        let m = self.min_element;
        let (bytes, time) = (
            crate::machine::human_bytes(self.bytes),
            human_seconds(self.seconds),
        );
        match self.floor {
            Floor::Edges { fit } => format!(
                "with {min} {m:e} refinement goes down to it along every edge where faces meet (the light's error there does not shrink with the element): about {:.3e} elements and {:.3e} links, an estimated {bytes} and {time}, over {limits}; raise {min} (to {fit:.3e} or more)",
                self.elements as f64,
                self.links as f64,
            ),
            Floor::Faces { epsilon, calibrated } => format!(
                "at {eps} {epsilon:e} (below {calibrated:e}) refinement splits every face down to {min} {m:e}: up to {} elements and {:.3e} links, an estimated {bytes} and {time}, over {limits}; raise {eps} (to {calibrated:e} or more) or {min}",
                self.elements,
                self.links as f64,
            ),
        }
    }
}

/// The memory estimate of a run on `scene` ([`memory::estimate`]), or the refusal if its
/// figure for unsplit faces exceeds `settings.max_memory`; cheap (one pass over the faces), made before anything of
/// the hierarchy is allocated.
///
/// # Errors
/// [`HierarchicalError::MemoryEstimate`] with the estimate and what would fit.
pub fn check_memory_estimate(
    scene: &Scene,
    settings: &Settings,
) -> Result<MemoryEstimate, HierarchicalError> {
    let estimate = memory::estimate(scene, settings);
    match settings.max_memory {
        Some(limit) if estimate.bytes > limit => {
            Err(HierarchicalError::MemoryEstimate(Box::new(MemoryRefusal {
                estimate,
                limit,
                epsilon: settings.epsilon,
                epsilon_fit: memory::epsilon_that_fits(scene, settings, limit),
            })))
        }
        _ => check_floor(&estimate, settings).map(|()| estimate),
    }
}

/// Refuses a run whose refinement goes down to `min_element` (ε below the calibrated range,
/// or along the faces' shared edges) and would not fit the memory or would take more than
/// [`memory::MAX_SECONDS`], with the estimate and the setting to change.
fn check_floor(e: &MemoryEstimate, settings: &Settings) -> Result<(), HierarchicalError> {
    let limit = settings.max_memory.unwrap_or(u64::MAX);
    let over = |bytes: u64, links: u64| {
        let seconds = MemoryEstimate::seconds(links);
        (bytes > limit || seconds > memory::MAX_SECONDS).then_some(seconds)
    };
    let unbounded = |floor, elements: u64, links, bytes, seconds| {
        HierarchicalError::Unbounded(Box::new(Unbounded {
            floor,
            elements,
            links,
            bytes,
            seconds,
            min_element: settings.min_element,
            max_memory: settings.max_memory,
            threads: rayon::current_num_threads(),
        }))
    };
    if let Some(seconds) = over(e.edge_bytes, e.edge_links) {
        // The edge row shrinks as 1/min_element: the smallest one that fits both limits.
        let factor = (e.edge_bytes as f64 / limit as f64)
            .max(seconds / memory::MAX_SECONDS)
            .max(1.0);
        let fit = f64::from(settings.min_element) * factor * 1.1;
        return Err(unbounded(
            Floor::Edges { fit },
            e.edge_elements,
            e.edge_links,
            e.edge_bytes,
            seconds,
        ));
    }
    if settings.epsilon < memory::CALIBRATED_EPSILON {
        if let Some(seconds) = over(e.bytes_max, e.links_max) {
            let floor = Floor::Faces {
                epsilon: settings.epsilon,
                calibrated: memory::CALIBRATED_EPSILON,
            };
            return Err(unbounded(
                floor,
                e.elements_max,
                e.links_max,
                e.bytes_max,
                seconds,
            ));
        }
    }
    Ok(())
}

/// A duration for people: `3.2 h`.
fn human_seconds(s: f64) -> String {
    match s {
        s if s < 120.0 => format!("{s:.0} s"),
        s if s < 7200.0 => format!("{:.0} min", s / 60.0),
        s if s < 2.0 * 86400.0 => format!("{:.1} h", s / 3600.0),
        s if s < 3.0e9 => format!("{:.0} days", s / 86400.0),
        s => format!("{:.1e} years", s / 3.156e7),
    }
}

/// The absolute floor of the tolerance, as a fraction of the scene's mean radiosity: a
/// receiver darker than this refines as if it were this bright, so dark corners do not
/// refine without end.
pub const FLOOR_FRACTION: f64 = 0.1;

/// How a hierarchical run refines and solves.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Largest error a link may carry, as a fraction of what its receiver gets: a link is
    /// refined while the radiosity it may bring its receiver wrong (one bounce, brightest
    /// channel) exceeds `ε · max(B_receiver, FLOOR_FRACTION · B̄)`, `B̄` the scene's mean
    /// radiosity ([`FLOOR_FRACTION`]). Measured against the path tracer
    /// (`docs/hierarchical.md`): at 0.3, the default, the median 32×32 block is 2.6 % off on
    /// `generate room-clutter --patches 2500` and 4.6 % on the Cornell box; at 0.1, 2.2 % and
    /// 2.8 % in 5–15× the time.
    pub epsilon: f64,
    /// Elements whose longest edge is at most this are not split (scene units).
    pub min_element: f32,
    /// Occlusion rays per link with geometry in its shaft.
    pub rays: u32,
    pub seed: u64,
    /// Each solve stops when its true residual is at most
    /// `max(abs_tol, rel_tol · largest emitted radiosity)`.
    pub abs_tol: f64,
    /// See `abs_tol`.
    pub rel_tol: f64,
    pub max_iters: usize,
    /// Refinement passes at most (each followed by a solve).
    pub max_passes: usize,
    /// A run whose estimate ([`memory`]) exceeds this many bytes is refused before
    /// refinement ([`HierarchicalError::MemoryEstimate`]); refinement stops with
    /// [`HierarchicalError::Memory`] before its links and elements would take more (`None`:
    /// no limit).
    pub max_memory: Option<u64>,
}

impl Settings {
    /// Defaults for `scene`: ε = 0.3, elements down to [`default_min_element`].
    pub fn for_scene(scene: &Scene) -> Settings {
        Settings {
            epsilon: 0.3,
            min_element: default_min_element(scene),
            rays: 16,
            seed: 0,
            abs_tol: 0.0,
            rel_tol: 1e-6,
            max_iters: 10_000,
            max_passes: 12,
            max_memory: None,
        }
    }

    fn check(&self) -> Result<(), HierarchicalError> {
        if !(self.epsilon.is_finite() && self.epsilon > 0.0) {
            return Err(HierarchicalError::Epsilon(self.epsilon));
        }
        if !(self.min_element.is_finite() && self.min_element > 0.0) {
            return Err(HierarchicalError::MinElement(self.min_element));
        }
        let (abs_tol, rel_tol) = (self.abs_tol, self.rel_tol);
        if crate::solve::check_tolerances(abs_tol, rel_tol).is_err() || abs_tol.max(rel_tol) == 0.0
        {
            return Err(HierarchicalError::Tolerance { abs_tol, rel_tol });
        }
        Ok(())
    }
}

/// The default `--min-element`: one sixty-fourth of the longest side of the scene's box.
pub fn default_min_element(scene: &Scene) -> f32 {
    let (lo, hi) = scene.bounds();
    let side = (hi - lo).max_element();
    if side.is_finite() && side > 0.0 {
        side / 64.0
    } else {
        1.0
    }
}

/// Counts and times of one run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    pub passes: usize,
    pub stopped_at_max_passes: bool,
    /// Solver iterations over all passes.
    pub iterations: usize,
    pub rays: u64,
    /// (receiver, source) pairs whose form factor was evaluated (culled ones included).
    pub links_evaluated: u64,
    pub unoccluded_links: u64,
    pub sampled_links: u64,
    pub cluster_links: u64,
    /// Links still above ε with both ends at the size floor.
    pub floor_links: u64,
    /// Cluster links whose error bound alone had them refined, so cast no rays.
    pub unvalued_links: u64,
    /// Links from sources with no light, left unrefined.
    pub dark_source_links: u64,
    /// Links above ε left when the pass limit was reached.
    pub unrefined_links: u64,
    /// Faces with ρ = 0, given no links.
    pub black_receivers: u64,
    pub setup_seconds: f64,
    pub refine_seconds: f64,
    pub solve_seconds: f64,
    /// CPU time per phase and refinement's evaluations by kind ([`profile`]).
    pub profile: Box<profile::Profile>,
}

/// The error estimate of a run's radiosity, in units of the largest emitted radiosity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorEstimate {
    /// Area-weighted mean over faces of the one-bounce error the links may carry.
    pub mean: f64,
    /// Largest over leaves of the same.
    pub max: f64,
    /// `max / (1 − ρ_max)`: a bound over all bounces (infinite if some `ρ_max ≥ 1`).
    pub all_bounces: f64,
}

/// The result of a run: the hierarchy, its links and its radiosity.
pub struct Solution {
    pub faces: FaceData,
    pub elements: Elements,
    pub clusters: Clusters,
    pub links: LinkSet,
    pub b: Radiosity,
    pub stats: Stats,
    /// The largest emitted radiosity (1 for a dark scene): the unit of ε.
    pub e_max: f64,
}

/// Runs hierarchical radiosity on `scene` (the tracer casts the occlusion rays; without one
/// every link is treated as unoccluded).
pub fn solve_scene(
    scene: &Scene,
    tracer: Option<&Tracer>,
    settings: &Settings,
) -> Result<Solution, HierarchicalError> {
    driver::run(scene, tracer, settings)
}

impl Solution {
    /// Radiosity per input face: the area-weighted average of its leaves.
    pub fn face_radiosity(&self) -> Vec<[f64; 3]> {
        self.b.elements[..self.faces.e.len()].to_vec()
    }

    /// Per element, the direct part of its radiosity as the links carry it: `ρ K E`, the
    /// emitters' radiosity gathered over the same links the solve used (clusters showing
    /// their faces' emission towards the receiver). `B − ρ K E = E + ρ K (B − E)` is then
    /// the radiosity without its direct light, for the final gather.
    pub fn direct_radiosity(&self) -> Vec<[f64; 3]> {
        use crate::solve::Operator;
        let op = GatherOperator {
            links: &self.links,
            elements: &self.elements,
            clusters: &self.clusters,
            faces: &self.faces,
        };
        let items = &self.elements.items;
        let x: Vec<f64> = items
            .iter()
            .flat_map(|el| self.faces.e[el.face as usize])
            .collect();
        let mut out = vec![0.0; op.n()];
        op.apply(&x, &mut out);
        items
            .iter()
            .zip(out.chunks_exact(3))
            .map(|(el, k)| {
                let rho = self.faces.rho[el.face as usize];
                [0, 1, 2].map(|c| rho[c] * k[c])
            })
            .collect()
    }

    /// Every leaf element, face by face.
    pub fn leaves(&self) -> Vec<usize> {
        let mut out = Vec::new();
        for f in 0..self.faces.e.len() {
            self.elements.leaves_under(f, &mut out);
        }
        out
    }

    /// The error the links may carry (see [`ErrorEstimate`]): each link's transported-error
    /// bound with the final radiosity, pushed down the trees like light.
    pub fn error_estimate(&self) -> ErrorEstimate {
        let mut per_link = vec![[0.0; 3]; self.elements.len()];
        let b = &self.b;
        self.links.gather_with(&mut per_link, |l| {
            let at = self.elements.items[l.receiver as usize].centroid;
            let (bs, bm) = (
                b.seen_from(l.source, at, &self.clusters),
                b.max_of(l.source),
            );
            [0, 1, 2].map(|c| oracle::transported_error(l.kind, l.f, l.df, 1.0, bs[c], bm[c]))
        });
        let dark = FaceData {
            rho: self.faces.rho.clone(),
            e: vec![[0.0; 3]; self.faces.e.len()],
            normal: self.faces.normal.clone(),
        };
        let op = GatherOperator {
            links: &self.links,
            elements: &self.elements,
            clusters: &self.clusters,
            faces: &dark,
        };
        let err = op.push_pull(&per_link);
        let worst = |v: &[f64; 3]| v.iter().copied().fold(0.0, f64::max);
        let n = self.faces.e.len();
        let area: f64 = (0..n).map(|f| self.elements.items[f].area).sum();
        let mean = (0..n)
            .map(|f| self.elements.items[f].area * worst(&err.elements[f]))
            .sum::<f64>()
            / area.max(f64::MIN_POSITIVE);
        let max = self
            .leaves()
            .iter()
            .map(|&e| worst(&err.elements[e]))
            .fold(0.0, f64::max);
        let rho_max = self.faces.rho.iter().flatten().copied().fold(0.0, f64::max);
        let all = if rho_max < 1.0 {
            max / (1.0 - rho_max)
        } else {
            f64::INFINITY
        };
        ErrorEstimate {
            mean: mean / self.e_max,
            max: max / self.e_max,
            all_bounces: all / self.e_max,
        }
    }
}
