// reference.cpp — the slow, obviously correct renderer used to check the tile renderer.
//
// Independent of tet_geometry's half-space clipping: the ray's *line* is intersected with each of
// the four face triangles (Moller-Trumbore, barycentric scalar on the face); the first and last
// hits bound the segment, which is then clipped to t >= 0 by linear interpolation. A pixel's ray
// is tested against a tet only when the pixel centre lies in the tet's projected 2-D bounding box
// (widened by a small relative epsilon, so the test stays conservative); all segments of a pixel
// are sorted by (t_in, t_out, s_in, s_out), a total order, and integrated exactly with no early
// termination.
//
// Memory and time: the image is done in bands of rows sized so that the bands' segment lists stay
// within about kListBudget bytes; a band reads, one at a time, only the meta-cells whose projected
// box reaches its rows. Within a band, threads own disjoint sets of rows, so each pixel's segments
// are found and summed by one thread in one order: the image does not depend on the thread count.
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

struct Tet {
  std::array<Vec3, 4> p;
  std::array<double, 4> s;
  std::array<int, 4> box;  // pixels whose centre the projection's box holds: x0, y0, x1, y1 inclusive
};

struct Piece {
  double t_in, t_out, s_in, s_out, length;
  bool operator<(const Piece& o) const {
    if (t_in != o.t_in) return t_in < o.t_in;
    if (t_out != o.t_out) return t_out < o.t_out;
    if (s_in != o.s_in) return s_in < o.s_in;
    return s_out < o.s_out;
  }
};

constexpr std::size_t kListBudget = std::size_t{192} << 20;
constexpr std::size_t kBatchTets = 1 << 16;  // tets gathered before the threads sweep them
constexpr double kBoxEpsilon = 1e-9;         // relative widening of projected boxes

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

// The pixels whose centre (x + 0.5, y + 0.5) lies in the box of some points' projections, widened
// by a relative epsilon; the whole image if a point is not in front of the eye. x1 < x0: none.
template <typename Points>
std::array<int, 4> pixel_box(const Points& points, const View& view) {
  const std::array<int, 4> whole{0, 0, view.width() - 1, view.height() - 1};
  double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Vec3& v : points) {
    const Vec3 q = view.project(v);
    if (!(q[2] > 1e-12)) return whole;
    x0 = std::min(x0, q[0]);
    x1 = std::max(x1, q[0]);
    y0 = std::min(y0, q[1]);
    y1 = std::max(y1, q[1]);
  }
  const double e = kBoxEpsilon * std::max({1.0, std::abs(x0), std::abs(x1), std::abs(y0), std::abs(y1)});
  const auto first = [](double lo, double e_) { return std::ceil(lo - e_ - 0.5); };
  const auto last = [](double hi, double e_) { return std::floor(hi + e_ - 0.5); };
  const auto clampi = [](double v, int hi) { return static_cast<int>(std::clamp(v, -1.0, double(hi) + 1)); };
  std::array<int, 4> box{clampi(first(x0, e), whole[2]), clampi(first(y0, e), whole[3]), clampi(last(x1, e), whole[2]),
                         clampi(last(y1, e), whole[3])};
  box[0] = std::max(box[0], 0);
  box[1] = std::max(box[1], 0);
  box[2] = std::min(box[2], whole[2]);
  box[3] = std::min(box[3], whole[3]);
  return box;
}

std::array<Vec3, 8> corners(const format::Bounds& b) {
  std::array<Vec3, 8> out;
  for (int k = 0; k < 8; ++k)
    out[static_cast<std::size_t>(k)] = {(k & 1) ? b.max[0] : b.min[0], (k & 2) ? b.max[1] : b.min[1],
                                        (k & 4) ? b.max[2] : b.min[2]};
  return out;
}

void append_tets(const format::MetaCell& m, const View& view, std::vector<Tet>& tets) {
  for (const auto& cell : m.cells) {
    Tet t;
    for (int k = 0; k < 4; ++k) {
      t.p[k] = m.points.at(static_cast<std::size_t>(cell[k]));
      t.s[k] = m.fields[0].at(static_cast<std::size_t>(cell[k]));
    }
    t.box = pixel_box(t.p, view);
    if (t.box[0] <= t.box[2] && t.box[1] <= t.box[3]) tets.push_back(t);
  }
}

// Thread k of n takes the rows y0 + k, y0 + k + n, ... (interleaved, so a mesh filling only part of
// the band still keeps every thread busy): work(k, n).
template <typename Work>
void for_row_sets(int y0, int y1, unsigned threads, const Work& work) {
  const int n = std::max(1, std::min(static_cast<int>(threads), y1 - y0));
  if (n == 1) return work(0, 1);
  std::vector<std::jthread> pool;
  for (int k = 0; k < n; ++k) pool.emplace_back([&work, k, n] { work(k, n); });
}

// One band of rows [y0, y1): every piece of its pixels, sorted, integrated into `image`. Each
// thread appends the pieces of its rows to one flat list (a list per pixel spent its time in
// malloc) and groups them by pixel with a counting sort before integrating.
class Band {
 public:
  Band(const View& view, int y0, int y1, unsigned threads)
      : view_(view), y0_(y0), y1_(y1), w_(view.width()), threads_(threads), found_(threads) {}

  void add(const std::vector<Tet>& tets) {
    for_row_sets(y0_, y1_, threads_, [&](int k, int n) {
      auto& out = found_[static_cast<std::size_t>(k)];
      for (const Tet& tet : tets) {
        const int top = std::max(y0_, tet.box[1]), bottom = std::min(y1_ - 1, tet.box[3]);
        for (int y = top + ((k - (top - y0_) % n) + n) % n; y <= bottom; y += n)
          for (int x = tet.box[0]; x <= tet.box[2]; ++x) {
            Vec3 o, d;
            view_.ray(x, y, o, d);
            Piece piece{};
            if (ray_through_tet(tet, o, d, std::sqrt(dot(d, d)), piece)) out.push_back({local(x, y, n), piece});
          }
      }
    });
  }

  void integrate(const ExactKernel& kernel, Image& image) {
    for_row_sets(y0_, y1_, threads_, [&](int k, int n) {
      auto& found = found_[static_cast<std::size_t>(k)];
      const int rows = (y1_ - y0_ - k + n - 1) / n;
      const std::size_t count = static_cast<std::size_t>(rows) * static_cast<std::size_t>(w_);
      std::vector<std::size_t> start(count + 1, 0);
      for (const auto& f : found) ++start[f.first + 1];
      for (std::size_t i = 0; i < count; ++i) start[i + 1] += start[i];
      std::vector<Piece> pieces(found.size());
      std::vector<std::size_t> next(start.begin(), start.end() - 1);
      for (const auto& f : found) pieces[next[f.first]++] = f.second;
      std::vector<std::pair<std::size_t, Piece>>().swap(found);  // frees it (`= {}` would only clear)
      for (std::size_t i = 0; i < count; ++i) {
        const auto begin = pieces.begin() + static_cast<std::ptrdiff_t>(start[i]);
        const auto end = pieces.begin() + static_cast<std::ptrdiff_t>(start[i + 1]);
        std::sort(begin, end);
        PixelSum sum;
        for (auto p = begin; p != end; ++p) sum.add(kernel(p->s_in, p->s_out, p->length));
        const auto w = static_cast<std::size_t>(w_);
        const std::size_t y = static_cast<std::size_t>(y0_ + k) + (i / w) * static_cast<std::size_t>(n), x = i % w;
        float* out = &image.rgba[4 * (y * w + x)];
        for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(sum.rgb[c]);
        out[3] = static_cast<float>(sum.alpha);
      }
    });
  }

 private:
  // Index of pixel (x, y) among the pixels of the thread owning row y (of n threads).
  std::size_t local(int x, int y, int n) const {
    return static_cast<std::size_t>((y - y0_) / n) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(x);
  }
  const View& view_;
  int y0_, y1_, w_;
  unsigned threads_;
  std::vector<std::vector<std::pair<std::size_t, Piece>>> found_;  // per thread: (its pixel index, piece)
};

// Rows per band: a ray crosses about 2 cbrt(tets) tets when it crosses the mesh.
int band_rows(const format::ContainerReader& reader, const View& view) {
  std::int64_t cells = 0;
  for (const auto& rec : reader.table()) cells += rec.cell_count;
  const double per_pixel = 2 * std::cbrt(static_cast<double>(std::max<std::int64_t>(cells, 1)));
  const double row_bytes = view.width() * per_pixel * 2 * sizeof(std::pair<std::size_t, Piece>);  // found, then grouped
  return std::clamp(static_cast<int>(static_cast<double>(kListBudget) / row_bytes), 8, view.height());
}

}  // namespace

Image render_reference(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const View& view,
                       unsigned threads) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  const int w = view.width(), h = view.height();
  Image image{w, h, std::vector<float>(4 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0.0f)};
  const auto& table = reader.table();
  std::vector<std::array<int, 4>> boxes;
  for (const auto& rec : table) boxes.push_back(pixel_box(corners(rec.bounds), view));
  const int rows = band_rows(reader, view);
  std::vector<Tet> tets;
  const ExactKernel kernel(tf);
  for (int y0 = 0; y0 < h; y0 += rows) {
    const int y1 = std::min(h, y0 + rows);
    Band band(view, y0, y1, threads);
    for (std::size_t id = 0; id < table.size(); ++id) {
      const auto& b = boxes[id];
      if (table[id].cell_count == 0 || b[0] > b[2] || b[3] < y0 || b[1] >= y1) continue;
      append_tets(reader.read_metacell(static_cast<std::int64_t>(id), {field}), view, tets);
      if (tets.size() >= kBatchTets) {
        band.add(tets);
        tets.clear();
      }
    }
    band.add(tets);
    tets.clear();
    band.integrate(kernel, image);
  }
  return image;
}

}  // namespace metacell::render
