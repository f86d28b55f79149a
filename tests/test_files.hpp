// Helpers shared by the test programs: a scratch folder per program, whole-file I/O, and the
// check that bad input raises an InputError naming the file.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <vector>

#include "metacell/converters.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace metacell::testing {

// Total signed volume of a tet mesh (positive when every tet is positively oriented).
inline double tets_volume(const TetMesh& mesh) {
  double total = 0;
  for (const auto& t : mesh.tets)
    total += signed_volume6(mesh.points[static_cast<std::size_t>(t[0])], mesh.points[static_cast<std::size_t>(t[1])],
                            mesh.points[static_cast<std::size_t>(t[2])], mesh.points[static_cast<std::size_t>(t[3])]) / 6.0;
  return total;
}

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

// Expects an InputError whose message names the file and contains every given fragment.
inline void expect_input_error(const std::function<void()>& action, const std::filesystem::path& file,
                               const std::vector<std::string>& fragments) {
  try {
    action();
    ADD_FAILURE() << "no InputError for " << file;
  } catch (const InputError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(file.filename().string()), std::string::npos) << message;
    for (const std::string& fragment : fragments)
      EXPECT_NE(message.find(fragment), std::string::npos) << "'" << fragment << "' not in: " << message;
  } catch (const std::exception& other) {
    ADD_FAILURE() << "wrong exception type for " << file << ": " << other.what();
  }
}

}  // namespace metacell::testing
