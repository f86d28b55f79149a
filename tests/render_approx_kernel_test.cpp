// The cheap segment kernels (midpoint, pre-integration table) against the exact one, the kernel
// switch in the tile renderer, and the reference renderer's independence of its thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "metacell/preprocess.hpp"
#include "metacell/render.hpp"
#include "render_test_support.hpp"

namespace mr = metacell::render;
namespace fs = std::filesystem;

namespace {

// Largest absolute difference over alpha and the three premultiplied colour channels.
double difference(const mr::Segment& a, const mr::Segment& b) {
  double d = std::abs(a.alpha - b.alpha);
  for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(a.color[c] - b.color[c]));
  return d;
}

// The same, relative to the exact segment's alpha (what compositing scales it by).
double relative(const mr::Segment& approx, const mr::Segment& exact) { return difference(approx, exact) / exact.alpha; }

void expect_in_range(const mr::Segment& s, const std::string& what) {
  EXPECT_TRUE(std::isfinite(s.alpha)) << what;
  EXPECT_GE(s.alpha, 0.0) << what;
  EXPECT_LE(s.alpha, 1.0) << what;
  for (int c = 0; c < 3; ++c) {
    EXPECT_TRUE(std::isfinite(s.color[c])) << what;
    EXPECT_GE(s.color[c], 0.0) << what;
    EXPECT_LE(s.color[c], s.alpha * (1 + 1e-6)) << what;  // the map's colours are within [0, 1]
  }
}

}  // namespace

TEST(RenderApproxKernel, ThinHomogeneousSegmentsAgreeWithExact) {
  const mr::TransferFunction tf = metacell::testing::radius_test_tf();
  const mr::PreintegrationTable table(tf, 256);
  // Away from control points the table is linear along its diagonal, so only float rounding is left.
  for (const double s : {0.3, 1.1, 1.5})
    for (const double length : {1e-4, 1e-2, 0.1}) {
      const mr::Segment exact = mr::integrate_segment(tf, s, s, length);
      EXPECT_LE(relative(mr::integrate_midpoint(tf, s, s, length), exact), 1e-12) << s << " " << length;
      EXPECT_LE(relative(table.lookup(s, s, length), exact), 1e-5) << s << " " << length;
    }
  // Nearly homogeneous (a 1e-3 scalar change) and thin: both within 1e-2 of alpha.
  for (const double s : {0.3, 0.7, 1.1})
    for (const double length : {1e-3, 1e-2}) {
      const mr::Segment exact = mr::integrate_segment(tf, s, s + 1e-3, length);
      EXPECT_LE(relative(mr::integrate_midpoint(tf, s, s + 1e-3, length), exact), 1e-2) << s << " " << length;
      EXPECT_LE(relative(table.lookup(s, s + 1e-3, length), exact), 1e-2) << s << " " << length;
    }
}

TEST(RenderApproxKernel, ErrorsShrinkWithShorterSegments) {
  // A ray through a linear field: ds/dL = 1, starting at 0.5 (the segment crosses 0.6 and 0.8).
  const mr::TransferFunction tf = metacell::testing::radius_test_tf();
  const mr::PreintegrationTable table(tf, 1024);
  double last_mid = std::numeric_limits<double>::infinity(), last_pre = last_mid;
  for (const double length : {0.4, 0.2, 0.1, 0.05, 0.025, 0.0125}) {
    const mr::Segment exact = mr::integrate_segment(tf, 0.5, 0.5 + length, length);
    const double mid = difference(mr::integrate_midpoint(tf, 0.5, 0.5 + length, length), exact);
    const double pre = difference(table.lookup(0.5, 0.5 + length, length), exact);
    std::printf("length %-7g alpha %.4f  midpoint error %.3e  preintegrated (1024) error %.3e\n", length, exact.alpha,
                mid, pre);
    EXPECT_LT(mid, last_mid) << length;
    EXPECT_LT(pre, last_pre) << length;
    last_mid = mid;
    last_pre = pre;
  }
  EXPECT_LT(last_mid, 1e-3);
  EXPECT_LT(last_pre, 1e-4);
}

TEST(RenderApproxKernel, TableErrorShrinksWithItsSize) {
  const mr::TransferFunction tf = metacell::testing::radius_test_tf();
  // Alpha has no error but the table's; the colour of a very thin segment nearly none either.
  double last_alpha = std::numeric_limits<double>::infinity(), last_thin = last_alpha;
  for (const int size : {8, 32, 128, 512, 2048}) {
    const mr::PreintegrationTable table(tf, size);
    double alpha_error = 0, thin_error = 0;
    for (const auto& [s0, s1] : {std::pair{0.55, 0.85}, std::pair{1.62, 0.33}, std::pair{0.05, 1.69}}) {
      const mr::Segment exact = mr::integrate_segment(tf, s0, s1, 0.5);
      alpha_error = std::max(alpha_error, std::abs(table.lookup(s0, s1, 0.5).alpha - exact.alpha));
      const mr::Segment thin = mr::integrate_segment(tf, s0, s1, 1e-5);
      thin_error = std::max(thin_error, relative(table.lookup(s0, s1, 1e-5), thin));
    }
    std::printf("table %4d: alpha error %.3e (length 0.5), thin colour error %.3e of alpha\n", size, alpha_error,
                thin_error);
    EXPECT_LT(alpha_error, last_alpha) << size;
    EXPECT_LT(thin_error, last_thin) << size;
    last_alpha = alpha_error;
    last_thin = thin_error;
  }
  EXPECT_LT(last_alpha, 1e-5);
  EXPECT_LT(last_thin, 1e-4);
}

TEST(RenderApproxKernel, PreintegrationSeesASpikeTheMidpointMisses) {
  mr::TransferFunction tf;
  tf.color_x = {0, 1};
  tf.color = {mr::Vec3{1, 0, 0}, mr::Vec3{0, 0, 1}};
  tf.opacity_x = {0, 0.49, 0.5, 0.51, 1};
  tf.opacity = {0, 0, 40, 0, 0};
  const mr::PreintegrationTable table(tf, 512);
  const mr::Segment exact = mr::integrate_segment(tf, 0.3, 0.6, 0.1);  // midpoint 0.45: no attenuation there
  const mr::Segment mid = mr::integrate_midpoint(tf, 0.3, 0.6, 0.1);
  const mr::Segment pre = table.lookup(0.3, 0.6, 0.1);
  std::printf("spike: exact alpha %.5f, midpoint %.5f, preintegrated %.5f\n", exact.alpha, mid.alpha, pre.alpha);
  EXPECT_GT(exact.alpha, 0.01);
  EXPECT_EQ(mid.alpha, 0.0);
  EXPECT_LT(difference(pre, exact), 0.05 * exact.alpha);
}

TEST(RenderApproxKernel, ScalarsBeyondTheMapWeighInAsItsEndValues) {
  const mr::TransferFunction tf = metacell::testing::radius_test_tf();  // control points 0 .. 1.7
  const mr::PreintegrationTable table(tf, 512);
  for (const auto& [s0, s1] : {std::pair{-1.0, 0.5}, std::pair{1.2, 3.0}, std::pair{-2.0, 4.0}, std::pair{5.0, 6.0}}) {
    const mr::Segment exact = mr::integrate_segment(tf, s0, s1, 1e-3);
    EXPECT_LE(relative(table.lookup(s0, s1, 1e-3), exact), 1e-3) << s0 << " " << s1;
  }
}

TEST(RenderApproxKernel, StiffAndZeroLengthSegmentsStayInRange) {
  for (const double scale : {1e6, 1e-6, 1e300}) {
    mr::TransferFunction tf = metacell::testing::radius_test_tf();
    tf.scale_opacity(scale);
    const mr::PreintegrationTable table(tf, 64);
    for (const double length : {0.0, 1e-300, 1e-12, 1e-3, 1.0, 1e6, 1e300})
      for (const auto& [s0, s1] : {std::pair{0.7, 0.7}, std::pair{0.1, 1.6}, std::pair{1.6, 0.1}, std::pair{-3.0, 9.0}}) {
        const std::string what = "scale " + std::to_string(scale) + " length " + std::to_string(length);
        const mr::Segment mid = mr::integrate_midpoint(tf, s0, s1, length), pre = table.lookup(s0, s1, length);
        expect_in_range(mid, "midpoint " + what);
        expect_in_range(pre, "preintegrated " + what);
        if (length == 0) {
          EXPECT_EQ(mid.alpha, 0.0);
          EXPECT_EQ(pre.alpha, 0.0);
        }
        if (scale >= 1e6 && length >= 1.0) {  // opaque
          EXPECT_EQ(mid.alpha, 1.0) << what;
          EXPECT_EQ(pre.alpha, 1.0) << what;
        }
      }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(table.lookup(nan, 0.5, 1.0).alpha, 0.0);
    EXPECT_EQ(mr::integrate_midpoint(tf, 0.5, nan, 1.0).alpha, 0.0);
  }
}

TEST(RenderApproxKernel, SwitchNamesAndBadSizes) {
  EXPECT_EQ(mr::parse_kernel("exact"), mr::IntegrationKernel::exact);
  EXPECT_EQ(mr::parse_kernel("midpoint"), mr::IntegrationKernel::midpoint);
  EXPECT_EQ(mr::parse_kernel("preintegrated"), mr::IntegrationKernel::preintegrated);
  EXPECT_STREQ(mr::kernel_name(mr::IntegrationKernel::preintegrated), "preintegrated");
  try {
    mr::parse_kernel("fast");
    ADD_FAILURE() << "no error for an unknown kernel";
  } catch (const mr::RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("'fast'"), std::string::npos) << e.what();
  }
  const mr::TransferFunction tf = metacell::testing::radius_test_tf();
  EXPECT_THROW(mr::PreintegrationTable(tf, 1), mr::RenderError);
  EXPECT_THROW(mr::PreintegrationTable(tf, mr::PreintegrationTable::kMaxSize + 1), mr::RenderError);
  // The exact kernel through the switch is the exact kernel, bit for bit.
  const mr::SegmentIntegrator exact(tf, mr::IntegrationKernel::exact, 256);
  for (const double length : {1e-3, 0.3, 4.0}) {
    const mr::Segment a = exact(0.2, 1.4, length), b = mr::integrate_segment(tf, 0.2, 1.4, length);
    EXPECT_EQ(a.alpha, b.alpha);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(a.color[c], b.color[c]);
  }
}

namespace {

struct RenderKernelImages : ::testing::Test {
  static void SetUpTestSuite() {
    metacell::format::register_zstd_filter();
    const fs::path dir = fs::path(METACELL_BINARY_DIR) / "render_approx_kernel_test";
    fs::create_directories(dir);
    path_ = dir / "synthetic12.hdf";
    metacell::ConvertOptions options;
    options.fields = {"Radius"};
    metacell::ConversionReport report;
    const metacell::TetMesh mesh = metacell::convert({"synthetic:12"}, options, report);
    metacell::preprocess::Options pre;
    pre.metacell_cells = 300;
    metacell::format::WriteOptions write;
    write.overwrite = true;
    metacell::preprocess::write_container(mesh, path_, pre, write, {});
  }
  static fs::path path_;
  metacell::format::ContainerReader reader{path_};
  mr::View view() const { return mr::View(mr::default_camera(reader.info().bounds), 64, 64); }
  mr::Image tiles(mr::IntegrationKernel kernel, int preint_size = 256) {
    mr::RenderOptions o;
    o.tiles_x = o.tiles_y = 4;
    o.kernel = kernel;
    o.preint_size = preint_size;
    mr::TileStats stats;
    return mr::render_tiles(reader, 0, metacell::testing::radius_test_tf(), view(), o, stats);
  }
};
fs::path RenderKernelImages::path_;

}  // namespace

TEST_F(RenderKernelImages, ApproximationsStayCloseAndTablesConverge) {
  const mr::Image exact = tiles(mr::IntegrationKernel::exact);
  const mr::Image midpoint = tiles(mr::IntegrationKernel::midpoint);
  const mr::ImageDifference dm = mr::compare_images(midpoint, exact);
  const double max_abs = std::max({dm.max_abs[0], dm.max_abs[1], dm.max_abs[2]});
  std::printf("midpoint: rmse %.3g/255, max %.3g/255\n", dm.rmse_all * 255, max_abs * 255);
  EXPECT_GT(dm.rmse_all, 0.0);  // it is an approximation
  EXPECT_LT(dm.rmse_all, 2.0 / 255);
  double last = std::numeric_limits<double>::infinity();
  for (const int size : {16, 64, 256}) {
    const mr::ImageDifference d = mr::compare_images(tiles(mr::IntegrationKernel::preintegrated, size), exact);
    std::printf("preintegrated %d: rmse %.3g/255\n", size, d.rmse_all * 255);
    EXPECT_GT(d.rmse_all, 0.0);
    EXPECT_LT(d.rmse_all, last);
    last = d.rmse_all;
  }
  EXPECT_LT(last, 2.0 / 255);
}

TEST_F(RenderKernelImages, ReferenceDoesNotDependOnItsThreadCount) {
  const mr::TransferFunction tf = metacell::testing::radius_test_tf();
  const mr::Image one = mr::render_reference(reader, 0, tf, view(), 1);
  double alpha = 0;
  for (std::size_t i = 3; i < one.rgba.size(); i += 4) alpha += one.rgba[i];
  EXPECT_GT(alpha, 64 * 64 * 0.1);  // the mesh covers a good part of the view
  for (const unsigned threads : {2u, 3u, 7u})
    EXPECT_EQ(mr::render_reference(reader, 0, tf, view(), threads).rgba, one.rgba) << threads;
  // And it is still the tile renderer's reference (issue 6 bound).
  metacell::testing::expect_close(tiles(mr::IntegrationKernel::exact), one, "tiles vs reference");
}
