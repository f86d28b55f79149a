// zsweep_faces.cpp — ZSweep proper (Farias, Mitchell, Silva 2000) inside the meta-cell sweep.
//
// Instead of clipping rays against whole tets, every distinct face of the meta-cells read for a
// tile is projected once (faces shared by two meta-cells are recognised by their global vertex
// ids) and each covered pixel records a crossing (depth, scalar, face, leaves-its-tet). Between two
// consecutive crossings of a pixel the ray is inside one tet, unless the first is an exit: a face
// the ray leaves through that no other tet read for the tile shares. That is a boundary face of
// the mesh (the gap behind it, a hole, concavity or the outside, contributes nothing) or borders
// a meta-cell left unread because its scalar interval is invisible (contributing nothing either);
// not the container's boundary flags, which know nothing of unread meta-cells. Whether a face is
// shared is settled before its segments are composited: a meta-cell holding the far side of a
// face has its nearest depth in front of the crossing, so the sweep has read it. A crossing in
// front of the sweep depth is final once the next one is too, so each pixel composites the pairs
// in front of the next meta-cell's nearest depth; within a meta-cell faces are projected in order
// of their nearest vertex, and a list longer than 64 forces compositing up to there. A ray starting inside the mesh (camera inside)
// gets a crossing at depth 0 with the scalar of the tet holding its origin. Zero-volume tets are
// not projected (see tet_geometry.hpp) but do share their faces: they glue their neighbours.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "tet_geometry.hpp"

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
  std::uint32_t face;  // index into FaceBuffer::sharers_
  bool leaving;        // the ray leaves the face's projecting tet here
  bool exit;           // leaving and the face unshared: set before each sort
  // At equal depth an exit goes last, so the gap after it is the one skipped.
  bool operator<(const Crossing& o) const {
    if (t != o.t) return t < o.t;
    if (exit != o.exit) return !exit;
    return s < o.s;
  }
};

constexpr std::size_t kListCap = 64;  // VTK's ZSweep forces compositing beyond this

struct Face {
  std::array<Vec3, 3> p;
  std::array<double, 3> s;
  Vec3 outward;
  double near;  // nearest vertex depth: when the sweep reaches it
  std::uint32_t id;
};

using FaceKey = std::array<std::int64_t, 3>;
struct FaceKeyHash {
  std::size_t operator()(const FaceKey& k) const {
    std::size_t h = 1469598103934665603ull;
    for (auto v : k) h = (h ^ static_cast<std::size_t>(v)) * 1099511628211ull;
    return h;
  }
};

class FaceBuffer {
 public:
  FaceBuffer(const View& view, const Tile& tile) : view_(view), tile_(tile), width_(tile.x1 - tile.x0) {
    sharers_.push_back(2);  // face 0: the eye's own crossings, never an exit
    projected_.push_back(1);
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
        norm_[i] = std::sqrt(dot(direction_[i], direction_[i]));
      }
  }
  bool all_done() const { return remaining_ == 0; }

  // Projects the faces of one meta-cell not projected before, in order of nearest vertex depth;
  // returns the crossings added. When a pixel's list exceeds kListCap, the pixels composite what
  // lies in front of the sweep (the current face's nearest depth, or the next meta-cell's if that
  // is nearer): VTK's forced compositing, which bounds the lists without changing the result.
  std::int64_t add_metacell(const format::MetaCell& m, const TransferFunction& tf, double cutoff, double next_event,
                            std::int64_t& passes) {
    std::int64_t added = 0;
    const std::vector<double>& scalar = m.fields.at(0);
    faces_.clear();
    for (std::size_t c = 0; c < m.cells.size(); ++c) {
      std::array<Vec3, 4> p;
      std::array<double, 4> s;
      for (int k = 0; k < 4; ++k) {
        p[k] = m.points.at(static_cast<std::size_t>(m.cells[c][k]));
        s[k] = scalar.at(static_cast<std::size_t>(m.cells[c][k]));
      }
      const bool flat = zero_volume(p);  // its faces double its neighbours', normals arbitrary
      for (int f = 0; f < 4; ++f) {
        const int a = (f + 1) % 4, b = (f + 2) % 4, d = (f + 3) % 4;
        FaceKey key{m.global_ids.at(static_cast<std::size_t>(m.cells[c][a])),
                    m.global_ids.at(static_cast<std::size_t>(m.cells[c][b])),
                    m.global_ids.at(static_cast<std::size_t>(m.cells[c][d]))};
        std::sort(key.begin(), key.end());
        const std::uint32_t id = face_id(key);
        if (sharers_[id] < 2) ++sharers_[id];
        if (flat || projected_[id]) continue;
        projected_[id] = 1;
        Vec3 outward = cross(sub(p[b], p[a]), sub(p[d], p[a]));
        if (dot(outward, sub(p[f], p[a])) > 0) outward = {-outward[0], -outward[1], -outward[2]};
        const double near = std::min({view_.depth(p[a]), view_.depth(p[b]), view_.depth(p[d])});
        faces_.push_back({{p[a], p[b], p[d]}, {s[a], s[b], s[d]}, outward, near, id});
      }
      if (!flat) added += eye_inside(p, s);
    }
    std::sort(faces_.begin(), faces_.end(), [](const Face& x, const Face& y) { return x.near < y.near; });
    for (const Face& face : faces_) {
      overflowing_.clear();
      added += project_face(face);
      for (const std::size_t i : overflowing_)
        if (composite_pixel(i, tf, std::min(face.near, next_event), cutoff)) ++passes;
    }
    return added;
  }

  // Composites, per pixel, the segments whose both ends lie in front of `front`.
  bool composite_front(const TransferFunction& tf, double front, double cutoff) {
    bool any = false;
    for (std::size_t i = 0; i < lists_.size(); ++i) any = composite_pixel(i, tf, front, cutoff) || any;
    return any;
  }

  bool composite_pixel(std::size_t i, const TransferFunction& tf, double front, double cutoff) {
    auto& list = lists_[i];
    if (done_[i] || list.size() < 2) return false;
    for (Crossing& c : list) c.exit = c.leaving && sharers_[c.face] < 2;
    std::sort(list.begin(), list.end());
    const auto final_end = std::partition_point(list.begin(), list.end(), [&](const Crossing& c) { return c.t < front; });
    const std::size_t k = static_cast<std::size_t>(final_end - list.begin());
    if (k < 2) return false;
    bool finished = false;
    for (std::size_t j = 0; j + 1 < k && !finished; ++j) {
      if (sums_[i].alpha >= cutoff) finished = true;
      else if (!list[j].exit)
        sums_[i].add(integrate_segment(tf, list[j].s, list[j + 1].s, (list[j + 1].t - list[j].t) * norm_[i]));
    }
    if (finished || sums_[i].alpha >= cutoff) {
      done_[i] = 1;
      --remaining_;
      list = {};
    } else {
      list.erase(list.begin(), list.begin() + static_cast<std::ptrdiff_t>(k - 1));  // the last is the next start
    }
    return true;
  }

  void store(Image& image) const { detail::store_tile(tile_, sums_, image); }

 private:
  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y - tile_.y0) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x - tile_.x0);
  }

  // Pixel box of some points within the tile; false when empty. Points behind the eye: whole tile.
  template <std::size_t N>
  bool box(const std::array<Vec3, N>& pts, std::array<int, 4>& out) const {
    double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
    for (const Vec3& v : pts) {
      const Vec3 q = view_.project(v);
      if (!(q[2] > 1e-12)) {
        out = {tile_.x0, tile_.y0, tile_.x1 - 1, tile_.y1 - 1};
        return true;
      }
      x0 = std::min(x0, q[0]);
      x1 = std::max(x1, q[0]);
      y0 = std::min(y0, q[1]);
      y1 = std::max(y1, q[1]);
    }
    out = {std::max(tile_.x0, static_cast<int>(std::max(-1e9, std::floor(x0 - 0.5) - 1))),
           std::max(tile_.y0, static_cast<int>(std::max(-1e9, std::floor(y0 - 0.5) - 1))),
           std::min(tile_.x1 - 1, static_cast<int>(std::min(1e9, std::ceil(x1 - 0.5) + 1))),
           std::min(tile_.y1 - 1, static_cast<int>(std::min(1e9, std::ceil(y1 - 0.5) + 1)))};
    return out[0] <= out[2] && out[1] <= out[3];
  }

  std::int64_t project_face(const Face& face) {
    const Vec3 &a = face.p[0], &b = face.p[1], &c = face.p[2];
    const double sa = face.s[0], sb = face.s[1], sc = face.s[2];
    std::array<int, 4> bb;
    if (!box(face.p, bb)) return 0;
    const Vec3 e1 = sub(b, a), e2 = sub(c, a);
    std::int64_t added = 0;
    constexpr double kSlack = 1e-12;  // prefer a duplicate crossing on an edge to a missing one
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
        const double s = std::clamp((1 - u - v) * sa + u * sb + v * sc, std::min({sa, sb, sc}), std::max({sa, sb, sc}));
        lists_[i].push_back({t, s, face.id, dot(face.outward, d) > 0, false});
        if (lists_[i].size() > kListCap) overflowing_.push_back(i);
        ++added;
      }
    return added;
  }

  // Rays whose origin lies inside this tet start with a crossing at depth 0.
  std::int64_t eye_inside(const std::array<Vec3, 4>& p, const std::array<double, 4>& s) {
    bool reaches_eye = false;
    for (const Vec3& v : p) reaches_eye = reaches_eye || !(view_.depth(v) > 1e-12);
    if (!reaches_eye) return 0;
    std::array<int, 4> bb;
    if (!box(p, bb)) return 0;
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
        lists_[i].push_back({0.0, l0 * s[0] + l1 * s[1] + l2 * s[2] + l3 * s[3], 0, false, false});
        ++added;
      }
    return added;
  }

  const View& view_;
  Tile tile_;
  int width_;
  std::vector<Vec3> origin_, direction_;
  std::vector<double> norm_;
  std::vector<std::vector<Crossing>> lists_;
  std::vector<PixelSum> sums_;
  std::vector<char> done_;
  std::size_t remaining_ = 0;
  // Every face met in the tile's meta-cells so far: how many tets hold it (capped at 2), and
  // whether it has been projected (by its first tet of non-zero volume).
  std::uint32_t face_id(const FaceKey& key) {
    const auto [it, inserted] = ids_.try_emplace(key, static_cast<std::uint32_t>(sharers_.size()));
    if (inserted) {
      sharers_.push_back(0);
      projected_.push_back(0);
    }
    return it->second;
  }
  std::unordered_map<FaceKey, std::uint32_t, FaceKeyHash> ids_;
  std::vector<std::uint8_t> sharers_, projected_;
  std::vector<Face> faces_;
  std::vector<std::size_t> overflowing_;
};

}  // namespace

void sweep_faces(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const View& view,
                 const Tile& tile, const RenderOptions& options, const std::vector<SweepEvent>& events, Image& image,
                 TileStats& stats) {
  FaceBuffer buffer(view, tile);
  for (std::size_t k = 0; k < events.size(); ++k) {
    const SweepEvent& e = events[k];
    const double next_event = k + 1 < events.size() ? events[k + 1].near_depth : std::numeric_limits<double>::infinity();
    auto start = Clock::now();
    if (buffer.composite_front(tf, e.near_depth, options.opacity_cutoff)) ++stats.compositing_passes;
    stats.seconds_composite += seconds_since(start);
    if (buffer.all_done()) {
      stats.terminated_early = true;
      break;
    }
    const format::MetaCell metacell = detail::read_counted(reader, e.id, field, stats);
    start = Clock::now();
    stats.fragments += buffer.add_metacell(metacell, tf, options.opacity_cutoff, next_event, stats.compositing_passes);
    stats.seconds_project += seconds_since(start);
  }
  const auto start = Clock::now();
  if (buffer.composite_front(tf, std::numeric_limits<double>::infinity(), options.opacity_cutoff)) ++stats.compositing_passes;
  stats.seconds_composite += seconds_since(start);
  buffer.store(image);
}

}  // namespace metacell::render::detail
