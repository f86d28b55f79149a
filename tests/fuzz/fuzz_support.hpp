// fuzz_support.hpp — what every libFuzzer target shares: the fuzzer's bytes become a file with the
// extension the reader dispatches on (the readers take paths), in a scratch folder private to this
// process (in $TMPDIR when set, else /dev/shm, so a run does not wear a disk).
#pragma once

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace metacell::fuzz {

// METACELL_FUZZ_STRICT=1: an exception other than the reader's own error type is a finding.
inline bool strict() {
  static const bool on = [] {
    const char* v = std::getenv("METACELL_FUZZ_STRICT");
    return v && *v == '1';
  }();
  return on;
}

// Runs `action` on fuzzed input: refusing it with `Expected` is the expected outcome; any other
// exception is accepted unless strict(), where it aborts so that libFuzzer reports the input.
template <class Expected, class Action>
void refused_as(const char* expected_name, Action&& action) {
  try {
    action();
  } catch (const Expected&) {
  } catch (const std::exception& e) {
    if (strict()) {
      std::fprintf(stderr, "not a %s: %s\n", expected_name, e.what());
      std::abort();
    }
  }
}

// libFuzzer ends with _Exit (no atexit handlers), so each process removes the folders of earlier
// fuzz processes that are gone instead; the folders of running ones are left alone.
inline void remove_stale_scratch(const std::filesystem::path& base) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(base, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("metacell-fuzz-", 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + 14, nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) std::filesystem::remove_all(entry.path(), ec);
  }
}

inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    std::filesystem::path base = "/dev/shm";
    if (const char* tmp = std::getenv("TMPDIR"); tmp && *tmp) base = tmp;
    else if (!std::filesystem::is_directory(base)) base = std::filesystem::temp_directory_path();
    remove_stale_scratch(base);
    std::filesystem::path d = base / ("metacell-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes `bytes` to scratch_dir()/name and returns the path.
inline std::filesystem::path write_input(const std::string& name, std::string_view bytes) {
  const std::filesystem::path file = scratch_dir() / name;
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return file;
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Splits an input into two files: the first two bytes (little endian) give the first part's length
// (clamped), the rest is the second part. Used by the two-file formats (Plot3D xyz + q, .node + .ele).
struct TwoParts {
  std::string_view first, second;
};
inline TwoParts split_two(std::string_view bytes) {
  if (bytes.size() < 2) return {bytes, {}};
  std::size_t n = static_cast<unsigned char>(bytes[0]) | (static_cast<std::size_t>(static_cast<unsigned char>(bytes[1])) << 8);
  bytes.remove_prefix(2);
  n = std::min(n, bytes.size());
  return {bytes.substr(0, n), bytes.substr(n)};
}

}  // namespace metacell::fuzz
