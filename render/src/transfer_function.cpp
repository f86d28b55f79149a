// transfer_function.cpp — ParaView preset JSON -> piecewise-linear colour and attenuation.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "color_spaces.hpp"
#include "metacell/render.hpp"

namespace metacell::render {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& place, const std::string& what) {
  throw RenderError(file.string() + ": " + place + ": " + what);
}

// Linear interpolation in a sorted table, clamped to the end values.
template <typename T>
T interpolate(const std::vector<double>& xs, const std::vector<T>& ys, double s) {
  if (xs.empty()) return T{};
  if (s <= xs.front()) return ys.front();
  if (s >= xs.back()) return ys.back();
  const auto hi = static_cast<std::size_t>(std::upper_bound(xs.begin(), xs.end(), s) - xs.begin());
  const std::size_t lo = hi - 1;
  const double w = (s - xs[lo]) / (xs[hi] - xs[lo]);
  if constexpr (std::is_same_v<T, double>) {
    return ys[lo] + w * (ys[hi] - ys[lo]);
  } else {
    T out{};
    for (std::size_t c = 0; c < out.size(); ++c) out[c] = ys[lo][c] + w * (ys[hi][c] - ys[lo][c]);
    return out;
  }
}

std::vector<double> numbers(const json& object, const char* key, std::size_t group,
                            const std::filesystem::path& file, const std::string& path) {
  const std::string place = path + "/" + key;
  if (!object.contains(key)) fail(file, place, "missing");
  const json& array = object.at(key);
  if (!array.is_array()) fail(file, place, "expected an array of numbers");
  if (array.empty() || array.size() % group != 0)
    fail(file, place, "expected a non-empty flat array of groups of " + std::to_string(group) + " numbers, got " +
                          std::to_string(array.size()) + " numbers");
  std::vector<double> out;
  out.reserve(array.size());
  for (std::size_t i = 0; i < array.size(); ++i) {
    if (!array[i].is_number()) fail(file, place + "/" + std::to_string(i), "expected a number");
    const double v = array[i].get<double>();
    if (!std::isfinite(v)) fail(file, place + "/" + std::to_string(i), "not finite");
    out.push_back(v);
  }
  for (std::size_t i = group; i < out.size(); i += group)
    if (out[i] < out[i - group])
      fail(file, place + "/" + std::to_string(i), "control points must be in increasing order of x");
  return out;
}

// ParaView's opacity curve between two points (vtkPiecewiseFunction): w in [0, 1] along the
// interval, midpoint and sharpness of the left point.
double opacity_curve(double v1, double v2, double midpoint, double sharpness, double w) {
  w = w < midpoint ? 0.5 * w / midpoint : 0.5 + 0.5 * (w - midpoint) / (1 - midpoint);
  if (sharpness > 0.99) return w < 0.5 ? v1 : v2;
  if (sharpness < 0.01) return (1 - w) * v1 + w * v2;
  if (w < 0.5) w = 0.5 * std::pow(w * 2, 1 + 10 * sharpness);
  else if (w > 0.5) w = 1 - 0.5 * std::pow((1 - w) * 2, 1 + 10 * sharpness);
  const double w2 = w * w, w3 = w2 * w;
  const double h1 = 2 * w3 - 3 * w2 + 1, h2 = -2 * w3 + 3 * w2, h3 = w3 - 2 * w2 + w, h4 = w3 - w2;
  const double tangent = (1 - sharpness) * (v2 - v1);
  return std::max(0.0, h1 * v1 + h2 * v2 + h3 * tangent + h4 * tangent);
}

// Opacity points with midpoints and sharpness, as piecewise-linear points for the kernel:
// sharpness 0 is linear either side of the midpoint (exact: one extra point); other curves are
// resampled into 64 linear pieces.
void add_opacity_points(const std::vector<double>& pts, TransferFunction& tf) {
  constexpr int kSteps = 64;
  for (std::size_t i = 0; i < pts.size(); i += 4) {
    tf.opacity_x.push_back(pts[i]);
    tf.opacity.push_back(pts[i + 1]);
    if (i + 4 >= pts.size() || pts[i + 4] <= pts[i]) continue;
    const double x0 = pts[i], x1 = pts[i + 4], v1 = pts[i + 1], v2 = pts[i + 5], mid = pts[i + 2], sharp = pts[i + 3];
    if (sharp < 0.01) {
      if (std::abs(mid - 0.5) > 1e-12) {
        tf.opacity_x.push_back(x0 + mid * (x1 - x0));
        tf.opacity.push_back(0.5 * (v1 + v2));
      }
      continue;
    }
    for (int k = 1; k < kSteps; ++k) {
      const double w = static_cast<double>(k) / kSteps;
      tf.opacity_x.push_back(x0 + w * (x1 - x0));
      tf.opacity.push_back(opacity_curve(v1, v2, mid, sharp, w));
    }
  }
}

TransferFunction parse_preset(const json& preset, const std::filesystem::path& file, const std::string& path) {
  if (!preset.is_object()) fail(file, path, "expected a preset object");
  TransferFunction tf;
  if (preset.contains("Name") && preset["Name"].is_string()) tf.name = preset["Name"].get<std::string>();
  const std::vector<double> rgb = numbers(preset, "RGBPoints", 4, file, path);
  for (std::size_t i = 0; i < rgb.size(); i += 4) {
    // Colours are fractions (as ParaView clamps them); huge ones overflow the colour-space resampling.
    for (std::size_t c = 1; c <= 3; ++c)
      if (!(rgb[i + c] >= 0 && rgb[i + c] <= 1))
        fail(file, path + "/RGBPoints/" + std::to_string(i + c), "colour components must be in [0, 1]");
    tf.color_x.push_back(rgb[i]);
    tf.color.push_back({rgb[i + 1], rgb[i + 2], rgb[i + 3]});
  }
  if (preset.contains("Points")) {
    const std::vector<double> pts = numbers(preset, "Points", 4, file, path);
    for (std::size_t i = 0; i < pts.size(); i += 4) {
      const std::string place = path + "/Points/" + std::to_string(i);
      if (pts[i + 1] < 0) fail(file, place, "opacity must be >= 0");
      if (!(pts[i + 2] > 0 && pts[i + 2] < 1)) fail(file, place + "+2", "midpoint must be in (0, 1)");
      if (!(pts[i + 3] >= 0 && pts[i + 3] <= 1)) fail(file, place + "+3", "sharpness must be in [0, 1]");
    }
    add_opacity_points(pts, tf);
  } else {
    // No opacity points: ParaView's default ramp 0 -> 1 over the colour range.
    tf.opacity_x = {tf.color_x.front(), tf.color_x.back()};
    tf.opacity = {0, 1};
  }
  if (preset.contains("NanColor")) {
    const json& nan = preset["NanColor"];
    if (!nan.is_array() || nan.size() != 3 || !nan[0].is_number() || !nan[1].is_number() || !nan[2].is_number())
      fail(file, path + "/NanColor", "expected [r, g, b]");
    tf.nan_color = {nan[0].get<double>(), nan[1].get<double>(), nan[2].get<double>()};
  }
  const std::string space = preset.contains("ColorSpace") && preset["ColorSpace"].is_string()
                                ? preset["ColorSpace"].get<std::string>()
                                : "RGB";
  const std::map<std::string, detail::ColorSpace> spaces{{"RGB", detail::ColorSpace::rgb},
                                                         {"HSV", detail::ColorSpace::hsv},
                                                         {"Lab", detail::ColorSpace::lab},
                                                         {"Diverging", detail::ColorSpace::diverging}};
  const auto found = spaces.find(space);
  if (found == spaces.end())
    fail(file, path + "/ColorSpace", "colour space '" + space + "' is not supported (RGB, HSV, Lab, Diverging)");
  // Non-RGB spaces are curves in RGB: 32 linear pieces per interval keep them within ~1e-3.
  detail::resample_colors(found->second, tf.color_x, tf.color, 32);
  return tf;
}

}  // namespace

Vec3 TransferFunction::color_at(double s) const {
  if (std::isnan(s)) return nan_color;
  return interpolate(color_x, color, s);
}

double TransferFunction::opacity_at(double s) const {
  if (std::isnan(s)) return 0;
  return interpolate(opacity_x, opacity, s);
}

std::vector<double> TransferFunction::breakpoints() const {
  std::vector<double> out = color_x;
  out.insert(out.end(), opacity_x.begin(), opacity_x.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

bool TransferFunction::invisible(double lo, double hi) const {
  // Piecewise linear: the maximum over [lo, hi] is at an end or at a control point inside.
  if (opacity_at(lo) > 0 || opacity_at(hi) > 0) return false;
  for (std::size_t i = 0; i < opacity_x.size(); ++i)
    if (opacity_x[i] > lo && opacity_x[i] < hi && opacity[i] > 0) return false;
  return true;
}

void TransferFunction::scale_opacity(double factor) {
  if (!(std::isfinite(factor) && factor > 0)) throw RenderError("opacity scale must be finite and > 0");
  for (double& tau : opacity) tau *= factor;
}

TransferFunction load_transfer_function(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RenderError(file.string() + ": cannot open the transfer function file");
  std::stringstream text;
  text << in.rdbuf();
  json doc;
  try {
    doc = json::parse(text.str());
  } catch (const json::parse_error& e) {
    fail(file, "byte " + std::to_string(e.byte), std::string("not valid JSON: ") + e.what());
  } catch (const json::exception& e) {  // e.g. a number beyond double's range
    fail(file, "/", std::string("not valid JSON: ") + e.what());
  }
  if (doc.is_array()) {
    if (doc.empty()) fail(file, "/", "an empty array holds no preset");
    return parse_preset(doc[0], file, "/0");
  }
  return parse_preset(doc, file, "");
}

TransferFunction builtin_transfer_function(const std::string& name, double lo, double hi) {
  if (!(hi > lo)) hi = lo + 1;
  TransferFunction tf;
  tf.name = name;
  if (name == "grayscale-ramp") {
    tf.color_x = {lo, hi};
    tf.color = {Vec3{0, 0, 0}, Vec3{1, 1, 1}};
    tf.opacity_x = {lo, hi};
    tf.opacity = {0, 1};
  } else if (name == "cool-warm-ramp") {
    tf.color_x = {lo, 0.5 * (lo + hi), hi};
    tf.color = {Vec3{0.230, 0.299, 0.754}, Vec3{0.865, 0.865, 0.865}, Vec3{0.706, 0.016, 0.150}};
    tf.opacity_x = {lo, hi};
    tf.opacity = {0, 1};
  } else if (name == "constant") {
    tf.color_x = {lo, hi};
    tf.color = {Vec3{1, 1, 1}, Vec3{1, 1, 1}};
    tf.opacity_x = {lo, hi};
    tf.opacity = {1, 1};
  } else {
    throw RenderError("unknown transfer function '" + name +
                      "': give a ParaView preset .json file or one of grayscale-ramp, cool-warm-ramp, constant");
  }
  return tf;
}

TransferFunction resolve_transfer_function(const std::string& spec, double lo, double hi) {
  std::error_code ec;
  if (std::filesystem::exists(spec, ec) || spec.ends_with(".json")) return load_transfer_function(spec);
  return builtin_transfer_function(spec, lo, hi);
}

}  // namespace metacell::render
