// preintegration.cpp — the cheap segment kernels: midpoint and a pre-integration table.
//
// Midpoint: the segment is taken as homogeneous at the scalar of its midpoint. Exact for
// homogeneous segments; otherwise it samples the transfer function once per segment, so a peak of
// the attenuation between s_front and s_back is missed or over-weighted (error O(|s_back - s_front|)
// near control points) and shrinks only as segments get shorter.
//
// Pre-integration (after Engel, Kraus and Ertl 2001): a table over (s_front, s_back), bilinear
// lookup. Along a segment the scalar is linear, so the optical depth is exactly L times the mean
// attenuation over [s_front, s_back], whatever the length L: the table holds that mean (opacity
// per unit length), and alpha = 1 - exp(-L mean) is then exact up to the table's interpolation
// (O(h^2) where the transfer function is linear between samples, O(h) in the cells holding a
// control point, h the sample step). The colour is the attenuation-weighted mean colour times
// alpha: the limit of colour / alpha for thin segments, exact for homogeneous segments and for a
// constant colour; it neglects the self-attenuation that favours the segment's front, an error of
// order the segment's optical depth. So the error falls as the table grows and as segments get
// thinner. Unlike a table built for one reference length (with the opacity correction
// 1 - (1 - alpha)^(L / L0), whose colour rescaling breaks down for lengths far from L0), nothing
// depends on a length: any length, opacity x 1e6 or zero, gives alpha in [0, 1] and a colour that
// is alpha times a convex combination of the map's colours.
#include <algorithm>
#include <cmath>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

Segment homogeneous(double tau, const Vec3& color, double length) {
  Segment out;
  const double depth = tau * length;
  if (!(depth > 0)) return out;
  out.alpha = std::isfinite(depth) ? -std::expm1(-depth) : 1.0;
  for (int c = 0; c < 3; ++c) out.color[c] = color[c] * out.alpha;
  return out;
}

// The integrals of tau and of tau x colour over [s0, s1], exact: on each piece between control
// points tau is linear and tau x colour quadratic, which Simpson's rule integrates exactly.
void integrate_moments(const TransferFunction& tf, const std::vector<double>& cuts, double s0, double s1, double& tau,
                       Vec3& tau_color) {
  tau = 0;
  tau_color = {0, 0, 0};
  const auto piece = [&](double a, double b) {
    const double h = b - a;
    if (!(h > 0)) return;
    const double m = 0.5 * (a + b);
    const double ta = tf.opacity_at(a), tm = tf.opacity_at(m), tb = tf.opacity_at(b);
    const Vec3 ca = tf.color_at(a), cm = tf.color_at(m), cb = tf.color_at(b);
    tau += h / 6 * (ta + 4 * tm + tb);
    for (int c = 0; c < 3; ++c) tau_color[c] += h / 6 * (ta * ca[c] + 4 * tm * cm[c] + tb * cb[c]);
  };
  double s = s0;
  for (const double cut : cuts)
    if (cut > s0 && cut < s1) {
      piece(s, cut);
      s = cut;
    }
  piece(s, s1);
}

}  // namespace

Segment integrate_midpoint(const TransferFunction& tf, double s_front, double s_back, double length) {
  if (!(length > 0) || std::isnan(s_front) || std::isnan(s_back)) return {};
  const double s = 0.5 * (s_front + s_back);
  return homogeneous(tf.opacity_at(s), tf.color_at(s), length);
}

PreintegrationTable::PreintegrationTable(const TransferFunction& tf, int size) : size_(size) {
  if (size < 2 || size > kMaxSize)
    throw RenderError("--preint-size: expected 2.." + std::to_string(kMaxSize) + " samples, got " + std::to_string(size));
  const std::vector<double> cuts = tf.breakpoints();
  if (cuts.empty()) throw RenderError("pre-integration: the transfer function has no control points");
  lo_ = cuts.front();
  hi_ = cuts.back();
  step_ = hi_ > lo_ ? (hi_ - lo_) / (size - 1) : 1.0;
  tau_lo_ = tf.opacity_at(lo_);
  tau_hi_ = tf.opacity_at(hi_);
  color_lo_ = tf.color_at(lo_);
  color_hi_ = tf.color_at(hi_);
  double tau_max = 0;
  for (const double t : tf.opacity) tau_max = std::max(tau_max, t);
  tau_scale_ = tau_max > 0 && std::isfinite(tau_max) ? tau_max : 1.0;
  const auto n = static_cast<std::size_t>(size);
  // Integrals from lo_ to every sample, so an entry is one difference.
  std::vector<double> prefix_tau(n, 0.0);
  std::vector<Vec3> prefix_color(n, Vec3{0, 0, 0});
  const auto sample = [&](std::size_t i) { return i + 1 == n ? hi_ : lo_ + static_cast<double>(i) * step_; };
  for (std::size_t i = 1; i < n; ++i) {
    double tau = 0;
    Vec3 tau_color{};
    integrate_moments(tf, cuts, sample(i - 1), sample(i), tau, tau_color);
    prefix_tau[i] = prefix_tau[i - 1] + tau;
    for (int c = 0; c < 3; ++c) prefix_color[i][c] = prefix_color[i - 1][c] + tau_color[c];
  }
  entries_.resize(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      Entry& e = entries_[i * n + j];
      double tau = 0;
      Vec3 tau_color{};
      if (i == j || !(hi_ > lo_)) {
        const double s = sample(i);
        tau = tf.opacity_at(s);
        const Vec3 c = tf.color_at(s);
        for (int k = 0; k < 3; ++k) tau_color[k] = tau * c[k];
      } else {
        const std::size_t a = std::min(i, j), b = std::max(i, j);
        const double width = sample(b) - sample(a);
        tau = (prefix_tau[b] - prefix_tau[a]) / width;
        for (int k = 0; k < 3; ++k) tau_color[k] = (prefix_color[b][k] - prefix_color[a][k]) / width;
      }
      e.tau = static_cast<float>(std::max(tau, 0.0) / tau_scale_);
      for (int k = 0; k < 3; ++k) e.tau_color[k] = static_cast<float>(std::max(tau_color[k], 0.0) / tau_scale_);
    }
}

Segment PreintegrationTable::lookup(double s_front, double s_back, double length) const {
  if (!(length > 0) || std::isnan(s_front) || std::isnan(s_back)) return {};
  // Bilinear interpolation of the means over the part of [s_front, s_back] inside [lo_, hi_].
  const auto axis = [&](double s, std::size_t& i, double& f) {
    const double u = hi_ > lo_ ? (std::clamp(s, lo_, hi_) - lo_) / step_ : 0.0;
    const double cell = std::clamp(std::floor(u), 0.0, static_cast<double>(size_ - 2));
    i = static_cast<std::size_t>(cell);
    f = std::clamp(u - cell, 0.0, 1.0);
  };
  std::size_t i = 0, j = 0;
  double fi = 0, fj = 0;
  axis(s_front, i, fi);
  axis(s_back, j, fj);
  const auto n = static_cast<std::size_t>(size_);
  const Entry* row0 = &entries_[i * n];
  const Entry* row1 = &entries_[(i + 1) * n];
  const double w00 = (1 - fi) * (1 - fj), w01 = (1 - fi) * fj, w10 = fi * (1 - fj), w11 = fi * fj;
  double tau = w00 * row0[j].tau + w01 * row0[j + 1].tau + w10 * row1[j].tau + w11 * row1[j + 1].tau;
  Vec3 tau_color{};
  for (int c = 0; c < 3; ++c)
    tau_color[c] = w00 * row0[j].tau_color[c] + w01 * row0[j + 1].tau_color[c] + w10 * row1[j].tau_color[c] +
                   w11 * row1[j + 1].tau_color[c];
  // Beyond the control points the map is constant: those parts of the interval weigh in exactly.
  const double s_min = std::min(s_front, s_back), s_max = std::max(s_front, s_back), width = s_max - s_min;
  if (width > 0 && (s_min < lo_ || s_max > hi_)) {
    const double below = std::max(0.0, std::min(s_max, lo_) - s_min) / width;
    const double above = std::max(0.0, s_max - std::max(s_min, hi_)) / width;
    const double inside = std::max(0.0, 1 - below - above);
    const double t_lo = tau_lo_ / tau_scale_, t_hi = tau_hi_ / tau_scale_;
    tau = inside * tau + below * t_lo + above * t_hi;
    for (int c = 0; c < 3; ++c)
      tau_color[c] = inside * tau_color[c] + below * t_lo * color_lo_[c] + above * t_hi * color_hi_[c];
  }
  if (!(tau > 0)) return {};
  Vec3 color{};
  for (int c = 0; c < 3; ++c) color[c] = tau_color[c] / tau;  // a convex combination of the map's colours
  return homogeneous(tau * tau_scale_, color, length);
}

IntegrationKernel parse_kernel(const std::string& name) {
  if (name == "exact") return IntegrationKernel::exact;
  if (name == "midpoint") return IntegrationKernel::midpoint;
  if (name == "preintegrated") return IntegrationKernel::preintegrated;
  throw RenderError("--kernel: expected exact, midpoint or preintegrated, got '" + name + "'");
}

const char* kernel_name(IntegrationKernel kernel) {
  switch (kernel) {
    case IntegrationKernel::midpoint: return "midpoint";
    case IntegrationKernel::preintegrated: return "preintegrated";
    case IntegrationKernel::exact: break;
  }
  return "exact";
}

SegmentIntegrator::SegmentIntegrator(const TransferFunction& tf, IntegrationKernel kernel, int preint_size)
    : tf_(&tf), kernel_(kernel) {
  if (kernel == IntegrationKernel::preintegrated) table_ = std::make_shared<const PreintegrationTable>(tf, preint_size);
  if (kernel == IntegrationKernel::exact) exact_ = std::make_shared<const ExactKernel>(tf);
}

}  // namespace metacell::render
