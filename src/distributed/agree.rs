//! Collective failure: after a step, every rank learns whether any rank failed and, if so,
//! the first failed rank's message, so all of them stop with the same error.

use std::fmt::Display;

use mpi::collective::SystemOperation;
use mpi::traits::{Communicator, CommunicatorCollectives, Root};

use super::{DistributedError, World};

/// Every rank calls this with its own outcome of the same step; every rank gets `Ok` only if
/// all succeeded, else the lowest failed rank's message. A collective: all ranks must call it.
pub fn agree<T, E: Display>(world: &World, local: Result<T, E>) -> Result<T, DistributedError> {
    let comm = world.comm();
    let size = world.size();
    let message = match &local {
        Ok(_) => None,
        Err(e) => Some(format!("{e:#}")),
    };
    let mine: u64 = match &message {
        Some(_) => world.rank() as u64,
        None => size as u64,
    };
    let mut first = 0u64;
    comm.all_reduce_into(&mine, &mut first, SystemOperation::min());
    let message = match local {
        Ok(v) if first >= size as u64 => return Ok(v),
        Ok(_) => None,
        Err(_) => message,
    };
    // `first` is a rank that failed, below `size`.
    let rank = usize::try_from(first)
        .unwrap_or(0)
        .min(size.saturating_sub(1));
    // The failed rank sends its message's length, then its bytes.
    let root = comm.process_at_rank(rank as i32);
    let mut bytes = message.map(String::into_bytes).unwrap_or_default();
    let mut len = bytes.len() as u64;
    root.broadcast_into(&mut len);
    bytes.resize(usize::try_from(len).unwrap_or(0), 0);
    root.broadcast_into(&mut bytes[..]);
    Err(DistributedError::RankFailed {
        rank,
        size,
        message: String::from_utf8_lossy(&bytes).into_owned(),
    })
}
