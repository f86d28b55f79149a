// color_spaces.cpp — VTK's colour interpolation spaces (vtkColorTransferFunction), for resampling.
//
// The kernel needs colour linear in the scalar, so HSV, Lab and Diverging (Moreland 2009) maps are
// resampled into many RGB-linear pieces; each interval's interpolation follows VTK.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "color_spaces.hpp"

namespace metacell::render::detail {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr Vec3 kWhite{0.9505, 1.000, 1.089};  // D65, as vtkMath

double to_linear(double c) { return c > 0.04045 ? std::pow((c + 0.055) / 1.055, 2.4) : c / 12.92; }
double to_srgb(double c) { return c > 0.0031308 ? 1.055 * std::pow(c, 1 / 2.4) - 0.055 : 12.92 * c; }

Vec3 rgb_to_lab(const Vec3& rgb) {
  const double r = to_linear(rgb[0]), g = to_linear(rgb[1]), b = to_linear(rgb[2]);
  const Vec3 xyz{r * 0.4124 + g * 0.3576 + b * 0.1805, r * 0.2126 + g * 0.7152 + b * 0.0722,
                 r * 0.0193 + g * 0.1192 + b * 0.9505};
  const auto f = [](double t) { return t > 0.008856 ? std::cbrt(t) : 7.787 * t + 16.0 / 116; };
  const double fx = f(xyz[0] / kWhite[0]), fy = f(xyz[1] / kWhite[1]), fz = f(xyz[2] / kWhite[2]);
  return {116 * fy - 16, 500 * (fx - fy), 200 * (fy - fz)};
}

Vec3 lab_to_rgb(const Vec3& lab) {
  const double fy = (lab[0] + 16) / 116, fx = lab[1] / 500 + fy, fz = fy - lab[2] / 200;
  const auto finv = [](double t) { return t * t * t > 0.008856 ? t * t * t : (t - 16.0 / 116) / 7.787; };
  const double x = finv(fx) * kWhite[0], y = finv(fy) * kWhite[1], z = finv(fz) * kWhite[2];
  const double r = x * 3.2406 + y * -1.5372 + z * -0.4986;
  const double g = x * -0.9689 + y * 1.8758 + z * 0.0415;
  const double b = x * 0.0557 + y * -0.2040 + z * 1.0570;
  return {std::clamp(to_srgb(r), 0.0, 1.0), std::clamp(to_srgb(g), 0.0, 1.0), std::clamp(to_srgb(b), 0.0, 1.0)};
}

Vec3 lab_to_msh(const Vec3& lab) {
  const double m = std::sqrt(lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]);
  const double s = m > 0.001 ? std::acos(std::clamp(lab[0] / m, -1.0, 1.0)) : 0;
  const double h = s > 0.001 ? std::atan2(lab[2], lab[1]) : 0;
  return {m, s, h};
}

Vec3 msh_to_lab(const Vec3& msh) {
  return {msh[0] * std::cos(msh[1]), msh[0] * std::sin(msh[1]) * std::cos(msh[2]), msh[0] * std::sin(msh[1]) * std::sin(msh[2])};
}

// Moreland's hue adjustment when interpolating towards an unsaturated colour.
double adjust_hue(const Vec3& msh, double unsaturated_m) {
  if (msh[0] >= unsaturated_m - 0.1) return msh[2];
  const double spin = msh[1] * std::sqrt(unsaturated_m * unsaturated_m - msh[0] * msh[0]) / (msh[0] * std::sin(msh[1]));
  return msh[2] > -kPi / 3 ? msh[2] + spin : msh[2] - spin;
}

double angle_difference(double a, double b) {
  double d = std::fabs(a - b);
  while (d > 2 * kPi) d -= 2 * kPi;
  return d > kPi ? 2 * kPi - d : d;
}

Vec3 diverging(const Vec3& rgb1, const Vec3& rgb2, double w) {
  Vec3 m1 = lab_to_msh(rgb_to_lab(rgb1)), m2 = lab_to_msh(rgb_to_lab(rgb2));
  if (m1[1] > 0.05 && m2[1] > 0.05 && angle_difference(m1[2], m2[2]) > kPi / 3) {
    const double mid = std::max({m1[0], m2[0], 88.0});
    if (w < 0.5) {
      m2 = {mid, 0, 0};
      w = 2 * w;
    } else {
      m1 = {mid, 0, 0};
      w = 2 * w - 1;
    }
  }
  if (m1[1] < 0.05 && m2[1] > 0.05) m1[2] = adjust_hue(m2, m1[0]);
  else if (m2[1] < 0.05 && m1[1] > 0.05) m2[2] = adjust_hue(m1, m2[0]);
  const Vec3 m{(1 - w) * m1[0] + w * m2[0], (1 - w) * m1[1] + w * m2[1], (1 - w) * m1[2] + w * m2[2]};
  return lab_to_rgb(msh_to_lab(m));
}

Vec3 hsv_to_rgb(const Vec3& hsv) {
  const double h = hsv[0] - std::floor(hsv[0]), s = hsv[1], v = hsv[2];
  const double sector = h * 6;
  const int i = std::min(5, static_cast<int>(sector));
  const double f = sector - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

Vec3 rgb_to_hsv(const Vec3& rgb) {
  const double mx = std::max({rgb[0], rgb[1], rgb[2]}), mn = std::min({rgb[0], rgb[1], rgb[2]});
  const double delta = mx - mn;
  double h = 0;
  if (delta > 0) {
    if (mx == rgb[0]) h = (rgb[1] - rgb[2]) / delta;
    else if (mx == rgb[1]) h = 2 + (rgb[2] - rgb[0]) / delta;
    else h = 4 + (rgb[0] - rgb[1]) / delta;
    h /= 6;
    if (h < 0) h += 1;
  }
  return {h, mx > 0 ? delta / mx : 0, mx};
}

Vec3 lerp(const Vec3& a, const Vec3& b, double w) {
  return {a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])};
}

Vec3 hsv_mix(const Vec3& rgb1, const Vec3& rgb2, double w) {
  Vec3 a = rgb_to_hsv(rgb1), b = rgb_to_hsv(rgb2);
  if (b[0] - a[0] > 0.5) a[0] += 1;  // the short way round, like VTK's HSVWrap
  else if (a[0] - b[0] > 0.5) b[0] += 1;
  return hsv_to_rgb(lerp(a, b, w));
}

}  // namespace

Vec3 mix_colors(ColorSpace space, const Vec3& a, const Vec3& b, double w) {
  switch (space) {
    case ColorSpace::hsv: return hsv_mix(a, b, w);
    case ColorSpace::lab: return lab_to_rgb(lerp(rgb_to_lab(a), rgb_to_lab(b), w));
    case ColorSpace::diverging: return diverging(a, b, w);
    case ColorSpace::rgb: break;
  }
  return lerp(a, b, w);
}

void resample_colors(ColorSpace space, std::vector<double>& xs, std::vector<Vec3>& colors, int steps) {
  if (space == ColorSpace::rgb || xs.size() < 2) return;
  std::vector<double> out_x;
  std::vector<Vec3> out_c;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i)
    for (int k = 0; k < steps; ++k) {
      const double w = static_cast<double>(k) / steps;
      out_x.push_back(xs[i] + w * (xs[i + 1] - xs[i]));
      out_c.push_back(k == 0 ? colors[i] : mix_colors(space, colors[i], colors[i + 1], w));
    }
  out_x.push_back(xs.back());
  out_c.push_back(colors.back());
  xs = std::move(out_x);
  colors = std::move(out_c);
}

}  // namespace metacell::render::detail
