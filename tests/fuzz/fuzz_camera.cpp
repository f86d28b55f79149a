// libFuzzer target: camera JSON (render's camera loader), then a View is built from it and used as the
// renderer uses it (rays through the corners, projection of the focal point). A camera that loads
// and makes a View must give finite rays.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"
#include "metacell/render.hpp"

namespace {

bool finite(const metacell::render::Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

void exercise(const metacell::render::Camera& camera) {
  const metacell::render::View view(camera, 5, 3);
  for (int y : {0, 2})
    for (int x : {0, 4}) {
      metacell::render::Vec3 origin, direction;
      view.ray(x, y, origin, direction);
      if (!finite(origin) || !finite(direction)) {
        std::fprintf(stderr, "loaded camera gives a non-finite ray\n");
        std::abort();
      }
    }
  (void)view.project(camera.focal_point);
  (void)metacell::render::orbit(camera, 60, 0, 1);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  const auto file = write_input("camera.json", as_text(data, size));
  refused_as<metacell::render::RenderError>("RenderError", [&] { exercise(metacell::render::load_camera(file)); });
  return 0;
}
