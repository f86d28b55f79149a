// The ray-integral kernel, the transfer function and the camera, against independent results.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numbers>

#include "metacell/render.hpp"

namespace mr = metacell::render;

namespace {

using LD = long double;

// Adaptive Simpson in long double: an independent, brute-force quadrature.
LD simpson(const std::function<LD(LD)>& f, LD a, LD b, LD fa, LD fm, LD fb, LD whole, LD tol, int depth) {
  const LD m = (a + b) / 2, lm = (a + m) / 2, rm = (m + b) / 2;
  const LD flm = f(lm), frm = f(rm);
  const LD left = (m - a) / 6 * (fa + 4 * flm + fm), right = (b - m) / 6 * (fm + 4 * frm + fb);
  if (depth <= 0 || std::fabs(left + right - whole) <= 15 * tol) return left + right + (left + right - whole) / 15;
  return simpson(f, a, m, fa, flm, fm, left, tol / 2, depth - 1) + simpson(f, m, b, fm, frm, fb, right, tol / 2, depth - 1);
}

LD integrate(const std::function<LD(LD)>& f, LD a, LD b, LD relative) {
  // Start from 64 panels so narrow peaks near t = 0 are seen.
  LD total = 0;
  const int panels = 64;
  for (int i = 0; i < panels; ++i) {
    const LD x0 = a + (b - a) * i / panels, x1 = a + (b - a) * (i + 1) / panels, xm = (x0 + x1) / 2;
    const LD f0 = f(x0), fm = f(xm), f1 = f(x1);
    const LD whole = (x1 - x0) / 6 * (f0 + 4 * fm + f1);
    total += simpson(f, x0, x1, f0, fm, f1, whole, std::max(std::fabs(whole) * relative, (LD)1e-300L), 50);
  }
  return total;
}

struct Expected {
  LD one_minus_psi, psi_minus_zeta, zeta;
};

Expected brute_force(double a_in, double b_in) {
  const LD a = a_in, b = b_in, f1 = (a + b) / 2;
  const auto f = [&](LD t) { return a * t + (b - a) * t * t / 2; };
  const LD zeta = std::exp(-f1);
  const LD omp = integrate([&](LD t) { return -std::expm1(-f(t)); }, 0, 1, 1e-14L);
  const LD pmz = zeta * integrate([&](LD t) { return std::expm1(f1 - f(t)); }, 0, 1, 1e-14L);
  return {omp, pmz, zeta};
}

double relative_error(double got, LD want) {
  if (want == 0) return std::abs(got);
  return static_cast<double>(std::fabs((static_cast<LD>(got) - want) / want));
}

std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::path(METACELL_BINARY_DIR) / "render_kernel_test";
  std::filesystem::create_directories(dir);
  return dir / name;
}

}  // namespace

TEST(RenderKernel, PsiTermsMatchBruteForceOverGrid) {
  // 0.15 / 0.2 / 0.202: either side of the thin-segment series' limit; 1.5e-3, 7.5e-3, 2.5e-2, 0.05,
  // 0.1 and just above: where the series changes its term count.
  const std::vector<double> values{0,     1e-9,   1e-6,  1e-4, 1e-3, 1.5e-3, 1.515e-3, 7.5e-3, 7.575e-3,
                                   0.025, 0.02525, 0.03, 0.05, 0.0505, 0.1,  0.101, 0.15,   0.2,
                                   0.202, 0.5,    1,     2,    5,    7.99,   8.01,     20,     100, 1e3, 1e4};
  std::vector<std::pair<double, double>> pairs;
  for (double a : values)
    for (double b : values) pairs.emplace_back(a, b);
  for (double a : values)
    for (double rel : {1e-12, 1e-9, 1e-6, 1e-3, -1e-6}) pairs.emplace_back(a, a * (1 + rel));
  double worst = 0;
  for (const auto& [a, b] : pairs) {
    const mr::PsiTerms got = mr::psi_terms(a, b);
    const Expected want = brute_force(a, b);
    const double e1 = relative_error(got.one_minus_psi, want.one_minus_psi);
    const double e2 = relative_error(got.psi_minus_zeta, want.psi_minus_zeta);
    // zeta underflows harmlessly in double where long double still holds it.
    const double e3 = want.zeta < 1e-300L ? got.zeta : relative_error(got.zeta, want.zeta);
    // I for two unequal colours, alpha = 1 - zeta.
    const LD i_want = 0.3L * want.one_minus_psi + 0.9L * want.psi_minus_zeta;
    const mr::Segment seg = mr::integrate_linear(1.0, a, b, {0.3, 0.3, 0.3}, {0.9, 0.9, 0.9});
    const double e4 = relative_error(seg.color[0], i_want);
    const double e5 = relative_error(seg.alpha, -std::expm1(-(static_cast<LD>(a) + b) / 2));
    worst = std::max({worst, e1, e2, e4, e5});
    EXPECT_LT(e1, 1e-9) << "1-Psi a=" << a << " b=" << b;
    EXPECT_LT(e2, 1e-9) << "Psi-zeta a=" << a << " b=" << b;
    EXPECT_LT(e3, 1e-12) << "zeta a=" << a << " b=" << b;
    EXPECT_LT(e4, 1e-9) << "I a=" << a << " b=" << b;
    EXPECT_LT(e5, 1e-12) << "alpha a=" << a << " b=" << b;
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
  std::printf("worst relative error over %zu (a, b) pairs: %.3g\n", pairs.size(), worst);
}

TEST(RenderKernel, SpecialFunctionsMatchLongDouble) {
  for (double x : {0.0, 1e-8, 0.3, 1.0, 2.5, 5.0, 7.9, 8.0, 8.1, 12.0, 30.0, 100.0}) {
    const LD want = std::exp(static_cast<LD>(x) * x) * std::erfc(static_cast<LD>(x));
    EXPECT_LT(relative_error(mr::erfcx(x), want), 1e-13) << "erfcx " << x;
  }
  EXPECT_NEAR(mr::erfcx(1e10) * 1e10 * std::sqrt(std::numbers::pi), 1.0, 1e-15);
  for (double x : {1e-8, 0.3, 1.0, 2.5, 6.9, 7.0, 7.1, 12.0, 30.0, 100.0}) {
    const LD X = x;
    const LD want = integrate([&](LD t) { return std::exp(t * t - X * X); }, 0, X, 1e-15L);
    EXPECT_LT(relative_error(mr::dawson(x), want), 1e-12) << "dawson " << x;
  }
}

TEST(RenderKernel, StiffThinAndEmptySegmentsStayFinite) {
  for (double tau : {1e9, 1e-9, 0.0}) {
    for (double length : {0.0, 1.0}) {
      const mr::Segment s = mr::integrate_linear(length, tau, tau * 0.5, {1, 0.5, 0.25}, {0, 1, 0});
      for (double c : s.color) EXPECT_TRUE(std::isfinite(c));
      EXPECT_TRUE(std::isfinite(s.alpha));
      EXPECT_GE(s.alpha, 0);
      EXPECT_LE(s.alpha, 1);
    }
  }
  const mr::Segment thick = mr::integrate_linear(1.0, 1e9, 1e9, {0.2, 0.4, 0.6}, {1, 1, 1});
  EXPECT_EQ(thick.alpha, 1.0);
  EXPECT_NEAR(thick.color[0], 0.2, 1e-8);  // all light comes from the very front
  const mr::Segment thin = mr::integrate_linear(1.0, 1e-9, 1e-9, {1, 1, 1}, {1, 1, 1});
  EXPECT_NEAR(thin.alpha / 1e-9, 1.0, 1e-8);
  const mr::Segment empty = mr::integrate_linear(0.0, 5, 5, {1, 1, 1}, {1, 1, 1});
  EXPECT_EQ(empty.alpha, 0.0);
  EXPECT_EQ(empty.color[0], 0.0);
  const mr::PsiTerms equal = mr::psi_terms(50, 50);
  EXPECT_NEAR(1 - equal.one_minus_psi, -std::expm1(-50.0) / 50, 1e-15);
}

TEST(RenderKernel, ConstantTransferFunctionClosedForm) {
  const auto tf = mr::builtin_transfer_function("constant", 0, 1);  // tau = 1, white
  for (double length : {1e-6, 0.3, 2.0, 40.0}) {
    const mr::Segment s = mr::integrate_segment(tf, 0.1, 0.9, length);
    EXPECT_NEAR(s.alpha, -std::expm1(-length), 1e-14 * std::max(1.0, s.alpha));
    EXPECT_NEAR(s.color[1], s.alpha, 1e-12 * s.alpha);
  }
}

TEST(RenderKernel, LinearColourConstantTauClosedForm) {
  mr::TransferFunction tf;
  tf.color_x = {0, 1};
  tf.color = {mr::Vec3{0.2, 0, 1}, mr::Vec3{1, 0.5, 0}};
  tf.opacity_x = {0, 1};
  tf.opacity = {3, 3};
  for (double length : {1e-4, 0.25, 1.0, 9.0}) {
    const mr::Segment s = mr::integrate_segment(tf, 0, 1, length);
    const double td = 3 * length, alpha = -std::expm1(-td);
    const double ramp = (-std::expm1(-td) - td * std::exp(-td)) / td;  // (1 - e^-x (1 + x)) / x
    for (int c = 0; c < 3; ++c) {
      const double want = tf.color[0][c] * alpha + (tf.color[1][c] - tf.color[0][c]) * ramp;
      EXPECT_NEAR(s.color[c], want, 1e-12 + 1e-10 * std::abs(want)) << "length " << length << " channel " << c;
    }
    EXPECT_NEAR(s.alpha, alpha, 1e-14);
  }
}

TEST(RenderKernel, SplitsAtControlPoints) {
  // Tent of attenuation 0 -> 2 -> 0 over s in [0, 1]: mean 1 along a segment sweeping all of it.
  mr::TransferFunction tf;
  tf.color_x = {0, 1};
  tf.color = {mr::Vec3{1, 1, 1}, mr::Vec3{1, 1, 1}};
  tf.opacity_x = {0, 0.5, 1};
  tf.opacity = {0, 2, 0};
  for (double length : {0.1, 1.0, 3.0}) {
    EXPECT_NEAR(mr::integrate_segment(tf, 0, 1, length).alpha, -std::expm1(-length), 1e-14);
    EXPECT_NEAR(mr::integrate_segment(tf, 1, 0, length).alpha, -std::expm1(-length), 1e-14);
    // Scalar staying in [0, 0.25]: mean attenuation 0.5; clamped outside the points: zero.
    EXPECT_NEAR(mr::integrate_segment(tf, 0, 0.25, length).alpha, -std::expm1(-0.5 * length), 1e-14);
    EXPECT_EQ(mr::integrate_segment(tf, 1.5, 3, length).alpha, 0.0);
  }
}

// A transfer function of many control points (the kernel finds a segment's piece through bins
// over the scalar range, then steps): segments across many pieces, from control points exactly,
// reversed and beyond both ends agree with the emission-absorption integral stepped finely in
// long double (colour and opacity looked up in the tables at every step).
TEST(RenderKernel, ManyControlPointsMatchSteppedIntegral) {
  mr::TransferFunction tf;
  std::uint64_t state = 12345;
  const auto uniform = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  double x = -3;
  for (int k = 0; k < 41; ++k) {
    x += 0.01 + 0.2 * uniform();
    tf.opacity_x.push_back(x);
    tf.opacity.push_back(k % 7 == 3 ? 0.0 : 2 * uniform());
    if (k % 3 == 0) {
      tf.color_x.push_back(x + 0.005);
      tf.color.push_back({uniform(), uniform(), uniform()});
    }
  }
  const mr::ExactKernel kernel(tf);
  const double lo = tf.opacity_x.front(), hi = tf.opacity_x.back();
  std::vector<std::array<double, 3>> segments;  // s_front, s_back, length
  for (int i = 0; i < 60; ++i) segments.push_back({lo - 0.5 + (hi - lo + 1) * uniform(), lo - 0.5 + (hi - lo + 1) * uniform(), 0.05 + uniform()});
  for (std::size_t k = 0; k + 3 < tf.opacity_x.size(); k += 5) {
    segments.push_back({tf.opacity_x[k], tf.opacity_x[k + 3], 0.7});   // from a control point to another
    segments.push_back({tf.color_x[k / 3], tf.opacity_x[k + 1], 0.3});  // colour point to opacity point
    segments.push_back({tf.opacity_x[k + 2], tf.opacity_x[k + 2], 0.4});  // constant at a control point
  }
  segments.push_back({lo - 2, lo - 1, 1.0});
  segments.push_back({hi + 3, hi + 1, 1.0});
  double worst = 0;
  for (const auto& [s0, s1, length] : segments) {
    // Front to back: C += T tau c dz, T *= exp(-tau dz), at the midpoints of fine steps.
    constexpr int kSteps = 200000;
    LD transparency = 1, color = 0;
    const LD dz = static_cast<LD>(length) / kSteps;
    for (int j = 0; j < kSteps; ++j) {
      const double s = s0 + (s1 - s0) * (j + 0.5) / kSteps;
      const LD tau = tf.opacity_at(s);
      color += transparency * tau * tf.color_at(s)[1] * dz * (1 - tau * dz / 2);
      transparency *= std::exp(-tau * dz);
    }
    const mr::Segment got = kernel(s0, s1, length);
    EXPECT_EQ(got.alpha, mr::integrate_segment(tf, s0, s1, length).alpha);
    const double e_alpha = std::abs(got.alpha - static_cast<double>(1 - transparency));
    const double e_color = std::abs(got.color[1] - static_cast<double>(color));
    worst = std::max({worst, e_alpha, e_color});
    EXPECT_LT(e_alpha, 1e-8) << s0 << " -> " << s1 << " over " << length;
    EXPECT_LT(e_color, 1e-8) << s0 << " -> " << s1 << " over " << length;
  }
  std::printf("%zu segments over %zu control points: worst abs error %.3g against the stepped integral\n", segments.size(),
              tf.breakpoints().size(), worst);
}

TEST(RenderTransferFunction, LoadsBenchPreset) {
  const auto tf = mr::load_transfer_function(std::filesystem::path(METACELL_SHARED_DATA) / "../bench/bluntfin_density.json");
  EXPECT_EQ(tf.name, "Blunt Fin density (benchmark)");
  EXPECT_DOUBLE_EQ(tf.opacity_at(0.6), 0.08);
  EXPECT_DOUBLE_EQ(tf.opacity_at(1.4), 0.2);
  EXPECT_DOUBLE_EQ(tf.opacity_at(100), 1.0);  // clamped
  EXPECT_DOUBLE_EQ(tf.color_at(1.0)[0], 0.865);
  EXPECT_NEAR(tf.color_at(0.5963)[2], 0.5 * (0.754 + 0.865), 1e-12);
  EXPECT_TRUE(tf.invisible(0.9, 1.2));
  EXPECT_FALSE(tf.invisible(0.85, 1.0));
  EXPECT_FALSE(tf.invisible(0.0, 0.1));
  EXPECT_EQ(tf.breakpoints().size(), 7u);
}

TEST(RenderTransferFunction, BadJsonNamesFileAndPlace) {
  const auto write = [](const std::string& name, const std::string& text) {
    const auto p = scratch(name);
    std::ofstream(p) << text;
    return p;
  };
  const auto expect_error = [](const std::filesystem::path& p, const std::string& place) {
    try {
      mr::load_transfer_function(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const mr::RenderError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p.string()), std::string::npos) << what;
      EXPECT_NE(what.find(place), std::string::npos) << what;
    }
  };
  expect_error(write("syntax.json", "[{\"RGBPoints\": [0, 1, 1"), "byte");
  expect_error(write("odd.json", "[{\"RGBPoints\": [0, 1, 1, 1, 2]}]"), "/0/RGBPoints");
  expect_error(write("missing.json", "[{\"Points\": [0, 1, 0.5, 0]}]"), "/0/RGBPoints");
  expect_error(write("text.json", "[{\"RGBPoints\": [0, 1, 1, \"x\"]}]"), "/0/RGBPoints/3");
  expect_error(write("midpoint.json", "[{\"RGBPoints\": [0,0,0,0, 1,1,1,1], \"Points\": [0, 1, 1.5, 0]}]"), "/0/Points/0+2");
  expect_error(write("step.json", "[{\"ColorSpace\": \"Step\", \"RGBPoints\": [0,0,0,0, 1,1,1,1]}]"), "/0/ColorSpace");
  expect_error(scratch("does-not-exist.json"), "cannot open");
  EXPECT_THROW(mr::builtin_transfer_function("no-such-map", 0, 1), mr::RenderError);
}

TEST(RenderTransferFunction, HsvIsResampled) {
  const auto p = scratch("hsv.json");
  std::ofstream(p) << R"([{"ColorSpace": "HSV", "RGBPoints": [0, 1, 0, 0, 1, 0, 0, 1], "Points": [0, 1, 0.5, 0, 1, 1, 0.5, 0]}])";
  const auto tf = mr::load_transfer_function(p);
  // Red -> blue the short way round passes magenta (hue 5/6) at the midpoint.
  const mr::Vec3 mid = tf.color_at(0.5);
  EXPECT_NEAR(mid[0], 1.0, 1e-9);
  EXPECT_NEAR(mid[1], 0.0, 1e-9);
  EXPECT_NEAR(mid[2], 1.0, 1e-9);
}

TEST(RenderCamera, DefaultFramingFollowsBenchRule) {
  metacell::format::Bounds b;
  b.min = {-1, -2, -3};
  b.max = {3, 2, 1};
  const mr::Camera cam = mr::default_camera(b);
  EXPECT_NEAR(cam.focal_point[0], 1, 1e-15);
  EXPECT_NEAR(cam.focal_point[2], -1, 1e-15);
  const double radius = std::sqrt(4 + 4 + 4), distance = radius / std::sin(15 * std::numbers::pi / 180);
  const mr::Vec3 off{cam.position[0] - 1, cam.position[1], cam.position[2] + 1};
  EXPECT_NEAR(std::sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]), distance, 1e-12);
  EXPECT_NEAR(off[2] / off[1], -0.5, 1e-12);
  EXPECT_NEAR(off[0] * cam.view_up[0] + off[1] * cam.view_up[1] + off[2] * cam.view_up[2], 0, 1e-12);
  const mr::View view(cam, 64, 32);
  const mr::Vec3 centre = view.project(cam.focal_point);
  EXPECT_NEAR(centre[0], 32, 1e-9);
  EXPECT_NEAR(centre[1], 16, 1e-9);
  EXPECT_NEAR(centre[2], distance, 1e-9);
  // A ray through a pixel centre projects back onto that pixel centre.
  mr::Vec3 o, d;
  view.ray(10, 5, o, d);
  const mr::Vec3 p = view.project({o[0] + 7 * d[0], o[1] + 7 * d[1], o[2] + 7 * d[2]});
  EXPECT_NEAR(p[0], 10.5, 1e-9);
  EXPECT_NEAR(p[1], 5.5, 1e-9);
  EXPECT_NEAR(p[2], 7, 1e-9);
  // Azimuth 360 is the identity; azimuth 60 keeps the distance.
  const mr::Camera same = mr::orbit(cam, 360, 0, 1);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(same.position[i], cam.position[i], 1e-9);
  const mr::Camera turned = mr::orbit(cam, 60, 20, 2);
  const mr::Vec3 t{turned.position[0] - 1, turned.position[1], turned.position[2] + 1};
  EXPECT_NEAR(std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]), distance, 1e-9);
  EXPECT_NEAR(turned.view_angle, 15, 1e-12);
}

TEST(RenderTransferFunction, DivergingCoolWarmPassesThroughGrey) {
  // Moreland's cool-warm map: the Msh interpolation of its two ends passes near (0.865, 0.865, 0.865).
  const auto p = scratch("diverging.json");
  std::ofstream(p) << R"([{"ColorSpace": "Diverging", "RGBPoints": [0, 0.230, 0.299, 0.754, 1, 0.706, 0.016, 0.150]}])";
  const auto tf = mr::load_transfer_function(p);
  const mr::Vec3 mid = tf.color_at(0.5);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(mid[c], 0.865, 0.01) << c;
  EXPECT_NEAR(tf.color_at(0.0)[2], 0.754, 1e-12);
  EXPECT_NEAR(tf.color_at(1.0)[0], 0.706, 1e-12);
  // Lab between black and white is grey of L* = 50 (sRGB ~0.466) halfway.
  const auto q = scratch("lab.json");
  std::ofstream(q) << R"([{"ColorSpace": "Lab", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1]}])";
  EXPECT_NEAR(mr::load_transfer_function(q).color_at(0.5)[1], 0.466, 0.003);
}

TEST(RenderTransferFunction, OpacityMidpointAndSharpness) {
  const auto p = scratch("midpoints.json");
  std::ofstream(p) << R"([{"RGBPoints": [0, 1, 1, 1, 10, 1, 1, 1], "Points": [0, 0, 0.3, 0, 10, 2, 0.5, 0, 20, 0, 0.5, 1, 30, 4, 0.5, 0]}])";
  const auto tf = mr::load_transfer_function(p);
  EXPECT_NEAR(tf.opacity_at(3.0), 1.0, 1e-12);   // half of 0..2 at the midpoint 0.3
  EXPECT_NEAR(tf.opacity_at(1.5), 0.5, 1e-12);   // linear before it
  EXPECT_NEAR(tf.opacity_at(6.5), 1.5, 1e-12);   // and after it
  EXPECT_NEAR(tf.opacity_at(24.0), 0.0, 1e-12);  // sharpness 1: a step at the midpoint
  EXPECT_NEAR(tf.opacity_at(26.0), 4.0, 1e-12);
}
