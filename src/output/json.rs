//! The form factor JSON file (`radiosity formfactors --json`), schema in docs/outputs.md.

use std::io::{self, Write};
use std::path::Path;

use serde::Serialize;

use super::write_atomically;
use crate::formfactor::{FormFactorMatrix, FormFactorStats};
use crate::scene::Scene;

#[derive(Serialize)]
struct PatchRecord<'a> {
    id: u32,
    object: &'a str,
    face: u32,
    area: f64,
    centroid: [f32; 3],
    normal: [f32; 3],
    reflectance: [f32; 3],
    emission: [f32; 3],
}

#[derive(Serialize)]
struct FormFactorRecord {
    i: u32,
    j: u32,
    /// 0 for a pair none of whose rays got through (unresolved): its `stderr` is then a
    /// third of the 99.7 % bound on what the rays missed.
    value: f32,
    /// `null` where the estimator gives no error bar.
    stderr: Option<f32>,
}

#[derive(Serialize)]
struct StatsRecord {
    pairs: u64,
    culled: u64,
    rays: u64,
    seconds: f64,
    unoccluded_without_rays: u64,
    area_sampled: u64,
    target_pairs: u64,
    target_met: u64,
    largest_stderr_left: f64,
    /// Pairs stored as 0 with a bound (every ray blocked).
    unresolved: u64,
}

/// The target a run refined toward (`--target-error`).
#[derive(Clone, Debug, Serialize)]
pub struct TargetRecord {
    /// As given: absolute on F, or `E%` relative to each estimate.
    pub error: String,
    pub min_samples: u32,
    pub max_samples: u32,
}

#[derive(Serialize)]
struct FormFactorFile<'a> {
    scene: &'a str,
    method: &'a str,
    /// Samples per pair; `null` with a target error, where each pair used between the
    /// target's `min_samples` and `max_samples`.
    samples: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    target: Option<TargetRecord>,
    seed: u64,
    patches: Vec<PatchRecord<'a>>,
    form_factors: Vec<FormFactorRecord>,
    stats: StatsRecord,
}

/// What the JSON file records about the run besides the matrix.
pub struct RunInfo<'a> {
    pub scene: &'a str,
    pub method: &'a str,
    pub samples: u32,
    pub seed: u64,
    /// With `--target-error`: the target (then `samples` is not written).
    pub target: Option<TargetRecord>,
}

/// Writes the patches and the nonzero form factors of `matrix` to `path`, atomically.
pub fn write_form_factors(
    path: &Path,
    run: &RunInfo,
    scene: &Scene,
    matrix: &FormFactorMatrix,
    stats: &FormFactorStats,
) -> io::Result<()> {
    let patches = scene
        .patches
        .iter()
        .map(|p| PatchRecord {
            id: p.id,
            object: scene.object_name(p),
            face: p.face,
            area: p.area,
            centroid: p.centroid.to_array(),
            normal: p.normal.to_array(),
            reflectance: p.reflectance,
            emission: p.emission,
        })
        .collect();
    let form_factors = (0..matrix.n())
        .flat_map(|i| {
            matrix.row_entries(i).map(move |e| FormFactorRecord {
                i: i as u32,
                j: e.j,
                value: e.value,
                stderr: e.stderr.is_finite().then_some(e.stderr),
            })
        })
        .collect();
    let file = FormFactorFile {
        scene: run.scene,
        method: run.method,
        samples: run.target.is_none().then_some(run.samples),
        target: run.target.clone(),
        seed: run.seed,
        patches,
        form_factors,
        stats: StatsRecord {
            pairs: stats.pairs,
            culled: stats.culled,
            rays: stats.rays,
            seconds: stats.seconds,
            unoccluded_without_rays: stats.unoccluded_without_rays,
            area_sampled: stats.area_sampled,
            target_pairs: stats.target_pairs,
            target_met: stats.target_met,
            largest_stderr_left: stats.largest_stderr_left,
            unresolved: stats.unresolved,
        },
    };
    write_atomically(path, |w| {
        serde_json::to_writer(&mut *w, &file).map_err(io::Error::other)?;
        w.write_all(b"\n")
    })
}
