//! The OBJ and MTL text formats as they are found in the wild, read line by line so that
//! every error names its file and line.
//!
//! Whitespace is any run of spaces and tabs (lines may end in CRLF), `#` starts a comment
//! anywhere on a line, indices may be negative (relative to the vertices defined so far), and
//! vertex colours (`v x y z r g b`) may be on some lines and not others: they are ignored,
//! like normals, whose indices are still checked. Texture coordinates (`vt u v`) are kept for
//! `map_Kd`, with `v` flipped to point down the image's rows as glTF's does. Objects follow the
//! grouping `tobj` made before this reader replaced it (a new object at each `o`/`g` line and
//! each change of material within one), so patch numbering is unchanged for existing scenes.
//!
//! Positions are kept twice: as `f32` exactly as an `f32` parser reads them (the scene's
//! coordinates when it is near the origin) and as `f64` (re-centred before rounding to `f32`
//! when it is far from the origin, see [`super::obj`]).

use std::path::{Path, PathBuf};

use glam::{DVec2, DVec3, Vec3};

use super::error::SceneError;

/// Most corners a face may have: ear clipping a concave face is quadratic to cubic in its
/// corners, and the contour integrals of a pair cost the product of their corner counts.
const MAX_FACE_CORNERS: usize = 4096;

/// One `v` line.
#[derive(Clone, Copy, Debug)]
pub(super) struct Vertex {
    /// As an `f32` reader gives it (`x/w` in `f32`).
    pub single: Vec3,
    /// As an `f64` reader gives it (`x/w` in `f64`).
    pub double: DVec3,
}

/// One `f` line: its line number and its corners (0-based vertex indices).
#[derive(Clone, Debug)]
pub(super) struct Face {
    pub line: usize,
    pub corners: Vec<usize>,
    /// Texture coordinates of the corners, if every corner has one (`v/vt`).
    pub uvs: Option<Vec<DVec2>>,
}

/// A run of faces with one object name and one material name.
#[derive(Clone, Debug, Default)]
pub(super) struct Group {
    pub name: String,
    /// The `usemtl` name in force, with the line that set it.
    pub material: Option<(String, usize)>,
    pub faces: Vec<Face>,
}

/// An OBJ file's content.
#[derive(Clone, Debug, Default)]
pub(super) struct ObjText {
    pub vertices: Vec<Vertex>,
    /// `vt` lines as `(u, 1 − v)`: `v` down the image rows.
    pub texcoords: Vec<DVec2>,
    pub groups: Vec<Group>,
    /// `mtllib` names with their line, in file order (several per line allowed).
    pub libraries: Vec<(String, usize)>,
}

/// One `newmtl` block of an MTL file.
#[derive(Clone, Debug)]
pub(super) struct MtlEntry {
    pub name: String,
    pub line: usize,
    pub diffuse: Option<[f32; 3]>,
    pub emission: Option<[f32; 3]>,
    /// `map_Kd`: the texture's file name as written and the `-o`/`-s` transform of its
    /// coordinates (other options are skipped).
    pub diffuse_map: Option<DiffuseMap>,
}

/// An MTL `map_Kd` statement.
#[derive(Clone, Debug)]
pub(super) struct DiffuseMap {
    pub file: String,
    pub line: usize,
    /// `-o u v`, `-s u v` in OBJ's texture space (`v` up).
    pub offset: [f64; 2],
    pub scale: [f64; 2],
    /// `-clamp on`.
    pub clamp: bool,
}

fn syntax(path: &Path, line: usize, message: String) -> SceneError {
    SceneError::Syntax {
        path: path.into(),
        line,
        message,
    }
}

/// The line without its comment, and its first word and the rest (trimmed).
fn split_line(raw: &str) -> Option<(&str, &str)> {
    let data = raw.split('#').next().unwrap_or("").trim();
    if data.is_empty() {
        return None;
    }
    match data.split_once(char::is_whitespace) {
        Some((key, rest)) => Some((key, rest.trim())),
        None => Some((data, "")),
    }
}

/// Whitespace runs made single spaces: `a\t\tb` → `a b` (names as tools print them).
fn normalize_name(rest: &str) -> String {
    rest.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Parses an OBJ file's text.
pub(super) fn parse_obj(path: &Path, text: &str) -> Result<ObjText, SceneError> {
    let mut out = ObjText::default();
    let mut current = Group::default();
    let mut normals = 0usize;
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let Some((key, rest)) = split_line(raw) else {
            continue;
        };
        match key {
            "v" => out.vertices.push(parse_vertex(path, line, rest)?),
            "vt" => out.texcoords.push(parse_texcoord(path, line, rest)?),
            "vn" => normals += 1,
            "f" => {
                let counts = [out.vertices.len(), out.texcoords.len(), normals];
                let (corners, vts) = parse_face(path, line, rest, counts)?;
                let uvs = vts.map(|v| v.iter().map(|&k| out.texcoords[k]).collect());
                current.faces.push(Face { line, corners, uvs });
            }
            "o" | "g" => {
                let name = normalize_name(rest);
                let name = if name.is_empty() {
                    "unnamed_object".to_string()
                } else {
                    name
                };
                if !current.faces.is_empty() {
                    let material = current.material.clone();
                    out.groups.push(std::mem::take(&mut current));
                    current.material = material;
                }
                current.name = name;
            }
            "usemtl" => {
                if rest.is_empty() {
                    return Err(syntax(path, line, "usemtl needs a name".into()));
                }
                let name = normalize_name(rest);
                let same = current.material.as_ref().is_some_and(|m| m.0 == name);
                if !same {
                    if !current.faces.is_empty() {
                        let group = Group {
                            name: current.name.clone(),
                            material: None,
                            faces: Vec::new(),
                        };
                        out.groups.push(std::mem::replace(&mut current, group));
                    }
                    current.material = Some((name, line));
                }
            }
            "mtllib" => {
                if rest.is_empty() {
                    return Err(syntax(path, line, "mtllib needs a name".into()));
                }
                out.libraries.push((rest.to_string(), line));
            }
            _ => {}
        }
    }
    out.groups.push(current);
    Ok(out)
}

/// A `v` line: `x y z`, `x y z w` (the point is `(x, y, z)/w`) or `x y z r g b` (colour
/// ignored); every number finite, and so is the point after the division by `w`.
fn parse_vertex(path: &Path, line: usize, rest: &str) -> Result<Vertex, SceneError> {
    let numbers: Vec<&str> = rest.split_whitespace().collect();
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
    let mut single = [0f32; 4];
    let mut double = [0f64; 4];
    for (k, c) in numbers.iter().enumerate().take(4) {
        match (c.parse::<f32>(), c.parse::<f64>()) {
            (Ok(x), Ok(y)) if x.is_finite() && y.is_finite() => {
                single[k] = x;
                double[k] = y;
            }
            (Ok(_), Ok(_)) => {
                let what = match (k, numbers.len()) {
                    (0..=2, _) => "coordinate",
                    (_, 4) => "weight",
                    _ => "colour",
                };
                return Err(syntax(
                    path,
                    line,
                    format!("vertex {what} '{c}' is not finite"),
                ));
            }
            _ => {
                return Err(syntax(
                    path,
                    line,
                    format!("vertex coordinate '{c}' is not a number"),
                ))
            }
        }
    }
    for c in numbers.iter().skip(3) {
        if c.parse::<f64>().is_err() {
            return Err(syntax(
                path,
                line,
                format!("vertex value '{c}' is not a number"),
            ));
        }
    }
    let mut single_p = Vec3::new(single[0], single[1], single[2]);
    let mut double_p = DVec3::new(double[0], double[1], double[2]);
    if numbers.len() == 4 {
        let (w, wd) = (single[3], double[3]);
        single_p /= w;
        double_p /= wd;
        if w == 0.0 || !single_p.is_finite() || !double_p.is_finite() {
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
    Ok(Vertex {
        single: single_p,
        double: double_p,
    })
}

/// A `vt` line: `u [v [w]]`, kept as `(u, 1 − v)`.
fn parse_texcoord(path: &Path, line: usize, rest: &str) -> Result<DVec2, SceneError> {
    let mut uv = [0.0f64; 2];
    for (k, word) in rest.split_whitespace().enumerate() {
        let x = word.parse::<f64>().ok().filter(|x| x.is_finite());
        match (k, x) {
            (_, None) => {
                return Err(syntax(
                    path,
                    line,
                    format!("texture coordinate '{word}' is not a finite number"),
                ))
            }
            (0 | 1, Some(x)) => uv[k] = x,
            (_, Some(_)) => {}
        }
    }
    Ok(DVec2::new(uv[0], 1.0 - uv[1]))
}

/// The vertex indices of a face and its texture coordinate indices (if every corner has one).
type FaceIndices = (Vec<usize>, Option<Vec<usize>>);

/// An `f` line's corners `v`, `v/vt`, `v//vn` or `v/vt/vn`: every index in range of what is
/// defined so far (`counts` = vertices, texture coordinates, normals), negative ones counted
/// back from the last.
fn parse_face(
    path: &Path,
    line: usize,
    rest: &str,
    counts: [usize; 3],
) -> Result<FaceIndices, SceneError> {
    let corners: Vec<&str> = rest.split_whitespace().collect();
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
    let names = ["vertices", "texture coordinates", "normals"];
    let mut out = Vec::with_capacity(corners.len());
    let mut vts = Vec::with_capacity(corners.len());
    for c in corners {
        let parts: Vec<&str> = c.split('/').collect();
        if parts.len() > 3 {
            return Err(syntax(
                path,
                line,
                format!("face corner '{c}' is not v, v/vt, v//vn or v/vt/vn"),
            ));
        }
        for (slot, part) in parts.iter().enumerate() {
            if slot > 0 && part.is_empty() {
                continue;
            }
            let n = counts[slot] as i64;
            let index = part
                .parse::<i64>()
                .ok()
                .filter(|&i| i != 0 && i <= n && i >= -n)
                .map(|i| if i > 0 { i - 1 } else { n + i });
            match index {
                Some(i) if slot == 0 => out.push(i as usize),
                Some(i) if slot == 1 => vts.push(i as usize),
                Some(_) => {}
                None => {
                    return Err(syntax(
                        path,
                        line,
                        format!(
                            "face corner '{c}' does not name one of the {n} {} defined so far",
                            names[slot]
                        ),
                    ))
                }
            }
        }
    }
    let uvs = (vts.len() == out.len()).then_some(vts);
    Ok((out, uvs))
}

/// The library names of one `mtllib` line: the whole rest of the line if a file has that name
/// (names with spaces), else its whitespace-separated words (`mtllib a.mtl b.mtl`).
pub(super) fn library_files(dir: &Path, rest: &str) -> Vec<PathBuf> {
    let whole = dir.join(rest);
    if whole.is_file() || !rest.contains(char::is_whitespace) {
        vec![whole]
    } else {
        rest.split_whitespace().map(|n| dir.join(n)).collect()
    }
}

/// Parses an MTL file's text: `newmtl`, `Kd` and `Ke` (one number for grey or three); the
/// rest of the format (specular, textures, …) is not used by a diffuse radiosity solver.
pub(super) fn parse_mtl(path: &Path, text: &str) -> Result<Vec<MtlEntry>, SceneError> {
    let mut out: Vec<MtlEntry> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let Some((key, rest)) = split_line(raw) else {
            continue;
        };
        match key {
            "newmtl" => {
                if rest.is_empty() {
                    return Err(syntax(path, line, "newmtl needs a material name".into()));
                }
                out.push(MtlEntry {
                    name: normalize_name(rest),
                    line,
                    diffuse: None,
                    emission: None,
                    diffuse_map: None,
                });
            }
            "Kd" | "Ke" => {
                let values = parse_colour(path, line, key, rest)?;
                match out.last_mut() {
                    Some(m) if key == "Kd" => m.diffuse = Some(values),
                    Some(m) => m.emission = Some(values),
                    None => {
                        return Err(syntax(
                            path,
                            line,
                            format!("{key} before any newmtl: it belongs to no material"),
                        ))
                    }
                }
            }
            "Ka" | "Ks" => {
                parse_colour(path, line, key, rest)?;
            }
            "map_Kd" => {
                let map = parse_map(path, line, rest)?;
                match out.last_mut() {
                    Some(m) => m.diffuse_map = Some(map),
                    None => {
                        return Err(syntax(
                            path,
                            line,
                            "map_Kd before any newmtl: it belongs to no material".into(),
                        ))
                    }
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// `map_Kd [options] file`: `-o u [v [w]]` and `-s u [v [w]]` kept, `-clamp on|off` kept,
/// other options skipped with their arguments; the rest of the line is the file name.
fn parse_map(path: &Path, line: usize, rest: &str) -> Result<DiffuseMap, SceneError> {
    let mut map = DiffuseMap {
        file: String::new(),
        line,
        offset: [0.0; 2],
        scale: [1.0; 2],
        clamp: false,
    };
    let mut words = rest.split_whitespace().peekable();
    while let Some(&word) = words.peek() {
        let numbers = |words: &mut std::iter::Peekable<std::str::SplitWhitespace>, most: usize| {
            let mut got = Vec::new();
            while got.len() < most {
                match words.peek().and_then(|w| w.parse::<f64>().ok()) {
                    Some(x) if x.is_finite() => {
                        got.push(x);
                        words.next();
                    }
                    _ => break,
                }
            }
            got
        };
        match word {
            "-o" | "-s" | "-t" => {
                words.next();
                let got = numbers(&mut words, 3);
                let target = match word {
                    "-o" => &mut map.offset,
                    "-s" => &mut map.scale,
                    _ => continue,
                };
                for (k, x) in got.iter().take(2).enumerate() {
                    target[k] = *x;
                }
            }
            "-clamp" => {
                words.next();
                map.clamp = words.next() == Some("on");
            }
            "-mm" => {
                words.next();
                numbers(&mut words, 2);
            }
            "-blendu" | "-blendv" | "-cc" | "-bm" | "-boost" | "-texres" | "-imfchan" | "-type" => {
                words.next();
                words.next();
            }
            _ => break,
        }
    }
    map.file = words.collect::<Vec<_>>().join(" ");
    if map.file.is_empty() {
        return Err(syntax(path, line, "map_Kd needs a file name".into()));
    }
    Ok(map)
}

/// `r g b` or a single grey value `r`.
fn parse_colour(path: &Path, line: usize, key: &str, rest: &str) -> Result<[f32; 3], SceneError> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let bad = || {
        syntax(
            path,
            line,
            format!("{key} needs three numbers (or one for grey), got '{rest}'"),
        )
    };
    let numbers: Vec<f32> = match words.len() {
        1 | 3.. => words
            .iter()
            .take(3)
            .map(|w| single(path, line, key, w).ok_or_else(bad)?)
            .collect::<Result<_, _>>()?,
        _ => return Err(bad()),
    };
    Ok(match numbers[..] {
        [g] => [g; 3],
        [r, g, b] => [r, g, b],
        _ => return Err(bad()),
    })
}

/// One colour component as `f32`; `None` if it is not a number, an error quoting it as
/// written if it is finite but beyond single precision (later checks would see only `inf`).
fn single(path: &Path, line: usize, key: &str, word: &str) -> Option<Result<f32, SceneError>> {
    let wide = word.parse::<f64>().ok()?;
    let narrow = word.parse::<f32>().ok()?;
    if wide.is_finite() && narrow.is_infinite() {
        return Some(Err(syntax(
            path,
            line,
            format!(
                "{key} component {word} is beyond single precision (at most {:e})",
                f32::MAX
            ),
        )));
    }
    Some(Ok(narrow))
}
