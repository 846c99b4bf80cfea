//! An image to verify, read from an EXR: radiance and, when the file has one, its error bar.

use std::path::{Path, PathBuf};

use super::VerifyError;
use crate::output::{read_exr_channel, read_exr_summary};

/// Linear RGB radiance per pixel, rows from the top, with an optional standard error layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Where it came from (for messages).
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub value: Vec<[f32; 3]>,
    /// The `stderr` layer, if the file has one.
    pub stderr: Option<Vec<[f32; 3]>>,
}

fn rgb(path: &Path, prefix: &str) -> Result<Vec<[f32; 3]>, VerifyError> {
    let read = |c: &str| {
        read_exr_channel(path, &format!("{prefix}{c}")).map_err(|source| VerifyError::Read {
            path: path.to_path_buf(),
            source,
        })
    };
    let (r, g, b) = (read("R")?, read("G")?, read("B")?);
    Ok(r.iter()
        .zip(&g)
        .zip(&b)
        .map(|((r, g), b)| [*r, *g, *b])
        .collect())
}

/// The main `R`, `G`, `B` channels of `path` and its `stderr.R/G/B` layer if it has all three.
///
/// # Errors
/// A file that cannot be read or lacks the main channels.
pub fn read_image(path: &Path) -> Result<Image, VerifyError> {
    let summary = read_exr_summary(path).map_err(|source| VerifyError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let has = |c: &str| summary.channels.iter().any(|n| n == c);
    let stderr = if ["stderr.R", "stderr.G", "stderr.B"].iter().all(|c| has(c)) {
        Some(rgb(path, "stderr.")?)
    } else {
        None
    };
    Ok(Image {
        path: path.to_path_buf(),
        width: summary.width,
        height: summary.height,
        value: rgb(path, "")?,
        stderr,
    })
}
