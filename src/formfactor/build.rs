//! Choosing an estimator: one function from `--method` and its settings to an [`Estimator`].

use super::adaptive::SampleBudget;
use super::analytic::Analytic;
use super::auto::Auto;
use super::projected::Projected;
use super::quadrature::QuadratureOptions;
use super::solid_angle::SolidAngle;
use super::{AreaSampling, Estimator, Method};
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// Everything an estimator needs besides the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings {
    pub budget: SampleBudget,
    pub seed: u64,
    /// Accuracy of the analytic values (empty shafts and `--method analytic`).
    pub quadrature: QuadratureOptions,
}

impl EstimatorSettings {
    /// `samples` per pair, no target error, default quadrature.
    pub fn new(samples: u32, seed: u64) -> Self {
        EstimatorSettings {
            budget: SampleBudget::fixed(samples),
            seed,
            quadrature: QuadratureOptions::default(),
        }
    }
}

/// Why an estimator cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    #[error("--min-samples {min} is larger than --max-samples {max}")]
    MinAboveMax { min: u32, max: u32 },
    #[error("method {0} has no adaptive refinement (--target-error)")]
    NoTarget(Method),
    #[error("method {0} is not built by build_estimator")]
    Unsupported(Method),
}

/// Builds the estimator for `method`, checking the settings first.
///
/// # Errors
/// [`EstimatorError::MinAboveMax`] for an inverted sample range with a target;
/// [`EstimatorError::NoTarget`] for `area` or `analytic` with a target error.
pub fn build_estimator<'a>(
    method: Method,
    scene: &'a Scene,
    tracer: &'a Tracer,
    s: &EstimatorSettings,
) -> Result<Box<dyn Estimator + 'a>, EstimatorError> {
    let b = s.budget;
    if b.target.is_some() {
        if b.min_samples > b.max_samples {
            return Err(EstimatorError::MinAboveMax {
                min: b.min_samples,
                max: b.max_samples,
            });
        }
        if matches!(method, Method::Area | Method::Analytic) {
            return Err(EstimatorError::NoTarget(method));
        }
    }
    Ok(match method {
        Method::Area => Box::new(AreaSampling::new(scene, tracer, b.samples, s.seed)),
        Method::SolidAngle => Box::new(SolidAngle::new(scene, tracer, b, s.seed)),
        Method::Projected => Box::new(Projected::new(scene, tracer, b, s.seed)),
        Method::Analytic => Box::new(Analytic::new(scene, s.quadrature)),
        Method::Auto => Box::new(Auto::new(
            scene,
            s.quadrature,
            Projected::new(scene, tracer, b, s.seed),
        )),
        #[allow(unreachable_patterns)]
        other => return Err(EstimatorError::Unsupported(other)),
    })
}

/// Point pairs (or points) per patch pair `method` actually uses for `samples` asked
/// (rounded up to whole replicates; 0 for `analytic`, which samples nothing).
pub fn samples_per_pair(method: Method, samples: u32) -> u32 {
    match method {
        Method::Analytic => 0,
        Method::Area => {
            let samples = samples.max(1);
            let r = super::montecarlo::REPLICATES.min(samples);
            r * samples.div_ceil(r).min(crate::sampling::MAX_STREAM_SAMPLES)
        }
        _ => SampleBudget::fixed(samples).samples_per_pair(),
    }
}
