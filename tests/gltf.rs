//! `bake --gltf`: the file read back by an independent reader (the `gltf` crate), its values
//! checked against the bake's own `--patches-out` and the laws of the format.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use radiosity::output::{write_gltf, GltfInput};
use radiosity::scene::{load, LoadOptions};
use serde_json::Value;

use crate::support::{run_cli, scene_path};

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// Bakes the Cornell box at a coarse patch size into `dir/NAME` (+ patches JSON).
fn bake(dir: &Path, name: &str, shading: &str) -> (gltf::Document, Vec<Vec<u8>>, Value) {
    let scene = scene_path("cornell-box");
    let out = dir.join("c.exr");
    let file = dir.join(name);
    let patches = dir.join("p.json");
    let o = run_cli(
        &[
            "bake",
            s(&scene),
            "--out",
            s(&out),
            "--gltf",
            s(&file),
            "--patches-out",
            s(&patches),
            "--patch-size",
            "150",
            "--samples",
            "16",
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "1",
            "--shading",
            shading,
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (doc, buffers) = read(&file);
    let results: Value =
        serde_json::from_str(&fs::read_to_string(&patches).expect("patches")).expect("json");
    (doc, buffers, results)
}

/// The document and its buffers: the GLB's binary chunk, or a `.gltf`'s base64 data URI.
fn read(path: &Path) -> (gltf::Document, Vec<Vec<u8>>) {
    let gltf = gltf::Gltf::from_slice(&fs::read(path).expect("read"))
        .expect("the gltf crate reads the file");
    let buffers = gltf
        .buffers()
        .map(|b| match b.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().expect("GLB binary chunk"),
            gltf::buffer::Source::Uri(uri) => {
                use base64::Engine as _;
                let data = uri
                    .strip_prefix("data:application/octet-stream;base64,")
                    .expect("embedded buffer");
                base64::engine::general_purpose::STANDARD
                    .decode(data)
                    .expect("base64")
            }
        })
        .collect();
    (gltf.document, buffers)
}

/// Reads `count` f32 triples of `accessor` straight from its buffer view.
fn vec3s(accessor: &gltf::Accessor, buffers: &[Vec<u8>]) -> Vec<[f32; 3]> {
    assert_eq!(accessor.data_type(), gltf::accessor::DataType::F32);
    assert_eq!(accessor.dimensions(), gltf::accessor::Dimensions::Vec3);
    let view = accessor.view().expect("a buffer view");
    let data = &buffers[view.buffer().index()];
    let start = view.offset() + accessor.offset();
    let stride = view.stride().unwrap_or(12);
    (0..accessor.count())
        .map(|k| {
            let at = start + k * stride;
            std::array::from_fn(|c| {
                let b = &data[at + 4 * c..at + 4 * c + 4];
                f32::from_le_bytes([b[0], b[1], b[2], b[3]])
            })
        })
        .collect()
}

struct Mesh {
    name: String,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    colors: Vec<[f32; 3]>,
    radiance: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

fn meshes(doc: &gltf::Document, buffers: &[Vec<u8>]) -> Vec<Mesh> {
    doc.meshes()
        .map(|m| {
            let mut mesh = Mesh {
                name: m.name().unwrap_or("").to_string(),
                positions: Vec::new(),
                normals: Vec::new(),
                colors: Vec::new(),
                radiance: Vec::new(),
                triangles: Vec::new(),
            };
            for p in m.primitives() {
                assert_eq!(p.mode(), gltf::mesh::Mode::Triangles);
                for (semantic, accessor) in p.attributes() {
                    let values = vec3s(&accessor, buffers);
                    let slot = match semantic.to_string().as_str() {
                        "POSITION" => &mut mesh.positions,
                        "NORMAL" => &mut mesh.normals,
                        "COLOR_0" => &mut mesh.colors,
                        "_RADIANCE" => &mut mesh.radiance,
                        other => panic!("unexpected attribute {other}"),
                    };
                    // All primitives of a mesh share its vertex arrays.
                    if slot.is_empty() {
                        *slot = values;
                    } else {
                        assert_eq!(*slot, values, "primitives share the vertex arrays");
                    }
                }
                let reader = p.reader(|b| Some(&buffers[b.index()][..]));
                let indices: Vec<u32> =
                    reader.read_indices().expect("indices").into_u32().collect();
                assert_eq!(indices.len() % 3, 0);
                mesh.triangles
                    .extend(indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
            }
            mesh
        })
        .collect()
}

fn area(p: &[[f32; 3]], t: [u32; 3]) -> f64 {
    let v = t.map(|i| glam::DVec3::from(p[i as usize].map(f64::from)));
    0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length()
}

/// An object's patches in the bake's `--patches-out`: Σ area, Σ area · B/π per channel, and
/// each patch's B/π as f32.
type ObjectTotals = (f64, [f64; 3], Vec<[f32; 3]>);

fn per_object(results: &Value) -> BTreeMap<String, ObjectTotals> {
    let mut out: BTreeMap<String, ObjectTotals> = BTreeMap::new();
    for p in results["patches"].as_array().expect("patches") {
        let name = p["object"].as_str().expect("object").to_string();
        let a = p["area"].as_f64().expect("area");
        let b: Vec<f64> = p["radiosity"]
            .as_array()
            .expect("B")
            .iter()
            .map(|x| x.as_f64().expect("f64"))
            .collect();
        let e = out.entry(name).or_default();
        e.0 += a;
        for (sum, bc) in e.1.iter_mut().zip(&b) {
            *sum += a * bc / std::f64::consts::PI;
        }
        e.2.push(std::array::from_fn(|c| {
            (b[c] / std::f64::consts::PI) as f32
        }));
    }
    out
}

#[test]
fn flat_glb_carries_each_patchs_radiance_and_area_as_the_patches_file_does() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (doc, buffers, results) = bake(dir.path(), "c.glb", "flat");
    let objects = per_object(&results);
    let meshes = meshes(&doc, &buffers);
    assert_eq!(meshes.len(), objects.len(), "one mesh per OBJ object");
    for m in &meshes {
        let (area_want, weighted_want, values) = &objects[&m.name];
        let mut area_got = 0.0;
        let mut weighted_got = [0.0; 3];
        for &t in &m.triangles {
            // Flat: a triangle's corners carry its patch's B/π exactly (as f32).
            let l = m.radiance[t[0] as usize];
            assert!(t.iter().all(|&i| m.radiance[i as usize] == l), "{}", m.name);
            assert!(values.contains(&l), "{}: {l:?} is no patch's B/π", m.name);
            let a = area(&m.positions, t);
            area_got += a;
            for c in 0..3 {
                weighted_got[c] += a * f64::from(l[c]);
            }
        }
        // Triangles tile the patches: the areas agree to f32 rounding of the corners.
        assert!(
            (area_got - area_want).abs() <= 1e-5 * area_want,
            "{}: {area_got} vs {area_want}",
            m.name
        );
        for c in 0..3 {
            let tol = 1e-5 * weighted_want[c].abs() + 1e-9;
            assert!(
                (weighted_got[c] - weighted_want[c]).abs() <= tol,
                "{} channel {c}",
                m.name
            );
        }
    }
}

#[test]
fn smooth_glb_shares_vertices_with_values_inside_their_neighbours_range() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (flat_doc, flat_buffers, _) = bake(dir.path(), "flat.glb", "flat");
    let (doc, buffers, results) = bake(dir.path(), "smooth.glb", "smooth");
    let objects = per_object(&results);
    let flat: usize = meshes(&flat_doc, &flat_buffers)
        .iter()
        .map(|m| m.positions.len())
        .sum();
    let smooth = meshes(&doc, &buffers);
    let shared: usize = smooth.iter().map(|m| m.positions.len()).sum();
    assert!(
        shared < flat,
        "smooth shading shares vertices: {shared} vs {flat}"
    );
    let extras: Value = serde_json::from_str(
        doc.as_json()
            .asset
            .extras
            .as_ref()
            .expect("asset extras")
            .get(),
    )
    .expect("extras json");
    let exposure = extras["exposure"].as_f64().expect("exposure") as f32;
    assert!(exposure > 0.0);
    for key in ["scene", "method", "samples", "seed", "residual"] {
        assert!(extras.get(key).is_some(), "asset.extras.{key}");
    }
    for m in &smooth {
        let values = &objects[&m.name].2;
        for c in 0..3 {
            let lo = values.iter().map(|v| v[c]).fold(f32::INFINITY, f32::min);
            let hi = values
                .iter()
                .map(|v| v[c])
                .fold(f32::NEG_INFINITY, f32::max);
            for v in &m.radiance {
                // A corner value is an area-weighted mean of the object's patch values.
                assert!(
                    v[c] >= lo * (1.0 - 1e-6) && v[c] <= hi * (1.0 + 1e-6),
                    "{}",
                    m.name
                );
            }
        }
        for (l, col) in m.radiance.iter().zip(&m.colors) {
            for c in 0..3 {
                let want = (exposure * l[c]).clamp(0.0, 1.0);
                assert!(
                    (col[c] - want).abs() <= 1e-6,
                    "COLOR_0 = min(1, exposure·radiance)"
                );
            }
        }
        for n in &m.normals {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5);
        }
    }
}

#[test]
fn gltf_text_form_embeds_the_same_mesh_as_glb() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (glb, glb_buffers, _) = bake(dir.path(), "c.glb", "smooth");
    let (text, text_buffers, _) = bake(dir.path(), "c.gltf", "smooth");
    let a = meshes(&glb, &glb_buffers);
    let b = meshes(&text, &text_buffers);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.positions, y.positions);
        assert_eq!(x.triangles, y.triangles);
        assert_eq!(x.radiance, y.radiance);
    }
    assert_eq!(
        fs::read_dir(dir.path()).expect("dir").count(),
        4,
        "no file beside c.gltf"
    );
}

#[test]
fn non_finite_radiance_never_reaches_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = load(&scene_path("parallel-squares"), &LoadOptions::default()).expect("scene");
    let mut b = vec![[1.0; 3]; scene.patches.len()];
    b[0][1] = f64::NAN;
    let path = dir.path().join("x.glb");
    let input = GltfInput {
        radiosity: &b,
        smooth: true,
        exposure: 1.0,
        attributes: &[],
        camera: None,
    };
    let err = write_gltf(&path, &scene, &input).expect_err("NaN refused");
    assert!(err.to_string().contains("non-finite"), "{err}");
    assert_eq!(
        fs::read_dir(dir.path()).expect("dir").count(),
        0,
        "nothing written"
    );
}

#[test]
fn a_gltf_path_with_another_extension_is_refused_before_any_work() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = scene_path("parallel-squares");
    let out = dir.path().join("a.exr");
    let bad = dir.path().join("a.obj");
    let o = run_cli(
        &[
            "bake",
            s(&scene),
            "--out",
            s(&out),
            "--gltf",
            s(&bad),
            "--quiet",
        ],
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains(".glb or .gltf"));
    assert_eq!(fs::read_dir(dir.path()).expect("dir").count(), 0);
}
