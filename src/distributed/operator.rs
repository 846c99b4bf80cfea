//! The form factor matrix of an MPI job as the solvers see it: this rank's rows, with every
//! product completed from the other ranks' (one `MPI_Allgatherv` of the result vector).
//!
//! [`ShardOperator`] is an [`Operator`] and a [`RowOperator`] whose [`RowSplit`] is the
//! pass's shards, so Jacobi, CG, the bounce series and the true residual run on it unchanged
//! and give, on every rank, the vectors one process computes: each rank computes its rows'
//! sums entry by entry in the single-process order, and every scalar is computed from the
//! whole gathered vectors.
//!
//! Only the thread that initialised MPI may call the collectives (`MPI_THREAD_FUNNELED`):
//! the solvers call [`Operator::apply`] on the calling thread.

use std::marker::PhantomData;
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::{Communicator, CommunicatorCollectives};
use mpi::Count;

use super::World;
use crate::matrix::FormFactorMatrix;
use crate::solve::{Operator, RowOperator, RowSplit};

/// The pass's shards as a [`RowSplit`] over the job's ranks, counting what it moves.
pub struct MpiSplit<'w> {
    shards: Vec<Range<usize>>,
    rank: usize,
    traffic: Traffic,
    // The collectives use the world communicator of this job, which `World` keeps
    // initialised for `'w`.
    _world: PhantomData<&'w ()>,
}

/// What the collectives of a split moved, as seen by this rank.
#[derive(Debug, Default)]
pub struct Traffic {
    /// `all_gather` calls.
    pub gathers: AtomicU64,
    /// Bytes this rank received in them (the other ranks' parts).
    pub gathered_bytes: AtomicU64,
    /// Bytes this rank sent to other ranks in `all_to_all`.
    pub exchanged_bytes: AtomicU64,
}

impl<'w> MpiSplit<'w> {
    /// The split of `shards` (every rank's rows, in rank order) as rank `world.rank()`.
    pub fn new(world: &'w World, shards: Vec<Range<usize>>) -> MpiSplit<'w> {
        MpiSplit {
            shards,
            rank: world.rank(),
            traffic: Traffic::default(),
            _world: PhantomData,
        }
    }

    /// What the collectives have moved so far.
    pub fn traffic(&self) -> &Traffic {
        &self.traffic
    }
}

/// An MPI count, or the job stops: a part of more than 2³¹ − 1 elements cannot be sent in
/// one collective, and every rank would wait for it.
fn count(comm: &SimpleCommunicator, n: usize) -> Count {
    match Count::try_from(n) {
        Ok(c) => c,
        Err(_) => {
            eprintln!("error: a message of {n} elements is more than one MPI collective can move");
            comm.abort(1)
        }
    }
}

/// Displacements of consecutive parts of `counts`.
fn displacements(comm: &SimpleCommunicator, counts: &[Count]) -> Vec<Count> {
    let mut at = 0usize;
    counts
        .iter()
        .map(|&c| {
            let d = count(comm, at);
            at += usize::try_from(c).unwrap_or(0);
            d
        })
        .collect()
}

impl RowSplit for MpiSplit<'_> {
    fn shards(&self) -> &[Range<usize>] {
        &self.shards
    }

    fn rank(&self) -> usize {
        self.rank
    }

    fn all_gather(&self, mine: &[f64], full: &mut [f64]) {
        let comm = SimpleCommunicator::world();
        let mut counts: Vec<Count> = vec![0; self.shards.len()];
        comm.all_gather_into(&count(&comm, mine.len()), &mut counts[..]);
        let displs = displacements(&comm, &counts);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        assert!(full.len() == total, "gathered {total} into {}", full.len());
        {
            let mut parts = PartitionMut::new(full, &counts[..], &displs[..]);
            comm.all_gather_varcount_into(mine, &mut parts);
        }
        self.traffic.gathers.fetch_add(1, Ordering::Relaxed);
        let others = (total - mine.len()) * std::mem::size_of::<f64>();
        self.traffic
            .gathered_bytes
            .fetch_add(others as u64, Ordering::Relaxed);
    }

    fn all_to_all(&self, outgoing: &[Vec<u64>]) -> Vec<Vec<u64>> {
        let comm = SimpleCommunicator::world();
        let send_counts: Vec<Count> = outgoing.iter().map(|o| count(&comm, o.len())).collect();
        let mut recv_counts: Vec<Count> = vec![0; send_counts.len()];
        comm.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let send: Vec<u64> = outgoing.concat();
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut recv = vec![0u64; total];
        let (send_displs, recv_displs) = (
            displacements(&comm, &send_counts),
            displacements(&comm, &recv_counts),
        );
        {
            let sent = Partition::new(&send[..], &send_counts[..], &send_displs[..]);
            let mut received = PartitionMut::new(&mut recv[..], &recv_counts[..], &recv_displs[..]);
            comm.all_to_all_varcount_into(&sent, &mut received);
        }
        let to_others: usize = outgoing
            .iter()
            .enumerate()
            .filter(|&(p, _)| p != self.rank)
            .map(|(_, o)| o.len() * std::mem::size_of::<u64>())
            .sum();
        self.traffic
            .exchanged_bytes
            .fetch_add(to_others as u64, Ordering::Relaxed);
        let mut at = 0;
        recv_counts
            .iter()
            .map(|&c| {
                let part = recv[at..at + c as usize].to_vec();
                at += c as usize;
                part
            })
            .collect()
    }
}

/// This rank's rows of the form factor matrix as the solvers' operator.
pub struct ShardOperator<'a> {
    matrix: &'a FormFactorMatrix,
    split: &'a MpiSplit<'a>,
}

impl<'a> ShardOperator<'a> {
    /// `matrix` holds the rows `split.owned()` (its other rows are empty).
    ///
    /// # Panics
    /// If the split does not cover the matrix's rows.
    pub fn new(matrix: &'a FormFactorMatrix, split: &'a MpiSplit<'a>) -> ShardOperator<'a> {
        let covered = split.shards().last().map_or(0, |s| s.end);
        assert!(
            covered == matrix.n(),
            "shards cover {covered} of {} rows",
            matrix.n()
        );
        ShardOperator { matrix, split }
    }
}

impl Operator for ShardOperator<'_> {
    fn n(&self) -> usize {
        self.matrix.n()
    }

    fn apply(&self, x: &[f64], out: &mut [f64]) {
        let mine: Vec<f64> = self
            .split
            .owned()
            .map(|i| self.matrix.row_dot(i, x))
            .collect();
        self.split.all_gather(&mine, out);
    }
}

impl RowOperator for ShardOperator<'_> {
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        self.matrix.row_dot(i, x)
    }

    fn row_entries(&self, i: usize) -> impl Iterator<Item = (u32, f64)> + '_ {
        let (cols, vals, _) = self.matrix.row(i);
        cols.iter().zip(vals).map(|(&j, &v)| (j, v as f64))
    }

    fn nnz(&self) -> usize {
        self.matrix.nnz()
    }

    fn split(&self) -> Option<&dyn RowSplit> {
        Some(self.split)
    }
}
