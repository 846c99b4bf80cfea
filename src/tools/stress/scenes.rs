//! The stress scenes, built programmatically: rectangles, boxes and emitters with exact
//! answers in Howell's catalogue or the furnace law.

use glam::Vec3;

use crate::scene::{Patch, Scene};

/// The rectangle `o, o + u, o + u + v, o + v` (front side `u × v`).
pub fn rect(o: Vec3, u: Vec3, v: Vec3, rho: f32, radiance: f32) -> Patch {
    // Scenes here are built from finite, non-degenerate rectangles; a zero-area one is a bug.
    Patch::new(
        0,
        0,
        0,
        vec![o, o + u, o + u + v, o + v],
        [rho; 3],
        [radiance; 3],
    )
    .expect("stress rectangles are not degenerate")
}

fn scene(name: &str, patches: Vec<Patch>) -> Scene {
    let objects = (0..patches.len()).map(|k| format!("p{k}")).collect();
    let patches = patches
        .into_iter()
        .enumerate()
        .map(|(k, mut p)| {
            p.object = k as u32;
            p
        })
        .collect();
    Scene::from_patches(name, objects, patches)
}

/// Patch 0: `w × l` in `z = 0` facing +z; patch 1: `h × l` in `x = 0` facing +x; they share
/// the edge of length `l` along y (Howell C-14 from 0 to 1).
pub fn perpendicular(w: f32, h: f32, l: f32) -> Scene {
    scene(
        "perpendicular",
        vec![
            rect(
                Vec3::ZERO,
                Vec3::new(w, 0.0, 0.0),
                Vec3::new(0.0, l, 0.0),
                0.5,
                0.0,
            ),
            rect(
                Vec3::ZERO,
                Vec3::new(0.0, l, 0.0),
                Vec3::new(0.0, 0.0, h),
                0.5,
                0.0,
            ),
        ],
    )
}

/// Directly opposed `a × b` rectangles `c` apart: patch 0 in `z = 0` facing up, patch 1 in
/// `z = c` facing down (Howell C-11).
pub fn parallel(a: f32, b: f32, c: f32) -> Scene {
    scene(
        "parallel",
        vec![
            rect(
                Vec3::ZERO,
                Vec3::new(a, 0.0, 0.0),
                Vec3::new(0.0, b, 0.0),
                0.5,
                0.0,
            ),
            rect(
                Vec3::new(0.0, 0.0, c),
                Vec3::new(0.0, b, 0.0),
                Vec3::new(a, 0.0, 0.0),
                0.5,
                0.0,
            ),
        ],
    )
}

/// `scene` with every corner multiplied by `k`.
pub fn scaled(scene: &Scene, k: f32) -> Scene {
    let patches = scene
        .patches
        .iter()
        .map(|p| {
            let v = p.vertices.iter().map(|&v| v * k).collect();
            Patch::new(p.id, p.object, p.face, v, p.reflectance, p.emission)
                .expect("scaling keeps patches non-degenerate")
        })
        .collect();
    Scene::from_patches(&scene.name, scene.objects.clone(), patches)
}

/// The six inward faces of the cube `[0, s]³` moved by `at`, all with reflectance `rho` and
/// emitted radiance `radiance`. Order: floor, ceiling, y = 0, y = s, x = 0, x = s.
pub fn box_faces(at: Vec3, s: f32, rho: f32, radiance: f32) -> Vec<Patch> {
    let (x, y, z) = (Vec3::X * s, Vec3::Y * s, Vec3::Z * s);
    let f = |o: Vec3, u: Vec3, v: Vec3| rect(at + o, u, v, rho, radiance);
    vec![
        f(Vec3::ZERO, x, y),
        f(z, y, x),
        f(Vec3::ZERO, z, x),
        f(y, x, z),
        f(Vec3::ZERO, y, z),
        f(x, z, y),
    ]
}

/// A closed unit box (furnace).
pub fn closed_box(rho: f32, radiance: f32) -> Scene {
    scene("closed box", box_faces(Vec3::ZERO, 1.0, rho, radiance))
}

/// Two closed unit boxes far apart, one emitting `hi`, the other `lo` (radiance), ρ = 0.5.
pub fn two_boxes(hi: f32, lo: f32) -> Scene {
    let mut p = box_faces(Vec3::ZERO, 1.0, 0.5, hi);
    p.extend(box_faces(Vec3::new(3.0, 0.5, 0.25), 1.0, 0.5, lo));
    scene("two boxes", p)
}

/// An emitter in `z = 0` facing +z, with a floor and a wall wholly behind its plane.
pub fn emitter_facing_away() -> Scene {
    scene(
        "facing away",
        vec![
            rect(Vec3::ZERO, Vec3::X, Vec3::Y, 0.5, 1.0),
            rect(Vec3::new(0.0, 0.0, -1.0), Vec3::X, Vec3::Y, 0.5, 0.0),
            rect(Vec3::new(0.0, 0.0, -1.0), Vec3::Y, Vec3::Z * 0.5, 0.5, 0.0),
        ],
    )
}
