//! Reads glTF 2.0 (`.gltf` with external or data-URI buffers, `.glb`) into a [`Scene`].
//!
//! The default scene's node tree is walked with every node's transform composed in `f64` (the
//! node's own `matrix` or translation, rotation and scale, read from the JSON as written, so a
//! geo-referenced translation keeps its digits); each mesh primitive's triangles (indexed or
//! not, lists, strips and fans) become faces of one object, handed to the OBJ path's scene
//! builder, so re-centring of far scenes, duplicate and overlap checks, subdivision and size
//! checks are the same. Materials: `baseColorFactor` (linear RGB) is ρ, `emissiveFactor` ×
//! `KHR_materials_emissive_strength` is the emitted radiance `L_e` (as MTL `Ke`),
//! `doubleSided` adds each triangle again reversed (two back-to-back one-sided patches), and
//! `baseColorTexture` multiplies ρ by its mean over each patch ([`super::texture`], with the
//! sampler's wrap modes and `KHR_texture_transform`). `metallicFactor` and other PBR terms are
//! not used. The node tree is kept ([`GltfTree`]) so that the baked glTF has the input's
//! names, hierarchy and materials.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use base64::Engine as _;
use glam::{DMat4, DQuat, DVec2, DVec3, Vec3};
use serde_json::Value;

use super::error::{SceneError, Warning};
use super::obj::{build_scene, LoadOptions, Surface};
use super::obj_text::{Face, Group, ObjText, Vertex};
use super::texture::{Texture, TextureMap, UvTransform, Wrap};
use super::Scene;

/// The input's node tree, as the scene was built from it: what the glTF writer needs to keep
/// the input's names, hierarchy and materials.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfTree {
    /// The glTF scene's name.
    pub name: Option<String>,
    pub nodes: Vec<TreeNode>,
    /// Indices into `nodes` of the scene's root nodes.
    pub roots: Vec<usize>,
    /// The input's materials, by glTF index.
    pub materials: Vec<SourceMaterial>,
    /// For each scene object ([`Scene::objects`]): its node (index into `nodes`) and material.
    pub objects: Vec<(usize, Option<usize>)>,
}

/// One node of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct TreeNode {
    pub name: Option<String>,
    /// The node's own transform as written.
    pub local: LocalTransform,
    /// Node to input coordinates (every ancestor's transform composed), `f64`.
    pub world: DMat4,
    pub children: Vec<usize>,
    /// The node's mesh's name, if it has a mesh.
    pub mesh: Option<Option<String>>,
}

/// A node's transform as the input gives it.
#[derive(Clone, Debug, PartialEq)]
pub enum LocalTransform {
    /// A column-major 4×4 `matrix`.
    Matrix([f64; 16]),
    /// `translation`, `rotation` (quaternion x, y, z, w), `scale`, each only if given.
    Trs {
        translation: Option<[f64; 3]>,
        rotation: Option<[f64; 4]>,
        scale: Option<[f64; 3]>,
    },
}

/// A material of the input.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceMaterial {
    pub name: Option<String>,
    /// `baseColorFactor` RGB (linear).
    pub base_color: [f32; 3],
    /// `emissiveFactor × emissiveStrength`: emitted radiance `L_e`.
    pub emission: [f32; 3],
    pub double_sided: bool,
    pub textured: bool,
}

/// True if `path` is glTF by its extension (`.gltf`, `.glb`) or by its first bytes.
pub fn is_gltf(path: &Path) -> bool {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext == "gltf" || ext == "glb" {
        return true;
    }
    use std::io::Read;
    let mut head = Vec::new();
    let read = fs::File::open(path).and_then(|f| f.take(4096).read_to_end(&mut head));
    if read.is_err() {
        return false;
    }
    let text = String::from_utf8_lossy(&head);
    head.starts_with(b"glTF") || (text.trim_start().starts_with('{') && text.contains("\"asset\""))
}

/// Loads a glTF 2.0 file into patches.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
    let bytes = fs::read(path).map_err(|source| SceneError::Io {
        path: path.into(),
        source,
    })?;
    let doc_error = |message: String| SceneError::Gltf {
        path: path.into(),
        message,
    };
    let gltf = ::gltf::Gltf::from_slice(&bytes).map_err(|e| doc_error(e.to_string()))?;
    let json: Value = if bytes.starts_with(b"glTF") {
        let glb = ::gltf::Glb::from_slice(&bytes).map_err(|e| doc_error(e.to_string()))?;
        serde_json::from_slice(&glb.json)
    } else {
        serde_json::from_slice(&bytes)
    }
    .map_err(|e| doc_error(e.to_string()))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let input = Input {
        path,
        dir,
        buffers: buffers(path, &gltf)?,
        json,
    };
    let mut warnings = Vec::new();
    let (surfaces, materials) = input.materials(&gltf.document, &mut warnings)?;
    let mut walk = Walk::default();
    input.walk(&gltf.document, &surfaces, &materials, &mut walk)?;
    let mut scene = build_scene(path, &walk.obj, &surfaces, &[], options, warnings)?;
    scene.gltf = Some(Arc::new(GltfTree {
        name: walk.scene_name,
        nodes: walk.nodes,
        roots: walk.roots,
        materials,
        objects: walk.objects,
    }));
    Ok(scene)
}

/// The file, its directory (for relative URIs), its buffers' bytes and its JSON.
struct Input<'a> {
    path: &'a Path,
    dir: PathBuf,
    buffers: Vec<Vec<u8>>,
    json: Value,
}

/// What the node walk builds: the faces (as the OBJ reader's text) and the tree.
#[derive(Default)]
struct Walk {
    obj: ObjText,
    nodes: Vec<TreeNode>,
    roots: Vec<usize>,
    objects: Vec<(usize, Option<usize>)>,
    scene_name: Option<String>,
}

/// Deepest node nesting followed (a guard against a cyclic or absurd hierarchy).
const MAX_DEPTH: usize = 1024;

/// The bytes behind each buffer: the GLB's binary chunk, a base64 data URI or a file beside
/// the glTF; each at least as long as its `byteLength`.
fn buffers(path: &Path, gltf: &::gltf::Gltf) -> Result<Vec<Vec<u8>>, SceneError> {
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut out = Vec::new();
    for b in gltf.document.buffers() {
        let what = format!("buffer {}", label(b.index(), b.name()));
        let fail = |message: String| SceneError::GltfData {
            path: path.into(),
            what: what.clone(),
            message,
        };
        let data = match b.source() {
            ::gltf::buffer::Source::Bin => gltf
                .blob
                .clone()
                .ok_or_else(|| fail("refers to the GLB binary chunk, which is missing".into()))?,
            ::gltf::buffer::Source::Uri(uri) => read_uri(&dir, uri).map_err(fail)?,
        };
        if data.len() < b.length() {
            return Err(fail(format!(
                "holds {} bytes, fewer than its byteLength {}",
                data.len(),
                b.length()
            )));
        }
        out.push(data);
    }
    Ok(out)
}

/// A URI's bytes: `data:…;base64,…` decoded, else a (percent-encoded) path relative to `dir`.
fn read_uri(dir: &Path, uri: &str) -> Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (header, data) = rest
            .split_once(',')
            .ok_or("data URI without a comma before its data")?;
        if !header.ends_with(";base64") {
            return Err("data URI is not base64".into());
        }
        return base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| format!("data URI: {e}"));
    }
    let file = dir.join(percent_decode(uri));
    fs::read(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))
}

/// `%20` → space and so on; invalid escapes are kept as written.
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        let hex = bytes
            .get(k + 1..k + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[k], hex) {
            (b'%', Some(b)) => {
                out.push(b);
                k += 3;
            }
            (c, _) => {
                out.push(c);
                k += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// `'name'` if named, else `#index`.
fn label(index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("'{n}' (#{index})"),
        None => format!("#{index}"),
    }
}

/// The key a material's faces name it by in the builder (unique per glTF index).
fn material_key(index: usize, name: Option<&str>) -> String {
    match name {
        Some(n) => format!("{n} (material {index})"),
        None => format!("material {index}"),
    }
}

impl Input<'_> {
    fn data_error(&self, what: String, message: String) -> SceneError {
        SceneError::GltfData {
            path: self.path.into(),
            what,
            message,
        }
    }

    /// Every material as a surface (keyed by [`material_key`]) and as the tree keeps it.
    fn materials(
        &self,
        doc: &::gltf::Document,
        warnings: &mut Vec<Warning>,
    ) -> Result<(HashMap<String, Surface>, Vec<SourceMaterial>), SceneError> {
        let mut surfaces = HashMap::new();
        let mut sources = Vec::new();
        let mut images: HashMap<usize, Result<Arc<Texture>, String>> = HashMap::new();
        for m in doc.materials() {
            let index = m.index().unwrap_or(0);
            let key = material_key(index, m.name());
            let what = format!("material {}", label(index, m.name()));
            let pbr = m.pbr_metallic_roughness();
            let [r, g, b, _] = pbr.base_color_factor();
            let base_color = [r, g, b];
            if let Some(c) = base_color.iter().find(|c| !(**c >= 0.0 && **c <= 1.0)) {
                return Err(self.data_error(
                    what,
                    format!("baseColorFactor component {c} is outside [0, 1]"),
                ));
            }
            let strength = m.emissive_strength().unwrap_or(1.0);
            let emission = m.emissive_factor().map(|e| e * strength);
            if let Some(c) = emission.iter().find(|c| !(c.is_finite() && **c >= 0.0)) {
                return Err(self.data_error(
                    what,
                    format!("emissiveFactor × emissiveStrength component {c} must be finite and non-negative"),
                ));
            }
            let texture = match pbr.base_color_texture() {
                Some(info) => self.texture_map(&info, &key, &mut images, warnings),
                None => None,
            };
            sources.push(SourceMaterial {
                name: m.name().map(str::to_string),
                base_color,
                emission,
                double_sided: m.double_sided(),
                textured: texture.is_some(),
            });
            surfaces.insert(
                key,
                Surface {
                    reflectance: base_color,
                    emission,
                    texture: texture.map(|t| t.0),
                },
            );
        }
        Ok((surfaces, sources))
    }

    /// A material's base colour texture and the texture coordinate set it reads; `None` with a
    /// warning if its image cannot be read or decoded.
    fn texture_map(
        &self,
        info: &::gltf::texture::Info,
        material: &str,
        images: &mut HashMap<usize, Result<Arc<Texture>, String>>,
        warnings: &mut Vec<Warning>,
    ) -> Option<(TextureMap, u32)> {
        let texture = info.texture();
        let image = texture.source();
        let decoded = images
            .entry(image.index())
            .or_insert_with(|| {
                let bytes = match image.source() {
                    ::gltf::image::Source::Uri { uri, .. } => read_uri(&self.dir, uri)?,
                    ::gltf::image::Source::View { view, .. } => self
                        .view_bytes(&view)
                        .ok_or("its buffer view lies outside its buffer")?
                        .to_vec(),
                };
                Texture::decode(&bytes).map(Arc::new)
            })
            .clone();
        let image_label = format!("image {}", label(image.index(), image.name()));
        let image = match decoded {
            Ok(i) => i,
            Err(reason) => {
                warnings.push(Warning::MissingTexture {
                    material: material.to_string(),
                    texture: image_label,
                    reason,
                });
                return None;
            }
        };
        let sampler = texture.sampler();
        let wrap = |m: ::gltf::texture::WrappingMode| match m {
            ::gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            ::gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
            ::gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let (transform, set) = match info.texture_transform() {
            Some(t) => {
                let [ox, oy] = t.offset();
                let [sx, sy] = t.scale();
                let khr = UvTransform::khr(
                    [f64::from(ox), f64::from(oy)],
                    f64::from(t.rotation()),
                    [f64::from(sx), f64::from(sy)],
                );
                (khr, t.tex_coord().unwrap_or(info.tex_coord()))
            }
            None => (UvTransform::IDENTITY, info.tex_coord()),
        };
        Some((
            TextureMap {
                image,
                wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
                transform,
            },
            set,
        ))
    }

    /// The bytes of a buffer view, if it lies inside its buffer.
    fn view_bytes(&self, view: &::gltf::buffer::View) -> Option<&[u8]> {
        let buffer = self.buffers.get(view.buffer().index())?;
        let end = view.offset().checked_add(view.length())?;
        buffer.get(view.offset()..end)
    }

    /// The texture coordinate set a material's base colour texture reads.
    fn texcoord_set(&self, doc: &::gltf::Document, material: usize) -> Option<u32> {
        let m = doc.materials().nth(material)?;
        let info = m.pbr_metallic_roughness().base_color_texture()?;
        Some(
            info.texture_transform()
                .and_then(|t| t.tex_coord())
                .unwrap_or(info.tex_coord()),
        )
    }

    /// Walks the default scene (else the first; else every node no other node has as a
    /// child), adding each mesh primitive as an object.
    fn walk(
        &self,
        doc: &::gltf::Document,
        surfaces: &HashMap<String, Surface>,
        materials: &[SourceMaterial],
        walk: &mut Walk,
    ) -> Result<(), SceneError> {
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(s) => {
                walk.scene_name = s.name().map(str::to_string);
                s.nodes().map(|n| n.index()).collect()
            }
            None => {
                let children: std::collections::HashSet<usize> = doc
                    .nodes()
                    .flat_map(|n| n.children().map(|c| c.index()))
                    .collect();
                doc.nodes()
                    .map(|n| n.index())
                    .filter(|i| !children.contains(i))
                    .collect()
            }
        };
        let nodes: Vec<::gltf::Node> = doc.nodes().collect();
        // (glTF node, parent tree node, depth)
        let mut stack: Vec<(usize, Option<usize>, usize)> =
            roots.iter().rev().map(|&n| (n, None, 0)).collect();
        while let Some((index, parent, depth)) = stack.pop() {
            let Some(node) = nodes.get(index) else {
                continue;
            };
            if depth > MAX_DEPTH {
                return Err(self.data_error(
                    format!("node {}", label(index, node.name())),
                    format!("nested more than {MAX_DEPTH} deep (a cycle?)"),
                ));
            }
            let local = self.local_transform(index);
            let parent_world = parent.map_or(DMat4::IDENTITY, |p| walk.nodes[p].world);
            let world = parent_world * local_matrix(&local);
            let tree_index = walk.nodes.len();
            walk.nodes.push(TreeNode {
                name: node.name().map(str::to_string),
                local,
                world,
                children: Vec::new(),
                mesh: node.mesh().map(|m| m.name().map(str::to_string)),
            });
            match parent {
                Some(p) => walk.nodes[p].children.push(tree_index),
                None => walk.roots.push(tree_index),
            }
            if let Some(mesh) = node.mesh() {
                self.add_mesh(
                    doc, node, &mesh, tree_index, world, surfaces, materials, walk,
                )?;
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child.index(), Some(tree_index), depth + 1));
            }
        }
        Ok(())
    }

    /// A node's transform as its JSON gives it, in `f64`.
    fn local_transform(&self, index: usize) -> LocalTransform {
        let node = &self.json["nodes"][index];
        let numbers = |key: &str| -> Option<Vec<f64>> {
            node.get(key)?
                .as_array()?
                .iter()
                .map(Value::as_f64)
                .collect()
        };
        if let Some(m) = numbers("matrix").and_then(|m| <[f64; 16]>::try_from(m).ok()) {
            return LocalTransform::Matrix(m);
        }
        LocalTransform::Trs {
            translation: numbers("translation").and_then(|v| v.try_into().ok()),
            rotation: numbers("rotation").and_then(|v| v.try_into().ok()),
            scale: numbers("scale").and_then(|v| v.try_into().ok()),
        }
    }

    /// Adds each primitive of `mesh` (on tree node `tree`, placed by `world`) as an object.
    #[allow(clippy::too_many_arguments)]
    fn add_mesh(
        &self,
        doc: &::gltf::Document,
        node: &::gltf::Node,
        mesh: &::gltf::Mesh,
        tree: usize,
        world: DMat4,
        surfaces: &HashMap<String, Surface>,
        materials: &[SourceMaterial],
        walk: &mut Walk,
    ) -> Result<(), SceneError> {
        let mesh_label = label(mesh.index(), mesh.name());
        let node_name = node
            .name()
            .or(mesh.name())
            .map_or_else(|| format!("node {}", node.index()), str::to_string);
        let count = mesh.primitives().len();
        let mirrored = world.determinant() < 0.0;
        for primitive in mesh.primitives() {
            let p = primitive.index();
            let what = |detail: &str| format!("mesh {mesh_label} primitive {p}{detail}");
            let material = primitive.material().index();
            let triangles = self.triangles(&primitive, &mesh_label)?;
            let positions = primitive
                .get(&::gltf::Semantic::Positions)
                .ok_or_else(|| self.data_error(what(""), "has no POSITION attribute".into()))?;
            let positions = self.read_floats(&positions, 3, &what(" POSITION"))?;
            let n = positions.len();
            if let Some(bad) = triangles.iter().flatten().find(|&&i| i as usize >= n) {
                return Err(self.data_error(
                    what(" indices"),
                    format!("index {bad} is beyond the {n} vertices of POSITION"),
                ));
            }
            let textured = material
                .and_then(|m| surfaces.get(&material_key(m, doc.materials().nth(m)?.name())))
                .is_some_and(|s| s.texture.is_some());
            let uvs = match material.and_then(|m| self.texcoord_set(doc, m)) {
                Some(set) if textured => match primitive.get(&::gltf::Semantic::TexCoords(set)) {
                    Some(a) => Some(self.read_floats(&a, 2, &what(&format!(" TEXCOORD_{set}")))?),
                    None => None,
                },
                _ => None,
            };
            if uvs.as_ref().is_some_and(|u| u.len() != n) {
                return Err(self.data_error(
                    what(" TEXCOORD"),
                    format!("has a different count than POSITION ({n})"),
                ));
            }
            let base = walk.obj.vertices.len();
            for v in &positions {
                let local = DVec3::new(v[0], v[1], v[2]);
                let p = world.transform_point3(local);
                walk.obj.vertices.push(Vertex {
                    single: p.as_vec3(),
                    double: p,
                });
            }
            let name = if count > 1 {
                format!("{node_name} primitive {p}")
            } else {
                node_name.clone()
            };
            let double_sided = material
                .and_then(|m| materials.get(m))
                .is_some_and(|m| m.double_sided);
            let mut faces = Vec::with_capacity(triangles.len() * (1 + usize::from(double_sided)));
            let texcoord = |i: u32| {
                uvs.as_ref()
                    .map(|u| DVec2::new(u[i as usize][0], u[i as usize][1]))
            };
            for (t, tri) in triangles.iter().enumerate() {
                let mut tri = *tri;
                if mirrored {
                    tri.swap(1, 2);
                }
                let face_uvs: Option<Vec<DVec2>> = tri.iter().map(|&i| texcoord(i)).collect();
                let mut sides = vec![(tri, face_uvs.clone())];
                if double_sided {
                    let back = [tri[0], tri[2], tri[1]];
                    sides.push((back, face_uvs.map(|u| vec![u[0], u[2], u[1]])));
                }
                for (corners, uvs) in sides {
                    faces.push(Face {
                        line: t + 1,
                        corners: corners.iter().map(|&i| base + i as usize).collect(),
                        uvs,
                    });
                }
            }
            let material_name = material.map(|m| {
                (
                    material_key(m, doc.materials().nth(m).and_then(|x| x.name())),
                    0,
                )
            });
            walk.obj.groups.push(Group {
                name,
                material: material_name,
                faces,
            });
            walk.objects.push((tree, material));
        }
        Ok(())
    }

    /// A primitive's triangles as vertex index triples (lists, strips and fans; indexed or
    /// not); other modes are refused naming the mesh and primitive.
    fn triangles(
        &self,
        primitive: &::gltf::Primitive,
        mesh: &str,
    ) -> Result<Vec<[u32; 3]>, SceneError> {
        let p = primitive.index();
        let indices: Vec<u32> = match primitive.indices() {
            Some(a) => self.read_indices(&a, &format!("mesh {mesh} primitive {p} indices"))?,
            None => {
                let positions = primitive.get(&::gltf::Semantic::Positions).ok_or_else(|| {
                    self.data_error(
                        format!("mesh {mesh} primitive {p}"),
                        "has no POSITION attribute".into(),
                    )
                })?;
                let n = u32::try_from(positions.count()).map_err(|_| {
                    self.data_error(
                        format!("mesh {mesh} primitive {p}"),
                        "has more than 2³² vertices".into(),
                    )
                })?;
                (0..n).collect()
            }
        };
        use ::gltf::mesh::Mode;
        let out = match primitive.mode() {
            Mode::Triangles => indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
            Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [indices[i], indices[i + 1], indices[i + 2]]
                    } else {
                        [indices[i + 1], indices[i], indices[i + 2]]
                    }
                })
                .collect(),
            Mode::TriangleFan => (1..indices.len().saturating_sub(1))
                .map(|i| [indices[0], indices[i], indices[i + 1]])
                .collect(),
            other => {
                return Err(SceneError::PrimitiveMode {
                    path: self.path.into(),
                    mesh: mesh.to_string(),
                    primitive: p,
                    mode: format!("{other:?}"),
                })
            }
        };
        Ok(out)
    }

    /// An accessor's elements as raw bytes: `(bytes, stride, element size, count)`, checked
    /// to lie inside its buffer view and buffer.
    fn elements(
        &self,
        accessor: &::gltf::Accessor,
        what: &str,
    ) -> Result<(&[u8], usize, usize, usize), SceneError> {
        let what = format!(
            "{what} (accessor {})",
            label(accessor.index(), accessor.name())
        );
        if accessor.sparse().is_some() {
            return Err(self.data_error(what, "sparse accessors are not supported".into()));
        }
        let view = accessor
            .view()
            .ok_or_else(|| self.data_error(what.clone(), "has no buffer view".into()))?;
        let bytes = self.view_bytes(&view).ok_or_else(|| {
            self.data_error(
                what.clone(),
                "its buffer view lies outside its buffer".into(),
            )
        })?;
        let size = accessor.size();
        let stride = view.stride().unwrap_or(size);
        let count = accessor.count();
        let end = count
            .checked_sub(1)
            .and_then(|c| c.checked_mul(stride))
            .and_then(|x| x.checked_add(size))
            .and_then(|x| x.checked_add(accessor.offset()))
            .unwrap_or(0);
        if count > 0 && (end > bytes.len() || stride < size) {
            return Err(self.data_error(
                what,
                format!(
                    "{count} elements of {size} bytes every {stride} from byte {} do not fit its buffer view of {} bytes",
                    accessor.offset(),
                    bytes.len()
                ),
            ));
        }
        Ok((
            &bytes[accessor.offset().min(bytes.len())..],
            stride,
            size,
            count,
        ))
    }

    /// A `SCALAR` unsigned index accessor.
    fn read_indices(
        &self,
        accessor: &::gltf::Accessor,
        what: &str,
    ) -> Result<Vec<u32>, SceneError> {
        use ::gltf::accessor::DataType;
        let (bytes, stride, _, count) = self.elements(accessor, what)?;
        let read: fn(&[u8]) -> u32 = match (accessor.data_type(), accessor.dimensions()) {
            (DataType::U8, ::gltf::accessor::Dimensions::Scalar) => |b| u32::from(b[0]),
            (DataType::U16, ::gltf::accessor::Dimensions::Scalar) => {
                |b| u32::from(u16::from_le_bytes([b[0], b[1]]))
            }
            (DataType::U32, ::gltf::accessor::Dimensions::Scalar) => {
                |b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])
            }
            (t, d) => {
                return Err(self.data_error(
                    format!("{what} (accessor {})", accessor.index()),
                    format!("indices must be unsigned scalars, not {t:?} {d:?}"),
                ))
            }
        };
        Ok((0..count).map(|k| read(&bytes[k * stride..])).collect())
    }

    /// A float accessor of `width` components (positions, texture coordinates), also the
    /// normalized integer types texture coordinates may use; every value finite.
    fn read_floats(
        &self,
        accessor: &::gltf::Accessor,
        width: usize,
        what: &str,
    ) -> Result<Vec<[f64; 3]>, SceneError> {
        use ::gltf::accessor::DataType;
        let (bytes, stride, _, count) = self.elements(accessor, what)?;
        let fail =
            |m: String| self.data_error(format!("{what} (accessor {})", accessor.index()), m);
        if accessor.dimensions().multiplicity() != width {
            return Err(fail(format!(
                "has {:?} elements, expected {width} components",
                accessor.dimensions()
            )));
        }
        let (size, read): (usize, fn(&[u8]) -> f64) =
            match (accessor.data_type(), accessor.normalized()) {
                (DataType::F32, _) => (4, |b| {
                    f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                }),
                (DataType::U8, true) => (1, |b| f64::from(b[0]) / 255.0),
                (DataType::U16, true) => {
                    (2, |b| f64::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0)
                }
                (t, n) => {
                    return Err(fail(format!(
                        "component type {t:?}{} is not supported here",
                        if n { " (normalized)" } else { "" }
                    )))
                }
            };
        let mut out = Vec::with_capacity(count);
        for k in 0..count {
            let mut v = [0.0; 3];
            for (c, slot) in v.iter_mut().enumerate().take(width) {
                *slot = read(&bytes[k * stride + c * size..]);
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(fail(format!("element {k} is not finite")));
            }
            out.push(v);
        }
        Ok(out)
    }
}

/// The matrix of a node's transform (`T · R · S`, as glTF composes them).
pub fn local_matrix(t: &LocalTransform) -> DMat4 {
    match t {
        LocalTransform::Matrix(m) => DMat4::from_cols_array(m),
        LocalTransform::Trs {
            translation,
            rotation,
            scale,
        } => {
            let t = translation.map_or(DVec3::ZERO, DVec3::from_array);
            let r = rotation.map_or(DQuat::IDENTITY, |q| DQuat::from_array(q).normalize());
            let s = scale.map_or(DVec3::ONE, DVec3::from_array);
            DMat4::from_scale_rotation_translation(s, r, t)
        }
    }
}

/// A point of the scene (scene coordinates, with the scene's origin) in a node's own
/// coordinates, for writers that keep the hierarchy.
pub fn to_node(world_inverse: &DMat4, origin: DVec3, p: Vec3) -> DVec3 {
    world_inverse.transform_point3(p.as_dvec3() + origin)
}
