//! `radiosity bake`: form factors → solve → render, the project's main job.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use glam::Vec3;

use radiosity::formfactor::{FormFactorMatrix, Method, QuadratureOptions};
use radiosity::output::{patches::write_patch_results, write_exr, write_preview_png};
use radiosity::raytrace::Tracer;
use radiosity::render::{
    self, camera_file_beside, frame_bounds, load_camera_file, Camera, RenderOptions,
};
use radiosity::scene::Scene;
use radiosity::solve::{
    bounce_terms, row_sum_violations, solve_rgb, truncated, uncertainty, ChannelSolve, RgbSolution,
    SolveParams, System,
};

use super::args::{BakeArgs, BakeMethod, CameraArgs, Layer};
use super::formfactors::load_scene_sized;
use super::{hemicube, progress};

/// Analytic values by the double contour integral to 1e-8 absolute: far below the noise of the
/// sampled pairs at bake's sample count.
const BAKE_QUADRATURE: QuadratureOptions = QuadratureOptions {
    rel_tol: 1e-4,
    abs_tol: 1e-8,
    max_splits: 256,
    contour: true,
};

pub fn run(args: &BakeArgs) -> Result<()> {
    let method = match args.estimator.method {
        BakeMethod::Hierarchical => return super::bake_hierarchical::run(args),
        BakeMethod::Matrix(m) => m,
    };
    check_outputs(args)?;
    let est = &args.estimator;
    let hemicube_options = match method {
        Method::Hemicube => Some(hemicube::options(&args.hemicube, est.seed)?),
        _ => None,
    };
    let scene = load_scene_sized(&args.scene, Some(args.auto_patch_size()))?;
    let tracer = Tracer::new(&scene).context("building the Embree scene")?;
    let camera = choose_camera(&args.camera, &args.scene.scene, &scene)?;

    // Rows of black patches are not needed to solve for B (b_i = e_i): left out.
    let black: Vec<bool> = scene
        .patches
        .iter()
        .map(|p| p.reflectance.iter().all(|&r| r == 0.0))
        .collect();
    let (matrix, ff_stats) = match method {
        Method::Hemicube => hemicube::matrix(
            &scene,
            &hemicube_options.clone().unwrap_or_default(),
            args.quiet,
        )?,
        _ => {
            let pass = super::accuracy::run_pass(
                &scene,
                Some(&tracer),
                (method, est.samples, est.seed),
                &est.accuracy,
                BAKE_QUADRATURE,
                Some(&black),
                args.quiet,
            )?;
            (pass.matrix, pass.stats)
        }
    };
    let violations = row_sum_violations(&matrix, 4.0);
    for v in violations.iter().take(5) {
        eprintln!(
            "warning: patch {} row of F sums to {:.6} (> 1 by {:.1} error bars): the matrix overestimates it",
            v.row,
            v.sum,
            (v.sum - 1.0) / v.stderr.max(f64::MIN_POSITIVE)
        );
    }
    if violations.len() > 5 {
        eprintln!(
            "warning: {} rows of F sum above 1 + 4 error bars in all",
            violations.len()
        );
    }

    let system = RgbSystem::new(&scene, &matrix);
    let params = SolveParams {
        tol: args.tol * system.emission_scale(),
        max_iters: args.max_iters,
        start: args.start.0,
    };
    let solver = args.solver.solver();
    let solve_start = Instant::now();
    let bar = progress::spinner("solve", args.quiet);
    let solution = solve_rgb(
        &matrix,
        &system.area,
        &system.rho,
        &system.e,
        solver.as_ref(),
        &params,
        &mut |c, r| {
            bar.set_message(format!(
                "channel {c} iteration {} residual {:.2e}",
                r.iteration, r.residual
            ))
        },
    )
    .with_context(|| format!("solving with {}", args.solver))?;
    bar.finish_and_clear();
    let solve_seconds = solve_start.elapsed().as_secs_f64();

    let b = match args.bounces {
        Some(k) => system.map_channels(|sys| truncated(sys, k)),
        None => solution.b.clone(),
    };
    let mut layers: Vec<(String, Vec<[f64; 3]>)> = vec![("rgb".into(), b.clone())];
    if args.layers.contains(&Layer::Bounces) {
        layers.extend(bounce_layers(&system, &solution, args.bounces.unwrap_or(3)));
    }
    if args.layers.contains(&Layer::Stderr) {
        layers.push((
            "stderr".into(),
            system.map_channels_with(&solution, uncertainty),
        ));
    }

    let render_start = Instant::now();
    let opts = RenderOptions {
        spp: args.spp,
        shading: args.shading.into(),
        seed: est.seed,
    };
    let refs: Vec<(&str, &[[f64; 3]])> = layers
        .iter()
        .map(|(n, v)| (n.as_str(), v.as_slice()))
        .collect();
    let frame = render::render(&scene, &tracer, &camera, &opts, &refs);
    let render_seconds = render_start.elapsed().as_secs_f64();

    let residual = max_residual(&solution);
    let mut attributes = vec![
        ("radiosity/scene".to_string(), scene.name.clone()),
        (
            "radiosity/patches".to_string(),
            scene.patches.len().to_string(),
        ),
        ("radiosity/method".to_string(), method.to_string()),
        ("radiosity/samples".to_string(), est.samples.to_string()),
        ("radiosity/seed".to_string(), est.seed.to_string()),
        ("radiosity/solver".to_string(), args.solver.to_string()),
        ("radiosity/residual".to_string(), format!("{residual:.6e}")),
        (
            "radiosity/bounces".to_string(),
            args.bounces.map_or("all".into(), |k| k.to_string()),
        ),
        ("radiosity/camera".to_string(), describe_camera(&camera)),
        (
            "radiosity/units".to_string(),
            "radiance B/pi, W m^-2 sr^-1".to_string(),
        ),
    ];
    if let Some(o) = &hemicube_options {
        attributes.push(("radiosity/hemicube".to_string(), hemicube::describe(o)));
    }
    write_exr(
        &args.out,
        &frame,
        &attributes,
        args.layers.contains(&Layer::Patch),
    )
    .with_context(|| format!("writing {}", args.out.display()))?;
    if let Some(png) = &args.preview {
        write_preview_png(png, &frame, f32::NAN)
            .with_context(|| format!("writing {}", png.display()))?;
    }
    if let Some(path) = &args.patches_out {
        write_patch_results(path, &scene, &b)
            .with_context(|| format!("writing {}", path.display()))?;
    }

    println!(
        "scene        {} ({} patches, {} warnings)",
        scene.name,
        scene.patches.len(),
        scene.warnings.len()
    );
    let detail = match &hemicube_options {
        Some(o) => hemicube::describe(o),
        None => format!("{} samples/pair", est.samples),
    };
    println!(
        "form factors {} ({detail}): {:.2} s, {} rays ({:.2} Mrays/s), {} nonzero, {} pairs culled",
        method,
        ff_stats.seconds,
        ff_stats.rays,
        ff_stats.rays_per_second() / 1e6,
        ff_stats.nonzero,
        ff_stats.culled
    );
    println!(
        "             {} unoccluded pairs solved without rays, {} far pairs by area sampling, {} rows skipped (black)",
        ff_stats.unoccluded_without_rays, ff_stats.area_sampled, ff_stats.rows_skipped
    );
    print_solve(args, &solution, solve_seconds);
    println!(
        "render       {}x{}, {} spp, {:?} shading: {:.2} s",
        camera.width, camera.height, opts.spp, opts.shading, render_seconds
    );
    println!("wrote        {}", args.out.display());
    for p in [&args.preview, &args.patches_out].into_iter().flatten() {
        println!("wrote        {}", p.display());
    }
    Ok(())
}

/// Fails before any work if an output cannot be written where asked.
pub(super) fn check_outputs(args: &BakeArgs) -> Result<()> {
    let mut outs = vec![(&args.out, "exr")];
    if let Some(p) = &args.preview {
        outs.push((p, "png"));
    }
    for (path, ext) in outs {
        if path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
            != Some(ext)
        {
            bail!("{}: output must end in .{ext}", path.display());
        }
    }
    for path in [
        Some(&args.out),
        args.preview.as_ref(),
        args.patches_out.as_ref(),
    ]
    .into_iter()
    .flatten()
    {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !dir.is_dir() {
            bail!(
                "{}: directory {} does not exist",
                path.display(),
                dir.display()
            );
        }
        if path.is_dir() {
            bail!("{}: is a directory", path.display());
        }
    }
    if let Some(p) = &args.patches_out {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext != "json" && ext != "csv" {
            bail!("{}: --patches-out must end in .json or .csv", p.display());
        }
    }
    Ok(())
}

/// The camera of `--eye`/`--target`, else the camera file beside `scene_path`, else a view
/// framing the scene's bounds.
pub(super) fn choose_camera(c: &CameraArgs, scene_path: &Path, scene: &Scene) -> Result<Camera> {
    if let (Some(eye), Some(target)) = (c.eye, c.target) {
        let up = c.up.map_or(Vec3::Y, |u| u.0);
        let (w, h) = (c.width.unwrap_or(512), c.height.unwrap_or(512));
        return Ok(Camera::new(
            eye.0,
            target.0,
            up,
            c.fov.unwrap_or(40.0),
            w,
            h,
        )?);
    }
    if c.eye.is_some() || c.target.is_some() {
        bail!("--eye and --target go together");
    }
    let file = camera_file_beside(scene_path);
    if file.exists() {
        let mut cam = load_camera_file(&file, c.width, c.height)?;
        if let Some(fov) = c.fov {
            cam = Camera::new(cam.eye, cam.target, cam.up, fov, cam.width, cam.height)?;
        }
        return Ok(cam);
    }
    let (lo, hi) = scene.bounds();
    Ok(frame_bounds(
        lo,
        hi,
        c.width.unwrap_or(512),
        c.height.unwrap_or(512),
    ))
}

pub(super) fn describe_camera(c: &Camera) -> String {
    format!(
        "eye {} target {} up {} fov {} size {}x{}",
        c.eye, c.target, c.up, c.fov_y_deg, c.width, c.height
    )
}

/// Per-channel inputs of the radiosity system built from a scene and its form factors.
struct RgbSystem<'a> {
    f: &'a FormFactorMatrix,
    area: Vec<f64>,
    rho: Vec<[f64; 3]>,
    /// Emitted radiosity `E = π L_e`.
    e: Vec<[f64; 3]>,
}

impl<'a> RgbSystem<'a> {
    fn new(scene: &Scene, f: &'a FormFactorMatrix) -> RgbSystem<'a> {
        let pi = std::f64::consts::PI;
        RgbSystem {
            f,
            area: scene.patches.iter().map(|p| p.area).collect(),
            rho: scene
                .patches
                .iter()
                .map(|p| p.reflectance.map(f64::from))
                .collect(),
            e: scene
                .patches
                .iter()
                .map(|p| p.emission.map(|l| pi * l as f64))
                .collect(),
        }
    }

    /// Largest emitted radiosity (1 for a dark scene), the scale of `--tol`.
    fn emission_scale(&self) -> f64 {
        let m = self.e.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
        if m > 0.0 {
            m
        } else {
            1.0
        }
    }

    fn channel<T>(&self, c: usize, f: impl FnOnce(&System) -> T) -> T {
        let rho: Vec<f64> = self.rho.iter().map(|v| v[c]).collect();
        let e: Vec<f64> = self.e.iter().map(|v| v[c]).collect();
        f(&System::new(self.f, &self.area, &rho, &e))
    }

    /// Applies a per-channel computation and gathers the results per patch.
    fn map_channels(&self, f: impl Fn(&System) -> Vec<f64>) -> Vec<[f64; 3]> {
        let ch: Vec<Vec<f64>> = (0..3).map(|c| self.channel(c, &f)).collect();
        (0..self.area.len())
            .map(|i| [ch[0][i], ch[1][i], ch[2][i]])
            .collect()
    }

    fn map_channels_with(
        &self,
        sol: &RgbSolution,
        f: impl Fn(&System, &[f64]) -> Vec<f64>,
    ) -> Vec<[f64; 3]> {
        let ch: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                let b: Vec<f64> = sol.b.iter().map(|v| v[c]).collect();
                self.channel(c, |s| f(s, &b))
            })
            .collect();
        (0..self.area.len())
            .map(|i| [ch[0][i], ch[1][i], ch[2][i]])
            .collect()
    }
}

/// `direct`, `bounce1` … `bounceK` and `rest` layers, which add up to the full solution.
fn bounce_layers(system: &RgbSystem, sol: &RgbSolution, k: usize) -> Vec<(String, Vec<[f64; 3]>)> {
    let per_channel: Vec<(Vec<Vec<f64>>, Vec<f64>)> = (0..3)
        .map(|c| {
            let b: Vec<f64> = sol.b.iter().map(|v| v[c]).collect();
            system.channel(c, |s| bounce_terms(s, k, &b))
        })
        .collect();
    let n = system.area.len();
    let mut out = Vec::new();
    for t in 0..=k {
        let name = if t == 0 {
            "direct".to_string()
        } else {
            format!("bounce{t}")
        };
        let v = (0..n)
            .map(|i| {
                [
                    per_channel[0].0[t][i],
                    per_channel[1].0[t][i],
                    per_channel[2].0[t][i],
                ]
            })
            .collect();
        out.push((name, v));
    }
    let rest = (0..n)
        .map(|i| {
            [
                per_channel[0].1[i],
                per_channel[1].1[i],
                per_channel[2].1[i],
            ]
        })
        .collect();
    out.push(("rest".to_string(), rest));
    out
}

fn max_residual(sol: &RgbSolution) -> f64 {
    sol.channels
        .iter()
        .filter_map(|c| match c {
            ChannelSolve::Solved(info) => Some(info.residual),
            ChannelSolve::ScaledFrom { .. } => None,
        })
        .fold(0.0, f64::max)
}

fn print_solve(args: &BakeArgs, sol: &RgbSolution, seconds: f64) {
    let iters: Vec<String> = sol
        .channels
        .iter()
        .map(|c| match c {
            ChannelSolve::Solved(info) => info.iterations.to_string(),
            ChannelSolve::ScaledFrom { channel, .. } => format!("reused {channel}"),
        })
        .collect();
    println!(
        "solve        {}: {} of 3 channels solved, iterations [{}], residual {:.3e}, {:.3} s",
        args.solver,
        sol.solves,
        iters.join(", "),
        max_residual(sol),
        seconds
    );
    if let Some(k) = args.bounces {
        println!("bounces      light limited to {k} bounce(s)");
    }
}
