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
//   1 - Psi    = sum_k (-1)^(k+1) / k! * int u^k,
//   Psi - zeta = sum_k (-1)^(k+1) / k! * int (f1^k - u^k),
// and int u^k = sum_j C(k, j) a^(k-j) c^j / (k + j + 1), f1^k - int u^k the same with weights
// (k + j) / (k + j + 1). Term k is below m^k / k!, so eight terms reach ~1e-13 relative at
// m <= 0.05; no term cancels badly (|c| <= a / 2 or c >= 0), and no exponential is evaluated:
// the 4-point rule this replaces cost eight expm1 calls, and nearly every segment of a fine mesh
// is thin.
constexpr double kSeries = 0.05;
constexpr int kSeriesTerms = 8;  // the most thin_series uses

struct SeriesWeights {
  double inside[kSeriesTerms + 1][kSeriesTerms + 1]{};  // for 1 - Psi
  double edge[kSeriesTerms + 1][kSeriesTerms + 1]{};    // for Psi - zeta
  constexpr SeriesWeights() {
    double factorial = 1;
    for (int k = 1; k <= kSeriesTerms; ++k) {
      factorial *= k;
      const double sign = k % 2 == 1 ? 1.0 : -1.0;
      double binomial = 1;  // C(k, j)
      for (int j = 0; j <= k; ++j) {
        inside[k][j] = sign * binomial / ((k + j + 1) * factorial);
        edge[k][j] = sign * binomial * (k + j) / ((k + j + 1) * factorial);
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
[[gnu::always_inline]] inline PsiTerms thin_series_terms(double a, double c) {
  double pa[Terms + 1], pc[Terms + 1];
  pa[0] = pc[0] = 1;
#pragma GCC unroll 16
  for (int k = 1; k <= Terms; ++k) {
    pa[k] = pa[k - 1] * a;
    pc[k] = pc[k - 1] * c;
  }
  double one_minus_psi = 0, psi_minus_zeta = 0;
#pragma GCC unroll 16
  for (int j = 0; j <= Terms; ++j) {
    double inside = 0, edge = 0;
#pragma GCC unroll 16
    for (int k = j > 1 ? j : 1; k <= Terms; ++k) {
      inside += kWeightsSeries.inside[k][j] * pa[k - j];
      edge += kWeightsSeries.edge[k][j] * pa[k - j];
    }
    one_minus_psi += inside * pc[j];
    psi_minus_zeta += edge * pc[j];
  }
  return {one_minus_psi, psi_minus_zeta, 1.0};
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

// `with_zeta` false: zeta is left at 1 and 1 - zeta is returned in `opacity` (integrate_linear
// needs exactly that, and the series gives it without an exponential).
PsiTerms thin_series(double a, double b, bool with_zeta, double* opacity = nullptr) {
  const double c = 0.5 * (b - a), f1 = 0.5 * (a + b);
  // Terms beyond k add less than 6 m^k / (k + 1)! relative: fewer suffice for thinner segments.
  // Counts for that bound to stay near 1e-13 (the kernel test's worst case stays 2.2e-13): one
  // branch serves nearly every segment of a fine mesh.
  const double m = std::max(a, b);
  PsiTerms out;
  if (m <= 1e-3) {
    out = thin_series_terms<4>(a, c);
    if (opacity) *opacity = one_minus_exp_series<4>(f1);
  } else if (m <= 1e-2) {
    out = thin_series_terms<6>(a, c);
    if (opacity) *opacity = one_minus_exp_series<6>(f1);
  } else {
    out = thin_series_terms<kSeriesTerms>(a, c);
    if (opacity) *opacity = one_minus_exp_series<kSeriesTerms>(f1);
  }
  if (with_zeta) out.zeta = std::exp(-f1);
  return out;
}

PsiTerms thin_or_moderate(double a, double b, bool with_zeta) {
  const double d = b - a, f1 = 0.5 * (a + b), m = std::max(a, b);
  if (m <= kSeries) return thin_series(a, b, with_zeta);
  double one_minus_psi = 0, psi_minus_zeta = 0;
  // The integrands are entire with derivatives ~ m^k: the error of an n-point rule scales with
  // m^(2n), so thin segments need few points (4 points: < 1e-11 relative for m <= 0.05,
  // 8 points: < 1e-17 for m <= 2); thicker ones use 16 points per piece of exponent change <= 2.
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

Segment integrate_linear(double length, double tau_front, double tau_back, const Vec3& c_front, const Vec3& c_back) {
  Segment out;
  if (!(length > 0)) return out;
  const double a = length * tau_front, b = length * tau_back;
  if (a >= 0 && b >= 0 && std::max(a, b) <= kSeries) {  // nearly every segment of a fine mesh
    double opacity = 0;
    const PsiTerms terms = thin_series(a, b, false, &opacity);
    for (int c = 0; c < 3; ++c) out.color[c] = c_front[c] * terms.one_minus_psi + c_back[c] * terms.psi_minus_zeta;
    out.alpha = opacity;
    return out;
  }
  const PsiTerms terms = psi_terms(a, b, false);
  for (int c = 0; c < 3; ++c) out.color[c] = c_front[c] * terms.one_minus_psi + c_back[c] * terms.psi_minus_zeta;
  const double optical_depth = 0.5 * (std::max(a, 0.0) + std::max(b, 0.0));
  out.alpha = std::isfinite(optical_depth) ? -std::expm1(-optical_depth) : 1.0;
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

// The table's values at both ends of a segment lying within one of its intervals (one division).
template <typename T>
[[gnu::always_inline]] inline void values_in(const std::vector<double>& xs, const std::vector<T>& ys, std::size_t above,
                                             double s0, double s1, T& v0, T& v1) {
  if (above == 0 || above == xs.size()) {
    v0 = v1 = above == 0 ? ys.front() : ys.back();
    return;
  }
  const double x0 = xs[above - 1], inverse_width = 1 / (xs[above] - x0);
  const double w0 = std::clamp((s0 - x0) * inverse_width, 0.0, 1.0), w1 = std::clamp((s1 - x0) * inverse_width, 0.0, 1.0);
  const T& y0 = ys[above - 1];
  const T& y1 = ys[above];
  if constexpr (std::is_same_v<T, double>) {
    v0 = y0 + w0 * (y1 - y0);
    v1 = y0 + w1 * (y1 - y0);
  } else {
    for (std::size_t c = 0; c < v0.size(); ++c) {
      v0[c] = y0[c] + w0 * (y1[c] - y0[c]);
      v1[c] = y0[c] + w1 * (y1[c] - y0[c]);
    }
  }
}

}  // namespace

Segment integrate_segment(const TransferFunction& tf, double s_front, double s_back, double length) {
  Segment total;
  if (!(length > 0) || std::isnan(s_front) || std::isnan(s_back)) return total;
  const double lo = std::min(s_front, s_back), hi = std::max(s_front, s_back);
  // Most segments of a fine mesh lie between two control points of both tables: one piece, both
  // ends interpolated in the interval found once.
  const std::size_t color_above = first_above(tf.color_x, lo), opacity_above = first_above(tf.opacity_x, lo);
  if ((color_above == tf.color_x.size() || tf.color_x[color_above] >= hi) &&
      (opacity_above == tf.opacity_x.size() || tf.opacity_x[opacity_above] >= hi) && !tf.color_x.empty() &&
      !tf.opacity_x.empty()) {
    double tau_front, tau_back;
    Vec3 c_front, c_back;
    values_in(tf.opacity_x, tf.opacity, opacity_above, s_front, s_back, tau_front, tau_back);
    values_in(tf.color_x, tf.color, color_above, s_front, s_back, c_front, c_back);
    return integrate_linear(length, tau_front, tau_back, c_front, c_back);
  }
  const auto piece = [&](double s0, double s1, double piece_length) {
    append(total, integrate_linear(piece_length, tf.opacity_at(s0), tf.opacity_at(s1), tf.color_at(s0), tf.color_at(s1)));
  };
  thread_local std::vector<double> cuts;
  cuts.clear();
  for (const auto* xs : {&tf.color_x, &tf.opacity_x})
    for (const double x : *xs)
      if (x > lo && x < hi) cuts.push_back(x);
  if (cuts.empty()) {
    piece(s_front, s_back, length);
    return total;
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  if (s_front > s_back) std::reverse(cuts.begin(), cuts.end());
  const double per_unit = length / (hi - lo);
  double s = s_front;
  for (const double cut : cuts) {
    piece(s, cut, std::abs(cut - s) * per_unit);
    s = cut;
  }
  piece(s, s_back, std::abs(s_back - s) * per_unit);
  return total;
}

}  // namespace metacell::render
