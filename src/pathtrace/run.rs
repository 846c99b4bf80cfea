//! A path trace as a pipeline: configuration → scene with whole faces → Embree → camera →
//! image → files.

use std::time::Instant;

use super::config::{PathTraceConfig, PathTraceError, TraceOptions};
use super::emitters::Emitters;
use super::image::render_rows;
use super::integrator::Integrator;
use super::noise::{noise, Noise};
use crate::bake::{choose_camera, describe_camera};
use crate::output::{together, write_exr, write_preview_png, OutputError};
use crate::raytrace::Tracer;
use crate::render::{Camera, Frame};
use crate::scene::{self, LoadOptions, Scene};

/// Side of the blocks whose noise the summary reports.
pub const SUMMARY_BLOCK: u32 = 32;

/// A path-traced image and what it took.
#[derive(Clone, Debug)]
pub struct PathTraced {
    /// Layer 0 `rgb`: radiance (W m⁻² sr⁻¹); layer 1 `stderr`: standard error of each pixel.
    pub frame: Frame,
    /// Rays cast (camera, continuation and shadow rays).
    pub rays: u64,
    /// Paths traced (pixels × samples).
    pub paths: u64,
    pub seconds: f64,
    /// Noise per pixel and per [`SUMMARY_BLOCK`]-pixel block.
    pub noise: Noise,
}

/// Path traces `scene` (whose Embree scene is `tracer`) as `camera` sees it.
///
/// # Errors
/// Options out of range ([`TraceOptions::check`]).
pub fn render(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    opts: &TraceOptions,
) -> Result<PathTraced, PathTraceError> {
    render_observed(scene, tracer, camera, opts, &|| {})
}

/// [`render`], calling `row_done` once per finished image row (for a progress bar).
///
/// # Errors
/// Options out of range ([`TraceOptions::check`]).
pub fn render_observed(
    scene: &Scene,
    tracer: &Tracer,
    camera: &Camera,
    opts: &TraceOptions,
    row_done: &(dyn Fn() + Sync),
) -> Result<PathTraced, PathTraceError> {
    opts.check()?;
    let start = Instant::now();
    let emitters = Emitters::new(scene);
    let integrator = Integrator {
        scene,
        tracer,
        emitters: &emitters,
        max_segments: opts.max_depth.map_or(u32::MAX, |d| d.saturating_add(1)),
    };
    let size = (camera.width, camera.height);
    let stream = (opts.spp, opts.seed);
    let (frame, rays) = render_rows(&integrator, &camera.basis(), size, stream, row_done);
    let noise = noise(&frame, SUMMARY_BLOCK);
    Ok(PathTraced {
        paths: frame.pixel_count() as u64 * u64::from(opts.spp),
        frame,
        rays,
        seconds: start.elapsed().as_secs_f64(),
        noise,
    })
}

/// A finished `radiosity pathtrace`.
pub struct Run {
    pub scene: Scene,
    pub camera: Camera,
    pub traced: PathTraced,
    /// The EXR header's `radiosity/*` attributes.
    pub attributes: Vec<(String, String)>,
}

/// Validates `config`, loads the scene with whole faces (no patches needed), chooses the
/// camera as a bake would, and path traces. Nothing is written: see [`write_outputs`].
///
/// # Errors
/// A bad setting or output path, a scene that does not load or has no emitter, a bad camera.
pub fn run(config: &PathTraceConfig) -> Result<Run, PathTraceError> {
    run_observed(config, &|_, _| {}, &|| {})
}

/// [`run`], calling `ready` with the scene (its warnings are worth showing now) and the
/// camera before the image is traced, and `row_done` once per finished row.
///
/// # Errors
/// As [`run`].
pub fn run_observed(
    config: &PathTraceConfig,
    ready: &dyn Fn(&Scene, &Camera),
    row_done: &(dyn Fn() + Sync),
) -> Result<Run, PathTraceError> {
    config.validate()?;
    let scene = scene::load(&config.scene, &LoadOptions::default())?;
    if !scene.has_emitters() {
        return Err(PathTraceError::NoEmitters(config.scene.clone()));
    }
    let tracer = Tracer::new(&scene)?;
    let camera = choose_camera(&config.camera, &config.scene, &scene)?;
    ready(&scene, &camera);
    let traced = render_observed(&scene, &tracer, &camera, &config.trace, row_done)?;
    let attributes = attributes(config, &scene, &camera, &traced);
    Ok(Run {
        scene,
        camera,
        traced,
        attributes,
    })
}

/// `--max-depth` as written in the summary and the header.
pub fn describe_depth(max_depth: Option<u32>) -> String {
    max_depth.map_or("unbounded (Russian roulette)".into(), |d| {
        format!("{d} bounces")
    })
}

fn attributes(
    config: &PathTraceConfig,
    scene: &Scene,
    camera: &Camera,
    traced: &PathTraced,
) -> Vec<(String, String)> {
    let t = &config.trace;
    [
        ("scene", scene.name.clone()),
        ("method", "pathtrace".into()),
        ("spp", t.spp.to_string()),
        ("seed", t.seed.to_string()),
        ("max-depth", describe_depth(t.max_depth)),
        ("rays", traced.rays.to_string()),
        ("camera", describe_camera(camera)),
        ("units", "radiance, W m^-2 sr^-1".into()),
        (
            "stderr",
            "standard error of each pixel's mean over independent samples".into(),
        ),
    ]
    .into_iter()
    .map(|(k, v)| (format!("radiosity/{k}"), v))
    .collect()
}

/// Writes the EXR (radiance and `stderr` layers) and the preview if asked for, together or
/// not at all.
///
/// # Errors
/// The first file that cannot be written, naming it; nothing is left behind.
pub fn write_outputs(config: &PathTraceConfig, run: &Run) -> Result<(), PathTraceError> {
    let named = |path: &std::path::Path| {
        let path = path.to_path_buf();
        move |source: OutputError| PathTraceError::Write { path, source }
    };
    together(|| -> Result<(), PathTraceError> {
        let frame = &run.traced.frame;
        write_exr(&config.out, frame, &run.attributes, false).map_err(named(&config.out))?;
        if let Some(png) = &config.preview {
            write_preview_png(png, frame, f32::NAN).map_err(named(png))?;
        }
        Ok(())
    })
}
