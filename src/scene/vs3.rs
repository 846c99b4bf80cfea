//! Reads View3D's `.vs3` input (its F = 3 format) into a [`Scene`], keeping what View3D's
//! output needs: surface names, emissivities, subsurfaces, combinations and the control line.
//!
//! The format, as View3D's manual gives it: a `T` title line, a `C` control line of
//! `name=value` pairs, `F 3`, then `V n x y z` vertices and `S n v1 v2 v3 v4 base cmb emit name`
//! surfaces (`v4 = 0` for a triangle; corners counter-clockwise seen from the front; convex).
//! `O` lines are surfaces that only obstruct. `!` or `/` starts a comment, also after data;
//! `End of data` (any line starting with `E`, `e` or `*`) stops reading, and is required: a
//! file without it was cut short (surfaces may be missing) and is refused, as is one with no
//! `S` surface (nothing to compute).
//!
//! Each input surface becomes one scene object (object `k` is surface `k + 1`, named after it).
//! A surface that is the `base` of subsurfaces loses their area: its patches are its polygon
//! minus theirs, split into convex pieces. Emissivity ε gives a grey reflectance `1 − ε`;
//! obstructions are black. Nothing in a `.vs3` emits light.

use std::fs;
use std::path::Path;

use glam::{DVec3, Vec3};

use super::error::{SceneError, Warning};
use super::patch::{polygon_frame, Patch};
use super::split::MAX_PATCHES;
use super::subdivide::{patch_count, subdivide};
use super::{LoadOptions, Scene};

/// What a surface does in View3D.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceKind {
    /// `S`: radiates and receives; a row and column of the output.
    Radiating,
    /// `O`: blocks views between the others; no row or column.
    Obstruction,
}

/// One `S` or `O` line.
#[derive(Clone, Debug)]
pub struct Vs3Surface {
    /// Line in the file, for messages.
    pub line: usize,
    pub name: String,
    pub kind: SurfaceKind,
    /// 0-based index of the base surface, if this is a subsurface.
    pub base: Option<usize>,
    /// 0-based index of the surface this one is combined with at output.
    pub combine: Option<usize>,
    /// Emissivity ε in [0.01, 0.99].
    pub emissivity: f64,
    /// Corners as given (3 or 4).
    pub vertices: Vec<Vec3>,
}

/// The control line: the settings the engine honours and the integration settings it reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Control {
    /// `encl=1`: the surfaces form an enclosure (condition the matrix).
    pub enclosure: bool,
    /// `emit=1`: report Hottel's exchange factors instead of view factors.
    pub emit: bool,
    /// `row=n`: report only row `n` (1-based input surface number; 0 = all).
    pub row: usize,
    /// `col=n`: report only column `n` (0 = all).
    pub col: usize,
    /// The other settings as written (`eps`, `maxU`, `maxO`, `minO`, `out`, `list`, …): they
    /// steer View3D's own integration and output and have no meaning here.
    pub ignored: Vec<(String, String)>,
}

/// A `.vs3` case: what View3D's output needs besides the scene.
#[derive(Clone, Debug)]
pub struct Vs3Case {
    pub title: String,
    pub control: Control,
    /// Every `S` and `O` line in file order (surface number `k + 1` is index `k`); object
    /// `k` of the scene is surface `k`.
    pub surfaces: Vec<Vs3Surface>,
}

/// True if `path` ends in `.vs3` (any case).
pub fn is_vs3(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("vs3"))
}

/// Loads a `.vs3` file as a scene (see [`read`] for the rest of the case).
pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
    read(path, options).map(|c| c.1)
}

/// Reads a `.vs3` file's title, control line and surfaces, checking every line.
pub fn read_case(path: &Path) -> Result<Vs3Case, SceneError> {
    let text = fs::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.into(),
        source,
    })?;
    parse(path, &text)
}

/// Reads a `.vs3` file: parses, checks every line and builds the scene.
pub fn read(path: &Path, options: &LoadOptions) -> Result<(Vs3Case, Scene), SceneError> {
    if let Some(size) = options.patch_size {
        if !(size.is_finite() && size > 0.0) {
            return Err(SceneError::PatchSize {
                path: path.into(),
                value: size,
            });
        }
    }
    let case = read_case(path)?;
    let scene = build_scene(path, &case.surfaces, options)?;
    Ok((case, scene))
}

fn syntax(path: &Path, line: usize, message: impl Into<String>) -> SceneError {
    SceneError::Syntax {
        path: path.into(),
        line,
        message: message.into(),
    }
}

/// Relative tolerance for planarity and containment, against a surface's size.
const TOLERANCE: f64 = 1e-4;

fn parse(path: &Path, text: &str) -> Result<Vs3Case, SceneError> {
    let mut title = String::new();
    let mut control = Control::default();
    let mut format_seen = false;
    let mut vertices: Vec<Vec3> = Vec::new();
    let mut surfaces: Vec<Vs3Surface> = Vec::new();
    let mut control_line = 0;
    let mut ended = false;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let trimmed = raw.trim_start();
        if let Some(t) = trimmed.strip_prefix(['T', 't']) {
            title = t.trim().to_string();
            continue;
        }
        let data = trimmed.split(['!', '/']).next().unwrap_or("");
        let mut chars = data.chars();
        let Some(key) = chars.next() else { continue };
        let rest = chars.as_str();
        let fail = |m: String| syntax(path, line, m);
        match key {
            'C' | 'c' => {
                parse_control(rest, &mut control).map_err(fail)?;
                control_line = line;
            }
            'F' | 'f' => {
                match rest.trim() {
                    "3" => {}
                    "3a" | "3A" => return Err(fail("format F=3a (BLAST surface format) is not supported: describe the surfaces by vertices (F 3)".into())),
                    "2" => return Err(fail("format F=2 is 2-D geometry (View2D), not supported: only F 3 is read".into())),
                    other => return Err(fail(format!("format F={other} is not supported: only F 3 is read"))),
                }
                format_seen = true;
            }
            'V' | 'v' => {
                if !format_seen {
                    return Err(fail("vertex before the format line 'F 3'".into()));
                }
                vertices.push(parse_vertex(rest, vertices.len()).map_err(fail)?);
            }
            'S' | 's' | 'O' | 'o' => {
                if !format_seen {
                    return Err(fail("surface before the format line 'F 3'".into()));
                }
                let kind = match key {
                    'S' | 's' => SurfaceKind::Radiating,
                    _ => SurfaceKind::Obstruction,
                };
                let s = parse_surface(rest, line, kind, &vertices, &surfaces).map_err(fail)?;
                surfaces.push(s);
            }
            'M' | 'm' | 'N' | 'n' => {
                return Err(fail(format!(
                    "'{key}' (masking or null surface) is not supported: only S and O surfaces are read"
                )))
            }
            'E' | 'e' | '*' => {
                ended = true;
                break;
            }
            other => return Err(fail(format!("unknown line type '{other}'"))),
        }
    }
    if !format_seen {
        return Err(syntax(
            path,
            text.lines().count().max(1),
            "no format line 'F 3'",
        ));
    }
    let last = text.lines().count().max(1);
    if !ended {
        return Err(syntax(
            path,
            last,
            format!(
                "the file ends without its 'End of data' line: it may be cut short ({} surfaces read); add the line if the file is complete",
                surfaces.len()
            ),
        ));
    }
    if !surfaces.iter().any(|s| s.kind == SurfaceKind::Radiating) {
        return Err(syntax(
            path,
            last,
            format!(
                "no radiating surface (S line), only {} obstruction(s) (O lines): no view factors to compute",
                surfaces.len()
            ),
        ));
    }
    if let Some(s) = surfaces.iter().find(|s| {
        s.combine
            .is_some_and(|c| surfaces[c].kind != s.kind || s.base.is_some())
    }) {
        return Err(syntax(
            path,
            s.line,
            "a surface may be combined only with a surface of its own kind, and not if it is a subsurface",
        ));
    }
    let count = surfaces.len();
    for (what, n) in [("row", control.row), ("col", control.col)] {
        if n > count {
            return Err(syntax(
                path,
                control_line,
                format!("control {what}={n}, but there are only {count} surfaces"),
            ));
        }
    }
    Ok(Vs3Case {
        title,
        control,
        surfaces,
    })
}

fn parse_control(rest: &str, c: &mut Control) -> Result<(), String> {
    for pair in rest.split_whitespace() {
        let Some((name, value)) = pair.split_once('=') else {
            return Err(format!("control '{pair}' is not name=value"));
        };
        let flag = |v: &str| match v {
            "0" => Ok(false),
            "1" => Ok(true),
            _ => Err(format!("control {name}={v}: expected 0 or 1")),
        };
        let index = |v: &str| {
            v.parse::<usize>()
                .map_err(|_| format!("control {name}={v}: expected a surface number (0 = all)"))
        };
        match name.to_ascii_lowercase().as_str() {
            "encl" => c.enclosure = flag(value)?,
            "emit" => c.emit = flag(value)?,
            "row" => c.row = index(value)?,
            "col" => c.col = index(value)?,
            "eps" | "maxu" | "maxo" | "mino" | "out" | "list" | "prjreverse" | "maxd" => {
                if value.parse::<f64>().is_err() {
                    return Err(format!("control {name}={value}: expected a number"));
                }
                c.ignored.push((name.to_string(), value.to_string()));
            }
            _ => return Err(format!("unknown control '{name}'")),
        }
    }
    Ok(())
}

fn parse_vertex(rest: &str, defined: usize) -> Result<Vec3, String> {
    let w: Vec<&str> = rest.split_whitespace().collect();
    if w.len() < 4 {
        return Err("vertex needs a number and three coordinates: V n x y z".into());
    }
    let expected = defined + 1;
    if w[0].parse::<usize>().ok() != Some(expected) {
        return Err(format!(
            "vertex number '{}': vertices must be numbered in order, expected {expected}",
            w[0]
        ));
    }
    let mut xyz = [0.0f32; 3];
    for (c, s) in xyz.iter_mut().zip(&w[1..4]) {
        *c = match s.parse::<f32>() {
            Ok(x) if x.is_finite() => x,
            _ => return Err(format!("vertex coordinate '{s}' is not a finite number")),
        };
    }
    Ok(Vec3::from(xyz))
}

fn parse_surface(
    rest: &str,
    line: usize,
    kind: SurfaceKind,
    vertices: &[Vec3],
    earlier: &[Vs3Surface],
) -> Result<Vs3Surface, String> {
    let w: Vec<&str> = rest.split_whitespace().collect();
    if w.len() < 9 {
        return Err("surface needs: n v1 v2 v3 v4 base cmb emit name".into());
    }
    let expected = earlier.len() + 1;
    if w[0].parse::<usize>().ok() != Some(expected) {
        return Err(format!(
            "surface number '{}': surfaces must be numbered in order, expected {expected}",
            w[0]
        ));
    }
    let mut corners = Vec::with_capacity(4);
    for (k, s) in w[1..5].iter().enumerate() {
        match s.parse::<usize>() {
            Ok(0) if k == 3 => {}
            Ok(v) if v >= 1 && v <= vertices.len() => corners.push(vertices[v - 1]),
            _ => {
                return Err(format!(
                    "vertex '{s}' is not one of the {} vertices defined so far{}",
                    vertices.len(),
                    if k == 3 { " (0 for a triangle)" } else { "" }
                ))
            }
        }
    }
    let reference = |s: &str, what: &str| -> Result<Option<usize>, String> {
        match s.parse::<usize>() {
            Ok(0) => Ok(None),
            Ok(n) if n < expected => Ok(Some(n - 1)),
            _ => Err(format!(
                "{what} '{s}' must be 0 or the number of an earlier surface"
            )),
        }
    };
    let base = reference(w[5], "base")?;
    let combine = reference(w[6], "cmb")?;
    if let Some(c) = combine {
        if earlier[c].combine.is_some() {
            return Err(format!(
                "cmb {}: surface {} is itself combined; combine every part with the lowest-numbered one",
                c + 1,
                c + 1
            ));
        }
    }
    let emissivity = match w[7].parse::<f64>() {
        Ok(e) if (0.01..=0.99).contains(&e) => e,
        _ => {
            return Err(format!(
                "emissivity '{}' must be a number in [0.01, 0.99]",
                w[7]
            ))
        }
    };
    check_polygon(&corners)?;
    if let Some(b) = base {
        check_subsurface(&corners, &earlier[b].vertices)
            .map_err(|m| format!("subsurface of surface {}: {m}", b + 1))?;
    }
    Ok(Vs3Surface {
        line,
        name: w[8].to_string(),
        kind,
        base,
        combine,
        emissivity,
        vertices: corners,
    })
}

fn dvec(v: &[Vec3]) -> Vec<DVec3> {
    v.iter().map(|p| p.as_dvec3()).collect()
}

fn size(v: &[DVec3]) -> f64 {
    let mut d = 0.0f64;
    for a in v {
        for b in v {
            d = d.max(a.distance(*b));
        }
    }
    d
}

/// A usable View3D polygon: nonzero area, planar, convex (corners turn one way).
fn check_polygon(corners: &[Vec3]) -> Result<(), String> {
    let Some((area, normal, centroid)) = polygon_frame(corners) else {
        return Err("surface has zero area".into());
    };
    let p = dvec(corners);
    let d = size(&p);
    if area <= (TOLERANCE * d).powi(2) {
        return Err("surface has zero area".into());
    }
    let (n, c) = (normal.as_dvec3(), centroid.as_dvec3());
    if p.iter().any(|v| (*v - c).dot(n).abs() > TOLERANCE * d) {
        return Err("quadrilateral is not planar".into());
    }
    let k = p.len();
    for i in 0..k {
        let turn = (p[(i + 1) % k] - p[i]).cross(p[(i + 2) % k] - p[(i + 1) % k]);
        if turn.dot(n) < -TOLERANCE * d * d {
            return Err("quadrilateral is not convex (View3D needs convex polygons)".into());
        }
    }
    Ok(())
}

/// A subsurface lies in its base's plane, faces the same way and lies inside it.
fn check_subsurface(sub: &[Vec3], base: &[Vec3]) -> Result<(), String> {
    let (Some((_, ns, _)), Some((_, nb, cb))) = (polygon_frame(sub), polygon_frame(base)) else {
        return Err("degenerate polygon".into());
    };
    let (ns, nb, cb) = (ns.as_dvec3(), nb.as_dvec3(), cb.as_dvec3());
    let b = dvec(base);
    let d = size(&b);
    if ns.dot(nb) < 1.0 - 1e-6 {
        return Err("it does not face the same way as its base".into());
    }
    let s = dvec(sub);
    if s.iter().any(|v| (*v - cb).dot(nb).abs() > TOLERANCE * d) {
        return Err("it does not lie in its base's plane".into());
    }
    let k = b.len();
    let inside = |v: DVec3| {
        (0..k).all(|i| (b[(i + 1) % k] - b[i]).cross(v - b[i]).dot(nb) >= -TOLERANCE * d * d)
    };
    if !s.iter().all(|v| inside(*v)) {
        return Err("it does not lie inside its base".into());
    }
    Ok(())
}

/// The part of convex `poly` on the inner side of the directed edge `a → b` (plane normal `n`)
/// or, with `outer`, on its outer side.
fn clip(poly: &[DVec3], a: DVec3, b: DVec3, n: DVec3, outer: bool) -> Vec<DVec3> {
    let side = |p: DVec3| {
        let s = (b - a).cross(p - a).dot(n);
        if outer {
            -s
        } else {
            s
        }
    };
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            out.push(p);
        }
        if (sp > 0.0 && sq < 0.0) || (sp < 0.0 && sq > 0.0) {
            out.push(p + (q - p) * (sp / (sp - sq)));
        }
    }
    out
}

/// Convex `poly` minus convex `hole` (both in one plane, normal `n`) as disjoint convex
/// pieces: piece `k` lies outside hole edge `k` and inside hole edges `0..k`.
pub fn subtract(poly: &[DVec3], hole: &[DVec3], n: DVec3) -> Vec<Vec<DVec3>> {
    let mut pieces = Vec::new();
    let mut rest = poly.to_vec();
    for k in 0..hole.len() {
        let (a, b) = (hole[k], hole[(k + 1) % hole.len()]);
        let outside = clip(&rest, a, b, n, true);
        if outside.len() >= 3 {
            pieces.push(outside);
        }
        rest = clip(&rest, a, b, n, false);
        if rest.len() < 3 {
            break;
        }
    }
    pieces
}

/// Surface `s`'s own polygons: its corners minus every direct subsurface (`children`).
fn net_polygons(surfaces: &[Vs3Surface], s: usize, children: &[usize]) -> Vec<Vec<Vec3>> {
    let own = &surfaces[s];
    let Some((_, normal, _)) = polygon_frame(&own.vertices) else {
        return Vec::new();
    };
    let n = normal.as_dvec3();
    let scale = size(&dvec(&own.vertices));
    let mut pieces = vec![dvec(&own.vertices)];
    for &sub in children {
        let hole = dvec(&surfaces[sub].vertices);
        pieces = pieces.iter().flat_map(|p| subtract(p, &hole, n)).collect();
    }
    pieces
        .into_iter()
        .map(|p| p.iter().map(|v| v.as_vec3()).collect::<Vec<Vec3>>())
        .filter(|p| polygon_frame(p).is_some_and(|(a, _, _)| a > (1e-9 * scale).powi(2)))
        .collect()
}

fn build_scene(
    path: &Path,
    surfaces: &[Vs3Surface],
    options: &LoadOptions,
) -> Result<Scene, SceneError> {
    let mut children = vec![Vec::new(); surfaces.len()];
    for (k, s) in surfaces.iter().enumerate() {
        if let Some(b) = s.base {
            children[b].push(k);
        }
    }
    let nets: Vec<Vec<Vec<Vec3>>> = (0..surfaces.len())
        .map(|k| net_polygons(surfaces, k, &children[k]))
        .collect();
    if let Some(size) = options.patch_size {
        // Checked: a tiny size makes counts beyond u64 (reported as "more than" the limit).
        let count = nets
            .iter()
            .flatten()
            .try_fold(0u64, |sum, p| sum.checked_add(patch_count(p, size)?))
            .filter(|&c| c <= MAX_PATCHES);
        if count.is_none() {
            return Err(SceneError::TooManyPatches {
                path: path.into(),
                size,
                limit: MAX_PATCHES,
            });
        }
    }
    let mut patches = Vec::new();
    let mut warnings = Vec::new();
    for ((k, s), polygons) in surfaces.iter().enumerate().zip(nets) {
        let rho = match s.kind {
            SurfaceKind::Radiating => (1.0 - s.emissivity) as f32,
            SurfaceKind::Obstruction => 0.0,
        };
        if polygons.is_empty() {
            warnings.push(Warning::ZeroAreaFace {
                object: s.name.clone(),
                face: 0,
            });
        }
        for (face, poly) in polygons.into_iter().enumerate() {
            let pieces = match options.patch_size {
                Some(size) => subdivide(&poly, size),
                None => vec![poly],
            };
            for piece in pieces {
                let id = patches.len() as u32;
                if let Some(p) = Patch::new(id, k as u32, face as u32, piece, [rho; 3], [0.0; 3]) {
                    patches.push(p);
                }
            }
        }
    }
    if patches.is_empty() {
        return Err(SceneError::Empty { path: path.into() });
    }
    Ok(Scene {
        name: path.display().to_string(),
        objects: surfaces.iter().map(|s| s.name.clone()).collect(),
        patches,
        warnings,
        origin: DVec3::ZERO,
        gltf: None,
        textured: false,
    })
}
