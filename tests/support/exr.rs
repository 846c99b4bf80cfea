//! An EXR file's content, for comparing two runs: the `exr` crate writes the header's
//! attributes in hash-map order, so two identical images need not have identical bytes.

use std::path::Path;

/// The EXR's size, sorted string attributes and every channel's samples, as bytes.
pub fn exr_content(path: &Path) -> Vec<u8> {
    use radiosity::output::exr::{read_exr_channel, read_exr_channel_u32, read_exr_summary};
    let summary = read_exr_summary(path).expect("EXR header");
    let mut out = format!(
        "{}x{} {:?} {:?}",
        summary.width, summary.height, summary.attributes, summary.channels
    )
    .into_bytes();
    for ch in &summary.channels {
        match read_exr_channel_u32(path, ch) {
            Ok(ids) => ids.iter().for_each(|v| out.extend(v.to_le_bytes())),
            Err(_) => read_exr_channel(path, ch)
                .expect("EXR channel")
                .iter()
                .for_each(|v| out.extend(v.to_bits().to_le_bytes())),
        }
    }
    out
}
