//! glTF 2.0 input and reflectance textures (glTF `baseColorTexture`, MTL `map_Kd`): scenes
//! written here, checked against closed forms and against the same scene as OBJ.

// Channels are indexed together across several arrays.
#![allow(clippy::needless_range_loop)]

use std::fs;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use radiosity::scene::{self, LoadOptions, Scene, SceneError, Warning};
use serde_json::{json, Value};

use crate::support::{area_form_factors, run_cli};

/// A PNG of `w × h` 8-bit sRGB texels (row 0 at the top).
fn png(w: u32, h: u32, rgb: &[[u8; 3]]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().expect("header");
        let data: Vec<u8> = rgb.iter().flatten().copied().collect();
        writer.write_image_data(&data).expect("data");
    }
    out
}

/// sRGB 8-bit value to linear, by the standard's formula (independent of the engine's).
fn linear(c: u8) -> f64 {
    let c = f64::from(c) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn data_uri(mime: &str, bytes: &[u8]) -> String {
    let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
    format!("data:{mime};base64,{b64}")
}

/// A glTF document under construction: one buffer, accessors appended.
#[derive(Default)]
struct Doc {
    buffer: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Doc {
    fn floats(&mut self, data: &[f32], kind: &str, count: usize) -> usize {
        while !self.buffer.len().is_multiple_of(4) {
            self.buffer.push(0);
        }
        let offset = self.buffer.len();
        for x in data {
            self.buffer.extend_from_slice(&x.to_le_bytes());
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4}));
        let mut acc = json!({"bufferView": self.views.len() - 1, "componentType": 5126,
            "count": count, "type": kind});
        if kind == "VEC3" {
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for v in data.chunks(3) {
                for c in 0..3 {
                    lo[c] = lo[c].min(v[c]);
                    hi[c] = hi[c].max(v[c]);
                }
            }
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }

    fn indices(&mut self, data: &[u16]) -> usize {
        while !self.buffer.len().is_multiple_of(4) {
            self.buffer.push(0);
        }
        let offset = self.buffer.len();
        for x in data {
            self.buffer.extend_from_slice(&x.to_le_bytes());
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": offset, "byteLength": data.len() * 2}));
        self.accessors.push(
            json!({"bufferView": self.views.len() - 1, "componentType": 5123,
            "count": data.len(), "type": "SCALAR"}),
        );
        self.accessors.len() - 1
    }

    /// A unit square in its node's xy plane facing +z (two indexed triangles), with UVs.
    fn square(&mut self, material: usize) -> Value {
        let p = self.floats(&[0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0.], "VEC3", 4);
        let t = self.floats(&[0., 0., 1., 0., 1., 1., 0., 1.], "VEC2", 4);
        let i = self.indices(&[0, 1, 2, 0, 2, 3]);
        json!({"attributes": {"POSITION": p, "TEXCOORD_0": t}, "indices": i, "material": material})
    }

    /// The document with the buffer as a data URI, or as the GLB's binary chunk.
    fn json(&self, mut root: Value, glb: bool) -> Value {
        root["asset"] = json!({"version": "2.0"});
        root["bufferViews"] = json!(self.views);
        root["accessors"] = json!(self.accessors);
        root["buffers"] = if glb {
            json!([{"byteLength": self.buffer.len()}])
        } else {
            json!([{"byteLength": self.buffer.len(),
                "uri": data_uri("application/octet-stream", &self.buffer)}])
        };
        root
    }
}

fn glb_bytes(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut text = serde_json::to_vec(json).expect("json");
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// Two opposed unit squares 1 apart (Howell C-11: F = 0.199825) placed by a node tree: a
/// parent rotated 90° about x and moved, the emitter under it unmoved, the receiver under it
/// turned over (180° about x) and moved 1 along the parent's −y... so both squares face each
/// other. Written as `.gltf` (data URI) and `.glb`.
fn facing_squares(dir: &Path) -> (PathBuf, PathBuf) {
    let mut doc = Doc::default();
    let emitter = doc.square(0);
    let receiver = doc.square(1);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let root = json!({
        "scene": 0,
        "scenes": [{"name": "squares", "nodes": [0]}],
        "nodes": [
            // x rotation by −90°: local z goes to world y.
            {"name": "rig", "children": [1, 2], "rotation": [-s, 0.0, 0.0, s],
             "translation": [10.0, 20.0, 30.0]},
            {"name": "bottom", "mesh": 0},
            // Turned over about the square's centre line x (180° about x) and lifted 1 in z.
            {"name": "top", "mesh": 1, "rotation": [1.0, 0.0, 0.0, 0.0],
             "translation": [0.0, 1.0, 1.0]},
        ],
        "meshes": [{"name": "bottom", "primitives": [emitter]},
                   {"name": "top", "primitives": [receiver]}],
        "materials": [
            {"name": "light", "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1]},
             "emissiveFactor": [1.0, 1.0, 1.0],
             "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}},
            {"name": "grey", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1]}},
        ],
        "extensionsUsed": ["KHR_materials_emissive_strength"],
    });
    let gltf = dir.join("squares.gltf");
    fs::write(
        &gltf,
        serde_json::to_vec_pretty(&doc.json(root.clone(), false)).expect("j"),
    )
    .expect("write");
    let glb = dir.join("squares.glb");
    fs::write(&glb, glb_bytes(&doc.json(root, true), &doc.buffer)).expect("write");
    (gltf, glb)
}

fn load(path: &Path) -> Scene {
    scene::load(path, &LoadOptions::default()).expect("loads")
}

#[test]
fn facing_squares_under_a_node_transform_give_howells_form_factor() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (gltf, _) = facing_squares(dir.path());
    let scene = load(&gltf);
    assert_eq!(scene.patches.len(), 4, "two triangles per square");
    // The rig's rotation takes the bottom square's +z normal to world +y, the top's to −y.
    for p in &scene.patches {
        let want = if p.is_emitter() { 1.0 } else { -1.0 };
        assert!((p.normal.y - want).abs() < 1e-6, "{:?}", p.normal);
        let input = scene.to_input(p.centroid);
        assert!(input.x > 9.0 && input.z > 28.0, "translated: {input:?}");
    }
    // Emission: emissiveFactor × emissiveStrength is L_e, as MTL Ke.
    let e = scene
        .patches
        .iter()
        .find(|p| p.is_emitter())
        .expect("emitter");
    assert_eq!(e.emission, [2.0; 3]);
    // Triangle-to-triangle sums give the square-to-square form factor (area-weighted).
    let (m, _) = area_form_factors(&scene, 1024, 3);
    let (mut f, mut var) = (0.0, 0.0);
    let emitters: Vec<usize> = (0..4).filter(|&i| scene.patches[i].is_emitter()).collect();
    for &i in &emitters {
        for j in (0..4).filter(|j| !emitters.contains(j)) {
            if let Some(e) = m.entry(i, j) {
                // Each emitter triangle is half the square: F_square = mean over its halves.
                f += 0.5 * f64::from(e.value);
                var += 0.25 * f64::from(e.stderr).powi(2);
            }
        }
    }
    let bar = 4.0 * var.sqrt();
    assert!((f - 0.199825).abs() < bar.max(1e-3), "F = {f} ± {bar}");
    assert!(f > 0.15, "not culled: {f}");
}

#[test]
fn glb_and_gltf_give_the_same_scene() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (gltf, glb) = facing_squares(dir.path());
    let (a, b) = (load(&gltf), load(&glb));
    assert_eq!(a.patches, b.patches);
    assert_eq!(a.objects, b.objects);
    assert_eq!(a.gltf, b.gltf);
}

/// One unit square with a 2 × 2 texture, `doubleSided` as asked, the texture transform given.
fn textured_square(dir: &Path, double_sided: bool, transform: Option<Value>) -> PathBuf {
    let mut doc = Doc::default();
    let square = doc.square(0);
    // Texels: red, green / blue, white (8-bit sRGB).
    let image = png(
        2,
        2,
        &[[255, 0, 0], [0, 128, 0], [0, 0, 64], [200, 200, 200]],
    );
    fs::write(dir.join("t.png"), &image).expect("png");
    let mut info = json!({"index": 0});
    if let Some(t) = transform {
        info["extensions"] = json!({"KHR_texture_transform": t});
    }
    let root = json!({
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "panel", "mesh": 0}],
        "meshes": [{"primitives": [square]}],
        "materials": [{"name": "painted", "doubleSided": double_sided,
            "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 1.0, 1.0],
                                     "baseColorTexture": info}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"wrapS": 33071, "wrapT": 33071}],
        "images": [{"uri": "t.png"}],
        "extensionsUsed": ["KHR_texture_transform"],
    });
    let path = dir.join("panel.gltf");
    fs::write(
        &path,
        serde_json::to_vec(&doc.json(root, false)).expect("j"),
    )
    .expect("write");
    path
}

/// Area mean of a patch's reflectance, over its triangles.
fn mean_reflectance(scene: &Scene, facing_z: f32) -> [f64; 3] {
    let (mut a, mut sum) = (0.0, [0.0; 3]);
    for p in scene.patches.iter().filter(|p| p.normal.z * facing_z > 0.0) {
        a += p.area;
        for c in 0..3 {
            sum[c] += p.area * f64::from(p.reflectance[c]);
        }
    }
    sum.map(|s| s / a)
}

#[test]
fn a_texture_mean_times_the_factor_is_the_reflectance() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = load(&textured_square(dir.path(), false, None));
    let texels = [[255u8, 0, 0], [0, 128, 0], [0, 0, 64], [200, 200, 200]];
    let factor = [0.8, 0.5, 1.0];
    let rho = mean_reflectance(&scene, 1.0);
    for c in 0..3 {
        let mean: f64 = texels.iter().map(|t| linear(t[c])).sum::<f64>() / 4.0;
        let want = factor[c] * mean;
        // f32 reflectances: relative 1e-6.
        assert!(
            (rho[c] - want).abs() < 1e-6,
            "channel {c}: {} vs {want}",
            rho[c]
        );
    }
    // Each triangle of the square covers one whole texel's worth of two halves: the lower-right
    // triangle (0,0)-(1,0)-(1,1) holds half of red, all of green... check it against the cells.
    let lower = scene
        .patches
        .iter()
        .find(|p| p.vertices.iter().any(|v| v.x == 1.0 && v.y == 0.0))
        .expect("triangle");
    // Triangle u ≥ v: texel (1,0) whole [area 1/4], (0,0) and (1,1) halves [1/8 each], (0,1) none.
    let want_r = factor[0] * (linear(255) / 8.0 + linear(200) / 8.0) / 0.5;
    assert!(
        (f64::from(lower.reflectance[0]) - want_r).abs() < 1e-6,
        "{:?}",
        lower.reflectance
    );
}

#[test]
fn a_texture_transform_to_one_texel_gives_its_colour() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Scale 0.5 and offset (0.5, 0.5): the square sees only the bottom-right texel (200 grey).
    let t = json!({"offset": [0.5, 0.5], "scale": [0.5, 0.5]});
    let scene = load(&textured_square(dir.path(), false, Some(t)));
    let factor = [0.8, 0.5, 1.0];
    for p in &scene.patches {
        for c in 0..3 {
            let want = factor[c] * linear(200);
            assert!(
                (f64::from(p.reflectance[c]) - want).abs() < 1e-6,
                "{:?}",
                p.reflectance
            );
        }
    }
    // A quarter turn about the UV origin maps u to −v: with clamping, offset (1, 0) and scale
    // 0.5 the square lands on the left column... u' = 0.5v (left half), v' = 1 − 0.5u (bottom).
    let t =
        json!({"offset": [0.0, 1.0], "rotation": std::f64::consts::FRAC_PI_2, "scale": [0.5, 0.5]});
    let scene = load(&textured_square(dir.path(), false, Some(t)));
    for p in &scene.patches {
        let want = factor[2] * linear(64);
        assert!(
            (f64::from(p.reflectance[2]) - want).abs() < 1e-6,
            "{:?}",
            p.reflectance
        );
        assert!(p.reflectance[0].abs() < 1e-7, "{:?}", p.reflectance);
    }
}

#[test]
fn double_sided_makes_back_to_back_patches() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = load(&textured_square(dir.path(), false, None));
    let two = load(&textured_square(dir.path(), true, None));
    assert_eq!(one.patches.len(), 2);
    assert_eq!(two.patches.len(), 4);
    let up: Vec<_> = two.patches.iter().filter(|p| p.normal.z > 0.999).collect();
    let down: Vec<_> = two.patches.iter().filter(|p| p.normal.z < -0.999).collect();
    assert_eq!((up.len(), down.len()), (2, 2));
    // Same area and the same texture mean on both sides.
    let (a, b) = (mean_reflectance(&two, 1.0), mean_reflectance(&two, -1.0));
    for c in 0..3 {
        assert!((a[c] - b[c]).abs() < 1e-6, "{a:?} {b:?}");
    }
}

#[test]
fn points_and_lines_are_refused_naming_the_primitive() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut doc = Doc::default();
    let mut square = doc.square(0);
    square["mode"] = json!(1);
    let root = json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"name": "wire", "primitives": [square]}],
        "materials": [{"name": "m"}]});
    let path = dir.path().join("wire.gltf");
    fs::write(
        &path,
        serde_json::to_vec(&doc.json(root, false)).expect("j"),
    )
    .expect("write");
    let err = scene::load(&path, &LoadOptions::default()).expect_err("refused");
    assert!(
        matches!(err, SceneError::PrimitiveMode { primitive: 0, .. }),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("wire.gltf") && text.contains("'wire'"),
        "{text}"
    );
}

#[test]
fn an_index_beyond_the_vertices_names_the_accessor() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut doc = Doc::default();
    let p = doc.floats(&[0., 0., 0., 1., 0., 0., 1., 1., 0.], "VEC3", 3);
    let i = doc.indices(&[0, 1, 7]);
    let root = json!({"scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"name": "bad", "primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]});
    let path = dir.path().join("bad.gltf");
    fs::write(
        &path,
        serde_json::to_vec(&doc.json(root, false)).expect("j"),
    )
    .expect("write");
    let err = scene::load(&path, &LoadOptions::default()).expect_err("refused");
    let text = err.to_string();
    assert!(
        text.contains("mesh 'bad'") && text.contains("index 7"),
        "{text}"
    );
}

/// An OBJ square with `vt`s, its MTL naming `map` (written or not) with `Kd`.
fn obj_with_map(dir: &Path, write_map: bool) -> PathBuf {
    let texels = [[255u8, 0, 0], [0, 128, 0], [0, 0, 64], [200, 200, 200]];
    if write_map {
        fs::write(dir.join("wall.png"), png(2, 2, &texels)).expect("png");
    }
    fs::write(
        dir.join("m.mtl"),
        "newmtl wall\nKd 0.5 1 0.25\nmap_Kd wall.png\nnewmtl lamp\nKd 0 0 0\nKe 1 1 1\n",
    )
    .expect("mtl");
    let obj = "mtllib m.mtl\no wall\nusemtl wall\n\
               v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
               f 1/1 2/2 3/3 4/4\n\
               o lamp\nusemtl lamp\nv 0 0 1\nv 0 1 1\nv 1 1 1\nv 1 0 1\nf 5 6 7 8\n";
    let path = dir.join("wall.obj");
    fs::write(&path, obj).expect("obj");
    path
}

#[test]
fn map_kd_scales_kd_by_the_textures_mean() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = load(&obj_with_map(dir.path(), true));
    let wall = &scene.patches[0];
    let texels = [[255u8, 0, 0], [0, 128, 0], [0, 0, 64], [200, 200, 200]];
    let kd = [0.5, 1.0, 0.25];
    for c in 0..3 {
        let mean: f64 = texels.iter().map(|t| linear(t[c])).sum::<f64>() / 4.0;
        let want = kd[c] * mean;
        assert!(
            (f64::from(wall.reflectance[c]) - want).abs() < 1e-6,
            "{:?}",
            wall.reflectance
        );
    }
    // OBJ's v points up: the bottom half (v < 1/2) of the square is the image's bottom row.
    let options = LoadOptions {
        patch_size: Some(0.5),
    };
    let split = scene::load(&obj_with_map(dir.path(), true), &options).expect("loads");
    let low = split
        .patches
        .iter()
        .find(|p| p.object == 0 && p.centroid.y < 0.5 && p.centroid.x < 0.5)
        .expect("quarter");
    // Bottom-left quarter: texel row 1 (bottom), column 0: (0, 0, 64).
    assert!(
        (f64::from(low.reflectance[2]) - 0.25 * linear(64)).abs() < 1e-6,
        "{:?}",
        low.reflectance
    );
    assert!(low.reflectance[0].abs() < 1e-7, "{:?}", low.reflectance);
    // The bake reads whole faces once and splits them: a textured scene's pieces get their
    // own means, as when read at that patch size.
    let path = obj_with_map(dir.path(), true);
    let resplit = scene.split(&path, 0.5).expect("splits");
    let texels_of =
        |s: &Scene| -> Vec<[f32; 3]> { s.patches.iter().map(|p| p.reflectance).collect() };
    assert_eq!(texels_of(&resplit), texels_of(&split));
}

#[test]
fn a_missing_map_kd_is_a_warning_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = load(&obj_with_map(dir.path(), false));
    assert_eq!(scene.patches[0].reflectance, [0.5, 1.0, 0.25], "Kd alone");
    let w = scene
        .warnings
        .iter()
        .find(|w| matches!(w, Warning::MissingTexture { .. }))
        .expect("warned");
    assert!(
        w.to_string().contains("wall.png") && w.to_string().contains("'wall'"),
        "{w}"
    );
}

#[test]
fn a_glb_bakes_and_its_output_keeps_the_input_tree() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, glb) = facing_squares(dir.path());
    let out = dir.path().join("b.exr");
    let baked = dir.path().join("b.glb");
    let s = |p: &Path| p.to_str().expect("utf8").to_string();
    let o = run_cli(
        &[
            "bake",
            &s(&glb),
            "--out",
            &s(&out),
            "--gltf",
            &s(&baked),
            "--samples",
            "16",
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "1",
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let g = gltf::Gltf::from_slice(&fs::read(&baked).expect("read")).expect("reads");
    let names: Vec<Option<&str>> = g.nodes().map(|n| n.name()).collect();
    assert_eq!(&names[..3], &[Some("rig"), Some("bottom"), Some("top")]);
    let rig = g.nodes().next().expect("rig");
    let children: Vec<usize> = rig.children().map(|c| c.index()).collect();
    assert_eq!(children, vec![1, 2]);
    let materials: Vec<Option<&str>> = g.materials().map(|m| m.name()).collect();
    assert!(
        materials.contains(&Some("light")) && materials.contains(&Some("grey")),
        "{materials:?}"
    );
    // Vertices are in the node's own coordinates: the input's unit square.
    let top = g.nodes().nth(2).expect("top");
    let prim = top
        .mesh()
        .expect("mesh")
        .primitives()
        .next()
        .expect("primitive");
    let b = prim.bounding_box();
    let near = |x: [f32; 3], y: [f32; 3]| x.iter().zip(y).all(|(a, b)| (a - b).abs() < 1e-5);
    assert!(
        near(b.min, [0.0; 3]) && near(b.max, [1.0, 1.0, 0.0]),
        "local coordinates: {b:?}"
    );
}
