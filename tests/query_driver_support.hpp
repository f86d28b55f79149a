// Shared by the metacell-query end-to-end tests: a small container and an mpirun wrapper.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "metacell/format.hpp"
#include "metacell/preprocess.hpp"
#include "metacell/query.hpp"

namespace query_test {

namespace fs = std::filesystem;
namespace mq = metacell::query;
namespace mf = metacell::format;

inline const fs::path kBinary = fs::path(METACELL_BINARY_DIR) / "metacell-query";

// n^3 cubes on [-1, 1]^3, 6 Kuhn tets each, two fields: an off-centre ellipsoid field and a plane.
inline metacell::TetMesh make_grid_mesh(int n) {
  metacell::TetMesh mesh;
  const int np = n + 1;
  auto id = [np](int i, int j, int k) { return static_cast<std::int64_t>(i + np * (j + np * k)); };
  metacell::PointField f{"f", "", {}, true}, g{"g", "", {}, true};
  for (int k = 0; k < np; ++k)
    for (int j = 0; j < np; ++j)
      for (int i = 0; i < np; ++i) {
        const std::array<double, 3> p{-1 + 2.0 * i / n, -1 + 2.0 * j / n, -1 + 2.0 * k / n};
        mesh.points.push_back(p);
        f.values.push_back(p[0] * p[0] + 1.5 * p[1] * p[1] + 0.7 * p[2] * p[2] + 0.3 * p[0]);
        g.values.push_back(p[0] + 2 * p[1] + 3 * p[2]);
      }
  const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& perm : perms) {
          int c[3] = {i, j, k};
          std::array<std::int64_t, 4> tet{id(i, j, k), 0, 0, 0};
          for (int s = 0; s < 3; ++s) {
            ++c[perm[s]];
            tet[s + 1] = id(c[0], c[1], c[2]);
          }
          const auto& a = mesh.points[tet[0]];
          const auto& b = mesh.points[tet[1]];
          const auto& cc = mesh.points[tet[2]];
          const auto& d = mesh.points[tet[3]];
          if (metacell::signed_volume6(a, b, cc, d) < 0) std::swap(tet[2], tet[3]);
          mesh.tets.push_back(tet);
        }
  mesh.fields = {f, g};
  mesh.points_need_float64 = true;
  return mesh;
}

struct RunResult {
  int code = -1;
  std::string err;
};

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Runs mpirun from `dir` (stderr is kept in dir/stderr.txt); the MCA settings skip slow network probes.
inline RunResult run_query(const fs::path& dir, int ranks, const std::string& args) {
  const fs::path err = dir / "stderr.txt";
  const std::string command = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_pml=ob1 OMPI_MCA_btl=self,vader "
                              "OMPI_MCA_mtl=^ofi,psm2 OMPI_MCA_osc=^ucx "
                              "mpirun --oversubscribe -np " + std::to_string(ranks) + " " + kBinary.string() + " " +
                              args + " >/dev/null 2>" + err.string();
  const int status = std::system(command.c_str());
  RunResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.err = slurp(err);
  return r;
}

// The surface from every meta-cell of the container, welded in process.
inline mq::Surface reference_surface(const fs::path& container, const std::string& field, double iso) {
  mf::ContainerReader reader(container);
  const std::size_t slot = reader.field_index(field);
  std::vector<mq::SurfacePiece> pieces;
  for (std::int64_t m = 0; m < reader.info().metacells; ++m) pieces.push_back(mq::march(reader.read_metacell(m, {slot}), 0, iso));
  return mq::weld(pieces, reader.info().point_precision);
}

inline std::vector<fs::path> leftovers(const fs::path& dir) {
  std::vector<fs::path> hidden;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(".", 0) == 0) hidden.push_back(e.path());
  return hidden;
}

// A 16^3 grid (24,576 tets) in ~35 meta-cells of at most 700 tets.
inline void make_container(const fs::path& dir, const fs::path& container) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  metacell::preprocess::Options options;
  options.metacell_cells = 700;
  mf::Provenance provenance;
  provenance.sources = {"generated grid"};
  provenance.converter = "query tests";
  metacell::preprocess::write_container(make_grid_mesh(16), container, options, mf::WriteOptions{}, provenance);
}

}  // namespace query_test
