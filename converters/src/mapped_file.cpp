// mapped_file.cpp — read-only file maps whose consumed pages leave the resident set.
#include "mapped_file.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "metacell/converters.hpp"
#include "reader_support.hpp"

namespace metacell::detail {
namespace {

constexpr std::size_t kReleaseStep = std::size_t{8} << 20;  // give pages back in 8 MiB steps

std::size_t page_size() {
  static const auto page = static_cast<std::size_t>(sysconf(_SC_PAGE_SIZE));
  return page;
}

}  // namespace

MappedFile::MappedFile(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(file, "", "cannot open the file");
  struct stat info {};
  if (::fstat(fd, &info) == 0 && S_ISREG(info.st_mode) && info.st_size > 0) {
    void* map = ::mmap(nullptr, static_cast<std::size_t>(info.st_size), PROT_READ, MAP_PRIVATE, fd, 0);
    if (map != MAP_FAILED) {
      map_ = map;
      size_ = static_cast<std::size_t>(info.st_size);
      data_ = static_cast<const char*>(map);
      ::madvise(map_, size_, MADV_SEQUENTIAL);
    }
  }
  ::close(fd);
  if (map_ == nullptr) {
    copy_ = io::read_whole_file(file);
    data_ = copy_.data();
    size_ = copy_.size();
  }
}

MappedFile::~MappedFile() {
  if (map_ != nullptr) ::munmap(map_, size_);
}

void MappedFile::release_before(std::size_t offset) {
  if (map_ == nullptr) return;
  const std::size_t end = std::min(offset, size_) / page_size() * page_size();
  if (end < released_) released_ = end;  // a reader went back: its pages may be resident again
  if (end - released_ < kReleaseStep) return;
  ::madvise(static_cast<char*>(map_) + released_, end - released_, MADV_DONTNEED);
  released_ = end;
}

}  // namespace metacell::detail
