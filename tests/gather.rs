//! The final gather (`BakeConfig::gather`) against Lambert's closed form: a square emitter
//! over a floor, with nothing to interreflect, lights each floor pixel by the exact form
//! factor from the pixel's own points, and a blocker's umbra gets no direct light at all.

use std::f64::consts::PI;
use std::fs;
use std::path::Path;

use glam::Vec3;
use radiosity::bake::{bake, BakeConfig, Baked, PatchSize};
use radiosity::render::GatherOptions;

const RHO: f64 = 0.5;
const LE: f64 = 2.0;
/// The emitter: x, z in [−HALF, HALF] at height H, facing down.
const HALF: f64 = 0.25;
const H: f64 = 0.5;

/// Writes the floor (x, z in [−1, 1], facing up), the emitter and, if `blocker`, a black
/// square of half-width 0.4 at height 0.25 facing up; returns the OBJ's path.
fn write_scene(dir: &Path, blocker: bool) -> std::path::PathBuf {
    let mut obj = String::from("mtllib s.mtl\no floor\nusemtl floor\n");
    obj += "v -1 0 -1\nv -1 0 1\nv 1 0 1\nv 1 0 -1\nf 1 2 3 4\n";
    obj += "o light\nusemtl light\n";
    obj += &format!("v -{HALF} {H} -{HALF}\nv {HALF} {H} -{HALF}\nv {HALF} {H} {HALF}\nv -{HALF} {H} {HALF}\nf 5 6 7 8\n");
    if blocker {
        obj += "o blocker\nusemtl black\n";
        obj += "v -0.4 0.25 -0.4\nv -0.4 0.25 0.4\nv 0.4 0.25 0.4\nv 0.4 0.25 -0.4\nf 9 10 11 12\n";
    }
    let mtl = format!(
        "newmtl floor\nKd {RHO} {RHO} {RHO}\nnewmtl light\nKd 0 0 0\nKe {LE} {LE} {LE}\nnewmtl black\nKd 0 0 0\n"
    );
    fs::write(dir.join("s.mtl"), mtl).expect("mtl");
    let path = dir.join("s.obj");
    fs::write(&path, obj).expect("obj");
    path
}

fn bake_scene(dir: &Path, blocker: bool, gather: bool) -> Baked {
    let scene = write_scene(dir, blocker);
    let mut config = BakeConfig::new(scene, dir.join("out.exr"));
    config.patch_size = PatchSize::Fixed(10.0);
    config.layers.stderr = true;
    config.camera.eye = Some(Vec3::new(0.0, 0.2, 1.1));
    config.camera.target = Some(Vec3::new(0.0, 0.0, 0.0));
    config.camera.fov = Some(70.0);
    (config.camera.width, config.camera.height) = (Some(64), Some(48));
    config.gather = gather
        .then_some(GatherOptions {
            rays: 8,
            ..GatherOptions::default()
        })
        .into();
    bake(&config, &()).expect("bake")
}

/// `F` from a point on the floor at `(x, z)` to the emitter: Howell's corner formula for a
/// parallel rectangle, by inclusion–exclusion over the corners (odd in both offsets).
fn exact_f(x: f64, z: f64) -> f64 {
    let corner = |a: f64, b: f64| {
        let (a, b) = (a / H, b / H);
        let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * PI)
    };
    let (x0, x1, z0, z1) = (-HALF - x, HALF - x, -HALF - z, HALF - z);
    corner(x1, z1) - corner(x0, z1) - corner(x1, z0) + corner(x0, z0)
}

/// The floor points (x, z) of a 3 × 3 grid over pixel `(px, py)`, if all of them are on
/// the floor.
fn pixel_floor_points(baked: &Baked, px: u32, py: u32) -> Option<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    for i in 0..3 {
        for j in 0..3 {
            let (o, d) = baked
                .camera
                .ray(px as f32 + i as f32 / 2.0, py as f32 + j as f32 / 2.0);
            let (o, d) = (o.as_dvec3(), d.as_dvec3());
            if d.y >= 0.0 {
                return None;
            }
            let p = o + d * (-o.y / d.y);
            if p.x.abs() > 0.99 || p.z.abs() > 0.99 {
                return None;
            }
            out.push((p.x, p.z));
        }
    }
    Some(out)
}

fn floor_id(baked: &Baked) -> u32 {
    baked
        .scene
        .patches
        .iter()
        .find(|p| p.normal.y > 0.5 && p.reflectance[0] > 0.0)
        .expect("floor")
        .id
}

/// Each floor pixel is `ρ L_e F_{x→e}` over its points within its error bar (both ways);
/// without the gather the floor is one patch-constant value, far off under the emitter's
/// edge.
#[test]
fn gathered_floor_pixels_are_the_closed_form_at_their_points() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (with, without) = (
        bake_scene(dir.path(), false, true),
        bake_scene(dir.path(), false, false),
    );
    let floor = floor_id(&with);
    let rgb = with.frame.layer("rgb").expect("rgb");
    let stderr = with.frame.layer("stderr").expect("stderr");
    let flat = without.frame.layer("rgb").expect("rgb");
    let (mut checked, mut far_off) = (0, 0);
    for py in 0..with.frame.height {
        for px in 0..with.frame.width {
            let k = (py * with.frame.width + px) as usize;
            if with.frame.patch_id[k] != floor {
                continue;
            }
            let Some(points) = pixel_floor_points(&with, px, py) else {
                continue;
            };
            let want: Vec<f64> = points
                .iter()
                .map(|&(x, z)| RHO * LE * exact_f(x, z))
                .collect();
            let lo = want.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = want.iter().copied().fold(0.0, f64::max);
            let got = f64::from(rgb[k][0]);
            let tol = 4.0 * f64::from(stderr[k][0]) + 1e-3 * (hi - lo) + 1e-5 * hi + 1e-7;
            assert!(
                got >= lo - tol && got <= hi + tol,
                "pixel ({px}, {py}): {got} outside [{lo}, {hi}] ± {tol}"
            );
            checked += 1;
            let mid = 0.5 * (lo + hi);
            if (f64::from(flat[k][0]) - mid).abs() > 0.3 * mid {
                far_off += 1;
            }
        }
    }
    assert!(checked > 200, "only {checked} floor pixels checked");
    assert!(
        far_off > 20,
        "without the gather only {far_off} pixels are off by 30 %: the test could not fail"
    );
}

/// Floor points whose every line to the emitter's corners crosses the blocker (|x|, |z| ≤
/// 0.55, see `write_scene`) see none of it: with the gather those pixels are black, without
/// it they carry the floor's patch-constant light.
#[test]
fn pixels_in_the_umbra_get_no_direct_light() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (with, without) = (
        bake_scene(dir.path(), true, true),
        bake_scene(dir.path(), true, false),
    );
    let floor = floor_id(&with);
    let rgb = with.frame.layer("rgb").expect("rgb");
    let flat = without.frame.layer("rgb").expect("rgb");
    let mut umbra = 0;
    for py in 0..with.frame.height {
        for px in 0..with.frame.width {
            let k = (py * with.frame.width + px) as usize;
            if with.frame.patch_id[k] != floor {
                continue;
            }
            let Some(points) = pixel_floor_points(&with, px, py) else {
                continue;
            };
            if points.iter().all(|&(x, z)| x.abs() < 0.5 && z.abs() < 0.5) {
                umbra += 1;
                assert!(
                    rgb[k].iter().all(|c| c.abs() < 1e-9),
                    "pixel ({px}, {py}) in the umbra: {:?}",
                    rgb[k]
                );
                assert!(flat[k][0] > 1e-3, "without the gather: {:?}", flat[k]);
            }
        }
    }
    assert!(umbra > 20, "only {umbra} umbra pixels");
}

/// The hierarchical bake gathers too: with the floor one element (nothing to interreflect),
/// each floor pixel is `ρ L_e F_{x→e}` over its points (the emitter wholly visible: exact,
/// no noise), while the same bake without the gather is the element's constant, far off.
#[test]
fn the_hierarchical_bake_gathers_the_closed_form_too() {
    use radiosity::bake::{BakeMethod, HierarchySettings};
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = write_scene(dir.path(), false);
    let run = |gather: bool| {
        let mut config = BakeConfig::new(scene.clone(), dir.path().join("h.exr"));
        config.camera.eye = Some(Vec3::new(0.0, 0.2, 1.1));
        config.camera.target = Some(Vec3::new(0.0, 0.0, 0.0));
        config.camera.fov = Some(70.0);
        (config.camera.width, config.camera.height) = (Some(64), Some(48));
        config.gather = gather
            .then_some(GatherOptions {
                rays: 8,
                ..GatherOptions::default()
            })
            .into();
        config.method = Some(BakeMethod::Hierarchical);
        config.hierarchy = HierarchySettings {
            min_element: Some(10.0),
            ..HierarchySettings::default()
        };
        // The direct gather replaces the links' direct light, which residual passes add back.
        config.hierarchy.residual.passes = 0;
        bake(&config, &()).expect("hierarchical bake")
    };
    let (with, without) = (run(true), run(false));
    // Residual passes replace the links' direct light that the direct gather takes out.
    let mut refused = BakeConfig::new(scene.clone(), dir.path().join("r.exr"));
    refused.method = Some(BakeMethod::Hierarchical);
    refused.gather = Some(GatherOptions::default()).into();
    refused.hierarchy.residual.passes = 2;
    assert!(
        matches!(
            bake(&refused, &()),
            Err(radiosity::bake::BakeError::Invalid(
                radiosity::bake::SettingError::DirectGatherWithPasses
            ))
        ),
        "the direct gather with residual passes is refused"
    );
    let leaves = &with.hierarchy().expect("the hierarchy ran").leaves;
    let floor = leaves
        .patches
        .iter()
        .find(|p| p.normal.y > 0.5 && p.reflectance[0] > 0.0)
        .expect("floor")
        .id;
    let rgb = with.frame.layer("rgb").expect("rgb");
    let flat = without.frame.layer("rgb").expect("rgb");
    let (mut checked, mut far_off) = (0, 0);
    for py in 0..with.frame.height {
        for px in 0..with.frame.width {
            let k = (py * with.frame.width + px) as usize;
            if with.frame.patch_id[k] != floor {
                continue;
            }
            let Some(points) = pixel_floor_points(&with, px, py) else {
                continue;
            };
            if d_outside(&points) {
                continue;
            }
            let want: Vec<f64> = points
                .iter()
                .map(|&(x, z)| RHO * LE * exact_f(x, z))
                .collect();
            let lo = want.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = want.iter().copied().fold(0.0, f64::max);
            let got = f64::from(rgb[k][0]);
            let tol = 1e-3 * (hi - lo) + 1e-5 * hi + 1e-7;
            assert!(
                got >= lo - tol && got <= hi + tol,
                "pixel ({px}, {py}): {got} outside [{lo}, {hi}] ± {tol}"
            );
            checked += 1;
            let mid = 0.5 * (lo + hi);
            if (f64::from(flat[k][0]) - mid).abs() > 0.3 * mid {
                far_off += 1;
            }
        }
    }
    assert!(checked > 200, "only {checked} floor pixels checked");
    assert!(
        far_off > 20,
        "without the gather only {far_off} pixels off by 30 %"
    );
}

/// Some point off the floor (or not below the camera).
fn d_outside(points: &[(f64, f64)]) -> bool {
    points
        .iter()
        .any(|&(x, z)| !(x.abs() <= 0.99 && z.abs() <= 0.99))
}

/// The gather's random streams are keyed by pixel, sample and emitter: one thread and two
/// give the same image and error bars, bit for bit (penumbra pixels included).
#[test]
fn the_gathered_image_is_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().expect("temp dir");
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| bake_scene(dir.path(), true, true).frame)
    };
    let (one, two) = (on(1), on(2));
    let stderr = one.layer("stderr").expect("stderr");
    assert!(
        stderr.iter().any(|p| p[0] > 0.0),
        "the stderr layer is empty"
    );
    assert!(one == two, "the image depends on the thread count");
}
