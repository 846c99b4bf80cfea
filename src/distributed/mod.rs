//! The full form factor pass across the processes of an MPI job (`--features mpi`).
//!
//! Rank `r` of `K` computes a contiguous range of rows chosen by estimated cost
//! ([`shard`]) with all its threads, and keeps only those rows: no rank ever holds the whole
//! matrix. Rank 0 writes the JSON by receiving the other ranks' rows in row order and
//! streaming them out ([`rows`]), so it holds its own rows and one message at a time. Every
//! row is a pure function of (scene, row, method, samples, seed), so the output is
//! bit-identical to one process for any `K`.
//!
//! Faults are collective ([`agree`]): after every step the ranks agree on whether any of
//! them failed, and if one did, every rank returns that rank's message (and no output is
//! renamed into place). The ranks' inputs (scene files and arguments) are hashed and
//! compared at start-up ([`inputs`]).

pub mod agree;
pub mod bake;
pub mod diagnostics;
pub mod inputs;
pub mod operator;
pub mod pass;
pub mod rows;
pub mod shard;
pub mod world;

pub use agree::agree;
pub use pass::{reduce_stats, RowSummary};
pub use world::{launched_by_mpirun, World};

/// A failure of the distributed pass, as every rank sees it.
#[derive(Debug, thiserror::Error)]
pub enum DistributedError {
    /// One rank failed; every rank reports its message.
    #[error("rank {rank} of {size}: {message}")]
    RankFailed {
        rank: usize,
        size: usize,
        message: String,
    },
    /// MPI could not be initialised (or was initialised twice).
    #[error("MPI could not be initialised")]
    Init,
    /// A size that does not fit an MPI count.
    #[error("{what} ({value}) does not fit an MPI message")]
    TooLarge { what: &'static str, value: usize },
}
