//! The integration suite: one test binary, a module per topic (links once).

mod support;

mod accuracy;
mod bake;
mod cli;
mod compare;
mod formfactors;
mod generate;
mod gltf;
mod hemicube;
mod outputs;
mod perf;
mod render;
mod report;
mod scene_input;
mod solve;
mod stress;
mod view3d;
