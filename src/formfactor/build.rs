//! Choosing an estimator: one function from `--method` and its settings to an [`Estimator`].

use super::adaptive::SampleBudget;
use super::estimators::hemicube::{HemicubeError, HemicubeEstimator, HemicubeOptions};
use super::estimators::{
    all_shafts_empty, Analytic, AreaSampling, Auto, ExactVisibility, Projected, SolidAngle,
};
use super::{Estimator, Method, QuadratureOptions};
use crate::raytrace::Tracer;
use crate::scene::Scene;

/// Everything an estimator needs besides the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings {
    pub budget: SampleBudget,
    pub seed: u64,
    /// Accuracy of the analytic values (empty shafts and `--method analytic`).
    pub quadrature: QuadratureOptions,
    /// `--method hemicube`: resolution, points per patch, weights, orientation (its `seed`
    /// is the seed above).
    pub hemicube: HemicubeOptions,
}

impl EstimatorSettings {
    /// `samples` per pair, no target error, default quadrature.
    pub fn new(samples: u32, seed: u64) -> Self {
        EstimatorSettings {
            budget: SampleBudget::fixed(samples),
            seed,
            quadrature: QuadratureOptions::default(),
            hemicube: HemicubeOptions {
                seed,
                ..HemicubeOptions::default()
            },
        }
    }
}

/// Why an estimator cannot be built (in the settings' terms: the command line names its
/// flags).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    #[error(
        "the fewest samples per pair of a target error ({min}) are more than the most ({max})"
    )]
    MinAboveMax { min: u32, max: u32 },
    #[error("{0} samples per pair at most is more than the {max} the replicates' streams hold", max = super::adaptive::MOST_SAMPLES)]
    MaxTooLarge(u32),
    #[error("the fewest samples per pair of a target error must be at least 1")]
    NoMinSamples,
    #[error("a target error needs the solid-angle, projected, auto or exact-visibility method (not {0})")]
    NoTarget(Method),
    #[error("method {0} casts rays and needs an Embree scene")]
    NeedsTracer(Method),
    #[error("invalid hemicube settings")]
    Hemicube(#[from] HemicubeError),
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
    check_settings(method, s)?;
    let b = s.budget;
    Ok(match method {
        Method::Area => Box::new(AreaSampling::new(scene, tracer, b.samples, s.seed)),
        Method::SolidAngle => Box::new(SolidAngle::new(scene, tracer, b, s.seed)),
        Method::Projected => {
            Box::new(Projected::new(scene, tracer, b, s.seed).with_control_variate(s.quadrature))
        }
        Method::Analytic => Box::new(Analytic::new(scene, s.quadrature)),
        Method::Hemicube => Box::new(hemicube_estimator(scene, s)?),
        Method::ExactVisibility => Box::new(exact_visibility(scene, s)),
        Method::Auto => Box::new(
            Auto::new(
                scene,
                s.quadrature,
                Projected::new(scene, tracer, b, s.seed)
                    .with_control_variate(s.quadrature)
                    .for_occupied_shafts(),
                // Area sampling cannot refine toward a target: then projected takes every pair.
                b.target
                    .is_none()
                    .then(|| AreaSampling::new(scene, tracer, b.samples, s.seed)),
            )
            .with_exact_visibility(b.target),
        ),
    })
}

/// The exact-visibility estimator with the settings' quadrature and target error.
fn exact_visibility<'a>(scene: &'a Scene, s: &EstimatorSettings) -> ExactVisibility<'a> {
    ExactVisibility::new(scene, s.quadrature, s.budget.target)
}

/// The hemicube with the settings' seed.
fn hemicube_estimator<'a>(
    scene: &'a Scene,
    s: &EstimatorSettings,
) -> Result<HemicubeEstimator<'a>, EstimatorError> {
    let options = HemicubeOptions {
        seed: s.seed,
        ..s.hemicube
    };
    Ok(HemicubeEstimator::new(scene, &options)?)
}

/// The settings checks every estimator shares, callable before any work.
///
/// # Errors
/// A target error with a bad sample range or for a method that cannot refine; invalid
/// hemicube settings for the hemicube.
pub fn check_settings(method: Method, s: &EstimatorSettings) -> Result<(), EstimatorError> {
    let b = s.budget;
    if method == Method::Hemicube {
        s.hemicube.validate()?;
    }
    if b.target.is_some() {
        if b.min_samples == 0 {
            return Err(EstimatorError::NoMinSamples);
        }
        if b.min_samples > b.max_samples {
            return Err(EstimatorError::MinAboveMax {
                min: b.min_samples,
                max: b.max_samples,
            });
        }
        if b.max_samples > super::adaptive::MOST_SAMPLES {
            return Err(EstimatorError::MaxTooLarge(b.max_samples));
        }
        if matches!(method, Method::Area | Method::Analytic | Method::Hemicube) {
            return Err(EstimatorError::NoTarget(method));
        }
    }
    Ok(())
}

/// Whether `method` needs an Embree scene on `scene`: not for `analytic`, nor for `auto` when
/// every pair that passes culling has an empty shaft ([`all_shafts_empty`]), nor for the
/// hemicube (its own rasteriser).
pub fn needs_tracer(method: Method, scene: &Scene) -> bool {
    match method {
        Method::Analytic | Method::Hemicube | Method::ExactVisibility => false,
        Method::Auto => !all_shafts_empty(scene),
        _ => true,
    }
}

/// Builds the estimator for a method that [`needs_tracer`] says needs no Embree scene.
///
/// # Errors
/// As [`build_estimator`], and [`EstimatorError::NeedsTracer`] for a method that casts rays.
pub fn build_estimator_without_tracer<'a>(
    method: Method,
    scene: &'a Scene,
    s: &EstimatorSettings,
) -> Result<Box<dyn Estimator + 'a>, EstimatorError> {
    check_settings(method, s)?;
    Ok(match method {
        Method::Analytic => Box::new(Analytic::new(scene, s.quadrature)),
        Method::Auto => Box::new(Auto::without_rays(scene, s.quadrature)),
        Method::Hemicube => Box::new(hemicube_estimator(scene, s)?),
        Method::ExactVisibility => Box::new(exact_visibility(scene, s)),
        other => return Err(EstimatorError::NeedsTracer(other)),
    })
}

/// [`build_estimator`] with `tracer`, or [`build_estimator_without_tracer`] without one.
///
/// # Errors
/// As those two.
pub fn build_estimator_for<'a>(
    method: Method,
    scene: &'a Scene,
    tracer: Option<&'a Tracer>,
    s: &EstimatorSettings,
) -> Result<Box<dyn Estimator + 'a>, EstimatorError> {
    match tracer {
        Some(t) => build_estimator(method, scene, t, s),
        None => build_estimator_without_tracer(method, scene, s),
    }
}

/// Point pairs (or points) per patch pair `method` actually uses for `samples` asked
/// (rounded up to whole replicates; 0 for `analytic` and `exact-visibility`, which sample
/// nothing).
pub fn samples_per_pair(method: Method, samples: u32) -> u32 {
    match method {
        Method::Analytic | Method::ExactVisibility => 0,
        Method::Area => {
            let samples = samples.max(1);
            let r = super::adaptive::REPLICATES.min(samples);
            r * samples.div_ceil(r).min(crate::sampling::MAX_STREAM_SAMPLES)
        }
        _ => SampleBudget::fixed(samples).samples_per_pair(),
    }
}
