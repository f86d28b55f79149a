#include "atomic_file.hpp"

#include "cleanup.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

namespace metacell::query {
namespace {

// Unique per process and per call, so concurrent writers (ranks, threads) never share a name.
std::filesystem::path temporary_name(const std::filesystem::path& target) {
  static std::atomic<unsigned> counter{0};
  const std::string name = "." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
                           std::to_string(counter++);
  return target.parent_path() / name;
}

}  // namespace

AtomicFile::AtomicFile(std::filesystem::path target, std::ios::openmode mode)
    : target_(std::move(target)), temporary_(temporary_name(target_)) {
  cleanup_slot_ = cleanup::add(temporary_);
  stream_.open(temporary_, mode | std::ios::out | std::ios::trunc);
  if (!stream_) {
    cleanup::forget(cleanup_slot_);
    throw std::runtime_error(target_.string() + ": cannot create " + temporary_.string());
  }
}

AtomicFile::~AtomicFile() {
  cleanup::forget(cleanup_slot_);
  if (committed_) return;
  stream_.close();
  std::error_code ignored;
  std::filesystem::remove(temporary_, ignored);
}

void AtomicFile::check_written() {
  if (stream_) return;
  const int reason = errno != 0 ? errno : EIO;
  throw std::runtime_error(target_.string() + ": cannot write " + temporary_.filename().string() + ": " +
                           std::strerror(reason));
}

void AtomicFile::commit() {
  stream_.flush();
  check_written();
  errno = 0;
  stream_.close();
  check_written();
  std::error_code error;
  std::filesystem::rename(temporary_, target_, error);
  if (error) throw std::runtime_error(target_.string() + ": cannot rename into place: " + error.message());
  committed_ = true;
  cleanup::forget(cleanup_slot_);
  cleanup_slot_ = -1;
}

}  // namespace metacell::query
