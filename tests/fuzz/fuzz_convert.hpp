// fuzz_convert.hpp — the mesh readers' fuzz targets all end here: metacell::convert() on the files,
// the whole pipeline a user's file goes through (reader, tetrahedralizer, point merging).
//
// Bad input must end in an exception. An InputError is the contract; with METACELL_FUZZ_STRICT=1 any
// other exception aborts (so the fuzzer reports it as a finding), otherwise it is accepted too.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <vector>

#include "metacell/converters.hpp"

namespace metacell::fuzz {

inline bool strict() {
  static const bool on = [] {
    const char* v = std::getenv("METACELL_FUZZ_STRICT");
    return v && *v == '1';
  }();
  return on;
}

inline void convert_quietly(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options = {}) {
  try {
    ConversionReport report;
    const TetMesh mesh = convert(inputs, options, report);
    // A mesh that came back must be what convert() promises: indices in range.
    const auto n = static_cast<std::int64_t>(mesh.points.size());
    for (const auto& tet : mesh.tets)
      for (std::int64_t v : tet)
        if (v < 0 || v >= n) {
          std::fprintf(stderr, "convert() returned a tet with point %lld of %lld\n", static_cast<long long>(v),
                       static_cast<long long>(n));
          std::abort();
        }
    for (const auto& field : mesh.fields)
      if (field.values.size() != mesh.points.size()) {
        std::fprintf(stderr, "convert() returned field %s with %zu values for %zu points\n", field.name.c_str(),
                     field.values.size(), mesh.points.size());
        std::abort();
      }
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    if (strict()) {
      std::fprintf(stderr, "not an InputError: %s\n", e.what());
      std::abort();
    }
  }
}

}  // namespace metacell::fuzz
