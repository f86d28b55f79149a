// spill_file.hpp — a scratch file for built meta-cells the cache evicts (internal).
//
// Reading a meta-cell again and building its faces cost a B2 renderer ~17 ms; reading the built
// arrays back from a scratch file costs ~2 ms (they stay in the page cache, which the process's
// resident memory does not count and the system may reclaim). The file is unlinked at once, so
// it disappears with the process however that ends, and it never grows past its limit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace metacell::render::detail {

using SpillPart = std::span<std::byte>;
template <typename T>
SpillPart spill_part(std::vector<T>& v) {
  return std::as_writable_bytes(std::span(v));
}

class SpillFile {
 public:
  struct Record {
    std::uint64_t offset = 0, bytes = 0;
  };
  // An unlinked file in `dir` taking at most `limit` bytes; limit 0, or a directory where no file
  // can be made, leaves it unusable (spilling only saves time).
  SpillFile(const std::filesystem::path& dir, std::uint64_t limit);
  ~SpillFile();
  SpillFile(const SpillFile&) = delete;
  SpillFile& operator=(const SpillFile&) = delete;

  bool usable() const { return fd_ >= 0 && writable_; }
  // Appends the parts back to back. nullopt when they would pass the limit, or when writing fails
  // (then nothing more is written; what was written stays readable).
  std::optional<Record> write(std::span<const SpillPart> parts);
  // Fills the parts (sized as written) from a record; throws RenderError naming the file.
  void read(const Record& record, std::span<const SpillPart> parts) const;
  std::uint64_t bytes() const { return end_; }

 private:
  int fd_ = -1;
  bool writable_ = false;
  std::uint64_t limit_ = 0, end_ = 0;
  std::string where_;  // the directory, for messages
};

}  // namespace metacell::render::detail
