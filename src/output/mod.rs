//! Output: what the engine writes (EXR images, PNG previews, JSON form factors, per-patch
//! results), never over an input and never half-written.
//!
//! - [`check_outputs`] (`guard`), called by every command before any work, refuses an
//!   output that resolves to one of the inputs (the scene's OBJ, MTLs, camera and reference
//!   files) or to another output.
//! - Every writer goes through [`write_atomically`]: the bytes go to a hidden, locked
//!   temporary beside the target (`temp`), which is synced, then renamed over the target,
//!   so an interrupted run never leaves a half-written file behind; SIGINT/SIGTERM remove the
//!   temporaries ([`remove_temporaries_on_signals`]) and a later run removes stale ones.
//! - Inside [`together`] (`set`) the renames wait until every file of the set is written:
//!   a command's outputs appear together or not at all.
//! - [`create_out_dir`] (`dirs`) makes an output directory that is removed again if the
//!   command fails before writing into it.

pub(crate) mod dirs;
pub mod exr;
pub(crate) mod gltf;
pub(crate) mod guard;
pub mod json;
pub mod patches;
pub(crate) mod png;
pub(crate) mod set;
pub(crate) mod temp;
pub mod view3d;

use std::fs::{self, File};
use std::io::{self, BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

pub use self::dirs::{create_out_dir, OutDir};
pub use self::exr::{
    read_exr_channel, read_exr_channel_u32, read_exr_summary, write_exr, ExrSummary,
};
pub use self::gltf::{write_gltf, GltfInput};
pub use self::guard::{check_outputs, resolve, scene_files};
pub use self::png::{auto_exposure, write_preview_png};
pub use self::set::together;
pub use self::temp::{remove_stale, remove_temporaries_on_signals};

/// A failure to write or read an image; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("OpenEXR error for {path}")]
    Exr {
        path: PathBuf,
        source: ::exr::error::Error,
    },
    #[error("PNG error for {path}")]
    Png {
        path: PathBuf,
        source: ::png::EncodingError,
    },
    #[error("cannot write {path}: {reason}")]
    Frame { path: PathBuf, reason: String },
    #[error("cannot write {path}: header attribute `{name}`: {reason}")]
    Attribute {
        path: PathBuf,
        name: String,
        reason: String,
    },
    #[error("{output} would overwrite the input {input} (both are {resolved}): choose another output name")]
    Clobber {
        output: PathBuf,
        input: PathBuf,
        resolved: PathBuf,
    },
    #[error("outputs {first} and {second} are the same file ({resolved}): give each its own name")]
    SameOutput {
        first: PathBuf,
        second: PathBuf,
        resolved: PathBuf,
    },
    #[error("cannot create the output directory {path}: {reason}")]
    Directory { path: PathBuf, reason: String },
    #[error("{path} has no channel `{name}` (channels: {available})")]
    MissingChannel {
        path: PathBuf,
        name: String,
        available: String,
    },
}

/// An error [`write_atomically`] can return, built from a failure on `path`: an I/O error
/// (opening, syncing, renaming) or the error `E` of the writer closure.
///
/// `io::Error` passes I/O errors through unchanged (the caller adds the path);
/// [`OutputError`] wraps them as [`OutputError::Io`] with the path.
pub trait AtomicWriteError<E = io::Error>: Sized {
    fn from_write(path: &Path, error: E) -> Self;
}

impl AtomicWriteError for io::Error {
    fn from_write(_: &Path, error: io::Error) -> Self {
        error
    }
}

impl AtomicWriteError for OutputError {
    fn from_write(path: &Path, source: io::Error) -> Self {
        OutputError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

impl AtomicWriteError<OutputError> for OutputError {
    fn from_write(_: &Path, error: OutputError) -> Self {
        error
    }
}

/// Writes `path` atomically (a special file such as `/dev/stdout` or a FIFO in place, see
/// `is_special`): `write` fills a buffered, locked temporary
/// `.rad-tmp-<start of name>-<hash>-<pid>-<n>` in the same directory (`temp`), which is then flushed,
/// synced and renamed over `path` (inside [`together`], renamed with the rest of the set). On
/// any error the temporary file is removed and `path` is left untouched.
///
/// The closure may fail with `io::Error` or [`OutputError`]; the result type `R` is
/// `io::Error` or [`OutputError`] (chosen by the caller's return type).
pub fn write_atomically<F, E, R>(path: &Path, write: F) -> Result<(), R>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
    R: AtomicWriteError<E> + AtomicWriteError<io::Error>,
{
    if is_special(path) {
        return write_in_place(path, write);
    }
    let io_err = |e: io::Error| <R as AtomicWriteError<io::Error>>::from_write(path, e);
    let temp = temp::create(path).map_err(io_err)?;
    let file = match temp.file.try_clone() {
        Ok(f) => f,
        Err(e) => {
            temp.discard();
            return Err(io_err(e));
        }
    };
    if let Err(e) = fill(file, write, path) {
        temp.discard();
        return Err(e);
    }
    let Some(temp) = set::stage(temp, path) else {
        return Ok(());
    };
    let renamed = {
        let mut reg = temp::registry();
        let renamed = fs::rename(&temp.path, path);
        if renamed.is_ok() {
            reg.forget(&temp.path);
        }
        renamed
    };
    match renamed {
        Ok(()) => Ok(()),
        Err(e) => {
            temp.discard();
            Err(io_err(e))
        }
    }
}

/// Whether `path` exists and is neither a regular file nor a directory: a character device
/// (`/dev/null`, `/dev/stdout`), a FIFO, a socket. Such a file is written in place: renaming
/// a temporary over it would replace the device or pipe by a regular file.
pub(crate) fn is_special(path: &Path) -> bool {
    fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// Writes a special file ([`is_special`]) in place, now (not with the rest of a set: what a
/// pipe or device took cannot be taken back). The bytes are first made in an unnamed
/// temporary in the system's temporary directory (writers such as OpenEXR's seek), then
/// copied into `path` opened for writing (a FIFO waits for its reader here).
fn write_in_place<F, E, R>(path: &Path, write: F) -> Result<(), R>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
    R: AtomicWriteError<E> + AtomicWriteError<io::Error>,
{
    let io_err = |e: io::Error| <R as AtomicWriteError<io::Error>>::from_write(path, e);
    let name = path.file_name().unwrap_or(path.as_os_str());
    let scratch = temp::create(&std::env::temp_dir().join(name)).map_err(io_err)?;
    let mut out = BufWriter::new(scratch.unnamed());
    write(&mut out).map_err(|e| <R as AtomicWriteError<E>>::from_write(path, e))?;
    out.flush().map_err(io_err)?;
    let mut bytes = out.into_inner().map_err(|e| io_err(e.into_error()))?;
    bytes.seek(io::SeekFrom::Start(0)).map_err(io_err)?;
    let mut target = fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io_err)?;
    io::copy(&mut bytes, &mut target).map_err(io_err)?;
    target.flush().map_err(io_err)
}

/// Writes, flushes and syncs the temporary file.
fn fill<F, E, R>(file: File, write: F, path: &Path) -> Result<(), R>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
    R: AtomicWriteError<E> + AtomicWriteError<io::Error>,
{
    let io_err = |e: io::Error| <R as AtomicWriteError<io::Error>>::from_write(path, e);
    let mut out = BufWriter::new(file);
    write(&mut out).map_err(|e| <R as AtomicWriteError<E>>::from_write(path, e))?;
    out.flush().map_err(io_err)?;
    let file = out.into_inner().map_err(|e| io_err(e.into_error()))?;
    file.sync_all().map_err(io_err)
}

/// Checks that every layer and the patch-id buffer hold `width × height` pixels.
pub(crate) fn check_frame(path: &Path, frame: &crate::render::Frame) -> Result<(), OutputError> {
    let n = frame.pixel_count();
    let bad = |reason: String| OutputError::Frame {
        path: path.to_path_buf(),
        reason,
    };
    if n == 0 {
        return Err(bad(format!(
            "the frame is empty ({}×{})",
            frame.width, frame.height
        )));
    }
    if frame.layers.is_empty() {
        return Err(bad("the frame has no layers".into()));
    }
    for (name, pixels) in &frame.layers {
        if pixels.len() != n {
            return Err(bad(format!(
                "layer `{name}` has {} pixels, expected {n}",
                pixels.len()
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `io::Result` flavour used by the JSON writers.
    fn write_text(path: &Path, text: &str) -> io::Result<()> {
        write_atomically(path, |w| w.write_all(text.as_bytes()))
    }

    #[test]
    fn io_flavour_writes_and_reports_missing_directories() {
        let dir = std::env::temp_dir().join(format!("radiosity-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("a.txt");
        write_text(&path, "hello").expect("write");
        assert_eq!(fs::read_to_string(&path).expect("read"), "hello");
        let missing = dir.join("missing/a.txt");
        let err = write_text(&missing, "x").expect_err("missing dir");
        assert_eq!(err.kind(), io::ErrorKind::NotFound);
        assert_eq!(fs::read_dir(&dir).expect("list").count(), 1);
        fs::remove_dir_all(&dir).expect("clean up");
    }
}
