// A file written under a temporary name in its final folder and renamed into place on commit(),
// so a failed or interrupted write never leaves a partial output behind.
#pragma once

#include <filesystem>
#include <fstream>

namespace metacell::query {

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target, std::ios::openmode mode = std::ios::binary);
  ~AtomicFile();  // removes the temporary file unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ofstream& stream() { return stream_; }
  const std::filesystem::path& temporary() const { return temporary_; }
  void commit();  // flushes, checks for write errors, renames; throws std::runtime_error on failure
  // Throws (naming the file and the system's reason, e.g. "No space left on device") if a write
  // failed; call it right after large writes, while errno still tells why.
  void check_written();

 private:
  std::filesystem::path target_;
  std::filesystem::path temporary_;
  std::ofstream stream_;
  bool committed_ = false;
  int cleanup_slot_ = -1;  // removed by the signal handler if the process is killed mid-write
};

}  // namespace metacell::query
