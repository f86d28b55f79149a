// tet_geometry.hpp — ray/tet clipping shared by the renderers (internal).
#pragma once

#include <array>
#include <vector>

#include "metacell/render.hpp"

namespace metacell::render::detail {

// Frees a vector's memory: `v = {}` only clears it (it picks the initializer-list assignment).
template <typename T>
void release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

// A tet as four outward half-spaces plus its linear scalar s(x) = gradient . x + offset.
struct PreparedTet {
  std::array<Vec3, 4> normal;
  std::array<double, 4> plane;  // inside: normal[f] . x <= plane[f]
  Vec3 gradient;
  double offset = 0;
  double s_min = 0, s_max = 0;
  std::array<int, 4> pixel_box{0, 0, -1, -1};  // x0, y0, x1, y1 inclusive; x1 < x0 = empty
};

// One ray segment through one tet: depths of entry/exit and the scalar there.
struct Fragment {
  double t_in, t_out, s_in, s_out;
  double length;  // world length: depth difference times |direction|
  bool operator<(const Fragment& o) const {
    if (t_in != o.t_in) return t_in < o.t_in;
    if (t_out != o.t_out) return t_out < o.t_out;
    if (s_in != o.s_in) return s_in < o.s_in;
    return s_out < o.s_out;
  }
};

// True when the tet's volume is round-off (|6V| <= 1e-14 L^3, L the longest edge from p[0]):
// nothing to integrate, and its faces (coincident or doubled triangles, with arbitrary outward
// normals and boundary flags) must not become crossings. Both tile algorithms skip such tets.
bool zero_volume(const std::array<Vec3, 4>& p);

// Prepares every non-degenerate tet of a meta-cell; the pixel box is clipped to `clip`
// (x0, y0, x1, y1 inclusive). Tets reaching behind the eye get the whole clip box.
void prepare_tets(const format::MetaCell& metacell, const View& view, const std::array<int, 4>& clip,
                  std::vector<PreparedTet>& out);

// Clips the ray (origin + t direction, t >= 0) to the tet; false when it misses or grazes.
bool clip_ray(const PreparedTet& tet, const Vec3& origin, const Vec3& direction, double direction_norm,
              Fragment& fragment);

// Front-to-back compositing of sorted fragments until the opacity reaches `cutoff`.
// Returns true when the pixel is finished (opaque).
// Reads one meta-cell's field for a tile, adding its bytes, count and seconds to the tile's stats.
format::MetaCell read_counted(format::ContainerReader& reader, std::int64_t id, std::size_t field, TileStats& stats);

// Copies a tile's composited pixels (row-major within the tile) into the image.
void store_tile(const Tile& tile, const std::vector<PixelSum>& sums, Image& image);

bool composite(const SegmentIntegrator& integrate, const Fragment* begin, const Fragment* end, double cutoff,
               PixelSum& pixel);

// A meta-cell to read when the sweep reaches `near_depth`.
struct SweepEvent {
  std::int64_t id;
  double near_depth;
};

}  // namespace metacell::render::detail
