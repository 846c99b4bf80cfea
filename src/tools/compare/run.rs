//! `compare` as a library run: the Monte Carlo and hemicube matrices of the same patches,
//! both solved, compared entry by entry and patch by patch, the error image rendered from the
//! scene's camera, and the six files written together.
//!
//! [`CompareConfig::new`] carries the command's defaults; [`compare`] runs it on a loaded
//! scene and returns a [`Compared`]; [`write_outputs`] writes it. The command line maps its
//! flags to the configuration and prints the summary.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::causes::{
    cause_totals, classify, dominant, set_shares, with_cause, write_causes_csv, CauseTotal, Rule,
};
use super::heatmap::{write_heatmap_png, ColourScale, HeatMap, ScaleKind};
use super::{
    entry_errors, entry_pairs, patch_absolute_errors, patch_relative_errors, radiosity_errors,
    row_errors, row_sum_errors, write_entries_csv, EntryErrors, EntryPair, RadiosityErrors,
    RowSumErrors,
};
use crate::bake::{choose_camera, BakeError, CameraChoice, Observer};
use crate::formfactor::hemicube::{HemicubeError, HemicubePass};
use crate::formfactor::{
    build_estimator, compute, compute_hemicube, samples_per_pair, EstimatorError,
    EstimatorSettings, FormFactorMatrix, HemicubeOptions, Method, DEFAULT_SAMPLES,
};
use crate::output::{
    check_outputs, scene_files, together, write_atomically, write_exr, OutputError,
};
use crate::raytrace::{EmbreeError, Tracer};
use crate::render::{self, Camera, Frame, RenderOptions, Shading};
use crate::scene::Scene;
use crate::solve::{solve_rgb, GaussSeidel, SolveError, SolveParams, Start};

/// The error-bar multiple of the "exceeds the Monte Carlo error bar" count.
pub const K: f64 = 3.0;

/// The files `compare` writes into its output directory, in the order of
/// [`CompareConfig::files`].
pub const OUT_FILES: [&str; 6] = [
    "entries.csv",
    "summary.json",
    "radiosity-error.exr",
    "radiosity-error.png",
    "formfactor-error.png",
    "causes.csv",
];

/// The heat maps' colour scales.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeatMapSettings {
    pub kind: ScaleKind,
    /// Fixed range of the radiosity map (default: the values' range).
    pub radiosity: Option<ColourScale>,
    /// Fixed range of the form factor rows' map (default: the values' range).
    pub rows: Option<ColourScale>,
    /// The radiosity map shows the absolute error `mean_c |ΔB_c|`, not the relative one.
    pub absolute: bool,
}

/// Everything `compare` needs.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareConfig {
    /// The scene file (its camera sidecar, and the inputs no output may overwrite).
    pub scene: PathBuf,
    /// The Monte Carlo reference's estimator (any but the hemicube) and its settings.
    pub method: Method,
    pub estimator: EstimatorSettings,
    pub hemicube: HemicubeOptions,
    pub camera: CameraChoice,
    /// Samples per pixel of the error image (flat shading, seeded by the estimator's seed).
    pub spp: u32,
    pub heat_maps: HeatMapSettings,
    /// The directory the files go into.
    pub out: PathBuf,
}

impl CompareConfig {
    /// The comparison of `scene` written into `out` with every default of `radiosity
    /// compare`: the `auto` reference at [`DEFAULT_SAMPLES`] samples per pair, seed 0, a
    /// 128-pixel hemicube with delta weights at each centroid, 4 samples per pixel, log
    /// colour scales fitted to the values.
    pub fn new(scene: impl Into<PathBuf>, out: impl Into<PathBuf>) -> CompareConfig {
        CompareConfig {
            scene: scene.into(),
            method: Method::default(),
            estimator: EstimatorSettings::new(DEFAULT_SAMPLES, 0),
            hemicube: HemicubeOptions::default(),
            camera: CameraChoice::default(),
            spp: 4,
            heat_maps: HeatMapSettings {
                kind: ScaleKind::Log,
                radiosity: None,
                rows: None,
                absolute: false,
            },
            out: out.into(),
        }
    }

    /// The six files, in the order of [`OUT_FILES`].
    pub fn files(&self) -> [PathBuf; 6] {
        OUT_FILES.map(|f| self.out.join(f))
    }

    /// Checks the settings and the outputs before any work.
    ///
    /// # Errors
    /// The hemicube as the reference, hemicube settings out of range, an output that would
    /// overwrite an input.
    pub fn validate(&self) -> Result<(), CompareError> {
        if self.method == Method::Hemicube {
            return Err(CompareError::HemicubeReference);
        }
        self.hemicube.validate()?;
        crate::formfactor::check_settings(self.method, &self.estimator)?;
        check_outputs(&scene_files(&self.scene), &self.files())?;
        Ok(())
    }
}

/// Why `compare` did not run or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("the reference must be a Monte Carlo method: the hemicube is the method compared against it")]
    HemicubeReference,
    #[error("invalid hemicube settings")]
    Hemicube(#[from] HemicubeError),
    #[error(transparent)]
    Estimator(#[from] EstimatorError),
    #[error("building the Embree scene")]
    Embree(#[from] EmbreeError),
    #[error(transparent)]
    Camera(#[from] BakeError),
    #[error("solving with the {what} form factors")]
    Solve { what: String, source: SolveError },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("writing {}", path.display())]
    Write { path: PathBuf, source: io::Error },
}

/// How one matrix was computed.
#[derive(Clone, Debug, Serialize)]
pub struct MatrixRun {
    pub method: String,
    pub settings: String,
    pub seconds: f64,
    pub rays: u64,
    pub nonzero: u64,
}

/// What each heat map shows and on which scale.
#[derive(Clone, Debug, Serialize)]
pub struct HeatMaps {
    pub radiosity: HeatMapInfo,
    pub form_factor_rows: HeatMapInfo,
}

#[derive(Clone, Debug, Serialize)]
pub struct HeatMapInfo {
    pub file: &'static str,
    pub quantity: &'static str,
    pub scale: ColourScale,
}

/// The comparison's numbers (`summary.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scene: String,
    pub patches: usize,
    pub monte_carlo: MatrixRun,
    pub hemicube: MatrixRun,
    pub entries: EntryErrors,
    pub row_sums: RowSumErrors,
    pub radiosity: RadiosityErrors,
    /// Per cause (see [`mod@super::causes`]): count, area-weighted |dF|, radiosity.
    pub causes: Vec<CauseTotal>,
    /// The cause with the largest share of the radiosity error.
    pub dominant_cause: Option<String>,
    pub heat_maps: HeatMaps,
}

/// Per-patch errors shown by the heat maps.
pub struct PatchErrors {
    pub relative: Vec<f64>,
    pub absolute: Vec<f64>,
    pub rows: Vec<f64>,
}

/// A finished comparison: the numbers, the entries, the error image.
pub struct Compared {
    pub summary: Summary,
    pub pairs: Vec<EntryPair>,
    pub values: PatchErrors,
    pub camera: Camera,
    pub frame: Frame,
    pub render_seconds: f64,
}

/// Compares the hemicube with the Monte Carlo reference on `scene` (loaded from
/// `config.scene`): both passes (reported to `observer` row by row), both solves, the
/// statistics, the causes and the error image. No file is written: see [`write_outputs`].
///
/// # Errors
/// The configuration's own ([`CompareConfig::validate`]), a scene Embree refuses, a camera
/// that does not fit, a solve that does not converge.
pub fn compare(
    config: &CompareConfig,
    scene: &Scene,
    observer: &dyn Observer,
) -> Result<Compared, CompareError> {
    config.validate()?;
    let tracer = Tracer::new(scene)?;
    let camera = choose_camera(&config.camera, &config.scene, scene)?;
    let estimator = build_estimator(config.method, scene, &tracer, &config.estimator)?;
    let rows = scene.patches.len() as u64;
    observer.rows_start(rows);
    let (mc, mc_stats) = compute(scene, estimator.as_ref(), &|| observer.row_done());
    observer.rows_end();
    observer.rows_start(rows);
    let (hc, hc_stats) = compute_hemicube(scene, &config.hemicube, &|| observer.row_done())?;
    observer.rows_end();

    let area = scene.areas();
    let pairs = entry_pairs(&mc, &hc);
    let b_mc = solve(scene, &mc, "Monte Carlo")?;
    let b_hc = solve(scene, &hc, "hemicube")?;
    let values = PatchErrors {
        relative: patch_relative_errors(&b_mc, &b_hc),
        absolute: patch_absolute_errors(&b_mc, &b_hc),
        rows: row_errors(&pairs, scene.patches.len()),
    };
    let causes = causes(scene, &config.hemicube, &pairs, &b_mc)?;
    let est = &config.estimator;
    let summary = Summary {
        scene: scene.name.clone(),
        patches: scene.patches.len(),
        monte_carlo: MatrixRun {
            method: config.method.to_string(),
            settings: format!(
                "{} samples per patch pair",
                samples_per_pair(config.method, est.budget.samples)
            ),
            seconds: mc_stats.seconds,
            rays: mc_stats.rays,
            nonzero: mc_stats.nonzero,
        },
        hemicube: MatrixRun {
            method: "hemicube".into(),
            settings: config.hemicube.describe(),
            seconds: hc_stats.seconds,
            rays: 0,
            nonzero: hc_stats.nonzero,
        },
        entries: entry_errors(&pairs, &area, K),
        row_sums: row_sum_errors(&mc, &hc),
        radiosity: radiosity_errors(&b_mc, &b_hc, &area),
        dominant_cause: dominant(&causes).map(|t| t.cause.name().to_string()),
        causes,
        heat_maps: heat_maps(&config.heat_maps, &values),
    };

    let started = Instant::now();
    let layers = error_layers(&b_mc, &b_hc, &values);
    let refs: Vec<(&str, &[[f64; 3]])> = layers.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    let opts = RenderOptions {
        spp: config.spp,
        shading: Shading::Flat,
        seed: est.seed,
    };
    let frame = render::render(scene, &tracer, &camera, &opts, &refs);
    Ok(Compared {
        summary,
        pairs,
        values,
        camera,
        frame,
        render_seconds: started.elapsed().as_secs_f64(),
    })
}

/// Writes the six files of `compared` into `config.out` (which must exist); they appear
/// together or not at all.
///
/// # Errors
/// The first file that cannot be written, naming it; nothing is left behind.
pub fn write_outputs(config: &CompareConfig, compared: &Compared) -> Result<(), CompareError> {
    let (summary, values, frame) = (&compared.summary, &compared.values, &compared.frame);
    let front: Vec<bool> = frame
        .layer("front")
        .map(|l| l.iter().map(|p| p[0] > 0.5).collect())
        .unwrap_or_default();
    let (hb, hr) = (
        &summary.heat_maps.radiosity,
        &summary.heat_maps.form_factor_rows,
    );
    let absolute = config.heat_maps.absolute;
    let b_map = HeatMap {
        title: hb.quantity,
        formula: if absolute {
            "mean over RGB of |B_hc - B_mc| (W/m2)"
        } else {
            "sum_RGB |B_hc - B_mc| / sum_RGB B_mc"
        },
        scale: hb.scale,
        values: if absolute {
            &values.absolute
        } else {
            &values.relative
        },
        front: &front,
    };
    let row_map = HeatMap {
        title: hr.quantity,
        formula: "sum_j |F_hc,ij - F_mc,ij| of the patch's row",
        scale: hr.scale,
        values: &values.rows,
        front: &front,
    };
    let files = config.files();
    let [csv, json, exr, png, row_png, causes_csv] = &files;
    let attributes = vec![
        ("radiosity/scene".to_string(), summary.scene.clone()),
        ("radiosity/compare".to_string(), describe_main_layer()),
        ("radiosity/hemicube".to_string(), config.hemicube.describe()),
        (
            "radiosity/samples".to_string(),
            config.estimator.budget.samples.to_string(),
        ),
    ];
    let named = |path: &Path| {
        let path = path.to_path_buf();
        move |source: io::Error| CompareError::Write { path, source }
    };
    together(|| -> Result<(), CompareError> {
        write_atomically(csv, |w| write_entries_csv(w, &compared.pairs)).map_err(named(csv))?;
        write_atomically(json, |w| {
            serde_json::to_writer_pretty(&mut *w, summary).map_err(io::Error::other)?;
            w.write_all(b"\n")
        })
        .map_err(named(json))?;
        write_exr(exr, frame, &attributes, true)?;
        write_atomically(causes_csv, |w| write_causes_csv(w, &summary.causes))
            .map_err(named(causes_csv))?;
        for (path, map) in [(png, &b_map), (row_png, &row_map)] {
            write_heatmap_png(path, frame, map)?;
        }
        Ok(())
    })
}

/// Every entry's cause, and per cause its totals with the radiosity error of the solution
/// that takes only that cause's entries from the hemicube.
///
/// # Errors
/// Hemicube settings out of range, a solve that does not converge.
pub fn causes(
    scene: &Scene,
    options: &HemicubeOptions,
    pairs: &[EntryPair],
    b_mc: &[[f64; 3]],
) -> Result<Vec<CauseTotal>, CompareError> {
    let pass = HemicubePass::new(scene, options)?;
    let eyes: Vec<_> = (0..scene.patches.len()).map(|i| pass.eyes(i)).collect();
    let rule = Rule {
        resolution: options.resolution,
        eyes: &eyes,
        k: K,
    };
    let measures = classify(scene, pairs, &rule);
    let area: Vec<f64> = scene.areas();
    let mut totals = cause_totals(pairs, &measures, &area);
    for t in &mut totals {
        if t.count == 0 {
            continue;
        }
        let f = with_cause(pairs, &measures, t.cause, scene.patches.len());
        let b = solve(scene, &f, &format!("{} entries'", t.cause.name()))?;
        t.radiosity_error = radiosity_errors(b_mc, &b, &area).area_weighted_rel;
    }
    set_shares(&mut totals);
    Ok(totals)
}

fn describe_main_layer() -> String {
    "main layer |B_hemicube - B_mc| / pi per channel; layers relative (|dB|/B_mc), \
     monte_carlo and hemicube (B/pi); per-patch scalars in all three channels: relative_b \
     (sum_c |dB_c| / sum_c B_mc,c), absolute_b (mean_c |dB_c|), row_error (sum_j |dF_ij|), \
     front (1 on front faces)"
        .to_string()
}

/// Radiosity of every patch with Gauss–Seidel, to a true residual of 1e-9 of each channel's
/// largest emitted radiosity; `what` names the matrix in the error.
///
/// # Errors
/// A solve that does not converge.
pub fn solve(
    scene: &Scene,
    f: &FormFactorMatrix,
    what: &str,
) -> Result<Vec<[f64; 3]>, CompareError> {
    let area: Vec<f64> = scene.areas();
    let rho: Vec<[f64; 3]> = scene.reflectances();
    let e: Vec<[f64; 3]> = scene.emitted_radiosity();
    let params = SolveParams {
        abs_tol: 0.0,
        rel_tol: 1e-9,
        max_iters: 100_000,
        start: Start::Emission,
    };
    solve_rgb(f, &area, &rho, &e, &GaussSeidel, &params, &mut |_, _| {})
        .map(|s| s.b)
        .map_err(|source| CompareError::Solve {
            what: what.to_string(),
            source,
        })
}

/// The quantity and colour scale of each heat map (fixed, or fitted to the values).
fn heat_maps(s: &HeatMapSettings, v: &PatchErrors) -> HeatMaps {
    let (quantity, b) = if s.absolute {
        ("absolute error of B", &v.absolute)
    } else {
        ("relative error of B", &v.relative)
    };
    HeatMaps {
        radiosity: HeatMapInfo {
            file: OUT_FILES[3],
            quantity,
            scale: s.radiosity.unwrap_or_else(|| ColourScale::fit(s.kind, b)),
        },
        form_factor_rows: HeatMapInfo {
            file: OUT_FILES[4],
            quantity: "form factor row error",
            scale: s.rows.unwrap_or_else(|| ColourScale::fit(s.kind, &v.rows)),
        },
    }
}

/// Layers of the error image: absolute error (main), relative error, both solutions, and
/// the per-patch scalars of the heat maps.
fn error_layers(
    b_mc: &[[f64; 3]],
    b_hc: &[[f64; 3]],
    v: &PatchErrors,
) -> Vec<(&'static str, Vec<[f64; 3]>)> {
    let pi = std::f64::consts::PI;
    let abs: Vec<[f64; 3]> = b_mc
        .iter()
        .zip(b_hc)
        .map(|(m, h)| std::array::from_fn(|c| (h[c] - m[c]).abs()))
        .collect();
    // The renderer divides by π (radiance); raw values are pre-multiplied to survive it.
    let rel: Vec<[f64; 3]> = b_mc
        .iter()
        .zip(&abs)
        .map(|(m, d)| std::array::from_fn(|c| if m[c] > 0.0 { pi * d[c] / m[c] } else { 0.0 }))
        .collect();
    let scalar = |x: &[f64]| -> Vec<[f64; 3]> {
        x.iter()
            .map(|&x| [if x.is_finite() { pi * x } else { 0.0 }; 3])
            .collect()
    };
    vec![
        ("rgb", abs),
        ("relative", rel),
        ("monte_carlo", b_mc.to_vec()),
        ("hemicube", b_hc.to_vec()),
        ("relative_b", scalar(&v.relative)),
        ("absolute_b", scalar(&v.absolute)),
        ("row_error", scalar(&v.rows)),
        ("front", vec![[pi; 3]; b_mc.len()]),
    ]
}
