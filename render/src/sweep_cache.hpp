// sweep_cache.hpp — what the face sweep keeps of meta-cells between tiles and views (internal).
//
// Projecting every face of every meta-cell overlapping a tile, once per tile, made the tile count
// the cost (each face hashed and projected again for every tile its meta-cell touches). Instead a
// worker keeps, within a byte budget: per meta-cell its distinct faces (deduplicated once, when it
// is read), and per view its points' depths and pixel bounds and one union box per run of
// kFaceBlock faces. A tile scans the runs whose box reaches it and takes their faces that reach it,
// roughly in order of nearest depth.
//
// Faces that may lie on a meta-cell's seam (held by one tet of it, or by a zero-volume tet) go
// into a registry keyed by global vertex ids, counting their holders over the
// meta-cells read so far. A crossing on such a face asks the registry when it is composited: by
// then every meta-cell holding the face has been read (the ray enters its box in front of the
// crossing), so the answer is the one the tile's own meta-cells give. The seam face is projected
// by its holder first in the view's front-to-back order, as a single tile's sweep would.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <list>
#include <memory>
#include <optional>
#include <unordered_map>
#include <algorithm>
#include <vector>

#include "spill_file.hpp"
#include "tet_geometry.hpp"

namespace metacell::render::detail {

constexpr std::uint32_t kNoSeam = 0xffffffffu;

// The pixels whose centres (x + 0.5, y + 0.5) lie in the projected box [x0, x1] x [y0, y1] widened
// by kPixelMargin: a ray that hits a triangle passes through its projection, and the margin (far
// above the rounding of the projection and the crossing test's slack) keeps edge hits.
constexpr double kPixelMargin = 1.0 / 64;
std::array<int, 4> covered_pixels(double x0, double y0, double x1, double y1);

// Tile (i, j) covers pixels [xs[i], xs[i+1]) x [ys[j], ys[j+1]); its index is j * columns + i.
struct TileGrid {
  std::vector<int> xs, ys;
  std::vector<int> column_of_x, row_of_y;  // indexed by x - xs.front(), y - ys.front()
  int columns() const { return static_cast<int>(xs.size()) - 1; }
  int rows() const { return static_cast<int>(ys.size()) - 1; }
  std::size_t count() const { return static_cast<std::size_t>(columns()) * static_cast<std::size_t>(rows()); }
  Tile tile(std::size_t index) const;
};
// The layout of make_tiles(width, height, tiles_x, tiles_y).
TileGrid uniform_grid(int width, int height, int tiles_x, int tiles_y);
// One tile alone.
TileGrid single_tile_grid(const Tile& tile);

// The scalar intervals where the attenuation is zero (between two zero control points, or beyond
// an end point of zero). A segment whose scalar stays inside one adds exactly nothing (zero
// opacity and zero emission), so neither the transfer function nor the kernel is evaluated.
class ZeroOpacity {
 public:
  ZeroOpacity() = default;
  explicit ZeroOpacity(const TransferFunction& tf);
  // The interval holding all of [lo, hi], or -1.
  int interval_of(double lo, double hi) const {
    for (std::size_t k = 0; k < intervals_.size(); ++k)
      if (lo >= intervals_[k].first && hi <= intervals_[k].second) return static_cast<int>(k);
    return -1;
  }
  bool covers(double s0, double s1) const { return interval_of(std::min(s0, s1), std::max(s0, s1)) >= 0; }

 private:
  void add(double a, double b);
  std::vector<std::pair<double, double>> intervals_;
};

using FaceKey = std::array<std::int64_t, 3>;  // sorted global vertex ids

// Holders of one seam face over the meta-cells read so far this run.
struct SeamState {
  std::uint8_t holders = 0;                 // tets holding it, capped at 2
  std::array<std::int32_t, 2> nonflat{-1, -1};  // meta-cells holding it with a tet of non-zero volume
};

// Open addressing over a flat array of 16-byte slots (linear probing, load at most 0.85): on B2 a
// worker registers ~0.5 M faces, which a node-based map held in ~100 MB and this in ~12 MB.
// Global point ids must fit in 32 bits here (4 G points).
class SeamRegistry {
 public:
  std::uint32_t index(const FaceKey& key);
  SeamState& operator[](std::uint32_t i) { return states_[i]; }
  // Changes whenever a holder is added (exit flags may change then).
  std::uint64_t epoch() const { return epoch_; }
  void touch() { ++epoch_; }
  const SeamState& operator[](std::uint32_t i) const { return states_[i]; }
  std::size_t size() const { return states_.size(); }
  std::size_t bytes() const { return states_.capacity() * sizeof(SeamState) + slots_.capacity() * sizeof(Slot); }

 private:
  struct Slot {
    std::array<std::uint32_t, 3> key{};
    std::uint32_t value = kNoSeam;
  };
  static std::size_t hash(const std::array<std::uint32_t, 3>& k);
  void grow();
  std::vector<Slot> slots_;
  std::vector<SeamState> states_;
  std::uint64_t epoch_ = 0;
};

// Per point and view, its share of covered_pixels of any face through it: the lowest and highest
// pixel index its x and y can reach, clamped to one pixel beyond the grid (clamping commutes with
// the min and max over a face's points, so a face's pixel box clipped to the grid is exactly what
// covered_pixels of its points' box gives). `eye`: the point reaches the eye plane.
struct PointPixels {
  std::int16_t x0, y0, x1, y1;
  bool eye;
};

constexpr std::size_t kFaceBlock = 64;  // one 64-bit seam mask per run

// The vertices of a meta-cell's faces: 16-bit local ids when its points allow (B2's meta-cells
// have ~28 k points), else 32-bit. Four per face: the face's three, then the projecting tet's
// fourth, which orients the face where it is projected (most faces never are, so that is cheaper
// than orienting all when they are built).
class FaceVertices {
 public:
  void reset(std::size_t points, std::size_t reserve_faces) {
    wide_ = points > 0xffff;
    narrow_.clear();
    wide_ids_.clear();
    if (wide_) wide_ids_.reserve(4 * reserve_faces);
    else narrow_.reserve(4 * reserve_faces);
  }
  void push(const std::array<std::uint32_t, 4>& v) {
    if (wide_) wide_ids_.insert(wide_ids_.end(), v.begin(), v.end());
    else
      for (const std::uint32_t id : v) narrow_.push_back(static_cast<std::uint16_t>(id));
  }
  std::array<std::uint32_t, 4> operator[](std::size_t f) const {
    if (wide_) return {wide_ids_[4 * f], wide_ids_[4 * f + 1], wide_ids_[4 * f + 2], wide_ids_[4 * f + 3]};
    return {narrow_[4 * f], narrow_[4 * f + 1], narrow_[4 * f + 2], narrow_[4 * f + 3]};
  }
  void shrink_to_fit() {
    narrow_.shrink_to_fit();
    wide_ids_.shrink_to_fit();
  }
  std::size_t bytes() const { return narrow_.capacity() * sizeof(std::uint16_t) + wide_ids_.capacity() * sizeof(std::uint32_t); }
  bool wide() const { return wide_; }
  // The ids' storage as bytes; resize_storage first when filling it (restoring a spilled meta-cell).
  SpillPart storage() { return wide_ ? spill_part(wide_ids_) : spill_part(narrow_); }
  void resize_storage(bool wide, std::size_t faces) {
    wide_ = wide;
    (wide ? wide_ids_.resize(4 * faces) : narrow_.resize(4 * faces));
  }

 private:
  bool wide_ = false;
  std::vector<std::uint16_t> narrow_;
  std::vector<std::uint32_t> wide_ids_;
};

// One meta-cell as the face sweep needs it. The cache holds these, so they are kept small: faces
// name their vertices directly (no tets), seam indices are stored for seam faces only, and per
// view only depths and pixel bounds are kept. Tets are dropped once the faces are built, and read
// again only for a view whose eye reaches the meta-cell (rays starting inside a tet).
struct SweepMetaCell {
  static constexpr std::uint8_t kShared = 1;  // a non-seam face two tets here hold

  std::int64_t id = -1;
  format::MetaCell cell;             // fields[0] is the rendered scalar; cells empty unless needed
  std::vector<std::uint8_t> flat;    // per tet while cells are held: zero volume
  // Distinct faces with a tet of non-zero volume: their vertices in ascending local id, then the
  // fourth vertex of such a tet (which orients the face), and flags; the seam registry
  // index of seam faces: per run of kFaceBlock faces a mask of its seam faces and where their
  // indices start in seam_ids.
  FaceVertices face_vertices;
  std::vector<std::uint8_t> face_flags;
  std::vector<std::uint64_t> block_seam_mask;
  std::vector<std::uint32_t> block_seam_start, seam_ids;
  // Per view (view_serial): every point's depth and pixel bounds, and whether some point reaches
  // the eye plane.
  std::uint64_t view_serial = 0;
  std::vector<double> depth;
  std::vector<PointPixels> pixels;
  std::vector<PointPixels> block_pixels;  // per run of kFaceBlock faces: the union of their boxes
  bool reaches_eye = false;

  std::size_t face_count() const { return face_flags.size(); }
  std::uint32_t seam(std::size_t f) const {
    const std::size_t block = f / kFaceBlock, bit = f % kFaceBlock;
    const std::uint64_t mask = block_seam_mask[block];
    if (!((mask >> bit) & 1)) return kNoSeam;
    return seam_ids[block_seam_start[block] + static_cast<std::size_t>(std::popcount(mask & ((std::uint64_t{1} << bit) - 1)))];
  }
  std::size_t bytes() const;
};

// Builds the faces of a freshly read meta-cell; `first_read` adds its holders to the registry
// (a meta-cell read again after eviction must not count twice) and records in `seam_memo` the
// registry index of each seam face in build order; a later read takes them from there instead of
// hashing global ids again (the order is the same: same tets, same sort). With `zero` given, a face between
// two tets of the meta-cell whose scalars all lie in one zero-attenuation interval is left out:
// the crossings on either side of it bound segments inside that interval, which add nothing with
// or without it.
void build_faces(SweepMetaCell& m, SeamRegistry& seams, bool first_read, std::vector<std::uint32_t>& seam_memo,
                 const ZeroOpacity* zero);
// Zero-volume flags of the held tets (src/tet_geometry.hpp).
void flag_flat_tets(SweepMetaCell& m);
// Projects the points for a view.
void project_for_view(SweepMetaCell& m, const View& view, const TileGrid& grid, std::uint64_t serial);
// The faces whose pixels reach grid tile `tile`, roughly in order of nearest depth, and per
// position the smallest nearest depth of that face and all after it. Scanning the faces per tile
// costs a few nanoseconds a face; binning them for every tile when a meta-cell is read cost more
// whenever it was evicted before serving most of its tiles.
void faces_for_tile(const SweepMetaCell& m, const TileGrid& grid, std::size_t tile, std::vector<std::uint32_t>& out,
                    std::vector<double>& later_near);

// A meta-cell's box as seen by the view: conservative overlap with tiles and its nearest depth.
struct ProjectedBox {
  double x0, y0, x1, y1, near_depth;
  bool behind_eye;
  bool overlaps(const Tile& tile) const {
    return behind_eye || (x1 + 1 >= tile.x0 && x0 - 1 <= tile.x1 && y1 + 1 >= tile.y0 && y0 - 1 <= tile.y1);
  }
};
ProjectedBox project_box(const format::Bounds& b, const View& view);

// Everything a worker keeps between tiles: the meta-cells (within a byte budget), the seam
// registry, and the current view's meta-cell boxes and front-to-back ranks.
class SweepScene {
 public:
  SweepScene(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const RenderOptions& options);
  void begin_view(const View& view, TileGrid grid);
  const View& view() const { return *view_; }
  const TileGrid& grid() const { return grid_; }
  const TransferFunction& tf() const { return tf_; }
  const RenderOptions& options() const { return options_; }
  // The render's segment kernel, chosen once here.
  const SegmentIntegrator& integrator() const { return integrator_; }
  // The visible meta-cells overlapping the tile, by nearest depth (then id); counts into stats.
  std::vector<SweepEvent> candidates(const Tile& tile, TileStats& stats) const;
  // The meta-cell ready for this view and tile, read from the file only if not kept.
  const SweepMetaCell& get(std::int64_t id, std::size_t tile, TileStats& stats);
  // A meta-cell's bounding box in world space.
  const format::Bounds& bounds(std::int64_t id) const { return reader_.table()[static_cast<std::size_t>(id)].bounds; }
  // Front-to-back position of a meta-cell in the current view (visible ones only).
  std::int32_t rank(std::int64_t id) const { return rank_[static_cast<std::size_t>(id)]; }
  const SeamRegistry& seams() const { return seams_; }
  // Read and built at most once per worker; the tet-clipping path reads through this.
  format::ContainerReader& reader() { return reader_; }
  std::size_t field() const { return field_; }

 private:
  void evict_to_fit(std::size_t tile, TileStats& stats);
  // Built meta-cells evicted from the cache go to the scratch file once and come back from it.
  void spill(SweepMetaCell& m);
  std::unique_ptr<SweepMetaCell> restore(std::int64_t id, TileStats& stats);
  struct Spilled {
    std::optional<SpillFile::Record> where;
    std::size_t points = 0, faces = 0, blocks = 0, seams = 0;
    bool wide = false;
  };

  format::ContainerReader& reader_;
  std::size_t field_;
  const TransferFunction& tf_;
  RenderOptions options_;
  SegmentIntegrator integrator_;
  ZeroOpacity zero_;
  std::optional<View> view_;
  TileGrid grid_;
  std::uint64_t serial_ = 0;
  std::vector<ProjectedBox> boxes_;
  std::vector<std::uint8_t> visible_;
  std::vector<std::int32_t> rank_;
  std::vector<std::uint8_t> registered_;
  std::vector<std::vector<std::uint32_t>> seam_memo_;  // per meta-cell, see build_faces
  SeamRegistry seams_;
  std::list<std::unique_ptr<SweepMetaCell>> kept_;  // most recently used first
  std::unordered_map<std::int64_t, std::list<std::unique_ptr<SweepMetaCell>>::iterator> where_;
  std::size_t kept_bytes_ = 0;
  SpillFile spill_;
  std::vector<Spilled> spilled_;  // per meta-cell
};

// The face sweep of one tile over the scene (src/zsweep_faces.cpp).
void sweep_faces(SweepScene& scene, std::size_t tile_index, Image& image, TileStats& stats);

}  // namespace metacell::render::detail
