//! Reads Wavefront OBJ + MTL into a [`Scene`]: validation, materials, faces to patches.
//!
//! [`super::obj_text`] reads the text (every error with its file and line). Here materials map
//! `Kd` to reflectance ρ (each channel in [0, 1]) and `Ke` to emitted radiance; faces become
//! planar convex polygons (bow-ties split at their crossing, non-convex faces triangulated),
//! exact duplicates are dropped and coplanar overlaps reported ([`super::overlap`]); a scene far
//! from the origin is moved to its bounding-box centre in `f64` before its corners are
//! rounded to `f32` ([`Scene::origin`]); a closed scene that absorbs nothing in a channel (no
//! solution) is refused. A material's `map_Kd` texture scales its `Kd` by the texture's mean
//! over each patch ([`super::texture`]); a texture that cannot be read is a warning.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DVec3, Vec3};

use super::error::{SceneError, Warning};
use super::obj_text::{self, Group, MtlEntry, ObjText};
use super::patch::{polygon_frame, Patch};
use super::split::MAX_PATCHES;
use super::subdivide::{patch_count, subdivide};
use super::texture::{Texture, TextureMap, UvFace, UvTransform, Wrap};
use super::Scene;

/// How faces become patches.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Split faces until no patch edge is longer than this (scene units); `None` keeps every
    /// face whole.
    pub patch_size: Option<f32>,
}

/// Smallest and largest bounding-box diagonal a scene may have. Corners are `f32` and the
/// samplers form squared distances and areas in `f32`: below about 10⁻¹³ these underflow and
/// form factors come out 0 (measured on `parallel-squares` scaled by powers of ten). At the
/// large end Embree's single-precision ray–triangle test fails first: a complete blocker stops
/// blocking between 1.1·10¹³ and 3.5·10¹³ across (measured on `blocked-squares` scaled by
/// half decades), while unblocked values stay right to 10¹⁵. Both bounds leave two to four
/// orders of magnitude to spare. A scene's size is what counts, not its distance from the
/// origin: a far scene is moved to its centre first.
pub(super) const MIN_EXTENT: f64 = 1e-9;
pub(super) const MAX_EXTENT: f64 = 1e11;

/// Grey reflectance for faces without a material or materials without `Kd`.
const DEFAULT_REFLECTANCE: [f32; 3] = [0.5; 3];

/// A material after validation.
#[derive(Clone, Debug)]
pub(super) struct Surface {
    pub reflectance: [f32; 3],
    pub emission: [f32; 3],
    /// A texture whose mean over each patch multiplies `reflectance`.
    pub texture: Option<TextureMap>,
}

/// Loads `path` (OBJ, with the MTL files it names) into patches.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
    if let Some(size) = options.patch_size {
        if !(size.is_finite() && size > 0.0) {
            return Err(SceneError::PatchSize {
                path: path.into(),
                value: size,
            });
        }
    }
    let text = read_text(path)?;
    let obj = obj_text::parse_obj(path, &text)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut warnings = Vec::new();
    let mut entries = Vec::new();
    let mut library_names = Vec::new();
    for (rest, line) in &obj.libraries {
        for file in obj_text::library_files(&dir, rest) {
            let text = fs::read(&file).map_err(|source| SceneError::Library {
                path: path.into(),
                line: *line,
                library: file.clone(),
                source,
            })?;
            let text = utf8(&file, text)?;
            let found = obj_text::parse_mtl(&file, &text)?;
            if found.is_empty() {
                warnings.push(Warning::EmptyLibrary {
                    library: file.display().to_string(),
                    line: *line,
                });
            }
            for m in found {
                entries.push((file.clone(), m));
            }
            library_names.push(file.display().to_string());
        }
    }
    let surfaces = validate_materials(&entries, &mut warnings)?;
    let surfaces = with_diffuse_maps(&entries, surfaces, &mut warnings);
    build_scene(path, &obj, &surfaces, &library_names, options, warnings)
}

/// Reads a scene file as UTF-8; invalid bytes are an error naming the line they are on.
pub(super) fn read_text(path: &Path) -> Result<String, SceneError> {
    let bytes = fs::read(path).map_err(|source| SceneError::Io {
        path: path.into(),
        source,
    })?;
    utf8(path, bytes)
}

fn utf8(path: &Path, bytes: Vec<u8>) -> Result<String, SceneError> {
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
        SceneError::Syntax {
            path: path.into(),
            line,
            message: "invalid UTF-8 (OBJ and MTL files are text)".into(),
        }
    })
}

/// Maps `Kd` to ρ and `Ke` to emitted radiance, rejecting values no physical surface has. A
/// later definition of a name replaces an earlier one.
fn validate_materials(
    entries: &[(PathBuf, MtlEntry)],
    warnings: &mut Vec<Warning>,
) -> Result<HashMap<String, Surface>, SceneError> {
    let mut out = HashMap::new();
    for (path, m) in entries {
        let fail = |message: String| SceneError::Material {
            path: path.clone(),
            line: m.line,
            material: m.name.clone(),
            message,
        };
        let reflectance = match m.diffuse {
            // A map without Kd is the map alone (Kd = 1).
            None if m.diffuse_map.is_some() => [1.0; 3],
            Some(kd) => {
                if let Some(c) = kd.iter().find(|c| !(**c >= 0.0 && **c <= 1.0)) {
                    return Err(fail(format!(
                        "Kd component {c} is outside [0, 1]: a surface cannot reflect more than it receives"
                    )));
                }
                kd
            }
            None => {
                warnings.push(Warning::NoDiffuse {
                    material: m.name.clone(),
                });
                DEFAULT_REFLECTANCE
            }
        };
        let emission = m.emission.unwrap_or([0.0; 3]);
        if let Some(c) = emission.iter().find(|c| !(c.is_finite() && **c >= 0.0)) {
            return Err(fail(format!(
                "Ke component {c} must be finite and non-negative"
            )));
        }
        out.insert(
            m.name.clone(),
            Surface {
                reflectance,
                emission,
                texture: None,
            },
        );
    }
    Ok(out)
}

/// Gives each material with a `map_Kd` its texture (each file decoded once); a texture that
/// cannot be read or decoded is a warning naming it, and its faces keep `Kd` alone (grey
/// ρ = 0.5 if the material had no `Kd`).
fn with_diffuse_maps(
    entries: &[(PathBuf, MtlEntry)],
    mut surfaces: HashMap<String, Surface>,
    warnings: &mut Vec<Warning>,
) -> HashMap<String, Surface> {
    let mut decoded: HashMap<PathBuf, Result<Arc<Texture>, String>> = HashMap::new();
    // A later definition of a name replaces an earlier one, as in `validate_materials`.
    let last: HashMap<&str, usize> = entries
        .iter()
        .enumerate()
        .map(|(k, (_, m))| (m.name.as_str(), k))
        .collect();
    for (k, (library, m)) in entries.iter().enumerate() {
        let Some(map) = m
            .diffuse_map
            .as_ref()
            .filter(|_| last[m.name.as_str()] == k)
        else {
            continue;
        };
        let file = library
            .parent()
            .map(|d| d.join(&map.file))
            .unwrap_or_else(|| PathBuf::from(&map.file));
        let image = decoded
            .entry(file.clone())
            .or_insert_with(|| {
                let bytes = fs::read(&file).map_err(|e| e.to_string())?;
                Texture::decode(&bytes).map(Arc::new)
            })
            .clone();
        let Some(surface) = surfaces.get_mut(&m.name) else {
            continue;
        };
        match image {
            Ok(image) => {
                // `-o`/`-s` act on OBJ's coordinates (v up); ours have v' = 1 − v.
                let [ou, ov] = map.offset;
                let [su, sv] = map.scale;
                let transform = UvTransform([[su, 0.0, ou], [0.0, sv, 1.0 - sv - ov]]);
                let wrap = if map.clamp { Wrap::Clamp } else { Wrap::Repeat };
                surface.texture = Some(TextureMap {
                    image,
                    wrap: [wrap; 2],
                    transform,
                });
            }
            Err(reason) => {
                if m.diffuse.is_none() {
                    surface.reflectance = DEFAULT_REFLECTANCE;
                }
                warnings.push(Warning::MissingTexture {
                    material: m.name.clone(),
                    texture: format!("{} ({}:{})", file.display(), library.display(), map.line),
                    reason,
                });
            }
        }
    }
    surfaces
}

/// Where the scene's local origin is, in the input's coordinates: the bounding-box centre of
/// the vertices faces use when it is farther from the origin than the scene is across (there
/// `f32` corners would lose digits the scene needs), else zero, so that a scene around the
/// origin keeps exactly the corners an `f32` reader gives (and its output, bit for bit).
fn choose_origin(obj: &ObjText) -> DVec3 {
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for g in &obj.groups {
        for f in &g.faces {
            for &c in &f.corners {
                let v = obj.vertices[c].double;
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return DVec3::ZERO;
    }
    let centre = 0.5 * (lo + hi);
    let extent = (hi - lo).length();
    if centre.abs().max_element() > extent {
        centre
    } else {
        DVec3::ZERO
    }
}

/// One face's corners in scene coordinates, after duplicate consecutive corners are dropped.
fn face_corners(obj: &ObjText, corners: &[usize], origin: DVec3) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::with_capacity(corners.len());
    for &idx in corners {
        let vertex = &obj.vertices[idx];
        let v = if origin == DVec3::ZERO {
            vertex.single
        } else {
            (vertex.double - origin).as_vec3()
        };
        if out.last() != Some(&v) {
            out.push(v);
        }
    }
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// The corners as a key equal for any rotation of the same cycle (duplicates), and the key
/// of the reversed cycle.
fn cycle_key(v: &[Vec3]) -> Vec<[u32; 3]> {
    let bits: Vec<[u32; 3]> = v
        .iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect();
    let start = (0..bits.len()).min_by_key(|&k| bits[k]).unwrap_or(0);
    let mut key = bits[start..].to_vec();
    key.extend_from_slice(&bits[..start]);
    key
}

/// A group's object name: as written, else `object<index>` (as `tobj` names them).
fn group_name(group: &Group, index: usize) -> String {
    if group.name.is_empty() {
        format!("object{index}")
    } else {
        group.name.clone()
    }
}

/// A face's planar convex polygon: its object, its face index, its surface, its line and,
/// for a textured surface, the whole face with its texture coordinates.
type Polygon<'s> = (u32, u32, Vec<Vec3>, &'s Surface, usize, Option<Arc<UvFace>>);

/// The scene of the parsed `obj`: its faces as polygons (moved to the scene's origin),
/// checked against the patch limit, overlaps reported, a lossless closed scene refused, split
/// into patches, then the scene's extent and emitters checked.
pub(super) fn build_scene(
    path: &Path,
    obj: &ObjText,
    surfaces: &HashMap<String, Surface>,
    libraries: &[String],
    options: &LoadOptions,
    mut warnings: Vec<Warning>,
) -> Result<Scene, SceneError> {
    let origin = choose_origin(obj);
    let grey = Surface {
        reflectance: DEFAULT_REFLECTANCE,
        emission: [0.0; 3],
        texture: None,
    };
    let (objects, polygons) = polygons(obj, origin, surfaces, &grey, libraries, &mut warnings);
    if polygons.is_empty() {
        return Err(SceneError::Empty { path: path.into() });
    }
    if let Some(size) = options.patch_size {
        check_patch_count(path, &polygons, size)?;
    }
    let pieces: Vec<(&[Vec3], u32, usize)> = polygons
        .iter()
        .map(|p| (p.2.as_slice(), p.0, p.4))
        .collect();
    warnings.extend(super::overlap::report(&pieces, &objects));
    check_lossless(path, &polygons, &objects)?;
    let textured = polygons.iter().any(|p| p.5.is_some());
    let patches = into_patches(polygons, options.patch_size);
    let mut scene = Scene {
        name: path.display().to_string(),
        objects,
        patches,
        warnings,
        origin,
        gltf: None,
        textured,
    };
    let extent = f64::from(scene.scale());
    if !(MIN_EXTENT..=MAX_EXTENT).contains(&extent) {
        return Err(SceneError::Extent {
            path: path.into(),
            extent,
            min: MIN_EXTENT,
            max: MAX_EXTENT,
        });
    }
    if !scene.has_emitters() {
        scene.warnings.push(Warning::NoEmitters);
    }
    Ok(scene)
}

/// Refuses a scene with no solution: in some channel every surface reflects all it receives
/// (ρ = 1) and the faces close up (every edge is met by another face running the other way),
/// so no light is absorbed and none escapes, and `(I − R F) b = e` is singular. A scene that
/// is open, or has one absorbing surface, has a solution (the solvers' residual shows how
/// slowly a nearly lossless one converges). The closure test is on the faces as given: a closed
/// room whose walls meet at T-junctions passes as open and is left to the solvers.
fn check_lossless(path: &Path, polygons: &[Polygon], objects: &[String]) -> Result<(), SceneError> {
    let channels: Vec<usize> = (0..3)
        // A textured surface's ρ is the factor times a mean below 1 unless every texel is white.
        .filter(|&c| {
            polygons
                .iter()
                .all(|p| p.3.reflectance[c] >= 1.0 && p.3.texture.is_none())
        })
        .collect();
    let Some(&channel) = channels.first() else {
        return Ok(());
    };
    let bits = |v: Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
    let mut edges: HashMap<([u32; 3], [u32; 3]), i64> = HashMap::new();
    for p in polygons {
        let v = &p.2;
        for k in 0..v.len() {
            let (a, b) = (bits(v[k]), bits(v[(k + 1) % v.len()]));
            if a < b {
                *edges.entry((a, b)).or_default() += 1;
            } else {
                *edges.entry((b, a)).or_default() -= 1;
            }
        }
    }
    if edges.values().any(|&n| n != 0) {
        return Ok(());
    }
    let mut names: Vec<String> = polygons
        .iter()
        .map(|p| objects.get(p.0 as usize).cloned().unwrap_or_default())
        .collect();
    names.dedup();
    Err(SceneError::Lossless {
        path: path.into(),
        channel: ["red", "green", "blue"][channel],
        surfaces: names,
    })
}

/// The objects' names and their faces as planar convex polygons in scene coordinates, with
/// `grey` for faces without a material or with an unknown one (warned about, naming the
/// material and the libraries searched, as every face that had to be fixed); exact duplicate
/// faces are dropped with a warning naming both lines.
fn polygons<'s>(
    obj: &ObjText,
    origin: DVec3,
    surfaces: &'s HashMap<String, Surface>,
    grey: &'s Surface,
    libraries: &[String],
    warnings: &mut Vec<Warning>,
) -> (Vec<String>, Vec<Polygon<'s>>) {
    let mut objects = Vec::with_capacity(obj.groups.len());
    let mut polygons: Vec<Polygon<'s>> = Vec::new();
    let mut unknown: Vec<(String, usize, String, usize)> = Vec::new();
    let mut seen: HashMap<Vec<[u32; 3]>, (String, usize)> = HashMap::new();
    for (object, group) in obj.groups.iter().enumerate() {
        let name = group_name(group, object);
        let mut untextured = 0usize;
        let surface = match &group.material {
            Some((m, line)) => match surfaces.get(m) {
                Some(s) => s,
                None => {
                    match unknown.iter_mut().find(|u| &u.0 == m) {
                        Some(u) => u.3 += group.faces.len(),
                        None => unknown.push((m.clone(), *line, name.clone(), group.faces.len())),
                    }
                    grey
                }
            },
            None => {
                if !group.faces.is_empty() {
                    warnings.push(Warning::NoMaterial {
                        object: name.clone(),
                        faces: group.faces.len(),
                    });
                }
                grey
            }
        };
        for (face, f) in group.faces.iter().enumerate() {
            let corners = face_corners(obj, &f.corners, origin);
            if corners.len() >= 3 {
                let key = cycle_key(&corners);
                if let Some((first_object, first_line)) = seen.get(&key) {
                    warnings.push(Warning::DuplicateFace {
                        object: name.clone(),
                        line: f.line,
                        first_object: first_object.clone(),
                        first_line: *first_line,
                    });
                    continue;
                }
                seen.insert(key, (name.clone(), f.line));
            }
            let uv_face = match (&surface.texture, &f.uvs) {
                (Some(_), Some(uvs)) if uvs.len() == f.corners.len() => {
                    Some(Arc::new(uv_face(obj, &f.corners, uvs, origin)))
                }
                (Some(_), _) => {
                    untextured += 1;
                    None
                }
                _ => None,
            };
            for poly in split_face(corners, &name, face, warnings) {
                let uv = uv_face.clone();
                polygons.push((object as u32, face as u32, poly, surface, f.line, uv));
            }
        }
        if untextured > 0 {
            warnings.push(Warning::NoTexCoords {
                material: group
                    .material
                    .as_ref()
                    .map(|m| m.0.clone())
                    .unwrap_or_default(),
                object: name.clone(),
                faces: untextured,
            });
        }
        objects.push(name);
    }
    for (material, line, object, faces) in unknown {
        warnings.push(Warning::UnknownMaterial {
            material,
            line,
            object,
            faces,
            libraries: libraries.to_vec(),
        });
    }
    (objects, polygons)
}

/// A face's corners in scene coordinates (every corner, as written) with their texture
/// coordinates.
fn uv_face(obj: &ObjText, corners: &[usize], uvs: &[glam::DVec2], origin: DVec3) -> UvFace {
    let corners = corners
        .iter()
        .map(|&idx| {
            let vertex = &obj.vertices[idx];
            if origin == DVec3::ZERO {
                vertex.single
            } else {
                (vertex.double - origin).as_vec3()
            }
        })
        .collect();
    UvFace {
        corners,
        uvs: uvs.to_vec(),
    }
}

/// Refuses a split at `size` into more than [`MAX_PATCHES`] patches before any is made.
fn check_patch_count(path: &Path, polygons: &[Polygon], size: f32) -> Result<(), SceneError> {
    // Checked: a tiny size makes counts beyond u64 (reported as "more than" the limit).
    let count = polygons
        .iter()
        .try_fold(0u64, |sum, p| sum.checked_add(patch_count(&p.2, size)?))
        .filter(|&c| c <= MAX_PATCHES);
    match count {
        Some(_) => Ok(()),
        None => Err(SceneError::TooManyPatches {
            path: path.into(),
            size,
            limit: MAX_PATCHES,
        }),
    }
}

/// The polygons as patches (split to `patch_size` if given), ids in order; degenerate
/// pieces dropped.
fn into_patches(polygons: Vec<Polygon>, patch_size: Option<f32>) -> Vec<Patch> {
    let mut patches = Vec::new();
    for (object, face, poly, s, _, uv) in polygons {
        let pieces = match patch_size {
            Some(size) => subdivide(&poly, size),
            None => vec![poly],
        };
        for piece in pieces {
            let id = patches.len() as u32;
            let mean = match (&s.texture, &uv) {
                (Some(t), Some(face)) => t.mean_over(&piece, face),
                _ => None,
            };
            let reflectance = match mean {
                Some(m) => [0, 1, 2].map(|c| (f64::from(s.reflectance[c]) * m[c]) as f32),
                None => s.reflectance,
            };
            if let Some(p) = Patch::new(id, object, face, piece, reflectance, s.emission) {
                patches.push(p);
            }
        }
    }
    patches
}

/// Relative tolerance for planarity and zero area, against the face's size.
const FLAT_TOLERANCE: f64 = 1e-4;

/// Splits a face into planar convex polygons, warning about what had to be fixed.
fn split_face(
    corners: Vec<Vec3>,
    object: &str,
    face: usize,
    warnings: &mut Vec<Warning>,
) -> Vec<Vec<Vec3>> {
    let zero = || Warning::ZeroAreaFace {
        object: object.to_string(),
        face,
    };
    if let Some(lobes) = bow_tie(&corners) {
        warnings.push(Warning::SelfIntersecting {
            object: object.to_string(),
            face,
        });
        return lobes;
    }
    let Some((area, normal, centroid)) = polygon_frame(&corners) else {
        warnings.push(zero());
        return Vec::new();
    };
    let size = diameter(&corners);
    if area <= (FLAT_TOLERANCE * size).powi(2) * 1e-2 {
        warnings.push(zero());
        return Vec::new();
    }
    if corners.len() == 3 {
        return vec![corners];
    }
    let off_plane = corners
        .iter()
        .map(|v| ((*v - centroid).dot(normal) as f64).abs())
        .fold(0.0, f64::max);
    if off_plane > FLAT_TOLERANCE * size {
        warnings.push(Warning::NonPlanar {
            object: object.to_string(),
            face,
        });
        return fan(&corners);
    }
    if is_convex(&corners, normal) {
        return vec![corners];
    }
    warnings.push(Warning::NonConvex {
        object: object.to_string(),
        face,
    });
    ear_clip(&corners, normal)
}

/// The face's size for the flatness tests: its bounding-box diagonal, between the diameter
/// and √3 times it, in O(n) (the exact diameter is O(n²) on a face with millions of corners).
fn diameter(v: &[Vec3]) -> f64 {
    let lo = v.iter().fold(Vec3::splat(f32::INFINITY), |a, b| a.min(*b));
    let hi = v
        .iter()
        .fold(Vec3::splat(f32::NEG_INFINITY), |a, b| a.max(*b));
    (hi - lo).as_dvec3().length()
}

fn fan(v: &[Vec3]) -> Vec<Vec<Vec3>> {
    (1..v.len() - 1)
        .map(|k| vec![v[0], v[k], v[k + 1]])
        .filter(|t| polygon_frame(t).is_some())
        .collect()
}

/// True if every corner turns the same way as `normal` (collinear corners allowed).
fn is_convex(v: &[Vec3], normal: Vec3) -> bool {
    let n = v.len();
    (0..n).all(|k| {
        let a = v[k];
        let b = v[(k + 1) % n];
        let c = v[(k + 2) % n];
        let turn = (b - a).cross(c - b).dot(normal);
        turn >= -1e-6 * (b - a).length() * (c - b).length()
    })
}

/// Ear-clipping triangulation of a planar simple polygon with front normal `normal`.
fn ear_clip(v: &[Vec3], normal: Vec3) -> Vec<Vec<Vec3>> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    let mut out = Vec::new();
    let turn = |a: Vec3, b: Vec3, c: Vec3| (b - a).cross(c - b).dot(normal);
    let inside = |p: Vec3, a: Vec3, b: Vec3, c: Vec3| {
        turn(a, b, p) > 0.0 && turn(b, c, p) > 0.0 && turn(c, a, p) > 0.0
    };
    while idx.len() > 3 {
        let n = idx.len();
        let ear = (0..n).find(|&k| {
            let (a, b, c) = (v[idx[(k + n - 1) % n]], v[idx[k]], v[idx[(k + 1) % n]]);
            turn(a, b, c) > 0.0
                && idx
                    .iter()
                    .all(|&q| [a, b, c].contains(&v[q]) || !inside(v[q], a, b, c))
        });
        match ear {
            Some(k) => {
                out.push(vec![
                    v[idx[(k + n - 1) % n]],
                    v[idx[k]],
                    v[idx[(k + 1) % n]],
                ]);
                idx.remove(k);
            }
            None => return fan(v), // self-intersecting: fall back to a fan
        }
    }
    out.push(idx.iter().map(|&k| v[k]).collect());
    out
}

/// A planar quadrilateral whose opposite edges cross (a bow-tie) as the two triangles either
/// side of the crossing, both facing the way the lobe at its first corner does (the lobes of
/// a bow-tie wind opposite ways; Newell's formula, which sums them, gives it zero area).
fn bow_tie(v: &[Vec3]) -> Option<Vec<Vec<Vec3>>> {
    let [a, b, c, d] = v else {
        return None;
    };
    let p: Vec<glam::DVec3> = [a, b, c, d].iter().map(|x| x.as_dvec3()).collect();
    // The plane's normal: the largest of the corner triangles' normals.
    let normal = (0..4)
        .map(|k| (p[(k + 1) % 4] - p[k]).cross(p[(k + 2) % 4] - p[k]))
        .max_by(|x, y| x.length_squared().total_cmp(&y.length_squared()))?;
    let n = normal.try_normalize()?;
    let size = diameter(v);
    if p.iter()
        .any(|x| (*x - p[0]).dot(n).abs() > FLAT_TOLERANCE * size)
    {
        return None;
    }
    // Where segment (p0, p1) properly crosses (q0, q1) in the plane, if it does.
    let cross = |p0: glam::DVec3, p1: glam::DVec3, q0: glam::DVec3, q1: glam::DVec3| {
        let side = |o: glam::DVec3, e: glam::DVec3, x: glam::DVec3| (e - o).cross(x - o).dot(n);
        let (s0, s1) = (side(p0, p1, q0), side(p0, p1, q1));
        let (t0, t1) = (side(q0, q1, p0), side(q0, q1, p1));
        let eps = 1e-9 * size * size;
        let proper =
            s0 * s1 < 0.0 && t0 * t1 < 0.0 && [s0, s1, t0, t1].iter().all(|x| x.abs() > eps);
        proper.then(|| p0 + (p1 - p0) * (t0 / (t0 - t1)))
    };
    let lobes = if let Some(x) = cross(p[0], p[1], p[2], p[3]) {
        // p0 → x → p3 and x → p1 → p2.
        [vec![p[0], x, p[3]], vec![x, p[1], p[2]]]
    } else if let Some(x) = cross(p[1], p[2], p[3], p[0]) {
        // p0 → p1 → x and x → p2 → p3.
        [vec![p[0], p[1], x], vec![x, p[2], p[3]]]
    } else {
        return None;
    };
    let facing = |t: &[glam::DVec3]| (t[1] - t[0]).cross(t[2] - t[0]).dot(n);
    let front = facing(&lobes[0]).signum();
    let out = lobes
        .into_iter()
        .map(|mut t| {
            if facing(&t).signum() != front {
                t.swap(1, 2);
            }
            t.into_iter().map(|x| x.as_vec3()).collect::<Vec<Vec3>>()
        })
        .filter(|t| polygon_frame(t).is_some())
        .collect();
    Some(out)
}
