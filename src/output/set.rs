//! Output sets: several files that appear together or not at all.
//!
//! Inside [`together`], every [`super::write_atomically`] on the calling thread is *staged*:
//! its temporary is fully written, flushed and synced, and kept open (and locked) but not
//! renamed. When the closure succeeds, one short final step renames every temporary over its
//! target, in the order written, then syncs the directories. When it fails (or panics), every
//! temporary is removed and no target is touched.
//!
//! The final step holds the temporaries' registry lock, so a SIGINT/SIGTERM cleanup that
//! arrives during it waits until all renames are done (the set appears whole, then the
//! process exits with the signal's status); one that arrives before it removes every
//! temporary (nothing appears). Before the step, each target that already exists gets a hard
//! link under a temporary name, so a rename that fails part-way (the target was replaced by a
//! directory in between, say) restores the files already renamed: the old set stays whole.
//!
//! What is not covered: SIGKILL or a power loss *during* the final step (a few renames, no
//! writing) can leave some targets new and some old; the temporaries of the rest are then
//! removed as stale by the next run that writes them. A roll-forward journal written before
//! the step would close that window; a command whose outputs all live in one fresh directory
//! could instead stage the directory and rename it. Neither is done.

use std::cell::RefCell;
use std::fs::{self, File};
use std::path::{Path, PathBuf};

use super::temp::{self, Temp};
use super::OutputError;

/// One staged output: its finished temporary and its target.
struct Staged {
    temp: Temp,
    target: PathBuf,
}

/// The open set of the current thread.
#[derive(Default)]
struct Open {
    depth: usize,
    staged: Vec<Staged>,
}

thread_local! {
    static OPEN: RefCell<Open> = RefCell::new(Open::default());
}

/// Runs `write`, staging every atomic write it makes on this thread, and makes them all
/// appear together if it succeeds (see the module docs). A nested call joins the outer set.
///
/// # Errors
/// The closure's error (nothing is written), or a failed final rename (the targets keep
/// their old contents).
pub fn together<T, E: From<OutputError>>(write: impl FnOnce() -> Result<T, E>) -> Result<T, E> {
    let outermost = OPEN.with(|o| {
        let mut o = o.borrow_mut();
        o.depth += 1;
        o.depth == 1
    });
    let _depth = Depth;
    let value = write()?;
    if outermost {
        let staged = OPEN.with(|o| std::mem::take(&mut o.borrow_mut().staged));
        commit(staged)?;
    }
    Ok(value)
}

/// Leaves a [`together`] scope; leaving the outermost one removes what is still staged.
struct Depth;

impl Drop for Depth {
    fn drop(&mut self) {
        let left = OPEN.with(|o| {
            let mut o = o.borrow_mut();
            o.depth -= 1;
            match o.depth {
                0 => std::mem::take(&mut o.staged),
                _ => Vec::new(),
            }
        });
        for s in left {
            s.temp.discard();
        }
    }
}

/// Stages a finished temporary if a set is open on this thread; else gives it back.
pub(crate) fn stage(temp: Temp, target: &Path) -> Option<Temp> {
    OPEN.with(|o| {
        let mut o = o.borrow_mut();
        if o.depth == 0 {
            return Some(temp);
        }
        o.staged.push(Staged {
            temp,
            target: target.to_path_buf(),
        });
        None
    })
}

/// Links existing targets aside, renames every temporary over its target (signal cleanup
/// deferred), then drops the links; a failed rename undoes the renames before it.
fn commit(staged: Vec<Staged>) -> Result<(), OutputError> {
    let mut backups = Vec::with_capacity(staged.len());
    for s in &staged {
        match backup(&s.target) {
            Ok(b) => backups.push(b),
            Err(e) => {
                backups.into_iter().flatten().for_each(Temp::discard);
                staged.into_iter().for_each(|s| s.temp.discard());
                return Err(e);
            }
        }
    }
    let renamed = rename_all(&staged, &backups);
    backups.into_iter().flatten().for_each(Temp::discard);
    match renamed {
        Ok(()) => {
            sync_dirs(&staged);
            Ok(())
        }
        Err(e) => {
            // The temporaries not renamed (those renamed are gone already).
            staged.into_iter().for_each(|s| s.temp.discard());
            Err(e)
        }
    }
}

/// The final step: every rename, under the registry lock (signal cleanup waits for it); on a
/// failure, the renames before it are undone.
fn rename_all(staged: &[Staged], backups: &[Option<Temp>]) -> Result<(), OutputError> {
    let mut reg = temp::registry();
    for (k, s) in staged.iter().enumerate() {
        if let Err(source) = fs::rename(&s.temp.path, &s.target) {
            undo(&staged[..k], &backups[..k]);
            return Err(OutputError::Io {
                path: s.target.clone(),
                source,
            });
        }
        reg.forget(&s.temp.path);
    }
    Ok(())
}

/// A hard link to `target` under a temporary name, if it exists as a file (a file system
/// without hard links gets no backup).
fn backup(target: &Path) -> Result<Option<Temp>, OutputError> {
    if !target.is_file() {
        return Ok(None);
    }
    let io_err = |source| OutputError::Io {
        path: target.to_path_buf(),
        source,
    };
    let t = temp::create(target).map_err(io_err)?;
    let _ = fs::remove_file(&t.path);
    let linked = fs::hard_link(target, &t.path).and_then(|()| File::open(&t.path));
    match linked {
        Ok(file) => {
            // Locked like any temporary, so a concurrent run does not take it for stale.
            let _ = file.try_lock();
            Ok(Some(Temp { path: t.path, file }))
        }
        Err(_) => {
            t.discard();
            Ok(None)
        }
    }
}

/// Puts back what the renames of `done` replaced: the old file from its backup, or nothing.
fn undo(done: &[Staged], backups: &[Option<Temp>]) {
    for (s, b) in done.iter().zip(backups) {
        match b {
            Some(b) => {
                let _ = fs::rename(&b.path, &s.target);
            }
            None => {
                let _ = fs::remove_file(&s.target);
            }
        }
    }
}

/// Syncs each target's directory so the renames survive a crash (best effort: some file
/// systems cannot sync a directory).
fn sync_dirs(staged: &[Staged]) {
    let mut dirs: Vec<&Path> = staged.iter().filter_map(|s| s.target.parent()).collect();
    dirs.dedup();
    for d in dirs {
        let d = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        if let Ok(f) = File::open(d) {
            let _ = f.sync_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use std::io::{self, Write};

    use super::*;
    use crate::output::write_atomically;

    fn write(path: &Path, text: &str) -> io::Result<()> {
        write_atomically(path, |w| w.write_all(text.as_bytes()))
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .expect("list")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_set_appears_only_when_the_closure_succeeds() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b) = (dir.path().join("a.txt"), dir.path().join("b.txt"));
        together(|| -> Result<(), OutputError> {
            write(&a, "new a").expect("a");
            assert!(!a.exists(), "staged, not renamed yet");
            write(&b, "new b").expect("b");
            Ok(())
        })
        .expect("commit");
        assert_eq!(fs::read_to_string(&a).expect("a"), "new a");
        assert_eq!(listing(dir.path()), ["a.txt", "b.txt"]);

        let failed: Result<(), OutputError> = together(|| {
            write(&a, "newer a").expect("a");
            Err(OutputError::Frame {
                path: b.clone(),
                reason: "the second output failed".into(),
            })
        });
        assert!(failed.is_err());
        assert_eq!(fs::read_to_string(&a).expect("a"), "new a", "a untouched");
        assert_eq!(
            listing(dir.path()),
            ["a.txt", "b.txt"],
            "no temporaries left"
        );
    }

    #[test]
    fn a_rename_failing_part_way_restores_the_old_set() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b, c) = (
            dir.path().join("a.txt"),
            dir.path().join("b.txt"),
            dir.path().join("c.txt"),
        );
        fs::write(&a, "old a").expect("a");
        let result: Result<(), OutputError> = together(|| {
            write(&a, "new a").expect("a");
            write(&c, "new c").expect("c");
            write(&b, "new b").expect("b");
            // Between writing and the final step, b becomes a non-empty directory.
            fs::create_dir(&b).expect("dir");
            fs::write(b.join("keep"), "x").expect("file in dir");
            Ok(())
        });
        let err = result.expect_err("renaming over a non-empty directory fails");
        assert!(err.to_string().contains("b.txt"), "{err}");
        assert_eq!(fs::read_to_string(&a).expect("a"), "old a", "a restored");
        assert!(!c.exists(), "c, new in this set, is gone again");
        assert_eq!(
            listing(dir.path()),
            ["a.txt", "b.txt"],
            "no temporaries left"
        );
    }

    #[test]
    fn nested_sets_join_the_outer_one() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = dir.path().join("a.txt");
        together(|| -> Result<(), OutputError> {
            together(|| -> Result<(), OutputError> {
                write(&a, "a").expect("a");
                Ok(())
            })?;
            assert!(!a.exists(), "the inner set waits for the outer one");
            Ok(())
        })
        .expect("commit");
        assert!(a.exists());
    }
}
