// File helpers shared by the test programs: a scratch folder per test program, whole-file I/O.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace metacell::testing {

inline std::filesystem::path scratch_dir(const std::string& program) {
  const std::filesystem::path dir = std::filesystem::path(METACELL_BINARY_DIR) / "test-scratch" / program;
  std::filesystem::create_directories(dir);
  return dir;
}

inline std::string read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void write_file(const std::filesystem::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace metacell::testing
