//! The engine's own OBJ/MTL reader against an independent one (`tobj`): on the shipped scenes
//! and a small plain OBJ, both must give the same faces (corner positions), the same object
//! of each face and the same material values.

use std::fs;
use std::path::Path;

use radiosity::scene::{self, LoadOptions, Scene};

/// A face as a reader gives it: its object's name, its corners in order, its ρ and `L_e`.
#[derive(Debug, PartialEq)]
struct Face {
    object: String,
    corners: Vec<[f32; 3]>,
    reflectance: [f32; 3],
    emission: [f32; 3],
}

/// ρ of a face without a material or a material without `Kd` (the engine's documented grey).
const GREY: [f32; 3] = [0.5; 3];

/// The faces of `path` as `tobj` reads them, in file order.
fn tobj_faces(path: &Path) -> Vec<Face> {
    let (models, materials) = tobj::load_obj(
        path,
        &tobj::LoadOptions {
            triangulate: false,
            single_index: false,
            ignore_points: true,
            ignore_lines: true,
        },
    )
    .expect("tobj reads the file");
    let materials = materials.expect("tobj reads the materials");
    let mut out = Vec::new();
    for model in &models {
        let mesh = &model.mesh;
        let material = mesh.material_id.map(|m| &materials[m]);
        let arities: Vec<usize> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.iter().map(|&a| a as usize).collect()
        };
        let mut start = 0;
        for arity in arities {
            let corners = mesh.indices[start..start + arity]
                .iter()
                .map(|&i| {
                    let k = 3 * i as usize;
                    [
                        mesh.positions[k],
                        mesh.positions[k + 1],
                        mesh.positions[k + 2],
                    ]
                })
                .collect();
            start += arity;
            out.push(Face {
                object: model.name.clone(),
                corners,
                reflectance: material.and_then(|m| m.diffuse).unwrap_or(GREY),
                emission: material.and_then(|m| m.emissive).unwrap_or([0.0; 3]),
            });
        }
    }
    out
}

/// The faces of `scene` (patches of one input face gathered again), in file order. A face
/// the loader had to split (a non-planar quad into triangles) gives the corners of its pieces
/// in first-seen order, which for a fan from the first corner is the face's own order.
fn engine_faces(scene: &Scene) -> Vec<Face> {
    let mut out: Vec<Face> = Vec::new();
    let mut last = None;
    for p in &scene.patches {
        let corners: Vec<[f32; 3]> = p.vertices.iter().map(|v| v.to_array()).collect();
        if last == Some((p.object, p.face)) {
            let face = out.last_mut().expect("a face was started");
            for c in corners {
                if !face.corners.contains(&c) {
                    face.corners.push(c);
                }
            }
            continue;
        }
        last = Some((p.object, p.face));
        out.push(Face {
            object: scene.objects[p.object as usize].clone(),
            corners,
            reflectance: p.reflectance,
            emission: p.emission,
        });
    }
    out
}

fn same_faces(path: &Path) -> usize {
    let scene = scene::load(path, &LoadOptions::default()).expect("the engine reads the file");
    assert_eq!(scene.origin, glam::DVec3::ZERO, "{}", path.display());
    let ours = engine_faces(&scene);
    let theirs = tobj_faces(path);
    assert_eq!(ours.len(), theirs.len(), "{}: face counts", path.display());
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        assert_eq!(a, b, "{} face {k}", path.display());
    }
    ours.len()
}

#[test]
fn the_shipped_scenes_read_as_tobj_reads_them() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names: Vec<_> = fs::read_dir(&dir)
        .expect("scenes/")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "obj"))
        .collect();
    names.sort();
    assert!(names.len() >= 5, "shipped scenes: {names:?}");
    let faces: usize = names.iter().map(|p| same_faces(p)).sum();
    // 3 + 16 + 2 + 2 + 6 `f` lines in the five shipped scenes.
    assert!(faces >= 29, "{faces} faces");
}

#[test]
fn a_plain_obj_reads_as_tobj_reads_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mtl = "newmtl white\nKd 0.75 0.7 0.65\n\nnewmtl lamp\nKd 0 0 0\nKe 12 10 8\n\
               newmtl bare\nKe 0 0 0\n";
    // Two objects, a material change inside one, negative and texture/normal indices, a
    // triangle, a quad and a convex pentagon.
    let obj = "mtllib p.mtl\n\
               o room\nusemtl white\n\
               v 0 0 0\nv 2 0 0\nv 2 0 2\nv 0 0 2\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvn 0 1 0\n\
               f 1/1/1 4/2/1 3/3/1 2/1/1\n\
               v 0 1 0\nv 0 1 2\n\
               f -6 -1 -2\n\
               usemtl bare\n\
               v 2 1 0\nv 2 1.5 1\nv 2 1 2\nv 2 0.5 2.5\n\
               f 2 3 -1 -2 -3\n\
               o lamp\nusemtl lamp\n\
               v 0.5 1.9 0.5\nv 1.5 1.9 0.5\nv 1.5 1.9 1.5\nv 0.5 1.9 1.5\n\
               f -4 -3//1 -2 -1\n";
    fs::write(dir.path().join("p.mtl"), mtl).expect("write mtl");
    let path = dir.path().join("p.obj");
    fs::write(&path, obj).expect("write obj");
    assert_eq!(same_faces(&path), 4);
    // And the values themselves, not only agreement: the lamp's Ke, the bare material's grey.
    let faces = engine_faces(&scene::load(&path, &LoadOptions::default()).expect("loads"));
    assert_eq!(faces[3].object, "lamp");
    assert_eq!(faces[3].emission, [12.0, 10.0, 8.0]);
    assert_eq!(faces[2].reflectance, GREY);
    assert_eq!(faces[2].corners.len(), 5);
}
