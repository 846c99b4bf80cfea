//! `radiosity bake`: form factors → solve → render, the project's main job.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use glam::Vec3;

use radiosity::formfactor::{FormFactorMatrix, Method, QuadratureOptions};
use radiosity::output::{
    auto_exposure, patches::write_patch_results, scene_files, together, write_exr, write_gltf,
    write_preview_png, GltfInput,
};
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

/// Most bounce layers `--layers bounces` may add (each is a full image per sample).
const MAX_BOUNCE_LAYERS: usize = 64;

pub fn run(args: &BakeArgs) -> Result<()> {
    let method = match args.estimator.method {
        BakeMethod::Hierarchical => return super::bake_hierarchical::run(args),
        BakeMethod::Matrix(m) => m,
    };
    check_outputs(args)?;
    check_settings(args)?;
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
                args.layers.contains(&Layer::Stderr) || args.patches_out.is_some(),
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
        abs_tol: args.abs_tol,
        rel_tol: args.tol,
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
    // The error bar of B from the form factors' replicates, timed: it is what the
    // correlation-aware bar costs over the solve.
    let stderr_start = Instant::now();
    let stderr = (args.layers.contains(&Layer::Stderr) || args.patches_out.is_some())
        .then(|| system.map_channels_with(&solution, uncertainty));
    let stderr_seconds = stderr_start.elapsed().as_secs_f64();
    if let (true, Some(s)) = (args.layers.contains(&Layer::Stderr), &stderr) {
        layers.push(("stderr".into(), s.clone()));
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
    write_outputs(
        args,
        &BakeOutputs {
            frame: &frame,
            attributes: &attributes,
            camera: &camera,
            per_face: (&scene, &b, stderr.as_deref().unwrap_or_default()),
            leaves: None,
            mesh: (&scene, &b),
        },
    )?;

    say!(
        "scene        {} ({} patches, {} warnings)",
        scene.name,
        scene.patches.len(),
        scene.warnings.len()
    );
    let detail = match &hemicube_options {
        Some(o) => hemicube::describe(o),
        None => format!("{} samples/pair", est.samples),
    };
    say!(
        "form factors {} ({detail}): {:.2} s, {} rays ({:.2} Mrays/s), {} nonzero, {} pairs culled",
        method,
        ff_stats.seconds,
        ff_stats.rays,
        ff_stats.rays_per_second() / 1e6,
        ff_stats.nonzero,
        ff_stats.culled
    );
    say!(
        "             {} unoccluded pairs solved without rays, {} far pairs by area sampling, {} rows skipped (black)",
        ff_stats.unoccluded_without_rays, ff_stats.area_sampled, ff_stats.rows_skipped
    );
    print_solve(args, &solution, solve_seconds);
    if stderr.is_some() {
        say!(
            "error bars   B from the form factors' {} replicates{}: {:.3} s",
            radiosity::formfactor::matrix::REPLICATES,
            if matrix.has_deviations() {
                ""
            } else {
                " (not kept: entries taken as independent)"
            },
            stderr_seconds
        );
    }
    if ff_stats.unresolved > 0 {
        say!(
            "             {} pairs with every ray blocked kept as 0 with the bound of what the rays missed",
            ff_stats.unresolved
        );
    }
    say!(
        "render       {}x{}, {} spp, {:?} shading: {:.2} s",
        camera.width,
        camera.height,
        opts.spp,
        opts.shading,
        render_seconds
    );
    say!("wrote        {}", args.out.display());
    for p in [&args.preview, &args.patches_out, &args.gltf]
        .into_iter()
        .flatten()
    {
        say!("wrote        {}", p.display());
    }
    Ok(())
}

/// What a bake writes, for [`write_outputs`].
pub(super) struct BakeOutputs<'a> {
    pub frame: &'a render::Frame,
    pub attributes: &'a [(String, String)],
    pub camera: &'a Camera,
    /// `--patches-out`: the scene's patches, their B and B's error bars (may be empty).
    pub per_face: (&'a Scene, &'a [[f64; 3]], &'a [[f64; 3]]),
    /// `--leaves-out` (hierarchical only): the leaf elements and their B.
    pub leaves: Option<(&'a Scene, &'a [[f64; 3]])>,
    /// `--gltf`: the mesh whose B is written (patches, or the hierarchy's leaves).
    pub mesh: (&'a Scene, &'a [[f64; 3]]),
}

/// Writes the EXR and every output asked for; they appear together or not at all.
pub(super) fn write_outputs(args: &BakeArgs, o: &BakeOutputs) -> Result<()> {
    together(|| -> Result<()> {
        write_exr(
            &args.out,
            o.frame,
            o.attributes,
            args.layers.contains(&Layer::Patch),
        )
        .with_context(|| format!("writing {}", args.out.display()))?;
        if let Some(png) = &args.preview {
            write_preview_png(png, o.frame, f32::NAN)
                .with_context(|| format!("writing {}", png.display()))?;
        }
        if let Some(path) = &args.patches_out {
            let (scene, b, stderr) = o.per_face;
            write_patch_results(path, scene, b, stderr)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if let (Some(path), Some((leaves, b))) = (&args.leaves_out, o.leaves) {
            write_patch_results(path, leaves, b, &[])
                .with_context(|| format!("writing {}", path.display()))?;
        }
        if let Some(path) = &args.gltf {
            let (mesh, b) = o.mesh;
            let input = GltfInput {
                radiosity: b,
                smooth: args.shading == super::args::ShadingArg::Smooth,
                exposure: auto_exposure(&o.frame.layers[0].1),
                attributes: o.attributes,
                camera: Some(o.camera),
            };
            write_gltf(path, mesh, &input)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(())
    })
}

/// Fails before any work if an output cannot be written where asked.
pub(super) fn check_outputs(args: &BakeArgs) -> Result<()> {
    let mut outs = vec![(&args.out, &["exr"][..])];
    if let Some(p) = &args.preview {
        outs.push((p, &["png"]));
    }
    if let Some(p) = &args.gltf {
        outs.push((p, &["glb", "gltf"]));
    }
    for (path, exts) in outs {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if !exts.iter().any(|e| ext.as_deref() == Some(*e)) {
            bail!(
                "{}: output must end in .{}",
                path.display(),
                exts.join(" or .")
            );
        }
    }
    for path in [
        Some(&args.out),
        args.preview.as_ref(),
        args.patches_out.as_ref(),
        args.gltf.as_ref(),
    ]
    .into_iter()
    .flatten()
    {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if dir.exists() && !dir.is_dir() {
            bail!("{}: {} is not a directory", path.display(), dir.display());
        }
        if !dir.is_dir() {
            bail!(
                "{}: directory {} does not exist",
                path.display(),
                dir.display()
            );
        }
        // Found now, not after the form factors, solve and render.
        let probe = dir.join(format!(".radiosity-write-test-{}", std::process::id()));
        match std::fs::File::create_new(&probe) {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => bail!("{}: cannot write in {}: {e}", path.display(), dir.display()),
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
    let outputs: Vec<_> = [
        Some(&args.out),
        args.preview.as_ref(),
        args.patches_out.as_ref(),
        args.gltf.as_ref(),
    ]
    .into_iter()
    .flatten()
    .cloned()
    .collect();
    radiosity::output::check_outputs(&scene_files(&args.scene.scene), &outputs)?;
    Ok(())
}

/// Fails before any work on a solver or layer setting that cannot give a meaningful image.
fn check_settings(args: &BakeArgs) -> Result<()> {
    if !(args.tol.is_finite() && args.tol > 0.0) {
        bail!(
            "--tol must be a positive finite fraction (such as 1e-7), got {}",
            args.tol
        );
    }
    if !(args.abs_tol.is_finite() && args.abs_tol >= 0.0) {
        bail!(
            "--abs-tol must be a non-negative finite radiosity (such as 0), got {}",
            args.abs_tol
        );
    }
    if args.tol >= 1.0 {
        bail!(
            "--tol {} would stop before the first bounce is converged: it is a fraction of the largest emitted radiosity, use a value below 1 (such as 1e-7)",
            args.tol
        );
    }
    if args.max_iters == 0 {
        bail!("--max-iters must be at least 1");
    }
    let bounces = args.bounces.unwrap_or(3);
    if args.layers.contains(&Layer::Bounces) && bounces > MAX_BOUNCE_LAYERS {
        bail!(
            "--layers bounces with --bounces {bounces} would write {} image layers (at most {MAX_BOUNCE_LAYERS} bounces): lower --bounces, or leave out --layers bounces",
            bounces + 2
        );
    }
    check_camera_args(&args.camera)
}

/// `--fov` in (0°, 180°), `--up` not zero and the image size within the renderer's, whether
/// or not an `--eye` is given (the framing view would otherwise clamp a size silently).
pub(super) fn check_camera_args(c: &CameraArgs) -> Result<()> {
    for (flag, size) in [("--width", c.width), ("--height", c.height)] {
        if let Some(v) = size.filter(|v| !(1..=render::camera::MAX_SIZE).contains(v)) {
            bail!(
                "{flag} must be in 1..={}, got {v}",
                render::camera::MAX_SIZE
            );
        }
    }
    if let Some(fov) = c.fov {
        if !(fov > 0.0 && fov < 180.0) {
            bail!("--fov: the vertical field of view must be between 0 and 180 degrees (exclusive), got {fov}");
        }
    }
    if let Some(up) = c.up {
        if up.0.length_squared() == 0.0 {
            bail!("--up must not be the zero vector");
        }
    }
    Ok(())
}

/// The camera of `--eye`/`--target`, else the camera file beside `scene_path`, else a view
/// framing the scene's bounds; `--up` and `--fov` apply to whichever is used.
pub(super) fn choose_camera(c: &CameraArgs, scene_path: &Path, scene: &Scene) -> Result<Camera> {
    check_camera_args(c)?;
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
        let cam = load_camera_file(&file, c.width, c.height)?;
        return override_camera(cam, c).with_context(|| format!("camera {}", file.display()));
    }
    let (lo, hi) = scene.bounds();
    let cam = frame_bounds(lo, hi, c.width.unwrap_or(512), c.height.unwrap_or(512));
    override_camera(cam, c)
}

/// `cam` with `--up` and `--fov` applied where given.
fn override_camera(cam: Camera, c: &CameraArgs) -> Result<Camera> {
    if c.up.is_none() && c.fov.is_none() {
        return Ok(cam);
    }
    let up = c.up.map_or(cam.up, |u| u.0);
    let fov = c.fov.unwrap_or(cam.fov_y_deg);
    Ok(Camera::new(
        cam.eye, cam.target, up, fov, cam.width, cam.height,
    )?)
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
        RgbSystem {
            f,
            area: scene.areas(),
            rho: scene.reflectances(),
            e: scene.emitted_radiosity(),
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
    say!(
        "solve        {}: {} of 3 channels solved, iterations [{}], residual {:.3e}, {:.3} s",
        args.solver,
        sol.solves,
        iters.join(", "),
        max_residual(sol),
        seconds
    );
    if let Some(k) = args.bounces {
        say!("bounces      light limited to {k} bounce(s)");
    }
}
