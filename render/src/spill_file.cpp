// spill_file.cpp — the scratch file: O_TMPFILE (or mkstemp and unlink), pwritev and preadv.
#include "spill_file.hpp"

#include <fcntl.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "metacell/render.hpp"

namespace metacell::render::detail {
namespace {

int open_unlinked(const std::filesystem::path& dir) {
#ifdef O_TMPFILE
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
#endif
  std::string name = (dir / "metacell-render-scratch-XXXXXX").string();
  const int fd2 = ::mkstemp(name.data());
  if (fd2 >= 0) ::unlink(name.c_str());
  return fd2;
}

std::vector<iovec> as_iovecs(std::span<const SpillPart> parts) {
  std::vector<iovec> v;
  for (const SpillPart& p : parts)
    if (!p.empty()) v.push_back({p.data(), p.size()});
  return v;
}

// preadv / pwritev until every byte moved; false on an error or an early end of file.
template <typename Io>
bool transfer_all(Io io, int fd, std::vector<iovec> v, std::uint64_t offset) {
  std::size_t first = 0;
  while (first < v.size()) {
    const int count = static_cast<int>(std::min<std::size_t>(v.size() - first, IOV_MAX));
    const ssize_t n = io(fd, v.data() + first, count, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    offset += static_cast<std::uint64_t>(n);
    for (auto left = static_cast<std::size_t>(n); left > 0;) {
      iovec& head = v[first];
      const std::size_t step = std::min(left, head.iov_len);
      head.iov_base = static_cast<std::byte*>(head.iov_base) + step;
      head.iov_len -= step;
      left -= step;
      if (head.iov_len == 0) ++first;
    }
    while (first < v.size() && v[first].iov_len == 0) ++first;
  }
  return true;
}

}  // namespace

SpillFile::SpillFile(const std::filesystem::path& dir, std::uint64_t limit) : limit_(limit), where_(dir.string()) {
  if (limit == 0) return;
  fd_ = open_unlinked(dir);
  writable_ = fd_ >= 0;
}

SpillFile::~SpillFile() {
  if (fd_ >= 0) ::close(fd_);
}

std::optional<SpillFile::Record> SpillFile::write(std::span<const SpillPart> parts) {
  if (!usable()) return std::nullopt;
  std::uint64_t bytes = 0;
  for (const SpillPart& p : parts) bytes += p.size();
  if (bytes > limit_ - end_) return std::nullopt;
  if (!transfer_all(::pwritev, fd_, as_iovecs(parts), end_)) {
    writable_ = false;  // a full disk, say: stop spilling, keep rendering
    return std::nullopt;
  }
  const Record r{end_, bytes};
  end_ += bytes;
  return r;
}

void SpillFile::read(const Record& record, std::span<const SpillPart> parts) const {
  std::uint64_t bytes = 0;
  for (const SpillPart& p : parts) bytes += p.size();
  errno = 0;
  if (bytes != record.bytes || fd_ < 0 || !transfer_all(::preadv, fd_, as_iovecs(parts), record.offset))
    throw RenderError("scratch file in " + where_ + ": reading " + std::to_string(record.bytes) + " bytes at " +
                      std::to_string(record.offset) + " failed" + (errno ? std::string(": ") + std::strerror(errno) : ""));
}

}  // namespace metacell::render::detail
