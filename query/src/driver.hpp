// The metacell-query run: host (rank 0) stabs the BBIO tree and hands out meta-cells, workers read
// and contour them into scratch files, the host welds and writes one surface per isovalue.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "metacell/format.hpp"

namespace metacell::query {

enum class Schedule { dynamic, fixed };  // fixed = "--schedule static": contiguous shares

struct DriverOptions {
  std::filesystem::path input;
  std::vector<double> isos;
  std::string field;               // empty: the container's first field
  std::filesystem::path output;
  format::IoMode io = format::IoMode::independent;
  Schedule schedule = Schedule::dynamic;
  std::filesystem::path scratch;   // empty: the output's folder
  std::filesystem::path stats;     // empty: no stats file
  bool normals = false;
  bool force = false;
  std::string test_fault;          // tests only: "kill" or "throw" in the first worker after one job
};

// OUT for one isovalue; OUT_<k>.EXT (k = position in the --iso list, from 0) for several.
std::vector<std::filesystem::path> output_paths(const std::filesystem::path& output, std::size_t isos);

// Collective over MPI_COMM_WORLD (MPI must be initialised). Every rank returns the same exit code:
// 0 done, 1 error (bad container, bad field, failed worker, I/O), 2 refused (existing output,
// unusable options).
int run_driver(const DriverOptions& options);

}  // namespace metacell::query
