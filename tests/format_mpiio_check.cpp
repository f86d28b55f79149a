// Run under mpirun: every meta-cell read through MPI-IO (independent and collective transfers) is
// bit-identical to the serial read. Exit 0 only when every rank agrees.
#include <mpi.h>

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "metacell/converters.hpp"
#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"

using namespace metacell;

namespace {

bool same(const format::MetaCell& a, const format::MetaCell& b) {
  auto bytes_equal = [](const auto& x, const auto& y) {
    return x.size() == y.size() && (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0);
  };
  if (!bytes_equal(a.points, b.points) || a.global_ids != b.global_ids || a.cells != b.cells ||
      a.boundary_faces != b.boundary_faces || a.fields.size() != b.fields.size())
    return false;
  for (std::size_t f = 0; f < a.fields.size(); ++f)
    if (!bytes_equal(a.fields[f], b.fields[f])) return false;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const std::filesystem::path path = argc > 1 ? argv[1] : "mpiio_check.hdf";
  int failures = 0;
  try {
    if (rank == 0) {
      std::filesystem::remove(path);
      ConversionReport report;
      const TetMesh mesh = convert({"synthetic:14"}, {}, report);
      preprocess::Options po;
      po.metacell_cells = 700;
      format::WriteOptions wo;
      preprocess::write_container(mesh, path, po, wo, {{"synthetic:14"}, "synthetic", "", "test", ""});
    }
    MPI_Barrier(MPI_COMM_WORLD);
    format::ContainerReader serial(path);
    const std::int64_t m = serial.info().metacells;
    for (auto mode : {format::IoMode::independent, format::IoMode::collective}) {
      format::ContainerReader parallel(path, {mode, MPI_COMM_WORLD});
      const std::int64_t rounds = (m + size - 1) / size;
      for (std::int64_t r = 0; r < rounds; ++r) {
        const std::int64_t id = r * size + rank;
        const bool mine = id < m;
        // Collective: every rank takes part in each round, the ones without work with nullopt.
        const auto got = parallel.read_metacell(mine ? std::optional<std::int64_t>(id) : std::nullopt);
        if (mine && !same(got, serial.read_metacell(id))) {
          std::fprintf(stderr, "rank %d: meta-cell %lld differs (%s)\n", rank, static_cast<long long>(id),
                       mode == format::IoMode::collective ? "collective" : "independent");
          ++failures;
        }
        if (!mine && !got.points.empty()) ++failures;
      }
      if (parallel.stab(0, 0.5) != serial.stab(0, 0.5)) ++failures;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rank %d: %s\n", rank, e.what());
    ++failures;
  }
  int total = 0;
  MPI_Allreduce(&failures, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0) std::printf("MPI-IO read check on %d ranks: %s\n", size, total == 0 ? "all meta-cells identical" : "FAILED");
  MPI_Finalize();
  return total == 0 ? 0 : 1;
}
