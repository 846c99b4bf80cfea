//! How the rows of an operator are split over the processes of a job.
//!
//! In one process every row is here ([`Whole`]). Under MPI (`--features mpi`) each rank
//! holds a contiguous range of rows, its *shard*, and the solvers that can run distributed
//! (Jacobi and CG) compute their shard's part of each product and gather the rest from the
//! other ranks ([`RowSplit::all_gather`]); every scalar (a dot product, a norm) is then
//! computed by every rank from the same whole vectors in the same order, so a distributed
//! solve is bit-identical to one process. Gauss–Seidel and Southwell update one patch at a
//! time in patch order and do not run split.

use std::ops::Range;

/// The rows of an operator split into one contiguous range per process, in process order.
pub trait RowSplit: Sync {
    /// Every process's rows, in process order; together they are `0..n`.
    fn shards(&self) -> &[Range<usize>];

    /// This process's index into [`RowSplit::shards`].
    fn rank(&self) -> usize;

    /// `full` = the concatenation, in process order, of every process's `mine` (a
    /// collective: every process calls it, each with its own part).
    ///
    /// # Panics
    /// If `full` is not as long as all the parts together.
    fn all_gather(&self, mine: &[f64], full: &mut [f64]);

    /// Sends `outgoing[p]` to process `p` and returns what each process sent to this one,
    /// `incoming[p]` from process `p` (a collective).
    fn all_to_all(&self, outgoing: &[Vec<u64>]) -> Vec<Vec<u64>>;

    /// Whether more than one process holds rows.
    fn is_split(&self) -> bool {
        self.shards().len() > 1
    }

    /// This process's rows.
    fn owned(&self) -> Range<usize> {
        self.shards()[self.rank()].clone()
    }
}

/// Every row in this process.
#[derive(Clone, Debug)]
pub struct Whole([Range<usize>; 1]);

impl Whole {
    /// All `n` rows.
    pub fn new(n: usize) -> Whole {
        Whole([Range { start: 0, end: n }])
    }
}

impl RowSplit for Whole {
    fn shards(&self) -> &[Range<usize>] {
        &self.0
    }

    fn rank(&self) -> usize {
        0
    }

    fn all_gather(&self, mine: &[f64], full: &mut [f64]) {
        full.copy_from_slice(mine);
    }

    fn all_to_all(&self, outgoing: &[Vec<u64>]) -> Vec<Vec<u64>> {
        outgoing.to_vec()
    }
}

/// The same split restricted to the rows where `keep` holds, renumbered `0..` in order:
/// process `p` owns the kept rows of its shard (CG's unknowns are the patches with `ρ > 0`).
pub(crate) fn compact_shards(shards: &[Range<usize>], keep: &[bool]) -> Vec<Range<usize>> {
    let mut start = 0;
    shards
        .iter()
        .map(|s| {
            let len = keep[s.clone()].iter().filter(|&&k| k).count();
            let r = start..start + len;
            start += len;
            r
        })
        .collect()
}
