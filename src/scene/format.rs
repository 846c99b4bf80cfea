//! Which scene format a file is in, so that a file in a format the engine does not read (STL,
//! PLY, FBX, …) is refused by name instead of being parsed as OBJ and found empty.
//!
//! A file is recognised by its extension and by its first bytes: an ASCII STL begins with
//! `solid` and holds `facet normal` lines, a binary STL is an 80-byte header, a triangle count
//! `n` and exactly `50 n` more bytes, PLY begins with `ply`, FBX with
//! `Kaydara FBX Binary`, COLLADA is XML with a `<COLLADA` element. Anything else is read as OBJ
//! (or `.vs3` by extension), whose own reader reports what it cannot use. glTF (binary `glTF`
//! or JSON with an `"asset"`) is recognised before these checks ([`super::gltf::is_gltf`]).

use std::fs::File;
use std::io::Read;
use std::path::Path;

use super::error::SceneError;

/// The formats `scene::load` reads, for messages.
pub const SUPPORTED: &str =
    "Wavefront OBJ (.obj, with .mtl materials), glTF 2.0 (.gltf, .glb), View3D (.vs3)";

/// How many bytes of a file the content checks look at.
const HEAD: usize = 4096;

/// The name of the unsupported format `path` is in, if it is recognisably one.
pub fn unsupported(path: &Path) -> Option<String> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let by_extension = match ext.as_str() {
        "stl" => Some("STL"),
        "ply" => Some("PLY"),
        "fbx" => Some("FBX"),
        "dae" => Some("COLLADA"),
        "3ds" => Some("3DS"),
        "usd" | "usda" | "usdc" | "usdz" => Some("USD"),
        "x3d" | "wrl" | "vrml" => Some("X3D/VRML"),
        "off" => Some("OFF"),
        "blend" => Some("Blender"),
        "stp" | "step" | "igs" | "iges" => Some("CAD (STEP/IGES)"),
        _ => None,
    };
    if let Some(name) = by_extension {
        return Some(format!("{name} (by its extension .{ext})"));
    }
    let mut head = Vec::with_capacity(HEAD);
    let mut file = File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    file.by_ref()
        .take(HEAD as u64)
        .read_to_end(&mut head)
        .ok()?;
    by_content(&head, len).map(|name| format!("{name} (by its content)"))
}

/// The format the first bytes `head` of a file of `len` bytes are in, if not OBJ or `.vs3`.
fn by_content(head: &[u8], len: u64) -> Option<&'static str> {
    let text = String::from_utf8_lossy(head);
    let start = text.trim_start();
    if start.starts_with("solid") && text.contains("facet normal") {
        return Some("ASCII STL");
    }
    if head.len() >= 84 {
        let n = u32::from_le_bytes([head[80], head[81], head[82], head[83]]);
        if n > 0 && len == 84 + 50 * u64::from(n) {
            return Some("binary STL");
        }
    }
    if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
        return Some("PLY");
    }
    if head.starts_with(b"Kaydara FBX Binary") || start.starts_with("; FBX") {
        return Some("FBX");
    }
    if start.starts_with("<?xml") || start.starts_with('<') {
        return Some(if text.contains("<COLLADA") {
            "COLLADA"
        } else {
            "XML"
        });
    }
    None
}

/// Refuses a file in a recognisably unsupported format. A file that cannot be opened passes:
/// the reader reports it with its path.
pub fn check(path: &Path) -> Result<(), SceneError> {
    match unsupported(path) {
        Some(format) => Err(SceneError::UnsupportedFormat {
            path: path.into(),
            format,
            supported: SUPPORTED,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::by_content;

    #[test]
    fn content_is_recognised() {
        let stl = b"solid cube\n  facet normal 0 0 1\n    outer loop\n";
        assert_eq!(by_content(stl, stl.len() as u64), Some("ASCII STL"));
        let mut bin = vec![0u8; 84 + 50];
        bin[80] = 1;
        assert_eq!(by_content(&bin, bin.len() as u64), Some("binary STL"));
        assert_eq!(by_content(b"ply\nformat ascii 1.0\n", 20), Some("PLY"));
        let obj = b"# solid\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
        assert_eq!(by_content(obj, obj.len() as u64), None);
    }
}
