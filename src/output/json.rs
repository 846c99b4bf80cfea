//! The form factor JSON file (`radiosity formfactors --json`), schema in docs/outputs.md.

use std::io::{self, Write};
use std::path::Path;

use serde::Serialize;

use super::write_atomically;
use crate::formfactor::{Entry, FormFactorMatrix, FormFactorStats};
use crate::scene::Scene;

#[derive(Serialize)]
struct PatchRecord<'a> {
    id: u32,
    object: &'a str,
    face: u32,
    area: f64,
    /// In the input's coordinates.
    centroid: Centroid,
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

/// Everything before the form factors, in the file's order; the file is this object with
/// `form_factors` and `stats` appended (see [`FormFactorJson`]).
#[derive(Serialize)]
struct Header<'a> {
    scene: &'a str,
    method: &'a str,
    /// Samples per pair; `null` with a target error, where each pair used between the
    /// target's `min_samples` and `max_samples`.
    samples: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    target: Option<TargetRecord>,
    seed: u64,
    patches: Vec<PatchRecord<'a>>,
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

/// The form factor JSON written row by row, so a writer never needs the whole matrix (the
/// MPI pass streams each rank's rows through it as they arrive): [`FormFactorJson::begin`]
/// writes the run and the patches, [`FormFactorJson::row`] one row's entries, in row order,
/// and [`FormFactorJson::finish`] the statistics. The bytes are those of serialising the
/// whole file at once.
pub struct FormFactorJson<W: Write> {
    w: W,
    first: bool,
}

impl<W: Write> FormFactorJson<W> {
    /// Writes everything before the first form factor.
    pub fn begin(mut w: W, run: &RunInfo, scene: &Scene) -> io::Result<Self> {
        let patches = patch_records(scene);
        let header = Header {
            scene: run.scene,
            method: run.method,
            samples: run.target.is_none().then_some(run.samples),
            target: run.target.clone(),
            seed: run.seed,
            patches,
        };
        let mut bytes = serde_json::to_vec(&header).map_err(io::Error::other)?;
        // The header object stays open: its closing brace comes after the statistics.
        if bytes.pop() != Some(b'}') {
            return Err(io::Error::other("JSON header is not an object"));
        }
        w.write_all(&bytes)?;
        w.write_all(b",\"form_factors\":[")?;
        Ok(FormFactorJson { w, first: true })
    }

    /// Writes the entries of row `i` (rows in increasing order).
    pub fn row(&mut self, i: usize, entries: impl IntoIterator<Item = Entry>) -> io::Result<()> {
        let i = u32::try_from(i).map_err(io::Error::other)?;
        for e in entries {
            if !self.first {
                self.w.write_all(b",")?;
            }
            self.first = false;
            let record = FormFactorRecord {
                i,
                j: e.j,
                value: e.value,
                stderr: e.stderr.is_finite().then_some(e.stderr),
            };
            serde_json::to_writer(&mut self.w, &record).map_err(io::Error::other)?;
        }
        Ok(())
    }

    /// Writes the statistics and closes the file's object; returns the writer.
    pub fn finish(mut self, stats: &FormFactorStats) -> io::Result<W> {
        self.w.write_all(b"],\"stats\":")?;
        serde_json::to_writer(&mut self.w, &stats_record(stats)).map_err(io::Error::other)?;
        self.w.write_all(b"}\n")?;
        Ok(self.w)
    }
}

/// A centroid as the patch has it (`f32`) or, for a scene moved to its centre, moved back in
/// `f64` (an `f32` far from the origin would lose the digits the move kept).
#[derive(Serialize)]
#[serde(untagged)]
enum Centroid {
    Single([f32; 3]),
    Double([f64; 3]),
}

fn patch_records(scene: &Scene) -> Vec<PatchRecord<'_>> {
    scene
        .patches
        .iter()
        .map(|p| PatchRecord {
            id: p.id,
            object: scene.object_name(p),
            face: p.face,
            area: p.area,
            centroid: if scene.origin == glam::DVec3::ZERO {
                Centroid::Single(p.centroid.to_array())
            } else {
                Centroid::Double(scene.to_input(p.centroid).to_array())
            },
            normal: p.normal.to_array(),
            reflectance: p.reflectance,
            emission: p.emission,
        })
        .collect()
}

fn stats_record(stats: &FormFactorStats) -> StatsRecord {
    StatsRecord {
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
    }
}

/// Writes the patches and the nonzero form factors of `matrix` to `path`, atomically.
pub fn write_form_factors(
    path: &Path,
    run: &RunInfo,
    scene: &Scene,
    matrix: &FormFactorMatrix,
    stats: &FormFactorStats,
) -> io::Result<()> {
    write_atomically(path, |w| {
        let mut out = FormFactorJson::begin(&mut *w, run, scene)?;
        for i in 0..matrix.n() {
            out.row(i, matrix.row_entries(i))?;
        }
        out.finish(stats).map(drop)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{load, LoadOptions};

    /// The file as one serde value, the way it was written before it was streamed.
    #[derive(Serialize)]
    struct WholeFile<'a> {
        #[serde(flatten)]
        header: Header<'a>,
        form_factors: Vec<FormFactorRecord>,
        stats: StatsRecord,
    }

    #[test]
    fn the_streamed_file_is_the_file_serialised_at_once() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/unit-box.obj");
        let scene = load(Path::new(path), &LoadOptions::default()).expect("shipped scene");
        let n = scene.patches.len();
        // Every pair but the diagonal, one NaN error bar (written as null), one empty row.
        let rows: Vec<Vec<Entry>> = (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| j != i && i != 2)
                    .map(|j| Entry {
                        j: j as u32,
                        value: 0.1 + (i * n + j) as f32 / 97.0,
                        stderr: if i == 1 && j == 0 { f32::NAN } else { 1e-3 },
                    })
                    .collect()
            })
            .collect();
        let matrix = FormFactorMatrix::from_rows(rows);
        let stats = FormFactorStats {
            pairs: 30,
            rays: 12345,
            seconds: 0.25,
            largest_stderr_left: 1.5e-3,
            ..FormFactorStats::default()
        };
        let targets = [
            None,
            Some(TargetRecord {
                error: "1%".into(),
                min_samples: 64,
                max_samples: 1024,
            }),
        ];
        for target in targets {
            let run = RunInfo {
                scene: &scene.name,
                method: "auto",
                samples: 256,
                seed: 7,
                target: target.clone(),
            };
            let mut streamed = FormFactorJson::begin(Vec::new(), &run, &scene).expect("vec");
            for i in 0..n {
                streamed.row(i, matrix.row_entries(i)).expect("vec");
            }
            let streamed = streamed.finish(&stats).expect("vec");
            let whole = WholeFile {
                header: Header {
                    scene: run.scene,
                    method: run.method,
                    samples: target.is_none().then_some(256),
                    target,
                    seed: 7,
                    patches: patch_records(&scene),
                },
                form_factors: (0..n)
                    .flat_map(|i| {
                        matrix.row_entries(i).map(move |e| FormFactorRecord {
                            i: i as u32,
                            j: e.j,
                            value: e.value,
                            stderr: e.stderr.is_finite().then_some(e.stderr),
                        })
                    })
                    .collect(),
                stats: stats_record(&stats),
            };
            let mut at_once = serde_json::to_vec(&whole).expect("serialises");
            at_once.push(b'\n');
            assert_eq!(
                String::from_utf8_lossy(&streamed),
                String::from_utf8_lossy(&at_once)
            );
            let parsed: serde_json::Value = serde_json::from_slice(&streamed).expect("parses");
            assert_eq!(
                parsed["form_factors"].as_array().map(Vec::len),
                Some((n - 1) * (n - 1))
            );
        }
    }
}
