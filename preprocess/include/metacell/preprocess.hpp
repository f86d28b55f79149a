// metacell/preprocess.hpp — meta-cells, BBIO trees and bounding boxes.
//
// Clusters the tets of a mesh into spatially compact meta-cells of roughly equal size (k-d
// partition of the vertices, cells assigned by vote), makes each self-contained, builds the BBIO
// tree of every field and writes the container.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "metacell/converters.hpp"
#include "metacell/format.hpp"

namespace metacell::preprocess {

struct Options {
  std::int64_t metacell_cells = 32768;  // target cells per meta-cell
  std::int64_t bbio_nodes_per_block = 63;
  std::int64_t bbio_entries_per_block = 256;
};

struct Report {
  std::int64_t metacells = 0;
  std::int64_t stored_points = 0;
  std::int64_t distinct_points = 0;
  std::int64_t cells = 0;
  std::int64_t min_cells = 0, max_cells = 0;  // meta-cell size distribution
  double duplication_ratio = 0;               // stored / distinct points
  double seconds_partition = 0, seconds_write = 0;
};

// Partitions `mesh` and writes the container to `out` (atomically).
Report write_container(const TetMesh& mesh, const std::filesystem::path& out, const Options& options,
                       const format::WriteOptions& write_options, const format::Provenance& provenance);

// The BBIO tree over closed intervals [lo, hi] (one per meta-cell), blocked for I/O.
format::BBIOTree build_bbio(const std::vector<std::pair<double, double>>& intervals,
                            std::int64_t nodes_per_block, std::int64_t entries_per_block);

// Per tet: bit f set when the face opposite vertex f is shared by no other tet.
std::vector<std::uint8_t> boundary_faces(const std::vector<std::array<std::int64_t, 4>>& tets);

}  // namespace metacell::preprocess
