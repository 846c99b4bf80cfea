//! glTF 2.0 output (`bake --gltf OUT.glb|OUT.gltf`): the baked light on the patch mesh, in
//! the format real-time engines, Blender and web viewers load.
//!
//! What is written:
//! - one mesh (and one node) per OBJ object, one primitive per material of that object, all
//!   primitives of a mesh sharing its vertex arrays;
//! - vertices shared within an object exactly where the renderer's smooth shading shares a
//!   value (same position, normal, material and radiance); with flat shading every patch
//!   keeps its own corners;
//! - `POSITION` (scene units, as in the OBJ: no axis swap, no scaling) and `NORMAL`;
//! - `_RADIANCE`: the exact linear HDR radiance `B/π` per vertex (RGB f32, W·m⁻²·sr⁻¹);
//! - `COLOR_0`: the baked radiance tone-mapped with the PNG preview's exposure `x`, in linear
//!   units: `min(1, x·B/π)`, the preview's value before its sRGB encoding (which viewers apply
//!   on output);
//! - `asset.extras`: the same run description as the EXR header (scene, method, samples,
//!   seed, residual, …) plus the exposure.
//!
//! Materials. glTF's unlit extension shows `baseColor × COLOR_0`, and the validator requires
//! `COLOR_0` in [0, 1] and flags `KHR_materials_unlit` beside any other material extension.
//! So the baked look and the material's physical data are carried this way:
//! - non-emitters: `KHR_materials_unlit` with base colour 1, so every viewer shows exactly
//!   `COLOR_0`; the reflectance ρ is in the material's `extras.reflectance` (a base colour of
//!   ρ would show `ρ·COLOR_0`, darker than the bake, and `COLOR_0 = x·L/ρ` exceeds 1 near
//!   the lights);
//! - emitters: a lit material with base colour ρ, `emissiveFactor` and
//!   `KHR_materials_emissive_strength` giving the exposed emitted radiance `x·L_e` (a viewer
//!   without lights shows exactly that), and `extras.emission` = `L_e` in W·m⁻²·sr⁻¹.
//!
//! A scene read from glTF keeps the input's node tree ([`crate::scene::GltfTree`]): every node
//! with its name, children and transform as written, each mesh node's primitives baked (in the
//! node's own coordinates, so its transform places them), and one material per input material
//! with its name (`extras.reflectance` is the `baseColorFactor`; a texture's per-patch means
//! are in the baked colours).
//!
//! `.glb` is the binary container; `.gltf` is JSON with the buffer embedded as a base64 data
//! URI, so either is one file, written atomically. Every float is checked finite before
//! anything is written, and every size is computed with checked arithmetic against glTF's
//! 32-bit limits (indices, GLB length): a mesh beyond them is refused with a clear error.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

use base64::Engine as _;
use glam::{DMat3, DMat4, Mat3, Quat};
use serde_json::{json, Map, Value};

use super::{write_atomically, OutputError};
use crate::render::{corner_radiance, Camera};
use crate::scene::gltf::{to_node, LocalTransform};
use crate::scene::{GltfTree, Scene};

/// glTF component and target codes.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;

/// What a glTF file is made from, besides the scene.
pub struct GltfInput<'a> {
    /// Radiosity B per patch (W/m²).
    pub radiosity: &'a [[f64; 3]],
    /// Share vertices as smooth shading does (else every patch keeps its own corners).
    pub smooth: bool,
    /// The PNG preview's exposure (linear radiance → display value before clamping).
    pub exposure: f32,
    /// Run description, as in the EXR header (`radiosity/` prefixes are dropped).
    pub attributes: &'a [(String, String)],
    /// The bake's camera, written as the file's glTF camera (a node named `camera`).
    pub camera: Option<&'a Camera>,
}

/// Writes `scene` with its baked light to `path` (`.glb` binary, anything else JSON with an
/// embedded buffer), atomically.
pub fn write_gltf(path: &Path, scene: &Scene, input: &GltfInput) -> Result<(), OutputError> {
    let invalid = |reason: String| OutputError::Frame {
        path: path.to_path_buf(),
        reason,
    };
    if input.radiosity.len() != scene.patches.len() {
        return Err(invalid(format!(
            "{} radiosity values for {} patches",
            input.radiosity.len(),
            scene.patches.len()
        )));
    }
    if !(input.exposure.is_finite() && input.exposure >= 0.0) {
        return Err(invalid(format!(
            "exposure {} is not finite",
            input.exposure
        )));
    }
    if let Some((p, b)) = input
        .radiosity
        .iter()
        .enumerate()
        .find(|(_, b)| !b.iter().all(|x| x.is_finite()))
    {
        return Err(invalid(format!("patch {p} has non-finite radiosity {b:?}")));
    }
    let doc = build(scene, input).map_err(invalid)?;
    let glb = path.extension().is_some_and(|e| e == "glb");
    let bytes = if glb {
        glb_bytes(&doc.json, &doc.buffer).map_err(invalid)?
    } else {
        gltf_bytes(doc.json, &doc.buffer).map_err(invalid)?
    };
    write_atomically(path, |w| w.write_all(&bytes))
}

/// The JSON document (without the buffer's location) and the binary buffer.
struct Document {
    json: Value,
    buffer: Vec<u8>,
}

/// One vertex of the output mesh.
#[derive(Clone, Copy)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    color: [f32; 3],
    radiance: [f32; 3],
}

/// A material: reflectance and emission, exactly as the patches carry them, or (for a glTF
/// input) the input's material with its base colour factor.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct MaterialKey {
    reflectance: [u32; 3],
    emission: [u32; 3],
    /// The input glTF material (index into [`GltfTree::materials`]).
    source: Option<usize>,
}

impl MaterialKey {
    fn of(p: &crate::scene::Patch, tree: Option<&GltfTree>) -> MaterialKey {
        let source = tree.and_then(|t| t.objects.get(p.object as usize)?.1);
        let factor = source
            .and_then(|m| tree?.materials.get(m))
            .map_or(p.reflectance, |m| m.base_color);
        MaterialKey {
            reflectance: factor.map(f32::to_bits),
            emission: p.emission.map(f32::to_bits),
            source,
        }
    }
}

/// Node coordinates of each object's vertices: the inverse of its node's world transform
/// and the normal matrix (`Mᵀ` of the world's linear part), for a glTF input.
fn object_frames(scene: &Scene) -> Option<Vec<(DMat4, DMat3)>> {
    let tree = scene.gltf.as_ref()?;
    Some(
        tree.objects
            .iter()
            .map(|(node, _)| {
                let world = tree.nodes.get(*node).map_or(DMat4::IDENTITY, |n| n.world);
                (world.inverse(), DMat3::from_mat4(world).transpose())
            })
            .collect(),
    )
}

/// Identifies a shareable vertex: object, material, owning patch (flat shading only, else
/// `u32::MAX`), the f32 bits of position and normal, and the f64 bits of the radiance.
type VertexKey = (u32, usize, u32, [[u32; 3]; 2], [u64; 3]);

/// An object's vertices and, per material, its triangles.
#[derive(Default)]
struct ObjectMesh {
    vertices: Vec<Vertex>,
    /// `(material index, triangle corner indices)`, in order of first use.
    primitives: Vec<(usize, Vec<u32>)>,
}

fn build(scene: &Scene, input: &GltfInput) -> Result<Document, String> {
    let corners = corner_radiance(scene, input.radiosity, input.smooth);
    let mut materials: Vec<MaterialKey> = Vec::new();
    let mut material_index: HashMap<MaterialKey, usize> = HashMap::new();
    let mut objects: Vec<ObjectMesh> = (0..scene.objects.len().max(1))
        .map(|_| ObjectMesh::default())
        .collect();
    // Vertex sharing key: object, material, patch (flat only) and the bits of every field.
    let mut shared: HashMap<VertexKey, u32> = HashMap::new();
    let frames = object_frames(scene);
    for (p, patch) in scene.patches.iter().enumerate() {
        let key = MaterialKey::of(patch, scene.gltf.as_deref());
        let m = *material_index.entry(key).or_insert_with(|| {
            materials.push(key);
            materials.len() - 1
        });
        let object_count = objects.len();
        let object = objects
            .get_mut(patch.object as usize)
            .ok_or_else(|| format!("patch {p} names object {} of {object_count}", patch.object))?;
        let frame = frames.as_ref().and_then(|f| f.get(patch.object as usize));
        let normal = match frame {
            Some((_, n)) => (*n * patch.normal.as_dvec3()).normalize().as_vec3(),
            None => patch.normal.normalize(),
        }
        .to_array();
        let mut ids = Vec::with_capacity(patch.vertices.len());
        for (corner, l) in patch.vertices.iter().zip(&corners[p]) {
            let radiance = l.map(|x| x as f32);
            let color = l.map(|x| (f64::from(input.exposure) * x).clamp(0.0, 1.0) as f32);
            let position = match frame {
                Some((inverse, _)) => to_node(inverse, scene.origin, *corner).as_vec3(),
                None => *corner,
            };
            let v = Vertex {
                position: position.to_array(),
                normal,
                color,
                radiance,
            };
            let owner = if input.smooth { u32::MAX } else { p as u32 };
            // The f32 radiance follows from the exact f64 value, so it is not keyed.
            let bits = [v.position, v.normal].map(|a| a.map(f32::to_bits));
            let exact = l.map(f64::to_bits);
            let next = object.vertices.len();
            if next >= u32::MAX as usize {
                return Err(format!(
                    "object `{}` has more vertices than glTF's 32-bit indices can address",
                    scene.object_name(patch)
                ));
            }
            let id = *shared
                .entry((patch.object, m, owner, bits, exact))
                .or_insert_with(|| {
                    object.vertices.push(v);
                    next as u32
                });
            ids.push(id);
        }
        let triangles = match object.primitives.iter_mut().find(|(mm, _)| *mm == m) {
            Some((_, t)) => t,
            None => {
                object.primitives.push((m, Vec::new()));
                &mut object.primitives.last_mut().expect("just pushed").1
            }
        };
        for k in 1..ids.len().saturating_sub(1) {
            triangles.extend_from_slice(&[ids[0], ids[k], ids[k + 1]]);
        }
    }
    assemble(scene, input, &objects, &materials)
}

/// Lays out the buffer and writes the JSON.
fn assemble(
    scene: &Scene,
    input: &GltfInput,
    objects: &[ObjectMesh],
    materials: &[MaterialKey],
) -> Result<Document, String> {
    let mut layout = Layout::default();
    let mut meshes: Vec<Value> = Vec::new();
    let mut nodes: Vec<Value> = Vec::new();
    let mut node_ids: Vec<usize> = Vec::new();
    if let Some(tree) = &scene.gltf {
        node_ids = tree_nodes(tree, objects, &mut layout, &mut meshes, &mut nodes)?;
    }
    for (o, mesh) in objects.iter().enumerate() {
        if scene.gltf.is_some() {
            break;
        }
        if mesh.vertices.is_empty() {
            continue;
        }
        let primitives = layout.primitives(mesh)?;
        let name = scene.objects.get(o).cloned().unwrap_or_default();
        meshes.push(json!({ "name": name, "primitives": primitives }));
        if scene.origin == glam::DVec3::ZERO {
            nodes.push(json!({ "name": name, "mesh": meshes.len() - 1 }));
        } else {
            // A scene moved to its centre: the node puts it back in the input's coordinates
            // (glTF translations are JSON numbers, full f64).
            nodes.push(json!({
                "name": name,
                "mesh": meshes.len() - 1,
                "translation": scene.origin.to_array(),
            }));
        }
    }
    if meshes.is_empty() {
        return Err("the scene has no patches to write".into());
    }
    if scene.gltf.is_none() {
        node_ids = (0..nodes.len()).collect();
    }
    let mut cameras = Vec::new();
    if let Some(c) = input.camera {
        let (camera, node) = camera_json(c, scene.scale());
        cameras.push(camera);
        nodes.push(node);
        node_ids.push(nodes.len() - 1);
    }
    let materials: Vec<Value> = materials
        .iter()
        .map(|m| {
            let mut json = material_json(m, input.exposure);
            let source = m.source.zip(scene.gltf.as_ref());
            if let Some(source) = source.and_then(|(k, t)| t.materials.get(k)) {
                if let Some(name) = &source.name {
                    json["name"] = json!(name);
                }
                json["extras"]["textured"] = json!(source.textured);
            }
            json
        })
        .collect();
    let used: Vec<&str> = ["KHR_materials_unlit", "KHR_materials_emissive_strength"]
        .into_iter()
        .filter(|ext| materials.iter().any(|m| m["extensions"].get(ext).is_some()))
        .collect();
    let Layout {
        buffer,
        views,
        accessors,
    } = layout;
    let mut json = json!({
        "asset": {
            "version": "2.0",
            "generator": concat!("radiosity ", env!("CARGO_PKG_VERSION")),
            "extras": Value::Object(extras(input)),
        },
        "extensionsUsed": used,
        "scene": 0,
        "scenes": [{
            "name": scene.gltf.as_ref().and_then(|t| t.name.clone()).unwrap_or(scene.name.clone()),
            "nodes": node_ids,
        }],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{ "byteLength": buffer.len() }],
    });
    if used.is_empty() {
        json.as_object_mut().map(|o| o.remove("extensionsUsed"));
    }
    if !cameras.is_empty() {
        json["cameras"] = json!(cameras);
    }
    Ok(Document { json, buffer })
}

/// The input's node tree as glTF nodes (same order, names, children and transforms), each
/// mesh node with a mesh of its objects' baked primitives; the root nodes' indices.
fn tree_nodes(
    tree: &GltfTree,
    objects: &[ObjectMesh],
    layout: &mut Layout,
    meshes: &mut Vec<Value>,
    nodes: &mut Vec<Value>,
) -> Result<Vec<usize>, String> {
    for (k, node) in tree.nodes.iter().enumerate() {
        let mut json = json!({});
        if let Some(name) = &node.name {
            json["name"] = json!(name);
        }
        if !node.children.is_empty() {
            json["children"] = json!(node.children);
        }
        match &node.local {
            LocalTransform::Matrix(m) => {
                if DMat4::from_cols_array(m) != DMat4::IDENTITY {
                    json["matrix"] = json!(m);
                }
            }
            LocalTransform::Trs {
                translation,
                rotation,
                scale,
            } => {
                if let Some(t) = translation {
                    json["translation"] = json!(t);
                }
                if let Some(r) = rotation {
                    let q = glam::DQuat::from_array(*r).normalize();
                    json["rotation"] = json!(q.to_array());
                }
                if let Some(s) = scale {
                    json["scale"] = json!(s);
                }
            }
        }
        let mut primitives = Vec::new();
        for (o, (owner, _)) in tree.objects.iter().enumerate() {
            match objects.get(o) {
                Some(mesh) if *owner == k && !mesh.vertices.is_empty() => {
                    primitives.extend(layout.primitives(mesh)?);
                }
                _ => {}
            }
        }
        if !primitives.is_empty() {
            let mut mesh = json!({ "primitives": primitives });
            if let Some(Some(name)) = &node.mesh {
                mesh["name"] = json!(name);
            }
            meshes.push(mesh);
            json["mesh"] = json!(meshes.len() - 1);
        }
        nodes.push(json);
    }
    if meshes.is_empty() {
        return Err("the scene has no patches to write".into());
    }
    Ok(tree.roots.clone())
}

/// The asset's extras: the bake's attributes without their `radiosity/` prefix, the
/// exposure, and what the radiance attribute holds.
fn extras(input: &GltfInput) -> Map<String, Value> {
    let mut extras = Map::new();
    for (k, v) in input.attributes {
        extras.insert(k.trim_start_matches("radiosity/").to_string(), json!(v));
    }
    extras.insert("exposure".into(), json!(input.exposure));
    extras.insert(
        "radiance".into(),
        json!("_RADIANCE is linear B/pi in W m^-2 sr^-1; COLOR_0 is min(1, exposure * B/pi)"),
    );
    extras
}

/// The binary buffer, its views and the accessors into them, filled mesh by mesh.
#[derive(Default)]
struct Layout {
    buffer: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Layout {
    /// The primitives of `mesh`: its four vertex attributes once, then one index accessor
    /// per material with triangles.
    fn primitives(&mut self, mesh: &ObjectMesh) -> Result<Vec<Value>, String> {
        let position = self.attribute(mesh, "POSITION", |v| v.position)?;
        let normal = self.attribute(mesh, "NORMAL", |v| v.normal)?;
        let color = self.attribute(mesh, "COLOR_0", |v| v.color)?;
        let radiance = self.attribute(mesh, "_RADIANCE", |v| v.radiance)?;
        let mut primitives = Vec::new();
        for (m, triangles) in &mesh.primitives {
            if triangles.is_empty() {
                continue;
            }
            let bytes: Vec<u8> = triangles.iter().flat_map(|i| i.to_le_bytes()).collect();
            let view = push_view(
                &mut self.buffer,
                &mut self.views,
                &bytes,
                ELEMENT_ARRAY_BUFFER,
            )?;
            self.accessors.push(json!({
                "bufferView": view, "componentType": UNSIGNED_INT, "count": triangles.len(),
                "type": "SCALAR",
            }));
            primitives.push(json!({
                "attributes": {
                    "POSITION": position, "NORMAL": normal, "COLOR_0": color,
                    "_RADIANCE": radiance,
                },
                "indices": self.accessors.len() - 1,
                "material": m,
                "mode": 4,
            }));
        }
        Ok(primitives)
    }

    /// One `VEC3` float accessor of `pick` over the mesh's vertices (with bounds for
    /// `POSITION`); its index.
    fn attribute(
        &mut self,
        mesh: &ObjectMesh,
        name: &str,
        pick: fn(&Vertex) -> [f32; 3],
    ) -> Result<usize, String> {
        let data: Vec<[f32; 3]> = mesh.vertices.iter().map(pick).collect();
        let view = push_view(
            &mut self.buffer,
            &mut self.views,
            &f32_bytes(&data),
            ARRAY_BUFFER,
        )?;
        let mut acc = json!({
            "bufferView": view, "componentType": FLOAT, "count": mesh.vertices.len(),
            "type": "VEC3", "name": name,
        });
        if name == "POSITION" {
            let (lo, hi) = min_max(&data);
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        Ok(self.accessors.len() - 1)
    }
}

/// A glTF perspective camera and its node for the engine's look-at camera. glTF cameras look
/// down their local −Z with +Y up, so the node's rotation takes (X, Y, Z) to
/// (right, up, −forward), with right = forward × up as the renderer has it.
fn camera_json(c: &Camera, scene_scale: f32) -> (Value, Value) {
    let forward = (c.target - c.eye).normalize();
    let right = forward.cross(c.up).normalize();
    let up = right.cross(forward);
    let rotation = Quat::from_mat3(&Mat3::from_cols(right, up, -forward)).normalize();
    let aspect = c.width as f32 / c.height as f32;
    let camera = json!({
        "name": "camera",
        "type": "perspective",
        "perspective": {
            "yfov": c.fov_y_deg.to_radians(),
            "aspectRatio": aspect,
            "znear": (1e-4 * scene_scale).max(f32::MIN_POSITIVE),
        },
        "extras": { "width": c.width, "height": c.height },
    });
    let node = json!({
        "name": "camera",
        "camera": 0,
        "translation": if c.origin == glam::DVec3::ZERO {
            json!(c.eye.to_array())
        } else {
            json!(c.input_eye().to_array())
        },
        "rotation": rotation.to_array(),
    });
    (camera, node)
}

fn material_json(m: &MaterialKey, exposure: f32) -> Value {
    let rho = m.reflectance.map(f32::from_bits);
    let le = m.emission.map(f32::from_bits);
    let exposed = le.map(|x| x * exposure);
    let strength = exposed.iter().copied().fold(0.0f32, f32::max);
    let name = format!("rho {:.4} {:.4} {:.4}", rho[0], rho[1], rho[2]);
    if strength <= 0.0 || strength.is_nan() {
        return json!({
            "name": name,
            "pbrMetallicRoughness": {
                "baseColorFactor": [1.0, 1.0, 1.0, 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 1.0,
            },
            "extensions": { "KHR_materials_unlit": {} },
            "extras": { "reflectance": rho },
        });
    }
    let mut mat = json!({
        "name": format!("{name}, Le {} {} {}", le[0], le[1], le[2]),
        "pbrMetallicRoughness": {
            "baseColorFactor": [rho[0], rho[1], rho[2], 1.0],
            "metallicFactor": 0.0,
            "roughnessFactor": 1.0,
        },
        "emissiveFactor": exposed.map(|x| x / strength),
        "extras": { "reflectance": rho, "emission": le },
    });
    if strength > 1.0 {
        mat["extensions"] = json!({
            "KHR_materials_emissive_strength": { "emissiveStrength": strength }
        });
    }
    mat
}

/// Appends `bytes` (4-byte aligned) to the buffer as a new buffer view.
fn push_view(
    buffer: &mut Vec<u8>,
    views: &mut Vec<Value>,
    bytes: &[u8],
    target: u32,
) -> Result<usize, String> {
    while !buffer.len().is_multiple_of(4) {
        buffer.push(0);
    }
    let offset = buffer.len();
    offset
        .checked_add(bytes.len())
        .filter(|&end| end <= u32::MAX as usize)
        .ok_or("the mesh is larger than glTF's 4 GiB buffer limit")?;
    buffer.extend_from_slice(bytes);
    views.push(json!({
        "buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target,
    }));
    Ok(views.len() - 1)
}

fn f32_bytes(data: &[[f32; 3]]) -> Vec<u8> {
    data.iter()
        .flat_map(|v| v.iter().flat_map(|x| x.to_le_bytes()))
        .collect()
}

fn min_max(data: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in data {
        for c in 0..3 {
            lo[c] = lo[c].min(v[c]);
            hi[c] = hi[c].max(v[c]);
        }
    }
    (lo, hi)
}

/// The binary container: header, JSON chunk (space-padded), BIN chunk (zero-padded).
fn glb_bytes(json: &Value, buffer: &[u8]) -> Result<Vec<u8>, String> {
    let mut text = serde_json::to_vec(json).map_err(|e| e.to_string())?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let mut bin = buffer.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12usize
        .checked_add(8 + text.len())
        .and_then(|n| n.checked_add(8 + bin.len()))
        .filter(|&n| n <= u32::MAX as usize)
        .ok_or("the file would exceed GLB's 4 GiB limit")?;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}

/// JSON with the buffer as a base64 data URI.
fn gltf_bytes(mut json: Value, buffer: &[u8]) -> Result<Vec<u8>, String> {
    let data = base64::engine::general_purpose::STANDARD.encode(buffer);
    json["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{data}"));
    let mut text = serde_json::to_vec_pretty(&json).map_err(|e| e.to_string())?;
    text.push(b'\n');
    Ok(text)
}
