// zsweep.cpp — the tile renderer: a front-to-back sweep over meta-cells (paper §4, REFERENCES §3).
//
// For one tile: the meta-cells whose projected bounding box overlaps it, minus those whose scalar
// interval maps to zero attenuation (never read), sorted by nearest depth. A sweep plane advances
// through those depths; a meta-cell is read only when the sweep reaches it and released once its
// tets are projected. Every tet of a read meta-cell is clipped exactly against the rays of the tile
// pixels its projection covers, giving (depth in, depth out, scalar in, scalar out) fragments kept
// in per-pixel lists. Before the sweep moves to depth Z, every fragment starting in front of Z is
// final (every later meta-cell lies entirely behind Z, and tets do not overlap), so each pixel
// composites the sorted prefix of its list in front of Z and drops it: ZSweep's rule with
// meta-cells as the sweep events. Gaps between fragments (holes, concavities, the outside between
// exit and re-entry) contribute nothing, so boundary exit faces need no special handling.
// Early termination: a pixel stops once its opacity reaches RenderOptions::opacity_cutoff, a tile
// once all its pixels have. Pixels stop at the same fragment whatever the tiling, so images do not
// depend on the tile layout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "metacell/render.hpp"
#include "sweep_cache.hpp"

namespace metacell::render {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

using Candidate = detail::SweepEvent;

// Conservative overlap test of a meta-cell's box with the tile; also its nearest depth.
bool box_overlaps_tile(const format::Bounds& b, const View& view, const Tile& tile, double& near_depth) {
  const detail::ProjectedBox box = detail::project_box(b, view);
  near_depth = box.near_depth;
  return box.overlaps(tile);
}

std::vector<Candidate> visible_candidates(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                                          const View& view, const Tile& tile, bool skip_invisible, TileStats& stats) {
  std::vector<Candidate> out;
  const auto& table = reader.table();
  for (std::size_t id = 0; id < table.size(); ++id) {
    const format::MetaCellRecord& rec = table[id];
    if (rec.cell_count == 0) continue;
    double near_depth = 0;
    if (!box_overlaps_tile(rec.bounds, view, tile, near_depth)) continue;
    ++stats.metacells_overlapping;
    if (skip_invisible && tf.invisible(rec.field_min.at(field), rec.field_max.at(field))) {
      ++stats.metacells_invisible;
      continue;
    }
    out.push_back({static_cast<std::int64_t>(id), near_depth});
  }
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) {
    return a.near_depth != b.near_depth ? a.near_depth < b.near_depth : a.id < b.id;
  });
  return out;
}

// Per-pixel state of one tile.
class TileBuffer {
 public:
  TileBuffer(const View& view, const Tile& tile) : tile_(tile), width_(tile.x1 - tile.x0) {
    const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(tile.y1 - tile.y0);
    origin_.resize(n);
    direction_.resize(n);
    norm_.resize(n);
    lists_.resize(n);
    sums_.resize(n);
    done_.assign(n, 0);
    remaining_ = n;
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x) {
        const std::size_t i = index(x, y);
        view.ray(x, y, origin_[i], direction_[i]);
        const Vec3& d = direction_[i];
        norm_[i] = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      }
  }

  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y - tile_.y0) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x - tile_.x0);
  }
  bool all_done() const { return remaining_ == 0; }

  std::int64_t add_tets(const std::vector<detail::PreparedTet>& tets) {
    std::int64_t fragments = 0;
    detail::Fragment f{};
    for (const auto& tet : tets)
      for (int y = tet.pixel_box[1]; y <= tet.pixel_box[3]; ++y)
        for (int x = tet.pixel_box[0]; x <= tet.pixel_box[2]; ++x) {
          const std::size_t i = index(x, y);
          if (done_[i] || !detail::clip_ray(tet, origin_[i], direction_[i], norm_[i], f)) continue;
          lists_[i].push_back(f);
          ++fragments;
        }
    return fragments;
  }

  // Composites, per pixel, the fragments that start in front of `front`. True if any did.
  bool composite_front(const SegmentIntegrator& integrate, double front, double cutoff) {
    bool any = false;
    for (std::size_t i = 0; i < lists_.size(); ++i) {
      auto& list = lists_[i];
      if (done_[i] || list.empty()) continue;
      std::sort(list.begin(), list.end());
      const auto end = std::partition_point(list.begin(), list.end(), [&](const detail::Fragment& f) { return f.t_in < front; });
      if (end == list.begin()) continue;
      any = true;
      if (detail::composite(integrate, list.data(), list.data() + (end - list.begin()), cutoff, sums_[i])) {
        done_[i] = 1;
        --remaining_;
        detail::release(list);
      } else {
        list.erase(list.begin(), end);
      }
    }
    return any;
  }

  void store(Image& image) const { detail::store_tile(tile_, sums_, image); }

 private:
  Tile tile_;
  int width_;
  std::vector<Vec3> origin_, direction_;
  std::vector<double> norm_;
  std::vector<std::vector<detail::Fragment>> lists_;
  std::vector<PixelSum> sums_;
  std::vector<char> done_;
  std::size_t remaining_ = 0;
};

}  // namespace

void TileStats::add(const TileStats& o) {
  metacells_overlapping += o.metacells_overlapping;
  metacells_invisible += o.metacells_invisible;
  metacells_read += o.metacells_read;
  metacells_loaded += o.metacells_loaded;
  bytes_read += o.bytes_read;
  metacells_restored += o.metacells_restored;
  bytes_restored += o.bytes_restored;
  fragments += o.fragments;
  compositing_passes += o.compositing_passes;
  terminated_early = terminated_early || o.terminated_early;
  seconds_read += o.seconds_read;
  seconds_project += o.seconds_project;
  seconds_composite += o.seconds_composite;
}

std::vector<Tile> make_tiles(int width, int height, int tiles_x, int tiles_y) {
  tiles_x = std::clamp(tiles_x, 1, std::max(width, 1));
  tiles_y = std::clamp(tiles_y, 1, std::max(height, 1));
  std::vector<Tile> tiles;
  for (int j = 0; j < tiles_y; ++j)
    for (int i = 0; i < tiles_x; ++i)
      tiles.push_back({static_cast<int>(static_cast<long long>(i) * width / tiles_x),
                       static_cast<int>(static_cast<long long>(j) * height / tiles_y),
                       static_cast<int>(static_cast<long long>(i + 1) * width / tiles_x),
                       static_cast<int>(static_cast<long long>(j + 1) * height / tiles_y)});
  return tiles;
}

namespace {

// The tet-clipping alternative (--tet-clip): reads every meta-cell again for each tile.
void render_tile_clipped(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                         const SegmentIntegrator& integrate, const View& view, const Tile& tile,
                         const RenderOptions& options, Image& image, TileStats& stats) {
  if (tile.x1 <= tile.x0 || tile.y1 <= tile.y0) return;
  const std::vector<Candidate> candidates = visible_candidates(reader, field, tf, view, tile, options.skip_invisible, stats);
  TileBuffer buffer(view, tile);
  const std::array<int, 4> clip{tile.x0, tile.y0, tile.x1 - 1, tile.y1 - 1};
  std::vector<detail::PreparedTet> tets;
  for (const Candidate& c : candidates) {
    auto start = Clock::now();
    if (buffer.composite_front(integrate, c.near_depth, options.opacity_cutoff)) ++stats.compositing_passes;
    stats.seconds_composite += seconds_since(start);
    if (buffer.all_done()) {
      stats.terminated_early = true;
      break;
    }
    const format::MetaCell metacell = detail::read_counted(reader, c.id, field, stats);
    ++stats.metacells_loaded;
    start = Clock::now();
    detail::prepare_tets(metacell, view, clip, tets);
    stats.fragments += buffer.add_tets(tets);
    stats.seconds_project += seconds_since(start);
  }
  const auto start = Clock::now();
  if (buffer.composite_front(integrate, std::numeric_limits<double>::infinity(), options.opacity_cutoff)) ++stats.compositing_passes;
  stats.seconds_composite += seconds_since(start);
  buffer.store(image);
}

}  // namespace

struct TileRenderer::State {
  State(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const RenderOptions& options)
      : scene(reader, field, tf, options) {}
  detail::SweepScene scene;
};

TileRenderer::TileRenderer(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                           const RenderOptions& options)
    : state_(std::make_unique<State>(reader, field, tf, options)) {}
TileRenderer::~TileRenderer() = default;

void TileRenderer::set_view(const View& view) {
  const RenderOptions& o = state_->scene.options();
  state_->scene.begin_view(view, detail::uniform_grid(view.width(), view.height(), o.tiles_x, o.tiles_y));
}

void TileRenderer::set_view(const View& view, const Tile& only) { state_->scene.begin_view(view, detail::single_tile_grid(only)); }

std::size_t TileRenderer::tile_count() const { return state_->scene.grid().count(); }
Tile TileRenderer::tile(std::size_t index) const { return state_->scene.grid().tile(index); }

void TileRenderer::render(std::size_t index, Image& image, TileStats& stats) {
  detail::SweepScene& scene = state_->scene;
  if (scene.options().face_sweep) return detail::sweep_faces(scene, index, image, stats);
  render_tile_clipped(scene.reader(), scene.field(), scene.tf(), scene.integrator(), scene.view(), tile(index),
                      scene.options(), image, stats);
}

void render_tile(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const View& view,
                 const Tile& tile, const RenderOptions& options, Image& image, TileStats& stats) {
  if (tile.x1 <= tile.x0 || tile.y1 <= tile.y0) return;
  TileRenderer renderer(reader, field, tf, options);
  renderer.set_view(view, tile);
  renderer.render(0, image, stats);
}

Image render_tiles(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const View& view,
                   const RenderOptions& options, TileStats& stats) {
  Image image{view.width(), view.height(), {}};
  image.rgba.assign(4 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height), 0.0f);
  TileRenderer renderer(reader, field, tf, options);
  renderer.set_view(view);
  for (std::size_t i = 0; i < renderer.tile_count(); ++i) renderer.render(i, image, stats);
  return image;
}

}  // namespace metacell::render
