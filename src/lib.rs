//! radiosity: form factors by Monte Carlo ray tracing (Embree 4) and hemicubes, sparse
//! iterative solvers, and HDR OpenEXR output for diffuse scenes.

pub mod formfactor;
pub mod output;
pub mod raytrace;
pub mod sampling;
pub mod scene;
