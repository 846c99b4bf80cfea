//! `--method analytic`: Lambert's point-to-polygon formula integrated over patch `i`
//! ([`crate::geometry::unoccluded_form_factor`]), as if nothing could occlude: the exact
//! answer for pairs nothing can occlude, with the quadrature's error estimate as the error bar
//! and no rays.

use crate::formfactor::counters::CounterCells;
use crate::formfactor::{Counters, Estimate, Estimator};
use crate::geometry::{unoccluded_form_factor, QuadratureOptions};
use crate::raytrace::shaft::Shafts;
use crate::scene::Scene;

/// The unoccluded value of pair (i, j) as an estimate that cast no ray, its error bar
/// recorded in `cells` (`analytic`, and `auto` for empty shafts).
pub(crate) fn exact_estimate(
    scene: &Scene,
    i: usize,
    j: usize,
    opts: &QuadratureOptions,
    cells: &CounterCells,
) -> Estimate {
    let (value, stderr) = unoccluded_form_factor(&scene.patches[i], &scene.patches[j], opts);
    cells.stderr(stderr);
    Estimate {
        value,
        stderr,
        rays: 0,
        replicates: None,
    }
}

/// `--method analytic`: every pair as if nothing could occlude it (exact for scenes where
/// that holds, e.g. convex rooms); pairs whose shaft holds other geometry are counted, so a
/// run can say how many values may be too large.
pub struct Analytic<'a> {
    scene: &'a Scene,
    shafts: Shafts<'a>,
    opts: QuadratureOptions,
    cells: CounterCells,
}

impl<'a> Analytic<'a> {
    pub fn new(scene: &'a Scene, opts: QuadratureOptions) -> Self {
        Analytic {
            scene,
            shafts: Shafts::new(scene),
            opts,
            cells: CounterCells::default(),
        }
    }
}

impl Estimator for Analytic<'_> {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        if self.shafts.is_empty(i, j) {
            self.cells.unoccluded();
        } else {
            self.cells.assumed();
        }
        exact_estimate(self.scene, i, j, &self.opts, &self.cells)
    }

    fn counters(&self) -> Counters {
        self.cells.get()
    }

    fn traces_rays(&self) -> bool {
        false
    }
}
