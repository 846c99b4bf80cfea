//! An independent reference image: unbiased path tracing of a scene with the engine's own
//! semantics, and an honest error bar on every pixel.
//!
//! It is what a bake is checked against (`radiosity verify`), so it shares with the bake only
//! what must be the same for the two to be compared: the scene loader (with whole faces: no
//! patches are needed), the Embree scene and its rays ([`crate::raytrace::Tracer`]), and the
//! camera with its pixel grid ([`crate::bake::choose_camera`], [`crate::render::Camera`]). The
//! light transport is its own:
//!
//! - faces are one-sided: the front is counter-clockwise (the patch normal); seen from behind
//!   a face is black and reflects nothing, but blocks light;
//! - MTL `Ke` is the emitted radiance `L_e` of the front side, `Kd` the Lambertian
//!   reflectance ρ;
//! - `integrator`: next-event estimation on emitters picked by power (`emitters`),
//!   combined with cosine-weighted BSDF sampling (`lambertian`) by the power heuristic,
//!   and Russian roulette;
//! - [`image`]: each sample has its own counter-based stream (`stream`) keyed by (seed,
//!   pixel, sample), so the image is bit-identical for any thread count and the samples are
//!   independent: the `stderr` layer (sample standard deviation / √n) is an unbiased
//!   variance estimate of each pixel's mean; [`mod@noise`] summarises it per pixel and block.
//!
//! May use: scene, sampling, raytrace, render, output, and bake's camera and output checks.

pub mod config;
mod emitters;
pub mod image;
mod integrator;
mod lambertian;
pub mod noise;
mod run;
mod stream;

pub use config::{PathTraceConfig, PathTraceError, TraceOptions, DEFAULT_SPP, MAX_SPP};
pub use image::STDERR_LAYER;
pub use noise::{noise, Noise};
pub use run::{
    describe_depth, render, render_observed, run, run_observed, write_outputs, PathTraced, Run,
    SUMMARY_BLOCK,
};
