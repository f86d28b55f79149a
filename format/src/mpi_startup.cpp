// Chooses Open MPI's lean point-to-point layer unless the user chose one.
//
// The drivers exchange only small control messages (job ids, reports, a final code); the bulk
// data go through MPI-IO and files. Open MPI's default start-up probes the UCX layer first, which
// costs ~0.2 s per run on this class of machine (0.55 s -> 0.35 s for an empty query with -np 2)
// and buys nothing for such messages. ob1 works on every transport Open MPI has (shared memory,
// TCP, ...), so the choice is safe on clusters; a user's OMPI_MCA_pml still wins.
#include <sched.h>
#include <unistd.h>

#include <cstdlib>

#include "metacell/format.hpp"

namespace metacell::format {

void prefer_lean_mpi_startup() {
  ::setenv("OMPI_MCA_pml", "ob1", /*overwrite=*/0);
}

// Open MPI pins each rank to one core by default when it starts at most two ranks. A query worker
// runs a reading and a marching thread, and the host welds on several threads, so the pin would
// put them all on one core (measured: the host's merge of five B2 surfaces 1.3-2.0 s pinned, 0.7-1.5 s
// not). Unless the user asked for a binding (mpirun --bind-to sets the variable below), the
// process may use every core it is allowed.
void release_default_core_binding() {
  if (std::getenv("OMPI_MCA_hwloc_base_binding_policy") != nullptr) return;
  if (std::getenv("OMPI_COMM_WORLD_SIZE") == nullptr) return;  // not started by mpirun
  const long cores = ::sysconf(_SC_NPROCESSORS_CONF);
  if (cores <= 1) return;
  cpu_set_t all;
  CPU_ZERO(&all);
  for (long c = 0; c < cores && c < CPU_SETSIZE; ++c) CPU_SET(static_cast<int>(c), &all);
  ::sched_setaffinity(0, sizeof all, &all);  // the kernel keeps it inside the allowed cpuset
}

}  // namespace metacell::format
