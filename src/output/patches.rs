//! Per-patch results (`bake --patches-out`): radiosity B of every patch and its error bar, as
//! JSON or CSV.

use std::io::{self, Write};
use std::path::Path;

use serde::Serialize;

use super::{write_atomically, OutputError};
use crate::scene::Scene;

#[derive(Serialize)]
struct PatchResult<'a> {
    id: u32,
    object: &'a str,
    area: f64,
    /// Radiosity B (W/m², not radiance) per RGB channel.
    radiosity: [f64; 3],
    /// Standard error of B per channel, from the form factors' replicates (correlations
    /// along a row included).
    stderr: [f64; 3],
}

#[derive(Serialize)]
struct PatchResults<'a> {
    patches: Vec<PatchResult<'a>>,
}

/// Writes `{"patches": [{"id", "object", "area", "radiosity": [r, g, b], "stderr": [r, g,
/// b]}, …]}` to a `.json` path, or the same columns (`id,object,area,r,g,b,sr,sg,sb`) to any
/// other path as CSV. `stderr` may be empty (no error bar per patch, as with the hierarchical
/// bake): then it is written as `null` (JSON) or an empty field (CSV); so is any value that
/// is not finite, so the two files always say the same.
pub fn write_patch_results(
    path: &Path,
    scene: &Scene,
    b: &[[f64; 3]],
    stderr: &[[f64; 3]],
) -> Result<(), OutputError> {
    let rows: Vec<PatchResult> = scene
        .patches
        .iter()
        .zip(b)
        .enumerate()
        .map(|(k, (p, &radiosity))| PatchResult {
            id: p.id,
            object: scene.object_name(p),
            area: p.area,
            radiosity,
            stderr: stderr.get(k).copied().unwrap_or([f64::NAN; 3]),
        })
        .collect();
    let json = path.extension().is_some_and(|e| e == "json");
    write_atomically(path, |w| {
        if json {
            serde_json::to_writer(&mut *w, &PatchResults { patches: rows })
                .map_err(io::Error::other)?;
            w.write_all(b"\n")
        } else {
            writeln!(w, "id,object,area,r,g,b,sr,sg,sb")?;
            for r in &rows {
                let name = r.object.replace('"', "\"\"");
                write!(w, "{},\"{}\",{}", r.id, name, csv_number(r.area))?;
                for v in r.radiosity.iter().chain(&r.stderr) {
                    write!(w, ",{}", csv_number(*v))?;
                }
                writeln!(w)?;
            }
            Ok(())
        }
    })
}

/// A CSV field for `v`: the number, or empty where JSON writes `null` (not finite).
fn csv_number(v: f64) -> String {
    if v.is_finite() {
        v.to_string()
    } else {
        String::new()
    }
}
