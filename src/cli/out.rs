//! Standard output that may be closed (`radiosity formfactors … | head`) or full
//! (`>/dev/full`): summary lines go through [`say!`](crate::say), which never panics. The
//! first write error is kept, later lines are dropped, and [`finish`] hands the error to
//! `main` once the command's work (and its output files) is done.

use std::fmt;
use std::io::{self, Write};
use std::sync::Mutex;

static FAILED: Mutex<Option<io::Error>> = Mutex::new(None);

/// Writes one line to standard output, or records why it could not.
pub fn line(args: fmt::Arguments) {
    let mut failed = FAILED.lock().unwrap_or_else(|p| p.into_inner());
    if failed.is_some() {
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
