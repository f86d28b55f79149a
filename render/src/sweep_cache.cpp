// sweep_cache.cpp — a renderer's meta-cells between tiles: faces, per-view projection, a tile's faces.
#include "sweep_cache.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace metacell::render::detail {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

template <typename T>
std::size_t vector_bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

void grid_lookup(TileGrid& g) {
  g.column_of_x.assign(static_cast<std::size_t>(g.xs.back() - g.xs.front()), 0);
  for (int i = 0; i < g.columns(); ++i)
    for (int x = g.xs[static_cast<std::size_t>(i)]; x < g.xs[static_cast<std::size_t>(i) + 1]; ++x)
      g.column_of_x[static_cast<std::size_t>(x - g.xs.front())] = i;
  g.row_of_y.assign(static_cast<std::size_t>(g.ys.back() - g.ys.front()), 0);
  for (int j = 0; j < g.rows(); ++j)
    for (int y = g.ys[static_cast<std::size_t>(j)]; y < g.ys[static_cast<std::size_t>(j) + 1]; ++y)
      g.row_of_y[static_cast<std::size_t>(y - g.ys.front())] = j;
}

// Face entries bucketed by their smallest vertex; within a bucket sorted by (k1, k2, opposite).
// Everything the grouping needs is copied in, so it never looks a tet up at random.
struct FaceEntry {
  std::uint32_t k1, k2;
  std::uint32_t opposite;  // the holding tet's fourth vertex
  std::uint32_t tag;       // kFlatTag | kBoundaryTag | (the tet's zero-opacity interval + 1) << 2
  bool operator<(const FaceEntry& o) const {
    if (k1 != o.k1) return k1 < o.k1;
    if (k2 != o.k2) return k2 < o.k2;
    return opposite < o.opposite;
  }
};
constexpr std::uint32_t kFlatTag = 1;      // the tet has zero volume
constexpr std::uint32_t kBoundaryTag = 2;  // BoundaryFaces flags the face: no other cell holds it

void add_holder(SeamState& state, std::size_t holders, bool nonflat, std::int32_t metacell) {
  state.holders = static_cast<std::uint8_t>(std::min<std::size_t>(2, state.holders + holders));
  if (!nonflat) return;
  for (auto& slot : state.nonflat)
    if (slot < 0 || slot == metacell) {
      slot = metacell;
      return;
    }
}

PointPixels point_pixels(const Vec3& q, const TileGrid& g) {
  if (!(q[2] > 1e-12)) return {0, 0, 0, 0, true};
  const std::array<int, 4> px = covered_pixels(q[0], q[1], q[0], q[1]);
  const auto cx = [&](int v) { return static_cast<std::int16_t>(std::clamp(v, g.xs.front() - 1, g.xs.back())); };
  const auto cy = [&](int v) { return static_cast<std::int16_t>(std::clamp(v, g.ys.front() - 1, g.ys.back())); };
  return {cx(px[0]), cy(px[1]), cx(px[2]), cy(px[3]), false};
}

// A face's pixel box (min and max over its points); `eye` if a point reaches the eye plane.
[[gnu::always_inline]] inline PointPixels face_pixels(const SweepMetaCell& m, std::size_t face) {
  const std::array<std::uint32_t, 4> v = m.face_vertices[face];
  const PointPixels& a = m.pixels[v[0]];
  const PointPixels& b = m.pixels[v[1]];
  const PointPixels& c = m.pixels[v[2]];
  return {std::min({a.x0, b.x0, c.x0}), std::min({a.y0, b.y0, c.y0}), std::max({a.x1, b.x1, c.x1}),
          std::max({a.y1, b.y1, c.y1}), a.eye || b.eye || c.eye};
}

// Whether a pixel box reaches the tile. An empty box (no pixel centre between the points) reaches none.
bool box_reaches(const PointPixels& p, const Tile& t) {
  if (p.eye) return true;
  return p.x0 <= p.x1 && p.y0 <= p.y1 && p.x0 < t.x1 && p.x1 >= t.x0 && p.y0 < t.y1 && p.y1 >= t.y0;
}

// The nearest depth of a face's vertices in the current view.
double face_near(const SweepMetaCell& m, std::size_t face) {
  const std::array<std::uint32_t, 4> v = m.face_vertices[face];
  return std::min({m.depth[v[0]], m.depth[v[1]], m.depth[v[2]]});
}

// Where the scratch file goes: the option, else the system's temporary directory (TMPDIR naming
// no directory falls back to /tmp: spilling only saves time).
std::filesystem::path spill_directory(const RenderOptions& options) {
  if (!options.spill_dir.empty()) return options.spill_dir;
  std::error_code error;
  std::filesystem::path dir = std::filesystem::temp_directory_path(error);
  return error ? std::filesystem::path("/tmp") : dir;
}

// Screen distance (pixels) between a meta-cell's projected box and a tile; 0 if they overlap.
double box_tile_gap(const ProjectedBox& b, const Tile& t) {
  if (b.behind_eye) return 0;
  const double dx = std::max({0.0, t.x0 - b.x1, b.x0 - t.x1}), dy = std::max({0.0, t.y0 - b.y1, b.y0 - t.y1});
  return std::max(dx, dy);
}

}  // namespace

ZeroOpacity::ZeroOpacity(const TransferFunction& tf) {
  const auto& x = tf.opacity_x;
  const auto& tau = tf.opacity;
  if (x.empty()) return;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (tau.front() == 0) add(-kInf, x.front());
  for (std::size_t i = 0; i + 1 < x.size(); ++i)
    if (tau[i] == 0 && tau[i + 1] == 0) add(x[i], x[i + 1]);
  if (tau.back() == 0) add(x.back(), kInf);
}

void ZeroOpacity::add(double a, double b) {
  if (!intervals_.empty() && intervals_.back().second == a) intervals_.back().second = b;
  else intervals_.emplace_back(a, b);
}

std::array<int, 4> covered_pixels(double x0, double y0, double x1, double y1) {
  const auto lo = [](double v) { return static_cast<int>(std::clamp(std::ceil(v - 0.5 - kPixelMargin), -1e9, 1e9)); };
  const auto hi = [](double v) { return static_cast<int>(std::clamp(std::floor(v - 0.5 + kPixelMargin), -1e9, 1e9)); };
  return {lo(x0), lo(y0), hi(x1), hi(y1)};
}

Tile TileGrid::tile(std::size_t index) const {
  const auto i = index % static_cast<std::size_t>(columns()), j = index / static_cast<std::size_t>(columns());
  return {xs[i], ys[j], xs[i + 1], ys[j + 1]};
}

TileGrid uniform_grid(int width, int height, int tiles_x, int tiles_y) {
  const std::vector<Tile> tiles = make_tiles(width, height, tiles_x, tiles_y);
  TileGrid g;
  for (const Tile& t : tiles) {
    if (t.y0 == 0) g.xs.push_back(t.x0);
    if (t.x0 == 0) g.ys.push_back(t.y0);
  }
  g.xs.push_back(width);
  g.ys.push_back(height);
  grid_lookup(g);
  return g;
}

TileGrid single_tile_grid(const Tile& tile) {
  TileGrid g;
  g.xs = {tile.x0, tile.x1};
  g.ys = {tile.y0, tile.y1};
  grid_lookup(g);
  return g;
}

std::size_t SeamRegistry::hash(const std::array<std::uint32_t, 3>& k) {
  std::uint64_t h = (std::uint64_t{k[0]} << 32 | k[1]) * 0x9e3779b97f4a7c15ull ^ std::uint64_t{k[2]} * 0xc2b2ae3d27d4eb4full;
  h ^= h >> 29;  // the table masks low bits: mix the high ones down
  h *= 0xbf58476d1ce4e5b9ull;
  return static_cast<std::size_t>(h ^ (h >> 32));
}

std::uint32_t SeamRegistry::index(const FaceKey& key) {
  std::array<std::uint32_t, 3> k;
  for (std::size_t i = 0; i < 3; ++i) {
    if (key[i] < 0 || key[i] > std::int64_t{0xffffffff})
      throw RenderError("global point id " + std::to_string(key[i]) + " does not fit the renderer's 32-bit seam keys");
    k[i] = static_cast<std::uint32_t>(key[i]);
  }
  if (20 * (states_.size() + 1) > 17 * slots_.size()) grow();  // load <= 0.85: doubling costs old + new at once
  const std::size_t mask = slots_.size() - 1;
  for (std::size_t i = hash(k) & mask;; i = (i + 1) & mask) {
    Slot& slot = slots_[i];
    if (slot.value == kNoSeam) {
      slot = {k, static_cast<std::uint32_t>(states_.size())};
      states_.emplace_back();
      return slot.value;
    }
    if (slot.key == k) return slot.value;
  }
}

void SeamRegistry::grow() {
  std::vector<Slot> old = std::move(slots_);
  slots_.assign(std::max<std::size_t>(1024, 2 * old.size()), Slot{});
  const std::size_t mask = slots_.size() - 1;
  for (const Slot& s : old) {
    if (s.value == kNoSeam) continue;
    std::size_t i = hash(s.key) & mask;
    while (slots_[i].value != kNoSeam) i = (i + 1) & mask;
    slots_[i] = s;
  }
}

std::size_t SweepMetaCell::bytes() const {
  std::size_t field_bytes = 0;
  for (const auto& f : cell.fields) field_bytes += vector_bytes(f);
  return sizeof(*this) + vector_bytes(cell.points) + vector_bytes(cell.global_ids) + vector_bytes(cell.cells) +
         vector_bytes(cell.boundary_faces) + field_bytes + vector_bytes(flat) + face_vertices.bytes() +
         vector_bytes(face_flags) + vector_bytes(block_seam_mask) + vector_bytes(block_seam_start) + vector_bytes(seam_ids) +
         vector_bytes(depth) + vector_bytes(pixels) + vector_bytes(block_pixels);
}

void build_faces(SweepMetaCell& m, SeamRegistry& seams, bool first_read, std::vector<std::uint32_t>& seam_memo,
                 const ZeroOpacity* zero) {
  if (first_read) seam_memo.clear();
  std::size_t memo_next = 0;
  const auto& tets = m.cell.cells;
  const std::size_t n = tets.size(), points = m.cell.points.size();
  if (n >= (std::size_t{1} << 30)) throw RenderError("meta-cell " + std::to_string(m.id) + ": too many cells to render");
  flag_flat_tets(m);
  thread_local std::vector<std::int32_t> zone;  // per tet: the zero interval holding its scalars, or -1
  zone.assign(n, -1);
  const std::vector<double>& scalar = m.cell.fields[0];
  if (zero)
    for (std::size_t c = 0; c < n; ++c) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int k = 0; k < 4; ++k) {
        const auto v = static_cast<std::size_t>(tets[c][static_cast<std::size_t>(k)]);
        lo = std::min(lo, scalar[v]);
        hi = std::max(hi, scalar[v]);
      }
      zone[c] = zero->interval_of(lo, hi);
    }
  // Counting sort by the smallest vertex, then a small sort per bucket. Each tet's vertices are
  // sorted once: the face opposite its smallest vertex starts at the second smallest, the other
  // three at the smallest. Buffers are kept per thread (fresh megabytes page-fault every read).
  thread_local std::vector<std::array<std::uint32_t, 4>> sorted;  // per tet: local ids, ascending
  thread_local std::vector<std::uint8_t> opposite;               // per tet: 2 bits per sorted slot
  thread_local std::vector<std::uint32_t> start;
  thread_local std::vector<FaceEntry> entries;
  sorted.resize(n);
  opposite.resize(n);
  start.assign(points + 1, 0);
  for (std::size_t c = 0; c < n; ++c) {
    std::array<std::uint64_t, 4> v;  // local id << 2 | slot in the tet
    for (std::uint32_t k = 0; k < 4; ++k) v[k] = std::uint64_t{static_cast<std::uint32_t>(tets[c][k])} << 2 | k;
    const auto order = [&](std::size_t i, std::size_t j) {
      if (v[i] > v[j]) std::swap(v[i], v[j]);
    };
    order(0, 1), order(2, 3), order(0, 2), order(1, 3), order(1, 2);
    std::uint8_t slots = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      sorted[c][k] = static_cast<std::uint32_t>(v[k] >> 2);
      slots = static_cast<std::uint8_t>(slots | (v[k] & 3) << (2 * k));
    }
    opposite[c] = slots;
    start[sorted[c][0] + 1] += 3;
    start[sorted[c][1] + 1] += 1;
  }
  for (std::size_t i = 0; i < points; ++i) start[i + 1] += start[i];
  entries.resize(4 * n);
  const bool with_boundary = m.cell.boundary_faces.size() == n;
  {
    thread_local std::vector<std::uint32_t> fill;
    fill.assign(start.begin(), start.end() - 1);
    for (std::size_t c = 0; c < n; ++c) {
      const auto& s = sorted[c];
      const std::uint32_t tet_tag = static_cast<std::uint32_t>(zone[c] + 1) << 2 | (m.flat[c] ? kFlatTag : 0);
      const std::uint8_t boundary = with_boundary ? m.cell.boundary_faces[c] : 0;
      const auto tag = [&](std::size_t dropped) {  // bit f of BoundaryFaces: the face opposite slot f
        return tet_tag | (((boundary >> ((opposite[c] >> (2 * dropped)) & 3u)) & 1u) ? kBoundaryTag : 0);
      };
      entries[fill[s[1]]++] = {s[2], s[3], s[0], tag(0)};
      entries[fill[s[0]]++] = {s[2], s[3], s[1], tag(1)};
      entries[fill[s[0]]++] = {s[1], s[3], s[2], tag(2)};
      entries[fill[s[0]]++] = {s[1], s[2], s[3], tag(3)};
    }
  }
  m.face_vertices.reset(points, 2 * n + 16);
  m.face_flags.clear();
  m.face_flags.reserve(2 * n + 16);
  m.block_seam_mask.clear();
  m.block_seam_start.clear();
  m.seam_ids.clear();
  // The face (k0, k1, k2) and the fourth vertex of the tet projecting it, which orients it.
  const auto add_face = [&](std::uint32_t k0, const FaceEntry& e, std::uint32_t seam, bool shared) {
    const std::size_t index = m.face_flags.size();
    if (index % kFaceBlock == 0) {
      m.block_seam_mask.push_back(0);
      m.block_seam_start.push_back(static_cast<std::uint32_t>(m.seam_ids.size()));
    }
    if (seam != kNoSeam) {
      m.block_seam_mask.back() |= std::uint64_t{1} << (index % kFaceBlock);
      m.seam_ids.push_back(seam);
    }
    m.face_vertices.push({k0, e.k1, e.k2, e.opposite});
    m.face_flags.push_back(seam == kNoSeam && shared ? SweepMetaCell::kShared : 0);
  };
  const auto metacell = static_cast<std::int32_t>(m.id);
  for (std::size_t k0 = 0; k0 < points; ++k0) {
    const auto begin = entries.begin() + start[k0], end = entries.begin() + start[k0 + 1];
    std::sort(begin, end);
    for (auto group = begin; group != end;) {
      auto next = group;
      const FaceEntry* first_nonflat = nullptr;
      bool any_flat = false;
      while (next != end && next->k1 == group->k1 && next->k2 == group->k2) {
        if (next->tag & kFlatTag) any_flat = true;
        else if (!first_nonflat) first_nonflat = &*next;
        ++next;
      }
      const auto holders = static_cast<std::size_t>(next - group);
      // A face one tet here holds may have its other side in another meta-cell: counted by key
      // over the meta-cells read (as a single tile's sweep counts them). Only the mesh boundary is
      // known in advance (BoundaryFaces: no other cell anywhere holds the face).
      const bool mesh_boundary = holders == 1 && !any_flat && (group->tag & kBoundaryTag) != 0;
      std::uint32_t seam = kNoSeam;
      if ((holders == 1 || any_flat) && !mesh_boundary) {
        if (first_read) {
          seam = seams.index({m.cell.global_ids[k0], m.cell.global_ids[group->k1], m.cell.global_ids[group->k2]});
          seam_memo.push_back(seam);
          add_holder(seams[seam], holders, first_nonflat != nullptr, metacell);
          seams.touch();
        } else {
          if (memo_next >= seam_memo.size()) throw RenderError("meta-cell " + std::to_string(m.id) + ": its seam faces changed between reads");
          seam = seam_memo[memo_next++];
        }
      }
      const bool hidden = holders == 2 && seam == kNoSeam && (group->tag >> 2) > 0 &&
                          (group->tag >> 2) == ((group + 1)->tag >> 2);
      if (first_nonflat && !hidden) add_face(static_cast<std::uint32_t>(k0), *first_nonflat, seam, holders >= 2);
      group = next;
    }
  }
  m.face_vertices.shrink_to_fit();
  m.face_flags.shrink_to_fit();
  m.seam_ids.shrink_to_fit();
  // Global ids, boundary flags and the tets served only to build the faces: the cache holds more
  // without them (the tets come back for a view whose eye reaches the meta-cell).
  release(m.cell.global_ids);
  release(m.cell.boundary_faces);
  release(m.cell.cells);
  release(m.flat);
}

void flag_flat_tets(SweepMetaCell& m) {
  const auto& tets = m.cell.cells;
  m.flat.assign(tets.size(), 0);
  for (std::size_t c = 0; c < tets.size(); ++c) {
    std::array<Vec3, 4> p;
    for (std::size_t k = 0; k < 4; ++k) p[k] = m.cell.points[static_cast<std::size_t>(tets[c][k])];
    m.flat[c] = zero_volume(p) ? 1 : 0;
  }
}

void project_for_view(SweepMetaCell& m, const View& view, const TileGrid& grid, std::uint64_t serial) {
  m.view_serial = serial;
  m.depth.resize(m.cell.points.size());
  m.pixels.resize(m.cell.points.size());
  m.reaches_eye = false;
  for (std::size_t i = 0; i < m.depth.size(); ++i) {
    const Vec3 q = view.project(m.cell.points[i]);
    m.depth[i] = q[2];
    m.pixels[i] = point_pixels(q, grid);
    if (m.pixels[i].eye) m.reaches_eye = true;
  }
  // The union box of each run of kFaceBlock faces: faces come in order of their smallest vertex,
  // which follows the mesh's point order, so a run is compact and most runs miss a given tile.
  m.block_pixels.clear();
  for (std::size_t begin = 0; begin < m.face_count(); begin += kFaceBlock) {
    PointPixels box{std::numeric_limits<std::int16_t>::max(), std::numeric_limits<std::int16_t>::max(),
                    std::numeric_limits<std::int16_t>::min(), std::numeric_limits<std::int16_t>::min(), false};
    for (std::size_t f = begin; f < std::min(begin + kFaceBlock, m.face_count()); ++f) {
      const PointPixels p = face_pixels(m, f);
      if (p.x0 > p.x1 || p.y0 > p.y1) continue;  // reaches no pixel
      box = {std::min(box.x0, p.x0), std::min(box.y0, p.y0), std::max(box.x1, p.x1), std::max(box.y1, p.y1), box.eye || p.eye};
    }
    m.block_pixels.push_back(box);
  }
}

void faces_for_tile(const SweepMetaCell& m, const TileGrid& grid, std::size_t tile, std::vector<std::uint32_t>& out,
                    std::vector<double>& later_near) {
  const Tile t = grid.tile(tile);
  thread_local std::vector<std::pair<double, std::uint32_t>> found;
  found.clear();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t block = 0; block < m.block_pixels.size(); ++block) {
    if (!box_reaches(m.block_pixels[block], t)) continue;
    const std::size_t end = std::min((block + 1) * kFaceBlock, m.face_count());
    for (std::size_t f = block * kFaceBlock; f < end; ++f)
      if (box_reaches(face_pixels(m, f), t)) {
        const double near = face_near(m, f);
        lo = std::min(lo, near);
        hi = std::max(hi, near);
        found.emplace_back(near, static_cast<std::uint32_t>(f));
      }
  }
  out.resize(found.size());
  later_near.resize(found.size());
  // Roughly by nearest depth: a counting sort into depth buckets (a full sort of every tile's faces
  // cost more than projecting them). Forced compositing needs only a bound below every face still
  // to come, which the exact suffix minimum gives whatever the order within a bucket.
  const std::size_t buckets = std::clamp<std::size_t>(found.size() / 8, 1, 4096);
  const double scale = hi > lo ? static_cast<double>(buckets) / (hi - lo) : 0.0;
  const auto bucket_of = [&](double near) {
    return std::min(buckets - 1, static_cast<std::size_t>(std::max(0.0, (near - lo) * scale)));
  };
  thread_local std::vector<std::uint32_t> start;
  start.assign(buckets + 1, 0);
  for (const auto& entry : found) ++start[bucket_of(entry.first) + 1];
  for (std::size_t k = 0; k < buckets; ++k) start[k + 1] += start[k];
  for (const auto& entry : found) {
    const std::uint32_t position = start[bucket_of(entry.first)]++;
    out[position] = entry.second;
    later_near[position] = entry.first;
  }
  for (std::size_t p = later_near.size(); p-- > 1;) later_near[p - 1] = std::min(later_near[p - 1], later_near[p]);
}

ProjectedBox project_box(const format::Bounds& b, const View& view) {
  ProjectedBox box{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                   -std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), false};
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p{(corner & 1) ? b.max[0] : b.min[0], (corner & 2) ? b.max[1] : b.min[1], (corner & 4) ? b.max[2] : b.min[2]};
    const Vec3 q = view.project(p);
    box.near_depth = std::min(box.near_depth, q[2]);
    if (!(q[2] > 1e-12)) box.behind_eye = true;
    box.x0 = std::min(box.x0, q[0]);
    box.x1 = std::max(box.x1, q[0]);
    box.y0 = std::min(box.y0, q[1]);
    box.y1 = std::max(box.y1, q[1]);
  }
  box.near_depth = std::max(box.near_depth, 0.0);
  return box;
}

SweepScene::SweepScene(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                       const RenderOptions& options)
    : reader_(reader), field_(field), tf_(tf), options_(options),
      integrator_(tf, options.kernel, options.preint_size), zero_(tf),
      spill_(spill_directory(options), options.spill_bytes) {
  const auto& table = reader.table();
  spilled_.resize(table.size());
  visible_.assign(table.size(), 0);
  registered_.assign(table.size(), 0);
  seam_memo_.resize(table.size());
  rank_.assign(table.size(), -1);
  for (std::size_t id = 0; id < table.size(); ++id) {
    const format::MetaCellRecord& rec = table[id];
    if (rec.cell_count == 0) continue;
    visible_[id] = !(options.skip_invisible && tf.invisible(rec.field_min.at(field), rec.field_max.at(field)));
  }
}

void SweepScene::begin_view(const View& view, TileGrid grid) {
  view_.emplace(view);
  grid_ = std::move(grid);
  ++serial_;
  const auto& table = reader_.table();
  boxes_.resize(table.size());
  std::vector<SweepEvent> order;
  for (std::size_t id = 0; id < table.size(); ++id) {
    if (table[id].cell_count == 0) continue;
    boxes_[id] = project_box(table[id].bounds, view);
    if (visible_[id]) order.push_back({static_cast<std::int64_t>(id), boxes_[id].near_depth});
  }
  std::sort(order.begin(), order.end(), [](const SweepEvent& a, const SweepEvent& b) {
    return a.near_depth != b.near_depth ? a.near_depth < b.near_depth : a.id < b.id;
  });
  std::fill(rank_.begin(), rank_.end(), -1);
  for (std::size_t r = 0; r < order.size(); ++r) rank_[static_cast<std::size_t>(order[r].id)] = static_cast<std::int32_t>(r);
}

std::vector<SweepEvent> SweepScene::candidates(const Tile& tile, TileStats& stats) const {
  std::vector<SweepEvent> out;
  const auto& table = reader_.table();
  for (std::size_t id = 0; id < table.size(); ++id) {
    if (table[id].cell_count == 0 || !boxes_[id].overlaps(tile)) continue;
    ++stats.metacells_overlapping;
    if (!visible_[id]) {
      ++stats.metacells_invisible;
      continue;
    }
    out.push_back({static_cast<std::int64_t>(id), boxes_[id].near_depth});
  }
  std::sort(out.begin(), out.end(), [](const SweepEvent& a, const SweepEvent& b) {
    return a.near_depth != b.near_depth ? a.near_depth < b.near_depth : a.id < b.id;
  });
  return out;
}

void SweepScene::evict_to_fit(std::size_t tile, TileStats& stats) {
  // Tiles arrive in a spatially coherent order, so the meta-cell farthest from the current tile is
  // the one least likely to be needed soon. Among those the tile overlaps (a tile's meta-cells can
  // outnumber what fits), the most recently used goes first: under a cyclic pass over more items
  // than fit, that keeps the others for the next tile, where least-recently-used would keep none.
  const Tile t = grid_.tile(tile);
  while (kept_.size() > 1 && kept_bytes_ > options_.cache_bytes) {
    auto victim = std::next(kept_.begin());
    double worst = -1;
    for (auto it = std::next(kept_.begin()); it != kept_.end(); ++it) {
      const double gap = box_tile_gap(boxes_[static_cast<std::size_t>((*it)->id)], t);
      if (gap > worst) {
        worst = gap;
        victim = it;
      }
    }
    kept_bytes_ -= (*victim)->bytes();
    if (!spilled_[static_cast<std::size_t>((*victim)->id)].where && spill_.usable()) {
      const auto start = Clock::now();
      spill(**victim);
      stats.seconds_read += seconds_since(start);
    }
    where_.erase((*victim)->id);
    kept_.erase(victim);
  }
}

const SweepMetaCell& SweepScene::get(std::int64_t id, std::size_t tile, TileStats& stats) {
  ++stats.metacells_read;
  auto found = where_.find(id);
  if (found == where_.end() && spilled_[static_cast<std::size_t>(id)].where) {
    kept_.push_front(restore(id, stats));
    found = where_.emplace(id, kept_.begin()).first;
    kept_bytes_ += kept_.front()->bytes();
  } else if (found == where_.end()) {
    auto m = std::make_unique<SweepMetaCell>();
    m->id = id;
    const auto start = Clock::now();
    const std::int64_t bytes_before = reader_.stats().bytes_read;
    m->cell = reader_.read_metacell(id, {field_});
    ++stats.metacells_loaded;
    stats.bytes_read += reader_.stats().bytes_read - bytes_before;
    stats.seconds_read += seconds_since(start);
    const auto build = Clock::now();
    build_faces(*m, seams_, !registered_[static_cast<std::size_t>(id)], seam_memo_[static_cast<std::size_t>(id)],
                options_.skip_invisible ? &zero_ : nullptr);
    registered_[static_cast<std::size_t>(id)] = 1;
    stats.seconds_project += seconds_since(build);
    kept_.push_front(std::move(m));
    found = where_.emplace(id, kept_.begin()).first;
    kept_bytes_ += kept_.front()->bytes();
  } else if (found->second != kept_.begin()) {
    kept_.splice(kept_.begin(), kept_, found->second);
  }
  SweepMetaCell& m = *kept_.front();
  const auto start = Clock::now();
  kept_bytes_ -= m.bytes();
  if (m.view_serial != serial_) project_for_view(m, *view_, grid_, serial_);
  if (m.reaches_eye && m.cell.cells.empty()) {  // rays start inside it: eye_inside needs its tets
    const std::int64_t bytes_before = reader_.stats().bytes_read;
    m.cell.cells = reader_.read_metacell(id, {field_}).cells;
    stats.bytes_read += reader_.stats().bytes_read - bytes_before;
    flag_flat_tets(m);
  }
  kept_bytes_ += m.bytes();
  stats.seconds_project += seconds_since(start);
  evict_to_fit(tile, stats);  // never the front: the meta-cell handed out
  return *kept_.front();
}

namespace {

// The arrays a built meta-cell keeps across views, in the order spill writes and restore reads.
std::vector<SpillPart> kept_arrays(SweepMetaCell& m) {
  return {spill_part(m.cell.points), spill_part(m.cell.fields[0]), m.face_vertices.storage(), spill_part(m.face_flags),
          spill_part(m.block_seam_mask), spill_part(m.block_seam_start), spill_part(m.seam_ids)};
}

}  // namespace

void SweepScene::spill(SweepMetaCell& m) {
  Spilled& s = spilled_[static_cast<std::size_t>(m.id)];
  s.where = spill_.write(kept_arrays(m));
  if (!s.where) return;
  s.points = m.cell.points.size();
  s.faces = m.face_count();
  s.blocks = m.block_seam_mask.size();
  s.seams = m.seam_ids.size();
  s.wide = m.face_vertices.wide();
  release(seam_memo_[static_cast<std::size_t>(m.id)]);  // it comes back from the file from now on
}

std::unique_ptr<SweepMetaCell> SweepScene::restore(std::int64_t id, TileStats& stats) {
  const auto start = Clock::now();
  const Spilled& s = spilled_[static_cast<std::size_t>(id)];
  auto m = std::make_unique<SweepMetaCell>();
  m->id = id;
  m->cell.points.resize(s.points);
  m->cell.fields.assign(1, std::vector<double>(s.points));
  m->face_vertices.resize_storage(s.wide, s.faces);
  m->face_flags.resize(s.faces);
  m->block_seam_mask.resize(s.blocks);
  m->block_seam_start.resize(s.blocks);
  m->seam_ids.resize(s.seams);
  spill_.read(*s.where, kept_arrays(*m));
  ++stats.metacells_restored;
  stats.bytes_restored += static_cast<std::int64_t>(s.where->bytes);
  stats.seconds_read += seconds_since(start);
  return m;
}

}  // namespace metacell::render::detail
