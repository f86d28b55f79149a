// metacell-render: MPI volume rendering of a metacell container (see driver.cpp).
#include <mpi.h>

#include "metacell/format.hpp"

namespace metacell::render {
int run_driver(int argc, char** argv);
}

int main(int argc, char** argv) {
  metacell::format::use_huge_pages(argv);
  metacell::format::reuse_freed_memory();
  metacell::format::prefer_lean_mpi_startup();
  MPI_Init(&argc, &argv);
  metacell::format::release_default_core_binding();
  const int code = metacell::render::run_driver(argc, argv);
  MPI_Finalize();
  return code;
}
