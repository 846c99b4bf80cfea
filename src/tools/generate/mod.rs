//! Scene generators: deterministic test scenes of a requested size, written as OBJ + MTL.
//!
//! `city` is an urban-like block of buildings over a ground plane under an emitting sky
//! panel (the shape of the published urban view-factor benchmarks); `room-clutter` is a
//! closed room with boxes on its floor and a ceiling light; `interior` is a high-albedo hall
//! with columns, arcades, benches and crates, lit by a few small lamps. All are pure
//! functions of (kind, patch count, seed). Faces are split to reach the requested patch count
//! (the one edge length for every face, the largest that reaches it), and the file holds one
//! face per patch, so other commands read it without `--patch-size`.

mod city;
pub mod interior;
mod room;

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use glam::Vec3;

use crate::output::{write_atomically, OutputError};
use crate::scene::{patch_count, subdivide};

/// Which scene to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    City,
    RoomClutter,
    Interior,
}

/// A named diffuse material: reflectance ρ and emitted radiance `Ke`.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: &'static str,
    pub kd: [f32; 3],
    pub ke: [f32; 3],
}

/// An object: convex planar polygons (counter-clockwise from the front) with one material.
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub material: usize,
    pub faces: Vec<Vec<Vec3>>,
}

/// A camera that shows the scene from inside (look-at, vertical field of view in degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraHint {
    pub eye: Vec3,
    pub target: Vec3,
    pub fov_deg: f32,
}

/// A generated scene before splitting.
#[derive(Clone, Debug, Default)]
pub struct Generated {
    pub materials: Vec<Material>,
    pub objects: Vec<Object>,
    /// A view from inside, for scenes that are seen from inside.
    pub camera: Option<CameraHint>,
}

/// Generates `kind` with about `patches` patches (at least the unsplit face count).
pub fn generate(kind: SceneKind, patches: u64, seed: u64) -> Generated {
    let coarse = match kind {
        SceneKind::City => city::city(patches, seed),
        SceneKind::RoomClutter => room::room_clutter(patches, seed),
        SceneKind::Interior => interior::interior(seed),
    };
    split_to(coarse, patches)
}

/// The patch count of `g` split to edge length `size` (`u64::MAX` if it does not fit).
fn count_at(g: &Generated, size: f32) -> u64 {
    g.objects
        .iter()
        .flat_map(|o| &o.faces)
        .try_fold(0u64, |sum, f| sum.checked_add(patch_count(f, size)?))
        .unwrap_or(u64::MAX)
}

/// Splits faces with the largest edge length that gives at least `target` patches.
fn split_to(g: Generated, target: u64) -> Generated {
    let coarse: u64 = g.objects.iter().map(|o| o.faces.len() as u64).sum();
    if target <= coarse {
        return g;
    }
    let longest = g
        .objects
        .iter()
        .flat_map(|o| &o.faces)
        .flat_map(|f| (0..f.len()).map(move |k| f[k].distance(f[(k + 1) % f.len()])))
        .fold(0.0f32, f32::max);
    // Bisection on the edge length: the count falls as the length grows.
    let (mut lo, mut hi) = (longest / (target as f32).sqrt() / 64.0, longest);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if count_at(&g, mid) >= target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let objects = g
        .objects
        .into_iter()
        .map(|o| Object {
            faces: o.faces.iter().flat_map(|f| subdivide(f, lo)).collect(),
            ..o
        })
        .collect();
    Generated {
        materials: g.materials,
        objects,
        camera: g.camera,
    }
}

impl Generated {
    /// Number of faces (= patches when loaded without `--patch-size`).
    pub fn face_count(&self) -> usize {
        self.objects.iter().map(|o| o.faces.len()).sum()
    }

    /// Writes `path` (OBJ) and its MTL beside it (`path` with extension `mtl`), atomically
    /// and together: both appear or neither.
    pub fn write_obj(&self, path: &Path, header: &str) -> Result<(), OutputError> {
        crate::output::together(|| self.write_obj_and_mtl(path, header))
    }

    fn write_obj_and_mtl(&self, path: &Path, header: &str) -> Result<(), OutputError> {
        let mtl_path = path.with_extension("mtl");
        let mtl_name = mtl_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene.mtl".into());
        let mut mtl = String::new();
        for m in &self.materials {
            let _ = writeln!(
                mtl,
                "newmtl {}\nKd {} {} {}",
                m.name, m.kd[0], m.kd[1], m.kd[2]
            );
            if m.ke.iter().any(|&k| k > 0.0) {
                let _ = writeln!(mtl, "Ke {} {} {}", m.ke[0], m.ke[1], m.ke[2]);
            }
        }
        write_atomically(&mtl_path, |w| {
            w.write_all(mtl.as_bytes())
                .map_err(|source| OutputError::Io {
                    path: mtl_path.clone(),
                    source,
                })
        })?;
        write_atomically(path, |w| {
            self.write_obj_body(w, header, &mtl_name)
                .map_err(|source| OutputError::Io {
                    path: path.to_path_buf(),
                    source,
                })
        })
    }

    fn write_obj_body(&self, w: &mut impl Write, header: &str, mtl: &str) -> io::Result<()> {
        writeln!(w, "# {header}")?;
        writeln!(w, "mtllib {mtl}")?;
        let mut next = 1usize;
        for o in &self.objects {
            writeln!(w, "o {}", o.name)?;
            writeln!(w, "usemtl {}", self.materials[o.material].name)?;
            for f in &o.faces {
                for v in f {
                    writeln!(w, "v {} {} {}", v.x, v.y, v.z)?;
                }
                write!(w, "f")?;
                for k in 0..f.len() {
                    write!(w, " {}", next + k)?;
                }
                writeln!(w)?;
                next += f.len();
            }
        }
        Ok(())
    }
}

/// The four walls and top of an axis-aligned box, facing outward (no bottom face).
pub(crate) fn box_shell(lo: Vec3, hi: Vec3) -> Vec<Vec<Vec3>> {
    let (a, b) = (lo, hi);
    vec![
        // -x, +x, -z, +z walls, then the roof (+y).
        vec![
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(a.x, b.y, a.z),
        ],
        vec![
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(b.x, b.y, b.z),
            Vec3::new(b.x, a.y, b.z),
        ],
        vec![
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(b.x, a.y, a.z),
        ],
        vec![
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(b.x, b.y, b.z),
            Vec3::new(a.x, b.y, b.z),
        ],
        vec![
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
            Vec3::new(b.x, b.y, a.z),
        ],
    ]
}

/// A uniform number in [0, 1) from (seed, a, b), counter-based.
pub(crate) fn unit(seed: u64, a: u64, b: u64) -> f32 {
    (crate::sampling::hash64(seed, a, b, 0x0067_656e) >> 40) as f32 / (1u64 << 24) as f32
}
