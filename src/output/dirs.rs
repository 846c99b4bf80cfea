//! Output directories that disappear again if the command fails.
//!
//! [`create_out_dir`] creates the missing directories of an output path and remembers which
//! it made. Unless [`OutDir::keep`] is called (the command succeeded), dropping the
//! [`OutDir`] removes those of them that are still empty, innermost first; so does a
//! SIGINT/SIGTERM cleanup ([`super::temp`]). A directory that existed before, or that now
//! holds a file (a reference cache, say), is left alone.

use std::fs;
use std::path::{Path, PathBuf};

use super::{temp, OutputError};

/// The directories made for a command's outputs.
#[derive(Debug)]
pub struct OutDir {
    /// Outermost first.
    created: Vec<PathBuf>,
}

/// Creates `dir` and its missing parents; fails if `dir` (or a parent) is a file.
///
/// # Errors
/// [`OutputError::Directory`] naming the directory that cannot be created.
pub fn create_out_dir(dir: &Path) -> Result<OutDir, OutputError> {
    let fail = |path: &Path, reason: String| OutputError::Directory {
        path: path.to_path_buf(),
        reason,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(fail(dir, "it exists and is not a directory".into()));
    }
    let mut missing: Vec<&Path> = dir
        .ancestors()
        .filter(|a| !a.as_os_str().is_empty())
        .take_while(|a| fs::symlink_metadata(a).is_err())
        .collect();
    missing.reverse();
    let mut out = OutDir {
        created: Vec::new(),
    };
    for d in missing {
        let mut reg = temp::registry();
        match fs::create_dir(d) {
            Ok(()) => {
                reg.add_dir(d.to_path_buf());
                out.created.push(d.to_path_buf());
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && d.is_dir() => {}
            Err(e) => return Err(fail(d, e.to_string())),
        }
    }
    Ok(out)
}

impl OutDir {
    /// The command succeeded: the directories stay.
    pub fn keep(mut self) {
        let mut reg = temp::registry();
        for d in self.created.drain(..) {
            reg.forget_dir(&d);
        }
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        let mut reg = temp::registry();
        for d in self.created.drain(..).rev() {
            let _ = fs::remove_dir(&d);
            reg.forget_dir(&d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn created_directories_go_unless_kept_or_filled() {
        let dir = tempfile::tempdir().expect("tempdir");
        let deep = dir.path().join("a/b/c");
        drop(create_out_dir(&deep).expect("create"));
        assert!(!dir.path().join("a").exists(), "empty and dropped: removed");

        let made = create_out_dir(&deep).expect("create");
        fs::write(dir.path().join("a/b/cache.json"), "{}").expect("file");
        drop(made);
        assert!(!deep.exists(), "c was empty");
        assert!(
            dir.path().join("a/b/cache.json").exists(),
            "b holds a file: kept"
        );

        create_out_dir(&deep).expect("create").keep();
        assert!(deep.is_dir(), "kept");

        fs::write(dir.path().join("f"), "").expect("file");
        let err = create_out_dir(&dir.path().join("f")).expect_err("a file");
        assert!(err.to_string().contains("not a directory"), "{err}");
    }
}
