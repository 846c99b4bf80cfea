//! `radiosity generate`: deterministic test scenes of a requested size.

use anyhow::{bail, Context, Result};

use radiosity::tools::generate::{generate, CameraHint, SceneKind};

use super::args::{GenerateArgs, GenerateKind};

/// The generated camera as `bake` and `pathtrace` flags.
fn camera_options(c: &CameraHint) -> String {
    let v = |p: glam::Vec3| format!("{},{},{}", p.x, p.y, p.z);
    format!(
        "--eye {} --target {} --fov {}",
        v(c.eye),
        v(c.target),
        c.fov_deg
    )
}

pub fn run(args: &GenerateArgs) -> Result<()> {
    if args.out.extension().and_then(|e| e.to_str()) != Some("obj") {
        bail!("{}: output must end in .obj", args.out.display());
    }
    radiosity::output::check_outputs(&[], &[args.out.clone(), args.out.with_extension("mtl")])?;
    let kind = match args.kind {
        GenerateKind::City => SceneKind::City,
        GenerateKind::RoomClutter => SceneKind::RoomClutter,
        GenerateKind::Interior => SceneKind::Interior,
    };
    let scene = generate(kind, args.patches, args.seed);
    let camera = scene.camera.as_ref().map(camera_options);
    let mut header = format!(
        "radiosity generate {:?} --patches {} --seed {}: {} faces (one patch each)",
        kind,
        args.patches,
        args.seed,
        scene.face_count()
    );
    if let Some(camera) = &camera {
        header.push_str(&format!("; camera {camera}"));
    }
    scene
        .write_obj(&args.out, &header)
        .with_context(|| format!("writing {}", args.out.display()))?;
    say!(
        "wrote        {} ({} patches)",
        args.out.display(),
        scene.face_count()
    );
    if let Some(camera) = &camera {
        say!("camera       {camera}");
    }
    Ok(())
}
