//! The MPI job this process belongs to: initialisation, rank and size.

use mpi::environment::Universe;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::Threading;

use super::DistributedError;

/// Whether the process was started by an MPI launcher (Open MPI's `mpirun`, MPICH's Hydra,
/// Slurm's PMI): the variables they set in every rank's environment.
pub fn launched_by_mpirun() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "PMI_RANK"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}

/// The job: MPI initialised (finalised when dropped) and its world communicator.
pub struct World {
    // Dropped last: finalises MPI.
    _universe: Universe,
    comm: SimpleCommunicator,
}

impl World {
    /// Initialises MPI. Only the thread that calls this talks to MPI; the pass's threads do
    /// not (`MPI_THREAD_FUNNELED`).
    pub fn init() -> Result<World, DistributedError> {
        let (universe, _) =
            mpi::initialize_with_threading(Threading::Funneled).ok_or(DistributedError::Init)?;
        let comm = universe.world();
        Ok(World {
            _universe: universe,
            comm,
        })
    }

    pub fn comm(&self) -> &SimpleCommunicator {
        &self.comm
    }

    /// This process's rank, `0..size`.
    pub fn rank(&self) -> usize {
        // MPI ranks are non-negative.
        usize::try_from(self.comm.rank()).unwrap_or(0)
    }

    /// How many processes the job has.
    pub fn size(&self) -> usize {
        usize::try_from(self.comm.size()).unwrap_or(1)
    }
}
