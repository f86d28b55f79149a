// reference.cpp — the slow, obviously correct renderer used to check the tile renderer.
//
// Independent of tet_geometry's half-space clipping: the ray's *line* is intersected with each of
// the four face triangles (Moller-Trumbore, barycentric scalar on the face); the first and last
// hits bound the segment, which is then clipped to t >= 0 by linear interpolation. Each tet is
// culled by the bounding box of its projection; all segments of a pixel are sorted by entry depth
// and integrated exactly, with no early termination.
#include <algorithm>
#include <cmath>
#include <limits>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

struct Tet {
  std::array<Vec3, 4> p;
  std::array<double, 4> s;
};

struct Piece {
  double t_in, t_out, s_in, s_out, length;
};

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Line/triangle hit: parameter t and the scalar interpolated on the triangle.
bool hit_triangle(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, const Vec3& c, double sa, double sb,
                  double sc, double& t, double& s) {
  const Vec3 e1 = sub(b, a), e2 = sub(c, a);
  const Vec3 pv = cross(d, e2);
  const double det = dot(e1, pv);
  if (det == 0) return false;
  const Vec3 tv = sub(o, a);
  const double u = dot(tv, pv) / det;
  if (u < 0 || u > 1) return false;
  const Vec3 qv = cross(tv, e1);
  const double v = dot(d, qv) / det;
  if (v < 0 || u + v > 1) return false;
  t = dot(e2, qv) / det;
  s = (1 - u - v) * sa + u * sb + v * sc;
  return true;
}

bool ray_through_tet(const Tet& tet, const Vec3& o, const Vec3& d, double norm, Piece& piece) {
  double t_lo = std::numeric_limits<double>::infinity(), t_hi = -t_lo, s_lo = 0, s_hi = 0;
  for (int f = 0; f < 4; ++f) {
    const int a = (f + 1) % 4, b = (f + 2) % 4, c = (f + 3) % 4;
    double t = 0, s = 0;
    if (!hit_triangle(o, d, tet.p[a], tet.p[b], tet.p[c], tet.s[a], tet.s[b], tet.s[c], t, s)) continue;
    if (t < t_lo) { t_lo = t; s_lo = s; }
    if (t > t_hi) { t_hi = t; s_hi = s; }
  }
  if (!(t_hi > t_lo) || t_hi <= 0) return false;
  if (t_lo < 0) {  // the eye is inside this tet
    s_lo += (s_hi - s_lo) * (0 - t_lo) / (t_hi - t_lo);
    t_lo = 0;
  }
  piece = {t_lo, t_hi, s_lo, s_hi, (t_hi - t_lo) * norm};
  return true;
}

std::vector<Tet> all_tets(format::ContainerReader& reader, std::size_t field) {
  std::vector<Tet> tets;
  for (std::size_t id = 0; id < reader.table().size(); ++id) {
    const format::MetaCell m = reader.read_metacell(static_cast<std::int64_t>(id), {field});
    for (const auto& cell : m.cells) {
      Tet t;
      for (int k = 0; k < 4; ++k) {
        t.p[k] = m.points.at(static_cast<std::size_t>(cell[k]));
        t.s[k] = m.fields[0].at(static_cast<std::size_t>(cell[k]));
      }
      tets.push_back(t);
    }
  }
  return tets;
}

// Pixel range [x0..x1] x [y0..y1] of a tet's projection (whole image if it reaches behind the eye).
std::array<int, 4> projected_box(const Tet& tet, const View& view) {
  const std::array<int, 4> whole{0, 0, view.width() - 1, view.height() - 1};
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Vec3& v : tet.p) {
    const Vec3 q = view.project(v);
    if (!(q[2] > 1e-12)) return whole;
    x0 = std::min(x0, q[0]);
    x1 = std::max(x1, q[0]);
    y0 = std::min(y0, q[1]);
    y1 = std::max(y1, q[1]);
  }
  const auto clampi = [](double v, int lo, int hi) { return static_cast<int>(std::clamp(v, double(lo), double(hi))); };
  return {clampi(std::floor(x0) - 1, 0, whole[2]), clampi(std::floor(y0) - 1, 0, whole[3]),
          clampi(std::ceil(x1) + 1, -1, whole[2]), clampi(std::ceil(y1) + 1, -1, whole[3])};
}

}  // namespace

Image render_reference(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const View& view) {
  const int w = view.width(), h = view.height();
  std::vector<std::vector<Piece>> pieces(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (const Tet& tet : all_tets(reader, field)) {
    const auto box = projected_box(tet, view);
    for (int y = box[1]; y <= box[3]; ++y)
      for (int x = box[0]; x <= box[2]; ++x) {
        Vec3 o, d;
        view.ray(x, y, o, d);
        Piece piece{};
        if (ray_through_tet(tet, o, d, std::sqrt(dot(d, d)), piece))
          pieces[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)].push_back(piece);
      }
  }
  Image image{w, h, std::vector<float>(4 * pieces.size(), 0.0f)};
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    auto& list = pieces[i];
    std::sort(list.begin(), list.end(), [](const Piece& a, const Piece& b) { return a.t_in < b.t_in; });
    PixelSum sum;
    for (const Piece& p : list) sum.add(integrate_segment(tf, p.s_in, p.s_out, p.length));
    for (int c = 0; c < 3; ++c) image.rgba[4 * i + static_cast<std::size_t>(c)] = static_cast<float>(sum.rgb[c]);
    image.rgba[4 * i + 3] = static_cast<float>(sum.alpha);
  }
  return image;
}

}  // namespace metacell::render
