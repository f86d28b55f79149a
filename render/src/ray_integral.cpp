// ray_integral.cpp — the exact ray integral through a linear tet (REFERENCES §4).
//
// Psi = int_0^1 exp(-(a t + (b - a) t^2 / 2)) dt with a = D tau_front, b = D tau_back. The
// colour needs 1 - Psi and Psi - zeta, which cancel catastrophically if formed from Psi on thin
// segments, so below kThick both are computed directly: by their power series for thin segments
// (max(a, b) <= kSeries), by Gauss-Legendre over expm1 integrands for moderate ones (no
// cancellation anywhere). Above kThick zeta <= exp(-kThick / 2) and the closed forms in erfcx /
// Dawson are well conditioned.
#include <algorithm>
#include <iterator>
#include <cmath>
#include <numbers>
#include <type_traits>
#include <vector>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

constexpr double kThick = 8;  // max(a, b) above which the closed forms are used

// 16-point Gauss-Legendre on [-1, 1]: the 8 positive nodes and their weights.
constexpr double kNodes[8] = {0.0950125098376374401853193, 0.2816035507792589132304605,
                              0.4580167776572273863424194, 0.6178762444026437484466718,
                              0.7554044083550030338951012, 0.8656312023878317438804679,
                              0.9445750230732325760779884, 0.9894009349916499325961542};
constexpr double kWeights[8] = {0.1894506104550684962853967, 0.1826034150449235888667637,
                                0.1691565193950025381893121, 0.1495959888165767320815017,
                                0.1246289712555338720524763, 0.0951585116824927848099251,
                                0.0622535239386478928628438, 0.0271524594117540948517806};

// Gauss-Legendre nodes/weights on [-1, 1] (positive half) for 8 points.
constexpr double kNodes8[4] = {0.1834346424956498049394761, 0.5255324099163289858177390,
                               0.7966664774136267395915539, 0.9602898564975362316835609};
constexpr double kWeights8[4] = {0.36268378337836199, 0.31370664587788738, 0.22238103445337445,
                                 0.10122853629037618};

// Adds the rule's estimate over [lo, lo + h] of both integrands; N = half the point count.
template <int N>
void gauss(const double (&nodes)[N], const double (&weights)[N], double lo, double h, double a, double d, double f1,
           double& one_minus_psi, double& psi_minus_zeta) {
  const double centre = lo + 0.5 * h;
  for (int i = 0; i < N; ++i)
    for (const double t : {centre - 0.5 * h * nodes[i], centre + 0.5 * h * nodes[i]}) {
      const double f = t * (a + 0.5 * d * t);
      one_minus_psi += 0.5 * h * weights[i] * -std::expm1(-f);
      psi_minus_zeta += 0.5 * h * weights[i] * std::expm1(f1 - f);
    }
}

// Thin segments (max(a, b) <= kSeries): with u(t) = a t + c t^2, c = (b - a) / 2, u(1) = f1,
//   1 - Psi = sum_k (-1)^(k+1) / k! * int u^k,  int u^k = sum_j C(k, j) a^(k-j) c^j / (k + j + 1).
// Term k is below m^k / k!, so ten terms reach ~1e-14 relative at m <= 0.2, and no term
// cancels badly (|c| <= a / 2 or c >= 0). Psi - zeta = (1 - zeta) - (1 - Psi) then: both are
// O(m) and the first is at most ~3 times the difference (c lies in [-a/2, b/2]), so that loses
// under two bits where forming either from Psi itself would lose all. No exponential is
// evaluated: nearly every segment of a fine mesh is thin.
constexpr double kSeries = 0.2;
constexpr int kSeriesTerms = 10;  // the most thin_series uses

struct SeriesWeights {
  double inside[kSeriesTerms + 1][kSeriesTerms + 1]{};  // for 1 - Psi
  constexpr SeriesWeights() {
    double factorial = 1;
    for (int k = 1; k <= kSeriesTerms; ++k) {
      factorial *= k;
      const double sign = k % 2 == 1 ? 1.0 : -1.0;
      double binomial = 1;  // C(k, j)
      for (int j = 0; j <= k; ++j) {
        inside[k][j] = sign * binomial / ((k + j + 1) * factorial);
        binomial = binomial * (k - j) / (j + 1);
      }
    }
  }
};
constexpr SeriesWeights kWeightsSeries{};

// sum_k sum_j w[k][j] a^(k-j) c^j over powers of a and c formed once: every product is
// independent of the others, where nested Horner loops chain ~20 dependent multiply-adds. The term
// count is a template argument so that the loops unroll: this is the kernel's hot path.
template <int Terms>
[[gnu::always_inline]] inline double one_minus_psi_series(double a, double c) {
  double pa[Terms + 1], pc[Terms + 1];
  pa[0] = pc[0] = 1;
#pragma GCC unroll 16
  for (int k = 1; k <= Terms; ++k) {
    pa[k] = pa[k - 1] * a;
    pc[k] = pc[k - 1] * c;
  }
  double one_minus_psi = 0;
#pragma GCC unroll 16
  for (int j = 0; j <= Terms; ++j) {
    double inside = 0;
#pragma GCC unroll 16
    for (int k = j > 1 ? j : 1; k <= Terms; ++k) inside += kWeightsSeries.inside[k][j] * pa[k - j];
    one_minus_psi += inside * pc[j];
  }
  return one_minus_psi;
}

// 1 - exp(-x) = x (1 - x/2 (1 - x/3 (1 - ...))) to `Terms` terms: relative error below
// x^Terms / (Terms + 1)!, the same bound as the Psi series (x <= max(a, b)).
// (Multiplying by 1/k, not dividing by k: divisions in a dependent chain cost more than the rest.)
constexpr double kInverse[] = {0, 1, 1.0 / 2, 1.0 / 3, 1.0 / 4, 1.0 / 5, 1.0 / 6, 1.0 / 7, 1.0 / 8, 1.0 / 9, 1.0 / 10};
template <int Terms>
[[gnu::always_inline]] inline double one_minus_exp_series(double x) {
  static_assert(Terms < static_cast<int>(std::size(kInverse)));
  double sum = 1;
#pragma GCC unroll 16
  for (int k = Terms; k >= 2; --k) sum = 1 - x * kInverse[k] * sum;
  return x * sum;
}

template <int Terms>
[[gnu::always_inline]] inline PsiTerms thin_series_terms(double a, double c, double f1, double& one_minus_zeta) {
  const double one_minus_psi = one_minus_psi_series<Terms>(a, c);
  one_minus_zeta = one_minus_exp_series<Terms>(f1);
  return {one_minus_psi, one_minus_zeta - one_minus_psi, 1.0};
}

// `with_zeta` false: zeta is left at 1 and 1 - zeta is returned in `opacity` (integrate_linear
// needs exactly that, and the series gives it without an exponential).
PsiTerms thin_series(double a, double b, bool with_zeta, double* opacity = nullptr) {
  const double c = 0.5 * (b - a), f1 = 0.5 * (a + b);
  // With k terms the relative error is about 2 m^k / (k + 1)!: fewer terms suffice for thinner
  // segments. Each branch keeps it near 1e-13 at its upper limit (the kernel test's worst case
  // over its grid stays 2.2e-13).
  const double m = std::max(a, b);
  PsiTerms out;
  double one_minus_zeta = 0;
  if (m <= 1.5e-3) out = thin_series_terms<4>(a, c, f1, one_minus_zeta);
  else if (m <= 7.5e-3) out = thin_series_terms<5>(a, c, f1, one_minus_zeta);
  else if (m <= 2.5e-2) out = thin_series_terms<6>(a, c, f1, one_minus_zeta);
  else if (m <= 5e-2) out = thin_series_terms<7>(a, c, f1, one_minus_zeta);
  else if (m <= 0.1) out = thin_series_terms<8>(a, c, f1, one_minus_zeta);
  else out = thin_series_terms<kSeriesTerms>(a, c, f1, one_minus_zeta);
  if (opacity) *opacity = one_minus_zeta;
  if (with_zeta) out.zeta = std::exp(-f1);
  return out;
}

PsiTerms thin_or_moderate(double a, double b, bool with_zeta) {
  const double d = b - a, f1 = 0.5 * (a + b), m = std::max(a, b);
  if (m <= kSeries) return thin_series(a, b, with_zeta);
  double one_minus_psi = 0, psi_minus_zeta = 0;
  // The integrands are entire with derivatives ~ m^k: the error of an n-point rule scales with
  // m^(2n): 8 points give < 1e-17 relative for m <= 2; thicker segments use 16 points per piece
  // of exponent change <= 2.
  if (m <= 2) {
    gauss(kNodes8, kWeights8, 0, 1, a, d, f1, one_minus_psi, psi_minus_zeta);
  } else {
    const int pieces = static_cast<int>(std::ceil(m / 2));
    const double h = 1.0 / pieces;
    for (int p = 0; p < pieces; ++p) gauss(kNodes, kWeights, p * h, h, a, d, f1, one_minus_psi, psi_minus_zeta);
  }
  const double zeta = std::exp(-f1);
  return {one_minus_psi, zeta * psi_minus_zeta, zeta};
}

double thick_psi(double a, double b, double zeta) {
  if (a == b) return -std::expm1(-a) / a;
  if (b > a) {
    const double d = b - a, scale = 1 / std::sqrt(2 * d);
    return std::sqrt(std::numbers::pi / (2 * d)) * (erfcx(a * scale) - zeta * erfcx(b * scale));
  }
  const double d = a - b, scale = 1 / std::sqrt(2 * d);
  return std::sqrt(2 / d) * (dawson(a * scale) - zeta * dawson(b * scale));
}

// Front-to-back "over" of two consecutive pieces of one segment.
void append(Segment& total, const Segment& piece) {
  const double t = 1 - total.alpha;
  for (int c = 0; c < 3; ++c) total.color[c] += t * piece.color[c];
  total.alpha += t * piece.alpha;
}

}  // namespace

double erfcx(double x) {
  if (x < 0) return 2 * std::exp(x * x) - erfcx(-x);
  // erfc cannot underflow below 8 and exp(x^2) stays accurate to ~1e-14 there.
  if (x < 8) return std::exp(x * x) * std::erfc(x);
  // Asymptotic series; its smallest term (~exp(-x^2)) is far below double precision here.
  const double inv2x2 = 1 / (2 * x * x);
  double term = 1, sum = 1;
  for (int k = 1; k < 60; ++k) {
    term *= -(2 * k - 1) * inv2x2;
    sum += term;
    if (std::abs(term) < 1e-18 * std::abs(sum)) break;
  }
  return sum / (x * std::sqrt(std::numbers::pi));
}

double dawson(double x) {
  if (x < 0) return -dawson(-x);
  if (x < 7) {
    // exp(-x^2) * sum x^(2n+1) / (n! (2n+1)): positive terms, no cancellation.
    const double x2 = x * x;
    double power = x, sum = x;  // power = x^(2n+1) / n!
    for (int n = 1; n < 400; ++n) {
      power *= x2 / n;
      const double term = power / (2 * n + 1);
      sum += term;
      if (term < 1e-18 * sum) break;
    }
    return std::exp(-x2) * sum;
  }
  const double inv2x2 = 1 / (2 * x * x);
  double term = 1, sum = 1;
  for (int k = 1; k < 60; ++k) {
    const double next = term * (2 * k - 1) * inv2x2;
    if (next > term) break;  // asymptotic: stop at the smallest term
    term = next;
    sum += term;
    if (term < 1e-18 * sum) break;
  }
  return sum / (2 * x);
}

namespace {

PsiTerms psi_terms(double a, double b, bool with_zeta) {
  a = std::isfinite(a) ? std::max(a, 0.0) : (a > 0 ? 1e300 : 0.0);
  b = std::isfinite(b) ? std::max(b, 0.0) : (b > 0 ? 1e300 : 0.0);
  const double m = std::max(a, b);
  if (m == 0) return {0, 0, 1};
  if (m <= kThick) return thin_or_moderate(a, b, with_zeta);
  const double zeta = std::exp(-0.5 * (a + b));
  const double psi = std::clamp(thick_psi(a, b, zeta), zeta, 1.0);
  return {1 - psi, psi - zeta, zeta};
}

}  // namespace

PsiTerms psi_terms(double a, double b) { return psi_terms(a, b, true); }

namespace {

// 1 - Psi, Psi - zeta and the opacity 1 - zeta of a segment of optical depths a, b at its ends.
[[gnu::always_inline]] inline PsiTerms segment_terms(double a, double b, double& alpha) {
  if (a >= 0 && b >= 0 && std::max(a, b) <= kSeries) return thin_series(a, b, false, &alpha);  // nearly every one
  const double optical_depth = 0.5 * (std::max(a, 0.0) + std::max(b, 0.0));
  alpha = std::isfinite(optical_depth) ? -std::expm1(-optical_depth) : 1.0;
  return psi_terms(a, b, false);
}

}  // namespace

Segment integrate_linear(double length, double tau_front, double tau_back, const Vec3& c_front, const Vec3& c_back) {
  Segment out;
  if (!(length > 0)) return out;
  const PsiTerms terms = segment_terms(length * tau_front, length * tau_back, out.alpha);
  for (int c = 0; c < 3; ++c) out.color[c] = c_front[c] * terms.one_minus_psi + c_back[c] * terms.psi_minus_zeta;
  return out;
}

namespace {

// Index of the first control point above `lo`; the segment has no control point strictly inside
// when that point is not below `hi`.
std::size_t first_above(const std::vector<double>& xs, double lo) {
  // Presets have a handful of points: a branch-free count beats a binary search's mispredictions.
  if (xs.size() <= 16) {
    std::size_t above = 0;
    for (const double x : xs) above += x <= lo ? 1 : 0;
    return above;
  }
  return static_cast<std::size_t>(std::upper_bound(xs.begin(), xs.end(), lo) - xs.begin());
}

}  // namespace

ExactKernel::ExactKernel(const TransferFunction& tf) : x_(tf.breakpoints()) {
  const auto tau = [&](double s) { return std::max(0.0, tf.opacity_at(s)); };
  pieces_.push_back({0, x_.empty() ? 0 : tau(x_.front()), 0, x_.empty() ? Vec3{} : tf.color_at(x_.front()), {}});
  for (std::size_t k = 1; k < x_.size(); ++k) {
    // Each table is linear between its own points, so between consecutive points of the union too.
    const double x0 = x_[k - 1], x1 = x_[k], width = x1 - x0;
    const Vec3 c0 = tf.color_at(x0), c1 = tf.color_at(x1);
    Piece p{x0, tau(x0), (tau(x1) - tau(x0)) / width, c0, {}};
    for (std::size_t c = 0; c < 3; ++c) p.color_slope[c] = (c1[c] - c0[c]) / width;
    pieces_.push_back(p);
  }
  if (!x_.empty()) pieces_.push_back({0, tau(x_.back()), 0, tf.color_at(x_.back()), {}});
  if (x_.size() >= 2 && x_.back() > x_.front()) {
    bin_scale_ = kBins / (x_.back() - x_.front());
    // Each bin starts from the count below the previous bin's start: rounding in piece_of cannot
    // put a scalar in a bin whose start lies above it by a whole bin.
    for (int b = 0; b < kBins; ++b)
      bin_piece_.push_back(static_cast<std::uint32_t>(first_above(x_, x_.front() + (b - 1) / bin_scale_)));
  }
}

// The piece holding s: the number of control points at or below it.
[[gnu::always_inline]] inline std::size_t ExactKernel::piece_of(double s) const {
  if (bin_piece_.empty()) return first_above(x_, s);
  const double position = std::clamp((s - x_.front()) * bin_scale_, 0.0, kBins - 1.0);
  std::size_t k = bin_piece_[static_cast<std::size_t>(position)];
  while (k < x_.size() && x_[k] <= s) ++k;
  return k;
}

[[gnu::always_inline]] inline Segment ExactKernel::piece(std::size_t k, double s0, double s1, double length) const {
  Segment out;
  if (!(length > 0)) return out;
  const Piece& p = pieces_[k];
  const double d0 = s0 - p.origin, d1 = s1 - p.origin;
  // The slope form may round a hair below zero where the attenuation reaches zero.
  const double tau0 = std::max(0.0, p.tau0 + p.tau_slope * d0), tau1 = std::max(0.0, p.tau0 + p.tau_slope * d1);
  const PsiTerms terms = segment_terms(length * tau0, length * tau1, out.alpha);
  // c(s0) (1 - Psi) + c(s1) (Psi - zeta) with c = color0 + slope d, grouped by color0 and slope.
  const double sum = terms.one_minus_psi + terms.psi_minus_zeta, moment = d0 * terms.one_minus_psi + d1 * terms.psi_minus_zeta;
  for (std::size_t c = 0; c < 3; ++c) out.color[c] = p.color0[c] * sum + p.color_slope[c] * moment;
  return out;
}

Segment ExactKernel::operator()(double s_front, double s_back, double length) const {
  if (!(length > 0) || std::isnan(s_front) || std::isnan(s_back)) return {};
  const double lo = std::min(s_front, s_back), hi = std::max(s_front, s_back);
  // Piece k spans [x_[k-1], x_[k]]; most segments of a fine mesh lie inside one.
  const std::size_t k = piece_of(lo);
  if (k == x_.size() || x_[k] >= hi) return piece(k, s_front, s_back, length);
  std::size_t j = k;  // the piece holding hi
  while (j < x_.size() && x_[j] < hi) ++j;
  const double per_unit = length / (hi - lo);
  Segment total;
  double s = s_front;
  if (s_front <= s_back) {
    for (std::size_t p = k; p <= j; ++p) {
      const double end = p < j ? x_[p] : s_back;
      append(total, piece(p, s, end, std::abs(end - s) * per_unit));
      s = end;
    }
  } else {
    for (std::size_t p = j + 1; p-- > k;) {
      const double end = p > k ? x_[p - 1] : s_back;
      append(total, piece(p, s, end, std::abs(end - s) * per_unit));
      s = end;
    }
  }
  return total;
}

Segment integrate_segment(const TransferFunction& tf, double s_front, double s_back, double length) {
  return ExactKernel(tf)(s_front, s_back, length);
}

}  // namespace metacell::render
