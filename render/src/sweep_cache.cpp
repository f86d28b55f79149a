// sweep_cache.cpp — a worker's meta-cells between tiles: faces, per-view projection and tile bins.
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

// Local vertex indices of face f (opposite vertex f) of a tet, sorted. Local order follows the
// global ids (they increase), so this is also the order of the global key.
std::array<std::uint32_t, 3> sorted_face(const std::array<std::int32_t, 4>& tet, int f) {
  std::array<std::uint32_t, 3> k{static_cast<std::uint32_t>(tet[static_cast<std::size_t>((f + 1) % 4)]),
                                 static_cast<std::uint32_t>(tet[static_cast<std::size_t>((f + 2) % 4)]),
                                 static_cast<std::uint32_t>(tet[static_cast<std::size_t>((f + 3) % 4)])};
  if (k[0] > k[1]) std::swap(k[0], k[1]);
  if (k[1] > k[2]) std::swap(k[1], k[2]);
  if (k[0] > k[1]) std::swap(k[0], k[1]);
  return k;
}

// Face entries bucketed by their smallest vertex; within a bucket sorted by (k1, k2, tet/face).
struct FaceEntry {
  std::uint32_t k1, k2, tet_face;
  bool operator<(const FaceEntry& o) const {
    if (k1 != o.k1) return k1 < o.k1;
    if (k2 != o.k2) return k2 < o.k2;
    return tet_face < o.tet_face;
  }
};

void add_holder(SeamState& state, std::size_t holders, bool nonflat, std::int32_t metacell) {
  state.holders = static_cast<std::uint8_t>(std::min<std::size_t>(2, state.holders + holders));
  if (!nonflat) return;
  for (auto& slot : state.nonflat)
    if (slot < 0 || slot == metacell) {
      slot = metacell;
      return;
    }
}

// Pixel range of the points (unclipped; ints as the tile sweep clips them). False: reaches the eye.
bool pixel_range(const Vec3& a, const Vec3& b, const Vec3& c, std::array<int, 4>& out) {
  for (const Vec3* q : {&a, &b, &c})
    if (!((*q)[2] > 1e-12)) return false;
  const double x0 = std::min({a[0], b[0], c[0]}), x1 = std::max({a[0], b[0], c[0]});
  const double y0 = std::min({a[1], b[1], c[1]}), y1 = std::max({a[1], b[1], c[1]});
  out = covered_pixels(x0, y0, x1, y1);
  return true;
}

// The grid tiles (column and row ranges, inclusive) a face's pixels reach; false when none.
bool tile_range(const SweepMetaCell& m, std::uint32_t face, const TileGrid& g, std::array<int, 4>& out) {
  const auto& tet = m.cell.cells[face >> 2];
  const int f = static_cast<int>(face & 3);
  const Vec3& a = m.projected[static_cast<std::size_t>(tet[static_cast<std::size_t>((f + 1) % 4)])];
  const Vec3& b = m.projected[static_cast<std::size_t>(tet[static_cast<std::size_t>((f + 2) % 4)])];
  const Vec3& c = m.projected[static_cast<std::size_t>(tet[static_cast<std::size_t>((f + 3) % 4)])];
  std::array<int, 4> px;
  if (!pixel_range(a, b, c, px)) {
    out = {0, 0, g.columns() - 1, g.rows() - 1};
    return true;
  }
  const int x0 = std::max(px[0], g.xs.front()), x1 = std::min(px[2], g.xs.back() - 1);
  const int y0 = std::max(px[1], g.ys.front()), y1 = std::min(px[3], g.ys.back() - 1);
  if (x0 > x1 || y0 > y1) return false;
  out = {g.column_of_x[static_cast<std::size_t>(x0 - g.xs.front())], g.row_of_y[static_cast<std::size_t>(y0 - g.ys.front())],
         g.column_of_x[static_cast<std::size_t>(x1 - g.xs.front())], g.row_of_y[static_cast<std::size_t>(y1 - g.ys.front())]};
  return true;
}

double face_near(const SweepMetaCell& m, std::uint32_t face) {
  const auto& tet = m.cell.cells[face >> 2];
  const int f = static_cast<int>(face & 3);
  return std::min({m.projected[static_cast<std::size_t>(tet[static_cast<std::size_t>((f + 1) % 4)])][2],
                   m.projected[static_cast<std::size_t>(tet[static_cast<std::size_t>((f + 2) % 4)])][2],
                   m.projected[static_cast<std::size_t>(tet[static_cast<std::size_t>((f + 3) % 4)])][2]});
}

}  // namespace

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

std::uint32_t SeamRegistry::index(const FaceKey& key) {
  const auto [it, inserted] = index_.try_emplace(key, static_cast<std::uint32_t>(states_.size()));
  if (inserted) states_.emplace_back();
  return it->second;
}

std::size_t SweepMetaCell::bytes() const {
  std::size_t field_bytes = 0;
  for (const auto& f : cell.fields) field_bytes += vector_bytes(f);
  return sizeof(*this) + vector_bytes(cell.points) + vector_bytes(cell.global_ids) + vector_bytes(cell.cells) +
         vector_bytes(cell.boundary_faces) + field_bytes + vector_bytes(flat) + vector_bytes(face_tet) +
         vector_bytes(face_seam) + vector_bytes(face_shared) + vector_bytes(projected) + vector_bytes(bin_start) +
         vector_bytes(bin_faces);
}

void build_faces(SweepMetaCell& m, SeamRegistry& seams, bool first_read) {
  const auto& tets = m.cell.cells;
  const std::size_t n = tets.size(), points = m.cell.points.size();
  if (n >= (std::size_t{1} << 30)) throw RenderError("meta-cell " + std::to_string(m.id) + ": too many cells to render");
  m.flat.assign(n, 0);
  for (std::size_t c = 0; c < n; ++c) {
    std::array<Vec3, 4> p;
    for (int k = 0; k < 4; ++k) p[static_cast<std::size_t>(k)] = m.cell.points[static_cast<std::size_t>(tets[c][static_cast<std::size_t>(k)])];
    m.flat[c] = zero_volume(p) ? 1 : 0;
  }
  // Counting sort by the smallest vertex, then a small sort per bucket.
  std::vector<std::uint32_t> start(points + 1, 0);
  for (std::size_t c = 0; c < n; ++c)
    for (int f = 0; f < 4; ++f) ++start[sorted_face(tets[c], f)[0] + 1];
  for (std::size_t i = 0; i < points; ++i) start[i + 1] += start[i];
  std::vector<FaceEntry> entries(4 * n);
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t c = 0; c < n; ++c)
      for (int f = 0; f < 4; ++f) {
        const auto k = sorted_face(tets[c], f);
        entries[fill[k[0]]++] = {k[1], k[2], static_cast<std::uint32_t>(c << 2) | static_cast<std::uint32_t>(f)};
      }
  }
  m.face_tet.clear();
  m.face_seam.clear();
  m.face_shared.clear();
  m.face_tet.reserve(2 * n + 16);
  m.face_seam.reserve(2 * n + 16);
  m.face_shared.reserve(2 * n + 16);
  const auto metacell = static_cast<std::int32_t>(m.id);
  for (std::size_t k0 = 0; k0 < points; ++k0) {
    const auto begin = entries.begin() + start[k0], end = entries.begin() + start[k0 + 1];
    std::sort(begin, end);
    for (auto group = begin; group != end;) {
      auto next = group;
      std::uint32_t first_nonflat = kNoSeam;
      bool any_flat = false;
      while (next != end && next->k1 == group->k1 && next->k2 == group->k2) {
        if (m.flat[next->tet_face >> 2]) any_flat = true;
        else if (first_nonflat == kNoSeam) first_nonflat = next->tet_face;
        ++next;
      }
      const auto holders = static_cast<std::size_t>(next - group);
      // A face one tet here holds may have its other side in another meta-cell: counted by key
      // over the meta-cells read (as a single tile's sweep counts them), not from boundary flags.
      std::uint32_t seam = kNoSeam;
      if (holders == 1 || any_flat) {
        seam = seams.index({m.cell.global_ids[k0], m.cell.global_ids[group->k1], m.cell.global_ids[group->k2]});
        if (first_read) add_holder(seams[seam], holders, first_nonflat != kNoSeam, metacell);
        if (first_read) seams.touch();
      }
      if (first_nonflat != kNoSeam) {
        m.face_tet.push_back(first_nonflat);
        m.face_seam.push_back(seam);
        m.face_shared.push_back(holders >= 2 ? 1 : 0);
      }
      group = next;
    }
  }
  m.face_tet.shrink_to_fit();
  m.face_seam.shrink_to_fit();
  m.face_shared.shrink_to_fit();
}

void project_for_view(SweepMetaCell& m, const View& view, const TileGrid& grid, std::uint64_t serial) {
  m.view_serial = serial;
  m.projected.resize(m.cell.points.size());
  m.reaches_eye = false;
  for (std::size_t i = 0; i < m.projected.size(); ++i) {
    m.projected[i] = view.project(m.cell.points[i]);
    if (!(m.projected[i][2] > 1e-12)) m.reaches_eye = true;
  }
  // Faces by nearest depth, then distributed (stably) into the tiles they reach.
  thread_local std::vector<std::pair<double, std::uint32_t>> order;
  order.resize(m.face_tet.size());
  for (std::size_t f = 0; f < order.size(); ++f) order[f] = {face_near(m, m.face_tet[f]), static_cast<std::uint32_t>(f)};
  std::sort(order.begin(), order.end());
  const std::size_t tiles = grid.count();
  const auto columns = static_cast<std::size_t>(grid.columns());
  m.bin_start.assign(tiles + 1, 0);
  std::array<int, 4> r;
  for (const auto& [near, f] : order)
    if (tile_range(m, m.face_tet[f], grid, r))
      for (int j = r[1]; j <= r[3]; ++j)
        for (int i = r[0]; i <= r[2]; ++i) ++m.bin_start[static_cast<std::size_t>(j) * columns + static_cast<std::size_t>(i) + 1];
  for (std::size_t t = 0; t < tiles; ++t) m.bin_start[t + 1] += m.bin_start[t];
  m.bin_faces.resize(m.bin_start[tiles]);
  thread_local std::vector<std::uint32_t> fill;
  fill.assign(m.bin_start.begin(), m.bin_start.end() - 1);
  for (const auto& [near, f] : order)
    if (tile_range(m, m.face_tet[f], grid, r))
      for (int j = r[1]; j <= r[3]; ++j)
        for (int i = r[0]; i <= r[2]; ++i) m.bin_faces[fill[static_cast<std::size_t>(j) * columns + static_cast<std::size_t>(i)]++] = f;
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
      integrator_(tf, options.kernel, options.preint_size) {
  const auto& table = reader.table();
  visible_.assign(table.size(), 0);
  registered_.assign(table.size(), 0);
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

void SweepScene::evict_to_fit() {
  while (kept_.size() > 1 && kept_bytes_ > options_.cache_bytes) {
    kept_bytes_ -= kept_.back()->bytes();
    where_.erase(kept_.back()->id);
    kept_.pop_back();
  }
}

const SweepMetaCell& SweepScene::get(std::int64_t id, TileStats& stats) {
  ++stats.metacells_read;
  auto found = where_.find(id);
  if (found == where_.end()) {
    auto m = std::make_unique<SweepMetaCell>();
    m->id = id;
    const auto start = Clock::now();
    const std::int64_t bytes_before = reader_.stats().bytes_read;
    m->cell = reader_.read_metacell(id, {field_});
    ++stats.metacells_loaded;
    stats.bytes_read += reader_.stats().bytes_read - bytes_before;
    stats.seconds_read += seconds_since(start);
    const auto build = Clock::now();
    build_faces(*m, seams_, !registered_[static_cast<std::size_t>(id)]);
    registered_[static_cast<std::size_t>(id)] = 1;
    stats.seconds_project += seconds_since(build);
    kept_.push_front(std::move(m));
    found = where_.emplace(id, kept_.begin()).first;
    kept_bytes_ += kept_.front()->bytes();
  } else if (found->second != kept_.begin()) {
    kept_.splice(kept_.begin(), kept_, found->second);
  }
  SweepMetaCell& m = *kept_.front();
  if (m.view_serial != serial_) {
    const auto start = Clock::now();
    kept_bytes_ -= m.bytes();
    project_for_view(m, *view_, grid_, serial_);
    kept_bytes_ += m.bytes();
    stats.seconds_project += seconds_since(start);
  }
  evict_to_fit();  // never the front: the meta-cell handed out
  return *kept_.front();
}

}  // namespace metacell::render::detail
