//! The ranks' inputs compared at start-up: a hash of the scene's files (OBJ and the MTLs it
//! names) and of the command's arguments, broadcast from rank 0 and checked by every rank, so
//! a job whose ranks read different scenes or were given different settings stops before
//! any work instead of writing a matrix no single run would give.

use std::path::{Path, PathBuf};

use mpi::traits::{Communicator, Root};
use sha2::{Digest, Sha256};

use super::{agree, DistributedError, World};

/// SHA-256 over the arguments (each length-prefixed), the contents of `scene` and those of
/// the `optional` files that exist (an absent one hashed as absent: an MTL candidate that is
/// no file). A scene, or an existing file, that cannot be read is an error naming it.
pub fn hash_inputs(
    args: &[String],
    scene: &Path,
    optional: &[PathBuf],
) -> Result<[u8; 32], String> {
    let mut h = Sha256::new();
    for a in args {
        h.update((a.len() as u64).to_le_bytes());
        h.update(a.as_bytes());
    }
    let cannot = |f: &Path, e: std::io::Error| format!("cannot read {}: {e}", f.display());
    let scene_bytes = std::fs::read(scene).map_err(|e| cannot(scene, e))?;
    h.update((scene_bytes.len() as u64).to_le_bytes());
    h.update(&scene_bytes);
    for f in optional {
        match std::fs::read(f) {
            Ok(bytes) => {
                h.update([1]);
                h.update((bytes.len() as u64).to_le_bytes());
                h.update(&bytes);
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => h.update([0]),
            Err(e) => return Err(cannot(f, e)),
        }
    }
    Ok(h.finalize().into())
}

/// Every rank's `local` hash (or its error reading the inputs) against rank 0's: `Ok` on
/// every rank only if all ranks hashed the same inputs. A collective.
pub fn check_same_inputs(
    world: &World,
    local: Result<[u8; 32], String>,
) -> Result<(), DistributedError> {
    let mine = agree(world, local)?;
    let mut first = mine;
    world
        .comm()
        .process_at_rank(0)
        .broadcast_into(&mut first[..]);
    let same = match mine == first {
        true => Ok(()),
        false => Err(format!(
            "its scene files or arguments differ from rank 0's (input hash {} against {})",
            hex(&mine),
            hex(&first)
        )),
    };
    agree(world, same)
}

fn hex(bytes: &[u8]) -> String {
    bytes[..8].iter().map(|b| format!("{b:02x}")).collect()
}
