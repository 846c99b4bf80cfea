//! `--method auto`: the exact value where no occluder can intervene, projected sampling
//! elsewhere.
//!
//! Each pair's shaft ([`super::shaft`]) is tested first. An empty shaft means `V = 1` on the
//! whole pair, so the analytic value (Lambert's contour formula integrated over `i`) is the
//! answer, at no ray; it is counted as "unoccluded pairs solved without rays". Every other
//! pair goes to [`Projected`].

use super::analytic::unoccluded_form_factor;
use super::counters::CounterCells;
use super::projected::Projected;
use super::quadrature::QuadratureOptions;
use super::shaft::Shafts;
use super::{Counters, Estimate, Estimator};
use crate::scene::Scene;

/// Analytic for empty shafts, [`Projected`] for the rest.
pub struct Auto<'a> {
    scene: &'a Scene,
    shafts: Shafts<'a>,
    quadrature: QuadratureOptions,
    projected: Projected<'a>,
    cells: CounterCells,
}

impl<'a> Auto<'a> {
    pub fn new(scene: &'a Scene, quadrature: QuadratureOptions, projected: Projected<'a>) -> Self {
        Auto {
            scene,
            shafts: Shafts::new(scene),
            quadrature,
            projected,
            cells: CounterCells::default(),
        }
    }
}

impl Estimator for Auto<'_> {
    fn name(&self) -> &'static str {
        "auto"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        if !self.shafts.is_empty(i, j) {
            return self.projected.estimate(i, j);
        }
        self.cells.unoccluded();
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
        let (a, p) = (self.cells.get(), self.projected.counters());
        Counters {
            unoccluded_without_rays: a.unoccluded_without_rays,
            largest_stderr_left: a.largest_stderr_left.max(p.largest_stderr_left),
            ..p
        }
    }
}
