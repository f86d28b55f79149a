// metacell/render.hpp — out-of-core volume rendering of meta-cells (paper §4; REFERENCES §3, §4).
//
// A transfer function maps the scalar to colour and attenuation (per unit world length); the
// segment kernel integrates one ray segment through a linear tet exactly; a tile renderer sweeps
// the meta-cells overlapping one image tile front to back, reading each only when the sweep
// reaches it. The MPI driver (metacell-render) hands tiles to workers.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "metacell/format.hpp"

namespace metacell::render {

using Vec3 = std::array<double, 3>;

// Bad render input (transfer function, camera file, image): the message names the file and place.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---- transfer function ----------------------------------------------------------------------
// Piecewise linear in absolute scalar values; clamped to the end values outside the points.
struct TransferFunction {
  std::string name;
  std::vector<double> color_x;  // increasing
  std::vector<Vec3> color;      // RGB in 0..1, linear between points (non-RGB spaces are resampled)
  std::vector<double> opacity_x;  // increasing
  std::vector<double> opacity;    // attenuation per unit world length
  Vec3 nan_color{1, 1, 0};

  Vec3 color_at(double s) const;
  double opacity_at(double s) const;
  // Sorted control points of colour and opacity: where a segment must be split.
  std::vector<double> breakpoints() const;
  // True when the attenuation is zero over all of [lo, hi] (such meta-cells are never read).
  bool invisible(double lo, double hi) const;
  // Multiplies every attenuation by `factor` (finite, > 0): the same map, denser or thinner.
  void scale_opacity(double factor);
};

// A ParaView preset file (JSON array of objects; the first is used). Throws RenderError naming
// the file and the JSON path of the problem.
TransferFunction load_transfer_function(const std::filesystem::path& file);
// Built-in maps over [lo, hi]: "grayscale-ramp", "cool-warm-ramp", "constant" (tau 1, white).
TransferFunction builtin_transfer_function(const std::string& name, double lo, double hi);
// A file if `spec` names an existing file, else a built-in name.
TransferFunction resolve_transfer_function(const std::string& spec, double lo, double hi);

// ---- segment kernel ---------------------------------------------------------------------------
// Emission (premultiplied colour) and opacity of one segment.
struct Segment {
  Vec3 color{0, 0, 0};
  double alpha = 0;
};

// The exact integral for tau and C linear along a segment of length `length`.
Segment integrate_linear(double length, double tau_front, double tau_back, const Vec3& c_front,
                         const Vec3& c_back);
// The scalar is linear from s_front to s_back; split at every control point crossed.
Segment integrate_segment(const TransferFunction& tf, double s_front, double s_back, double length);

// integrate_segment with the transfer function's colour and opacity formed once as linear pieces
// over the union of their control points (integrate_segment forms them on every call): a
// segment inside one piece costs one search and no division.
class ExactKernel {
 public:
  explicit ExactKernel(const TransferFunction& tf);
  Segment operator()(double s_front, double s_back, double length) const;

 private:
  // Over piece k: value(s) = value0 + slope * (s - origin).
  struct Piece {
    double origin, tau0, tau_slope;
    Vec3 color0, color_slope;
  };
  Segment piece(std::size_t k, double s0, double s1, double length) const;
  std::size_t piece_of(double s) const;
  std::vector<double> x_;      // the control points of both tables, increasing
  std::vector<Piece> pieces_;  // below x_[0], between consecutive points, above the last
  // Equal bins over [x_.front(), x_.back()]: per bin, a piece at or before that of any scalar in it.
  static constexpr int kBins = 64;
  std::vector<std::uint32_t> bin_piece_;
  double bin_scale_ = 0;
};

// The cheap approximation: the segment taken as homogeneous at the scalar of its midpoint.
Segment integrate_midpoint(const TransferFunction& tf, double s_front, double s_back, double length);

// A pre-integration table over (s_front, s_back) (src/preintegration.cpp says what it approximates).
class PreintegrationTable {
 public:
  // `size` samples per scalar axis over the transfer function's control points (2..kMaxSize).
  PreintegrationTable(const TransferFunction& tf, int size);
  static constexpr int kMaxSize = 2048;
  int size() const { return size_; }
  Segment lookup(double s_front, double s_back, double length) const;

 private:
  // Means over the scalar interval [s_i, s_j] (the point values when i == j), attenuation divided
  // by tau_scale_ so that floats neither overflow nor lose range.
  struct Entry {
    float tau;           // mean attenuation
    float tau_color[3];  // mean of attenuation x colour
  };
  int size_ = 0;
  double lo_ = 0, hi_ = 0, step_ = 1, tau_scale_ = 1;
  Vec3 color_lo_{}, color_hi_{};
  double tau_lo_ = 0, tau_hi_ = 0;
  std::vector<Entry> entries_;  // size_ x size_, row = s_front index
};

// Which segment kernel a render integrates with: chosen once per render, not per segment.
enum class IntegrationKernel { exact, midpoint, preintegrated };
// "exact", "midpoint", "preintegrated"; parse throws RenderError for anything else.
IntegrationKernel parse_kernel(const std::string& name);
const char* kernel_name(IntegrationKernel kernel);

class SegmentIntegrator {
 public:
  SegmentIntegrator(const TransferFunction& tf, IntegrationKernel kernel, int preint_size);
  IntegrationKernel kernel() const { return kernel_; }
  Segment operator()(double s_front, double s_back, double length) const {
    if (exact_) return (*exact_)(s_front, s_back, length);  // the default (exact_ is set for it alone)
    if (table_) return table_->lookup(s_front, s_back, length);
    return integrate_midpoint(*tf_, s_front, s_back, length);
  }

 private:
  const TransferFunction* tf_;
  IntegrationKernel kernel_;
  std::shared_ptr<const PreintegrationTable> table_;  // preintegrated only
  std::shared_ptr<const ExactKernel> exact_;          // exact only
};

// 1 - Psi, Psi - zeta and zeta for a = D tau_f, b = D tau_b (REFERENCES §4), all without cancellation.
struct PsiTerms {
  double one_minus_psi = 0;
  double psi_minus_zeta = 0;
  double zeta = 1;
};
PsiTerms psi_terms(double a, double b);
double erfcx(double x);   // exp(x^2) erfc(x), x >= 0
double dawson(double x);  // exp(-x^2) * integral_0^x exp(t^2) dt, x >= 0

// Front-to-back accumulation of one pixel (premultiplied colour).
struct PixelSum {
  Vec3 rgb{0, 0, 0};
  double alpha = 0;
  void add(const Segment& s) {
    const double t = 1 - alpha;
    for (int c = 0; c < 3; ++c) rgb[c] += t * s.color[c];
    alpha += t * s.alpha;
  }
};

// ---- camera -------------------------------------------------------------------------------------
struct Camera {
  Vec3 position{0, 0, 1};
  Vec3 focal_point{0, 0, 0};
  Vec3 view_up{0, 1, 0};
  double view_angle = 30;  // degrees, vertical
  bool orthographic = false;
  double parallel_scale = 1;  // half the view height in world units (orthographic)
};

// The bench rule: focal = centre, direction (0,-1,0.5), up (0,0,1), distance = half diagonal / sin 15 deg.
Camera default_camera(const format::Bounds& bounds);
// VTK's Azimuth (about view up through the focal point), Elevation, then Zoom (divides the view).
Camera orbit(Camera camera, double azimuth, double elevation, double zoom);
// {"position":[..], "focal_point":[..], "view_up":[..], "view_angle":30, "orthographic":false, "parallel_scale":1}
Camera load_camera(const std::filesystem::path& file);

// Rays and projection for one camera and image size. Ray parameter = depth along the view direction.
class View {
 public:
  View(const Camera& camera, int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }
  // Ray through the centre of pixel (x, y), y = 0 the top row: point(t) = origin + t * direction,
  // t = depth in front of the eye.
  void ray(int x, int y, Vec3& origin, Vec3& direction) const;
  // ray() is, for a perspective camera, direction = forward + column(x) right + row(y) up (an
  // orthographic one moves the origin by the same amounts instead).
  double column(int x) const { return ((x + 0.5) / width_ * 2 - 1) * half_width_; }
  double row(int y) const { return (1 - (y + 0.5) / height_ * 2) * half_height_; }
  const Vec3& forward() const { return forward_; }
  const Vec3& right() const { return right_; }
  const Vec3& up() const { return up_; }
  bool orthographic() const { return camera_.orthographic; }
  // Continuous pixel coordinates (x right, y down) and depth of a world point.
  Vec3 project(const Vec3& p) const;
  double depth(const Vec3& p) const;

 private:
  Camera camera_;
  int width_, height_;
  Vec3 forward_{}, right_{}, up_{};
  double half_height_ = 1, half_width_ = 1;  // at depth 1 (perspective) or in world units (ortho)
};

// ---- images -------------------------------------------------------------------------------------
// Linear premultiplied RGBA floats, row-major, row 0 at the top.
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;
  // The view pixel rgba[0] stands for: a worker renders a tile into an image of just the tile's
  // size, so its memory is bounded by the tile, not by the whole picture.
  int x0 = 0, y0 = 0;
};

// Over the background, 8-bit RGB (or RGBA unpremultiplied when `with_alpha`); via a temp file + rename.
void write_png(const Image& image, const std::filesystem::path& file, const Vec3& background, bool with_alpha = false);
// PFM: RGB floats over the background (linear).
void write_pfm(const Image& image, const std::filesystem::path& file, const Vec3& background);
// RGB(A) in 0..1 from a PNG or PFM (alpha = 1 when absent), for comparisons.
Image read_image(const std::filesystem::path& file);

struct ImageDifference {
  Vec3 rmse{0, 0, 0};     // per channel, 0..1 units
  Vec3 max_abs{0, 0, 0};  // per channel, 0..1 units
  double rmse_all = 0;
  double psnr = 0;  // dB over RGB, peak 1; infinity when identical
};
// RGB channels; throws RenderError when the sizes differ.
ImageDifference compare_images(const Image& a, const Image& b);

// ---- rendering ----------------------------------------------------------------------------------
struct RenderOptions {
  int tiles_x = 16, tiles_y = 16;
  double opacity_cutoff = 0.999;  // a pixel stops at this accumulated opacity (1 = never)
  // true: ZSweep proper, faces projected and crossings paired per pixel (src/zsweep_faces.cpp);
  // false: rays clipped against whole tets in the same meta-cell sweep (src/zsweep.cpp).
  bool face_sweep = true;
  // false: read meta-cells even when their scalar interval maps to zero attenuation (to check that
  // leaving them out changes nothing).
  bool skip_invisible = true;
  // A TileRenderer keeps read meta-cells (their faces, and per view their points' depths and pixels)
  // up to about this many bytes, so tiles and views sharing a meta-cell read and project it once.
  std::size_t cache_bytes = std::size_t{80} << 20;
  // Meta-cells the cache evicts are kept, built, in an unlinked scratch file of at most this many
  // bytes in spill_dir (empty: the system's temporary directory) and read back from there instead
  // of being read and built again; 0 turns this off.
  std::uint64_t spill_bytes = std::uint64_t{4} << 30;
  std::string spill_dir;
  // The segment kernel (exact: the closed forms and quadrature of src/ray_integral.cpp) and the
  // pre-integration table's samples per scalar axis.
  IntegrationKernel kernel = IntegrationKernel::exact;
  int preint_size = 256;
};

struct Tile {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pixel range [x0, x1) x [y0, y1)
};
std::vector<Tile> make_tiles(int width, int height, int tiles_x, int tiles_y);

struct TileStats {
  std::int64_t metacells_overlapping = 0;
  std::int64_t metacells_invisible = 0;  // skipped without reading: zero opacity over their range
  std::int64_t metacells_read = 0;    // swept by the tile (from the file or kept from before)
  std::int64_t metacells_loaded = 0;  // of those, read from the file for this tile
  std::int64_t bytes_read = 0;        // from the file
  std::int64_t metacells_restored = 0;  // of those read, taken back from the scratch file (built)
  std::int64_t bytes_restored = 0;      // from the scratch file
  std::int64_t fragments = 0;  // ray segments through tets
  std::int64_t compositing_passes = 0;
  bool terminated_early = false;
  double seconds_read = 0, seconds_project = 0, seconds_composite = 0;
  void add(const TileStats& other);
};

// Renders tiles of one view after another, keeping what tiles and views share (a worker's state).
// Tiles are those of make_tiles(view size, options.tiles_x, options.tiles_y), by index.
class TileRenderer {
 public:
  TileRenderer(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf, const RenderOptions& options);
  ~TileRenderer();
  TileRenderer(const TileRenderer&) = delete;
  TileRenderer& operator=(const TileRenderer&) = delete;
  void set_view(const View& view);
  // A view with `only` as its single tile (index 0).
  void set_view(const View& view, const Tile& only);
  std::size_t tile_count() const;
  Tile tile(std::size_t index) const;
  // Renders the tile into `image` (which must have the view's size).
  void render(std::size_t index, Image& image, TileStats& stats);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// Tile indices (row-major, as TileRenderer numbers them) along a Hilbert curve: neighbours in the
// order are neighbours on screen, so consecutive tiles share most of their meta-cells.
std::vector<int> hilbert_tile_order(int columns, int rows);

// Which tile a renderer takes next. Dynamic (self-scheduling): the Hilbert order is cut into one
// run per renderer; each takes the next tile of its own run and, when that is empty, the back half
// of the longest run left, so every renderer keeps moving through neighbouring tiles (and kept
// meta-cells) until the very end. Static: tile k (row-major) goes to renderer k mod renderers.
class TileSchedule {
 public:
  TileSchedule(int columns, int rows, int renderers, bool fixed);
  // The next tile for renderer r (0-based), or -1 when none is left for it.
  int next(int renderer);

 private:
  struct Run {
    std::size_t begin = 0, end = 0;  // into order_
  };
  std::vector<int> order_;
  std::vector<Run> runs_;
  bool fixed_;
  int renderers_;
  std::vector<int> fixed_next_;
  int tiles_;
};

// Renders one tile into `image` (which must have the view's size). The meta-cells overlapping the
// tile are swept front to back by nearest depth; see src/zsweep.cpp for the algorithm.
void render_tile(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                 const View& view, const Tile& tile, const RenderOptions& options, Image& image,
                 TileStats& stats);
// All tiles in one process.
Image render_tiles(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                   const View& view, const RenderOptions& options, TileStats& stats);
// Obviously correct and slow: every pixel's ray against every tet (bounding-box culled), always
// with the exact kernel. `threads` = 0: one per core; the image does not depend on it.
Image render_reference(format::ContainerReader& reader, std::size_t field, const TransferFunction& tf,
                       const View& view, unsigned threads = 0);

}  // namespace metacell::render
