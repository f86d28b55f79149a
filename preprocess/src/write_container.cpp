// Out-of-core preprocessing (spec §9): partition the vertices (in memory), vote every tet into a
// meta-cell while streaming, external-sort the voted tets by meta-cell, then two sequential
// passes over the sorted tets: one finds the faces no tet of the same meta-cell shares (the only
// candidates for the mesh boundary), one writes the meta-cells with their boundary-face flags.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "external_sort.hpp"
#include "kd_partition.hpp"
#include "metacell/preprocess.hpp"

namespace metacell::preprocess {
namespace {

using Clock = std::chrono::steady_clock;
using Tet = std::array<std::int64_t, 4>;
using Face = std::array<std::uint32_t, 3>;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct VotedTet {
  std::uint32_t group;
  std::array<std::uint32_t, 4> v;
};
struct ByGroup {
  bool operator()(const VotedTet& a, const VotedTet& b) const { return a.group < b.group; }
};
using VotedSorter = ExternalSorter<VotedTet, ByGroup>;

// Calls fn(group, tets) once per meta-cell, in group order, from the sorted voted tets.
void for_each_metacell(VotedSorter& sorter, const std::function<void(std::uint32_t, const std::vector<Tet>&)>& fn) {
  std::vector<Tet> tets;
  std::uint32_t current = 0;
  sorter.for_each([&](const VotedTet& r) {
    if (!tets.empty() && r.group != current) {
      fn(current, tets);
      tets.clear();
    }
    current = r.group;
    tets.push_back({r.v[0], r.v[1], r.v[2], r.v[3]});
  });
  if (!tets.empty()) fn(current, tets);
}

Face face_key(const Tet& t, std::size_t opposite) {
  Face key{};
  for (std::size_t k = 0, n = 0; k < 4; ++k)
    if (k != opposite) key[n++] = static_cast<std::uint32_t>(t[k]);
  std::sort(key.begin(), key.end());
  return key;
}

// Per tet, bit f = the face opposite vertex f is shared by no other tet of the meta-cell (pass A
// computes them, pass B reads them back). A face sorts as one 64-bit word plus one 32-bit word:
// far cheaper than comparing vertex triples, and this sort is the merge pass's main cost.
std::vector<std::uint8_t> unmatched_bits(const std::vector<Tet>& tets) {
  struct Entry {
    std::uint64_t low_pair;  // the two smallest vertex ids
    std::uint32_t high;      // the largest
    std::uint32_t slot;      // tet * 4 + face
  };
  std::vector<Entry> faces;
  faces.reserve(tets.size() * 4);
  for (std::size_t t = 0; t < tets.size(); ++t)
    for (std::size_t f = 0; f < 4; ++f) {
      const Face key = face_key(tets[t], f);
      faces.push_back({std::uint64_t{key[0]} << 32 | key[1], key[2], static_cast<std::uint32_t>(t * 4 + f)});
    }
  std::sort(faces.begin(), faces.end(),
            [](const Entry& x, const Entry& y) { return x.low_pair != y.low_pair ? x.low_pair < y.low_pair : x.high < y.high; });
  std::vector<std::uint8_t> bits(tets.size(), 0);
  for (std::size_t i = 0; i < faces.size();) {
    std::size_t j = i + 1;
    while (j < faces.size() && faces[j].low_pair == faces[i].low_pair && faces[j].high == faces[i].high) ++j;
    if (j - i == 1) bits[faces[i].slot / 4] |= static_cast<std::uint8_t>(1u << (faces[i].slot % 4));
    i = j;
  }
  return bits;
}

std::vector<std::int64_t> sorted_vertex_ids(const std::vector<Tet>& tets) {
  std::vector<std::int64_t> ids;
  ids.reserve(tets.size() * 4);
  for (const auto& t : tets) ids.insert(ids.end(), t.begin(), t.end());
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  return ids;
}

struct FaceOrder {
  bool operator()(const Face& a, const Face& b) const { return a < b; }
};
using FaceSorter = ExternalSorter<Face, FaceOrder>;

// Faces seen exactly once over all meta-cells' unmatched faces: the mesh boundary.
std::vector<Face> faces_seen_once(FaceSorter& candidates) {
  std::vector<Face> once;
  Face previous{};
  std::int64_t run = 0;
  candidates.for_each([&](const Face& f) {
    if (run > 0 && f == previous) {
      ++run;
      return;
    }
    if (run == 1) once.push_back(previous);
    previous = f;
    run = 1;
  });
  if (run == 1) once.push_back(previous);
  return once;
}

// Global ids are the used points renumbered 0..Nd-1 in input order (spec I8); `original` maps
// them back (empty when every point is used).
// Reads exactly `count` bytes at a time from a scratch file of per-tet bytes.
class ByteCursor {
 public:
  explicit ByteCursor(const std::filesystem::path& path) : reader_(path, 1 << 16) {}
  void take(std::size_t count, std::vector<std::uint8_t>& out) {
    out.clear();
    while (out.size() < count) {
      if (at_ == batch_.size()) {
        batch_ = reader_.next();
        at_ = 0;
        if (batch_.empty()) throw std::runtime_error("scratch file of face flags ends early");
      }
      const std::size_t n = std::min(count - out.size(), batch_.size() - at_);
      out.insert(out.end(), batch_.begin() + static_cast<std::ptrdiff_t>(at_), batch_.begin() + static_cast<std::ptrdiff_t>(at_ + n));
      at_ += n;
    }
  }

 private:
  RecordReader<std::uint8_t> reader_;
  std::span<const std::uint8_t> batch_;
  std::size_t at_ = 0;
};

// `local_index` (one slot per global id) is working space: a meta-cell's local numbering.
format::MetaCell make_metacell(const TetMesh& vertices, const std::vector<std::uint32_t>& original, const std::vector<Tet>& tets,
                               const std::vector<std::uint8_t>& unmatched, const std::vector<Face>& boundary,
                               std::vector<std::uint32_t>& local_index) {
  format::MetaCell m;
  m.global_ids = sorted_vertex_ids(tets);
  const auto& gids = m.global_ids;
  std::vector<std::size_t> source(gids.size());
  for (std::size_t i = 0; i < gids.size(); ++i) source[i] = original.empty() ? static_cast<std::size_t>(gids[i]) : original[static_cast<std::size_t>(gids[i])];
  m.points.reserve(gids.size());
  for (auto p : source) m.points.push_back(vertices.points[p]);
  m.fields.resize(vertices.fields.size());
  for (std::size_t f = 0; f < vertices.fields.size(); ++f) {
    m.fields[f].reserve(gids.size());
    for (auto p : source) m.fields[f].push_back(vertices.fields[f].values[p]);
  }
  for (std::size_t i = 0; i < gids.size(); ++i) local_index[static_cast<std::size_t>(gids[i])] = static_cast<std::uint32_t>(i);
  m.cells.reserve(tets.size());
  for (const auto& t : tets) {
    std::array<std::int32_t, 4> c{};
    for (std::size_t k = 0; k < 4; ++k) c[k] = static_cast<std::int32_t>(local_index[static_cast<std::size_t>(t[k])]);
    m.cells.push_back(c);
  }
  m.boundary_faces.assign(tets.size(), 0);
  for (std::size_t t = 0; t < tets.size(); ++t)
    for (std::size_t f = 0; f < 4; ++f)
      if ((unmatched[t] >> f & 1u) && std::binary_search(boundary.begin(), boundary.end(), face_key(tets[t], f)))
        m.boundary_faces[t] |= static_cast<std::uint8_t>(1u << f);
  return m;
}

struct Scan {
  std::int64_t tets = 0;
  std::vector<char> used;
  Spacing spacing;  // for the k-d split's axis choice
};

void widen_spacing(const TetMesh& vertices, const Tet& t, Spacing& spacing) {
  for (std::size_t u = 0; u < 4; ++u)
    for (std::size_t v = u + 1; v < 4; ++v) {
      const auto& p = vertices.points[static_cast<std::size_t>(t[u])];
      const auto& q = vertices.points[static_cast<std::size_t>(t[v])];
      auto& hu = spacing[static_cast<std::size_t>(t[u])];
      auto& hv = spacing[static_cast<std::size_t>(t[v])];
      for (std::size_t a = 0; a < 3; ++a) {
        const auto d = static_cast<float>(std::abs(p[a] - q[a]));
        hu[a] = std::max(hu[a], d);
        hv[a] = std::max(hv[a], d);
      }
    }
}

// First pass: counts the tets, checks their ids, marks the points they use and measures the
// local cell size at every point (k-d partition only).
Scan scan_tets(const TetMesh& vertices, const TetSource& tets, bool with_spacing) {
  Scan scan;
  scan.used.assign(vertices.points.size(), 0);
  if (with_spacing) scan.spacing.assign(vertices.points.size(), {0.0f, 0.0f, 0.0f});
  const auto n = static_cast<std::int64_t>(vertices.points.size());
  tets([&](TetBatch batch) {
    for (const auto& t : batch)
      for (auto v : t) {
        if (v < 0 || v >= n) throw std::invalid_argument("tet " + std::to_string(scan.tets) + ": vertex index " + std::to_string(v) + " out of range");
        scan.used[static_cast<std::size_t>(v)] = 1;
      }
    if (with_spacing)
      for (const auto& t : batch) widen_spacing(vertices, t, scan.spacing);
    scan.tets += static_cast<std::int64_t>(batch.size());
  });
  return scan;
}

void progress(const Options& options, const char* phase, double fraction) {
  if (options.progress) options.progress(phase, fraction);
}

}  // namespace

Report write_container(const TetMesh& vertices, const TetSource& tets, const std::filesystem::path& out, const Options& options,
                       const format::WriteOptions& write_options, const format::Provenance& provenance) {
  const auto t0 = Clock::now();
  if (options.metacell_cells < 1) throw std::invalid_argument("metacell size must be at least one cell");
  if (vertices.points.size() >= (std::size_t{1} << 32)) throw std::invalid_argument("meshes of 2^32 points or more are not supported");
  for (const auto& f : vertices.fields)
    if (f.values.size() != vertices.points.size()) throw std::invalid_argument("field " + f.name + " does not have one value per point");
  ScratchDir scratch(options.scratch_dir.empty() ? out.parent_path() : options.scratch_dir);

  Scan scan = scan_tets(vertices, tets, options.partition == Partition::kd);
  if (scan.tets == 0) throw format::FormatError(out.string() + ": the mesh has no tetrahedra");
  const auto distinct = static_cast<std::int64_t>(std::count(scan.used.begin(), scan.used.end(), 1));
  const auto groups = static_cast<std::int32_t>((scan.tets + options.metacell_cells - 1) / options.metacell_cells);
  const auto group = options.partition == Partition::morton ? morton_partition(vertices.points, scan.used, groups)
                                                            : kd_partition(vertices.points, scan.used, groups, scan.spacing);
  Spacing().swap(scan.spacing);
  std::vector<std::uint32_t> compact, original;  // old -> new and new -> old ids, when some point is unused
  if (distinct < static_cast<std::int64_t>(vertices.points.size())) {
    compact.assign(vertices.points.size(), 0);
    original.reserve(static_cast<std::size_t>(distinct));
    for (std::size_t p = 0; p < scan.used.size(); ++p)
      if (scan.used[p]) {
        compact[p] = static_cast<std::uint32_t>(original.size());
        original.push_back(static_cast<std::uint32_t>(p));
      }
  }
  std::vector<char>().swap(scan.used);
  progress(options, "partition", 0.5);

  Report report;
  const auto sort_memory = static_cast<std::size_t>(std::max<std::int64_t>(options.memory_bytes, 2 << 20));
  VotedSorter sorter(scratch, "voted", sort_memory / 2);
  std::int64_t voted = 0;
  tets([&](TetBatch batch) {
    for (const auto& t : batch) {
      VotedTet r{static_cast<std::uint32_t>(vote(t, group)), {}};
      for (std::size_t k = 0; k < 4; ++k) r.v[k] = compact.empty() ? static_cast<std::uint32_t>(t[k]) : compact[static_cast<std::size_t>(t[k])];
      sorter.push(r);
    }
    voted += static_cast<std::int64_t>(batch.size());
    progress(options, "partition", 0.5 + 0.5 * static_cast<double>(voted) / static_cast<double>(scan.tets));
  });
  std::vector<std::uint32_t>().swap(compact);
  report.seconds_partition = seconds_since(t0);

  // Pass A: sizes, and the faces unmatched inside their meta-cell.
  const auto t1 = Clock::now();
  // The voted tets' merge and the face candidates share the sort budget.
  FaceSorter candidates(scratch, "faces", sort_memory / 2);
  RecordWriter<std::uint8_t> unmatched_file(scratch.file("unmatched"));
  std::vector<std::uint32_t> stamp(static_cast<std::size_t>(distinct), 0);  // reused by pass B as local numbering
  std::int64_t metacells = 0, min_cells = scan.tets, max_cells = 0, min_points = static_cast<std::int64_t>(vertices.points.size());
  for_each_metacell(sorter, [&](std::uint32_t own, const std::vector<Tet>& mc) {
    ++metacells;
    min_cells = std::min<std::int64_t>(min_cells, static_cast<std::int64_t>(mc.size()));
    max_cells = std::max<std::int64_t>(max_cells, static_cast<std::int64_t>(mc.size()));
    std::int64_t points = 0;  // distinct vertices, counted by stamping each with the meta-cell's number
    for (const auto& t : mc)
      for (auto v : t)
        if (stamp[static_cast<std::size_t>(v)] != static_cast<std::uint32_t>(metacells)) {
          stamp[static_cast<std::size_t>(v)] = static_cast<std::uint32_t>(metacells);
          ++points;
        }
    min_points = std::min(min_points, points);
    for (const auto& t : mc) {
      std::array<std::int32_t, 4> g{};
      for (std::size_t k = 0; k < 4; ++k) {
        g[k] = group[original.empty() ? static_cast<std::size_t>(t[k]) : original[static_cast<std::size_t>(t[k])]];
        // a copy per other group among the vertices, each counted once
        if (g[k] != static_cast<std::int32_t>(own) && std::find(g.begin(), g.begin() + static_cast<std::ptrdiff_t>(k), g[k]) == g.begin() + static_cast<std::ptrdiff_t>(k))
          ++report.marked_duplicate_cells;
      }
    }
    const std::vector<std::uint8_t> bits = unmatched_bits(mc);
    for (std::size_t t = 0; t < mc.size(); ++t)
      for (std::size_t f = 0; f < 4; ++f)
        if (bits[t] >> f & 1u) {
          candidates.push(face_key(mc[t], f));
          ++report.boundary_face_candidates;
        }
    unmatched_file.append(bits);
    progress(options, "faces", static_cast<double>(metacells) / std::max(groups, 1));
  });
  unmatched_file.close();
  const std::vector<Face> boundary = faces_seen_once(candidates);
  report.sort_runs = static_cast<std::int64_t>(sorter.runs() + candidates.runs());
  report.seconds_faces = seconds_since(t1);

  // Chunks of at most half the smallest meta-cell: a slice then decompresses < 2x its own bytes.
  format::Schema schema;
  schema.point_precision = vertices.points_need_float64 ? format::Precision::float64 : format::Precision::float32;
  for (const auto& f : vertices.fields)
    schema.fields.push_back({f.name, f.units, f.was_float64 ? format::Precision::float64 : format::Precision::float32});
  schema.chunk_cells = std::clamp<std::int64_t>(min_cells / 2, 64, 1 << 16);
  schema.chunk_points = std::clamp<std::int64_t>(min_points / 2, 64, 1 << 16);

  // Pass B: the meta-cells, in group order.
  const auto t2 = Clock::now();
  format::ContainerWriter writer(out, schema, write_options);
  std::int64_t written = 0;
  ByteCursor unmatched(unmatched_file.path());
  std::vector<std::uint8_t> bits;
  for_each_metacell(sorter, [&](std::uint32_t, const std::vector<Tet>& mc) {
    unmatched.take(mc.size(), bits);
    const auto metacell = make_metacell(vertices, original, mc, bits, boundary, stamp);
    report.stored_points += static_cast<std::int64_t>(metacell.points.size());
    writer.append(metacell);
    progress(options, "write", static_cast<double>(++written) / static_cast<double>(metacells));
  });
  for (std::size_t f = 0; f < vertices.fields.size(); ++f) {
    std::vector<std::pair<double, double>> intervals;
    for (const auto& rec : writer.table()) intervals.emplace_back(rec.field_min[f], rec.field_max[f]);
    writer.set_index(f, build_bbio(intervals, options.bbio_nodes_per_block, options.bbio_entries_per_block));
  }
  writer.finish(provenance, distinct);
  report.seconds_write = seconds_since(t2);
  report.metacells = metacells;
  report.distinct_points = distinct;
  report.cells = scan.tets;
  report.min_cells = min_cells;
  report.max_cells = max_cells;
  report.duplication_ratio = static_cast<double>(report.stored_points) / static_cast<double>(distinct);
  return report;
}

Report write_container(const TetMesh& mesh, const std::filesystem::path& out, const Options& options,
                       const format::WriteOptions& write_options, const format::Provenance& provenance) {
  return write_container(mesh, tets_of(mesh.tets), out, options, write_options, provenance);
}

}  // namespace metacell::preprocess
