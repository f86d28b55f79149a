// Fixed-size records spilled to scratch files: buffered sequential writes and batched reads.
// Every I/O error (a full disk above all) throws with the file's name.
#pragma once

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace metacell::preprocess {

inline std::runtime_error io_error(const std::filesystem::path& file, const char* what) {
  return std::runtime_error(file.string() + ": " + what + ": " + std::strerror(errno));
}

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

template <class T>
class RecordWriter {
 public:
  explicit RecordWriter(std::filesystem::path path, std::size_t buffer_records = 1 << 15)
      : path_(std::move(path)), file_(std::fopen(path_.c_str(), "wb")) {
    if (!file_) throw io_error(path_, "cannot create scratch file");
    buffer_.reserve(buffer_records);
  }
  void push(const T& record) {
    buffer_.push_back(record);
    if (buffer_.size() == buffer_.capacity()) flush();
  }
  void append(std::span<const T> records) {
    for (const T& r : records) push(r);
  }
  // Flushes and closes; the file is complete afterwards.
  void close() {
    flush();
    if (file_ && std::fflush(file_.get()) != 0) throw io_error(path_, "cannot write scratch file");
    if (file_ && std::fclose(file_.release()) != 0) throw io_error(path_, "cannot write scratch file");
  }
  std::int64_t count() const { return count_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  void flush() {
    if (buffer_.empty()) return;
    if (std::fwrite(buffer_.data(), sizeof(T), buffer_.size(), file_.get()) != buffer_.size())
      throw io_error(path_, "cannot write scratch file");
    count_ += static_cast<std::int64_t>(buffer_.size());
    buffer_.clear();
  }
  std::filesystem::path path_;
  FilePtr file_;
  std::vector<T> buffer_;
  std::int64_t count_ = 0;
};

// Sequential reader with a bounded buffer.
template <class T>
class RecordReader {
 public:
  RecordReader(const std::filesystem::path& path, std::size_t buffer_records)
      : path_(path), file_(std::fopen(path.c_str(), "rb")), buffer_(std::max<std::size_t>(buffer_records, 1)) {
    if (!file_) throw io_error(path_, "cannot open scratch file");
  }
  // The next batch (empty at the end).
  std::span<const T> next() {
    const std::size_t n = std::fread(buffer_.data(), sizeof(T), buffer_.size(), file_.get());
    if (n < buffer_.size() && std::ferror(file_.get())) throw io_error(path_, "cannot read scratch file");
    return {buffer_.data(), n};
  }

 private:
  std::filesystem::path path_;
  FilePtr file_;
  std::vector<T> buffer_;
};

template <class T>
void for_each_batch(const std::filesystem::path& path, std::size_t buffer_records,
                    const std::function<void(std::span<const T>)>& fn) {
  RecordReader<T> reader(path, buffer_records);
  for (auto batch = reader.next(); !batch.empty(); batch = reader.next()) fn(batch);
}

}  // namespace metacell::preprocess
