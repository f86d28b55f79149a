// make_container_seeds — writes the container fuzz target's seeds: tiny valid containers of the
// synthetic grid (3^3 and 4^3 points, a few meta-cells, small BBIO blocks so the trees have several
// blocks) with each compression. Usage: make_container_seeds OUT_DIR
#include <cstdio>
#include <filesystem>
#include <string>

#include "metacell/converters.hpp"
#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_container_seeds OUT_DIR\n");
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  int written = 0;
  for (int n : {3, 4}) {
    metacell::ConversionReport report;
    const metacell::TetMesh mesh = metacell::convert({"synthetic:" + std::to_string(n)}, {}, report);
    metacell::preprocess::Options options;
    options.metacell_cells = 12;
    options.bbio_nodes_per_block = 3;
    options.bbio_entries_per_block = 2;
    for (auto [compression, name] : {std::pair{metacell::format::Compression::none, "none"},
                                     std::pair{metacell::format::Compression::deflate, "deflate"},
                                     std::pair{metacell::format::Compression::zstd, "zstd"}}) {
      metacell::format::WriteOptions write;
      write.compression = compression;
      write.overwrite = true;
      metacell::format::Provenance provenance;
      provenance.sources = {"synthetic"};
      provenance.converter = "synthetic";
      provenance.creation_time = "2026-01-01T00:00:00Z";  // fixed: the seeds are reproducible
      metacell::preprocess::write_container(mesh, out / ("synthetic" + std::to_string(n) + "_" + name + ".hdf"), options,
                                            write, provenance);
      ++written;
    }
  }
  std::printf("make_container_seeds: %d containers in %s\n", written, out.c_str());
  return 0;
}
