//! Checking a bake against a path-traced reference, judged by the reference's own noise.
//!
//! Both images are read from their EXR files ([`read`]): the main `R`, `G`, `B` channels and,
//! if present, the `stderr.R/G/B` layer (a path-traced reference always has one; a bake has
//! one with `--layers stderr`) and the `noise.R/G/B` layer, the part of `stderr` that is
//! independent between pixels. Differences are judged against the combined standard error
//! ([`blocks`]): per pixel and per channel `σ = sqrt(σ_ref² + σ_bake²)`; per block of
//! `block × block` pixels the independent parts add in quadrature and the rest (an error a
//! patch shows in all its pixels) linearly, `σ = sqrt(Σ n_p² + (Σ s_p)²) / N`.
//! A value is within `k` standard errors when `|bake − ref| ≤ k σ`; values with `σ = 0` and no
//! difference (background seen by both) are not judged. The heat map and the CSV ([`mod@write`])
//! show each block's relative error `|Y_bake / Y_ref − 1|` of the Rec. 709 luminance `Y`.

pub mod blocks;
pub mod read;
pub mod windows;
pub mod write;

use std::path::PathBuf;

pub use blocks::{compare, Block, Verification};
pub use read::{read_image, Image};
pub use windows::{window_stat, Window, WindowStat};
pub use write::{write_blocks_csv, write_heatmap};

/// How a bake is compared with a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerifyOptions {
    /// Side of the square blocks (pixels).
    pub block: u32,
    /// A value is within the reference's noise when it is within `k` combined standard errors.
    pub k: f64,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        VerifyOptions { block: 32, k: 3.0 }
    }
}

/// Why a verification did not run.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    #[error("the block side must be at least 1 pixel and k positive, got {block} and {k}")]
    Block { block: u32, k: f64 },
    /// A layer whose pixel count is not the image's.
    #[error("{0}")]
    Setting(String),
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: crate::output::OutputError,
    },
    #[error("{} is {}x{} but {} is {}x{}: a bake and its reference must have the same pixel grid (same camera and image size)", bake.display(), bake_size.0, bake_size.1, reference.display(), reference_size.0, reference_size.1)]
    Size {
        bake: PathBuf,
        bake_size: (u32, u32),
        reference: PathBuf,
        reference_size: (u32, u32),
    },
    #[error("{} has no `stderr` layer: a reference needs its error bars (write it with `radiosity pathtrace`)", .0.display())]
    NoReferenceError(PathBuf),
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}
