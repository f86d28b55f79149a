// tet_geometry.cpp — exact ray/tet clipping in double, against the four face planes.
#include "tet_geometry.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace metacell::render::detail {
namespace {

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// The face opposite vertex f, as (normal, plane) pointing away from vertex f.
void face_plane(const std::array<Vec3, 4>& p, int f, Vec3& normal, double& plane) {
  const int a = (f + 1) % 4, b = (f + 2) % 4, c = (f + 3) % 4;
  normal = cross(sub(p[b], p[a]), sub(p[c], p[a]));
  if (dot(normal, sub(p[f], p[a])) > 0) normal = {-normal[0], -normal[1], -normal[2]};
  plane = dot(normal, p[a]);
}

std::array<int, 4> pixel_box(const std::array<Vec3, 4>& p, const View& view, const std::array<int, 4>& clip) {
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Vec3& v : p) {
    const Vec3 q = view.project(v);
    if (!(q[2] > 1e-12)) return clip;  // reaches behind the eye: no finite projection
    x0 = std::min(x0, q[0]);
    x1 = std::max(x1, q[0]);
    y0 = std::min(y0, q[1]);
    y1 = std::max(y1, q[1]);
  }
  // Pixel i's centre is at i + 0.5; one pixel of margin absorbs rounding.
  const auto lo = [](double v) { return static_cast<int>(std::max(-1e9, std::floor(v - 0.5) - 1)); };
  const auto hi = [](double v) { return static_cast<int>(std::min(1e9, std::ceil(v - 0.5) + 1)); };
  return {std::max(clip[0], lo(x0)), std::max(clip[1], lo(y0)), std::min(clip[2], hi(x1)), std::min(clip[3], hi(y1))};
}

}  // namespace

bool zero_volume(const std::array<Vec3, 4>& p) {
  const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]);
  const double det = dot(e1, cross(e2, e3));
  const double scale = std::max({dot(e1, e1), dot(e2, e2), dot(e3, e3)});
  return !(std::abs(det) > 1e-14 * scale * std::sqrt(scale));
}

void prepare_tets(const format::MetaCell& metacell, const View& view, const std::array<int, 4>& clip,
                  std::vector<PreparedTet>& out) {
  out.clear();
  out.reserve(metacell.cells.size());
  const std::vector<double>& scalar = metacell.fields.at(0);
  for (const auto& cell : metacell.cells) {
    std::array<Vec3, 4> p;
    std::array<double, 4> s;
    for (int k = 0; k < 4; ++k) {
      p[k] = metacell.points.at(static_cast<std::size_t>(cell[k]));
      s[k] = scalar.at(static_cast<std::size_t>(cell[k]));
    }
    if (zero_volume(p)) continue;
    const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]);
    const Vec3 c23 = cross(e2, e3), c31 = cross(e3, e1), c12 = cross(e1, e2);
    const double det = dot(e1, c23);
    PreparedTet t;
    for (int f = 0; f < 4; ++f) face_plane(p, f, t.normal[f], t.plane[f]);
    const double d1 = s[1] - s[0], d2 = s[2] - s[0], d3 = s[3] - s[0];
    for (int i = 0; i < 3; ++i) t.gradient[i] = (d1 * c23[i] + d2 * c31[i] + d3 * c12[i]) / det;
    t.offset = s[0] - dot(t.gradient, p[0]);
    t.s_min = *std::min_element(s.begin(), s.end());
    t.s_max = *std::max_element(s.begin(), s.end());
    t.pixel_box = pixel_box(p, view, clip);
    if (t.pixel_box[2] < t.pixel_box[0] || t.pixel_box[3] < t.pixel_box[1]) continue;
    out.push_back(t);
  }
}

bool clip_ray(const PreparedTet& tet, const Vec3& origin, const Vec3& direction, double direction_norm,
              Fragment& fragment) {
  double t_in = 0, t_out = std::numeric_limits<double>::infinity();
  for (int f = 0; f < 4; ++f) {
    const double nd = dot(tet.normal[f], direction);
    const double room = tet.plane[f] - dot(tet.normal[f], origin);
    if (nd > 0) {
      t_out = std::min(t_out, room / nd);
    } else if (nd < 0) {
      t_in = std::max(t_in, room / nd);
    } else if (room < 0) {
      return false;
    }
  }
  if (!(t_out > t_in)) return false;
  const auto scalar_at = [&](double t) {
    const double s = tet.offset + tet.gradient[0] * (origin[0] + t * direction[0]) +
                     tet.gradient[1] * (origin[1] + t * direction[1]) + tet.gradient[2] * (origin[2] + t * direction[2]);
    return std::clamp(s, tet.s_min, tet.s_max);
  };
  fragment = {t_in, t_out, scalar_at(t_in), scalar_at(t_out), (t_out - t_in) * direction_norm};
  return true;
}

bool composite(const SegmentIntegrator& integrate, const Fragment* begin, const Fragment* end, double cutoff,
               PixelSum& pixel) {
  for (const Fragment* f = begin; f != end; ++f) {
    if (pixel.alpha >= cutoff) return true;
    pixel.add(integrate(f->s_in, f->s_out, f->length));
  }
  return pixel.alpha >= cutoff;
}

void store_tile(const Tile& tile, const std::vector<PixelSum>& sums, Image& image) {
  if (tile.x0 < image.x0 || tile.y0 < image.y0 || tile.x1 > image.x0 + image.width || tile.y1 > image.y0 + image.height)
    throw RenderError("internal: a tile outside the image it is stored into");
  const auto width = static_cast<std::size_t>(tile.x1 - tile.x0);
  for (int y = tile.y0; y < tile.y1; ++y)
    for (int x = tile.x0; x < tile.x1; ++x) {
      const PixelSum& p = sums[static_cast<std::size_t>(y - tile.y0) * width + static_cast<std::size_t>(x - tile.x0)];
      float* out = &image.rgba[4 * (static_cast<std::size_t>(y - image.y0) * static_cast<std::size_t>(image.width) +
                                    static_cast<std::size_t>(x - image.x0))];
      for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(p.rgb[c]);
      out[3] = static_cast<float>(p.alpha);
    }
}

format::MetaCell read_counted(format::ContainerReader& reader, std::int64_t id, std::size_t field, TileStats& stats) {
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t bytes_before = reader.stats().bytes_read;
  format::MetaCell metacell = reader.read_metacell(id, {field});
  ++stats.metacells_read;
  stats.bytes_read += reader.stats().bytes_read - bytes_before;
  stats.seconds_read += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return metacell;
}

}  // namespace metacell::render::detail
