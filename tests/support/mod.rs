//! Shared fixtures: shipped scenes, closed-form answers, running the CLI.

pub mod coverage;
pub mod exact;
pub mod hemisphere;
pub mod howell;
pub mod lambert;

use std::path::PathBuf;
use std::process::{Command, Output};

use radiosity::formfactor::{compute, AreaSampling, FormFactorMatrix, FormFactorStats};
use radiosity::raytrace::Tracer;
use radiosity::scene::{self, LoadOptions, Scene};

/// Path of a shipped scene.
pub fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.obj"))
}

/// Loads a shipped scene with whole faces as patches.
pub fn load(name: &str) -> Scene {
    scene::load(&scene_path(name), &LoadOptions::default()).expect("shipped scene loads")
}

/// Area-to-area form factors of `scene` at `samples` pairs per patch pair.
pub fn area_form_factors(
    scene: &Scene,
    samples: u32,
    seed: u64,
) -> (FormFactorMatrix, FormFactorStats) {
    let tracer = Tracer::new(scene).expect("embree scene");
    let est = AreaSampling::new(scene, &tracer, samples, seed);
    compute(scene, &est, &|| {})
}

/// Form factors of `scene` by `method` at `samples` per pair (fixed budget).
pub fn method_form_factors(
    scene: &Scene,
    method: radiosity::formfactor::Method,
    samples: u32,
    seed: u64,
) -> (FormFactorMatrix, FormFactorStats) {
    let tracer = Tracer::new(scene).expect("embree scene");
    let settings = radiosity::formfactor::EstimatorSettings::new(samples, seed);
    let est = radiosity::formfactor::build_estimator(method, scene, &tracer, &settings)
        .expect("estimator");
    compute(scene, est.as_ref(), &|| {})
}

/// Runs the built `radiosity` binary with `args` and extra environment.
pub fn run_cli(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_radiosity"));
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run radiosity")
}
