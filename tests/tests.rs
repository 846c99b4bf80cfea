//! The integration suite: one test binary, a module per topic (links once).

// Tests, benches and examples may use std's transcendental functions: they compute
// independent answers, not the engine's output (clippy.toml bans them in the library).
#![allow(clippy::disallowed_methods)]

mod support;

mod accuracy;
mod bake;
mod calibration;
mod cli;
mod compare;
mod covered;
mod default_bake;
mod default_camera;
mod exact_visibility;
mod far_coordinates;
mod formfactors;
mod full_gather;
mod fuzz_input;
mod gather;
mod generate;
mod gltf;
mod gltf_input;
mod golden;
mod hemicube;
mod hierarchical;
mod hierarchical_energy;
mod hostile;
mod interior;
mod obj_cross_check;
mod outputs;
mod pathtrace;
mod perf;
mod render;
mod report;
mod residual_bars;
mod scene_input;
mod solve;
mod stress;
mod view3d;
