// Chooses Open MPI's lean point-to-point layer unless the user chose one.
//
// The drivers exchange only small control messages (job ids, reports, a final code); the bulk
// data go through MPI-IO and files. Open MPI's default start-up probes the UCX layer first, which
// costs ~0.2 s per run on this class of machine (0.55 s -> 0.35 s for an empty query with -np 2)
// and buys nothing for such messages. ob1 works on every transport Open MPI has (shared memory,
// TCP, ...), so the choice is safe on clusters; a user's OMPI_MCA_pml still wins.
#include <cstdlib>

#include "metacell/format.hpp"

namespace metacell::format {

void prefer_lean_mpi_startup() {
  ::setenv("OMPI_MCA_pml", "ob1", /*overwrite=*/0);
}

}  // namespace metacell::format
