// fuzz_convert.hpp — the mesh readers' fuzz targets all end here: the whole pipeline a user's file
// goes through in `metacell ingest` (the streaming path or convert(): reader, tetrahedralizer, point
// merging).
//
// Bad input must end in an exception. An InputError is the contract; with METACELL_FUZZ_STRICT=1 any
// other exception aborts (so the fuzzer reports it as a finding), otherwise it is accepted too.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <limits>
#include <optional>
#include <vector>

#include "fuzz_support.hpp"
#include "metacell/converters.hpp"

namespace metacell::fuzz {


[[noreturn]] inline void finding(const char* what, long long a, long long b, const char* entry) {
  std::fprintf(stderr, "%s returned %s %lld of %lld\n", entry, what, a, b);
  std::abort();
}

// The smallest and largest point index of the tets seen, and how many there were.
struct TetIndexRange {
  std::int64_t lowest = std::numeric_limits<std::int64_t>::max();
  std::int64_t highest = std::numeric_limits<std::int64_t>::min();
  std::int64_t tets = 0;
  void add(TetBatch batch) {
    for (const auto& tet : batch)
      for (std::int64_t v : tet) {
        lowest = std::min(lowest, v);
        highest = std::max(highest, v);
      }
    tets += static_cast<std::int64_t>(batch.size());
  }
};

// A mesh that came back must be what convert() promises: tet indices in range, one value per point
// in every field.
inline void check_mesh(const TetMesh& mesh, const TetIndexRange& range, const char* entry) {
  const auto n = static_cast<std::int64_t>(mesh.points.size());
  if (range.tets > 0 && range.lowest < 0) finding("a tet with point", range.lowest, n, entry);
  if (range.tets > 0 && range.highest >= n) finding("a tet with point", range.highest, n, entry);
  for (const auto& field : mesh.fields)
    if (field.values.size() != mesh.points.size())
      finding(("field " + field.name + " with values").c_str(), static_cast<long long>(field.values.size()), n, entry);
}

// As `metacell ingest` does: convert_streamed() first (the tets go to a sink, checked against the
// points it returns), convert() when it declines the input. Which readers stream is not assumed.
inline void convert_quietly(const std::vector<std::filesystem::path>& inputs, const ConvertOptions& options = {}) {
  refused_as<InputError>("InputError", [&] {
    ConversionReport report;
    TetIndexRange streamed_tets;
    const std::optional<TetMesh> streamed =
        convert_streamed(inputs, options, report, [&](TetBatch batch) { streamed_tets.add(batch); });
    if (streamed) {
      check_mesh(*streamed, streamed_tets, "convert_streamed()");
      return;
    }
    ConversionReport converted_report;
    const TetMesh mesh = convert(inputs, options, converted_report);
    TetIndexRange converted_tets;
    converted_tets.add(mesh.tets);
    check_mesh(mesh, converted_tets, "convert()");
  });
}

}  // namespace metacell::fuzz
