//! The integration suite: one test binary, a module per topic (links once).

mod support;

mod accuracy;
mod bake;
mod calibration;
mod cli;
mod compare;
mod formfactors;
mod fuzz_input;
mod generate;
mod gltf;
mod golden;
mod hemicube;
mod hierarchical;
mod hostile;
mod outputs;
mod pathtrace;
mod perf;
mod render;
mod report;
mod scene_input;
mod solve;
mod stress;
mod view3d;
