// Scratch files: a worker's surface pieces, written as it goes and read back by the host.
// Layout, native little-endian, one record per (meta-cell, isovalue):
//   "MCQP" | u32 iso index | i64 meta-cell | i64 tets scanned | u64 points | u64 triangles |
//   points x (i64 lo, i64 hi) keys | points x 3 f64 | points x f64 scalars | triangles x 3 i32
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

#include "metacell/query.hpp"

namespace metacell::query {

struct StoredPiece {
  std::uint32_t iso = 0;
  std::int64_t metacell = -1;
  SurfacePiece piece;
};

// Owns the file: it is removed when the writer is destroyed (normal end and failures alike) and,
// through the cleanup registry, when the process is killed.
class ScratchWriter {
 public:
  explicit ScratchWriter(std::filesystem::path path);
  ~ScratchWriter();
  ScratchWriter(const ScratchWriter&) = delete;
  ScratchWriter& operator=(const ScratchWriter&) = delete;

  void put(std::uint32_t iso, std::int64_t metacell, const SurfacePiece& piece);
  void close();  // flushes; throws std::runtime_error when the data did not reach the disk
  const std::filesystem::path& path() const { return path_; }

 private:
  void check_written() const;  // throws naming the file and the system's reason (a full disk)

  std::filesystem::path path_;
  std::ofstream out_;
  int cleanup_slot_ = -1;
};

// Reads every record; throws std::runtime_error naming the file and byte offset on damage.
std::vector<StoredPiece> read_scratch(const std::filesystem::path& path);

}  // namespace metacell::query
