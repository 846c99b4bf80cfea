//! The full final gather (`GatherOptions::bounce`) against a closed form, the furnace, where
//! every pixel of either method must be `E / (1 − ρ) / π` within its bar; and the gather and
//! the hierarchy's residual pass are deterministic on any thread count.

use std::f64::consts::PI;
use std::fs;
use std::path::{Path, PathBuf};

use glam::Vec3;
use radiosity::bake::{bake, BakeConfig, BakeMethod, PatchSize};
use radiosity::render::GatherOptions;

/// The corners of the unit box's six faces, each wound so that its normal points inwards.
fn box_faces() -> Vec<[Vec3; 4]> {
    let c = Vec3::splat(0.5);
    let mut faces = Vec::new();
    for axis in 0..3 {
        for side in [0.0f32, 1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |a: f32, b: f32| {
                let mut p = Vec3::ZERO;
                p[axis] = side;
                p[u] = a;
                p[v] = b;
                p
            };
            let mut q = [
                corner(0., 0.),
                corner(1., 0.),
                corner(1., 1.),
                corner(0., 1.),
            ];
            let n = (q[1] - q[0]).cross(q[2] - q[0]);
            if n.dot(c - q[0]) < 0.0 {
                q.reverse();
            }
            faces.push(q);
        }
    }
    faces
}

/// Writes the unit box with reflectance `rho` and emitted radiance `radiance[k]` on face `k`.
fn write_box(dir: &Path, rho: f64, radiance: [f64; 6]) -> PathBuf {
    let (mut obj, mut mtl) = (String::from("mtllib b.mtl\n"), String::new());
    for (k, q) in box_faces().iter().enumerate() {
        obj += &format!("o f{k}\nusemtl m{k}\n");
        for v in q {
            obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
        }
        let i = 4 * k + 1;
        obj += &format!("f {} {} {} {}\n", i, i + 1, i + 2, i + 3);
        let l = radiance[k];
        mtl += &format!("newmtl m{k}\nKd {rho} {rho} {rho}\nKe {l} {l} {l}\n");
    }
    fs::write(dir.join("b.mtl"), mtl).expect("mtl");
    let path = dir.join("b.obj");
    fs::write(&path, obj).expect("obj");
    path
}

/// A bake of the box from inside, faces whole.
fn box_config(scene: PathBuf, dir: &Path) -> BakeConfig {
    let mut config = BakeConfig::new(scene, dir.join("b.exr"));
    config.patch_size = PatchSize::Fixed(10.0);
    config.layers.stderr = true;
    config.camera.eye = Some(Vec3::new(0.5, 0.5, 0.9));
    config.camera.target = Some(Vec3::new(0.45, 0.4, 0.0));
    config.camera.fov = Some(80.0);
    (config.camera.width, config.camera.height) = (Some(32), Some(24));
    config.render.spp = 4;
    config
}

fn full_gather() -> Option<GatherOptions> {
    Some(GatherOptions {
        rays: 4,
        bounce: Some(16),
    })
}

/// The furnace: every face emits `E = 1` and reflects ρ = 0.5, so `B = 2` everywhere and
/// every pixel is `2/π`. Through the full gather each pixel is `L_e + ρ (direct + gathered
/// bounce) / π`, with the direct light from five faces' exact form factors and the bounce
/// from cosine rays: both methods must give `2/π` within 4 bars of the pixel (the bars are
/// small: every ray brings the same light), and the bars must be small.
#[test]
fn the_full_gather_of_the_furnace_is_e_over_one_minus_rho_in_every_pixel() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = write_box(dir.path(), 0.5, [1.0 / PI; 6]);
    for method in [None, Some(BakeMethod::Hierarchical)] {
        let mut config = box_config(scene.clone(), dir.path());
        config.gather = full_gather().into();
        config.method = method;
        let baked = bake(&config, &()).expect("bake");
        let rgb = baked.frame.layer("rgb").expect("rgb");
        let stderr = baked.frame.layer("stderr").expect("stderr");
        let want = 2.0 / PI;
        let mut seen = 0;
        for (v, s) in rgb.iter().zip(stderr) {
            if v[0] == 0.0 {
                continue; // no front face: none here but the pixel corners
            }
            let (v, s) = (f64::from(v[0]), f64::from(s[0]));
            assert!(
                (v - want).abs() <= 4.0 * s + 2e-3 * want,
                "{method:?}: pixel {v} vs {want} (bar {s})"
            );
            assert!(s < 0.02 * want, "{method:?}: bar {s} of {want}");
            seen += 1;
        }
        assert!(seen > 700, "{method:?}: only {seen} pixels");
    }
}

/// The gather's and the residual pass's streams are keyed by pixel, sample and ray, and by
/// leaf and point: one thread and two give the same image, bars and radiosity, bit for bit.
#[test]
fn the_full_gather_and_the_residual_pass_are_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().expect("temp dir");
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let mut radiance = [0.0; 6];
            radiance[0] = 1.0 / PI;
            let scene = write_box(dir.path(), 0.8, radiance);
            let mut config = box_config(scene, dir.path());
            config.method = Some(BakeMethod::Hierarchical);
            config.gather = full_gather().into();
            config.hierarchy.residual.passes = 1;
            let baked = bake(&config, &()).expect("bake");
            (baked.frame, baked.b)
        })
    };
    let (one, two) = (on(1), on(2));
    let noise = one.0.layer("noise").expect("noise");
    assert!(noise.iter().any(|p| p[0] > 0.0), "the noise layer is empty");
    assert!(one == two, "the bake depends on the thread count");
}
