//! `--method auto`: the exact value where no occluder can intervene, projected sampling
//! elsewhere.
//!
//! Each pair's shaft ([`super::shaft`]) is tested first. An empty shaft means `V = 1` on the
//! whole pair, so the analytic value (Lambert's contour formula integrated over `i`) is the
//! answer, at no ray; it is counted as "unoccluded pairs solved without rays". Every other
//! pair goes to [`Projected`]. When [`all_shafts_empty`] holds (an empty convex room), the
//! pass needs no Embree scene at all: [`Auto::without_rays`] is built without a tracer.

use rayon::prelude::*;

use super::analytic::unoccluded_form_factor;
use super::counters::CounterCells;
use super::projected::Projected;
use super::quadrature::QuadratureOptions;
use super::shaft::Shafts;
use super::{cull, Counters, Estimate, Estimator, PairCull};
use crate::scene::Scene;

/// Analytic for empty shafts, [`Projected`] for the rest.
pub struct Auto<'a> {
    scene: &'a Scene,
    shafts: Shafts<'a>,
    quadrature: QuadratureOptions,
    /// `None` when built by [`Auto::without_rays`].
    projected: Option<Projected<'a>>,
    cells: CounterCells,
}

impl<'a> Auto<'a> {
    pub fn new(scene: &'a Scene, quadrature: QuadratureOptions, projected: Projected<'a>) -> Self {
        Auto {
            scene,
            shafts: Shafts::new(scene),
            quadrature,
            projected: Some(projected),
            cells: CounterCells::default(),
        }
    }

    /// `auto` with no tracer, for scenes where [`all_shafts_empty`] holds. A pair whose shaft
    /// does hold geometry is then treated as unoccluded and counted as
    /// `assumed_unoccluded`, as `--method analytic` does.
    pub fn without_rays(scene: &'a Scene, quadrature: QuadratureOptions) -> Self {
        Auto {
            scene,
            shafts: Shafts::new(scene),
            quadrature,
            projected: None,
            cells: CounterCells::default(),
        }
    }
}

/// True if every pair that passes [`cull`] has an empty shaft, so that no occlusion ray is
/// needed (stops at the first pair with geometry in its shaft).
pub fn all_shafts_empty(scene: &Scene) -> bool {
    let shafts = Shafts::new(scene);
    let n = scene.patches.len();
    (0..n).into_par_iter().all(|i| {
        let pi = &scene.patches[i];
        scene
            .patches
            .iter()
            .enumerate()
            .all(|(j, pj)| j == i || cull(pi, pj) == PairCull::Behind || shafts.is_empty(i, j))
    })
}

impl Estimator for Auto<'_> {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        if !self.shafts.is_empty(i, j) {
            match &self.projected {
                Some(p) => return p.estimate(i, j),
                None => self.cells.assumed(),
            }
        } else {
            self.cells.unoccluded();
        }
        let (pi, pj) = (&self.scene.patches[i], &self.scene.patches[j]);
        let (value, stderr) = unoccluded_form_factor(pi, pj, &self.quadrature);
        self.cells.stderr(stderr);
        Estimate {
            value,
            stderr,
            rays: 0,
        }
    }

    fn counters(&self) -> Counters {
        let a = self.cells.get();
        let p = self
            .projected
            .as_ref()
            .map(|p| p.counters())
            .unwrap_or_default();
        Counters {
            unoccluded_without_rays: a.unoccluded_without_rays,
            assumed_unoccluded: a.assumed_unoccluded,
            largest_stderr_left: a.largest_stderr_left.max(p.largest_stderr_left),
            ..p
        }
    }

    fn segments(&self, i: usize, j: usize, out: &mut Vec<crate::raytrace::Segment>) -> bool {
        match &self.projected {
            Some(p) if !self.shafts.is_empty(i, j) => {
                p.segments(i, j, out);
                true
            }
            _ => true,
        }
    }

    fn traces_rays(&self) -> bool {
        self.projected.is_some()
    }
}
