//! The clobber check: no output may be an input or another output.
//!
//! Paths are compared as the files they name, not as spelled: [`resolve`] follows symlinks
//! and applies `.` and `..`, also for outputs that do not exist yet (in a directory that may
//! not exist yet either), and on Unix two existing paths that are one file under two names
//! (a hard link, a bind mount) count as equal too. Each command calls [`check_outputs`] once,
//! before any work, with its inputs ([`scene_files`] for a scene) and every file it will
//! write; the check also removes the outputs' stale temporaries.

use std::fs;
use std::io;
use std::path::{Component, Path, PathBuf};

use super::{temp, OutputError};

/// `path` as an absolute path without symlinks, `.` or `..`: the canonical form of its
/// longest existing prefix, followed by the rest of its components (`..` in that rest drops
/// the component before it, as creating those directories would).
///
/// # Errors
/// The current directory cannot be read, or the existing prefix cannot be canonicalised
/// (permission denied, say).
pub fn resolve(path: &Path) -> io::Result<PathBuf> {
    let absolute = std::env::current_dir()?.join(path);
    let parts: Vec<Component> = absolute.components().collect();
    for k in (1..=parts.len()).rev() {
        let prefix: PathBuf = parts[..k].iter().collect();
        match fs::canonicalize(&prefix) {
            Ok(mut resolved) => {
                for c in &parts[k..] {
                    match c {
                        Component::ParentDir => {
                            resolved.pop();
                        }
                        Component::Normal(name) => resolved.push(name),
                        Component::CurDir | Component::RootDir | Component::Prefix(_) => {}
                    }
                }
                return Ok(resolved);
            }
            // Missing, or a dangling symlink: it will be created as spelled.
            Err(e) if e.kind() == io::ErrorKind::NotFound => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::NotFound,
        "no part of the path exists",
    ))
}

/// The files a scene is read from, existing or not: the OBJ, every MTL its `mtllib` lines
/// name (each name, and the rest of the line as one name), and its sidecars beside it:
/// `NAME.camera.json`, `NAME.reference.json` and every cached `NAME.reference-*.json`.
pub fn scene_files(obj: &Path) -> Vec<PathBuf> {
    let dir = obj.parent().unwrap_or(Path::new(""));
    let mut files = vec![obj.to_path_buf()];
    if let Ok(bytes) = fs::read(obj) {
        for line in String::from_utf8_lossy(&bytes).lines() {
            let Some(rest) = line.trim().strip_prefix("mtllib") else {
                continue;
            };
            if !rest.starts_with(char::is_whitespace) {
                continue;
            }
            let rest = rest.trim();
            files.extend(rest.split_whitespace().map(|n| dir.join(n)));
            files.push(dir.join(rest));
        }
    }
    files.push(crate::render::camera_file_beside(obj));
    files.push(obj.with_extension("reference.json"));
    let stem = obj.file_stem().map(|s| s.to_string_lossy().into_owned());
    let listed = stem.zip(
        fs::read_dir(if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        })
        .ok(),
    );
    if let Some((stem, entries)) = listed {
        let prefix = format!("{stem}.reference-");
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with(&prefix) && name.ends_with(".json") {
                files.push(dir.join(name));
            }
        }
    }
    files
}

/// One path, resolved, with its file identity if it exists.
struct Resolved<'a> {
    given: &'a Path,
    path: PathBuf,
    id: Option<(u64, u64)>,
}

impl<'a> Resolved<'a> {
    fn new(given: &'a Path) -> Result<Resolved<'a>, OutputError> {
        let path = resolve(given).map_err(|source| OutputError::Io {
            path: given.to_path_buf(),
            source,
        })?;
        Ok(Resolved {
            given,
            id: file_id(&path),
            path,
        })
    }

    fn same_file(&self, other: &Resolved) -> bool {
        self.path == other.path || (self.id.is_some() && self.id == other.id)
    }
}

#[cfg(unix)]
fn file_id(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn file_id(_: &Path) -> Option<(u64, u64)> {
    None
}

/// Fails if an output is the same file as an input or as another output; then removes the
/// outputs' stale temporaries. Call it before any work.
///
/// # Errors
/// [`OutputError::Clobber`] and [`OutputError::SameOutput`] name both paths as given and the
/// file they resolve to; a path that cannot be resolved is [`OutputError::Io`].
pub fn check_outputs(inputs: &[PathBuf], outputs: &[PathBuf]) -> Result<(), OutputError> {
    let inputs: Vec<Resolved> = inputs
        .iter()
        .map(|p| Resolved::new(p))
        .collect::<Result<_, _>>()?;
    let mut seen: Vec<Resolved> = Vec::with_capacity(outputs.len());
    for out in outputs {
        let out = Resolved::new(out)?;
        if let Some(input) = inputs.iter().find(|i| i.same_file(&out)) {
            return Err(OutputError::Clobber {
                output: out.given.to_path_buf(),
                input: input.given.to_path_buf(),
                resolved: out.path,
            });
        }
        if let Some(first) = seen.iter().find(|o| o.same_file(&out)) {
            return Err(OutputError::SameOutput {
                first: first.given.to_path_buf(),
                second: out.given.to_path_buf(),
                resolved: out.path,
            });
        }
        seen.push(out);
    }
    for out in &seen {
        temp::remove_stale(&out.path);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_and_symlinks_resolve_to_one_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = fs::canonicalize(dir.path()).expect("canonical");
        fs::create_dir(d.join("a")).expect("a");
        fs::write(d.join("scene.obj"), "").expect("scene");
        assert_eq!(
            resolve(&d.join("a/../scene.obj")).expect("r"),
            d.join("scene.obj")
        );
        assert_eq!(
            resolve(&d.join("./missing/x/../y.exr")).expect("r"),
            d.join("missing/y.exr")
        );
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(d.join("scene.obj"), d.join("link.exr")).expect("link");
            std::os::unix::fs::symlink(&d, d.join("a/up")).expect("dir link");
            assert_eq!(
                resolve(&d.join("link.exr")).expect("r"),
                d.join("scene.obj")
            );
            assert_eq!(
                resolve(&d.join("a/up/new.png")).expect("r"),
                d.join("new.png")
            );
        }
    }

    #[test]
    fn an_output_over_an_input_or_another_output_is_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let scene = d.join("s.obj");
        fs::write(&scene, "mtllib m.exr\n").expect("scene");
        let inputs = scene_files(&scene);
        assert!(inputs.contains(&d.join("m.exr")));
        assert!(inputs.contains(&d.join("s.reference.json")));
        let err = check_outputs(&inputs, &[d.join("x/../m.exr")]).expect_err("MTL");
        assert!(
            matches!(&err, OutputError::Clobber { input, .. } if *input == d.join("m.exr")),
            "{err}"
        );
        let err = check_outputs(&inputs, &[d.join("s.reference.json")]).expect_err("ref");
        assert!(err.to_string().contains("s.reference.json"), "{err}");
        let err = check_outputs(&[], &[d.join("o.png"), d.join("./o.png")]).expect_err("dup");
        assert!(matches!(err, OutputError::SameOutput { .. }), "{err}");
        check_outputs(&inputs, &[d.join("o.exr"), d.join("o.png")]).expect("distinct");
    }

    #[cfg(unix)]
    #[test]
    fn a_hard_link_to_an_input_is_the_input() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scene = dir.path().join("s.obj");
        fs::write(&scene, "").expect("scene");
        fs::hard_link(&scene, dir.path().join("h.exr")).expect("link");
        let err = check_outputs(&[scene], &[dir.path().join("h.exr")]).expect_err("same");
        assert!(matches!(err, OutputError::Clobber { .. }), "{err}");
    }
}
