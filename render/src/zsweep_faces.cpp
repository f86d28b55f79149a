// zsweep_faces.cpp — ZSweep proper (Farias, Mitchell, Silva 2000) inside the meta-cell sweep.
//
// Instead of clipping rays against whole tets, every distinct face of the meta-cells read for a
// tile is projected once (faces shared by two meta-cells are recognised by their global vertex
// ids, src/sweep_cache.hpp) and each covered pixel records a crossing (depth, scalar, face,
// leaves-its-tet). Between two consecutive crossings of a pixel the ray is inside one tet, unless
// the first is an exit: a face the ray leaves through that no other tet read for the tile shares.
// That is a boundary face of the mesh (the gap behind it, a hole, concavity or the outside,
// contributes nothing) or borders a meta-cell left unread because its scalar interval is invisible
// (contributing nothing either); not the container's boundary flags alone, which know nothing of
// unread meta-cells. Whether a face is shared is settled before its segments are composited: the
// ray enters the box of a meta-cell holding the far side of a face in front of the crossing, so
// the sweep has read it. A crossing in front of the sweep depth is final once the next one is too, so
// each pixel composites the pairs in front of where its ray enters the next meta-cell's box;
// within a meta-cell faces are projected roughly in order of their nearest vertex, and a list
// longer than 64 (or twice what the last forced pass had to keep) forces compositing up to the
// nearest vertex of the faces still to come. A ray starting
// inside the mesh (camera inside) gets a crossing at depth 0 with the scalar of the tet holding
// its origin. Zero-volume tets are not projected (see tet_geometry.hpp) but do share their faces:
// they glue their neighbours.
//
// A tile visits only the faces whose pixels reach it (faces_for_tile, src/sweep_cache.cpp). Which tile a face is projected
// for, and when a pixel composites, change no pixel: the image does not depend on the tiling.
// Pixel lists stay sorted (new crossings are sorted and merged in), and segments whose scalar
// stays where the attenuation is zero are skipped: they add exactly nothing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "sweep_cache.hpp"

namespace metacell::render::detail {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

struct Crossing {
  double t, s;
  std::uint32_t seam;  // seam registry index, or kNoSeam
  bool leaving;        // the ray leaves the face's projecting tet here
  bool shared;         // a non-seam face two tets of its meta-cell hold (or the eye's own crossing)
  bool exit;           // leaving and the face unshared: set before each sort
  // At equal depth an exit goes last, so the gap after it is the one skipped.
  bool operator<(const Crossing& o) const {
    if (t != o.t) return t < o.t;
    if (exit != o.exit) return !exit;
    return s < o.s;
  }
};

constexpr std::size_t kListCap = 64;  // VTK's ZSweep forces compositing beyond this

// Per-pixel state of the tile being swept; reused from tile to tile.
class FaceBuffer {
 public:
  void reset(const View& view, const Tile& tile, const TransferFunction& tf) {
    zero_ = ZeroOpacity(tf);
    tile_ = tile;
    width_ = tile.x1 - tile.x0;
    const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(tile.y1 - tile.y0);
    origin_.resize(n);
    direction_.resize(n);
    norm_.resize(n);
    if (lists_.size() < n) lists_.resize(n);
    // A few pixels of a tile can hold long lists (where meta-cell boxes overlap along the ray);
    // their memory is not kept for the next tile.
    for (std::size_t i = 0; i < n; ++i) {
      if (lists_[i].capacity() > 2 * kListCap) release(lists_[i]);
      else lists_[i].clear();
    }
    sums_.assign(n, PixelSum{});
    done_.assign(n, 0);
    sorted_epoch_.assign(n, 0);
    sorted_count_.assign(n, 0);
    cap_.assign(n, static_cast<std::uint32_t>(kListCap));
    pixels_ = n;
    remaining_ = n;
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x) {
        const std::size_t i = index(x, y);
        view.ray(x, y, origin_[i], direction_[i]);
        norm_[i] = std::sqrt(dot(direction_[i], direction_[i]));
      }
    // Perspective rays start at the eye. (An orthographic one-pixel tile has one origin too, but
    // taking the other path there would make its pixel depend on the tiling.)
    common_origin_ = n > 0 && !view.orthographic();
    forward_ = view.forward();
    right_ = view.right();
    up_ = view.up();
    columns_.resize(static_cast<std::size_t>(width_));
    for (int x = tile.x0; x < tile.x1; ++x) columns_[static_cast<std::size_t>(x - tile.x0)] = view.column(x);
    rows_.resize(static_cast<std::size_t>(tile.y1 - tile.y0));
    for (int y = tile.y0; y < tile.y1; ++y) rows_[static_cast<std::size_t>(y - tile.y0)] = view.row(y);
  }
  bool all_done() const { return remaining_ == 0; }

  // Projects the faces of one meta-cell that reach the tile and that it projects, roughly in order
  // of nearest vertex depth; returns the crossings added. When a pixel's list exceeds its cap
  // (kListCap, or twice the backlog left by the last forced pass), the pixel composites what lies
  // in front of the sweep (the nearest vertex of the faces still to come, or where its ray enters
  // the next meta-cell's box if that is nearer): VTK's forced compositing, which bounds the lists
  // without changing the result.
  std::int64_t add_metacell(const SweepScene& scene, const SweepMetaCell& m, std::size_t tile_index, std::size_t next_event,
                            std::int64_t& passes) {
    std::int64_t added = 0;
    if (m.reaches_eye)
      for (std::size_t c = 0; c < m.cell.cells.size(); ++c)
        if (!m.flat[c]) added += eye_inside(m, c);
    const std::int32_t own_rank = scene.rank(m.id);
    const auto& seams = scene.seams();
    faces_for_tile(m, scene.grid(), tile_index, faces_, later_near_);
    for (std::size_t position = 0; position < faces_.size(); ++position) {
      const std::uint32_t f = faces_[position];
      const std::uint32_t seam = m.seam(f);
      if (seam != kNoSeam && !projects_seam(scene, seams[seam], m.id, own_rank)) continue;
      overflowing_.clear();
      added += project_face(m, f, seam);
      // Every face still to come lies behind later_near_[position].
      for (const std::size_t i : overflowing_) {
        if (composite_pixel(i, scene, std::min(later_near_[position], front(next_event, i)))) ++passes;
        cap_[i] = static_cast<std::uint32_t>(std::max(kListCap, 2 * lists_[i].size()));
      }
    }
    return added;
  }

  // Per pixel and event k, where the ray enters the first box of events k, k+1, ... (infinity past
  // the last): no crossing the unread meta-cells add to the pixel lies in front of it. The global
  // sweep depth (the next event's nearest box corner) is far more cautious: B2's meta-cells span
  // most of the depth range, so lists held hundreds of crossings waiting for it.
  void set_fronts(const SweepScene& scene, const std::vector<SweepEvent>& events) {
    fronts_.assign((events.size() + 1) * pixels_, std::numeric_limits<float>::infinity());
    for (std::size_t k = events.size(); k-- > 0;) {
      const format::Bounds& b = scene.bounds(events[k].id);
      float* row = &fronts_[k * pixels_];
      const float* next = row + pixels_;
      for (std::size_t i = 0; i < pixels_; ++i) row[i] = std::min(next[i], ray_entry(b, i));
    }
  }
  double front(std::size_t event, std::size_t i) const { return fronts_[event * pixels_ + i]; }

  // Composites, per pixel, the segments whose both ends lie in front of the pixel's front for
  // event `event` (all of them once past the last event).
  bool composite_front(const SweepScene& scene, std::size_t event) {
    bool any = false;
    for (std::size_t i = 0; i < pixels_; ++i) any = composite_pixel(i, scene, front(event, i)) || any;
    return any;
  }

  bool composite_pixel(std::size_t i, const SweepScene& scene, double front) {
    auto& list = lists_[i];
    if (done_[i] || list.size() < 2) return false;
    // The list is kept sorted: crossings pushed since the last pass are sorted and merged in.
    // Exit flags change only when the registry learns a seam holder; then all are sorted again.
    const std::uint64_t epoch = scene.seams().epoch();
    const std::size_t sorted = sorted_epoch_[i] == epoch ? sorted_count_[i] : 0;
    if (sorted < list.size()) {
      const auto& seams = scene.seams();
      for (auto c = list.begin() + static_cast<std::ptrdiff_t>(sorted); c != list.end(); ++c)
        c->exit = c->leaving && !c->shared && (c->seam == kNoSeam || seams[c->seam].holders < 2);
      const auto middle = list.begin() + static_cast<std::ptrdiff_t>(sorted);
      std::sort(middle, list.end());
      if (sorted > 0 && *middle < *(middle - 1)) {
        merged_.resize(list.size());
        std::merge(list.begin(), middle, middle, list.end(), merged_.begin());
        std::copy(merged_.begin(), merged_.end(), list.begin());
      }
      sorted_epoch_[i] = epoch;
      sorted_count_[i] = static_cast<std::uint32_t>(list.size());
    }
    if (!(list[1].t < front)) return false;
    const auto final_end = std::partition_point(list.begin(), list.end(), [&](const Crossing& c) { return c.t < front; });
    const std::size_t k = static_cast<std::size_t>(final_end - list.begin());
    if (k < 2) return false;
    const SegmentIntegrator& integrate = scene.integrator();
    const double cutoff = scene.options().opacity_cutoff;
    // Locals: the kernel is an opaque call, after which members would be loaded again.
    bool finished = false;
    PixelSum sum = sums_[i];
    const double norm = norm_[i];
    const Crossing* c = list.data();
    for (std::size_t j = 0; j + 1 < k && !finished; ++j) {
      if (sum.alpha >= cutoff) finished = true;
      else if (!c[j].exit && !zero_.covers(c[j].s, c[j + 1].s))  // invisible: adds exactly nothing
        sum.add(integrate(c[j].s, c[j + 1].s, (c[j + 1].t - c[j].t) * norm));
    }
    sums_[i] = sum;
    if (finished || sum.alpha >= cutoff) {
      done_[i] = 1;
      --remaining_;
      if (list.capacity() > 4 * kListCap) release(list);
      list.clear();
    } else {
      list.erase(list.begin(), list.begin() + static_cast<std::ptrdiff_t>(k - 1));  // the last is the next start
    }
    sorted_count_[i] = static_cast<std::uint32_t>(list.size());
    // What is left cannot be composited yet: force again only once the list has doubled, so a
    // long backlog costs amortised O(1) per crossing instead of a pass per crossing.
    cap_[i] = static_cast<std::uint32_t>(std::max(kListCap, 2 * list.size()));
    return true;
  }

  void store(Image& image) const { detail::store_tile(tile_, sums_, image); }

 private:
  // Entry depth of pixel i's ray into box b grown by a margin (so that a crossing on the box's
  // surface, which the crossing test's slack may still report, lies behind it), rounded down to a
  // float; infinity when the ray misses.
  float ray_entry(const format::Bounds& b, std::size_t i) const {
    const Vec3& o = origin_[i];
    const Vec3& d = direction_[i];
    double enter = 0, leave = std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < 3; ++a) {
      const double margin = 1e-9 * (std::abs(b.min[a]) + std::abs(b.max[a]) + (b.max[a] - b.min[a])) + 1e-300;
      const double lo = b.min[a] - margin, hi = b.max[a] + margin;
      if (d[a] == 0) {
        if (o[a] < lo || o[a] > hi) return std::numeric_limits<float>::infinity();
        continue;
      }
      double t0 = (lo - o[a]) / d[a], t1 = (hi - o[a]) / d[a];
      if (t0 > t1) std::swap(t0, t1);
      enter = std::max(enter, t0);
      leave = std::min(leave, t1);
    }
    if (!(enter <= leave)) return std::numeric_limits<float>::infinity();
    enter = std::max(0.0, enter * (1 - 1e-9));
    float rounded = static_cast<float>(enter);
    if (static_cast<double>(rounded) > enter) rounded = std::nextafter(rounded, 0.0f);
    return rounded;
  }

  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y - tile_.y0) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x - tile_.x0);
  }

  // A seam face is projected by its holder of non-zero volume first in front-to-back order.
  static bool projects_seam(const SweepScene& scene, const SeamState& state, std::int64_t self, std::int32_t own_rank) {
    for (const std::int32_t other : state.nonflat)
      if (other >= 0 && other != self && scene.rank(other) >= 0 && scene.rank(other) < own_rank) return false;
    return true;
  }

  // Pixel box of some points (their per-view pixel bounds) within the tile; false when empty.
  // A point reaching the eye plane: the whole tile.
  bool box(std::initializer_list<const PointPixels*> points, std::array<int, 4>& out) const {
    int x0 = std::numeric_limits<int>::max(), y0 = x0, x1 = std::numeric_limits<int>::min(), y1 = x1;
    for (const PointPixels* p : points) {
      if (p->eye) {
        out = {tile_.x0, tile_.y0, tile_.x1 - 1, tile_.y1 - 1};
        return true;
      }
      x0 = std::min<int>(x0, p->x0);
      y0 = std::min<int>(y0, p->y0);
      x1 = std::max<int>(x1, p->x1);
      y1 = std::max<int>(y1, p->y1);
    }
    out = {std::max(tile_.x0, x0), std::max(tile_.y0, y0), std::min(tile_.x1 - 1, x1), std::min(tile_.y1 - 1, y1)};
    return out[0] <= out[2] && out[1] <= out[3];
  }

  std::int64_t project_face(const SweepMetaCell& m, std::uint32_t face, std::uint32_t seam) {
    const std::array<std::uint32_t, 4> v = m.face_vertices[face];
    const std::size_t ia = v[0], ib = v[1], ic = v[2];
    const Vec3 &a = m.cell.points[ia], &b = m.cell.points[ib], &c = m.cell.points[ic];
    const std::vector<double>& scalar = m.cell.fields[0];
    const double sa = scalar[ia], sb = scalar[ib], sc = scalar[ic];
    std::array<int, 4> bb;
    if (!box({&m.pixels[ia], &m.pixels[ib], &m.pixels[ic]}, bb)) return 0;
    Vec3 outward = cross(sub(b, a), sub(c, a));
    const bool flipped = dot(outward, sub(m.cell.points[v[3]], a)) > 0;
    if (flipped) outward = {-outward[0], -outward[1], -outward[2]};
    const bool shared = (m.face_flags[face] & SweepMetaCell::kShared) != 0;
    const Vec3 e1 = sub(b, a), e2 = sub(c, a);
    const double s_lo = std::min({sa, sb, sc}), s_hi = std::max({sa, sb, sc});
    std::int64_t added = 0;
    constexpr double kSlack = 1e-12;  // prefer a duplicate crossing on an edge to a missing one
    if (common_origin_) {
      // A perspective camera's rays share their origin O: with T = O - a, the ray O + t d hits the
      // plane where u = d.(e2 x T) / det, v = d.(T x e1) / det, t = e2.(T x e1) / det and
      // det = d.(e2 x e1) (the same scalar triple products the general test forms per pixel,
      // grouped once per face). With d = forward + column(x) right + row(y) up, each of the three
      // dot products is its row's part plus column(x) times a per-face constant: two flops a
      // pixel. The bounds on u, v and t are tested on the numerators against |det| (no division
      // for a miss), and outward.d is -det (e2 x e1 is e1 x e2 negated component by component).
      const Vec3 tv = sub(origin_[0], a), qv = cross(tv, e1), n = cross(e2, e1), mv = cross(e2, tv);
      const double t_numerator = dot(e2, qv);
      const double n_right = dot(right_, n), m_right = dot(right_, mv), q_right = dot(right_, qv);
      const double n_forward = dot(forward_, n), m_forward = dot(forward_, mv), q_forward = dot(forward_, qv);
      const double n_up = dot(up_, n), m_up = dot(up_, mv), q_up = dot(up_, qv);
      constexpr double kLow = -kSlack, kHigh = 1 + kSlack;
      for (int y = bb[1]; y <= bb[3]; ++y) {
        const std::size_t row = index(bb[0], y) - static_cast<std::size_t>(bb[0]);
        const double r = rows_[static_cast<std::size_t>(y - tile_.y0)];
        const double n_row = n_forward + r * n_up, m_row = m_forward + r * m_up, q_row = q_forward + r * q_up;
        for (int x = bb[0]; x <= bb[2]; ++x) {
          const std::size_t i = row + static_cast<std::size_t>(x);
          if (done_[i]) continue;
          const double column = columns_[static_cast<std::size_t>(x - tile_.x0)];
          const double det = n_row + column * n_right, un = m_row + column * m_right, vn = q_row + column * q_right;
          const double sign = det < 0 ? -1.0 : 1.0, size = sign * det, us = sign * un, vs = sign * vn;
          const bool hit = (size > 0) & (us >= kLow * size) & (us <= kHigh * size) & (vs >= kLow * size) &
                           (us + vs <= kHigh * size) & (sign * t_numerator > 0);
          if (!hit) continue;
          const double inverse = 1 / det, u = un * inverse, w = vn * inverse;
          add_crossing(i, t_numerator * inverse, std::clamp((1 - u - w) * sa + u * sb + w * sc, s_lo, s_hi), seam,
                       flipped ? det > 0 : det < 0, shared);
          ++added;
        }
      }
      return added;
    }
    for (int y = bb[1]; y <= bb[3]; ++y)
      for (int x = bb[0]; x <= bb[2]; ++x) {
        const std::size_t i = index(x, y);
        if (done_[i]) continue;
        const Vec3& o = origin_[i];
        const Vec3& d = direction_[i];
        const Vec3 pv = cross(d, e2);
        const double det = dot(e1, pv);
        if (det == 0) continue;
        const Vec3 tv = sub(o, a);
        const double u = dot(tv, pv) / det;
        if (u < -kSlack || u > 1 + kSlack) continue;
        const Vec3 qv = cross(tv, e1);
        const double v = dot(d, qv) / det;
        if (v < -kSlack || u + v > 1 + kSlack) continue;
        const double t = dot(e2, qv) / det;
        if (!(t > 0)) continue;
        const double s = std::clamp((1 - u - v) * sa + u * sb + v * sc, s_lo, s_hi);
        add_crossing(i, t, s, seam, dot(outward, d) > 0, shared);
        ++added;
      }
    return added;
  }

  [[gnu::always_inline]] void add_crossing(std::size_t i, double t, double s, std::uint32_t seam, bool leaving, bool shared) {
    auto& list = lists_[i];
    list.push_back({t, s, seam, leaving, shared, false});
    if (list.size() > cap_[i]) overflowing_.push_back(i);
  }

  // Rays whose origin lies inside this tet start with a crossing at depth 0.
  std::int64_t eye_inside(const SweepMetaCell& m, std::size_t c) {
    const auto& tet = m.cell.cells[c];
    bool reaches_eye = false;
    for (int k = 0; k < 4; ++k) reaches_eye = reaches_eye || m.pixels[static_cast<std::size_t>(tet[static_cast<std::size_t>(k)])].eye;
    if (!reaches_eye) return 0;
    std::array<int, 4> bb;
    if (!box({&m.pixels[static_cast<std::size_t>(tet[0])], &m.pixels[static_cast<std::size_t>(tet[1])],
              &m.pixels[static_cast<std::size_t>(tet[2])], &m.pixels[static_cast<std::size_t>(tet[3])]},
             bb))
      return 0;
    std::array<Vec3, 4> p;
    std::array<double, 4> s;
    for (int k = 0; k < 4; ++k) {
      p[static_cast<std::size_t>(k)] = m.cell.points[static_cast<std::size_t>(tet[static_cast<std::size_t>(k)])];
      s[static_cast<std::size_t>(k)] = m.cell.fields[0][static_cast<std::size_t>(tet[static_cast<std::size_t>(k)])];
    }
    std::int64_t added = 0;
    for (int y = bb[1]; y <= bb[3]; ++y)
      for (int x = bb[0]; x <= bb[2]; ++x) {
        const std::size_t i = index(x, y);
        if (done_[i]) continue;
        // Barycentric coordinates of the origin.
        const Vec3& o = origin_[i];
        const Vec3 e1 = sub(p[1], p[0]), e2 = sub(p[2], p[0]), e3 = sub(p[3], p[0]), r = sub(o, p[0]);
        const double det = dot(e1, cross(e2, e3));
        if (det == 0) continue;
        const double l1 = dot(r, cross(e2, e3)) / det, l2 = dot(e1, cross(r, e3)) / det, l3 = dot(e1, cross(e2, r)) / det;
        const double l0 = 1 - l1 - l2 - l3;
        if (l0 < 0 || l1 < 0 || l2 < 0 || l3 < 0) continue;
        lists_[i].push_back({0.0, l0 * s[0] + l1 * s[1] + l2 * s[2] + l3 * s[3], kNoSeam, false, true, false});
        ++added;
      }
    return added;
  }

  Tile tile_;
  int width_ = 0;
  std::size_t pixels_ = 0, remaining_ = 0;
  std::vector<Vec3> origin_, direction_;
  bool common_origin_ = false;  // every ray of the tile starts at the same point (perspective)
  Vec3 forward_{}, right_{}, up_{};         // the view's ray basis (View::column, View::row)
  std::vector<double> columns_, rows_;      // per tile column and row
  std::vector<double> norm_;
  std::vector<std::vector<Crossing>> lists_;
  std::vector<PixelSum> sums_;
  std::vector<char> done_;
  // Per pixel: how many leading crossings are sorted, under which registry epoch; the list length
  // that forces compositing.
  std::vector<std::uint64_t> sorted_epoch_;
  std::vector<std::uint32_t> sorted_count_, cap_;
  std::vector<Crossing> merged_;
  std::vector<std::size_t> overflowing_;
  std::vector<std::uint32_t> faces_;
  std::vector<double> later_near_;
  std::vector<float> fronts_;  // one row of pixels_ per event and one past the last, see set_fronts
  ZeroOpacity zero_;
};

}  // namespace

void sweep_faces(SweepScene& scene, std::size_t tile_index, Image& image, TileStats& stats) {
  const Tile tile = scene.grid().tile(tile_index);
  if (tile.x1 <= tile.x0 || tile.y1 <= tile.y0) return;
  const std::vector<SweepEvent> events = scene.candidates(tile, stats);
  thread_local FaceBuffer buffer;
  buffer.reset(scene.view(), tile, scene.tf());
  buffer.set_fronts(scene, events);
  for (std::size_t k = 0; k < events.size(); ++k) {
    auto start = Clock::now();
    if (buffer.composite_front(scene, k)) ++stats.compositing_passes;
    stats.seconds_composite += seconds_since(start);
    if (buffer.all_done()) {
      stats.terminated_early = true;
      break;
    }
    const SweepMetaCell& metacell = scene.get(events[k].id, tile_index, stats);
    start = Clock::now();
    stats.fragments += buffer.add_metacell(scene, metacell, tile_index, k + 1, stats.compositing_passes);
    stats.seconds_project += seconds_since(start);
  }
  const auto start = Clock::now();
  if (buffer.composite_front(scene, events.size())) ++stats.compositing_passes;
  stats.seconds_composite += seconds_since(start);
  buffer.store(image);
}

}  // namespace metacell::render::detail
