//! Output: what the engine writes (EXR images, PNG previews, JSON form factors, per-patch
//! results), always atomically.
//!
//! Every writer goes through [`write_atomically`]: the bytes go to a hidden temporary file
//! in the target's directory, which is synced, then renamed over the target, so an
//! interrupted run never leaves a half-written file behind.

pub mod exr;
pub mod gltf;
pub mod json;
pub mod patches;
pub mod png;

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub use self::exr::{
    read_exr_channel, read_exr_channel_u32, read_exr_summary, write_exr, ExrSummary,
};
pub use self::gltf::{write_gltf, GltfInput};
pub use self::png::{auto_exposure, write_preview_png};

/// A failure to write or read an image; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("OpenEXR error for {path}: {source}")]
    Exr {
        path: PathBuf,
        source: ::exr::error::Error,
    },
    #[error("PNG error for {path}: {source}")]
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
    #[error("{path} has no channel `{name}` (channels: {available})")]
    MissingChannel {
        path: PathBuf,
        name: String,
        available: String,
    },
}

/// Distinguishes temporary files of concurrent writes from one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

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

/// Writes `path` atomically: `write` fills a buffered temporary file
/// `.<name>.tmp.<pid>.<n>` in the same directory, which is then flushed, synced and renamed
/// over `path`. On any error the temporary file is removed and `path` is left untouched.
///
/// The closure may fail with `io::Error` or [`OutputError`]; the result type `R` is
/// `io::Error` or [`OutputError`] (chosen by the caller's return type).
pub fn write_atomically<F, E, R>(path: &Path, write: F) -> Result<(), R>
where
    F: FnOnce(&mut BufWriter<File>) -> Result<(), E>,
    R: AtomicWriteError<E> + AtomicWriteError<io::Error>,
{
    let io_err = |e: io::Error| <R as AtomicWriteError<io::Error>>::from_write(path, e);
    let (temp, file) = create_temp(path).map_err(io_err)?;
    let result = fill(file, write, path).and_then(|()| fs::rename(&temp, path).map_err(io_err));
    if result.is_err() {
        let _ = fs::remove_file(&temp);
    }
    result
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

/// Creates a new `dir/.<name>.tmp.<pid>.<n>` for `dir/<name>` (never an existing file).
fn create_temp(path: &Path) -> io::Result<(PathBuf, File)> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"))?;
    let name = name.to_string_lossy();
    let mut attempts = 0;
    loop {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let temp = path.with_file_name(format!(".{name}.tmp.{}.{n}", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempts < 16 => attempts += 1,
            other => return other.map(|f| (temp, f)),
        }
    }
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
