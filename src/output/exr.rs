//! OpenEXR output of a rendered [`Frame`]: linear f32 radiance, every layer, patch ids and
//! run metadata in one single-part file, plus readers for checking what was written.
//!
//! Channel layout (all in one part, ZIP-compressed scan lines, lossless):
//! - layer 0 as the unnamed main image `R`, `G`, `B` (f32);
//! - every other layer `name` as `name.R`, `name.G`, `name.B` (f32), the OpenEXR layer
//!   naming convention that viewers show as separate layers;
//! - optionally the patch ids as one **u32** channel `patch.id` (`u32::MAX` = background);
//! - each `(name, value)` attribute as a string (`string` type) header attribute. Values are
//!   stored as UTF-8 bytes.

use std::collections::HashSet;
use std::path::Path;

use exr::image::read::read_first_flat_layer_from_file;
use exr::meta::header::standard_names;
use exr::prelude::{
    AnyChannel, AnyChannels, AttributeValue, Encoding, FlatSamples, Image, Layer, LayerAttributes,
    MetaData, Text, WritableImage,
};

use super::{check_frame, write_atomically, OutputError};
use crate::render::Frame;

/// Name of the patch-id channel.
pub const PATCH_ID_CHANNEL: &str = "patch.id";

/// What an EXR file holds, without its pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExrSummary {
    pub width: u32,
    pub height: u32,
    /// Channel names in file order (alphabetical).
    pub channels: Vec<String>,
    /// The string-valued custom header attributes, sorted by name.
    pub attributes: Vec<(String, String)>,
}

/// Writes `frame` to `path` atomically (see the module docs for the layout).
pub fn write_exr(
    path: &Path,
    frame: &Frame,
    attributes: &[(String, String)],
    include_patch_id: bool,
) -> Result<(), OutputError> {
    check_frame(path, frame)?;
    let mut channels = layer_channels(path, frame, include_patch_id)?;
    if include_patch_id {
        if frame.patch_id.len() != frame.pixel_count() {
            return Err(OutputError::Frame {
                path: path.to_path_buf(),
                reason: format!(
                    "patch ids cover {} pixels, expected {}",
                    frame.patch_id.len(),
                    frame.pixel_count()
                ),
            });
        }
        let ids = FlatSamples::U32(frame.patch_id.clone());
        channels.push(AnyChannel::new(PATCH_ID_CHANNEL, ids));
    }
    let layer_attributes = LayerAttributes {
        other: header_attributes(path, attributes)?,
        ..LayerAttributes::default()
    };
    let size = (frame.width as usize, frame.height as usize);
    let layer = Layer::new(
        size,
        layer_attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let image = Image::from_layer(layer);
    write_atomically(path, |out| {
        image
            .write()
            .to_buffered(out)
            .map_err(|source| OutputError::Exr {
                path: path.to_path_buf(),
                source,
            })
    })
}

/// The RGB channels of every layer, after checking the layer names.
fn layer_channels(
    path: &Path,
    frame: &Frame,
    include_patch_id: bool,
) -> Result<Vec<AnyChannel<FlatSamples>>, OutputError> {
    let mut seen = HashSet::new();
    let mut channels = Vec::with_capacity(3 * frame.layers.len() + 1);
    for (k, (name, pixels)) in frame.layers.iter().enumerate() {
        let prefix = if k == 0 {
            String::new()
        } else {
            check_layer_name(path, name, include_patch_id, &mut seen)?;
            format!("{name}.")
        };
        for (ch, suffix) in ["R", "G", "B"].iter().enumerate() {
            let samples = FlatSamples::F32(pixels.iter().map(|p| p[ch]).collect());
            let text = Text::from_slice_unchecked(format!("{prefix}{suffix}").as_bytes());
            channels.push(AnyChannel::new(text, samples));
        }
    }
    Ok(channels)
}

fn check_layer_name(
    path: &Path,
    name: &str,
    include_patch_id: bool,
    seen: &mut HashSet<String>,
) -> Result<(), OutputError> {
    let reason = if name.is_empty() {
        Some("layers after the first need a name")
    } else if name.contains('\0') {
        Some("layer names cannot contain NUL")
    } else if name.len() > 240 {
        Some("layer names are limited to 240 bytes")
    } else if include_patch_id && name == "patch" {
        Some("`patch` is reserved for the patch-id channel")
    } else if !seen.insert(name.to_string()) {
        Some("two layers have this name")
    } else {
        None
    };
    match reason {
        Some(r) => Err(OutputError::Frame {
            path: path.to_path_buf(),
            reason: format!("layer `{name}`: {r}"),
        }),
        None => Ok(()),
    }
}

/// The attributes as EXR string attributes, rejecting names the format reserves.
fn header_attributes(
    path: &Path,
    attributes: &[(String, String)],
) -> Result<std::collections::HashMap<Text, AttributeValue>, OutputError> {
    let mut out = std::collections::HashMap::new();
    for (name, value) in attributes {
        let bad = |reason: &str| OutputError::Attribute {
            path: path.to_path_buf(),
            name: name.clone(),
            reason: reason.to_string(),
        };
        if name.is_empty() || name.len() > 255 || name.contains('\0') {
            return Err(bad("names must be 1 to 255 bytes without NUL"));
        }
        if standard_names::ALL.contains(&name.as_bytes()) {
            return Err(bad("the name is reserved by OpenEXR"));
        }
        let key = Text::from_slice_unchecked(name.as_bytes());
        let text = AttributeValue::Text(Text::from_slice_unchecked(value.as_bytes()));
        if out.insert(key, text).is_some() {
            return Err(bad("given twice"));
        }
    }
    Ok(out)
}

/// Reads the size, channel names and string attributes of the first part of `path`.
pub fn read_exr_summary(path: &Path) -> Result<ExrSummary, OutputError> {
    let meta = MetaData::read_from_file(path, false).map_err(|e| exr_err(path, e))?;
    let header = meta.headers.first().ok_or_else(|| OutputError::Frame {
        path: path.to_path_buf(),
        reason: "the file has no parts".into(),
    })?;
    let mut attributes: Vec<(String, String)> = header
        .own_attributes
        .other
        .iter()
        .chain(&header.shared_attributes.other)
        .filter_map(|(k, v)| match v {
            AttributeValue::Text(t) => Some((text(k), text(t))),
            _ => None,
        })
        .collect();
    attributes.sort();
    Ok(ExrSummary {
        width: header.layer_size.width() as u32,
        height: header.layer_size.height() as u32,
        channels: header.channels.list.iter().map(|c| text(&c.name)).collect(),
        attributes,
    })
}

/// The values of channel `name` of the first part of `path`, row-major from the top, as
/// f32 (u32 channels such as `patch.id` are converted, exact up to 2^24).
pub fn read_exr_channel(path: &Path, name: &str) -> Result<Vec<f32>, OutputError> {
    with_channel(path, name, |s| Ok(s.values_as_f32().collect()))
}

/// The values of the u32 channel `name` (e.g. [`PATCH_ID_CHANNEL`]) of `path`.
pub fn read_exr_channel_u32(path: &Path, name: &str) -> Result<Vec<u32>, OutputError> {
    with_channel(path, name, |s| match s {
        FlatSamples::U32(v) => Ok(v.clone()),
        _ => Err(OutputError::Frame {
            path: path.to_path_buf(),
            reason: format!("channel `{name}` is not a u32 channel"),
        }),
    })
}

fn with_channel<T>(
    path: &Path,
    name: &str,
    get: impl FnOnce(&FlatSamples) -> Result<T, OutputError>,
) -> Result<T, OutputError> {
    let image = read_first_flat_layer_from_file(path).map_err(|e| exr_err(path, e))?;
    let list = &image.layer_data.channel_data.list;
    match list.iter().find(|c| c.name.as_slice() == name.as_bytes()) {
        Some(c) => get(&c.sample_data),
        None => Err(OutputError::MissingChannel {
            path: path.to_path_buf(),
            name: name.to_string(),
            available: list
                .iter()
                .map(|c| text(&c.name))
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

fn text(t: &Text) -> String {
    String::from_utf8_lossy(t.as_slice()).into_owned()
}

fn exr_err(path: &Path, source: exr::error::Error) -> OutputError {
    OutputError::Exr {
        path: path.to_path_buf(),
        source,
    }
}
