// camera.cpp — VTK-style camera: default framing (bench README), orbiting, rays and projection.
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "metacell/render.hpp"

namespace metacell::render {
namespace {

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 add_scaled(const Vec3& a, const Vec3& b, double s) { return {a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec3 normalized(const Vec3& v) {
  const double n = std::sqrt(dot(v, v));
  if (!(n > 0)) throw RenderError("camera: zero-length direction");
  return {v[0] / n, v[1] / n, v[2] / n};
}
double radians(double degrees) { return degrees * std::numbers::pi / 180; }

// Rodrigues rotation of v about the unit axis k.
Vec3 rotate(const Vec3& v, const Vec3& k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  const Vec3 kxv = cross(k, v);
  const double kv = dot(k, v) * (1 - c);
  return {v[0] * c + kxv[0] * s + k[0] * kv, v[1] * c + kxv[1] * s + k[1] * kv, v[2] * c + kxv[2] * s + k[2] * kv};
}

Vec3 orthogonal_up(const Vec3& up, const Vec3& forward) {
  return normalized(add_scaled(up, forward, -dot(up, forward)));
}

// Camera numbers are bounded well inside double's range so that differences, squares and ray
// points stay finite.
constexpr double kMaxCameraNumber = 1e150;
bool bounded_number(const nlohmann::json& v) { return v.is_number() && std::abs(v.get<double>()) <= kMaxCameraNumber; }

Vec3 read_vec3(const nlohmann::json& j, const char* key, const std::filesystem::path& file) {
  const auto& v = j.at(key);
  if (!v.is_array() || v.size() != 3 || !bounded_number(v[0]) || !bounded_number(v[1]) || !bounded_number(v[2]))
    throw RenderError(file.string() + ": /" + key + ": expected [x, y, z] (numbers of magnitude <= 1e150)");
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

double read_number(const nlohmann::json& j, const char* key, const std::filesystem::path& file) {
  if (!bounded_number(j.at(key))) throw RenderError(file.string() + ": /" + key + ": expected a number of magnitude <= 1e150");
  return j.at(key).get<double>();
}

}  // namespace

Camera default_camera(const format::Bounds& bounds) {
  Camera camera;
  Vec3 centre{}, half{};
  for (int i = 0; i < 3; ++i) {
    centre[i] = 0.5 * (bounds.min[i] + bounds.max[i]);
    half[i] = 0.5 * (bounds.max[i] - bounds.min[i]);
  }
  double radius = std::sqrt(dot(half, half));
  if (!(radius > 0)) radius = 0.5;
  const Vec3 direction = normalized({0, -1, 0.5});
  camera.focal_point = centre;
  camera.position = add_scaled(centre, direction, radius / std::sin(radians(15)));
  camera.view_up = orthogonal_up({0, 0, 1}, direction);
  camera.view_angle = 30;
  camera.parallel_scale = radius;
  return camera;
}

Camera orbit(Camera camera, double azimuth, double elevation, double zoom) {
  const Vec3 offset = sub(camera.position, camera.focal_point);
  const Vec3 up = normalized(camera.view_up);
  Vec3 moved = rotate(offset, up, radians(azimuth));
  const Vec3 forward = normalized({-moved[0], -moved[1], -moved[2]});
  const Vec3 right = normalized(cross(forward, up));
  moved = rotate(moved, right, -radians(elevation));
  camera.position = add_scaled(camera.focal_point, moved, 1);
  camera.view_up = orthogonal_up(rotate(up, right, -radians(elevation)), normalized(moved));
  if (!(zoom > 0)) throw RenderError("camera: zoom must be > 0");
  camera.view_angle /= zoom;
  camera.parallel_scale /= zoom;
  return camera;
}

Camera load_camera(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw RenderError(file.string() + ": cannot open the camera file");
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    throw RenderError(file.string() + ": byte " + std::to_string(e.byte) + ": not valid JSON: " + e.what());
  } catch (const nlohmann::json::exception& e) {  // e.g. a number beyond double's range
    throw RenderError(file.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw RenderError(file.string() + ": /: expected a camera object");
  Camera camera;
  for (const char* key : {"position", "focal_point", "view_up"})
    if (!j.contains(key)) throw RenderError(file.string() + ": /" + key + ": missing");
  camera.position = read_vec3(j, "position", file);
  camera.focal_point = read_vec3(j, "focal_point", file);
  camera.view_up = read_vec3(j, "view_up", file);
  if (j.contains("view_angle")) camera.view_angle = read_number(j, "view_angle", file);
  if (j.contains("orthographic")) {
    if (!j["orthographic"].is_boolean()) throw RenderError(file.string() + ": /orthographic: expected true or false");
    camera.orthographic = j["orthographic"].get<bool>();
  }
  if (j.contains("parallel_scale")) camera.parallel_scale = read_number(j, "parallel_scale", file);
  if (!(camera.view_angle > 0 && camera.view_angle < 180))
    throw RenderError(file.string() + ": /view_angle: expected degrees in (0, 180)");
  if (!(camera.parallel_scale > 0)) throw RenderError(file.string() + ": /parallel_scale: expected a number > 0");
  return camera;
}

View::View(const Camera& camera, int width, int height) : camera_(camera), width_(width), height_(height) {
  if (width <= 0 || height <= 0) throw RenderError("image size must be positive");
  forward_ = normalized(sub(camera.focal_point, camera.position));
  right_ = normalized(cross(forward_, camera.view_up));
  up_ = cross(right_, forward_);
  half_height_ = camera.orthographic ? camera.parallel_scale : std::tan(radians(0.5 * camera.view_angle));
  half_width_ = half_height_ * width / height;
}

void View::ray(int x, int y, Vec3& origin, Vec3& direction) const {
  const double u = column(x), v = row(y);
  if (camera_.orthographic) {
    origin = add_scaled(add_scaled(camera_.position, right_, u), up_, v);
    direction = forward_;
  } else {
    origin = camera_.position;
    direction = add_scaled(add_scaled(forward_, right_, u), up_, v);
  }
}

double View::depth(const Vec3& p) const { return dot(sub(p, camera_.position), forward_); }

Vec3 View::project(const Vec3& p) const {
  const Vec3 q = sub(p, camera_.position);
  const double z = dot(q, forward_);
  double u = dot(q, right_), v = dot(q, up_);
  if (!camera_.orthographic) {
    u /= z;
    v /= z;
  }
  return {(u / half_width_ + 1) * 0.5 * width_, (1 - v / half_height_) * 0.5 * height_, z};
}

}  // namespace metacell::render
