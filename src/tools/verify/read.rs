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
    /// The `stderr` layer, if the file has one: each pixel's whole error bar.
    pub stderr: Option<Vec<[f32; 3]>>,
    /// The part of `stderr` that is independent from pixel to pixel (sampling noise of the
    /// pixel's own estimate): the `noise` layer if the file has one, all of `stderr` for a
    /// path-traced image (header `radiosity/method = pathtrace`), else none. The rest of
    /// `stderr` is shared with neighbouring pixels (a patch's or leaf's error is the same in
    /// every pixel that shows it).
    pub noise: Option<Vec<[f32; 3]>>,
}

/// The EXR layer holding the independent part of a bake's `stderr`.
pub const NOISE_LAYER: &str = "noise";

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

/// The main `R`, `G`, `B` channels of `path`, its `stderr.R/G/B` layer and its `noise.R/G/B`
/// layer if it has all three of each (see [`Image::noise`]).
///
/// # Errors
/// A file that cannot be read or lacks the main channels.
pub fn read_image(path: &Path) -> Result<Image, VerifyError> {
    let summary = read_exr_summary(path).map_err(|source| VerifyError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let has = |c: &str| summary.channels.iter().any(|n| n == c);
    let layer = |name: &str| -> Result<Option<Vec<[f32; 3]>>, VerifyError> {
        match ["R", "G", "B"].iter().all(|c| has(&format!("{name}.{c}"))) {
            true => rgb(path, &format!("{name}.")).map(Some),
            false => Ok(None),
        }
    };
    let stderr = layer("stderr")?;
    let path_traced = summary
        .attributes
        .iter()
        .any(|(k, v)| k == "radiosity/method" && v == "pathtrace");
    let noise = match layer(NOISE_LAYER)? {
        Some(noise) => Some(noise),
        None if path_traced => stderr.clone(),
        None => None,
    };
    Ok(Image {
        path: path.to_path_buf(),
        width: summary.width,
        height: summary.height,
        value: rgb(path, "")?,
        stderr,
        noise,
    })
}
