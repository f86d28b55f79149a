// mapped_file.hpp — internal: a whole input file as bytes without copying it, for readers whose
// streaming pass must not hold the file in memory.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

namespace metacell::detail {

// A read-only memory map of a file (a plain read when the file cannot be mapped: pipes, special
// files). Mapped pages already read can be given back with release_before(): a pass over a big
// file then keeps its resident set flat; a page touched again is simply read again from the file.
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& file);  // InputError when it cannot be opened
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::string_view bytes() const { return {data_, size_}; }
  // Nothing before `offset` is needed for now (cheap: acts once a few MiB have been passed).
  void release_before(std::size_t offset);

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  void* map_ = nullptr;
  std::size_t released_ = 0;  // pages below were given back (rounded to pages)
  std::string copy_;          // the bytes when the file could not be mapped
};

}  // namespace metacell::detail
