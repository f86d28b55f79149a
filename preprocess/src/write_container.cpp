// In-memory preprocessing: k-d groups -> voted meta-cells -> container with BBIO trees.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "kd_partition.hpp"
#include "metacell/preprocess.hpp"

namespace metacell::preprocess {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// One meta-cell from the tets voted into it: local points are its tets' vertices in global-id order.
format::MetaCell make_metacell(const TetMesh& mesh, const std::vector<std::int64_t>& tet_ids,
                               const std::vector<std::uint8_t>& boundary) {
  format::MetaCell m;
  std::vector<std::int64_t> gids;
  gids.reserve(tet_ids.size() * 4);
  for (auto t : tet_ids)
    for (auto v : mesh.tets[static_cast<std::size_t>(t)]) gids.push_back(v);
  std::sort(gids.begin(), gids.end());
  gids.erase(std::unique(gids.begin(), gids.end()), gids.end());
  m.global_ids = gids;
  m.points.reserve(gids.size());
  for (auto g : gids) m.points.push_back(mesh.points[static_cast<std::size_t>(g)]);
  m.fields.resize(mesh.fields.size());
  for (std::size_t f = 0; f < mesh.fields.size(); ++f) {
    m.fields[f].reserve(gids.size());
    for (auto g : gids) m.fields[f].push_back(mesh.fields[f].values[static_cast<std::size_t>(g)]);
  }
  m.cells.reserve(tet_ids.size());
  for (auto t : tet_ids) {
    std::array<std::int32_t, 4> c{};
    for (int k = 0; k < 4; ++k) {
      const auto g = mesh.tets[static_cast<std::size_t>(t)][k];
      c[k] = static_cast<std::int32_t>(std::lower_bound(gids.begin(), gids.end(), g) - gids.begin());
    }
    m.cells.push_back(c);
    m.boundary_faces.push_back(boundary[static_cast<std::size_t>(t)]);
  }
  return m;
}

std::int64_t distinct_vertices(const TetMesh& mesh, const std::vector<std::int64_t>& tet_ids) {
  std::vector<std::int64_t> v;
  v.reserve(tet_ids.size() * 4);
  for (auto t : tet_ids) v.insert(v.end(), mesh.tets[static_cast<std::size_t>(t)].begin(), mesh.tets[static_cast<std::size_t>(t)].end());
  std::sort(v.begin(), v.end());
  return std::unique(v.begin(), v.end()) - v.begin();
}

}  // namespace

Report write_container(const TetMesh& mesh, const std::filesystem::path& out, const Options& options,
                       const format::WriteOptions& write_options, const format::Provenance& provenance) {
  const auto t0 = Clock::now();
  if (mesh.tets.empty()) throw format::FormatError(out.string() + ": the mesh has no tetrahedra");
  if (options.metacell_cells < 1) throw std::invalid_argument("metacell size must be at least one cell");
  for (const auto& f : mesh.fields)
    if (f.values.size() != mesh.points.size())
      throw std::invalid_argument("field " + f.name + " does not have one value per point");

  std::vector<char> used(mesh.points.size(), 0);
  for (const auto& t : mesh.tets)
    for (auto v : t) {
      if (v < 0 || static_cast<std::size_t>(v) >= mesh.points.size())
        throw std::invalid_argument("tet vertex index out of range");
      used[static_cast<std::size_t>(v)] = 1;
    }
  const auto distinct = static_cast<std::int64_t>(std::count(used.begin(), used.end(), 1));
  const auto ntets = static_cast<std::int64_t>(mesh.tets.size());
  const auto groups = static_cast<std::int32_t>((ntets + options.metacell_cells - 1) / options.metacell_cells);

  const auto group = kd_partition(mesh.points, used, groups);
  std::vector<std::vector<std::int64_t>> members(static_cast<std::size_t>(std::max(groups, 1)));
  for (std::int64_t t = 0; t < ntets; ++t)
    members[static_cast<std::size_t>(vote(mesh.tets[static_cast<std::size_t>(t)], group))].push_back(t);
  members.erase(std::remove_if(members.begin(), members.end(), [](const auto& m) { return m.empty(); }),
                members.end());
  const auto boundary = boundary_faces(mesh.tets);

  // Chunks of at most half the smallest meta-cell: a slice then decompresses < 2x its own bytes.
  std::int64_t min_cells = ntets, max_cells = 0, min_points = static_cast<std::int64_t>(mesh.points.size());
  for (const auto& m : members) {
    min_cells = std::min<std::int64_t>(min_cells, static_cast<std::int64_t>(m.size()));
    max_cells = std::max<std::int64_t>(max_cells, static_cast<std::int64_t>(m.size()));
    min_points = std::min(min_points, distinct_vertices(mesh, m));
  }
  format::Schema schema;
  schema.point_precision = mesh.points_need_float64 ? format::Precision::float64 : format::Precision::float32;
  for (const auto& f : mesh.fields)
    schema.fields.push_back({f.name, f.units, f.was_float64 ? format::Precision::float64 : format::Precision::float32});
  schema.chunk_cells = std::clamp<std::int64_t>(min_cells / 2, 64, 1 << 16);
  schema.chunk_points = std::clamp<std::int64_t>(min_points / 2, 64, 1 << 16);

  Report report;
  report.seconds_partition = seconds_since(t0);
  const auto t1 = Clock::now();
  format::ContainerWriter writer(out, schema, write_options);
  for (const auto& m : members) {
    const auto metacell = make_metacell(mesh, m, boundary);
    report.stored_points += static_cast<std::int64_t>(metacell.points.size());
    writer.append(metacell);
  }
  for (std::size_t f = 0; f < mesh.fields.size(); ++f) {
    std::vector<std::pair<double, double>> intervals;
    for (const auto& rec : writer.table()) intervals.emplace_back(rec.field_min[f], rec.field_max[f]);
    writer.set_index(f, build_bbio(intervals, options.bbio_nodes_per_block, options.bbio_entries_per_block));
  }
  writer.finish(provenance, distinct);
  report.seconds_write = seconds_since(t1);
  report.metacells = static_cast<std::int64_t>(members.size());
  report.distinct_points = distinct;
  report.cells = ntets;
  report.min_cells = min_cells;
  report.max_cells = max_cells;
  report.duplication_ratio = static_cast<double>(report.stored_points) / static_cast<double>(distinct);
  return report;
}

}  // namespace metacell::preprocess
