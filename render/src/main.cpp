// metacell-render: MPI volume rendering of a metacell container (see driver.cpp).
#include <mpi.h>

#include "metacell/format.hpp"

namespace metacell::render {
int run_driver(int argc, char** argv);
}

// No use_huge_pages here (the query driver's host welds in fresh memory and needs them): for the
// renderer they changed no time (B2, six views: 14.1 s either way) but raised a B2 renderer's
// peak RSS from ~210 to ~226 MB, and restarting the process cost ~40 ms of every run.
int main(int argc, char** argv) {
  metacell::format::reuse_freed_memory();
  metacell::format::prefer_lean_mpi_startup();
  MPI_Init(&argc, &argv);
  metacell::format::release_default_core_binding();
  const int code = metacell::render::run_driver(argc, argv);
  MPI_Finalize();
  return code;
}
