//! Temporary files of atomic writes: their names, the registry that removes them when the
//! process is interrupted, and the removal of stale ones that a killed run left behind.
//!
//! The temporary of `dir/NAME` is `dir/.rad-tmp-<start>-<hash>-<pid>-<n>`: hidden, beside
//! its target (so the final rename stays on one file system), named after the process
//! writing it, and held under an exclusive advisory lock from creation until it is renamed or
//! removed. `<start>` is the first 32 bytes (at most) of `NAME`, for people; `<hash>` is 16 hex
//! digits of a fixed hash (64-bit FNV-1a) of all of `NAME`, for the cleanup. The name stays
//! short (at most 90 bytes) whatever the target's: any name the file system takes as an
//! output takes its temporary too.
//!
//! A temporary is *stale* when the process named in it is gone (checked in `/proc` where it
//! exists) or when no one holds its lock (the process died and its pid was reused). Before
//! writing a target, and in [`super::check_outputs`], the stale temporaries of that target are
//! removed ([`remove_stale`]); so are those of the older namings `.NAME.radiosity-tmp-<pid>-<n>`
//! (same rule) and `.NAME.tmp.<pid>.<n>` (whose process is gone).
//!
//! Every live temporary is listed in a process-wide registry. After
//! [`remove_temporaries_on_signals`] (the command-line tool calls it first), SIGINT or SIGTERM
//! removes every registered temporary and every empty output directory the run created, then
//! exits with status 128 + the signal number. The cleanup takes the registry's lock, so it
//! waits for a set's final renames ([`super::set`]), which hold that lock.

use std::fs::{self, File, OpenOptions, TryLockError};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

/// The start of every temporary's name.
const PREFIX: &str = ".rad-tmp-";

/// The marker between the target's name and the pid in the older naming.
const LEGACY_MARK: &str = ".radiosity-tmp-";

/// Distinguishes temporaries created by one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Temporaries and created directories to remove if the process is interrupted.
static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    temps: Vec::new(),
    dirs: Vec::new(),
});

/// What an interrupted run must remove.
pub(crate) struct Registry {
    temps: Vec<PathBuf>,
    /// Directories created for outputs, outermost first; removed only if empty.
    dirs: Vec<PathBuf>,
}

impl Registry {
    /// Forgets a temporary that was renamed or removed.
    pub(crate) fn forget(&mut self, temp: &Path) {
        self.temps.retain(|t| t != temp);
    }

    pub(crate) fn add_dir(&mut self, dir: PathBuf) {
        self.dirs.push(dir);
    }

    pub(crate) fn forget_dir(&mut self, dir: &Path) {
        self.dirs.retain(|d| d != dir);
    }

    /// Removes every temporary and every created directory that is empty; returns how many
    /// temporaries were removed.
    fn remove_all(&mut self) -> usize {
        let removed = self
            .temps
            .drain(..)
            .filter(|t| fs::remove_file(t).is_ok())
            .count();
        for d in self.dirs.drain(..).rev() {
            let _ = fs::remove_dir(d);
        }
        removed
    }
}

/// The registry, locked (a poisoned lock is still usable: it holds only paths).
pub(crate) fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// A temporary file for one target, locked and registered.
pub(crate) struct Temp {
    pub path: PathBuf,
    pub file: File,
}

impl Temp {
    /// Removes the temporary's name (and forgets it) but keeps the open file: its bytes live
    /// until the file is closed, and nothing is left behind whatever happens to the process.
    pub(crate) fn unnamed(self) -> File {
        let mut reg = registry();
        let _ = fs::remove_file(&self.path);
        reg.forget(&self.path);
        self.file
    }

    /// Removes the temporary and forgets it.
    pub(crate) fn discard(self) {
        let mut reg = registry();
        let _ = fs::remove_file(&self.path);
        reg.forget(&self.path);
    }
}

/// Creates a new locked temporary beside `target`, after removing the target's stale ones.
pub(crate) fn create(target: &Path) -> io::Result<Temp> {
    let name = file_name(target)?;
    let ours = our_prefix(&name);
    remove_stale(target);
    let mut reg = registry();
    let mut attempts = 0;
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let path = target.with_file_name(format!("{ours}{}-{n}", std::process::id()));
        match OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)
        {
            Ok(file) => {
                reg.temps.push(path.clone());
                // Without a lock (file systems that have none) the pid alone marks it live.
                let _ = file.try_lock();
                return Ok(Temp { path, file });
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempts < 16 => attempts += 1,
            Err(e) => return Err(e),
        }
    }
}

/// Bytes of the target's name kept in its temporary's name.
const START_BYTES: usize = 32;

/// `.rad-tmp-<start>-<hash>-`: the start of the names of `name`'s temporaries.
fn our_prefix(name: &str) -> String {
    let mut end = name.len().min(START_BYTES);
    while !name.is_char_boundary(end) {
        end -= 1;
    }
    format!("{PREFIX}{}-{:016x}-", &name[..end], fnv1a(name.as_bytes()))
}

/// The 64-bit FNV-1a hash: fixed, so a later run (another build) finds the same names.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn file_name(target: &Path) -> io::Result<String> {
    target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path has no file name"))
}

/// Removes the stale temporaries of `target` (see the module docs); returns how many.
pub fn remove_stale(target: &Path) -> usize {
    let Ok(name) = file_name(target) else {
        return 0;
    };
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let ours = our_prefix(&name);
    let (named, legacy) = (format!(".{name}{LEGACY_MARK}"), format!(".{name}.tmp."));
    let mut removed = 0;
    for entry in entries.flatten() {
        let file = entry.file_name();
        let file = file.to_string_lossy();
        let stale = if let Some(rest) = file
            .strip_prefix(&ours)
            .or_else(|| file.strip_prefix(&named))
        {
            pid_of(rest, '-').is_some_and(|pid| is_stale(&entry.path(), pid))
        } else if let Some(rest) = file.strip_prefix(&legacy) {
            // The older writer held no lock: only a process known to be gone marks it stale.
            pid_of(rest, '.').is_some_and(|pid| process_alive(pid) == Some(false))
        } else {
            false
        };
        if stale && fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

/// The pid of `<pid><sep><n>`.
fn pid_of(rest: &str, sep: char) -> Option<u32> {
    let (pid, n) = rest.split_once(sep)?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// Stale: its process is gone, or no one holds its lock.
fn is_stale(path: &Path, pid: u32) -> bool {
    if process_alive(pid) == Some(false) {
        return true;
    }
    match File::open(path).map(|f| f.try_lock()) {
        Ok(Ok(())) => true,
        Ok(Err(TryLockError::WouldBlock)) => false,
        // No lock support, or the file just went: leave it.
        Ok(Err(TryLockError::Error(_))) | Err(_) => false,
    }
}

/// Whether process `pid` exists, where `/proc` tells (else `None`).
fn process_alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    proc.join("self")
        .exists()
        .then(|| proc.join(pid.to_string()).exists())
}

/// Installs the SIGINT/SIGTERM cleanup: a thread that, on the first such signal, removes the
/// registered temporaries and empty created directories, says so on stderr, and exits with
/// status 128 + the signal number. It waits for a set's final renames to finish.
///
/// # Errors
/// The signal handlers cannot be installed.
#[cfg(unix)]
pub fn remove_temporaries_on_signals() -> io::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])?;
    std::thread::Builder::new()
        .name("output-cleanup".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until exit: no temporary is created or renamed after this.
                let mut reg = registry();
                let removed = reg.remove_all();
                let name = if signal == SIGINT {
                    "SIGINT"
                } else {
                    "SIGTERM"
                };
                eprintln!("interrupted by {name}: removed {removed} unfinished output file(s)");
                std::process::exit(128 + signal);
            }
        })?;
    Ok(())
}

/// No signals to handle off Unix: temporaries are still removed on every error.
#[cfg(not(unix))]
pub fn remove_temporaries_on_signals() -> io::Result<()> {
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pid that is not running: beyond the kernel's maximum.
    const DEAD: u32 = 4_194_305;

    #[test]
    fn stale_temporaries_of_the_target_go_and_others_stay() {
        let dir = tempfile::tempdir().expect("tempdir");
        let target = dir.path().join("x.exr");
        let plant = |name: &str| {
            let p = dir.path().join(name);
            fs::write(&p, b"partial").expect("plant");
            p
        };
        let ours = our_prefix("x.exr");
        let dead = plant(&format!("{ours}{DEAD}-0"));
        let named_dead = plant(&format!(".x.exr{LEGACY_MARK}{DEAD}-0"));
        let legacy_dead = plant(&format!(".x.exr.tmp.{DEAD}.3"));
        // Our own pid: alive, but unlocked, so a reused pid: stale.
        let unlocked = plant(&format!("{ours}{}-99", std::process::id()));
        let legacy_alive = plant(&format!(".x.exr.tmp.{}.0", std::process::id()));
        let other_target = plant(&format!("{}{DEAD}-0", our_prefix("y.exr")));
        let not_ours = plant(&format!("{ours}{DEAD}-zz"));
        let live = create(&target).expect("temp");
        assert_eq!(remove_stale(&target), 0, "create removed them already");
        for p in [&dead, &named_dead, &legacy_dead, &unlocked] {
            assert!(!p.exists(), "{} should be removed", p.display());
        }
        for p in [&legacy_alive, &other_target, &not_ours, &live.path] {
            assert!(p.exists(), "{} should stay", p.display());
        }
        let path = live.path.clone();
        live.discard();
        assert!(!path.exists());
        assert!(!registry().temps.contains(&path));
    }

    #[test]
    fn a_temporary_name_is_short_whatever_the_target_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let target = dir.path().join(format!("{}.json", "n".repeat(250)));
        let t = create(&target).expect("a 255-byte name takes a temporary");
        let name = t.path.file_name().expect("name").len();
        assert!(name <= 90, "{name} bytes");
        t.discard();
    }

    #[test]
    fn a_locked_temporary_of_a_live_process_stays() {
        let dir = tempfile::tempdir().expect("tempdir");
        let target = dir.path().join("a.json");
        let first = create(&target).expect("first");
        let second = create(&target).expect("second");
        assert_ne!(first.path, second.path);
        assert!(first.path.exists(), "a live, locked temporary is kept");
        first.discard();
        second.discard();
    }
}
