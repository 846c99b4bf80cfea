//! Form factors: the [`Estimator`] interface, the estimators ([`estimators`]), and the pass
//! that runs one over every pair of patches ([`compute`]) into a [`FormFactorMatrix`].
//!
//! `F_ij` is the fraction of the power leaving patch `i` (diffusely) that arrives at patch
//! `j` (ARCHITECTURE.md §2). Every estimator implements [`Estimator`] for one pair (the
//! hemicube, which sees a whole row at once, for a row); [`compute`] runs one over all pairs
//! that can exchange light (rayon over rows) and stores an error bar with every entry.
//!
//! May use: `scene`, `sampling`, `geometry`, `raytrace`, `matrix`.

pub(crate) mod adaptive;
mod build;
mod counters;
pub mod covered;
pub mod estimators;
mod pass;
pub mod point_sets;
mod run;

pub use adaptive::{SampleBudget, TargetError, MOST_SAMPLES};
pub use build::{
    build_estimator, build_estimator_for, build_estimator_without_tracer, check_settings,
    needs_tracer, samples_per_pair, EstimatorError, EstimatorSettings,
};
pub use counters::Counters;
pub use estimators::hemicube::{self, compute_hemicube, HemicubeOptions};
pub use estimators::{
    all_shafts_empty, Analytic, AreaSampling, Auto, ExactVisibility, Projected, SolidAngle,
};
pub use pass::{
    compute, compute_rows, compute_rows_keeping, cull, estimate_pair, unresolved_bound,
    FormFactorStats, PairCull, DEFAULT_SAMPLES,
};
pub use run::{run_pass, Pass, PassOptions};
// The pass's output and its settings live with the matrix and the geometry; named here too.
pub use crate::geometry::QuadratureOptions;
pub use crate::matrix::{Entry, FormFactorMatrix};

use std::fmt;
use std::str::FromStr;

/// One estimated form factor with its standard error and the rays it cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    /// Standard error of `value` (NaN if the estimator cannot give one).
    pub stderr: f64,
    pub rays: u64,
    /// The replicates' means minus `value`, for an estimate that is the mean of
    /// [`crate::matrix::REPLICATES`] independent replicates (`None` otherwise, or when the error is
    /// not shown by the replicates at all, as for a pair with every ray blocked).
    pub replicates: Option<crate::matrix::Deviations>,
}

impl Estimate {
    /// The deviations of `means` (one per replicate) from their mean `value`, when there are
    /// [`crate::matrix::REPLICATES`] of them.
    pub fn deviations(means: &[f64], value: f64) -> Option<crate::matrix::Deviations> {
        (means.len() == crate::matrix::REPLICATES).then(|| {
            let mut d = [0.0f32; crate::matrix::REPLICATES];
            for (d, m) in d.iter_mut().zip(means) {
                *d = (m - value) as f32;
            }
            d
        })
    }
}

/// An estimator of `F_ij` for one pair of patches that passed culling.
pub trait Estimator: Sync {
    /// The name written to JSON as `"method"`.
    fn name(&self) -> &'static str;
    /// Estimates `F_ij` (`i ≠ j`).
    fn estimate(&self, i: usize, j: usize) -> Estimate;
    /// The whole of row `i` at once, for an estimator that sees a row together (the hemicube:
    /// one z-buffer gives every `j`): entries sorted by column, each with its error bar, no
    /// replicates, no rays. `None` (the default): the pass asks [`Estimator::estimate`] pair
    /// by pair.
    fn estimate_row(&self, _i: usize) -> Option<Vec<Entry>> {
        None
    }
    /// What the estimator counted over all pairs it estimated so far (none by default).
    fn counters(&self) -> Counters {
        Counters::default()
    }
    /// Appends the occlusion segments [`Estimator::estimate`] casts for (i, j) with a fixed
    /// budget, in order, for replaying exactly those rays through raw Embree (`bench`);
    /// false if the estimator cannot regenerate them.
    fn segments(&self, _i: usize, _j: usize, _out: &mut Vec<crate::raytrace::Segment>) -> bool {
        false
    }
    /// Whether the estimator holds an Embree scene to cast rays with (true by default).
    fn traces_rays(&self) -> bool {
        true
    }
}

/// The method `formfactors`, `bake` and `compare` use unless told otherwise: the most
/// accurate per second.
pub const DEFAULT_METHOD: Method = Method::Auto;

impl Default for Method {
    fn default() -> Self {
        DEFAULT_METHOD
    }
}

/// The form factor methods selectable with `--method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Area-to-area Monte Carlo with occlusion rays (ARCHITECTURE.md §3 estimator 1).
    Area,
    /// Points on i, directions uniform in j's solid angle (Arvo), one ray each.
    SolidAngle,
    /// Exact unoccluded value per point, visibility by cosine-weighted rays.
    Projected,
    /// Lambert's contour formula integrated over i, no rays (assumes no occlusion).
    Analytic,
    /// Analytic where the shaft is empty, projected elsewhere.
    Auto,
    /// Hemicubes at sample points of each patch, rasterised on the CPU (§3 estimator 4).
    Hemicube,
    /// Occluders' shadows subtracted exactly at each point of i (contour formula), adaptive
    /// cubature over i: a quadrature error bar, no rays.
    ExactVisibility,
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Method, String> {
        match s {
            "area" => Ok(Method::Area),
            "hemicube" => Ok(Method::Hemicube),
            "solid-angle" => Ok(Method::SolidAngle),
            "projected" => Ok(Method::Projected),
            "analytic" => Ok(Method::Analytic),
            "auto" => Ok(Method::Auto),
            "exact-visibility" => Ok(Method::ExactVisibility),
            other => Err(format!(
                "unknown form factor method '{other}' (known: area, solid-angle, projected, analytic, auto, hemicube, exact-visibility)"
            )),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::Area => "area",
            Method::SolidAngle => "solid-angle",
            Method::Projected => "projected",
            Method::Analytic => "analytic",
            Method::Auto => "auto",
            Method::Hemicube => "hemicube",
            Method::ExactVisibility => "exact-visibility",
        })
    }
}
