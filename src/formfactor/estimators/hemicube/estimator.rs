//! The hemicube behind [`Estimator`]: it sees a whole row at once, so it answers
//! [`Estimator::estimate_row`]; a single pair costs its whole row.

use std::sync::Mutex;

use super::{Buffers, HemicubeError, HemicubeOptions, HemicubePass};
use crate::formfactor::{Entry, Estimate, Estimator};
use crate::scene::Scene;

/// `--method hemicube`: rows from hemicubes at sample points of each patch, no rays.
pub struct HemicubeEstimator<'a> {
    pass: HemicubePass<'a>,
    /// Z-buffers to reuse across rows (one per thread at most is ever in use).
    pool: Mutex<Vec<Buffers>>,
}

impl<'a> HemicubeEstimator<'a> {
    /// # Errors
    /// Invalid `options` (see [`HemicubeOptions::validate`]), before any work.
    pub fn new(scene: &'a Scene, options: &HemicubeOptions) -> Result<Self, HemicubeError> {
        Ok(HemicubeEstimator {
            pass: HemicubePass::new(scene, options)?,
            pool: Mutex::new(Vec::new()),
        })
    }

    /// The underlying pass (its sample points, for `compare`).
    pub fn pass(&self) -> &HemicubePass<'a> {
        &self.pass
    }

    fn row(&self, i: usize) -> Vec<Entry> {
        let taken = self.pool.lock().ok().and_then(|mut p| p.pop());
        let mut buffers = taken.unwrap_or_else(|| self.pass.buffers());
        let row = self.pass.row(i, &mut buffers);
        if let Ok(mut p) = self.pool.lock() {
            p.push(buffers);
        }
        row
    }
}

impl Estimator for HemicubeEstimator<'_> {
    fn name(&self) -> &'static str {
        "hemicube"
    }

    fn estimate(&self, i: usize, j: usize) -> Estimate {
        let hit = self.row(i).into_iter().find(|e| e.j as usize == j);
        Estimate {
            value: hit.map_or(0.0, |e| f64::from(e.value)),
            stderr: hit.map_or(0.0, |e| f64::from(e.stderr)),
            rays: 0,
            replicates: None,
        }
    }

    fn estimate_row(&self, i: usize) -> Option<Vec<Entry>> {
        Some(self.row(i))
    }

    fn traces_rays(&self) -> bool {
        false
    }
}
