//! radiosity: form factors by Monte Carlo ray tracing (Embree 4) and hemicubes, sparse
//! iterative solvers, and HDR OpenEXR output for diffuse scenes.
//!
//! The modules follow the pipeline: [`scene`] (OBJ → patches) → [`sampling`] and
//! [`raytrace`] (points and visibility) → [`formfactor`] (the sparse matrix with error bars)
//! → `solve` (radiosity per patch) → [`render`] and [`output`] (images and files).

#![deny(unsafe_code)]

pub mod bake;
#[cfg(feature = "mpi")]
pub mod distributed;
pub mod formfactor;
pub mod geometry;
pub mod hierarchical;
pub mod machine;
pub mod matrix;
pub mod output;
pub mod pathtrace;
pub mod raytrace;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod solve;
pub mod tools;
// The tools by their short names: `radiosity::report` is `radiosity::tools::report`.
pub use tools::{compare, generate, report, stress};
