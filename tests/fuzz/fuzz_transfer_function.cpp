// libFuzzer target: ParaView preset JSON (render's transfer-function loader), then the loaded map is
// used the way the renderer uses it: lookups at and between its control points, the invisibility test
// and the exact segment integral. Whatever loads must give finite colour and opacity.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "fuzz_convert.hpp"
#include "fuzz_support.hpp"
#include "metacell/render.hpp"

namespace {

void require(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "loaded transfer function: %s\n", what);
  std::abort();
}

void exercise(const metacell::render::TransferFunction& tf) {
  const std::vector<double> xs = tf.breakpoints();
  require(!xs.empty(), "no control points");
  std::vector<double> samples = xs;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i) samples.push_back(0.5 * (xs[i] + xs[i + 1]));
  samples.push_back(xs.front() - 1);
  samples.push_back(xs.back() + 1);
  samples.push_back(NAN);
  for (double s : samples) {
    const metacell::render::Vec3 c = tf.color_at(s);
    const double tau = tf.opacity_at(s);
    require(std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2]), "non-finite colour");
    require(std::isfinite(tau) && tau >= 0, "opacity not finite and >= 0");
  }
  (void)tf.invisible(xs.front(), xs.back());
  const metacell::render::Segment seg = metacell::render::integrate_segment(tf, xs.front(), xs.back(), 0.5);
  require(std::isfinite(seg.alpha), "non-finite segment opacity");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace metacell::fuzz;
  const auto file = write_input("tf.json", as_text(data, size));
  refused_as<metacell::render::RenderError>("RenderError", [&] { exercise(metacell::render::load_transfer_function(file)); });
  return 0;
}
