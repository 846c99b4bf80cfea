//! Standard output that may be closed (`radiosity formfactors … | head`) or full
//! (`>/dev/full`): summary lines go through [`say!`](crate::say), which never panics. The
//! first write error is kept, later lines are dropped, and [`finish`] hands the error to
//! `main` once the command's work (and its output files) is done. When an output file is
//! standard output itself (`--json /dev/stdout | jq`), the summary goes to standard error
//! instead, so the file's bytes are all the reader sees ([`keep_stdout_for`]).

use std::fmt;
use std::io::{self, Write};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

static FAILED: Mutex<Option<io::Error>> = Mutex::new(None);

/// Summary lines go to standard error: an output file is standard output.
static TO_STDERR: AtomicBool = AtomicBool::new(false);

/// Sends the summary to standard error if one of `outputs` is the file standard output is
/// (a pipe, a terminal or a file named as `/dev/stdout`, `/proc/self/fd/1` or by its path).
pub fn keep_stdout_for(outputs: &[PathBuf]) {
    if outputs.iter().any(|p| is_stdout(p)) {
        TO_STDERR.store(true, Ordering::Relaxed);
    }
}

#[cfg(unix)]
fn is_stdout(path: &std::path::Path) -> bool {
    use std::os::fd::AsFd;
    use std::os::unix::fs::MetadataExt;
    let Ok(fd) = io::stdout().as_fd().try_clone_to_owned() else {
        return false;
    };
    let (Ok(out), Ok(file)) = (std::fs::File::from(fd).metadata(), std::fs::metadata(path)) else {
        return false;
    };
    (out.dev(), out.ino()) == (file.dev(), file.ino())
}

#[cfg(not(unix))]
fn is_stdout(_: &std::path::Path) -> bool {
    false
}

/// Writes one line to standard output, or records why it could not.
pub fn line(args: fmt::Arguments) {
    let mut failed = FAILED.lock().unwrap_or_else(|p| p.into_inner());
    if failed.is_some() {
        return;
    }
    if TO_STDERR.load(Ordering::Relaxed) {
        eprintln!("{args}");
        return;
    }
    if let Err(e) = writeln!(io::stdout().lock(), "{args}") {
        *failed = Some(e);
    }
}

/// Flushes standard output; the first error any line met, if one did.
pub fn finish() -> io::Result<()> {
    let mut failed = FAILED.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = failed.take() {
        return Err(e);
    }
    io::stdout().lock().flush()
}
