// metacell/preprocess.hpp — meta-cells, BBIO trees and bounding boxes.
//
// Clusters the tets of a mesh into spatially compact meta-cells of roughly equal size (k-d
// partition of the vertices, cells assigned by vote), makes each self-contained, builds the BBIO
// tree of every field and writes the container.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "metacell/converters.hpp"
#include "metacell/format.hpp"

namespace metacell::preprocess {

enum class Partition { kd, morton };

struct Options {
  std::int64_t metacell_cells = 163840;  // target cells per meta-cell (spec §9)
  std::int64_t bbio_nodes_per_block = 63;
  std::int64_t bbio_entries_per_block = 256;
  Partition partition = Partition::kd;
  // Bytes the out-of-core passes may hold (sort runs, buffers) beyond the points and fields, which
  // stay in memory. The result does not depend on it.
  std::int64_t memory_bytes = std::int64_t{256} << 20;
  std::filesystem::path scratch_dir;  // empty: the output's folder
  std::function<void(const std::string& phase, double fraction)> progress;  // may be empty
};

struct Report {
  std::int64_t metacells = 0;
  std::int64_t stored_points = 0;
  std::int64_t distinct_points = 0;
  std::int64_t cells = 0;
  std::int64_t min_cells = 0, max_cells = 0;  // meta-cell size distribution
  double duplication_ratio = 0;               // stored / distinct points
  // Cells the paper's "marked duplicates" would add: per cell, the other meta-cells owning one
  // of its vertices (spec §9 says why they are not stored).
  std::int64_t marked_duplicate_cells = 0;
  std::int64_t boundary_face_candidates = 0;  // faces unmatched inside their meta-cell
  std::int64_t sort_runs = 0;                 // external-sort runs spilled to scratch
  double seconds_partition = 0;  // partition, vote, sort runs
  double seconds_faces = 0;      // merge pass: sizes and boundary-face candidates
  double seconds_write = 0;
};

// A per-process scratch directory inside `parent`, removed with everything in it on destruction.
// Creating one first removes the leftovers of dead processes on this host in `parent`.
class ScratchDir {
 public:
  explicit ScratchDir(const std::filesystem::path& parent);
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  std::filesystem::path file(const std::string& name);  // a fresh name inside
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int next_ = 0;
};

// Removes, in `dir`, scratch directories and container temporaries of dead processes on this
// host (what a SIGKILL leaves behind). Returns how many entries it removed.
std::int64_t remove_stale_scratch(const std::filesystem::path& dir);

// Tets spilled to a scratch file; append, close, then read as a TetSource (any number of times).
class TetFile {
 public:
  explicit TetFile(std::filesystem::path path);
  ~TetFile();  // removes the file
  TetFile(const TetFile&) = delete;
  TetFile& operator=(const TetFile&) = delete;
  void append(TetBatch tets);
  void close();
  TetSource source() const;
  std::int64_t size() const { return count_; }

 private:
  struct Writer;
  std::filesystem::path path_;
  std::unique_ptr<Writer> writer_;
  std::int64_t count_ = 0;
};

// Partitions `mesh` and writes the container to `out` (atomically).
Report write_container(const TetMesh& mesh, const std::filesystem::path& out, const Options& options,
                       const format::WriteOptions& write_options, const format::Provenance& provenance);

// The same, out of core: `vertices` holds the points and fields (its tets are ignored), `tets`
// streams the cells. Memory beyond the vertices stays within options.memory_bytes plus one
// meta-cell; scratch files go to options.scratch_dir and are gone when this returns or throws.
Report write_container(const TetMesh& vertices, const TetSource& tets, const std::filesystem::path& out,
                       const Options& options, const format::WriteOptions& write_options,
                       const format::Provenance& provenance);

// `passes` 1->8 refinements of streamed tets through scratch files; `vertices` gains the
// midpoints. The returned file holds the final tets.
std::unique_ptr<TetFile> refine_out_of_core(TetMesh& vertices, const TetSource& tets, int passes, ScratchDir& scratch);

// The BBIO tree over closed intervals [lo, hi] (one per meta-cell), blocked for I/O.
format::BBIOTree build_bbio(const std::vector<std::pair<double, double>>& intervals,
                            std::int64_t nodes_per_block, std::int64_t entries_per_block);

// Per tet: bit f set when the face opposite vertex f is shared by no other tet.
std::vector<std::uint8_t> boundary_faces(const std::vector<std::array<std::int64_t, 4>>& tets);

}  // namespace metacell::preprocess
