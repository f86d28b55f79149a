// metacell-query: isosurfaces of a metacell container, in parallel with MPI.
//   mpirun -np N metacell-query FILE --iso V[,V...] -o OUT.ply [options]
#include <mpi.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <map>
#include <string>

#include "cleanup.hpp"
#include "driver.hpp"

namespace {

// Parses on every rank (argv is the same everywhere); only rank 0 speaks. Returns -1 to go on.
int parse(int argc, char** argv, int rank, metacell::query::DriverOptions& o) {
  using metacell::format::IoMode;
  using metacell::query::Schedule;
  CLI::App app{"Isosurfaces of a metacell container by marching tetrahedra over the active meta-cells.\n"
               "Rank 0 is the host (BBIO stabbing, scheduling, welding); the other ranks are workers.\n"
               "With several isovalues the outputs are OUT_<k>.EXT, k = position in the --iso list from 0."};
  std::string io = "independent", schedule = "dynamic";
  app.add_option("file", o.input, "metacell container (.hdf)")->required();
  app.add_option("--iso", o.isos, "isovalue(s), comma separated")->required()->delimiter(',');
  app.add_option("--field", o.field, "point field (default: the first)");
  app.add_option("-o,--output", o.output, "output surface (.ply or .vtp)")->required();
  app.add_option("--io", io, "MPI-IO mode of the workers' reads")->check(CLI::IsMember({"independent", "collective"}));
  app.add_option("--schedule", schedule, "dynamic: one meta-cell at a time to whoever asks; static: fixed shares")
      ->check(CLI::IsMember({"dynamic", "static"}));
  app.add_option("--scratch", o.scratch, "folder for the workers' piece files (default: the output's folder)");
  app.add_option("--stats", o.stats, "write run statistics (JSON) here");
  app.add_flag("--normals", o.normals, "write per-point normals (nx ny nz)");
  app.add_flag("--force", o.force, "overwrite existing outputs");
  app.add_option("--test-worker-fault", o.test_fault, "tests only")->group("")->check(CLI::IsMember({"kill", "throw"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (rank != 0) return e.get_exit_code() == 0 ? 0 : 2;
    return app.exit(e) == 0 ? 0 : 2;
  }
  o.io = io == "collective" ? IoMode::collective : IoMode::independent;
  o.schedule = schedule == "static" ? Schedule::fixed : Schedule::dynamic;
  if (o.io == IoMode::collective && o.schedule != Schedule::fixed) {
    if (rank == 0) std::cerr << "metacell-query: --io collective needs --schedule static\n";
    return 2;
  }
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  metacell::format::use_huge_pages(argv);
  metacell::format::reuse_freed_memory();
  metacell::format::prefer_lean_mpi_startup();
  MPI_Init(&argc, &argv);
  metacell::format::release_default_core_binding();
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  metacell::query::DriverOptions options;
  int code = parse(argc, argv, rank, options);
  if (code < 0) {
    metacell::query::cleanup::install_signal_handlers();
    code = metacell::query::run_driver(options);
  }
  MPI_Finalize();
  return code;
}
