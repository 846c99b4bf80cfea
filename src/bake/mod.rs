//! The bake as a library pipeline: scene → patches → form factors → solve → render → outputs.
//!
//! A [`BakeConfig`] says everything a bake needs, and [`BakeConfig::new`] gives the defaults
//! of `radiosity bake`; [`BakeConfig::validate`] checks it once, before any work (settings,
//! camera, outputs against inputs and each other), with typed [`SettingError`]s that name
//! settings, not flags. [`bake`] is the one orchestrator: it reads the scene once, picks the
//! full matrix or the hierarchy when none is asked for ([`choose_method`]), runs that method's
//! stages and returns a [`Baked`] for either: the image and the radiosity per patch, with what
//! the method did ([`MethodRun`]). [`write_outputs`] writes the EXR and every other output
//! asked for, all together or none. The command line only builds the configuration from its
//! arguments, names the flags in errors and prints the summary.
//!
//! May use: every pipeline folder (scene, formfactor, matrix, solve, render, output).

mod baked;
mod camera;
mod choice;
mod config;
mod hierarchy;
pub mod limits;
mod outputs;
mod pipeline;
mod residual;
mod run;

pub use baked::{Baked, HierarchyRun, MatrixRun, MethodRun, ResidualRun};
pub use camera::{choose_camera, describe_camera, CameraChoice};
pub use choice::{
    choose_bake_method, choose_method, describe_choice, BakeMethod, MethodChoice,
    AUTO_HIERARCHICAL_ABOVE,
};
pub use config::{
    BakeConfig, BakeError, Gather, ImageDimension, Layers, OutputCheck, OutputPaths, PatchSize,
    ResultTable, SettingError, SolveSettings, BAKE_QUADRATURE, DEFAULT_BOUNCE_LAYERS,
    DEFAULT_PATCH_FRACTION, DEFAULT_SAMPLES, MAX_BOUNCE_LAYERS,
};
pub use hierarchy::{HierarchySettings, DEFAULT_EPSILON};
pub use limits::PassLimits;
pub use outputs::{write_outputs, BakeFiles, LeafTable};
pub use pipeline::bake;
pub use residual::{
    check_leaves, correct_leaves, face_means, Corrected, LeafCheck, ResidualSettings,
    DEFAULT_RESIDUAL_PASSES,
};
pub use run::{
    add_error_bar, finish, light, load_whole, matrix_patches, max_residual, prepare,
    prepare_patches, uncover, wants_stderr, Covered, Found, Lit, Observer, Prepared, StageSeconds,
};
