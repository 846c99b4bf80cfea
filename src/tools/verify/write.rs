//! What `verify` writes: a heat map of the blocks' relative errors and a CSV of the blocks.

use std::io::Write;
use std::path::Path;

use super::blocks::Verification;
use crate::output::{write_atomically, OutputError};
use crate::render::Frame;
use crate::tools::compare::heatmap::{write_heatmap_png, ColourScale, HeatMap, ScaleKind};

/// Writes the blocks' relative errors `|Y_bake/Y_ref − 1|` over the image as a PNG with a
/// colour bar (log scale fitted to the values; blocks with a black reference are grey).
///
/// # Errors
/// The PNG cannot be drawn or written.
pub fn write_heatmap(path: &Path, v: &Verification) -> Result<(), OutputError> {
    let (w, h) = (v.width as usize, v.height as usize);
    let block = v.options_block as usize;
    let bw = w.div_ceil(block);
    // Each pixel "hits" its block: the heat map colours blocks as it colours patches.
    let ids: Vec<u32> = (0..w * h)
        .map(|k| ((k / w) / block * bw + (k % w) / block) as u32)
        .collect();
    let values: Vec<f64> = v.blocks.iter().map(|b| b.relative_error).collect();
    let frame = Frame {
        width: v.width,
        height: v.height,
        layers: Vec::new(),
        patch_id: ids,
    };
    let front = vec![true; w * h];
    let formula = format!("|Y_bake / Y_ref - 1| per {block}x{block} block");
    let map = HeatMap {
        title: "bake against reference",
        formula: &formula,
        scale: ColourScale::fit(ScaleKind::Log, &values),
        values: &values,
        front: &front,
    };
    write_heatmap_png(path, &frame, &map)
}

/// Writes one CSV row per block: position, size, pixels, both means, σ and z per channel,
/// and the relative error.
///
/// # Errors
/// The file cannot be written.
pub fn write_blocks_csv(path: &Path, v: &Verification) -> Result<(), OutputError> {
    write_atomically(path, |out| -> std::io::Result<()> {
        writeln!(
            out,
            "block_x,block_y,x0,y0,width,height,pixels,ref_r,ref_g,ref_b,bake_r,bake_g,bake_b,sigma_r,sigma_g,sigma_b,z_r,z_g,z_b,relative_error"
        )?;
        for b in &v.blocks {
            let [r, g, bl] = b.reference;
            let [br, bg, bb] = b.bake;
            let [sr, sg, sb] = b.sigma;
            let [zr, zg, zb] = b.z;
            writeln!(
                out,
                "{},{},{},{},{},{},{},{r:e},{g:e},{bl:e},{br:e},{bg:e},{bb:e},{sr:e},{sg:e},{sb:e},{zr},{zg},{zb},{}",
                b.bx, b.by, b.x0, b.y0, b.width, b.height, b.pixels, b.relative_error
            )?;
        }
        Ok(())
    })
}
