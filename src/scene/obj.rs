//! Reads Wavefront OBJ + MTL into a [`Scene`]: validation, materials, faces to patches.
//!
//! `tobj` does the parsing. Before it runs, a line scan of the OBJ and each MTL checks what
//! `tobj` would report without a location (vertex coordinates, face indices, colour lines), so
//! every error names the file and line. Materials map `Kd` to reflectance ρ (each channel in
//! [0, 1)) and `Ke` to emitted radiance.

use std::cell::RefCell;
use std::fs;
use std::io::BufReader;
use std::path::Path;

use glam::Vec3;

use super::error::{SceneError, Warning};
use super::patch::{polygon_frame, Patch};
use super::subdivide::{patch_count, subdivide};
use super::Scene;

/// How faces become patches.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Split faces until no patch edge is longer than this (scene units); `None` keeps every
    /// face whole.
    pub patch_size: Option<f32>,
}

/// Most patches a load may make (about 8·10¹² form factor pairs): a guard against a typo in
/// `--patch-size`.
const MAX_PATCHES: u64 = 4_000_000;

/// Most corners a face may have: ear clipping a concave face is quadratic to cubic in its
/// corners, and the contour integrals of a pair cost the product of their corner counts.
const MAX_FACE_CORNERS: usize = 4096;

/// Smallest and largest bounding-box diagonal a scene may have. Corners are `f32` and the
/// samplers form squared distances and areas in `f32`: beyond about 10⁻¹³ and 10¹⁸ these
/// underflow or overflow and form factors come out 0 (measured on `parallel-squares` scaled
/// by powers of ten); the bounds leave three to four orders of magnitude to spare.
const MIN_EXTENT: f64 = 1e-9;
const MAX_EXTENT: f64 = 1e15;

/// Grey reflectance for faces without a material or materials without `Kd`.
const DEFAULT_REFLECTANCE: [f32; 3] = [0.5; 3];

/// A material after validation.
#[derive(Clone, Debug)]
struct Surface {
    reflectance: [f32; 3],
    emission: [f32; 3],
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
    scan_obj(path, &text)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mtl_error = RefCell::new(None);
    let loaded = tobj::load_obj_buf(
        &mut BufReader::new(text.as_bytes()),
        &tobj::LoadOptions {
            triangulate: false,
            single_index: false,
            ignore_points: true,
            ignore_lines: true,
        },
        |mtl| load_mtl(&dir.join(mtl), &mtl_error),
    );
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let (models, materials) = loaded.map_err(|e| SceneError::Parse {
        path: path.into(),
        message: e.to_string(),
    })?;
    let materials = materials.map_err(|e| SceneError::Parse {
        path: path.into(),
        message: format!("materials: {e}"),
    })?;
    let mut warnings = Vec::new();
    let surfaces = validate_materials(path, &materials, &mut warnings)?;
    build_scene(path, &models, &surfaces, options, warnings)
}

/// Reads a scene file as UTF-8; invalid bytes are an error naming the line they are on.
fn read_text(path: &Path) -> Result<String, SceneError> {
    let bytes = fs::read(path).map_err(|source| SceneError::Io {
        path: path.into(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + valid.iter().filter(|&&b| b == b'\n').count();
        syntax(
            path,
            line,
            "invalid UTF-8 (OBJ and MTL files are text)".into(),
        )
    })
}

/// Loads the MTL file(s) of one `mtllib` line for `tobj`, after a line scan; errors are kept
/// in `slot` with the path. `tobj` hands over the rest of the line as one name; when no file
/// has that name, it is read as the whitespace-separated list of libraries the OBJ format
/// allows (`mtllib a.mtl b.mtl`), loaded as one.
fn load_mtl(path: &Path, slot: &RefCell<Option<SceneError>>) -> tobj::MTLLoadResult {
    let fail = |e: SceneError| {
        slot.borrow_mut().get_or_insert(e);
        Err(tobj::LoadError::OpenFileFailed)
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let name = path.strip_prefix(dir).unwrap_or(path).to_string_lossy();
    let files: Vec<std::path::PathBuf> = if path.is_file() || !name.contains(char::is_whitespace) {
        vec![path.to_path_buf()]
    } else {
        name.split_whitespace().map(|n| dir.join(n)).collect()
    };
    let mut all = String::new();
    for file in &files {
        let text = match read_text(file) {
            Ok(t) => t,
            Err(e) => return fail(e),
        };
        if let Err(e) = scan_mtl(file, &text) {
            return fail(e);
        }
        all.push_str(&text);
        all.push('\n');
    }
    tobj::load_mtl_buf(&mut BufReader::new(all.as_bytes()))
}

fn syntax(path: &Path, line: usize, message: String) -> SceneError {
    SceneError::Syntax {
        path: path.into(),
        line,
        message,
    }
}

/// Checks vertex lines (three finite numbers) and face lines (in-range indices, ≥ 3 corners).
fn scan_obj(path: &Path, text: &str) -> Result<(), SceneError> {
    let mut vertices = 0i64;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let mut words = raw.split_whitespace();
        match words.next() {
            Some("v") => {
                scan_vertex(path, line, words.collect())?;
                vertices += 1;
            }
            Some(key @ ("usemtl" | "mtllib")) if words.next().is_none() => {
                return Err(syntax(path, line, format!("{key} needs a name")));
            }
            Some("f") => {
                let corners: Vec<&str> = words.collect();
                if corners.len() > MAX_FACE_CORNERS {
                    return Err(syntax(
                        path,
                        line,
                        format!(
                            "face has {} corners (at most {MAX_FACE_CORNERS}): split it into smaller faces",
                            corners.len()
                        ),
                    ));
                }
                if corners.len() < 3 {
                    return Err(syntax(
                        path,
                        line,
                        "face needs at least three corners".into(),
                    ));
                }
                for c in corners {
                    let index = c.split('/').next().unwrap_or("");
                    let ok = index
                        .parse::<i64>()
                        .ok()
                        .filter(|&i| i != 0 && i <= vertices && i >= -vertices);
                    if ok.is_none() {
                        return Err(syntax(
                            path,
                            line,
                            format!(
                                "face corner '{c}' does not name one of the {vertices} vertices defined so far"
                            ),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Checks a `v` line: `x y z`, `x y z w` (homogeneous: the point is `(x, y, z)/w`) or
/// `x y z r g b`, every number finite, and so is the point after the division by `w`.
fn scan_vertex(path: &Path, line: usize, numbers: Vec<&str>) -> Result<(), SceneError> {
    if !matches!(numbers.len(), 3 | 4 | 6) {
        return Err(syntax(
            path,
            line,
            format!(
                "vertex has {} numbers: expected x y z, x y z w or x y z r g b",
                numbers.len()
            ),
        ));
    }
    let mut values = Vec::with_capacity(numbers.len());
    for c in &numbers {
        match c.parse::<f32>() {
            Ok(x) if x.is_finite() => values.push(x),
            Ok(_) => {
                return Err(syntax(
                    path,
                    line,
                    format!("vertex coordinate '{c}' is not finite"),
                ))
            }
            Err(_) => {
                return Err(syntax(
                    path,
                    line,
                    format!("vertex coordinate '{c}' is not a number"),
                ))
            }
        }
    }
    if let [x, y, z, w] = values[..] {
        if w == 0.0 || [x, y, z].iter().any(|c| !(c / w).is_finite()) {
            return Err(syntax(
                path,
                line,
                format!(
                    "vertex weight w = {} makes the point (x, y, z)/w infinite",
                    numbers[3]
                ),
            ));
        }
    }
    Ok(())
}

/// Checks that colour lines of an MTL file hold three numbers and materials have names.
fn scan_mtl(path: &Path, text: &str) -> Result<(), SceneError> {
    for (k, raw) in text.lines().enumerate() {
        let mut words = raw.split_whitespace();
        let key = words.next();
        if key == Some("newmtl") && words.clone().next().is_none() {
            return Err(syntax(path, k + 1, "newmtl needs a material name".into()));
        }
        if let Some(key @ ("Kd" | "Ke" | "Ka" | "Ks")) = key {
            let values: Vec<&str> = words.collect();
            let bad = values.len() < 3 || values[..3].iter().any(|v| v.parse::<f32>().is_err());
            if bad {
                return Err(syntax(
                    path,
                    k + 1,
                    format!("{key} needs three numbers, got '{}'", values.join(" ")),
                ));
            }
            // Named as written: the material check sees only the f32 that tobj rounded to.
            for v in &values[..3] {
                let wide = v.parse::<f64>().unwrap_or(f64::NAN);
                let narrow = wide as f32;
                if wide.is_finite() && narrow.is_infinite() {
                    return Err(syntax(
                        path,
                        k + 1,
                        format!(
                            "{key} component {v} is beyond single precision (at most {:e})",
                            f32::MAX
                        ),
                    ));
                }
                if key == "Kd" && (0.0..1.0).contains(&wide) && narrow >= 1.0 {
                    return Err(syntax(
                        path,
                        k + 1,
                        format!("Kd component {v} rounds to 1 in single precision, and a surface cannot reflect all it receives: use at most {}", 1f32.next_down()),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Maps `Kd` to ρ and `Ke` to emitted radiance, rejecting values no physical surface has.
fn validate_materials(
    path: &Path,
    materials: &[tobj::Material],
    warnings: &mut Vec<Warning>,
) -> Result<Vec<Surface>, SceneError> {
    let fail = |m: &tobj::Material, message: String| SceneError::Material {
        path: path.into(),
        material: m.name.clone(),
        message,
    };
    materials
        .iter()
        .map(|m| {
            let reflectance = match m.diffuse {
                Some(kd) => {
                    if let Some(c) = kd.iter().find(|c| !(**c >= 0.0 && **c < 1.0)) {
                        return Err(fail(
                            m,
                            format!("Kd component {c} is outside [0, 1): a surface cannot reflect more than it receives"),
                        ));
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
            let emission = m.emissive.unwrap_or([0.0; 3]);
            if let Some(c) = emission.iter().find(|c| !(c.is_finite() && **c >= 0.0)) {
                return Err(fail(
                    m,
                    format!("Ke component {c} must be finite and non-negative"),
                ));
            }
            Ok(Surface {
                reflectance,
                emission,
            })
        })
        .collect()
}

/// One face's corners, after duplicate consecutive corners are dropped.
fn face_corners(mesh: &tobj::Mesh, start: usize, arity: usize) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::with_capacity(arity);
    for &idx in &mesh.indices[start..start + arity] {
        let k = 3 * idx as usize;
        let v = Vec3::new(
            mesh.positions[k],
            mesh.positions[k + 1],
            mesh.positions[k + 2],
        );
        if out.last() != Some(&v) {
            out.push(v);
        }
    }
    if out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// A face's planar convex polygon: its object, its face index and its surface.
type Polygon<'s> = (u32, u32, Vec<Vec3>, &'s Surface);

/// The scene of the loaded `models`: their faces as polygons, checked against the patch limit,
/// split into patches, then the scene's extent and emitters checked.
fn build_scene(
    path: &Path,
    models: &[tobj::Model],
    surfaces: &[Surface],
    options: &LoadOptions,
    mut warnings: Vec<Warning>,
) -> Result<Scene, SceneError> {
    let grey = Surface {
        reflectance: DEFAULT_REFLECTANCE,
        emission: [0.0; 3],
    };
    let (objects, polygons) = polygons(models, surfaces, &grey, &mut warnings);
    if polygons.is_empty() {
        return Err(SceneError::Empty { path: path.into() });
    }
    if let Some(size) = options.patch_size {
        check_patch_count(path, &polygons, size)?;
    }
    let patches = into_patches(polygons, options.patch_size);
    let mut scene = Scene {
        name: path.display().to_string(),
        objects,
        patches,
        warnings,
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

/// The objects' names and their faces as planar convex polygons, with `grey` for faces
/// without a material (warned about, as every face that had to be fixed).
fn polygons<'s>(
    models: &[tobj::Model],
    surfaces: &'s [Surface],
    grey: &'s Surface,
    warnings: &mut Vec<Warning>,
) -> (Vec<String>, Vec<Polygon<'s>>) {
    let mut objects = Vec::with_capacity(models.len());
    let mut polygons: Vec<Polygon<'s>> = Vec::new();
    for (object, model) in models.iter().enumerate() {
        let name = if model.name.is_empty() {
            format!("object{object}")
        } else {
            model.name.clone()
        };
        let mesh = &model.mesh;
        let surface = match mesh.material_id.and_then(|m| surfaces.get(m)) {
            Some(s) => s,
            None => grey,
        };
        let arities: Vec<usize> = if mesh.face_arities.is_empty() {
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.iter().map(|&a| a as usize).collect()
        };
        if mesh.material_id.is_none() && !arities.is_empty() {
            warnings.push(Warning::NoMaterial {
                object: name.clone(),
                faces: arities.len(),
            });
        }
        let mut start = 0;
        for (face, &arity) in arities.iter().enumerate() {
            let corners = face_corners(mesh, start, arity);
            start += arity;
            for poly in split_face(corners, &name, face, warnings) {
                polygons.push((object as u32, face as u32, poly, surface));
            }
        }
        objects.push(name);
    }
    (objects, polygons)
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
    for (object, face, poly, s) in polygons {
        let pieces = match patch_size {
            Some(size) => subdivide(&poly, size),
            None => vec![poly],
        };
        for piece in pieces {
            let id = patches.len() as u32;
            if let Some(p) = Patch::new(id, object, face, piece, s.reflectance, s.emission) {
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
